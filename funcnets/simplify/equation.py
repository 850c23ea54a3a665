"""A functional equation typed as text or sympy, as the network that states it.

``funcnets.simplify("f(x + y) + f(x - y) = 2*f(x)*f(y)")`` asks what an
equation says before any network is built: :func:`equation_network` makes
the network whose one output has the equation's two sides as coincident
links (its variables are the inputs, its undefined functions the unknown
neural functions), and :func:`funcnets.simplify` solves it with the same
theorems, which match on the structure of the links, so the names of the
variables and functions, the order of the arguments of a sum or product
and which side is which do not matter.

Text is read without ``eval`` (:func:`funcnets.network.formula.parse_formula`);
``=``, ``==`` and ``Eq(a, b)`` all write the equation.

Examples
--------
>>> net = equation_network("phi(u + v) = phi(u)*phi(v)")
>>> net.input_names, net.output_names
(('u', 'v'), ('z',))
>>> net.equations()
[Eq(phi(u + v), phi(u)*phi(v))]
"""

import re

import sympy
from sympy.core.function import AppliedUndef

from ..errors import ParameterError, SimplificationError
from ..network import Network
from ..network.formula import parse_formula
from .matching import fresh_name, natural_key
from .rebuild import _Builder

__all__ = ["equation_network", "read_equation"]

_LONE_EQUALS = re.compile(r"(?<![<>=!])=(?!=)")
_HINT = "Write it as 'left = right', e.g. 'f(x + y) = f(x) + f(y)'."


def read_equation(equation):
    """The ``sympy.Eq`` that ``equation`` (text, or a sympy equation) writes.

    >>> read_equation("f(x*y) = f(x) + f(y)")
    Eq(f(x*y), f(x) + f(y))
    >>> read_equation("f(x) + 1")
    Traceback (most recent call last):
    ...
    funcnets.errors.ParameterError: The equation 'f(x) + 1' has no '=': a functional equation has two sides. Write it as 'left = right', e.g. 'f(x + y) = f(x) + f(y)'.
    """
    text = equation
    if isinstance(equation, str):
        if len(_LONE_EQUALS.findall(equation)) > 1:
            raise ParameterError(f"The equation {equation!r} has more than one '='. {_HINT}")
        try:
            equation = parse_formula(_LONE_EQUALS.sub("==", equation))
        except ValueError as err:
            raise ParameterError(f"The equation {text!r} cannot be read: {err}. {_HINT}") from None
    if isinstance(equation, sympy.logic.boolalg.BooleanAtom):
        raise ParameterError(f"The equation {text!r} holds trivially (its two sides are the same "
                             f"expression) or never: it states no functional equation.")
    if not isinstance(equation, sympy.Equality):
        raise ParameterError(f"The equation {text!r} has no '=': a functional equation has two sides. "
                             f"{_HINT}")
    return equation


def equation_network(equation, name="equation", given=()):
    """The network whose output ``z`` has the two sides of ``equation`` as its coincident links.

    Parameters
    ----------
    equation : str or sympy.Eq
        A functional equation; its free symbols are the variables (inputs,
        in natural order of their names) and its undefined functions the
        unknown functions (each used with one arity).
    name : str
        The network's name.
    given : sequence of str
        Functions that are given rather than unknown (their form is supplied
        at learning time, as a basis): a name of the equation's functions,
        or the stem of a family whose members are written ``f_0, f_1, ...``
        (``given=["f"]``; the basis for ``"f"`` then has one function a member).

    Raises
    ------
    ParameterError
        If ``equation`` is not an equation, has no variable or no unknown
        function, a side without variables, or a function used with two
        arities.
        Also if a side cannot be written with neurons (a function such as
        tan that the network vocabulary lacks), or if ``given`` names no
        function of the equation.

    >>> net = equation_network("a(s)*b(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)", given=["f"])
    >>> [(f.name, f.is_given, f.family) for f in net.neural_functions.values() if f.is_given]
    [('f_0', True, 'f'), ('f_1', True, 'f')]
    """
    equation = read_equation(equation)
    variables = sorted((s.name for s in equation.free_symbols), key=natural_key)
    arities = {}
    for applied in equation.atoms(AppliedUndef):
        arities.setdefault(applied.func.__name__, set()).add(len(applied.args))
    problems = [f for f, a in arities.items() if len(a) > 1]
    if problems or not arities or not variables:
        what = (f"uses the function '{problems[0]}' with {len(arities[problems[0]])} arities"
                if problems else "has no unknown function" if not arities else "has no variable")
        raise ParameterError(f"The equation {equation} {what}: a functional equation relates "
                             f"the values of unknown functions at expressions of its variables.")
    constant = [side for side in (equation.lhs, equation.rhs) if not side.free_symbols]
    if constant:
        raise ParameterError(f"The equation {equation} has the constant side {constant[0]}: each "
                             f"side must depend on the variables to be a link of a network.")
    net = Network(name)
    builder = _Builder(net, net, _declared({f: a.pop() for f, a in arities.items()}, given, equation))
    for variable in variables:
        builder.inputs[variable] = net.input(variable)
    output = fresh_name("z", set(variables) | set(arities))
    sides = [_as_neurons(side, variables) for side in (equation.lhs, equation.rhs)]
    try:
        net.output(output, *(builder.unit(side) for side in sides))
    except SimplificationError as err:
        raise ParameterError(f"The equation {equation} cannot be stated by a network: {err} "
                             f"(neurons compute sums, products, powers, exp, log, sin, cos and "
                             f"the unknown functions).") from None
    return net


def _declared(arities, given, equation):
    """Function name -> its declaration for the builder: the arity, or a given function's dict."""
    if isinstance(given, str):
        given = [given]
    out = dict(arities)
    for stem in given:
        members = {n: int(n[len(stem) + 1:]) for n in arities
                   if n.startswith(f"{stem}_") and n[len(stem) + 1:].isdigit()}
        if stem in arities:
            out[stem] = {"arity": arities[stem], "known": True}
        elif members:
            out.update({n: {"arity": arities[n], "known": True, "family": stem, "index": k}
                        for n, k in members.items()})
        else:
            raise ParameterError(
                f"The 'given' parameter of equation_network names {stem!r}, which is neither a "
                f"function of the equation {equation} nor the stem of its functions {stem}_0, "
                f"{stem}_1, ... . Got {list(given)!r}; the functions are {', '.join(sorted(arities))}.")
    return out


def _as_neurons(side, variables):
    """``side`` with each power whose exponent holds a variable written exp(exponent log(base)).

    A network raises to a variable power through exp and log neurons
    (F(x)^n = exp(n log F(x))), as a network built neuron by neuron states it.
    """
    names = set(variables)

    def variable_power(e):
        return isinstance(e, sympy.Pow) and any(s.name in names for s in e.exp.free_symbols)

    return side.replace(variable_power,
                        lambda e: sympy.exp(sympy.Mul(e.exp, sympy.log(e.base)), evaluate=False))
