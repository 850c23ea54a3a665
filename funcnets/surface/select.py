"""Model selection over the size of the control net (and the degree).

The paper (Sec. 6) fits every ``(M, N)`` in 4..8 x 4..8, tabulates training
and testing errors and picks the size that minimizes them.
:func:`select_surface` does the same for any data: every cell is a
:func:`~funcnets.surface.fit_surface` fit through the engine path, scored on

- the training points (always),
- held-out testing points (``test=(points, params)``), and/or
- ``cv``-fold cross-validation: the points are split at random into ``cv``
  folds; each fold is predicted by the fit on the others (grid points are
  split one by one, as scattered points).

The sizes share their work (:class:`funcnets.surface.sweep.SizeSweep`): each
one-dimensional design matrix is built once per size, an unweighted grid is
solved separably from one QR factorization per size and direction, and the
training folds of a cell are its normal equations minus those of the fold.
Every cell equals the engine fit at that size (:func:`fit_surface`), to rounding.

The chosen cell is the most parsimonious one that is nearly best: among the
cells whose selection error (test mean if given, else cross-validated RMS,
else training mean) is within ``tolerance`` (default 5 %) of the minimum,
the one with the fewest control points (then the lower degree, then the lower
error).  Without a tolerance, the error of a size that already represents the
surface keeps drifting with the noise, and larger nets win ties by chance.

For scattered points parameterized by ``"plane"``, the selection uses the
plane projection (no foot-point rounds); the returned surface at the chosen
size is then refitted with the full parameter correction.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> rng = np.random.default_rng(0)
>>> s, t = rng.random(400), rng.random(400)
>>> z = s**3 - t**2 + 0.01 * rng.standard_normal(400)
>>> sel = fn.surface.select_surface(z, params=(s, t), sizes=range(4, 7), cv=5)
>>> sel.best
(4, 4, 3)
>>> sel.surface.size
(4, 4)
"""

import itertools
from dataclasses import dataclass, field

import numpy as np

from .._blas import blas_threads
from .._progress import progress as progress_bar
from ..errors import FuncNetError, ParameterError
from ..learn import kfold_labels, nearly_best
from .learner import fit_in_memory
from .problem import SurfaceData, check_roughness, check_smoothing, prepare_data
from .bspline_surface import BSplineSurface, _degree_pair
from .sweep import SizeSweep

__all__ = ["select_surface", "SurfaceSelection", "TABLES"]

#: The error tables a selection can hold.
TABLES = ("train_mean", "train_rms", "test_mean", "test_rms", "cv_rms")


@dataclass
class SurfaceSelection:
    """Result of :func:`select_surface`.

    ``tables[name]`` is an array ``(len(degrees), len(sizes_s), len(sizes_t))``
    for each name in :data:`TABLES` that was computed (NaN where a fit failed,
    with the reason in ``failures``).  ``best`` is ``(M, N, degree)``;
    ``surface`` the fit there.
    """

    sizes_s: tuple
    sizes_t: tuple
    degrees: tuple
    tables: dict
    criterion: str
    best: tuple
    surface: BSplineSurface
    failures: dict = field(default_factory=dict)

    def table(self, name=None, degree=None):
        """A plain-text table (rows M, columns N) of one error measure."""
        name = name or self.criterion
        k = self.degrees.index(degree) if degree is not None else self.degrees.index(self.best[2])
        values = self.tables[name][k]
        head = "M \\ N " + "".join(f"{n:>10d}" for n in self.sizes_t)
        lines = [f"{name} (degree {self.degrees[k]})", head]
        for i, m in enumerate(self.sizes_s):
            cells = "".join(
                f"{v:>10.4g}" if np.isfinite(v) else f"{'-':>10}" for v in values[i]
            )
            lines.append(f"{m:>6d}" + cells)
        return "\n".join(lines)

    def to_dict(self):
        return {
            "sizes_s": list(self.sizes_s),
            "sizes_t": list(self.sizes_t),
            "degrees": list(self.degrees),
            "criterion": self.criterion,
            "best": list(self.best),
            "tables": {k: np.where(np.isfinite(v), v, None).tolist() for k, v in self.tables.items()},
        }


def select_surface(points, params=None, sizes=range(4, 9), degrees=3, knots="uniform",
                   weights=None, test=None, cv=None, tolerance=0.05, seed=0, *, smoothing=None,
                   roughness="auto", progress=True):
    """Fit every size (and degree) and choose the best one.

    Parameters
    ----------
    points, params, knots, weights
        As for :func:`~funcnets.surface.fit_surface`.
    sizes : iterable of int, or pair of iterables
        Control-point counts tried in s and t (the same in both by default).
    degrees : int or iterable of int
        Degrees tried (both directions get the same degree).
    test : (points, params), optional
        Testing points in the same layout, with their parameters.
    cv : int, optional
        Number of cross-validation folds (>= 2).
    tolerance : float
        Relative slack of the parsimony rule (see module docstring).
    seed : int
        Seed of the fold assignment.
    smoothing : None, float >= 0 or "gcv"
        As for :func:`~funcnets.surface.fit_surface`, for every size (with
        ``"gcv"`` the weight is chosen per size, and per training fold).
        Smoothed sizes are fitted one by one through the engine path.
    roughness : {"auto", "thin-plate", "thin-plate-3"}
        The energy ``smoothing`` weighs, as for ``fit_surface``.
    progress : bool
        Show a progress bar (tqdm, on stderr) over the sizes once the sweep has
        taken a second; never when stderr is not a terminal or
        ``FUNCNETS_PROGRESS=0`` (:mod:`funcnets._progress`).

    Returns
    -------
    SurfaceSelection
    """
    data = prepare_data(points, params, weights)
    smoothing = check_smoothing(smoothing, "select_surface")
    roughness = check_roughness(roughness, "select_surface")
    sizes_s, sizes_t = _size_lists(sizes)
    degrees = tuple(int(d) for d in np.atleast_1d(degrees))
    for d in degrees:
        _degree_pair(d, "select_surface")
    folds = None if cv is None else kfold_labels(data.n_points, cv, seed, "select_surface")
    test_data = prepare_data(*test) if test is not None else None
    if not (isinstance(tolerance, (int, float)) and tolerance >= 0):
        raise ParameterError(
            f"The 'tolerance' parameter of select_surface must be a float >= 0. Got {tolerance!r} instead."
        )
    shape = (len(degrees), len(sizes_s), len(sizes_t))
    names = ["train_mean", "train_rms"]
    names += ["test_mean", "test_rms"] if test_data is not None else []
    names += ["cv_rms"] if folds is not None else []
    tables = {name: np.full(shape, np.nan) for name in names}
    base = SurfaceData(data.layout, data.values, data.s, data.t, data.weights, "given")
    sweep = SizeSweep(base, knots, folds, smoothing, roughness)
    failures = {}
    cells = [(k, i, j) for k in range(len(degrees)) for i in range(len(sizes_s)) for j in range(len(sizes_t))]
    with blas_threads(max(sizes_s) * max(sizes_t), banded=True):
        for k, i, j in progress_bar(cells, total=len(cells), desc="select_surface: sizes", enabled=progress):
            M, N, p = sizes_s[i], sizes_t[j], degrees[k]
            try:
                cell = sweep.fit(M, N, p)
                tables["train_mean"][k, i, j] = cell.mean
                tables["train_rms"][k, i, j] = cell.rms
                if test_data is not None:
                    rms, mean, _ = test_data.distances(cell.surface)
                    tables["test_mean"][k, i, j], tables["test_rms"][k, i, j] = mean, rms
                if folds is not None:
                    tables["cv_rms"][k, i, j] = sweep.cv_rms(cell)
            except FuncNetError as err:
                failures[(M, N, p)] = str(err)
    criterion = "test_mean" if test_data is not None else ("cv_rms" if folds is not None else "train_mean")
    best = _parsimonious(tables[criterion], sizes_s, sizes_t, degrees, tolerance)
    if best is None:
        raise ParameterError(
            "No size could be fitted: " + "; ".join(f"{k}: {v}" for k, v in list(failures.items())[:3])
            + ". Choose smaller sizes or give more points."
        )
    surface = fit_in_memory(data, size=best[:2], degree=best[2], knots=knots, smoothing=smoothing, roughness=roughness)
    return SurfaceSelection(sizes_s, sizes_t, degrees, tables, criterion, best, surface, failures)


def _size_lists(sizes):
    if isinstance(sizes, tuple) and len(sizes) == 2 and not np.isscalar(sizes[0]):
        a, b = sizes
    else:
        a = b = sizes
    a, b = tuple(int(v) for v in a), tuple(int(v) for v in b)
    if not a or not b:
        raise ParameterError("The 'sizes' parameter of select_surface must not be empty.")
    if min(a + b) < 2:
        raise ParameterError(
            f"The 'sizes' parameter of select_surface must hold numbers of control points >= 2. "
            f"Got {sorted(set(a + b))} instead."
        )
    return a, b


def _parsimonious(table, sizes_s, sizes_t, degrees, tolerance):
    """``(M, N, degree)`` of the most parsimonious nearly best cell of ``table`` (the module
    docstring's rule, by :func:`~funcnets.learn.nearly_best`), or None where none was fitted."""
    cells = [(M, N, p) for p, M, N in itertools.product(degrees, sizes_s, sizes_t)]
    values = np.asarray(table, dtype=float).ravel()
    chosen = nearly_best(values, tolerance, key=lambda c: (cells[c][0] * cells[c][1], cells[c][2], values[c], cells[c]))
    return None if chosen is None else cells[chosen]
