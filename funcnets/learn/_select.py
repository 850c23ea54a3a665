"""``fn.select``: model selection and validation (Step 7 of the method).

Fits a model for every combination of a grid of parameters (basis sizes,
degrees, family sizes ``M``, ``N`` of a tensor-product surface, ...) and
tabulates, like Tables 2-10 of Iglesias et al. (2004), the errors on the
training data, on test data (when given), the k-fold cross-validated error
(``cv=k``) and the minimum description length ::

    MDL = (n / 2) log(RSS / n) + (p / 2) log(n)

(``n`` residual values, ``p`` free coefficients; Castillo et al. 2005,
sec. 4.5, after Rissanen).  The best candidate minimizes the chosen
criterion; it is refitted on all data.

Grid parameters are passed by name to ``model`` and ``bases`` when they are
callables (each gets the parameters its signature accepts), so both the
network's structure and the basis can vary.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets.bases import Polynomial
>>> from funcnets.learn import select
>>> rng = np.random.default_rng(0)
>>> x = rng.random(80); y = rng.random(80)
>>> data = {"x_1": x, "x_2": y, "z": x**3 + y}
>>> sel = select(fn.models.additive(2), data, {"degree": [1, 2, 3, 4]},
...              bases=lambda degree: Polynomial(degree), constraints=["f_2(0)"],
...              cv=4, progress=False)
>>> sel.best
{'degree': 3}
>>> [round(row["cv_rmse"], 3) for row in sel.table][:2]
[0.126, 0.021]
>>> sel.table[2]["cv_rmse"] < 1e-12          # degree 3 represents x**3 exactly
True
"""

import inspect
import itertools
import math

import numpy as np

from .._progress import progress as progress_bar
from ..errors import FuncNetError, ParameterError
from .._validation import check_choice, check_int
from .solvers._fit import fit
from .fitted import error_summary
from .tensor import ErrorStats
from ..errors import DataError
from .solvers.problem import check_problem
from .solvers.system import expand_grid
from ..bases import Basis
from .._figures import heat_map

__all__ = ["select", "Selection", "CRITERIA", "kfold_labels", "cross_validated", "nearly_best"]

#: Table columns that can be used as the selection criterion.
CRITERIA = ("test_rmse", "test_mae", "test_max", "cv_rmse", "mdl", "train_rmse", "train_mae", "train_max")


class Selection:
    """The result of :func:`select`.

    Attributes
    ----------
    table : list of dict
        One row per candidate: the grid parameters, ``train_rmse``,
        ``train_mae``, ``train_max``, ``test_*`` (with test data),
        ``cv_rmse`` (with ``cv``), ``mdl``, ``n_free`` and ``error`` (the
        message when the candidate could not be fitted, else None).
    best : dict
        Grid parameters of the best candidate.
    best_fitted : FittedNetwork
        The best candidate refitted on all the data.
    criterion : str
        The column minimized.
    parameters : tuple of str
        The grid's parameter names, in order.
    """

    def __init__(self, table, parameters, criterion, best, best_fitted):
        self.table, self.parameters, self.criterion = table, parameters, criterion
        self.best, self.best_fitted = best, best_fitted

    @property
    def columns(self):
        return list(self.table[0]) if self.table else []

    def values(self, column):
        """The ``column`` as an array over the grid (shape: one axis per parameter)."""
        axes = [list(dict.fromkeys(row[p] for row in self.table)) for p in self.parameters]
        out = np.full([len(a) for a in axes], np.nan)
        for row in self.table:
            idx = tuple(axes[k].index(row[p]) for k, p in enumerate(self.parameters))
            value = row.get(column)
            out[idx] = np.nan if value is None else value
        return out, axes

    def to_text(self, columns=None):
        """The table as aligned text (best row marked with ``*``); a candidate that could not be
        fitted is marked ``!`` and its reason listed below the table."""
        columns = columns or [c for c in self.columns if c != "error"]
        rows = [[_fmt(row.get(c)) for c in columns] for row in self.table]
        widths = [max(len(c), *(len(r[k]) for r in rows)) for k, c in enumerate(columns)]
        lines = ["  " + "  ".join(c.rjust(w) for c, w in zip(columns, widths))]
        failed = []
        for row, cells in zip(self.table, rows):
            mark = "*" if all(row[p] == self.best[p] for p in self.parameters) else " "
            if row.get("error"):
                mark = "!"
                failed.append(row)
            lines.append(mark + " " + "  ".join(c.rjust(w) for c, w in zip(cells, widths)))
        for row in failed:
            where = ", ".join(f"{p}={row[p]}" for p in self.parameters)
            lines.append(f"! {where}: {row['error']}")
        return "\n".join(lines)

    def __str__(self):
        return self.to_text()

    def __repr__(self):
        return f"<Selection of {len(self.table)} candidates by {self.criterion}: best {self.best}>"

    def plot(self, value=None, ax=None, log=True):
        """Heat map of ``value`` (default: the criterion) over one or two grid parameters."""
        from matplotlib.figure import Figure  # no pyplot: the user's backend is left alone
        from matplotlib.colors import LogNorm

        value = value or self.criterion
        if len(self.parameters) > 2:
            raise ParameterError(
                "The heat map of Selection.plot shows one or two grid parameters. Got "
                f"{len(self.parameters)} ({', '.join(self.parameters)}) instead.")
        grid, axes = self.values(value)
        if grid.ndim == 1:
            grid, axes = grid[None, :], [[""], axes[0]]
        if ax is None:
            ax = Figure(figsize=(1.0 + 0.9 * grid.shape[1], 1.0 + 0.7 * grid.shape[0])).subplots()
        positive = np.all(grid[np.isfinite(grid)] > 0)
        norm = LogNorm() if log and positive and np.isfinite(grid).any() else None

        names = list(self.parameters)
        ax.set_xlabel(names[-1])
        if len(names) == 2:
            ax.set_ylabel(names[0])
        ax.set_title(value)
        texts = np.vectorize(_fmt, otypes=[object])(grid)
        heat_map(ax, grid, axes[0], axes[1], texts, np.full(grid.shape, "white"), cmap="viridis_r",
                 norm=norm, aspect="auto", fontsize=8)
        return ax.figure


def select(model, data, candidates=None, *, bases, test=None, cv=None, criterion=None, progress=True,
           random_state=0, **fit_kwargs):
    """Fit every candidate of ``candidates`` and tabulate training, test, CV errors and MDL.

    Parameters
    ----------
    model : Network, Simplification, ModelSpec or callable
        The model, or ``model(**params)`` returning one (e.g.
        ``lambda M, N: fn.models.tensor_product_surface(M - 1, N - 1)``).
    data : dict
        Training data (as for :func:`fit`).
    candidates : dict
        The grid of parameters: name -> list of values; every combination is
        a candidate.  (Its old keyword name ``grid=`` is still taken when
        given a dict; ``grid=True`` is fit's flag for gridded data.)
    bases : Basis, dict or callable
        As for :func:`fit`, or ``bases(**params)`` returning them.
    test : dict, optional
        Held-out data; adds ``test_rmse``, ``test_mae``, ``test_max``.
    cv : int >= 2, optional
        Number of folds of k-fold cross-validation (scattered data only).
    criterion : str, optional
        Column to minimize (one of :data:`CRITERIA`); defaults to
        ``test_rmse`` with test data, else ``cv_rmse`` with ``cv``, else ``mdl``.
    progress : bool
        Show a progress bar (tqdm) while fitting.
    random_state : int
        Seed of the fold assignment.
    **fit_kwargs
        Passed to :func:`fit` (``method``, ``penalty``, ``constraints``,
        ``grid=True`` for gridded data, ...).
    """
    if isinstance(fit_kwargs.get("grid"), dict):  # the candidates by their old keyword name
        if candidates is not None:
            raise ParameterError("select takes its grid of candidates once: as 'candidates' (its third "
                                 "argument) or by the old name 'grid='. Got both.")
        candidates = fit_kwargs.pop("grid")
    candidates = _check_grid(candidates, model, bases)
    criterion = _check_criterion(criterion, test, cv)
    _check_fit_kwargs(fit_kwargs)
    gridded = bool(fit_kwargs.get("grid", False))
    names = tuple(candidates)
    combos = list(itertools.product(*candidates.values()))
    if test is not None:
        _check_test(test, _call(model, dict(zip(names, combos[0]))), gridded)
    if cv and gridded:
        raise ParameterError("The 'cv' parameter of select must be None for gridded data (grid=True). "
                             f"Got {cv!r} instead.")
    folds = kfold_labels(len(next(iter(data.values()))), cv, random_state, "select") if cv else None
    table = []
    for values in progress_bar(combos, total=len(combos), desc="select", enabled=progress):
        params = dict(zip(names, values))
        table.append(_evaluate(params, model, bases, data, test, folds, fit_kwargs))
    chosen = nearly_best([row.get(criterion) for row in table])
    if chosen is None:
        errors = "; ".join(sorted({row["error"] for row in table if row["error"]}))
        raise ParameterError(f"No candidate of the grid could be fitted ({errors}).")
    best = {p: table[chosen][p] for p in names}
    best_fitted = fit(_call(model, best), data, bases=_call(bases, best), **fit_kwargs)
    return Selection(table, names, criterion, best, best_fitted)


#: What select passes on to fit (its own arguments are named in its signature).
_FIT_OPTIONS = tuple(n for n in inspect.signature(fit).parameters if n not in ("network", "data", "bases"))


def _check_fit_kwargs(fit_kwargs):
    unknown = [k for k in fit_kwargs if k not in _FIT_OPTIONS]
    if unknown:
        raise ParameterError(
            f"select passes its other keyword arguments to fit, which takes {', '.join(_FIT_OPTIONS)}. "
            f"Got the unknown {', '.join(map(repr, unknown))}.")


def _check_test(test, model, grid):
    """The held-out data checked once, as fit checks training data (DataError naming 'test')."""
    try:
        check_problem(model, test, None, grid=grid)
    except DataError as err:
        raise DataError(f"The 'test' data of select: {err}") from None


def _evaluate(params, model, bases, data, test, folds, fit_kwargs):
    row, grid = dict(params), fit_kwargs.get("grid", False)
    try:
        fitted = fit(_call(model, params), data, bases=_call(bases, params), **fit_kwargs)
        train = _residual(fitted, data, grid)
        row.update(_summary("train", train))
        if test is not None:
            row.update(_summary("test", _residual(fitted, test, grid)))
        if folds is not None:
            row["cv_rmse"] = _cv_rmse(params, model, bases, data, folds, fit_kwargs)
        n, p = train.size, fitted.diagnostics["n_free"]
        rss = float(np.sum(train**2))
        row["mdl"] = 0.5 * n * math.log(max(rss / n, 1e-300)) + 0.5 * p * math.log(n)
        row["n_free"] = p
        row["error"] = None
    except FuncNetError as err:  # the columns of a fitted row, in its order, NaN
        parts = ("train",) + (("test",) if test is not None else ())
        row.update(dict.fromkeys([f"{part}_{k}" for part in parts for k in ("rmse", "mae", "max")], math.nan))
        row.update(dict.fromkeys(["cv_rmse"] if folds is not None else [], math.nan), mdl=math.nan, n_free=None,
                   error=f"{type(err).__name__}: {str(err).split('. ')[0]}")
    return row


def _residual(fitted, data, grid):
    if grid:
        form = fitted._form
        data = expand_grid(data, None, form.tensor.inputs, form.spec.outputs[0])[0]
    pred = fitted.predict(**{k: np.asarray(data[k], float) for k in fitted.input_names})
    pred = pred if isinstance(pred, dict) else {fitted.output_names[0]: pred}
    parts = [np.asarray(data[name], float).reshape(pred[name].shape) - pred[name] for name in pred]
    return np.concatenate([p.ravel() for p in parts])


def _summary(prefix, residual):
    return {f"{prefix}_{k}": v for k, v in error_summary(residual).items()}


def _cv_rmse(params, model, bases, data, folds, fit_kwargs):
    def held_out(k):
        train = {name: np.asarray(v)[folds != k] for name, v in data.items()}
        held = {name: np.asarray(v)[folds == k] for name, v in data.items()}
        fitted = fit(_call(model, params), train, bases=_call(bases, params), **fit_kwargs)
        return _residual(fitted, held, False)

    return cross_validated(folds, held_out).summary()["rmse"]


def cross_validated(folds, held_out):
    """The errors of k-fold cross-validation, summed over the folds: the one cross-validation loop.

    ``folds`` holds the fold of every sample (:func:`kfold_labels`); ``held_out(k)``
    returns the residuals at the samples of fold ``k`` of the fit to the other folds,
    ``(n_k,)`` or ``(n_k, d)`` (a row per sample).  Returns their
    :class:`~funcnets.learn.tensor.ErrorStats` (the one error sum of the learners):
    ``summary()["rmse"]`` is the RMS of every residual value (:func:`select`'s
    ``cv_rmse``), ``summary()["distance_rms"]`` the RMS of each sample's residual length
    (:func:`funcnets.surface.select_surface`'s ``cv_rms``, the distance of a point).

    >>> folds = kfold_labels(6, 3)
    >>> stats = cross_validated(folds, lambda k: np.full((np.sum(folds == k), 2), 0.5 * k))
    >>> round(stats.summary()["distance_rms"], 6), round(stats.summary()["rmse"], 6)
    (0.912871, 0.645497)
    """
    stats = ErrorStats()
    for k in range(int(np.max(folds)) + 1):
        r = np.asarray(held_out(k), dtype=float)
        stats.add(r.reshape(len(r), -1))
    return stats


def kfold_labels(n, cv, seed=0, owner="kfold_labels"):
    """The fold ``0 .. cv - 1`` of each of ``n`` samples: as balanced as ``n`` allows, in random order.

    The one k-fold splitter: :func:`select` and :func:`funcnets.surface.select_surface` draw
    their folds with it, so the same seed gives the same folds.  ``cv`` must be an int in
    ``[2, n]`` (else a ParameterError naming ``owner``, the function asking).

    >>> labels = kfold_labels(7, 3, seed=0)
    >>> sorted(labels.tolist())
    [0, 0, 0, 1, 1, 2, 2]
    """
    cv = check_int(cv, "cv", owner, minimum=2, maximum=n)
    return np.random.default_rng(seed).permutation(np.arange(n) % cv)


def nearly_best(scores, tolerance=0.0, key=None):
    """The first (or least by ``key(index)``) of the ``scores`` within ``tolerance`` of the least;
    None where none is finite (NaN, None: not fitted).

    >>> nearly_best([3.0, None, 1.0, 1.02]), nearly_best([3.0, None, 1.0, 1.02], 0.05, key=lambda k: -k)
    (2, 3)
    """
    scores = np.asarray(scores, dtype=float).ravel()
    fitted = np.isfinite(scores)
    if not fitted.any():
        return None
    near = np.flatnonzero(fitted & (scores <= np.min(scores[fitted]) * (1 + tolerance)))
    return int(near[0] if key is None else min(near, key=key))


def _call(obj, params):
    if not _is_factory(obj):
        return obj
    accepted = inspect.signature(obj).parameters
    return obj(**{k: v for k, v in params.items() if k in accepted})


def _is_factory(obj):
    return callable(obj) and not isinstance(obj, (Basis, dict)) and not hasattr(obj, "neural_functions")


def _check_grid(grid, model, bases):
    if not isinstance(grid, dict) or not grid or not all(
            isinstance(v, (list, tuple, range)) and len(v) for v in grid.values()):
        raise ParameterError("The 'candidates' parameter of select must be a non-empty dict of parameter "
                             f"name -> non-empty list of values. Got {grid!r} instead.")
    accepted = set()
    for obj in (model, bases):
        if _is_factory(obj):
            accepted |= set(inspect.signature(obj).parameters)
    unused = [p for p in grid if p not in accepted]
    if unused:
        raise ParameterError(
            f"The 'candidates' parameter of select names {unused}, which neither 'model' nor 'bases' "
            "accepts. Pass callables taking these parameters, e.g. bases=lambda degree: "
            "Polynomial(degree).")
    return {k: list(v) for k, v in grid.items()}


def _check_criterion(criterion, test, cv):
    if criterion is None:
        return "test_rmse" if test is not None else "cv_rmse" if cv else "mdl"
    check_choice(criterion, "criterion", "select", CRITERIA)
    if criterion.startswith("test") and test is None or criterion == "cv_rmse" and not cv:
        raise ParameterError(f"The 'criterion' parameter of select is {criterion!r}, which needs "
                             f"{'test data (test=...)' if criterion.startswith('test') else 'cv=k'}.")
    return criterion


def _fmt(value):
    if value is None:
        return "-"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3g}"
    return str(value)
