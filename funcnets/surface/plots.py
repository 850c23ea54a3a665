"""Pictures of B-spline surfaces and of model-selection tables (matplotlib).

- :func:`plot_surface` -- a fitted surface over its data points, with the control net;
- :func:`plot_error_table` -- a heat map of one error table (rows M, columns N);
- :func:`plot_selection` -- the heat maps of a :class:`~funcnets.surface.SurfaceSelection`;
- :func:`plot_surfaces` -- several surfaces side by side (the paper's Fig. 3);
- :func:`plot_gcv` -- the GCV curve searched by ``fit_surface(..., smoothing="gcv")``.

Every function returns the matplotlib Figure and, with ``path``, also saves
it atomically in the format of the path's suffix (``.png``, ``.svg``,
``.pdf``, ...; no suffix: PNG), with :func:`funcnets._figures.save_figure`,
the saver of every picture funcnets draws.  A suffix that is not a picture
format raises :class:`~funcnets.errors.ParameterError`.

This module imports matplotlib: :mod:`funcnets.surface` does not import it
(``import funcnets`` stays fast).  ``funcnets.surface_plots`` is its old name.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets.surface.plots import plot_surface
>>> u = np.linspace(0, 1, 10)
>>> S, T = np.meshgrid(u, u, indexing="ij")
>>> grid = np.stack([S, T, S * T], axis=-1)
>>> surf = fn.surface.fit_surface(grid, params="uniform", size=(4, 4))
>>> fig = plot_surface(surf, points=grid)
>>> len(fig.axes)
1
"""

import numpy as np
from matplotlib.figure import Figure  # no pyplot: the user's backend is left alone
from matplotlib.patches import Rectangle

from .._figures import heat_map, save_figure
from ..errors import ParameterError

__all__ = ["plot_surface", "plot_error_table", "plot_selection", "plot_surfaces", "plot_gcv", "plot_map"]

_DPI = 120


def _save(fig, path):
    if path is not None:
        save_figure(fig, path, _DPI)
    return fig


#: Data points drawn over a surface at most: beyond, an even subsample (the count is in the legend).
MAX_DRAWN_POINTS = 1500


def _drawn_points(X):
    """An even subsample of the rows of ``X``, at most :data:`MAX_DRAWN_POINTS` (every k-th row)."""
    step = -(-len(X) // MAX_DRAWN_POINTS)
    return X[::step]


def _dot_size(n):
    """Marker area (points^2) of ``n`` data dots: about the same ink for any count, so that
    the dots show on the surface, and a hole in them too, without covering it.

    >>> _dot_size(100), _dot_size(900), _dot_size(1500)
    (8.0, 6.0, 3.6)
    """
    return float(min(8.0, max(2.0, 5400 / n)))


def _draw_surface(ax, surface, points=None, control_net=True, resolution=40, title=None):
    from matplotlib.ticker import MaxNLocator

    surf3 = surface.as_3d()
    u = np.linspace(0, 1, resolution)
    P = surf3(u, u, grid=True)
    # lighter under data, so that the dots (and a hole in them) show; opaque enough alone to read its shape
    ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], cmap="viridis", alpha=0.8 if points is None else 0.55,
                    linewidth=0, antialiased=True, rcount=resolution, ccount=resolution)
    if points is not None:
        X = np.asarray(points, dtype=float).reshape(-1, np.shape(points)[-1])
        if X.shape[1] == 3:  # few, small and light enough that the surface and its holes show
            shown = _drawn_points(X)
            what = "data" if len(shown) == len(X) else f"data ({len(shown)} of {len(X)} shown)"
            ax.scatter(shown[:, 0], shown[:, 1], shown[:, 2], s=_dot_size(len(shown)), c="k", alpha=0.7,
                       linewidths=0,
                       depthshade=False, label=what)
    if control_net:
        C = surf3.control_points
        for i in range(C.shape[0]):
            ax.plot(C[i, :, 0], C[i, :, 1], C[i, :, 2], color="tab:red", lw=0.8)
        for j in range(C.shape[1]):
            ax.plot(C[:, j, 0], C[:, j, 1], C[:, j, 2], color="tab:red", lw=0.8)
        weights = getattr(surf3, "weights", None)  # a NURBS: the points coloured and sized by weight
        if weights is None:
            ax.scatter(C[..., 0].ravel(), C[..., 1].ravel(), C[..., 2].ravel(), s=10,
                       c="tab:red", depthshade=False, label="control net")
        else:
            w = weights.ravel() / weights.max()
            dots = ax.scatter(C[..., 0].ravel(), C[..., 1].ravel(), C[..., 2].ravel(), s=10 + 40 * w,
                              c=w, cmap="plasma", vmin=0, vmax=1, depthshade=False,
                              label="control net (colour: weight / largest)")
            ax.figure.colorbar(dots, ax=ax, shrink=0.6, label="weight / largest weight")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # few ticks, so that "-1.00-0.75-0.50" cannot happen
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=8)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    if title:
        ax.set_title(title, fontsize=11)


def plot_surface(surface, points=None, control_net=True, path=None, title=None, resolution=40):
    """A fitted surface (shaded), its data points (black) and its control net (red).

    At most :data:`MAX_DRAWN_POINTS` data points are drawn (an even subsample of
    larger clouds, said in the legend), small and translucent, so that the
    surface, and any hole in the data, stays visible.
    """
    fig = Figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    M, N = surface.size
    kind = "NURBS" if hasattr(surface, "weights") else "B-spline"
    _draw_surface(ax, surface, points, control_net, resolution,
                  title or f"{kind} surface, {M} x {N} control points")
    if points is not None or control_net:
        ax.legend(loc="upper left", fontsize=8, frameon=False, markerscale=2)
    return _save(fig, path)


def _table_size(n_rows, n_cols):
    """Inches of one heat map: room for a four-character number in every cell."""
    return max(3.6, 0.5 * n_cols + 1.9), max(3.0, 0.36 * n_rows + 1.3)


def _common_scale(values):
    """The power of ten that the numbers of a table are written in (0: as they are).

    >>> _common_scale(np.array([0.0157, 0.0212])), _common_scale(np.array([3.5, 12.0]))
    (-2, 0)
    """
    finite = np.abs(values[np.isfinite(values) & (values != 0)])
    if not finite.size:
        return 0
    exponent = int(np.floor(np.log10(finite.max())))
    return exponent if exponent < -1 or exponent > 2 else 0


def plot_error_table(table, sizes_s, sizes_t, ax=None, title=None, best=None, fmt=None):
    """Heat map of a (len(sizes_s), len(sizes_t)) error table; the ``best`` cell boxed.

    The numbers are written with three significant digits in a power of ten
    common to the table (said in the title: "(x 10^-2)"), so that they fit
    their cells; ``fmt`` (a format string such as ``"{:.3g}"``) writes them as
    given instead.
    """
    values = np.asarray(table, dtype=float)
    if ax is None:
        fig = Figure(figsize=_table_size(*values.shape))
        ax = fig.subplots()
    else:
        fig = ax.figure
    shown = np.log10(np.where(values > 0, values, np.nan))
    finite = shown[np.isfinite(shown)]
    middle = (finite.min() + finite.max()) / 2 if finite.size else 0
    scale = 0 if fmt is not None else _common_scale(values)
    write = (fmt or "{:.3g}").format
    texts = np.array([[write(v / 10.0**scale) if np.isfinite(v) else None for v in row] for row in values],
                     dtype=object).reshape(values.shape)
    colours = np.where(shown > middle, "white", "black")
    ax.set_xlabel("N")
    ax.set_ylabel("M")
    if best is not None:
        i, j = list(sizes_s).index(best[0]), list(sizes_t).index(best[1])
        # the report's blue outline: it shows on the pale best cell, where cyan did not
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="#1f62b4", lw=2.5))
    if title or scale:
        unit = rf" ($\times 10^{{{scale}}}$)" if scale else ""
        ax.set_title(f"{title or ''}{unit}", fontsize=9)
    heat_map(ax, shown, sizes_s, sizes_t, texts, colours, cmap="magma_r", fontsize=8,
             colorbar={"shrink": 0.8, "label": "log10(error)"})
    return fig


def plot_selection(selection, path=None):
    """Heat maps of every table of a :class:`~funcnets.surface.SurfaceSelection` (best degree)."""
    names = list(selection.tables)
    k = selection.degrees.index(selection.best[2])
    width, height = _table_size(len(selection.sizes_s), len(selection.sizes_t))
    # two tables a row: a row of four is too wide to read once a page scales it to its width
    cols = min(2, len(names))
    rows = -(-len(names) // cols)
    fig = Figure(figsize=(width * cols, height * rows + 0.4))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes.ravel(), names):
        plot_error_table(selection.tables[name][k], selection.sizes_s, selection.sizes_t, ax=ax,
                         title=name.replace("_", " "), best=selection.best[:2])
    fig.suptitle(f"Model selection (degree {selection.best[2]}): best (M, N) = "
                 f"{selection.best[:2]} by {selection.criterion.replace('_', ' ')}", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_surfaces(surfaces, titles=None, points=None, path=None, control_net=False):
    """Several surfaces on a 2-column grid (the paper's Fig. 3 with four)."""
    n = len(surfaces)
    rows = (n + 1) // 2
    fig = Figure(figsize=(10, 4.6 * rows))
    for k, surf in enumerate(surfaces):
        ax = fig.add_subplot(rows, 2, k + 1, projection="3d")
        data = None if points is None else points[k]
        _draw_surface(ax, surf, data, control_net, 36, None if titles is None else titles[k])
    fig.tight_layout()
    return _save(fig, path)


def plot_gcv(result, path=None, ax=None):
    """The GCV score against the smoothing weight, with the chosen weight marked.

    Parameters
    ----------
    result : BSplineSurface or FittedNetwork
        Fitted with ``smoothing="gcv"`` (``fit_surface``) or ``penalty="gcv"``
        on a tensor-product model (``fn.fit``): its metadata (diagnostics)
        hold ``gcv_curve``.  With ``roughness="auto"`` a dotted line marks the
        best score of the energy that was not chosen.
    path : str, optional
        Where to save the picture.
    ax : matplotlib Axes, optional
        Draw into it instead of a new figure.

    Examples
    --------
    >>> import numpy as np
    >>> from funcnets.surface import fit_surface
    >>> rng = np.random.default_rng(0)
    >>> x, y = rng.random((2, 400))
    >>> surf = fit_surface(np.c_[x, y, np.sin(3 * x) + 0.1 * rng.standard_normal(400)],
    ...                    params="xy", size=8, smoothing="gcv")
    >>> fig = plot_gcv(surf)
    >>> fig.axes[0].get_xscale()
    'log'
    """
    meta = getattr(result, "metadata", None)
    if meta is None:
        meta = getattr(result, "diagnostics", {})
    curve = meta.get("gcv_curve")
    if curve is None:
        raise ParameterError(
            "plot_gcv needs a fit whose smoothing weight was chosen by GCV: fit_surface(..., "
            "smoothing='gcv') or fn.fit(..., penalty='gcv') on a tensor-product model.")
    w = np.asarray(curve["weights"], dtype=float)
    score = np.array([np.nan if v is None else v for v in curve["scores"]], dtype=float)
    if ax is None:
        fig = Figure(figsize=(5.5, 3.6))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    energy = meta.get("roughness")
    ax.plot(w, score, color="tab:blue", lw=1.5, label="GCV score" + (f", {energy}" if energy else ""))
    chosen = meta.get("smoothing", meta.get("penalty"))
    ax.axvline(chosen, color="tab:red", ls="--", lw=1,
               label=f"chosen {chosen:.3g} (edf {meta.get('edf', float('nan')):.1f})")
    for (name, best), color in zip(((k, v) for k, v in (meta.get("roughness_gcv") or {}).items()
                                    if k != energy and v is not None), ("tab:gray", "tab:olive")):
        ax.axhline(best, color=color, ls=":", lw=1, label=f"best score of {name} (not chosen)")
    ax.set_xscale("log")
    finite = score[np.isfinite(score) & (score > 0)]
    if finite.size and finite.max() > 10 * finite.min():  # a log axis only when it spans a decade:
        ax.set_yscale("log")  # over less, its labels read 2.65 x 10^-3, 2.7 x 10^-3, ... at each tick
    ax.set_xlabel("smoothing weight")
    ax.set_ylabel("GCV")
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return _save(fig, path)



def plot_map(points, lattice, path=None, title=None):
    """A self-organizing map's lattice ``(K_s, K_t, 3)`` (red grid) over its cloud ``points`` (black).

    The lattice is :func:`funcnets.surface.som.train_map`'s (``params="som"``).
    """
    fig = Figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    X = _drawn_points(np.asarray(points, dtype=float))
    ax.scatter(X[:, 0], X[:, 1], X[:, 2], s=_dot_size(len(X)), c="k", alpha=0.5, linewidths=0,
               depthshade=False, label="points")
    W = np.asarray(lattice, dtype=float)
    for i in range(W.shape[0]):
        ax.plot(W[i, :, 0], W[i, :, 1], W[i, :, 2], color="tab:red", lw=0.8)
    for j in range(W.shape[1]):
        ax.plot(W[:, j, 0], W[:, j, 1], W[:, j, 2], color="tab:red", lw=0.8)
    ax.set_title(title or f"self-organizing map, {W.shape[0]} x {W.shape[1]} neurons", fontsize=11)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    return _save(fig, path)
