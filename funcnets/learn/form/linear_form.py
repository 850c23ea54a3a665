"""From a model's expressions to a residual that is linear in the coefficients.

The linear form with its column blocks and bases; the symbolic linearization it
starts from is :mod:`funcnets.learn.linearize`, the numeric values of its data
expressions :mod:`funcnets.learn.context`.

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

from ...bases import Basis
from ...errors import DataError, FitError, ParameterError
from ...network.formula import parse_formula
from ...network.functions import base_name, inverse_name
from ...network.numeric import lambdify
from .context import Context, _n_samples
from ..solution import CHUNK_ROWS
from .linearize import (CONSTANTS, LinearExpression, OutputForm, Term, _output_form,  # noqa: F401
                        cancel_inverses, linearize)  # (the old home of the symbolic names)
from .spec import ModelSpec
from .step4 import GAUGE_PREFIX, complete, data_points, free_directions, free_rows, range_points, triangle
from ..tensor._block import TensorBlock, product_pair
from ..tensor._homogeneous import find_indexed, from_outputs
from ...network.families import expand
from ..sources.arrays import ArraySource
from ..sources.protocol import WEIGHTS
from ..sources.quantile import gauge_point

__all__ = ["Block", "LinearForm", "SUBSAMPLE"]

#: Samples of the subsample on which the general Step 4 first looks for a gauge left free (at
#: least ten per coefficient); only where one is left does it read all the data.
SUBSAMPLE = 2000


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
        # indexed blocks x_k W - N_k (the rational network): no term per coefficient either
        self._homogeneous = None if self._tensor is not None else find_indexed(spec)
        self._homogeneous_found = self._homogeneous is not None
        self.gauge, extra = _merge_gauge(spec, constraints)
        self.constraint_relations = tuple(spec.constraints) + tuple(extra)
        # Step 4's uniqueness constraints (and the composite gauge) are automatic: the solver
        # keeps one only where it removes a direction the data leave free (gauge_rows);
        # the user's own equations always hold.
        self.automatic = (True,) * len(spec.constraints) + (False,) * len(extra)
        self.conventional = {}
        self.general_constraints = None  # the general Step 4's, once it ran (complete_gauge)
        if self._tensor is not None or self._homogeneous is not None:
            self.functions = []
        else:
            used = [t.block for o in self.outputs for t in o.residual_terms() if t.block != CONSTANTS]
            composites = [c for o in self.outputs for c, _ in o.composites if c in used]
            self.functions = [n for n in spec.unknown if n in used] + list(dict.fromkeys(composites))
            self.unknown |= set(composites)
            self._tensor = self._find_tensor()
            self._move_absorbed_constraints()
            if not isinstance(constraints, (list, tuple)):
                self._add_composite_gauge()
        self.blocks = []
        self.bases = {}
        self.given_bases = {}
        self._compiled = {}
        self._apps = None
        self.signs = {}

    def _move_absorbed_constraints(self):
        """Step 4's constraints on ``p`` where ``p`` is learned only inside ``P = p(h(x))``.

        ``p(x_0) = v`` fixes a level (or scale) of ``p``; with ``p`` seen only
        through ``P``, the same freedom is that of ``P``, so the constraint
        becomes ``P(x_c) = v`` at a point ``x_c`` of the training range of
        ``x`` (generalized associativity after an unknown ``h``).  The user's
        own constraints are left as they are.
        """
        absorbed = {}
        for output in self._outputs or ():
            for name, composition in output.composites:
                outer = composition.func.__name__
                if name in self.functions and outer not in self.functions:
                    absorbed.setdefault(outer, set()).add(name)
        absorbed = {outer: names.pop() for outer, names in absorbed.items() if len(names) == 1}
        if not absorbed:
            return
        relations = list(self.constraint_relations)
        for k, (rel, auto) in enumerate(zip(relations, self.automatic)):
            apps = [a for a in rel.atoms(AppliedUndef) if a.func.__name__ in absorbed]
            if not auto or not apps:
                continue
            swap = {}
            for app in apps:
                point = self._new_point()  # chosen in the composite's training range
                swap[app] = sympy.Function(absorbed[app.func.__name__])(point)
            relations[k] = rel.xreplace(swap)
            for sym in {s for a in apps for s in a.free_symbols}:  # the old points, if now unused
                if not any(sym in r.free_symbols for r in relations):
                    self.gauge.pop(sym.name, None)
        self.constraint_relations = tuple(relations)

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
                    rel = sympy.Eq(sympy.Function(outer)(self._new_point()), 0)
                    self.constraint_relations += (rel,)
                    self.automatic += (True,)
                    self.conventional[outer] = (rel, name)

    def _new_point(self, value=None, prefix="x_c"):
        """A new gauge point, named by :func:`fresh_gauge_name` and kept in :attr:`gauge` with
        ``value`` (None: placed later in its function's training range): its Symbol."""
        name = fresh_gauge_name(self.gauge, self.spec, prefix)
        self.gauge[name] = value
        return sympy.Symbol(name)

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
            self._check_around(data)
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
        ctx = Context(self, data)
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
        ctx = Context(self, data)
        out = {}
        for app in self._given_applications():
            key = self.spec.given_key(app.func.__name__)
            out.setdefault(key, []).append(ctx.vector(app.args[0]))
        return {k: np.concatenate(v) for k, v in out.items()}

    def basis_names(self):
        """``(learned functions, given keys)``: the names a basis is needed for, in the spec's order."""
        used = self.given_keys()
        return list(self.functions), [k for k in self.spec.given_keys() if k in used]

    def given_keys(self):
        """The given-basis keys (families, or single given functions) the outputs use."""
        if self._tensor is not None:
            return set(self._tensor.families)
        return {self.spec.given_key(a.func.__name__) for a in self._given_applications()}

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
        return not any(np.any(self._rhs(o, Context(self, data, n), data)) for o in self.outputs)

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
        """The prediction ``g(inside)`` of an output with a known outer function ``g`` (``inside``
        the inverted function's value where ``g`` is around an inverse: ``g(k^-1(S))``)."""
        transform = output.transform if output.transform is not None else output.around
        if transform is None:
            return inside
        ctx = Context(self, data, len(inside))
        return transform.apply(inside, ctx.value, self.signs.get(output.name, 1))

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

    def _check_around(self, data):
        """The outputs of ``g(k^-1(S))`` lie in the range of ``g`` (``k`` is learned at ``g^-1(z)``)."""
        for output in self.outputs:
            if output.around is not None:
                z = np.asarray(data[output.name], dtype=float)
                output.around.invert(z, Context(self, data, len(z)).value, 1, output.name)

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
        ctx = Context(self, data, n)
        return self._matrix(output.inner.terms, ctx, n), ctx.vector(output.inner.offset)

    def _assemble_output(self, output, data, n, out=None):
        ctx = Context(self, data, n)
        return self._matrix(output.residual_terms(), ctx, n, out), self._rhs(output, ctx, data)

    def _is_sparse(self):
        return bool(self.functions) and not self.spec.constants and all(
            self.bases[name].sparse_design for name in self.functions)

    def _matrix(self, terms, ctx, n, out=None):
        return self._sparse_matrix(terms, ctx, n) if self._is_sparse() else self._dense_matrix(terms, ctx, n, out)

    def _dense_matrix(self, terms, ctx, n, out=None):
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
    def constraint_system(self, data=None, weights=None):
        """``(C, d)`` of the Step 4 constraints with gauge values substituted (C may be 0 x p).

        The first call with data in memory runs the general Step 4 first
        (:meth:`complete_gauge`): the constraints then also fix what no
        theorem's constraint fixes.  ``weights`` (one a sample): the samples of
        weight 0 are no data there, so what only they determine is fixed as
        free (the weighted design's free directions, those of the other rows).
        """
        if data is not None and self.general_constraints is None and self._tensor is None:
            self._complete_in_memory(data, weights)
        return self._constraint_rows(data)

    def _constraint_rows(self, data):
        gauge = self.resolved_gauge(data)
        rows, rhs = [], []
        for rel in self.constraint_relations:
            self._check_constraint_functions(rel)
            lin = linearize(relation_residual(rel, gauge), self.unknown, self.spec.constants, f"constraint {rel}")
            _check_numeric(lin, rel)  # numbers only: one row of the design (at the points of its functions)
            rows.append(self._dense_matrix(lin.terms, Context(self, {}, 1), 1)[0])
            rhs.append(-float(lin.offset))
        return np.array(rows).reshape(len(rows), self.n_columns), np.array(rhs, dtype=float)

    # -- the general Step 4 --------------------------------------------------------
    def complete_gauge(self, N, points, homogeneous=False, data=None):
        """Add the constraints that fix the gauge no constraint fixes yet: the general Step 4.

        :mod:`funcnets.learn.form.step4`, given ``N``, an orthonormal basis of
        the gauge: the directions the unconstrained design leaves free on the
        data and on the data with every input and output :meth:`permuted` on
        its own (a gauge is free on any data; what these data happen to leave
        free, coinciding inputs, stays a SingularSystemError).  ``points``
        maps each learned function to its candidate points (data values at
        quantiles of its arguments:
        :func:`~funcnets.learn.form.step4.data_points`); ``homogeneous`` says
        every equation reads ``... = 0`` (then a scale row is added where no
        constraint fixes the scale).  The constraints added, ``f(x_g0) = 0``
        at the named points ``x_g0, ...`` (their values in :attr:`gauge`), are
        automatic: a user's constraints take their place.  Returns them (also
        :attr:`general_constraints`).
        """
        C, d = self._constraint_rows(data)
        chosen = complete(self, C, d, N, points, homogeneous)
        relations = []
        for candidate in chosen:
            names = [self._new_point(float(point), GAUGE_PREFIX).name for point in candidate.points]
            relations.append(candidate.relation(names))
        self.general_constraints = tuple(relations)
        self.constraint_relations += self.general_constraints
        self.automatic += (True,) * len(relations)
        return self.general_constraints

    def complete_streamed(self, G, ranges, homogeneous=False, G_any=None):
        """:meth:`complete_gauge` for a streamed fit: its summed normal matrix ``G``, that of
        every chunk :meth:`permuted`, ``G_any``, and the scanned ``ranges`` of the functions'
        arguments (name -> object with ``lo``, ``hi``; the points are spread over them:
        :func:`~funcnets.learn.form.step4.range_points`).  The streamed learner calls it once,
        before :func:`~funcnets.learn.solvers.system.fix_gauge`; the normal matrices resolve
        less than the rows (:func:`~funcnets.learn.form.step4.free_directions`)."""
        if self.general_constraints is not None or self._tensor is not None:
            return self.general_constraints or ()
        points = {name: range_points(ranges[name].lo, ranges[name].hi, self.bases[name].n_basis + 2)
                  for name in self.functions if name in ranges}
        if G_any is None:
            N = free_directions(G)
        else:
            N = free_directions(G_any if homogeneous else G + G_any)
        return self.complete_gauge(N, points, homogeneous)

    def _complete_in_memory(self, data, weights=None):
        """:meth:`complete_gauge` on the rows of ``data`` and of ``data`` :meth:`permuted`; with
        ``weights``, on the samples of positive weight only (their points too)."""
        self.general_constraints = ()
        if not self.blocks:
            return
        seen = data if weights is None else _rows(data, np.flatnonzero(np.asarray(weights) > 0))
        values = self.argument_values(seen) if self.functions else {}
        points = {name: data_points(values[name], self.bases[name].n_basis + 2) for name in self.functions}
        homogeneous = self.rhs_is_zero(data)
        n, size = _n_samples(seen, self.spec), max(SUBSAMPLE, 10 * self.n_columns)
        if n > 2 * size:  # a subsample leaves free at least what all data do: often nothing to add
            sub = _rows(seen, np.sort(np.random.default_rng(1).choice(n, size, replace=False)))
            C, d = self._constraint_rows(data)
            if not complete(self, C, d, self._gauge(sub, homogeneous), points, homogeneous):
                return
        self.complete_gauge(self._gauge(seen, homogeneous), points, homogeneous, data)

    def _gauge(self, data, homogeneous):
        """The directions free on ``data`` and on ``data`` :meth:`permuted` (the latter alone
        for a homogeneous system), from the QR triangles of their designs."""
        rows = [triangle(self.chunks(self.permuted(data), reuse=False))]
        if not homogeneous:
            rows.append(triangle(self.chunks(data, reuse=False)))
        return free_rows(np.vstack(rows))

    def permuted(self, data, seed=0):
        """``data`` with every input and output permuted on its own (the same values, so inside
        every basis domain): its free directions are those free on any data, the gauge."""
        rng = np.random.default_rng(seed)
        n = _n_samples(data, self.spec)
        return {k: np.asarray(v)[rng.permutation(n)] for k, v in data.items()}

    def _check_constraint_functions(self, rel):
        for app in sorted(rel.atoms(AppliedUndef), key=str):
            name = app.func.__name__
            if name not in self.functions:
                learned = ", ".join(self.functions) or "none"
                raise FitError(
                    f"The constraint {rel} involves '{name}', which is not a learned function of "
                    f"'{self.spec.name}' (those are: {learned}). Constrain the learned functions.")

    def gauge_owners(self, pending):
        """Function name -> the gauge symbols of ``pending`` in the arguments of its constraints."""
        owners = {}
        for rel in self.constraint_relations:
            for app in rel.atoms(AppliedUndef):
                for sym in app.args[0].free_symbols:
                    if sym.name in pending:
                        owners.setdefault(app.func.__name__, []).append(sym.name)
        return owners

    def gauge_points(self, source, ranges=None):
        """Pending gauge symbol -> its point, from the data of ``source`` (a chunk source).

        The k-th of m pending symbols of a function goes to the ``k / (m + 1)``
        quantile of its training arguments, found by
        :func:`~funcnets.learn.sources.quantile.gauge_point` over the source's
        chunks (arrays in memory are one chunk): the in-memory and the streamed
        fits place their points by the same function.  ``ranges``: function ->
        :class:`~funcnets.learn.sources.protocol.Range` of its arguments, where a
        scan has them.  A symbol no function of a basis owns is left out (for
        :meth:`resolved_gauge` to name).
        """
        pending = [k for k, v in self.gauge.items() if v is None]
        owners = self.gauge_owners(pending) if pending else {}
        out = {}
        for name in pending:
            func = next((f for f, syms in owners.items() if name in syms), None)
            if func is not None and func in self.bases:
                names = list(dict.fromkeys(owners[func]))
                out[name] = gauge_point(source, ArgumentValues(self, func), (names.index(name) + 1) / (len(names) + 1),
                                        None if ranges is None else ranges[func])
        return out

    def resolved_gauge(self, data=None):
        """Gauge symbol name -> value; None values become points of the function's training range
        (:meth:`gauge_points` on ``data``, one chunk)."""
        out = {k: v for k, v in self.gauge.items() if v is not None}
        if len(out) < len(self.gauge) and data is not None:
            out.update(self.gauge_points(ArraySource(data, chunk_rows=max(_n_samples(data, self.spec), 1))))
        for name in self.gauge:
            if name not in out:
                raise ParameterError(
                    f"The 'constraints' parameter of fit must give a value for the gauge symbol "
                    f"'{name}' (no value was suggested). Pass constraints={{'{name}': value}}."
                )
        return out

    # -- structure ------------------------------------------------------------------
    @property
    def tensor(self):
        """The :class:`~funcnets.learn.tensor_block.TensorBlock` of a single tensor-product
        output ``sum_ij P_ij f_i(s) g_j(t)`` (s and t distinct inputs), else None.

        Found once, when the form is built.
        """
        return self._tensor

    @property
    def homogeneous(self):
        """The :class:`~funcnets.learn.tensor._homogeneous.HomogeneousStructure` of outputs
        ``x_k W(s, t) - N_k(s, t)`` on tensor-product blocks (the rational network), else None.

        Indexed sums are recognized when the form is built (their terms are
        never written out); written-out outputs on first use.
        """
        if not self._homogeneous_found:
            self._homogeneous_found = True
            if self._tensor is None and not self.functions and self.spec.constants:
                self._homogeneous = from_outputs(self.spec, self.outputs)
        return self._homogeneous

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


def _rows(data, rows):
    """``data`` at the sample indices ``rows``."""
    return {k: np.asarray(v)[rows] for k, v in data.items()}


def _written_out(expr):
    return expand(expr) if isinstance(expr, sympy.Basic) and expr.has(sympy.Sum) else expr


def relation_residual(rel, gauge):
    """``lhs - rhs`` of a constraint relation (an expression is itself ``= 0``), with the gauge
    symbols of ``gauge`` (name -> value, or None: not yet placed) that have a value substituted."""
    expr = (rel.lhs - rel.rhs) if isinstance(rel, sympy.Equality) else sympy.sympify(rel)
    return expr.xreplace({sympy.Symbol(k): sympy.Float(v) for k, v in gauge.items() if v is not None})


def _check_numeric(lin, rel):
    """Refuse a constraint whose linearized terms or offset still hold symbols."""
    free = set(lin.offset.free_symbols).union(*(
        t.factor.free_symbols | (t.argument.free_symbols if t.argument is not None else set())
        for t in lin.terms))
    if free:
        raise FitError(
            f"The constraint {rel} still has the free symbols {sorted(map(str, free))} after the "
            "gauge values were substituted. Pass their values in constraints={...}."
        )


def _used(spec, name):
    names = {name, inverse_name(name)}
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


def _resolve_bases(form, bases):
    spec = form.spec
    wanted, given_keys = form.basis_names()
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
            base = base_name(app.func.__name__)
            if base in wanted:
                bases.setdefault(base, bases[original])
        bases.pop(original)
    _composite_bases(form, bases, wanted)
    missing = [n for n in wanted + given_keys if n not in bases]
    unused = [k for k in bases if k not in wanted + given_keys]
    if missing:
        unknown = (f" It also names {', '.join(map(repr, unused))}, which the model does not have "
                   "(a misspelling?)." if unused else "")
        raise ParameterError(
            f"The 'bases' parameter of fit must give a basis for every learned function and "
            f"given family of '{spec.name}' ({', '.join(wanted + given_keys)}). Missing: "
            f"{', '.join(missing)}.{unknown}"
        )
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


def fresh_gauge_name(gauge, spec, prefix="x_c"):
    """The first ``prefix + k`` (``k = 0, 1, ...``) that names no gauge symbol of ``gauge`` (names)
    and nothing of ``spec``: the one naming of new gauge points (Step 4's, the rank learner's)."""
    taken = set(gauge) | set(spec.inputs) | set(spec.outputs) | set(spec.constants) | set(spec.unknown)
    k = 0
    while f"{prefix}{k}" in taken:
        k += 1
    return f"{prefix}{k}"


def _composite_bases(form, bases, wanted):
    """A new function ``f(h(x))`` takes the basis given for ``f``; ``h``'s own key is dropped."""
    composites = dict(c for o in (form._outputs or ()) for c in o.composites)
    for name, composition in composites.items():
        if name not in bases and composition.func.__name__ in bases:
            bases[name] = bases[composition.func.__name__]
    absorbed = {a.func.__name__ for c in composites.values() for a in c.atoms(AppliedUndef)}
    for key in absorbed - set(wanted):
        bases.pop(key, None)


class ArgumentValues:
    """A chunk -> the training values of the arguments of one function of ``form`` (picklable,
    for Dask workers)."""

    def __init__(self, form, name):
        self.form, self.name = form, name

    def __call__(self, chunk):
        return self.form.argument_values({k: v for k, v in chunk.items() if k != WEIGHTS})[self.name]
