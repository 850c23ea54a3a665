"""``funcnets kernels``: whether the compiled B-spline kernels are in use, and compiling them.

The kernels (:mod:`funcnets.bases.bspline_kernels`, the ``fast`` extra) compile
on their first use after an install, about ten seconds that otherwise land in
the first large fit.  ``funcnets kernels --compile`` pays them up front (in a
container build, say): it runs a small scattered fit and an evaluation with
``FUNCNETS_KERNELS=numba``, which compiles every kernel those paths use into
numba's on-disk cache, the band of the inverse of the large GCV searches
(:mod:`funcnets.learn.smoothing._takahashi`) and the band substitutions of the
grid solves (:mod:`funcnets.learn.tensor._band_solve`), and prints how long that took.
"""

import os
import time

import numpy as np
from scipy.interpolate import BSpline
from ..bases import bspline_kernels as bk
from ..learn.smoothing import inverse_band
from ..learn.tensor import solve_tensor_lstsq
from ..learn.tensor._grid import BandCholesky
from ..surface import fit_surface
from ..surface.noise import scattered_noise

__all__ = ["status", "compile_kernels"]


def status():
    """One line: the ``FUNCNETS_KERNELS`` mode and whether numba can be loaded."""
    mode = bk.mode()
    try:
        import numba
    except ImportError:
        numba = None
    if numba is None:
        return (f"{bk.ENV_VAR}={mode}; numba is not installed: the numpy path runs "
                "(pip install \"funcnets[fast]\" for the compiled kernels)")
    use = {"auto": f"used from {bk.MIN_FIT_ROWS} rows (fits) and {bk.MIN_EVAL_POINTS} points (evaluation)",
           "numpy": "switched off", "numba": "used at every size"}[mode]
    return f"{bk.ENV_VAR}={mode}; numba {numba.__version__}: the compiled kernels are {use}"


def compile_kernels():
    """Compile (or load from the cache) every kernel of the scattered fit and evaluation paths.

    Returns the seconds it took.  ``FUNCNETS_KERNELS`` is set to ``numba``
    meanwhile and restored afterwards; without numba the ParameterError of
    :func:`funcnets.bases.bspline_kernels.kernels` says what to install.
    """
    before = os.environ.get(bk.ENV_VAR)
    os.environ[bk.ENV_VAR] = "numba"
    try:
        bk.kernels()  # the clear error when numba is missing
        start = time.perf_counter()
        rng = np.random.default_rng(0)
        s, t = rng.random((2, 400))
        z = np.sin(3 * s) * t
        surf = fit_surface(np.c_[s, t, z], params=(s, t), size=(6, 6))      # params kernels
        surf(s, t)                                                          # evaluation
        fit_surface(np.c_[s, t, z], params=(s, t), size=(6, 6), weights=np.ones(400))
        (U, V), (p, q) = surf.knots, surf.degree
        solve_tensor_lstsq(BSpline.design_matrix(s, U, p), BSpline.design_matrix(t, V, q), z)  # supports
        scattered_noise(z[:, None], s, t)  # the tolerance fits' noise estimate (funcnets.surface._neighbours_numba)
        fit_surface(z, params=(s, t), tolerance=1e-3)  # the tolerance rounds' (span sums and shifts, dense G, removal)
        inverse_band(np.ones((2, 3)))  # the GCV search's band of the inverse (funcnets.learn.smoothing._takahashi)
        BandCholesky(4 * np.eye(3) + np.eye(3, k=1) + np.eye(3, k=-1)).solve(np.ones((3, 2)))  # grid solves
        return time.perf_counter() - start
    finally:
        if before is None:
            os.environ.pop(bk.ENV_VAR, None)
        else:
            os.environ[bk.ENV_VAR] = before


def _run(args):
    if args.compile:
        seconds = compile_kernels()
        print(f"compiled kernels ready in {seconds:.1f} s (numba's on-disk cache)")
    print(status())
    return 0
