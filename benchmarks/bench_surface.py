"""B-spline surface fitting: funcnets (engine path) against scipy and geomdl, one process.

    python benchmarks/bench_surface.py [--quick]

Cases (same knots and degree 3 for every contender of a case):

* scattered heights z(s, t) on random (s, t) -- funcnets ``fit_surface(z, params=(s, t))``
  vs ``scipy.interpolate.LSQBivariateSpline`` (FITPACK surfit);
* gridded heights -- funcnets ``fit_surface(grid, params=(u, u))`` (Kronecker QR path)
  vs ``LSQBivariateSpline`` on the flattened grid (the same least-squares problem) and
  ``RectBivariateSpline`` (s = 0: FITPACK's gridded spline, which *interpolates* with its
  own knots -- a different, easier-to-state problem, shown for scale);
* gridded 3-D points -- funcnets ``fit_surface(points, params="chord", knots="averaging")``
  vs ``geomdl.fitting.approximate_surface`` (pure Python; small sizes only).

Every funcnets time includes the whole engine path (network, cached simplification,
``fn.fit`` dispatching to the structured solver).  Printed: median seconds over the
repeats and the ratios peer / fit_surface and peer / solver (> 1: funcnets is faster).
"solver" is :func:`funcnets.learn.tensor.solve_tensor_lstsq` with the design matrices,
i.e. the engine's numerical work without its per-call symbolic set-up.

FITPACK and geomdl run on one core, so by default BLAS is limited to one thread too
(``OPENBLAS_NUM_THREADS`` etc. = 1, set before numpy is imported); set those variables
yourself to measure with more threads.  On a busy 2-core machine multithreaded BLAS
can be many times slower than single-threaded BLAS.
"""

import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
from scipy.interpolate import LSQBivariateSpline, RectBivariateSpline

from scipy.interpolate import BSpline

from funcnets.learn.tensor import solve_tensor_lstsq
from funcnets.surface import fit_surface
from funcnets.surface.knots import uniform_knots


def solver_only(s, t, values, U, V, grid):
    """The structured solver alone: design matrices + funcnets.learn.tensor."""
    return solve_tensor_lstsq(BSpline.design_matrix(s, U, 3), BSpline.design_matrix(t, V, 3),
                              values, grid=grid)


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def row(case, ours, solver, peers):
    cells = "  ".join(f"{name} {t:8.4f}s ({t / ours:5.1f}x / {t / solver:6.1f}x)" for name, t in peers)
    print(f"{case:<30} fit_surface {ours:8.4f}s  solver {solver:8.4f}s  {cells}", flush=True)


def scattered(n, M, repeats):
    rng = np.random.default_rng(0)
    s, t = rng.random(n), rng.random(n)
    z = np.sin(4 * s) * np.cos(3 * t) + 0.01 * rng.standard_normal(n)
    U, V = uniform_knots(M, 3), uniform_knots(M, 3)
    ours = median_time(lambda: fit_surface(z, params=(s, t), size=(M, M)), repeats)
    solver = median_time(lambda: solver_only(s, t, z, U, V, False), repeats)
    lsq = median_time(lambda: LSQBivariateSpline(s, t, z, U[4:-4], V[4:-4], bbox=[0, 1, 0, 1]), repeats)
    row(f"scattered n={n:>8d}, {M}x{M}", ours, solver, [("LSQBivariateSpline", lsq)])


def gridded(n, M, repeats):
    u = np.linspace(0, 1, n)
    S, T = np.meshgrid(u, u, indexing="ij")
    Z = np.sin(4 * S) * np.cos(3 * T)
    U = uniform_knots(M, 3)
    ours = median_time(lambda: fit_surface(Z[..., None], params=(u, u), size=(M, M)), repeats)
    solver = median_time(lambda: solver_only(u, u, Z, U, U, True), repeats)
    peers = []
    if n * n <= 300_000:
        peers.append(("LSQBivariateSpline(flat)", median_time(
            lambda: LSQBivariateSpline(S.ravel(), T.ravel(), Z.ravel(), U[4:-4], U[4:-4],
                                       bbox=[0, 1, 0, 1]), max(1, repeats // 2))))
    peers.append(("RectBivariateSpline(s=0)", median_time(lambda: RectBivariateSpline(u, u, Z), repeats)))
    row(f"grid {n:>5d} x {n:<5d}, {M}x{M}", ours, solver, peers)


def geomdl_grid(n, M, repeats):
    from geomdl import fitting

    u = np.linspace(0, 1, n)
    S, T = np.meshgrid(u, u, indexing="ij")
    P = np.stack([S, T, np.sin(4 * S) * np.cos(3 * T)], axis=-1)
    pts = P.reshape(-1, 3).tolist()
    ours = median_time(lambda: fit_surface(P, params="chord", size=(M, M), knots="averaging"), repeats)
    U = fit_surface(P, params="chord", size=(M, M), knots="averaging").knots
    from funcnets.surface.parameterize import grid_parameters

    su, tu = grid_parameters(P, "chord")
    solver = median_time(lambda: solver_only(su, tu, P, U[0], U[1], True), repeats)
    geo = median_time(lambda: fitting.approximate_surface(pts, n, n, 3, 3, ctrlpts_size_u=M,
                                                          ctrlpts_size_v=M), max(1, repeats // 2))
    row(f"grid 3-D {n:>3d} x {n:<3d}, {M}x{M}", ours, solver, [("geomdl", geo)])


def main(quick=False):
    warm = np.random.default_rng(1).random((3, 200))
    fit_surface(warm[0], params=(warm[1], warm[2]), size=(4, 4))  # imports, BLAS start-up
    print("B-spline surface fitting, degree 3; median seconds (peer / funcnets)")
    for n, M in [(1_000, 8), (10_000, 12), (100_000, 20)] + ([] if quick else [(1_000_000, 30)]):
        scattered(n, M, 5 if n <= 10_000 else (3 if n <= 100_000 else 1))
    for n, M in [(50, 8), (200, 16), (500, 30)] + ([] if quick else [(1000, 50)]):
        gridded(n, M, 5 if n <= 200 else 2)
    for n, M in [(15, 6), (30, 8)]:
        geomdl_grid(n, M, 3)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
