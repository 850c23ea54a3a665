"""Parameters of an unorganized cloud from a Kohonen self-organizing map (``params="som"``).

Iglesias and Galvez (2014) parameterize unorganized points with a
self-organizing map before fitting the surface: a rectangular lattice of
neurons, each with a position in space, is trained on the points until it
spreads over the cloud as a net whose grid follows the surface; every point
then takes the lattice coordinates of the neuron nearest to it (its *winner*)
as its parameters.  This is that method as we read it (the paper's own
settings -- lattice size, learning rate, neighbourhood schedule -- could not
be checked; docs/nurbs.md):

* the lattice is ``K_s x K_t`` neurons (:func:`lattice_shape`: about one
  neuron per :data:`POINTS_PER_NEURON` points, shaped like the cloud's two
  largest principal spreads), started on the best-fit plane over the cloud's
  principal extent;
* training is the *batch* map (Kohonen 2001, sec. 3.14): each epoch finds
  every point's winner and moves each neuron to the mean of the points,
  weighted by a Gaussian of the lattice distance between the neuron and
  their winners; the Gaussian's width shrinks geometrically from half the
  lattice to :data:`FINAL_WIDTH` neurons over :data:`EPOCHS` epochs.  The batch
  map needs no learning rate and gives the same map on every run;
* a point's parameters are its winner's lattice coordinates, refined inside
  the cell by projecting the point on the lattice's local directions (a
  winner alone would put many points on one parameter pair), scaled to [0, 1].

The foot-point rounds of ``fit_surface`` then refine them as they refine
``"plane"`` parameters.  A map follows a surface that folds over every plane
(a cylinder of more than a half turn, a helicoid), which a projection cannot;
it does not know the surface's boundary, and a cloud much longer than wide
needs a lattice of that shape (which :func:`lattice_shape` gives).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> theta, y = rng.uniform(0, 1.5 * np.pi, 2000), rng.uniform(0, 2, 2000)   # three quarters of a cylinder
>>> s, t = som_parameters(np.c_[np.cos(theta), y, np.sin(theta)])
>>> bool(abs(np.corrcoef(s, theta)[0, 1]) > 0.95 or abs(np.corrcoef(t, theta)[0, 1]) > 0.95)
True
"""

import numpy as np
from scipy.spatial import cKDTree

from ..errors import DataError
from .parameterize import Moments, plane_axes

__all__ = ["som_parameters", "train_map", "lattice_shape", "EPOCHS", "FINAL_WIDTH", "POINTS_PER_NEURON"]

#: Epochs of the batch map.
EPOCHS = 40
#: Width (standard deviation, in neurons) of the neighbourhood at the last epoch.
FINAL_WIDTH = 0.7
#: About this many points per neuron.
POINTS_PER_NEURON = 8
#: Lattice sides are kept within these bounds.
SIDES = (4, 40)


def lattice_shape(moments):
    """``(K_s, K_t)``: about ``n / POINTS_PER_NEURON`` neurons, in the ratio of the two largest spreads."""
    var, _ = moments.spread()
    ratio = np.sqrt(var[0] / max(var[1], 1e-300))
    total = max(moments.n / POINTS_PER_NEURON, SIDES[0] ** 2)
    k_t = int(np.clip(round(np.sqrt(total / ratio)), *SIDES))
    k_s = int(np.clip(round(k_t * ratio), *SIDES))
    return k_s, k_t


def train_map(X, shape=None, epochs=EPOCHS):
    """The trained lattice: neuron positions ``(K_s, K_t, d)``.

    Started as a flat lattice over the principal extent of the points (the
    first axis along the largest spread), trained by the batch map.
    """
    X = np.asarray(X, dtype=float)
    moments = Moments.of(X)
    axes, _ = plane_axes(moments)  # DataError for collinear points
    K = lattice_shape(moments) if shape is None else tuple(shape)
    uv = (X - moments.mean) @ axes.T
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    a, b = (np.linspace(lo[k], hi[k], K[k]) for k in range(2))
    A, B = np.meshgrid(a, b, indexing="ij")
    W = moments.mean + A[..., None] * axes[0] + B[..., None] * axes[1]
    grid = np.stack(np.meshgrid(np.arange(K[0]), np.arange(K[1]), indexing="ij"), -1).reshape(-1, 2)
    lattice = np.sum((grid[:, None, :] - grid[None, :, :]) ** 2, axis=-1)  # squared lattice distances
    start = max(K) / 2.0
    for epoch in range(epochs):
        width = start * (FINAL_WIDTH / start) ** (epoch / max(epochs - 1, 1))
        flat = W.reshape(-1, X.shape[1])
        _, winner = cKDTree(flat).query(X)
        counts = np.bincount(winner, minlength=len(flat)).astype(float)
        sums = np.zeros_like(flat)
        np.add.at(sums, winner, X)
        H = np.exp(-lattice / (2 * width**2))
        weight = H @ counts
        moved = np.divide(H @ sums, weight[:, None], out=flat.copy(), where=weight[:, None] > 0)
        W = moved.reshape(W.shape)
    return W


def som_parameters(points, shape=None):
    """``(s, t)`` in [0, 1] of ``(n, d)`` points (``d`` = 2 or 3) from a trained map (:func:`train_map`)."""
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] not in (2, 3) or len(X) < 4:
        raise DataError(f"params='som' needs scattered points of shape (n, 2) or (n, 3) with n >= 4. "
                        f"Got shape {X.shape}.")
    W = train_map(X, shape)
    K = W.shape[:2]
    _, winner = cKDTree(W.reshape(-1, X.shape[1])).query(X)
    i, j = np.divmod(winner, K[1])
    ds, dt = _lattice_directions(W)
    a, b = ds[i, j], dt[i, j]                           # (n, d) each: one neuron step along s and t
    r = X - W[i, j]
    aa, ab, bb = np.sum(a * a, 1), np.sum(a * b, 1), np.sum(b * b, 1)
    ra, rb = np.sum(r * a, 1), np.sum(r * b, 1)
    det = aa * bb - ab**2
    ok = det > 1e-12 * (aa * bb + 1e-300)
    safe = np.where(ok, det, 1.0)
    di = np.where(ok, (bb * ra - ab * rb) / safe, 0.0)
    dj = np.where(ok, (aa * rb - ab * ra) / safe, 0.0)
    s = np.clip(i + np.clip(di, -0.5, 0.5), 0, K[0] - 1) / (K[0] - 1)
    t = np.clip(j + np.clip(dj, -0.5, 0.5), 0, K[1] - 1) / (K[1] - 1)
    return s, t


def _lattice_directions(W):
    """One neuron step along each lattice axis at every neuron (central differences, one-sided at the rims)."""
    return np.gradient(W, axis=0), np.gradient(W, axis=1)
