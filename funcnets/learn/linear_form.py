"""From a model's expressions to a residual that is linear in the coefficients.

Castillo's learning step writes every unknown neural function as
``f(x) = sum_j a_j phi_j(x)`` (a :class:`~funcnets.bases.Basis`).  Whatever
the network, the quantities the data must satisfy are then *linear* in the
coefficients ``a_j`` and the unknown constants, provided each output is
either

- **explicit**: ``z = E`` with ``E`` linear in the unknown-function values
  and constants (``z = f(x) + g(y)``, ``z = sum_ij P_ij f_i(s) f*_j(t)``);
  residual ``E - z``; or
- **implicit**: ``u = k^-1(S)`` with ``k`` unknown and invertible and ``S``
  linear; applying ``k`` to both sides gives the residual ``S - k(u)``
  (``u = k^-1(p(x) + q(y) + r(z))`` -> ``p(x) + q(y) + r(z) - k(u) = 0``, and the
  associative model ``u = f^-1(f(x) + f(y) + f(w))`` -> ``f(x) + f(y) + f(w) - f(u)``).

Compositions ``f(f^-1(v))`` and ``f^-1(f(v))`` cancel first.  The Step 4
constraints (``Simplification.constraints`` with gauge values substituted)
become rows ``C a = d``.

:class:`LinearForm` keeps the linearized outputs (:class:`OutputForm`), the
column blocks (:class:`Block`, one per unknown function plus one for the
constants) and assembles the design matrix in row chunks, vectorized over the
samples: one ``design_matrix`` call per term and chunk, never a Python loop
over samples.

Examples
--------
>>> import numpy as np, sympy
>>> from funcnets.bases import Polynomial
>>> from funcnets.learn.spec import ModelSpec
>>> from funcnets.learn.linear_form import LinearForm
>>> x, y = sympy.symbols("x y")
>>> f, g = sympy.Function("f"), sympy.Function("g")
>>> spec = ModelSpec.from_expressions({"z": f(x) + 2 * g(y)}, inputs=["x", "y"])
>>> form = LinearForm(spec)
>>> form.outputs[0]
OutputForm(z = f(x) + 2*g(y), explicit)
>>> data = {"x": np.array([0.0, 1.0]), "y": np.array([1.0, 2.0]), "z": np.zeros(2)}
>>> form.attach_bases(Polynomial(1), data)
>>> A, b = form.assemble(data)
>>> A
array([[1., 0., 2., 2.],
       [1., 1., 2., 4.]])
"""

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import sympy
from sympy.core.function import AppliedUndef

from ..bases import Basis
from ..errors import DataError, FitError, ParameterError
from ..network.formula import parse_formula
from ..network.numeric import lambdify
from .outer import peel
from .spec import INVERSE_SUFFIX, ModelSpec
from .tensor_block import TensorBlock, product_pair

__all__ = ["Term", "LinearExpression", "OutputForm", "Block", "LinearForm", "linearize",
           "cancel_inverses", "CONSTANTS"]

#: Name of the block that holds the unknown constants.
CONSTANTS = "constants"
#: Rows per assembled chunk.
CHUNK_ROWS = 65536


@dataclass(frozen=True)
class Term:
    """``factor * f(argument)`` (``block`` = f) or ``factor * c`` (constants column ``column``)."""

    block: str
    column: int
    argument: object
    factor: object


@dataclass(frozen=True)
class LinearExpression:
    """``sum(terms) + offset``, with ``offset`` free of unknowns."""

    terms: tuple
    offset: object

    def sympy(self, constants):
        """The expression back in sympy form (for messages)."""
        parts = [t.factor * (sympy.Function(t.block)(t.argument) if t.block != CONSTANTS
                             else sympy.Symbol(constants[t.column])) for t in self.terms]
        return sympy.Add(*parts, self.offset)


@dataclass(frozen=True)
class OutputForm:
    """One output: ``output = inner`` (explicit), ``output = outer^-1(inner)`` (implicit), or
    ``output = g(inner)`` with ``g`` a known invertible function (``transform``, an
    :class:`~funcnets.learn.outer.OuterTransform`: the residual is ``inner - g^-1(output)``).

    ``composites`` maps the name of a new unknown function of one variable to the
    composition it stands for (``"f(h(x))"`` -> ``f(h(x))``).
    """

    name: str
    inner: LinearExpression
    outer: str | None
    expression: object
    transform: object = None
    composites: tuple = ()

    @property
    def explicit(self):
        """True when the output is the linear inside itself (no outer function to undo)."""
        return self.outer is None and self.transform is None

    def residual_terms(self):
        """Terms of the residual ``inner - output`` or ``inner - outer(output)``."""
        if self.outer is None:
            return self.inner.terms
        own = Term(self.outer, -1, sympy.Symbol(self.name), sympy.Integer(-1))
        return self.inner.terms + (own,)

    def __repr__(self):
        if self.transform is not None:
            kind = f"learned as {self.transform.describe(self.name)}"
        else:
            kind = "explicit" if self.outer is None else f"implicit in {self.outer}"
        return f"OutputForm({self.name} = {self.expression}, {kind})"


@dataclass
class Block:
    """Columns ``start .. start + size`` of the design matrix, owned by a function or the constants."""

    name: str
    start: int
    size: int
    basis: object = None

    @property
    def columns(self):
        return slice(self.start, self.start + self.size)


# -- symbolic manipulation --------------------------------------------------------
def cancel_inverses(expr, names):
    """Replace ``f(f^-1(v))`` and ``f^-1(f(v))`` by ``v`` for the functions in ``names``.

    >>> import sympy
    >>> f, finv = sympy.Function("f"), sympy.Function("f^-1")
    >>> x, y = sympy.symbols("x y")
    >>> cancel_inverses(finv(f(finv(f(x) + f(y))) + f(x)), {"f"})
    f^-1(2*f(x) + f(y))
    """
    inverse = {n + INVERSE_SUFFIX: n for n in names}
    forward = {n: n + INVERSE_SUFFIX for n in names}
    if not any(a.func.__name__ in inverse for a in expr.atoms(AppliedUndef)):
        return expr

    def rule(e):
        if isinstance(e, AppliedUndef) and len(e.args) == 1 and isinstance(e.args[0], AppliedUndef):
            outer, inner = e.func.__name__, e.args[0].func.__name__
            if forward.get(outer) == inner or inverse.get(outer) == inner:
                return e.args[0].args[0]
        return None

    def walk(e):
        if not e.args:
            return e
        e = e.func(*[walk(a) for a in e.args])
        while (r := rule(e)) is not None:
            e = r
        return e

    return walk(expr)


def _unknown_atoms(expr, unknown, constants):
    funcs = {a for a in expr.atoms(AppliedUndef) if a.func.__name__ in unknown}
    consts = {s for s in expr.free_symbols if s.name in constants}
    return funcs | consts


def linearize(expr, unknown, constants, where):
    """Split ``expr`` into ``sum(factor * unknown) + offset``, or raise FitError.

    ``unknown`` is the set of learned function names, ``constants`` the
    ordered unknown constants; ``where`` names the output for messages.

    >>> import sympy
    >>> f = sympy.Function("f")
    >>> x, y, c = sympy.symbols("x y c")
    >>> lin = linearize(y * f(x) + c + 3, {"f"}, ("c",), "z")
    >>> [(t.block, t.argument, t.factor) for t in lin.terms], lin.offset
    ([('constants', None, 1), ('f', x, y)], 3)
    """
    index = {name: k for k, name in enumerate(constants)}
    terms, offset = [], []
    for part in sympy.Add.make_args(expr):
        atoms = _unknown_atoms(part, unknown, constants)
        if not atoms:
            offset.append(part)
            continue
        simple = _split_product(part, atoms, unknown, constants)
        pairs = [simple] if simple is not None else _split_general(part, atoms, where)
        for atom, factor in pairs:
            terms.append(_term(atom, factor, unknown, constants, index, where))
    return LinearExpression(tuple(terms), sympy.Add(*offset))


@functools.lru_cache(maxsize=256)
def _output_form(name, expr, unknown, constants, model):
    """The :class:`OutputForm` of output ``name`` = ``expr`` (memoized: refits reuse it)."""
    expr = cancel_inverses(expr, unknown)
    outer = None
    if isinstance(expr, AppliedUndef) and expr.func.__name__.endswith(INVERSE_SUFFIX):
        base = expr.func.__name__[: -len(INVERSE_SUFFIX)]
        if base in unknown:
            outer, expr = base, expr.args[0]
    inverses = [a for a in expr.atoms(AppliedUndef) if a.func.__name__.endswith(INVERSE_SUFFIX)]
    if inverses:
        raise FitError(
            f"Output '{name}' of '{model}' uses {inverses[0]} inside its expression; the "
            "learner handles an inverse only as the outermost function (u = k^-1(...)). "
            "Simplify the network or restructure it."
        )
    whole = expr if outer is None else sympy.Function(outer + INVERSE_SUFFIX)(expr)
    expr, composites = reparameterize_composites(expr, unknown, constants)
    unknown = unknown | {c for c, _ in composites}
    transform = None
    try:
        inner = _linearize_cached(expr, unknown, constants, name)
    except FitError:
        peeled = None if outer is not None else peel(
            expr, unknown, constants, lambda e: _is_linear(e, unknown, constants, name))
        if peeled is None:
            raise
        try:
            inner = _linearize_cached(peeled[1], unknown, constants, name)
        except FitError:
            raise FitError(
                f"Output '{name}' of '{model}' is {whole}: its known outer function was undone "
                f"({peeled[0].describe(name)} = {peeled[1]}), but what it wraps is still not linear "
                "in the unknown functions and constants, so least squares cannot learn it.") from None
        transform = peeled[0]
    return OutputForm(name, inner, outer, whole, transform, composites)


def _is_linear(expr, unknown, constants, name):
    try:
        _linearize_cached(expr, unknown, constants, name)
    except FitError:
        return False
    return True


def reparameterize_composites(expr, unknown, constants):
    """Replace an unknown applied to an expression with unknowns by a new unknown of its input.

    ``f(h(x))`` with ``f`` and ``h`` unknown is any function of ``x`` (when its
    argument depends on the one input ``x``), learned as the new function
    ``"f(h(x))"``.  Returns the new expression and the pairs ``(name, composition)``.

    >>> import sympy
    >>> f, h, finv = sympy.Function("f"), sympy.Function("h"), sympy.Function("f^-1")
    >>> x, y = sympy.symbols("x y")
    >>> new, pairs = reparameterize_composites(f(h(x)) + f(y), {"f", "h"}, ())
    >>> new.atoms(sympy.core.function.AppliedUndef) == {f(y), sympy.Function("f(h(x))")(x)}, pairs
    (True, (('f(h(x))', f(h(x))),))
    """
    found = {}
    for app in sorted(expr.atoms(AppliedUndef), key=lambda a: len(str(a)), reverse=True):
        if app.func.__name__ not in unknown or len(app.args) != 1 or _is_inside(app, found):
            continue
        argument = app.args[0]
        inner = _unknown_atoms(argument, unknown, constants) | {
            a for a in argument.atoms(AppliedUndef) if a.func.__name__.endswith(INVERSE_SUFFIX)}
        variables = {v for v in argument.free_symbols if v.name not in constants}
        if inner and len(variables) == 1:
            found[app] = sympy.Function(str(app))(next(iter(variables)))
    if not found:
        return expr, ()
    return expr.xreplace(found), tuple((new.func.__name__, old) for old, new in found.items())


def _is_inside(app, found):
    return any(app != outer and app in outer.atoms(AppliedUndef) for outer in found)


@functools.lru_cache(maxsize=256)
def _linearize_cached(expr, unknown, constants, where):
    """:func:`linearize`, memoized: refitting a model (model selection, surfaces) reuses it."""
    return linearize(expr, unknown, constants, where)


def _split_product(part, atoms, unknown, constants):
    """``(atom, factor)`` when ``part`` is ``factor * atom`` with an unknown-free factor."""
    if len(atoms) != 1:
        return None
    atom = next(iter(atoms))
    if part == atom:
        return atom, sympy.Integer(1)
    if isinstance(part, sympy.Mul) and atom in part.args:
        rest = list(part.args)
        rest.remove(atom)
        factor = sympy.Mul(*rest)
        if not _unknown_atoms(factor, unknown, constants):
            return atom, factor
    return None


def _split_general(part, atoms, where):
    dummies = {a: sympy.Dummy() for a in atoms}
    linear = part.xreplace(dummies)
    zero = {d: 0 for d in dummies.values()}
    pairs = []
    for atom, d in dummies.items():
        factor = sympy.diff(linear, d)
        if factor.free_symbols & set(dummies.values()):
            raise FitError(_nonlinear_message(part, atoms, where))
        pairs.append((atom, factor.xreplace(zero)))
    rest = sympy.simplify(linear.xreplace(zero))
    if rest != 0:
        raise FitError(f"Internal error: the term {part} of output '{where}' left {rest}.")
    return pairs


def _nonlinear_message(part, atoms, where):
    """Why ``part`` is not linear: a product of unknowns, or a nonlinear function of them."""
    factors = [f for f in sympy.Mul.make_args(part) if f.atoms(AppliedUndef) & atoms
               or f.free_symbols & atoms]
    listed = ", ".join(sorted(map(str, atoms)))
    if len(factors) > 1 and all(isinstance(f, AppliedUndef) for f in factors):
        why = (f"the term {part} multiplies the unknowns {listed} together (a sum of products "
               "of unknown functions of two inputs, as aczel_bilinear leaves, is fitted by "
               "funcnets.learn.rank.fit_rank)")
    elif len(factors) > 1:
        why = f"the term {part} multiplies the unknowns {listed} together"
    else:
        head = factors[0].func.__name__ if factors and factors[0].args else str(part)
        why = f"the term {part} applies the nonlinear function {head} to the unknowns {listed}"
    return (f"The expression of output '{where}' is not linear in the unknowns: {why}. "
            "Learning needs outputs linear in the unknown functions and constants, of the form "
            "k^-1(linear) with k unknown, or a known invertible function (exp, log, a power, "
            "a constant factor) of something linear.")


def _term(atom, factor, unknown, constants, index, where):
    if isinstance(atom, sympy.Symbol):
        return Term(CONSTANTS, index[atom.name], None, factor)
    if len(atom.args) != 1:
        raise FitError(
            f"Output '{where}' uses the unknown function {atom.func.__name__} with "
            f"{len(atom.args)} arguments ({atom}). Only functions of one variable can be learned "
            "from a basis: simplify the network first (fn.simplify) or model it with "
            "functions of one variable."
        )
    argument = atom.args[0]
    inner = _unknown_atoms(argument, unknown, constants) | {
        a for a in argument.atoms(AppliedUndef) if a.func.__name__.endswith(INVERSE_SUFFIX)}
    if inner:
        raise FitError(
            f"Output '{where}' applies the unknown function {atom.func.__name__} to {argument}, "
            "which itself contains unknowns; that is not linear in the coefficients. Simplify "
            "the network or restructure it so that learned functions act on data."
        )
    return Term(atom.func.__name__, -1, argument, factor)


# -- the linear form -----------------------------------------------------------
class LinearForm:
    """The linearized residual of a :class:`~funcnets.learn.spec.ModelSpec`.

    Build it from a spec, then :meth:`attach_bases` (which fits the bases'
    domains on the data), then :meth:`assemble` the design matrix or
    :meth:`chunks` of it.  ``constraints`` (dict of gauge values, or a list of
    extra sympy relations) overrides the spec's suggestions.
    """

    def __init__(self, spec, constraints=None):
        self.spec = spec = ModelSpec.coerce(spec)
        self.unknown = set(spec.unknown)
        for name, arity in spec.unknown.items():
            if arity != 1 and _used(spec, name):
                raise FitError(
                    f"The unknown function '{name}' of '{spec.name}' has {arity} arguments; only "
                    "functions of one variable can be learned from a basis. Simplify the network "
                    "first (fn.simplify) so that it is expressed with functions of one variable."
                )
        self._outputs = None
        self._tensor = TensorBlock.find(spec)  # an indexed tensor product: no term per coefficient
        self.gauge, extra = _merge_gauge(spec, constraints)
        self.constraint_relations = tuple(spec.constraints) + tuple(extra)
        # Step 4's uniqueness constraints (and the composite gauge) are automatic: the solver
        # keeps one only where it removes a direction the data leave free (gauge_rows);
        # the user's own equations always hold.
        self.automatic = (True,) * len(spec.constraints) + (False,) * len(extra)
        self.conventional = {}
        if self._tensor is not None:
            self.functions = []
        else:
            used = [t.block for o in self.outputs for t in o.residual_terms() if t.block != CONSTANTS]
            composites = [c for o in self.outputs for c, _ in o.composites if c in used]
            self.functions = [n for n in spec.unknown if n in used] + list(dict.fromkeys(composites))
            self.unknown |= set(composites)
            self._tensor = self._find_tensor()
            if not isinstance(constraints, (list, tuple)):
                self._add_composite_gauge()
        self.blocks = []
        self.bases = {}
        self.given_bases = {}
        self._compiled = {}
        self._apps = None
        self.signs = {}

    def _add_composite_gauge(self):
        """Fix the level shared by ``f`` and a new function ``F = f(h(x))`` where the residual
        does not see it.

        ``f -> f + b`` with ``F -> F + k b`` leaves every residual unchanged when,
        output by output, the factors of the ``f`` terms add up to ``-k`` times
        those of the ``F`` terms (``f(y) + F(x) - f(u)``: k = -1).  Then
        ``f(x_c) = 0`` at a point ``x_c`` of its training range is added: the
        original network does not determine that level either (another ``h``
        compensates), and the predictions do not depend on it.
        """
        for output in self._outputs or ():
            for name, composition in output.composites:
                outer = composition.func.__name__
                if outer in self.functions and _shared_level(self._outputs, outer, name):
                    point = sympy.Symbol(_fresh_gauge_name(self.gauge, self.spec))
                    self.gauge[point.name] = None
                    rel = sympy.Eq(sympy.Function(outer)(point), 0)
                    self.constraint_relations += (rel,)
                    self.automatic += (True,)
                    self.conventional[outer] = (rel, name)

    @property
    def outputs(self):
        """The linearized outputs (:class:`OutputForm`), written out term by term on first use.

        A tensor-product model never needs them on its structured path; the
        general solvers (penalties, constraints, minimax) do.
        """
        if self._outputs is None:
            self._outputs = [self._output(name, _written_out(self.spec.expressions[name]))
                             for name in self.spec.outputs]
        return self._outputs

    # -- construction ---------------------------------------------------------------
    def _output(self, name, expr):
        return _output_form(name, sympy.sympify(expr), frozenset(self.unknown),
                            tuple(self.spec.constants), self.spec.name)

    def attach_bases(self, bases, data, refit=True, given_values=None):
        """Resolve ``bases`` (one Basis or a dict) and fit their domains on ``data``.

        ``given_values`` (family -> values) replaces the argument values the
        given families are fitted on (gridded data); ``refit=False`` keeps the
        bases as they are (they must be fitted already).
        """
        self.bases, self.given_bases = _resolve_bases(self, bases)
        if refit and data and self._tensor is None:  # a tensor block has no transformed output
            self._find_signs(data)
        if refit:
            values = self.argument_values(data) if self.functions else {}
            self.bases = {n: b.fitted(values[n]) for n, b in self.bases.items()}
            if given_values is None:
                given_values = self.given_argument_values(data)
            self.given_bases = {n: b.fitted(given_values.get(n, np.zeros(0)))
                                if not b.is_fitted else b for n, b in self.given_bases.items()}
        self._layout()

    def _layout(self):
        self.blocks, start = [], 0
        for name in self.functions:
            self.blocks.append(Block(name, start, self.bases[name].n_basis, self.bases[name]))
            start += self.bases[name].n_basis
        if self.spec.constants:
            self.blocks.append(Block(CONSTANTS, start, len(self.spec.constants)))
            start += len(self.spec.constants)
        self.n_columns = start

    def _lambdify(self, symbols, body):
        key = (symbols, body)
        if key not in self._compiled:
            self._compiled[key] = lambdify(symbols, body, what=f"The model of '{self.spec.name}'")
        return self._compiled[key]

    def block(self, name):
        """The :class:`Block` of function ``name`` (or ``CONSTANTS``)."""
        for block in self.blocks:
            if block.name == name:
                return block
        raise KeyError(name)

    # -- numeric evaluation ----------------------------------------------------------
    def argument_values(self, data):
        """Function name -> concatenated training values of its arguments."""
        out = {name: [] for name in self.functions}
        ctx = _Context(self, data)
        for output in self.outputs:
            for term in output.residual_terms():
                if term.block != CONSTANTS:
                    out[term.block].append(ctx.vector(term.argument))
        return {k: np.concatenate(v) for k, v in out.items()}

    def given_argument_values(self, data):
        """Given-basis key -> concatenated values of the arguments of its members."""
        if self._tensor is not None:  # rows on s, columns on t
            return {fam: np.asarray(data[var], dtype=float)
                    for fam, var in zip(self._tensor.families, self._tensor.inputs)}
        ctx = _Context(self, data)
        out = {}
        for app in self._given_applications():
            key = _given_key(self.spec, app.func.__name__)
            out.setdefault(key, []).append(ctx.vector(app.args[0]))
        return {k: np.concatenate(v) for k, v in out.items()}

    def given_keys(self):
        """The given-basis keys (families, or single given functions) the outputs use."""
        if self._tensor is not None:
            return set(self._tensor.families)
        return {_given_key(self.spec, a.func.__name__) for a in self._given_applications()}

    def _given_applications(self):
        if self._apps is None:  # the outputs never change after construction: compute once
            apps = set()
            for output in self.outputs:
                apps |= _given_atoms(output.inner, frozenset(self.spec.given))
            self._apps = sorted(apps, key=str)
        return self._apps

    def n_rows(self, data):
        return _n_samples(data, self.spec) * len(self.spec.outputs)

    def chunks(self, data, chunk_rows=CHUNK_ROWS, reuse=True):
        """Yield ``(rows, A, b)`` for row chunks of the residual system (rows: slice of all rows).

        With ``reuse`` (the default) dense chunks share one buffer: use each
        chunk before asking for the next.
        """
        n = _n_samples(data, self.spec)
        buffer = np.empty((min(n, chunk_rows), self.n_columns)) if reuse and not self._is_sparse() else None
        offset = 0
        for output in self.outputs:
            for lo in range(0, n, chunk_rows):
                hi = min(n, lo + chunk_rows)
                part = {name: value[lo:hi] for name, value in data.items()}
                out = None if buffer is None else buffer[: hi - lo]
                A, b = self._assemble_output(output, part, hi - lo, out)
                yield slice(offset + lo, offset + hi), A, b
            offset += n

    def n_rhs(self, data):
        """Number of right-hand-side columns (d of a vector-valued output, else 1)."""
        shapes = [np.shape(data[o.name]) for o in self.outputs if o.outer is None]
        return shapes[0][1] if shapes and len(shapes[0]) == 2 else 1

    def rhs_is_zero(self, data):
        """True when every right-hand side vanishes (a homogeneous system)."""
        n = _n_samples(data, self.spec)
        return not any(np.any(self._rhs(o, _Context(self, data, n), data)) for o in self.outputs)

    def _rhs(self, output, ctx, data):
        offset = ctx.vector(output.inner.offset)[:, None]
        if output.outer is not None:
            return -offset
        observed = np.asarray(data[output.name], dtype=float)
        observed = observed if observed.ndim == 2 else observed[:, None]
        if output.transform is not None:
            observed = output.transform.invert(observed, ctx.value, self.signs.get(output.name, 1),
                                               output.name)
        return observed - offset

    def apply_outer(self, output, inside, data):
        """The prediction ``g(inside)`` of an output with a known outer function ``g``."""
        if output.transform is None:
            return inside
        ctx = _Context(self, data, len(inside))
        return output.transform.apply(inside, ctx.value, self.signs.get(output.name, 1))

    def _find_signs(self, data):
        """The sign of each output learned as ``log|z|`` (a layer ``d * exp(E)``)."""
        for output in self.outputs:
            if output.transform is None or output.transform.scaled is None:
                continue
            z = np.asarray(data[output.name], dtype=float)
            if np.all(z > 0) or np.all(z < 0):
                self.signs[output.name] = 1 if z.flat[0] > 0 else -1
                continue
            raise FitError(
                f"Output '{output.name}' = {output.expression} is learned through "
                f"log|{output.name}| = log|{output.transform.scaled}| + ..., which needs outputs "
                f"of one sign and never zero. Got {int(np.sum(z > 0))} positive and "
                f"{int(np.sum(z <= 0))} nonpositive values.")

    def decode_constant(self, name, value):
        """The value of constant ``name`` from its column (``log|d|`` for a scaled layer)."""
        for output in self._outputs or ():
            if output.transform is not None and output.transform.scaled == name:
                return self.signs.get(output.name, 1) * np.exp(value)
        return value

    def assemble(self, data):
        """The full residual system ``(A, b)``; A is sparse when every block is a B-spline."""
        parts = [(A, b) for _, A, b in self.chunks(data, chunk_rows=1 << 62, reuse=False)]
        mats = [A for A, _ in parts]
        A = sp.vstack(mats, format="csr") if sp.issparse(mats[0]) else np.vstack(mats)
        return A, np.vstack([b for _, b in parts])

    def inner_matrix(self, output, data):
        """Design matrix of ``output.inner`` (prediction before any inverse) and its offset."""
        n = _n_samples(data, self.spec, outputs=False)
        ctx = _Context(self, data, n)
        return self._matrix(output.inner.terms, ctx, n), ctx.vector(output.inner.offset)

    def _assemble_output(self, output, data, n, out=None):
        ctx = _Context(self, data, n)
        return self._matrix(output.residual_terms(), ctx, n, out), self._rhs(output, ctx, data)

    def _is_sparse(self):
        return bool(self.functions) and not self.spec.constants and all(
            self.bases[name].sparse_design for name in self.functions)

    def _matrix(self, terms, ctx, n, out=None):
        if self._is_sparse():
            return self._sparse_matrix(terms, ctx, n)
        if out is None:
            A = np.zeros((n, self.n_columns))
        else:
            A = out
            A.fill(0.0)
        for term in terms:
            fac = ctx.value(term.factor)
            if term.block == CONSTANTS:
                A[:, self.block(CONSTANTS).start + term.column] += fac
                continue
            block = self.block(term.block)
            try:
                phi = block.basis.design_matrix(ctx.vector(term.argument))
            except DataError as err:
                raise DataError(f"{term.block}({term.argument}) with data '{term.argument}': {err}") from None
            if sp.issparse(phi):
                coo = phi.tocoo()
                vals = coo.data if np.ndim(fac) == 0 and fac == 1.0 else coo.data * (
                    fac if np.ndim(fac) == 0 else fac[coo.row])
                A[coo.row, block.start + coo.col] += vals
            elif np.ndim(fac) == 0:
                A[:, block.columns] += phi if fac == 1.0 else fac * phi
            else:
                A[:, block.columns] += fac[:, None] * phi
        return A

    def _sparse_matrix(self, terms, ctx, n):
        pieces = {b.name: sp.csr_array((n, b.size)) for b in self.blocks}
        for term in terms:
            block = self.block(term.block)
            phi = block.basis.design_matrix(ctx.vector(term.argument))
            fac = ctx.value(term.factor)
            if np.ndim(fac) == 0:
                pieces[block.name] = pieces[block.name] + (phi if fac == 1.0 else phi * fac)
            else:
                pieces[block.name] = pieces[block.name] + sp.csr_array(phi.multiply(fac[:, None]))
        return sp.hstack([pieces[b.name] for b in self.blocks], format="csr")

    # -- constraints ---------------------------------------------------------------
    def constraint_system(self, data=None):
        """``(C, d)`` of the Step 4 constraints with gauge values substituted (C may be 0 x p)."""
        gauge = self.resolved_gauge(data)
        rows, rhs = [], []
        for rel in self.constraint_relations:
            self._check_constraint_functions(rel)
            expr = (rel.lhs - rel.rhs) if isinstance(rel, sympy.Equality) else sympy.sympify(rel)
            expr = expr.xreplace({sympy.Symbol(k): sympy.Float(v) for k, v in gauge.items()})
            lin = linearize(expr, self.unknown, self.spec.constants, f"constraint {rel}")
            row = np.zeros(self.n_columns)
            ctx = _Context(self, {}, 1)
            for term in lin.terms:
                _check_numeric(term, rel)
                fac = float(ctx.value(term.factor))
                if term.block == CONSTANTS:
                    row[self.block(CONSTANTS).start + term.column] += fac
                    continue
                block = self._constraint_block(term, rel)
                phi = block.basis.dense_design_matrix(np.array([float(term.argument)]))
                row[block.columns] += fac * phi[0]
            if not lin.offset.is_number:
                raise FitError(f"The constraint {rel} still has the free symbols "
                               f"{sorted(map(str, lin.offset.free_symbols))} after the gauge values.")
            rows.append(row)
            rhs.append(-float(lin.offset))
        return np.array(rows).reshape(len(rows), self.n_columns), np.array(rhs, dtype=float)

    def _check_constraint_functions(self, rel):
        for app in sorted(rel.atoms(AppliedUndef), key=str):
            name = app.func.__name__
            if name not in self.functions:
                learned = ", ".join(self.functions) or "none"
                raise FitError(
                    f"The constraint {rel} involves '{name}', which is not a learned function of "
                    f"'{self.spec.name}' (those are: {learned}). Constrain the learned functions.")

    def _constraint_block(self, term, rel):
        try:
            return self.block(term.block)
        except KeyError:
            raise FitError(f"The constraint {rel} involves '{term.block}', which no output uses.") from None

    def resolved_gauge(self, data=None):
        """Gauge symbol name -> value; None values become points of the function's training range."""
        out = {k: v for k, v in self.gauge.items() if v is not None}
        pending = [k for k, v in self.gauge.items() if v is None]
        if not pending:
            return out
        owners = {}
        for rel in self.constraint_relations:
            for app in rel.atoms(AppliedUndef):
                for sym in app.args[0].free_symbols:
                    if sym.name in pending:
                        owners.setdefault(app.func.__name__, []).append(sym.name)
        for name in pending:
            func = next((f for f, syms in owners.items() if name in syms), None)
            if func is None or func not in self.bases or data is None:
                raise ParameterError(
                    f"The 'constraints' parameter of fit must give a value for the gauge symbol "
                    f"'{name}' (no value was suggested). Pass constraints={{'{name}': value}}."
                )
            values = self.argument_values(data)[func]
            names = list(dict.fromkeys(owners[func]))
            q = (names.index(name) + 1) / (len(names) + 1)
            out[name] = float(np.quantile(values, q))
        return out

    # -- structure ------------------------------------------------------------------
    @property
    def tensor(self):
        """The :class:`~funcnets.learn.tensor_block.TensorBlock` of a single tensor-product
        output ``sum_ij P_ij f_i(s) g_j(t)`` (s and t distinct inputs), else None.

        Found once, when the form is built.
        """
        return self._tensor

    def _find_tensor(self):
        if len(self.spec.outputs) != 1 or self.functions or not self.spec.constants:
            return None
        out = self.outputs[0]
        if not out.explicit or out.inner.offset != 0:
            return None
        found = {}
        for term in out.inner.terms:
            pair = product_pair(term.factor, self.spec)
            if pair is None or term.column in found.values():
                return None
            found[pair] = term.column
        return TensorBlock.from_terms(self.spec, out.name, found)


def _written_out(expr):
    from ..network.families import expand

    return expand(expr) if isinstance(expr, sympy.Basic) and expr.has(sympy.Sum) else expr


def _check_numeric(term, rel):
    free = set()
    if term.argument is not None:
        free |= term.argument.free_symbols
    free |= term.factor.free_symbols
    if free:
        raise FitError(
            f"The constraint {rel} still has the free symbols {sorted(map(str, free))} after the "
            "gauge values were substituted. Pass their values in constraints={...}."
        )


def _used(spec, name):
    names = {name, name + INVERSE_SUFFIX}
    return any(a.func.__name__ in names for e in spec.expressions.values() for a in e.atoms(AppliedUndef))


def _merge_gauge(spec, constraints):
    gauge = dict(spec.gauge)
    extra = []
    if constraints is None:
        return gauge, extra
    if isinstance(constraints, dict):
        for key, value in constraints.items():
            key = str(key)
            if key not in gauge:
                listed = ", ".join(repr(k) for k in gauge) or "none"
                raise ParameterError(
                    f"The 'constraints' parameter of fit must map gauge symbols of the model "
                    f"(here: {listed}) to values. Got the unknown key {key!r} instead."
                )
            gauge[key] = float(value)
        return gauge, extra
    if isinstance(constraints, (list, tuple)):
        for rel in constraints:
            if isinstance(rel, str):
                try:
                    rel = parse_formula(rel)
                except ValueError as err:
                    raise ParameterError(
                        "The 'constraints' parameter of fit must hold sympy equations or formulas "
                        f"such as 'g(0)' or 'f(1) == 2'. Got {rel!r} instead ({err}).") from None
            if not isinstance(rel, (sympy.Equality, sympy.Expr)):
                raise ParameterError(
                    "The 'constraints' parameter of fit must be a dict of gauge values or a list "
                    f"of sympy equations. Got the item {rel!r} instead."
                )
            extra.append(rel)
        return gauge, extra
    raise ParameterError(
        "The 'constraints' parameter of fit must be None, a dict of gauge values or a list of "
        f"sympy equations. Got {type(constraints).__name__} instead."
    )


@functools.lru_cache(maxsize=256)
def _given_atoms(inner, given):
    """The applications of given functions in a linearized output (cached per output form)."""
    apps = set()
    for expr in [inner.offset] + [e for t in inner.terms for e in (t.factor, t.argument)]:
        if expr is not None:
            apps |= {a for a in expr.atoms(AppliedUndef) if a.func.__name__ in given}
    return frozenset(apps)


def _given_key(spec, name):
    family, _ = spec.given[name]
    return family if family is not None else name


def _resolve_bases(form, bases):
    spec = form.spec
    wanted = list(form.functions)
    used = form.given_keys()
    given_keys = [k for k in dict.fromkeys(_given_key(spec, n) for n in spec.given) if k in used]
    if isinstance(bases, Basis):
        bases = {name: bases for name in wanted + given_keys}
    if not isinstance(bases, dict):
        raise ParameterError(
            "The 'bases' parameter of fit must be a Basis or a dict from function (or family) "
            f"name to Basis. Got {type(bases).__name__} instead."
        )
    bases = dict(bases)
    for original in [k for k in bases if k not in wanted + given_keys and k in spec.solutions]:
        solution = spec.solutions[original]  # (solutions may be built on demand: ask for these only)
        body = getattr(solution, "expr", solution)
        for app in body.atoms(AppliedUndef):
            base = app.func.__name__.removesuffix(INVERSE_SUFFIX)
            if base in wanted:
                bases.setdefault(base, bases[original])
        bases.pop(original)
    _composite_bases(form, bases, wanted)
    missing = [n for n in wanted + given_keys if n not in bases]
    if missing:
        raise ParameterError(
            f"The 'bases' parameter of fit must give a basis for every learned function and "
            f"given family of '{spec.name}' ({', '.join(wanted + given_keys)}). Missing: "
            f"{', '.join(missing)}."
        )
    unused = [k for k in bases if k not in wanted + given_keys]
    if unused:
        raise ParameterError(
            f"The 'bases' parameter of fit names {', '.join(map(repr, unused))}, which is not a "
            f"learned function or given family of '{spec.name}' (those are "
            f"{', '.join(wanted + given_keys)})."
        )
    for name, basis in bases.items():
        if not isinstance(basis, Basis):
            raise ParameterError(
                f"The 'bases' parameter of fit must map '{name}' to a Basis. "
                f"Got {type(basis).__name__} instead."
            )
    families = spec.families()
    for key in given_keys:
        size = len(families[key]) if key in families else 1
        if bases[key].n_basis != size:
            raise ParameterError(
                f"The basis for the given family '{key}' must have {size} functions (one per "
                f"member {families.get(key, [key])[0]}..). Got {bases[key]!r} with "
                f"{bases[key].n_basis} functions instead."
            )
    return {n: bases[n] for n in wanted}, {k: bases[k] for k in given_keys}


def _shared_level(outputs, outer, composite):
    """True when shifting ``outer`` by b and ``composite`` by k b (one k) changes no residual."""
    ratios = set()
    for output in outputs:
        a = sympy.Add(*[t.factor for t in output.residual_terms() if t.block == outer])
        b = sympy.Add(*[t.factor for t in output.residual_terms() if t.block == composite])
        if b == 0:
            if a != 0:
                return False
            continue
        ratio = sympy.simplify(a / b)
        if ratio.free_symbols:
            return False
        ratios.add(ratio)
    return len(ratios) == 1


def _fresh_gauge_name(gauge, spec):
    taken = set(gauge) | set(spec.inputs) | set(spec.outputs) | set(spec.constants)
    k = 0
    while f"x_c{k}" in taken:
        k += 1
    return f"x_c{k}"


def _composite_bases(form, bases, wanted):
    """A new function ``f(h(x))`` takes the basis given for ``f``; ``h``'s own key is dropped."""
    composites = dict(c for o in (form._outputs or ()) for c in o.composites)
    for name, composition in composites.items():
        if name not in bases and composition.func.__name__ in bases:
            bases[name] = bases[composition.func.__name__]
    absorbed = {a.func.__name__ for c in composites.values() for a in c.atoms(AppliedUndef)}
    for key in absorbed - set(wanted):
        bases.pop(key, None)


def _n_samples(data, spec, outputs=True):
    names = list(spec.inputs) + (list(spec.outputs) if outputs else [])
    lengths = {n: len(data[n]) for n in names if n in data}
    if not lengths:
        raise DataError(f"The data for '{spec.name}' hold none of its inputs {list(spec.inputs)}.")
    return next(iter(lengths.values()))


class _Context:
    """Numeric values of data expressions for one chunk of samples (with caches)."""

    def __init__(self, form, data, n=None):
        self.form, self.data = form, data
        self.n = n if n is not None else _n_samples(data, form.spec)
        self.cache = {}

    def value(self, expr):
        """Scalar float or ``(n,)`` array."""
        if expr is None:
            return None
        if expr.is_number:
            return float(expr)
        if isinstance(expr, sympy.Symbol):
            return self._data(expr.name)
        if expr in self.cache:
            return self.cache[expr]
        value = self._arithmetic(expr)
        self.cache[expr] = value
        return value

    def _arithmetic(self, expr):
        """Products, sums and powers of data and given functions, without compiling."""
        if isinstance(expr, AppliedUndef) and expr.func.__name__ in self.form.spec.given:
            return self._given(expr)
        if isinstance(expr, (sympy.Mul, sympy.Add)):
            parts = [self.value(a) for a in expr.args]
            out = parts[0]
            for part in parts[1:]:
                out = out * part if isinstance(expr, sympy.Mul) else out + part
            return out
        if isinstance(expr, sympy.Pow):
            return self.value(expr.base) ** self.value(expr.exp)
        return self._compiled(expr)

    def _compiled(self, expr):
        apps = sorted((a for a in expr.atoms(AppliedUndef) if a.func.__name__ in self.form.spec.given), key=str)
        dummies = [sympy.Dummy() for _ in apps]
        body = expr.xreplace(dict(zip(apps, dummies)))
        symbols = sorted(body.free_symbols - set(dummies), key=lambda s: s.name)
        func = self.form._lambdify(tuple(symbols) + tuple(dummies), body)
        args = [self._data(s.name) for s in symbols] + [self._given(a) for a in apps]
        return func(*args)

    def vector(self, expr):
        value = self.value(expr)
        return np.broadcast_to(np.asarray(value, dtype=float), (self.n,))

    def _data(self, name):
        if name not in self.data:
            raise DataError(
                f"The data for '{self.form.spec.name}' have no entry '{name}'. Give arrays for "
                f"the inputs {list(self.form.spec.inputs)} and outputs {list(self.form.spec.outputs)}."
            )
        value = np.asarray(self.data[name], dtype=float)
        if value.ndim != 1:
            raise DataError(
                f"The data entry '{name}' is used as a scalar variable and must be 1-D. Got shape "
                f"{value.shape} instead (only explicit outputs may be (n, d))."
            )
        return value

    def _given(self, app):
        name = app.func.__name__
        key = _given_key(self.form.spec, name)
        cache_key = ("given", key, app.args[0])
        if cache_key not in self.cache:
            self.cache[cache_key] = self.form.given_bases[key].dense_design_matrix(self.vector(app.args[0]))
        family, index = self.form.spec.given[name]
        return self.cache[cache_key][:, index if family is not None else 0]

