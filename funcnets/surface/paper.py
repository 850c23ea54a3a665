"""The experiment of Iglesias, Echevarria & Galvez (2004), Sec. 3 and 6.

Everything the reproduction needs, with the details the paper leaves open
settled from the evidence of its own tables (reasoning in
docs/reproduction.md):

* **Surface I** -- the B-spline surface of Table 1: 6 x 6 control points
  ``(i, j, z_ij)``, clamped uniform knots, **degree 3**.  (The prose says
  "k = l = 3", an order, i.e. degree 2; but degree-2 data make 8 x 8 the best
  fit by far, whereas degree-3 data reproduce every cell of Tables 2 and 4 to
  about 1 %.  The paper's Surface II paragraph also calls its fits "order 4
  (i.e., degree 3)".)
* **Surfaces II-IV** -- eqs. (6)-(8), ``z = f(x, y)`` on **[-1, 1] x [-1, 1]**
  with ``x = 2 s - 1`` along the rows (M) and ``y = 2 t - 1`` along the
  columns (N).  (On [0, 1] the errors of Surfaces III and IV come out 3-4x too
  small; swapping x and y spoils Table 9.)
* **Data** -- 256 training points on the 16 x 16 parameter grid
  ``s, t in linspace(0, 1, 16)`` and 1024 testing points on the 32 x 32 grid;
  the training z-coordinates get **uniform noise on (-0.05, 0.05)** (eq. 9's
  interval; "variance 0.05" would be 30x larger than the tables allow).
* **Fits** -- all three coordinates, cubic, clamped uniform knots, every
  ``(M, N)`` in 4..8 x 4..8.
* **Error measures** -- of the z-coordinate, against the **noise-free**
  surface (training and testing alike): ``mean = mean |e|`` and
  ``rms = sqrt(sum e^2) / n`` (the paper's "RMS" column is ~1/16 and ~1/32 of
  the true RMS for 256 and 1024 points).

Examples
--------
>>> from funcnets.surface import paper
>>> data = paper.training_data("II", noise=0.0)
>>> data.shape
(16, 16, 3)
>>> round(float(data[0, 0, 2]), 12)                   # z(-1, -1) = -1 + 1 - 1 + 1 + 1
1.0
>>> paper.published_table("I", "train")["mean"][2][2]   # Table 2, M = N = 6
0.0085
"""

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from .._validation import check_choice
from .bspline_surface import BSplineSurface
from .knots import uniform_knots

__all__ = [
    "SURFACES",
    "SIZES",
    "NOISE",
    "surface_points",
    "training_data",
    "testing_data",
    "noise_draw",
    "table1_surface",
    "z_errors",
    "published",
    "published_table",
]

SURFACES = ("I", "II", "III", "IV")
SIZES = (4, 5, 6, 7, 8)
NOISE = 0.05  # half-width of the uniform noise on z (eq. 9)
N_TRAIN, N_TEST = 16, 32  # grid lines per direction: 256 training, 1024 testing points


def _explicit(name):
    return {
        "II": lambda x, y: y**3 - x**3 - y**2 + x**2 + x * y,  # eq. (6)
        "III": lambda x, y: 2 * (x**4 - y**4),  # eq. (7)
        "IV": lambda x, y: (0.8 * y**2 - 0.5 * x**2) / (x**2 + y**2 + 0.1),  # eq. (8)
    }[name]


@lru_cache(maxsize=None)
def published():
    """The published numbers (Tables 1-10, the best sizes), from package data."""
    text = resources.files("funcnets").joinpath("data/iglesias2004.json").read_text("utf-8")
    return json.loads(text)


def published_table(surface, which):
    """``{"table": k, "mean": 5x5, "rms": 5x5}`` of a surface, ``which`` = train|test."""
    check_choice(surface, "surface", "published_table", SURFACES)
    check_choice(which, "which", "published_table", ("train", "test"))
    return published()["tables"][surface][which]


def table1_surface():
    """Surface I: the cubic B-spline surface with the control points of Table 1."""
    P = np.array(published()["table1_control_points"])
    return BSplineSurface(P, (uniform_knots(6, 3), uniform_knots(6, 3)), 3)


def surface_points(surface, n):
    """The noise-free ``(n, n, 3)`` grid of points of a surface at ``linspace(0, 1, n)``."""
    check_choice(surface, "surface", "surface_points", SURFACES)
    u = np.linspace(0.0, 1.0, n)
    if surface == "I":
        return table1_surface()(u, u, grid=True)
    x, y = np.meshgrid(2 * u - 1, 2 * u - 1, indexing="ij")
    return np.stack([x, y, _explicit(surface)(x, y)], axis=-1)


def noise_draw(rng):
    """One draw of eq. (9) noise for the four training grids, ``(4, 16, 16)``."""
    return rng.uniform(-NOISE, NOISE, size=(len(SURFACES), N_TRAIN, N_TRAIN))


def training_data(surface, noise=None, rng=None):
    """The 16 x 16 training grid; z perturbed by ``noise`` (an array) or by a draw from ``rng``."""
    pts = surface_points(surface, N_TRAIN).copy()
    if noise is None and rng is not None:
        noise = rng.uniform(-NOISE, NOISE, size=(N_TRAIN, N_TRAIN))
    if noise is not None:
        pts[..., 2] += noise
    return pts


def testing_data(surface):
    """The noise-free 32 x 32 testing grid (errors are measured against the true surface)."""
    return surface_points(surface, N_TEST)


def z_errors(fitted_z, true_z):
    """The paper's two measures of the z errors: ``(mean |e|, sqrt(sum e^2) / n)``.

    ``fitted_z`` may carry extra trailing axes (several fits at once); the
    measures are taken over the two grid axes.

    >>> import numpy as np
    >>> e = np.full((16, 16), 0.01)
    >>> [round(float(v), 6) for v in z_errors(e, 0 * e)]      # rms column = 0.01 / 16
    [0.01, 0.000625]
    """
    e = np.asarray(fitted_z) - np.asarray(true_z).reshape(
        np.shape(true_z) + (1,) * (np.ndim(fitted_z) - np.ndim(true_z))
    )
    n = e.shape[0] * e.shape[1]
    return np.mean(np.abs(e), axis=(0, 1)), np.sqrt(np.sum(e**2, axis=(0, 1))) / n
