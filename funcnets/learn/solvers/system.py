"""A linear form on checked data as a solvable row system, and what its learners report.

Shared by the linear-form learners on arrays in memory and on streamed
sources (:func:`funcnets.learn.solvers.learners.fit_form`): :class:`FormSystem` (the rows of
a :class:`~funcnets.learn.linear_form.LinearForm` on data), the checks that
need the form and the data together (enough equations, coverage of the bases,
a homogeneous system without a scale), a tensor block's constraints over the
model's constants, and the ``diagnostics`` of a
:class:`~funcnets.learn.fitted.FittedNetwork` (its training errors come from
the error pass, :func:`funcnets.learn.solvers.streamed.error_sums`).
"""

import numpy as np

from ...errors import DataError, FitError, SingularSystemError
from .gauge import gauge_rows
from ..form.linear_form import CONSTANTS
from ..sources.protocol import Sums

__all__ = ["FormSystem", "smoothing_diagnostics", "column_labels", "shuffled_outputs", "n_samples", "expand_grid",
           "check_enough_data", "coverage_counts", "covered", "fix_gauge", "resolve_gauge", "tensor_constraints",
           "diagnostics"]


class FormSystem:
    """A :class:`~funcnets.learn.linear_form.LinearForm` on data, as a solvable row system."""

    def __init__(self, form, data):
        self.form, self.data = form, data
        self.n_rows = form.n_rows(data)
        self.n_columns = form.n_columns
        self.n_rhs = form.n_rhs(data)
        self.name = form.spec.name
        self.labels = column_labels(form)

    def chunks(self):
        return self.form.chunks(self.data)

    def full(self):
        return self.form.assemble(self.data)


def column_labels(form):
    """``"f[j]"`` for function columns, the constant's name for constants."""
    labels = []
    for block in form.blocks:
        if block.name == CONSTANTS:
            labels += list(form.spec.constants)
        else:
            labels += [f"{block.name}[{j}]" for j in range(block.size)]
    return labels


def shuffled_outputs(form, data):
    """The design of ``data`` with the outputs shuffled: its free directions are the gauge.

    On exact data the solution of a homogeneous system is itself a null
    direction; shuffling the outputs (same values, so inside every basis
    domain) breaks the model's relation and leaves only what is free on any
    data (see :func:`funcnets.learn.gauge.gauge_rows`).
    """
    n = n_samples(data, False)
    order = np.random.default_rng(0).permutation(n)
    shuffled = dict(data)
    for name in form.spec.outputs:
        shuffled[name] = np.asarray(data[name])[order]
    return FormSystem(form, shuffled)


def n_samples(data, grid):
    sizes = [len(v) for v in data.values()]
    return int(np.prod(sorted(sizes)[:2])) if grid else sizes[0]


def expand_grid(data, weights, inputs, output):
    """Grid data (``{s: (n_s,), t: (n_t,), output: (n_s, n_t, ...)}``, ``inputs = (s, t)``) as
    scattered points in row-major order, the weights ``(n_s, n_t)`` flattened alike: the one
    flattening of a grid (dict data here, :meth:`funcnets.surface.problem.SurfaceData.scattered`)."""
    (s, t), z = inputs, data[output]
    S, T = np.meshgrid(data[s], data[t], indexing="ij")
    flat = {s: S.ravel(), t: T.ravel(), output: z.reshape(S.size, *z.shape[2:])}
    return flat, None if weights is None else weights.ravel()


def check_enough_data(form, n):
    """Refuse ``n`` samples too few for the form's free coefficients."""
    n_rows = n * len(form.spec.outputs)
    n_constraints = n_sure_constraints(form)
    n_free = form.n_columns - n_constraints
    if n_rows < n_free:
        owners = ", ".join(b.name if b.basis is not None else "the constants" for b in form.blocks)
        raise DataError(
            f"{n_rows} equations ({n} samples) cannot determine the {n_free} "
            f"free coefficients of {owners} ({form.n_columns} coefficients, "
            f"{n_constraints} constraint{'s' if n_constraints != 1 else ''}). "
            "Use fewer basis functions or more data.")


def n_sure_constraints(form):
    """The constraints that will hold: the user's, or else Step 4's (some may prove redundant)."""
    user = sum(1 for auto in form.automatic if not auto)
    return user if user else len(form.automatic)


def coverage_counts(form, data, keys=None):
    """Basis key -> :meth:`~funcnets.bases.Basis.coverage_counts` of its arguments' values in
    ``data`` (one chunk; the counts add up over chunks), for the bases that count and,
    if given, only for ``keys``."""
    values = form.argument_values(data) if form.functions else {}
    if form.tensor is not None:
        values.update(form.given_argument_values(data))
    every = {**form.bases, **form.given_bases}
    out = Sums()
    for name, x in values.items():
        counts = every[name].coverage_counts(x) if name in every and (keys is None or name in keys) else None
        if counts is not None:
            out[name] = counts
    return out


def covered(form, counts, solve, structured):
    """``solve()`` after the coverage check: a BasisError names the knot spans without data.

    ``counts(keys)``: the summed :func:`coverage_counts` of those basis keys
    (None: no check, where a penalty or constraints may determine what sees no data).
    A tensor block solved on its structure is checked only if that solve
    fails: a family function without data makes the structured system
    singular, and the check then names the empty spans (so the counts of a
    large in-memory block are never taken on a fit that succeeds).
    """
    if counts is None:
        return solve()
    every = {**form.bases, **form.given_bases}
    later = set(form.tensor.families) if structured else set()
    for name, count in (counts(set(every) - later) if set(every) - later else {}).items():
        every[name].check_coverage_counts(count)
    try:
        return solve()
    except SingularSystemError:
        for name, count in (counts(later) if later else {}).items():
            every[name].check_coverage_counts(count)
        raise


def resolve_gauge(form, source, ranges=None):
    """Place the gauge points left to the learner, from the data of ``source``
    (:meth:`LinearForm.gauge_points <funcnets.learn.form.linear_form.LinearForm.gauge_points>`);
    ``ranges``: the scan's ranges of the functions' arguments, where it has them."""
    form.gauge.update(form.gauge_points(source, ranges))


def fix_gauge(form, C, d, system, weights, homogeneous, null_system=None):
    """The constraints ``(C, d)`` that fix a free direction of ``system``, or ``(None, d)``.

    :func:`~funcnets.learn.gauge.gauge_rows` keeps the user's constraints and
    the Step-4 ones that fix a direction the data leave free (the others go to
    ``form.dropped_constraints``); a homogeneous system (every equation reads
    ``... = 0``) left without a constraint is refused, its zero solution fitting trivially.
    """
    if len(C):
        C, d, dropped = gauge_rows(system, C, d, form.automatic, weights, homogeneous, null_system)
        form.dropped_constraints = [form.constraint_relations[k] for k in dropped]
    if len(C):
        return C, d
    if homogeneous:
        raise FitError(
            f"Every equation of '{form.spec.name}' reads (linear combination of unknowns) = 0 and no "
            "constraint fixes the scale, so the zero solution fits trivially. Add uniqueness "
            "constraints: simplify the network with fn.simplify (Step 4 supplies them) or pass "
            "constraints=['f(x0) - 1', ...] with points of your choice.")
    return None, d


def tensor_constraints(form, numeric, data, grid):
    """``(C, d)`` over the model's constants for a tensor block, or None."""
    shape = np.shape(data[form.tensor.output])
    n_out = shape[-1] if len(shape) == (3 if grid else 2) else 1
    parts = []
    if numeric is not None:
        parts.append(numeric.over(form.spec.constants, n_out))
    if form.constraint_relations:
        C, d = form.constraint_system(data)
        start = form.block(CONSTANTS).start
        C = np.asarray(C, dtype=float)[:, start:start + len(form.spec.constants)]
        d = np.asarray(d, dtype=float).reshape(len(C), -1)
        parts.append((C, np.repeat(d, n_out, axis=1) if d.shape[1] == 1 else d))
    if not parts:
        return None
    return np.vstack([C for C, _ in parts]), np.vstack([d for _, d in parts])


def smoothing_diagnostics(sol):
    """The smoothing choices of a solution (weight, GCV score, edf, the curve searched, the energy)."""
    out = {key: float(getattr(sol, key)) for key in ("penalty", "gcv", "edf", "gcv_weight")
           if getattr(sol, key) is not None}
    if sol.curve is not None:
        out["gcv_curve"] = sol.curve
    if sol.roughness is not None:  # the energy of a tensor block's penalty (the chosen one, "auto")
        out["roughness"] = sol.roughness
    if sol.roughness_gcv is not None:
        out["roughness_gcv"] = {k: None if v is None else float(v) for k, v in sol.roughness_gcv.items()}
    return out


def diagnostics(form, sol, method, data):
    out = {
        "method": method,
        "solver": sol.method,
        "rank": int(sol.rank),
        "condition": float(sol.condition),
        "n_coefficients": int(form.n_columns),
        "n_free": int(sol.n_free),
        "n_constraints": int(sol.n_constraints),
        "n_equations": int(sol.n_rows),
        "rss": [float(v) for v in np.atleast_1d(sol.rss)],
        "gauge": form.resolved_gauge(data) if form.gauge else {},
    }
    general = getattr(form, "general_constraints", None)
    if general:  # the general Step 4's constraints (funcnets.learn.form.step4), as the summary shows them
        out["step4"] = [f"{rel.lhs} = {rel.rhs}" for rel in general]
    dropped = getattr(form, "dropped_constraints", ())
    if dropped:  # Step-4 constraints that fixed no free direction (the bases or yours did)
        out["dropped_constraints"] = [str(rel) for rel in dropped]
    out.update(smoothing_diagnostics(sol))
    if sol.objective is not None:
        out["objective"] = [float(v) for v in sol.objective]
    return out
