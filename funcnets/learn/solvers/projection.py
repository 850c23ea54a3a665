"""Variable projection: models whose unknown constants multiply unknown functions.

Bisymmetry leaves ``z = f^-1(a (a f(x) + b f(y) + c) + b (a f(u) + b f(v) + c) + c)``:
the constants ``a``, ``b`` multiply values of the unknown ``f``, so the
residual ``f(z) - a^2 f(x) - a b f(y) - a b f(u) - b^2 f(v) - c (1 + a + b)``
is not linear in the unknowns.  For *fixed* ``(a, b)`` it is: the remaining
unknowns (the coefficients of ``f`` and the constant ``c``) solve a linear
least-squares problem under the Step-4 constraints ``C theta = d``.
:func:`fit_projected` optimizes the projected constants ``P`` (here
``(a, b)``) on the residual that the linear solve leaves (the *variable
projection* of Golub and Pereyra, on the loop of
:mod:`~funcnets.learn.solvers.nonlinear` that every nonlinear learner runs), from
several starting points, and keeps the linear unknowns of the best ``P``:
the result is an ordinary :class:`~funcnets.learn.fitted.FittedNetwork` of
the model with ``P`` substituted (:class:`ProjectedFittedNetwork` also
answers ``coefficients("a")``).  The system is a polynomial in ``P``; it is
assembled once per node of a small interpolation grid in ``P`` and
interpolated (exactly) at every evaluation.

Constants inside known functions are projected the same way when none
multiplies an unknown function (or fixing those leaves the model
nonlinear): the fewest of them, at most :data:`MAX_PROJECTED`, whose fixing
leaves a model the linear path takes -- d'Alembert's frequency in
``cos(a (x + y)) + cos(a (x - y))`` (nothing linear is left), Levi-Civita's
exponents in ``c_1 exp(l_1 u) + c_2 exp(l_2 u)``, the GEV shape ``r`` in
``exp(-n (c + d x)^r)``.  Where relabelling the projected constants fits
the same (Levi-Civita's pairs), the ascending representative is reported.
The system is then no polynomial in ``P`` and is assembled per evaluation.

The criterion is the one of the linear path for an unknown outer function:
the residual in the coordinate of ``f`` (``f(z) - ...``), with the gauge of
``f`` fixed by the step's constraints; the errors reported are those of the
predictions ``z`` in the outputs' own units.  For a known outer function
``g`` undone (``((-log z) / n)^(1/r) = c + d x``) the linearised
coordinate depends on ``P`` (every row tends to 1 as r -> -inf, a perfect
and empty fit), so its rows are weighted by ``g'(g^-1(z))`` (the errors in
``z`` to first order), each end is polished with the errors in ``z``
itself (the linear unknowns refined there as
:func:`~funcnets.learn.solvers.nonlinear.refine` does, a wall where the
model is not finite), and the fit at the best ``P`` is refined so.

What is checked, so that no wrong answer comes back silently:

- *sign*: when ``P`` and ``-P`` leave the same residual (bisymmetry: the
  composed output fixes ``(a, b)`` only up to a common sign, since ``a^2``,
  ``a b`` and ``b^2`` are what it sees), the coefficients are those of the
  representative with the first projected constant > 0 and
  ``diagnostics["projected"]["sign"]`` says so (only starts with that sign
  are tried); the other representative is fitted too, and an original
  function that differs between them (bisymmetry's operator) is one of the
  fit's :attr:`~funcnets.learn.fitted.FittedNetwork.choices`: ``function``
  refuses it, listing both, until ``values={"a": v}`` picks one;
- *one sign*: when changing the sign of one projected constant alone leaves
  the residual (the frequency beta of exp(alpha u) (c cos(beta u) + d sin(beta u)),
  whose d changes sign with it), the positive one is reported and
  ``diagnostics["projected"]["signs"]`` says so: the function is the same;
- *pins*: a constraint that fixes a projected constant to a number
  (``c - 1``; weighted Pexider's Step 4 ``c = 1``) is substituted before the
  fit (:func:`pins`), and what is left is fitted by the general least-squares
  learner (or by this one, while projected constants are left);
- *identifiability*: the Jacobian of the projected residual (Kaufman's)
  with a singular value below 1e-8 of what moving ``P`` alone changes means
  the linear unknowns undo that change, so the data do not determine ``P``
  (FitError);
- *several minima*: distinct starting points that end at different ``P``
  with the same cost (FitError naming them);
- *degenerate terms*: a projected constant that comes out 0 removes the
  functions it multiplies (FitError; the theorems require it nonzero);
- *monotonicity*: the model's inverse ``f^-1`` must exist on the data
  (FitError naming where ``f`` turns).

``fn.fit`` hands such a model to the learner :class:`VariableProjection`
(as :func:`fit_projected` does).

Examples
--------
>>> import numpy as np, funcnets as fn
>>> from funcnets.bases import Polynomial
>>> from funcnets.simplify.bisymmetry import Bisymmetry
>>> result = fn.simplify(Bisymmetry.examples()[0])
>>> projected_constants(result)
('a', 'b')
>>> rng = np.random.default_rng(0)
>>> x, y, u, v = rng.uniform(0.1, 1.0, (4, 300))
>>> F = lambda p, q: np.sqrt(0.3 * p**2 + 0.5 * q**2 + 0.1)
>>> data = {"x": x, "y": y, "u": u, "v": v, "z": F(F(x, y), F(u, v))}
>>> fitted = fn.fit(result, data, bases=Polynomial(2))
>>> [round(float(fitted.coefficients(k)), 8) for k in ("a", "b")]
[0.3, 0.5]
>>> bool(abs(fitted.function("F", values={"a": 0.3})(0.5, 0.7) - F(0.5, 0.7)) < 1e-8)
True
"""

import dataclasses
import itertools

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ...errors import DataError, FitError, ParameterError, SingularSystemError
from ...network.families import Member
from ...network.functions import base_name
from ..fitted import FittedNetwork
from .learners import GeneralLeastSquares, Learner
from ..form.linear_form import LinearForm, _merge_gauge, relation_residual
from ..form.context import Context
from .nonlinear import UNDEFINED, _OutputPart, eliminate, in_own_units, minimize, projected_jacobian, \
    refine, walled
from .problem import check_problem, with_uniqueness
from ..form.spec import ModelSpec
from .._null_space import dense, null_space
from ..solution import found_once

__all__ = ["VariableProjection", "projected_constants", "fit_projected", "ProjectedFittedNetwork", "STARTS"]

#: Starting values tried for each projected constant (all combinations, at most 3 constants).
STARTS = (-1.5, -0.5, 0.5, 1.5)
#: Largest number of projected constants (the starting grid has len(STARTS)**k points).
MAX_PROJECTED = 3
#: Relative singular value of the projected Jacobian below which P is not determined.
IDENTIFIABLE = 1e-8
#: Largest interpolation table of the system in P (entries); larger problems assemble per evaluation.
TABLE_LIMIT = 50_000_000


def projected_constants(model):
    """The constants to project out, in the spec's order, or None.

    They are the unknown constants that multiply an unknown function (in the
    expanded output expressions).  None when there are none, or when fixing
    them still leaves a term nonlinear in the unknowns (a product of two other
    constants, or of another constant and a function).

    >>> import sympy
    >>> x, y = sympy.symbols("x y")
    >>> f = sympy.Function("f")
    >>> a, b, c = sympy.symbols("a b c")
    >>> spec = ModelSpec.from_expressions({"z": a * f(x) + b * f(y) + c}, inputs=["x", "y"])
    >>> projected_constants(spec)
    ('a', 'b')
    >>> projected_constants(ModelSpec.from_expressions({"z": f(x) + c}, inputs=["x"])) is None
    True
    >>> w = sympy.Symbol("w")
    >>> projected_constants(ModelSpec.from_expressions({"z": c * (x + w * y) + b}, inputs=["x", "y"]))
    ('w',)
    """
    spec = model if isinstance(model, ModelSpec) else ModelSpec.coerce(model)
    return found_once(spec, "_projected", _projected_constants)


def _projected_constants(spec):
    if not spec.constants:
        return None
    found, products = _multipliers(spec)
    if not found:
        # no constant multiplies a function, but constants may multiply each other (Pexider
        # with an unknown weight: c (a + w b) + d): project the first one that leaves it linear
        tied = set().union(*(k for k, _ in products if len(k) > 1))
        order = [c for c in reversed(spec.constants) if c in tied] if tied else []
        found = next(({c} for c in order if _linear_without({c}, products)), set())
    if not found or len(found) > MAX_PROJECTED or not _linear_without(found, products):
        return _inside_known_functions(spec)
    return tuple(c for c in spec.constants if c in found)


def _multipliers(spec):
    """``(the constants that multiply an unknown function, every product as (constants, unknowns))``."""
    found, products = set(), []
    for expr in spec.expressions.values():
        for mul in _products(sympy.expand(expr)):
            consts, unknowns = _factors(mul, spec.is_constant, spec.unknown)
            if consts and unknowns:
                found |= set(consts)
            products.append((consts, unknowns))
    return found, products


def _inside_known_functions(spec):
    """The fewest constants that sit inside known functions (cos(a x), exp(l u), (c + d x)^r,
    x**r) whose fixing leaves a model the linear path takes, or None.

    Tried by increasing size, in the spec's order, each by building the linear form of the
    spec with those constants :func:`lifted` to inputs (as :class:`_Projection` does).
    """
    inner = set()
    for expr in spec.expressions.values():
        for node in sympy.preorder_traversal(expr):
            if isinstance(node, sympy.Function) and not isinstance(node, AppliedUndef):
                args = node.args[2:] if isinstance(node, Member) else node.args  # (f_i(s): s, not f and i)
                inner |= {s.name for a in args for s in a.free_symbols}
            elif isinstance(node, sympy.Pow) and not node.exp.is_number:  # x**r: r
                inner |= {s.name for s in node.exp.free_symbols}
    inner -= set(spec.inputs)
    candidates = [c for c in spec.constants if c in inner] if inner else []  # (a tensor's M N names: not walked)
    if not candidates or _linear(spec):  # the linear path takes it as it is (d exp(c (x + y)))
        return None
    for size in range(1, min(len(candidates), MAX_PROJECTED) + 1):
        for names in itertools.combinations(candidates, size):
            if _linear(lifted(spec, names)):
                return names
    return None


def lifted(spec, names):
    """``spec`` with the projected constants ``names`` as inputs: their values are data while the
    linear unknowns are solved (:class:`_Projection`)."""
    return dataclasses.replace(spec, inputs=tuple(spec.inputs) + tuple(names),
                               constants=tuple(c for c in spec.constants if c not in names))


def _linear(spec):
    """True when the linear path builds a linear form of ``spec``."""
    try:
        LinearForm(spec, None)
    except FitError:
        return False
    return True


def _linear_without(projected, products):
    """True when every product is linear in the unknowns once the constants ``projected`` are fixed."""
    return all(len([c for c in consts if c not in projected]) + (1 if unknowns else 0) <= 1
               for consts, unknowns in products)


def _products(expr):
    """Every product node of ``expr`` (nested ones too), and lone factors as one-factor products."""
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, sympy.Mul):
            yield node
        elif isinstance(node, sympy.Add):
            for term in node.args:
                if not isinstance(term, sympy.Mul):
                    yield sympy.Mul(term, evaluate=False)


def _factors(mul, is_constant, unknown):
    """``(constant names with multiplicity, unknown applications)`` among the factors of ``mul``;
    ``is_constant(name)`` tells a constant's name (asked only of symbols that are factors)."""
    consts, unknowns = [], []
    for factor in mul.args if isinstance(mul, sympy.Mul) else (mul,):
        base, power = factor.as_base_exp()
        if isinstance(base, sympy.Symbol) and is_constant(base.name):
            consts += [base.name] * (int(power) if power.is_Integer and power > 0 else 2)
        elif isinstance(base, AppliedUndef) and base_name(base.func.__name__) in unknown:
            unknowns.append(base)
    return consts, unknowns


def fit_projected(model, data, bases, method="lstsq", penalty=None, constraints=None, weights=None,
                  starts=None, max_nfev=200):
    """Fit a model whose constants multiply unknown functions, by variable projection.

    Parameters
    ----------
    model : Simplification, Network or ModelSpec
        A model with projected constants (:func:`projected_constants`), such
        as what ``bisymmetry`` leaves.
    data : dict
        Input and output name -> 1-D array.
    bases : Basis or dict
        As for :func:`funcnets.fit`.
    method, penalty
        Only ``"lstsq"`` without penalty (the projection is a least-squares
        construction); others are refused with the next step.
    constraints : list or dict, optional
        As for :func:`funcnets.fit` (the Step-4 gauge by default).
    weights : array, optional
        Nonnegative per-sample weights.
    starts : sequence of tuples, optional
        Starting values of the projected constants (default: every
        combination of :data:`STARTS`; only those with a positive first
        constant when ``P`` and ``-P`` fit the same).
    max_nfev : int
        Largest number of residual evaluations per start.

    Returns
    -------
    ProjectedFittedNetwork
    """
    spec = ModelSpec.coerce(with_uniqueness(model))
    if projected_constants(spec) is None:
        raise FitError(
            f"fit_projected needs a model whose unknown constants multiply unknown functions or "
            f"stand inside known functions (at most {MAX_PROJECTED} of them), linear once those "
            f"constants are fixed (what bisymmetry or d'Alembert's equation leave); '{spec.name}' "
            "is not of that form. Fit it with fn.fit.")
    problem = check_problem(spec, data, bases, method, penalty, constraints, weights)
    return VariableProjection(starts, max_nfev).fit(problem)


class VariableProjection(Learner):
    """Constants that multiply unknown functions (or stand inside known ones), by variable projection
    (Golub and Pereyra).

    Matches a model with projected constants (:func:`projected_constants`,
    what ``bisymmetry`` and weighted Pexider leave); it refuses other methods
    than least squares and a penalty, naming why.  A constraint that pins a
    projected constant is substituted first; a model left without projected
    constants is then linear and solved by
    :class:`~funcnets.learn.learners.GeneralLeastSquares` on the same checked data --
    or on the same chunk source: such a model streams (weighted Pexider), while
    projected constants left free need the rows in memory (:meth:`refuse_streamed`).
    """

    name = "variable_projection"

    def __init__(self, starts=None, max_nfev=200):
        self.starts, self.max_nfev = starts, max_nfev

    def matches(self, problem):
        return projected_constants(problem.spec) is not None

    def refuse_streamed(self, problem):
        """A model linear once its pins are substituted streams (weighted Pexider's ``c = 1``);
        one that keeps projected constants needs its rows (module docstring)."""
        names, rest, _ = _pinned_problem(problem)
        left = names if rest is None else projected_constants(rest.spec)
        if left:
            raise DataError(
                f"'{problem.name}' is learned by variable projection (its constants {', '.join(left)} "
                "multiply unknown functions and are left free by its constraints), which needs its "
                "data in memory: every trial value of those constants re-solves the linear unknowns "
                "on all rows. Pass a dict of numpy arrays (read the chunks and concatenate them), or, "
                f"where their values are known, pin them with constraints (such as '{left[0]} - "
                "<value>') so that the rest is linear and streams.")

    def fit(self, problem, source=None):
        spec, bases, constraints, weights = problem.spec, problem.bases, problem.constraints, problem.weights
        names, rest, pinned = _pinned_problem(problem)
        if rest is not None:  # a constraint fixes a projected constant: substitute it, fit the rest
            learner = VariableProjection() if self.matches(rest) else GeneralLeastSquares()
            return _with_pinned(learner.fit(rest, source), spec, pinned)
        return self._project(spec, names, problem.data, problem.vector, bases, constraints, weights)

    def _project(self, spec, names, checked, vector, bases, constraints, weights):
        starts, max_nfev = self.starts, self.max_nfev
        if any(vector.values()):
            raise DataError(
                f"The outputs of '{spec.name}' must be 1-D for a fit by variable projection (its "
                f"constants {', '.join(names)} multiply unknown functions). Got "
                f"{ {k: checked[k].shape for k, v in vector.items() if v} }; fit one column at a time.")
        projection = _Projection(spec, names, checked, bases, constraints, weights)
        best, sign = projection.solve(_starts(starts, names), max_nfev)
        coef, rank = projection.coefficients(best)
        form = LinearForm(_substituted(spec, names, best), constraints)
        form.attach_bases(bases, checked)
        values = dict(zip(names, map(float, best)))
        info = {"constants": values, "sign": sign, "starts": projection.n_starts, "nfev": projection.nfev,
                "cost": projection.cost, "singular_values": projection.singular_values}
        if projection.flips:  # each alone: no other operator to offer (the function is the same)
            flipped = [names[i] for i in projection.flips]
            info["signs"] = f"{', '.join(flipped)} and the negative of each alone fit the same; > 0 chosen"
        diagnostics = {"method": "lstsq", "solver": "variable projection", "rank": rank,
                       "condition": projection.condition,
                       "n_coefficients": form.n_columns, "n_free": projection.free.shape[1],
                       "n_constraints": len(projection.rows), "n_equations": projection.n_rows,
                       "rss": [2.0 * projection.cost], "gauge": form.resolved_gauge(checked) if form.gauge else {},
                       "projected": info}
        fitted = refine(ProjectedFittedNetwork(form, coef[:, None], diagnostics, spec, values), checked, weights)
        _check_predictions(fitted, checked, names, best)
        if sign != "determined":  # -P fits as well: the other operator is offered, never hidden
            other_coef, _ = projection.coefficients(-best)
            other_form = LinearForm(_substituted(spec, names, -best), constraints)
            other_form.attach_bases(bases, checked)
            other_info = {**info, "constants": {k: -v for k, v in values.items()}}
            other = refine(ProjectedFittedNetwork(other_form, other_coef[:, None],
                                                  {**diagnostics, "projected": other_info}, spec,
                                                  other_info["constants"]), checked, weights)
            _check_predictions(other, checked, names, -best)
            fitted.choices = (names[0], [(values[names[0]], fitted), (-values[names[0]], other)])
            info["alternatives"] = [other_info["constants"]]
        return fitted


def pins(spec, names, constraints):
    """The constraints that fix a projected constant to a number, solved: ``({name: value}, kept)``.

    A relation in constants alone that holds exactly one projected constant
    (``c - 1``, ``2*a == 1``) *pins* it: the constant is substituted before
    the fit, so that it is no longer projected (a model linear once it is
    fixed is then fitted linearly).  Step 4's pins (weighted Pexider's
    ``c = 1``) are used when the user passes no list of equations; a list
    replaces them, as it replaces Step 4's other constraints here.  ``kept``
    is ``(Step 4 relations to drop from the spec, the user's constraints
    left)``.  Any other relation that names a projected constant is refused:
    the projection cannot impose it.
    """
    user = isinstance(constraints, (list, tuple))
    gauge, extra = _merge_gauge(spec, constraints)
    pinned, drop, left = {}, [], []
    relations = [(r, False) for r in extra] + [(r, True) for r in spec.constraints]
    for rel, auto in relations:
        expr = relation_residual(rel, gauge)
        held = sorted((s.name for s in expr.free_symbols if s.name in names))
        if not held or (auto and user):  # Step 4's pins give way to the user's list
            left.append(rel) if not auto else drop.append(rel) if held else None
            continue
        name = held[0]
        solved = sympy.solve(expr, sympy.Symbol(name)) if len(held) == 1 and not expr.atoms(
            AppliedUndef) and expr.free_symbols == {sympy.Symbol(name)} else []
        if len(solved) != 1 or not solved[0].is_real:
            raise FitError(
                f"The constraint {rel} of '{spec.name}' names the constant(s) {', '.join(held)}, "
                f"which are found by variable projection ({', '.join(names)} multiply unknown "
                "functions): a constraint can only fix one of them to a number (such as "
                f"'{name} - 1'). Rewrite it, or constrain the other unknowns.")
        pinned[name] = float(solved[0])
        drop.append(rel) if auto else None
    return pinned, (drop, left if user else constraints)


def _pinned_problem(problem):
    """``(names, problem, pinned)``: the projected constants (the method checked for them), the
    problem with those its constraints pin substituted (:func:`pins`), or None when they pin none."""
    names = projected_constants(problem.spec)
    _check_method(problem.spec, names, problem.method, problem.penalty)
    pinned, kept = pins(problem.spec, names, problem.constraints)
    if not (pinned or kept[0]):
        return names, None, pinned
    spec = _substituted(problem.spec, tuple(pinned), tuple(pinned.values()), drop=kept[0])
    return names, problem.derive(spec=spec, constraints=kept[1]), pinned


def _with_pinned(fitted, spec, pinned):
    """``fitted`` (of the model with ``pinned`` substituted) answering for the pinned constants too."""
    if isinstance(fitted, ProjectedFittedNetwork):
        for fit in [fitted] + [f for _, f in (fitted.choices or (None, []))[1] if f is not fitted]:
            fit.projected.update(pinned)
            fit.projected_spec = spec
            fit.diagnostics["projected"]["pinned"] = dict(pinned)
        return fitted
    out = ProjectedFittedNetwork(fitted._form, fitted._coef, {**fitted.diagnostics, "pinned": dict(pinned)},
                                 spec, pinned)
    out.vector_outputs = dict(fitted.vector_outputs)
    out.training_errors = fitted.training_errors
    return out


def _check_method(spec, names, method, penalty):
    listed = ", ".join(names)
    if method != "lstsq":
        raise ParameterError(
            f"The 'method' parameter of fit must be 'lstsq' for '{spec.name}': its constants "
            f"{listed} multiply unknown functions and are found by variable projection, a "
            f"least-squares construction. Got {method!r} instead.")
    if penalty is not None:
        raise ParameterError(
            f"The 'penalty' parameter of fit must be None for '{spec.name}': its constants "
            f"{listed} are found by variable projection, which is not penalized. Fit without "
            f"a penalty and choose the basis size with fn.select. Got {penalty!r} instead.")


def _starts(starts, names):
    if starts is None:
        return [np.array(p, dtype=float) for p in itertools.product(STARTS, repeat=len(names))]
    points = [np.asarray(p, dtype=float).ravel() for p in starts]
    if not points or any(p.shape != (len(names),) or not np.all(np.isfinite(p)) for p in points):
        raise ParameterError(
            f"The 'starts' parameter of fit_projected must list finite points of {len(names)} "
            f"values ({', '.join(names)}). Got {starts!r} instead."[:300])
    return points


class _Projection:
    """The residual left by the linear unknowns for fixed projected constants ``P``."""

    def __init__(self, spec, names, data, bases, constraints, weights):
        self.names, self.spec = names, spec
        self.n = len(data[spec.inputs[0]])
        # the lifted constants at a generic point while the forms are built: Step 4 finds the
        # gauge on these rows, and at a special one (all 1) c_1 exp(l_1 u) + c_2 exp(l_2 u)
        # would read as one column twice and get a constraint (c_1 = 0) the model does not have
        self.data = {**data, **{p: np.full(self.n, v) for p, v in zip(names, _generic(len(names)))}}
        self.form = LinearForm(lifted(spec, names), constraints)
        self.form.attach_bases(bases, self.data)
        C, d = self.form.constraint_system(self.data, weights)
        C, d = dense(C), np.asarray(d, dtype=float).ravel()
        # the user's constraints replace Step 4's (they fix the same freedom); else Step 4's all
        user = [k for k, auto in enumerate(self.form.automatic) if not auto]
        self.rows = user or list(range(len(C)))
        C, d = C[self.rows], d[self.rows]
        base, free, _ = null_space(C, d, self.form.n_columns, 1)  # ConstraintError where they contradict
        self.base, self.free = base[:, 0], np.eye(self.form.n_columns) if free is None else free
        self.n_rows = self.n * len(spec.outputs)
        self.root = 1.0 if weights is None else np.sqrt(np.tile(weights, len(spec.outputs)))
        self.weights = weights
        # an output learned through its inverted outer function g (exp(-n (c + d x)^r) as
        # ((-log z) / n)^(1/r) = c + d x): the linearised coordinate shrinks with P (r -> -inf
        # makes every row 1, a perfect and empty fit), so its rows are weighted by g'(g^-1(z))
        # (the errors in z's units to first order; exact data fit either way), and the ends
        # are polished in z's own units (:meth:`_in_own_units`)
        self.outer = any(o.transform is not None for o in self.form.outputs)
        self.nfev, self.n_starts = 0, 0
        self.table = None
        self.table = _Table.build(self, _degrees(spec, names))
        if not np.any(self._system(np.ones(len(names)))[1]):
            raise FitError(
                f"Every equation of '{spec.name}' reads (linear combination of unknowns) = 0 and "
                f"the {len(self.rows)} constraint(s) used do not fix the scale, so the zero "
                "solution fits trivially. Keep Step 4's constraints (constraints=None) or add one "
                "that fixes the scale, such as 'f(x1) - 1' with a point x1 of your choice.")

    def _assemble(self, P):
        """The linear system ``(A, b)`` of the unknowns for the projected constants ``P``."""
        if self.table is not None:
            weights = self.table.weights(P)
            return np.tensordot(weights, self.table.A, 1), np.tensordot(weights, self.table.b, 1)
        self._lift(P)
        A, b = self.form.assemble(self.data)
        return dense(A), np.asarray(b, dtype=float)[:, 0]

    def _system(self, P):
        """``(M, rhs)``: the weighted design on the free directions and its right-hand side."""
        A, b = self._assemble(P)
        root = self._root(P)
        rhs = root * (b - A @ self.base)
        M = (root * A.T).T @ self.free if np.ndim(root) else A @ self.free
        return M, rhs

    def _root(self, P):
        """The row weights at ``P``: the samples' (square roots), times the slope of each output's
        outer function at the data's own linearised value where it has one."""
        if not self.outer:
            return self.root
        self._lift(P)
        ctx = Context(self.form, self.data, self.n)
        slopes = []
        for output in self.form.outputs:
            if output.transform is None:
                slopes.append(np.ones(self.n))
                continue
            sign = self.form.signs.get(output.name, 1)
            z = np.asarray(self.data[output.name], dtype=float)[:, None]
            inside = output.transform.invert(z, ctx.value, sign, output.name)[:, 0]
            slopes.append(np.abs(output.transform.derivative(inside, ctx.value, sign)))
        return self.root * np.concatenate(slopes)

    def _lift(self, P):
        for name, value in zip(self.names, P):
            self.data[name] = np.full(self.n, float(value))

    def residual(self, P):
        """The residual the linear unknowns leave at ``P`` (a wall where the model is not finite
        there, or an outer function not invertible: exp(log(-log(z)/n)/r) near r = 0)."""
        self.nfev += 1
        return walled(self._projected, self.n_rows)(P)

    def _projected(self, P):
        M, rhs = self._system(P)  # nothing linear left (cos(a (x + y)) + cos(a (x - y))): rhs itself
        return M @ eliminate(M, rhs)[0] - rhs

    def _in_own_units(self, P):
        """The residual in the outputs' own units at ``P``, the linear unknowns refined there
        from their (weighted) linear solve (:func:`~funcnets.learn.solvers.nonlinear.in_own_units`);
        a wall where the model is not finite at that start (or a slope on the way)."""
        def own(P):
            M, rhs = self._system(P)
            theta = self.base + self.free @ eliminate(M, rhs)[0]
            self._lift(P)
            parts = [_OutputPart(self.form, output, self.data, self.weights) for output in self.form.outputs]
            return in_own_units(parts, theta, self.free, tolerance=1e-12, max_nfev=100)[1].fun
        return walled(own, self.n_rows)(P)

    def coefficients(self, P):
        """The linear unknowns at ``P`` and the rank of their system on the free directions
        (all of them, or an error); ``condition`` keeps that system's condition number."""
        M, rhs = self._system(P)
        y, rank, sigma = eliminate(M, rhs)
        if rank < M.shape[1]:
            raise SingularSystemError(
                f"With {_point(self.names, P)} fixed, the linear unknowns of '{self.spec.name}' are "
                f"not determined: {M.shape[1] - rank} direction(s) stay free under the "
                f"{len(self.rows)} constraint(s) used. Keep Step 4's constraints (constraints=None) "
                "or pass constraints that fix every gauge freedom, or use a smaller basis.")
        self.condition = float(sigma[0] / sigma[-1]) if len(sigma) else 1.0
        return self.base + self.free @ y, rank

    def solve(self, starts, max_nfev):
        """The best ``P`` over the starts, after the checks of the module docstring."""
        probe = np.linspace(0.73, -0.41, len(self.names))  # a generic point
        costs = [c for c in (self._cost(probe), self._cost(-probe)) if not self._undefined(c)]
        scale = 2.0 * costs[0] if costs and costs[0] else 1.0
        # a wall on both sides says nothing of a symmetry ((c + d x)^r with r = +-0.73 and c + d x < 0)
        symmetric = len(costs) == 2 and _same(costs[0], costs[1], scale)
        if symmetric:  # P and -P fit the same: the starts with a negative first constant repeat
            starts = [p for p in starts if p[0] > 0] or starts
        # a constant whose sign alone changes nothing (beta in exp(alpha u) (c cos(beta u) + d sin(beta u)),
        # d changing sign): its positive representative, only starts with that sign
        self.flips = [] if symmetric or len(probe) < 2 else [
            i for i in range(len(probe)) if costs and _same(self._cost(_flipped(probe, [i])), costs[0], scale)]
        if self.flips:
            starts = [p for p in starts if all(p[i] > 0 for i in self.flips)] or starts
        ends = []
        for start in starts:
            report = minimize(self.residual, start, tolerance=1e-15, max_nfev=max_nfev)
            self.n_starts += 1
            if self.outer and np.all(np.isfinite(report.x)):  # polished in the outputs' own units
                report = minimize(self._in_own_units, report.x, tolerance=1e-12, max_nfev=max_nfev)
            if report.converged:
                ends.append((float(report.cost), report.x))
        if not ends:
            raise FitError(
                f"The variable projection of '{self.spec.name}' did not converge from any of "
                f"{len(starts)} starting points; check the data, or pass starts= to "
                "funcnets.learn.projection.fit_projected.")
        ends.sort(key=lambda e: e[0])
        cost, best = ends[0]
        if self._undefined(cost):
            raise FitError(
                f"The model '{self.spec.name}' is undefined (not finite) at every point the "
                f"variable projection reached, e.g. {_point(self.names, best)}; pass starts= to "
                "funcnets.learn.projection.fit_projected where it is defined.")
        symmetric = symmetric and _same(self._cost(-best), cost, scale)
        if symmetric and best[0] < 0:
            best = -best
        self.flips = [i for i in self.flips if _same(self._cost(_flipped(best, [i])), cost, scale)]
        best = self._folded(best)
        self.permutable = len(best) > 1 and all(
            _same(self._cost(probe[list(order)]), self._cost(probe), scale)
            for order in itertools.permutations(range(len(best))))
        if self.permutable:  # relabelling the constants fits the same: the ascending representative
            best = np.sort(best)
        self._check_nonzero(best)
        self.coefficients(best)  # the linear unknowns are determined there (else the gauge is open)
        self._check_identifiable(best)
        self._check_unique(ends, cost, best, symmetric, scale)
        self.cost = cost
        return best, (f"{self.names} and their negatives fit the same; {self.names[0]} > 0 chosen"
                      if symmetric else "determined")

    def _folded(self, P):
        """``P`` with the constants of :attr:`flips` (whose sign alone fits the same) made positive."""
        return _flipped(P, [i for i in self.flips if P[i] < 0])

    def _undefined(self, cost):
        """True for the cost of a point where the model is not finite (the wall of :meth:`residual`)."""
        return cost >= 0.5 * self.n_rows * UNDEFINED**2 * 1e-3

    def _cost(self, P):
        return 0.5 * float(np.sum(self.residual(P) ** 2))

    def _unprojected(self, P):
        """``d(A theta - b)/dP`` at ``P`` with the linear unknowns held: what ``P`` alone moves
        (through the design and through the right-hand side: ``z = c y + c h(x)``)."""
        theta, _ = self.coefficients(P)
        columns = []
        for i in range(len(P)):
            h = 1e-6 * max(1.0, abs(float(P[i])))
            step = np.zeros(len(P))
            step[i] = h
            ends = []
            for sign in (1.0, -1.0):
                A, b = self._assemble(P + sign * step)
                ends.append(self._root(P + sign * step) * (A @ theta - b))
            columns.append((ends[0] - ends[1]) / (2 * h))
        return np.column_stack(columns)

    def _check_identifiable(self, best):
        """What moving ``P`` changes once the linear unknowns have adapted (Kaufman's Jacobian
        of the projected residual), against what it changes with them held."""
        D = self._unprojected(best)
        sigma = np.linalg.svd(projected_jacobian(self._system(best)[0], D), compute_uv=False)
        self.singular_values = sigma.tolist()
        if sigma[-1] <= IDENTIFIABLE * max(float(np.linalg.norm(D, 2)), np.finfo(float).tiny):
            raise FitError(
                f"The data do not determine the constants {', '.join(self.names)} of "
                f"'{self.spec.name}' (singular values of the projected Jacobian "
                f"{np.array2string(sigma, precision=3)} at {_point(self.names, best)}, where moving "
                f"them alone changes the residual by {np.linalg.norm(D, 2):.3g}): they trade "
                "off against the other unknowns (the scale of the functions they multiply, or "
                "two terms that coincide or vanish, as where the data follow another branch of "
                "the theorem's general solution). Fix one with a "
                "constraint, or simplify the network first (fn.simplify) so that Step 4 fixes it.")

    def _check_unique(self, ends, cost, best, symmetric, scale):
        for other_cost, other in ends[1:]:
            if not _same(other_cost, cost, scale):
                break
            candidates = (other, -other) if symmetric else (other,)
            candidates = tuple(self._folded(c) for c in candidates)
            if self.permutable:
                candidates = tuple(np.sort(c) for c in candidates)
            if not any(np.allclose(c, best, rtol=1e-6, atol=1e-9) for c in candidates):
                raise FitError(
                    f"The variable projection of '{self.spec.name}' ends at two different "
                    f"points with the same cost: {_point(self.names, best)} and "
                    f"{_point(self.names, other)}. The data do not single out the constants; "
                    "add data over a wider range or use a smaller basis.")

    def _check_nonzero(self, best):
        """A constant that multiplies unknown functions must not be 0; one inside a known function
        may be (Levi-Civita's c_2 exp(0 u), a constant term)."""
        tiny = 1e-8 * max(1.0, float(np.max(np.abs(best))))
        multipliers, _ = _multipliers(self.spec)
        zero = [n for n, v in zip(self.names, best) if abs(v) <= tiny and n in multipliers]
        if zero:
            raise FitError(
                f"The fitted constant(s) {', '.join(zero)} of '{self.spec.name}' are 0 "
                f"({_point(self.names, best)}): the functions they multiply drop out, against "
                "the conditions of the theorem (they must be nonzero). The data do not follow "
                "the model; check the network and the data.")


class _Table:
    """``A(P)``, ``b(P)`` interpolated from their values at the nodes of a tensor grid in ``P``.

    The system is a polynomial in the projected constants (per-constant
    degree ``d``), so Lagrange interpolation on ``d + 1`` nodes per constant
    reproduces it; one assembly per node replaces one per evaluation.
    """

    def __init__(self, nodes, A, b):
        self.nodes, self.A, self.b = nodes, A, b

    @classmethod
    def build(cls, problem, degrees):
        """The table for ``problem``, or None when too large or not reproduced at a test point."""
        nodes = [np.linspace(-1.0, 1.0, d + 1) for d in degrees]
        grid = list(itertools.product(*nodes))
        if len(grid) * problem.n_rows * problem.form.n_columns > TABLE_LIMIT:
            return None
        test = np.linspace(0.37, -0.61, len(degrees))  # not a node
        try:  # problem.table is still None: direct assemblies
            with np.errstate(all="ignore"):
                systems = [problem._assemble(np.array(P)) for P in grid]
                exact = problem._assemble(test)
        except (FitError, DataError):  # a node where the system is undefined (a constant in 1/a)
            return None
        table = cls(nodes, np.stack([A for A, _ in systems]), np.stack([b for _, b in systems]))
        guess = (np.tensordot(table.weights(test), table.A, 1), np.tensordot(table.weights(test), table.b, 1))
        for got, want in zip(guess, exact):
            if not np.allclose(got, want, rtol=1e-10, atol=1e-10 * max(1.0, float(np.abs(want).max(initial=0.0)))):
                return None
        return table

    def weights(self, P):
        """The tensor Lagrange weights of the grid nodes at ``P`` (in ``itertools.product`` order)."""
        factors = []
        for t, p in zip(self.nodes, P):  # (scalar loops: faster than numpy's calls on a few nodes)
            ell = np.ones(len(t))
            for m in range(len(t)):
                for l in range(len(t)):
                    if l != m:
                        ell[m] *= (p - t[l]) / (t[m] - t[l])
            factors.append(ell)
        out = factors[0]
        for ell in factors[1:]:
            out = np.multiply.outer(out, ell).ravel()
        return out


def _degrees(spec, names):
    """The largest power (at least 1) of each projected constant in the expanded outputs; a
    constant that also sits inside a function is caught by the table's test point."""
    _, products = _multipliers(spec)
    return [max([1] + [consts.count(name) for consts, _ in products]) for name in names]


def _generic(k):
    """``k`` distinct positive values of the projected constants, none special (0, 1, equal)."""
    return np.linspace(0.73, 1.37, k)


def _flipped(P, indices):
    """``P`` with the signs of the constants at ``indices`` changed."""
    out = np.array(P, dtype=float)
    out[list(indices)] *= -1
    return out


def _same(a, b, scale):
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b)) + 1e-24 * scale


def _point(names, values):
    return "(" + ", ".join(f"{n} = {float(v):.6g}" for n, v in zip(names, values)) + ")"


def _substituted(spec, names, values, drop=()):
    """The spec with the projected constants replaced by their numbers (and the constraints
    ``drop`` left out: the pins that fixed them)."""
    subs = {sympy.Symbol(n): sympy.Float(float(v)) for n, v in zip(names, values)}
    return dataclasses.replace(
        spec,
        expressions={k: e.xreplace(subs) for k, e in spec.expressions.items()},
        constants=tuple(c for c in spec.constants if c not in names),
        solutions={k: s.xreplace(subs) for k, s in spec.solutions.items()},
        constraints=tuple(r for r in spec.constraints if not any(r is d for d in drop)),
    )


def _check_predictions(fitted, data, names, best):
    """The model's inverse must exist on the training data (the theorem needs f monotone)."""
    try:
        fitted.training_errors = fitted.errors(data)
    except FitError as err:
        raise FitError(
            f"The fit of '{fitted.spec.name}' at {_point(names, best)} learned a function that "
            f"its outputs cannot be predicted from: {err}") from None


class ProjectedFittedNetwork(FittedNetwork):
    """A fit by variable projection: the model with its projected constants as numbers.

    ``coefficients(name)`` also answers for the projected constants;
    ``projected`` maps them to their values, ``projected_spec`` is the model
    before substitution, and ``diagnostics["projected"]`` holds the values,
    the sign convention, the number of starts and residual evaluations, the
    cost and the singular values of the projected Jacobian.  Saved to a file,
    it reloads as the substituted model (it predicts the same).
    """

    def __init__(self, form, coefficients, diagnostics, spec, values):
        super().__init__(form, coefficients, diagnostics, {o: False for o in spec.outputs})
        self.projected = dict(values)
        self.projected_spec = spec

    def coefficients(self, name):
        if name in self.projected:
            return np.float64(self.projected[name])
        return super().coefficients(name)
