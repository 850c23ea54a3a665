"""``fn.fit``: learn the neural functions of a functional network from data.

Steps 5 and 6 of Castillo's method, for any network built with the API:

1. the network is simplified (:func:`funcnets.simplify`) when it has
   coincident outputs, or taken as a :class:`~funcnets.simplify.Simplification`;
2. the outputs are turned into a residual linear in the coefficients
   (:mod:`funcnets.learn.linear_form`), and the Step 4 uniqueness constraints
   into rows ``C a = d``;
3. every learned function gets its basis (one for all, or a dict by name),
   whose domain / knots are learned from the training values;
4. the system is solved by constrained least squares
   (:mod:`funcnets.learn.lstsq`, optionally penalized,
   :mod:`funcnets.learn.penalty`), or by linear programming for minimax / L1
   (:mod:`funcnets.learn.lp`).  A single tensor-product block
   ``sum_ij P_ij f_i(s) f*_j(t)`` (:class:`~funcnets.learn.tensor_block.TensorBlock`)
   goes to the structured solver :func:`funcnets.learn.tensor.solve_tensor_lstsq`,
   which never forms the ``n x (M N)`` design matrix -- with its equality
   constraints and with ``penalty=`` as the thin-plate energy of the surface
   (:mod:`funcnets.learn.roughness`).

Examples
--------
A user-built network ``z = g(x) * y + h(y)``:

>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets.bases import Polynomial
>>> net = fn.Network("mine")
>>> x, y = net.inputs("x", "y")
>>> g, h = net.function("g"), net.function("h")
>>> z = net.output("z", net.neuron(fn.SUM, net.neuron(fn.PRODUCT, net.neuron(g, x), y), net.neuron(h, y)))
>>> rng = np.random.default_rng(1)
>>> data = {"x": rng.random(100), "y": rng.random(100)}
>>> data["z"] = (1 + data["x"] ** 2) * data["y"] + data["y"] ** 3
>>> fitted = fit(net, data, bases=Polynomial(3))  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
funcnets.errors.SingularSystemError: The least-squares system of 'mine' is singular ...

``g + c`` and ``h - c y`` fit equally well; a constraint fixes the gauge:

>>> fitted = fit(net, data, bases=Polynomial(3), constraints=["g(0) - 1"])
>>> fitted.training_errors["z"]["max"] < 1e-12
True
>>> fitted.diagnostics["solver"], fitted.diagnostics["rank"]
('qr', 7)
"""

import numbers

import numpy as np

from .._validation import check_choice, is_complex
from ..errors import DataError, FitError, ParameterError, SingularSystemError
from .constraints import CoefficientConstraints
from .fitted import FittedNetwork, error_summary
from .gauge import gauge_rows
from .linear_form import CONSTANTS, LinearForm
from .lp import solve_lp
from .lstsq import MAX_CONDITION, Solution, solve_lstsq
from .penalty import penalty_matrix
from .nonlinear import refine
from .projection import fit_projected, projected_constants
from .roughness import check_tensor_roughness, roughness_order
from .rank import fit_rank, rank_structure
from .spec import ModelSpec

__all__ = ["fit", "FormSystem", "METHODS", "with_uniqueness"]

#: The solvers, by ``method=`` name.
METHODS = ("lstsq", "minimax", "l1")
#: Largest dense Jacobian (entries) for which fit refines an inverted outer function itself.
REFINE_LIMIT = 4_000_000
#: Largest design matrix (entries) the general solver takes over when the tensor solver refuses.
TENSOR_FALLBACK_LIMIT = 50_000_000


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


def fit(network, data, bases, method="lstsq", penalty=None, constraints=None, weights=None,
        grid=False, max_condition=MAX_CONDITION, *, roughness="auto"):
    """Learn a network's unknown functions and constants from data.

    Parameters
    ----------
    network : Network, Simplification or ModelSpec
        The model.  A Network goes through Steps 3 and 4 first
        (:func:`funcnets.simplify`: its equations solved, its uniqueness
        constraints found), so it fits as its Simplification does.
    data : dict
        Input and output name -> array.  Inputs are 1-D of one length ``n``;
        an explicit output may be ``(n, d)`` (e.g. the x, y, z of surface
        points; all columns share one factorization).  With ``grid=True``
        (tensor-product models only) the two inputs are the grid lines
        ``(n_s,)`` and ``(n_t,)`` and the output is ``(n_s, n_t)`` or
        ``(n_s, n_t, d)``.
    bases : Basis or dict
        One basis family for every learned function and given family, or a
        dict name -> Basis.  Keys are learned function names, given family
        names (``"f"``, ``"f*"``: the family's i-th member is the basis' i-th
        function) or names of the original network's functions (their basis
        then serves the functions that replace them).
    method : {"lstsq", "minimax", "l1"}
        Least squares, minimax (Chebyshev) or least absolute deviations.
    penalty : None, float >= 0 or "gcv"
        Smoothness penalty weight (least squares only); "gcv" chooses it.
        Learned functions get their basis' penalty
        (:meth:`~funcnets.bases.Basis.penalty`); a tensor-product block gets
        the thin-plate energy of its surface
        (:func:`~funcnets.learn.roughness.thin_plate_penalty`).
    roughness : {"auto", "thin-plate", "thin-plate-3"}
        Which thin-plate energy a tensor-product block's penalty is: order 2
        (the bending energy, null space the planes), 3 (null space the
        quadratics; B-splines of degree >= 3), or ``"auto"`` (the default):
        with ``penalty="gcv"`` the one with the lower GCV score, else order 2
        (:mod:`funcnets.learn.roughness`; ``diagnostics["roughness"]`` says
        which).  Other models take only the default.
    constraints : dict, list or CoefficientConstraints, optional
        A dict of gauge values overriding the simplification's suggestions
        (e.g. ``{"x0": 0.5}``), a list of extra sympy equations / strings
        (``["f(0)", "Eq(f(1), 1)"]``; a bare expression means ``expr = 0``),
        which always hold: a uniqueness constraint of Step 4 is added only
        where it fixes a direction that neither these, the bases nor the data
        fix (those left out are in ``diagnostics["dropped_constraints"]``),
        or :class:`~funcnets.learn.constraints.CoefficientConstraints` on the
        model's constants (tensor-product models).
    weights : array, optional
        Nonnegative per-sample weights (shape ``(n,)``, or ``(n_s, n_t)`` on a grid).
    grid : bool
        Data on a rectangular grid (tensor-product models).
    max_condition : float
        Largest acceptable condition number before SingularSystemError.

    Returns
    -------
    FittedNetwork
    """
    # -- streamed / distributed input (funcnets.learn.chunked); plain arrays skip the import --
    if not (isinstance(data, dict) and all(type(v) is np.ndarray for v in data.values())):
        from .chunked import fit_streamed, is_streamed

        if is_streamed(data):
            network = with_uniqueness(network)
            _refuse_streamed_projection(network)
            return fit_streamed(network, data, bases, method, penalty, constraints, weights, grid,
                                max_condition, roughness=roughness)
    # -- end of streamed input --
    if not (isinstance(max_condition, numbers.Real) and max_condition >= 1):
        raise ParameterError(
            f"The 'max_condition' parameter of fit must be a number >= 1 (the largest condition "
            f"number of the design to trust). Got {max_condition!r} instead.")
    spec = ModelSpec.coerce(with_uniqueness(network))
    check_choice(method, "method", "fit", METHODS)
    penalty = _check_penalty(penalty, method)
    energy = roughness_order(roughness, "fit")
    if method == "lstsq" and penalty is None and rank_structure(spec) is not None:
        return fit_rank(spec, data, bases, constraints, weights)  # Aczel's all-unknown sum of products
    if projected_constants(spec) is not None:  # constants times unknown functions (bisymmetry)
        check_tensor_roughness(energy, False, spec.name)
        return fit_projected(spec, data, bases, method, penalty, constraints, weights)
    numeric = constraints if isinstance(constraints, CoefficientConstraints) else None
    form = LinearForm(spec, None if numeric is not None else constraints)
    tensor = form.tensor
    if numeric is not None and tensor is None:
        raise ParameterError(
            f"CoefficientConstraints apply to tensor-product models; '{spec.name}' is not one. "
            "Pass its constraints as equations: constraints=['f(0) - 1', ...].")
    data, vector = _check_data(spec, data, grid, tensor)
    weights = _check_weights(weights, data, spec, grid)
    fast = tensor is not None and method == "lstsq"
    check_tensor_roughness(energy, fast, spec.name)
    if grid and not fast:
        data, weights = _expand_grid(data, weights, tensor, spec)
        grid = False
    if fast and grid:
        (s, t), (fam_s, fam_t) = tensor.inputs, tensor.families
        form.attach_bases(bases, {}, given_values={fam_s: data[s], fam_t: data[t]})
    else:
        form.attach_bases(bases, data)
    held = fast and (penalty is not None or numeric is not None or bool(form.constraint_relations))
    if not held:  # a penalty or constraints may determine functions that see no data
        _check_enough_data(form, data, grid)
    coverage = penalty is None and not held
    if coverage:
        # the tensor block's coverage is checked only if its solve fails: a function without
        # data makes the structured system singular, and the check then names the empty spans
        _check_coverage(form, data, grid, None if fast else tensor)
    solution = design = structured_error = None
    if fast:
        try:
            design = tensor.design(form, data)  # built once: for the solve and the errors
            solution = tensor.solve(form, data, weights, grid, max_condition, design, penalty,
                                    _tensor_constraints(form, numeric, data, grid), energy)
        except SingularSystemError as err:
            structured_error = err
            if coverage:
                tensor.check_coverage(form, data)  # a BasisError that names the empty knot spans
            # the structured solver works on the normal equations; a system too ill-conditioned
            # for them may still be solved by QR when it fits in memory (unpenalized, unconstrained).
            design = None
            if held or _n_samples(data, grid) * form.n_columns > TENSOR_FALLBACK_LIMIT:
                raise
            if grid:
                data, weights = _expand_grid(data, weights, tensor, spec)
                grid = False
    if solution is None:
        try:
            solution = _solve_general(form, data, method, penalty, weights, max_condition)
        except SingularSystemError:
            if structured_error is None:
                raise
            raise structured_error from None  # it names the tensor functions without data
    diagnostics = _diagnostics(form, solution, method, data)
    coef = np.asarray(solution.coefficients, dtype=float)
    errors = solution.errors or _training_errors(form, coef, vector, data, grid, tensor, design)
    fitted = FittedNetwork(form, coef, diagnostics, vector, training_errors=errors)
    if method == "lstsq" and penalty is None and tensor is None and _refinable(form, coef, data):
        fitted = refine(fitted, data, weights)  # least squares in the outputs' own units
    return fitted


def _refuse_streamed_projection(model):
    """Variable projection (constants times unknown functions) reads its data many times."""
    names = projected_constants(model)
    if names is not None:
        raise DataError(
            f"'{ModelSpec.coerce(model).name}' is learned by variable projection (its constants "
            f"{', '.join(names)} multiply unknown functions), which needs its data in memory. "
            "Pass a dict of numpy arrays (read the chunks and concatenate them).")


def _refinable(form, coef, data):
    """An output learned through an inverted outer function, small enough for a dense Jacobian."""
    if coef.shape[1] != 1 or not any(o.transform is not None for o in form.outputs):
        return False
    return form.n_rows(data) * form.n_columns <= REFINE_LIMIT


# -- solving ------------------------------------------------------------------------
def _tensor_constraints(form, numeric, data, grid):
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


def with_uniqueness(model):
    """Steps 3 and 4 for a plain Network: its :func:`~funcnets.simplify.simplify` result
    (the simplified network and its uniqueness constraints); other models as they are."""
    from ..network import Network

    if not isinstance(model, Network):
        return model
    from ..simplify import simplify

    return simplify(model)


def _shuffled_outputs(form, data):
    """The design of ``data`` with the outputs shuffled: its free directions are the gauge.

    On exact data the solution of a homogeneous system is itself a null
    direction; shuffling the outputs (same values, so inside every basis
    domain) breaks the model's relation and leaves only what is free on any
    data (see :func:`funcnets.learn.gauge.gauge_rows`).
    """
    n = _n_samples(data, False)
    order = np.random.default_rng(0).permutation(n)
    shuffled = dict(data)
    for name in form.spec.outputs:
        shuffled[name] = np.asarray(data[name])[order]
    return FormSystem(form, shuffled)


def _solve_general(form, data, method, penalty, weights, max_condition):
    system = FormSystem(form, data)
    C, d = form.constraint_system(data)
    row_weights = None if weights is None else np.tile(weights, len(form.spec.outputs))
    if len(C):
        homogeneous = form.rhs_is_zero(data)
        C, d, dropped = gauge_rows(system, C, d, form.automatic, row_weights, homogeneous,
                                   _shuffled_outputs(form, data) if homogeneous else None)
        form.dropped_constraints = [form.constraint_relations[k] for k in dropped]
    if not len(C):
        _check_not_homogeneous(form, data)
    if method != "lstsq":
        A, b = system.full()
        return solve_lp(A, b, C if len(C) else None, d, row_weights, method, form.spec.name)
    P = penalty_matrix(form.blocks, form.n_columns) if penalty is not None else None
    return solve_lstsq(system, C if len(C) else None, d, row_weights, penalty, P, max_condition)


def _n_samples(data, grid):
    sizes = [len(v) for v in data.values()]
    return int(np.prod(sorted(sizes)[:2])) if grid else sizes[0]


def _check_not_homogeneous(form, data):
    if not form.rhs_is_zero(data):
        return
    raise FitError(
        f"Every equation of '{form.spec.name}' reads (linear combination of unknowns) = 0 and no "
        "constraint fixes the scale, so the zero solution fits trivially. Add uniqueness "
        "constraints: simplify the network with fn.simplify (Step 4 supplies them) or pass "
        "constraints=['f(x0) - 1', ...] with points of your choice."
    )


# -- validation ----------------------------------------------------------------------
def _check_penalty(penalty, method):
    if penalty is None:
        return None
    ok = penalty == "gcv" if isinstance(penalty, str) else (
        isinstance(penalty, numbers.Real) and not isinstance(penalty, bool) and np.isfinite(penalty)
        and penalty >= 0)
    if not ok:
        raise ParameterError(
            f"The 'penalty' parameter of fit must be None, a float >= 0 or 'gcv'. Got {penalty!r} instead.")
    if method != "lstsq":
        raise ParameterError(
            f"The 'penalty' parameter of fit must be None with method={method!r} (penalties apply "
            f"to least squares only). Got {penalty!r} instead.")
    return penalty


def _check_data(spec, data, grid, tensor):
    if not isinstance(data, dict):
        raise DataError(f"The data for '{spec.name}' must be a dict name -> array. Got {type(data).__name__}.")
    expected = list(spec.inputs) + list(spec.outputs)
    missing = [n for n in expected if n not in data]
    extra = [n for n in data if n not in expected]
    if missing or extra:
        raise DataError(
            f"The data for '{spec.name}' must hold the inputs {list(spec.inputs)} and outputs "
            f"{list(spec.outputs)}." + (f" Missing: {missing}." if missing else "")
            + (f" Not in the network: {extra}." if extra else ""))
    arrays = {}
    for name in expected:
        if is_complex(data[name]):
            raise DataError(f"The data entry '{name}' is complex; funcnets fits real data. Pass its "
                            "real part (.real) if the imaginary part is rounding noise.")
        try:
            arr = np.asarray(data[name], dtype=float)
        except (TypeError, ValueError) as err:
            raise DataError(f"The data entry '{name}' must be a numeric array of equal-length rows "
                            f"({err}).") from None
        if not np.all(np.isfinite(arr)):
            raise DataError(f"The data entry '{name}' has {int(np.sum(~np.isfinite(arr)))} non-finite "
                            f"value(s) (shape {arr.shape}). Remove or impute them.")
        arrays[name] = arr
    if grid:
        return _check_grid(spec, arrays, tensor)
    first = arrays[spec.inputs[0]] if spec.inputs else None
    n = first.shape[0] if first is not None and first.ndim else -1
    vector = {}
    for name, arr in arrays.items():
        is_output = name in spec.outputs
        if arr.ndim not in ((1, 2) if is_output else (1,)) or arr.shape[0] != n:
            shapes = {k: v.shape for k, v in arrays.items()}
            raise DataError(
                f"The data for '{spec.name}' must be 1-D arrays of one length (outputs may be "
                f"(n, d)). Got shapes {shapes}.")
        if is_output:
            vector[name] = arr.ndim == 2
    if n == 0:
        raise DataError(f"The data for '{spec.name}' have no samples.")
    return arrays, vector


def _check_grid(spec, arrays, tensor):
    if tensor is None:
        raise ParameterError(
            f"The 'grid' parameter of fit must be False for '{spec.name}': gridded data need a "
            "tensor-product model (one output sum_ij P_ij f_i(s) f*_j(t)). Got True instead.")
    s, t = tensor.inputs
    out = spec.outputs[0]
    z = arrays[out]
    ns, nt = len(arrays[s]), len(arrays[t])
    if arrays[s].ndim != 1 or arrays[t].ndim != 1 or z.ndim not in (2, 3) or z.shape[:2] != (ns, nt):
        raise DataError(
            f"With grid=True the data must be {s} (n_s,), {t} (n_t,) and {out} (n_s, n_t) or "
            f"(n_s, n_t, d). Got {s} {arrays[s].shape}, {t} {arrays[t].shape}, {out} {z.shape}.")
    return arrays, {out: z.ndim == 3}



def _check_weights(weights, data, spec, grid):
    if weights is None:
        return None
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"The 'weights' parameter of fit must be a nonnegative finite array, one weight per "
            f"sample. Got {type(weights).__name__} instead.") from None
    if grid:
        s, t = [n for n in spec.inputs][:2]
        shape = (len(data[s]), len(data[t]))
    else:
        shape = (len(data[spec.inputs[0]]),)
    if w.shape != shape or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ParameterError(
            f"The 'weights' parameter of fit must be a nonnegative finite array of shape {shape}. "
            f"Got shape {w.shape} instead.")
    if w.size and not np.any(w > 0):
        raise ParameterError("The 'weights' parameter of fit must give some sample a weight > 0. "
                             "Got all weights zero instead.")
    return w


def _expand_grid(data, weights, tensor, spec):
    s, t = tensor.inputs
    out = spec.outputs[0]
    S, T = np.meshgrid(data[s], data[t], indexing="ij")
    z = data[out]
    flat = {s: S.ravel(), t: T.ravel(), out: z.reshape(S.size, *z.shape[2:])}
    return flat, None if weights is None else weights.ravel()


def _check_enough_data(form, data, grid):
    n_rows = _n_samples(data, grid) * len(form.spec.outputs)
    n_constraints = _n_sure_constraints(form)
    n_free = form.n_columns - n_constraints
    if n_rows < n_free:
        owners = ", ".join(b.name if b.basis is not None else "the constants" for b in form.blocks)
        raise DataError(
            f"{n_rows} equations ({_n_samples(data, grid)} samples) cannot determine the {n_free} "
            f"free coefficients of {owners} ({form.n_columns} coefficients, "
            f"{n_constraints} constraint{'s' if n_constraints != 1 else ''}). "
            "Use fewer basis functions or more data.")


def _n_sure_constraints(form):
    """The constraints that will hold: the user's, or else Step 4's (some may prove redundant)."""
    user = sum(1 for auto in form.automatic if not auto)
    return user if user else len(form.automatic)


def _check_coverage(form, data, grid, tensor):
    values = form.argument_values(data) if form.functions else {}
    for name, basis in form.bases.items():
        basis.check_coverage(values[name])
    if tensor is not None:
        tensor.check_coverage(form, data)


# -- reporting ------------------------------------------------------------------------
def _diagnostics(form, sol, method, data):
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
    dropped = getattr(form, "dropped_constraints", ())
    if dropped:  # Step-4 constraints that fixed no free direction (the bases or yours did)
        out["dropped_constraints"] = [str(rel) for rel in dropped]
    for key in ("penalty", "gcv", "edf", "gcv_weight"):
        if getattr(sol, key) is not None:
            out[key] = float(getattr(sol, key))
    if sol.curve is not None:
        out["gcv_curve"] = sol.curve
    if sol.roughness is not None:  # the energy of a tensor block's penalty (the chosen one, "auto")
        out["roughness"] = sol.roughness
    if sol.roughness_gcv is not None:
        out["roughness_gcv"] = {k: None if v is None else float(v) for k, v in sol.roughness_gcv.items()}
    if sol.objective is not None:
        out["objective"] = [float(v) for v in sol.objective]
    return out


def _training_errors(form, coef, vector, data, grid, tensor, design=None):
    if tensor is not None:
        return tensor.errors(form, coef, data, grid, design=design)
    if all(o.explicit for o in form.outputs):
        return _residual_errors(form, data, coef)
    try:
        return FittedNetwork(form, coef, {}, vector).errors(data)  # what the fitted model predicts
    except (FitError, DataError):
        # an implicit output whose learned function cannot be inverted everywhere: report the
        # residual of the linear system instead of the prediction error.
        errors = {}
        for k, output in enumerate(form.outputs):
            n = len(data[form.spec.inputs[0]])
            A, b = form._assemble_output(output, data, n)
            errors[output.name] = {**error_summary(b - A @ coef), "residual": True}
        return errors


def _residual_errors(form, data, coef):
    """Prediction errors of explicit outputs from one pass over the residual ``b - A a``."""
    n = len(data[form.spec.inputs[0]])
    stats = {o.name: [0.0, 0.0, 0.0, 0] for o in form.outputs}
    for rows, A, b in form.chunks(data):
        name = form.outputs[rows.start // n].name
        r = np.abs(b - A @ coef)
        acc = stats[name]
        acc[0] += float(np.sum(r**2))
        acc[1] += float(np.sum(r))
        acc[2] = max(acc[2], float(np.max(r, initial=0.0)))
        acc[3] += r.size
    return {name: {"rmse": float(np.sqrt(sq / max(k, 1))), "mae": ab / max(k, 1), "max": mx}
            for name, (sq, ab, mx, k) in stats.items()}
