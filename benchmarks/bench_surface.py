"""B-spline surface fitting: funcnets (engine path) against scipy and geomdl, one process.

    python benchmarks/bench_surface.py [--quick] [--only peers|targets] [--clock wall|cpu] [--rows 1,2,7]

Two parts.  **Peers** (below) compare the engine with scipy and geomdl over a
range of sizes.  **Targets** run every row of the "fast numerics at scale"
issue (11) against its peer side by side and print time, peer time, the ratio,
the target, PASS/FAIL and the agreement of the results:

1. 3e5 scattered heights, cubic, 40 x 40 interior knots: speed-up over
   ``LSQBivariateSpline`` >= 25 (agreement: max |values| difference at the data);
2. 1e6 scattered, 40 x 40 interior knots: speed-up >= 150 (issue 27; 40 in issue 11), values
   equal to 1e-9; the compiled kernels use both cores of the 2-core machine, FITPACK one;
3. 1e6 scattered, 100 x 100 interior knots: time <= 2 x the 40 x 40 fit (row 2; the two
   fits timed in turn, at least 5 of each, so that both see the same load);
4. 1e3 scattered, 8 x 8 control points: speed-up >= 1;
5. the Jacksboro DEM (344 x 403 heights), 80 x 80, warm ``fit_surface`` against
   scipy's separable least squares (``make_lsq_spline`` along s, then along t):
   time <= 1 x (41 runs per contender, alternating; the medians);
6. model selection on the DEM, M, N in 4..40 (1369 fits, training RMS each):
   ``select_surface`` against the same sweep with scipy (``make_lsq_spline``
   along s once per M, then along t per cell, the RMS from the design
   matrices): time <= 1 x (agreement: max relative difference of the RMS tables);
7. evaluating a 43 x 43 cubic surface at 1e6 points against scipy's ``NdBSpline``:
   time <= 1 x, values equal to 1e-12;
8. ``funcnets fit-surface FILE.npy --params xy --size 43x43`` on 1e7 points against
   the same command on 1e6 (``bench_streaming.py``): time <= 12 x, peak RSS <= file
   size + 1 GiB;
9. GCV on the DEM at 80 x 80 (issue 27): ``fit_surface(Z[..., None], params=(s, t),
   size=(80, 80), smoothing="gcv")`` (6400 unknowns: the banded search, both energies of
   ``roughness="auto"``), time <= 1 s (the peer column is the target; agreement: the
   weight, its edf and GCV score).

``--quick`` skips rows 2, 3 and 8 (a minute of FITPACK and a 240 MB file) and
runs the others once; ``--rows`` runs only the listed target rows.  ``--clock cpu``
times with the CPU time of this process (row 8: of the child processes) instead of the
wall clock: on a shared machine, waiting for a core then does not count.

The compiled kernels (``funcnets[fast]``, numba) are used when installed;
``FUNCNETS_KERNELS=numpy python benchmarks/bench_surface.py ...`` measures the
numpy path.  The header says which one ran (and whether numba was loaded).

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
yourself to measure with more threads, or pass ``--user-threads`` to leave them as a
user's environment has them (the issue's "no special environment variables": funcnets
then chooses its own BLAS threads per system, :mod:`funcnets._blas`).  On a busy 2-core
machine multithreaded BLAS can be many times slower than single-threaded BLAS.
"""

import argparse
import os
import shutil
import sys
import tempfile
import time

if "--user-threads" not in sys.argv:  # read before numpy is imported, which fixes the threads
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import numpy as np
from scipy.interpolate import BSpline, LSQBivariateSpline, NdBSpline, RectBivariateSpline, make_lsq_spline

from funcnets.learn.tensor import solve_tensor_lstsq
from funcnets.surface import BSplineSurface, fit_surface, select_surface
from funcnets.surface.knots import uniform_knots


def solver_only(s, t, values, U, V, grid):
    """The structured solver alone: design matrices + funcnets.learn.tensor."""
    return solve_tensor_lstsq(BSpline.design_matrix(s, U, 3), BSpline.design_matrix(t, V, 3),
                              values, grid=grid)


clock = time.perf_counter  # set by --clock


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return float(np.median(times))


def alternating(fns, repeats):
    """The median times of ``fns``, run in turn ``repeats`` times (A B A B ...): on a shared machine
    all of them see the same load, so their ratio means something."""
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, runs in zip(fns, times):
            runs.append(median_time(fn, 1))
    return [float(np.median(runs)) for runs in times]


def kernels_used():
    """Which numerics ran: the compiled kernels (numba) or the numpy path."""
    from funcnets.bases import bspline_kernels

    mode = bspline_kernels.mode()
    if "numba" in sys.modules:
        return f"compiled kernels (numba {sys.modules['numba'].__version__}, {bspline_kernels.ENV_VAR}={mode})"
    return f"numpy path ({bspline_kernels.ENV_VAR}={mode}; numba not loaded)"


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


def peers(quick):
    print("B-spline surface fitting, degree 3; median seconds (peer / funcnets)")
    for n, M in [(1_000, 8), (10_000, 12), (100_000, 20)] + ([] if quick else [(1_000_000, 30)]):
        scattered(n, M, 5 if n <= 10_000 else (3 if n <= 100_000 else 1))
    for n, M in [(50, 8), (200, 16), (500, 30)] + ([] if quick else [(1000, 50)]):
        gridded(n, M, 5 if n <= 200 else 2)
    for n, M in [(15, 6), (30, 8)]:
        geomdl_grid(n, M, 3)


# -- the targets of issue 11 -----------------------------------------------------------------
def heights(n, seed=0):
    rng = np.random.default_rng(seed)
    s, t = rng.random(n), rng.random(n)
    return s, t, np.sin(4 * s) * np.cos(3 * t) + 0.01 * rng.standard_normal(n)


def scattered_target(n, interior, repeats, peer_repeats=1):
    """(funcnets s, LSQBivariateSpline s, max |value difference| at the data)."""
    s, t, z = heights(n)
    M = interior + 4
    fit_surface(z, params=(s, t), size=(M, M))  # (the simplification of this size, once)
    ours = median_time(lambda: fit_surface(z, params=(s, t), size=(M, M)), repeats)
    return (ours,) + scattered_peer(s, t, z, M, peer_repeats)


def scattered_peer(s, t, z, M, repeats):
    """(LSQBivariateSpline s, max |value difference| from fit_surface at the data) at M x M."""
    U = uniform_knots(M, 3)

    def peer():
        return LSQBivariateSpline(s, t, z, U[4:-4], U[4:-4], bbox=[0, 1, 0, 1], kx=3, ky=3)

    lsq, surf = peer(), fit_surface(z, params=(s, t), size=(M, M))
    diff = float(np.max(np.abs(surf(s, t)[:, 0] - lsq(s, t, grid=False))))
    return median_time(peer, repeats), diff


def million_rows(want, repeats):
    """Rows 2 and 3: the 1e6-point fits at 40 x 40 and 100 x 100 interior knots timed in turn
    (row 3's target is a ratio to row 2), then row 2's peer."""
    s, t, z = heights(1_000_000)
    sizes = (44,) + ((104,) if want(3) else ())
    for M in sizes:
        fit_surface(z, params=(s, t), size=(M, M))  # (the simplification of this size, once)
    times = alternating([lambda M=M: fit_surface(z, params=(s, t), size=(M, M)) for M in sizes],
                        max(repeats, 5) if want(3) else repeats)
    rows = []
    if want(2):
        peer, diff = scattered_peer(s, t, z, 44, 1)
        rows.append(dict(name="2 scattered 1e6, 40x40 interior knots", ours=times[0], peer=peer,
                         peer_name="LSQBivariateSpline", kind="speedup", limit=150.0,
                         agree=f"max |value difference| {diff:.2g} (target 1e-9)"))
    if want(3):
        rows.append(dict(name="3 scattered 1e6, 100x100 interior knots", ours=times[1], peer=times[0],
                         peer_name="funcnets 40x40 (row 2)", kind="time", limit=2.0,
                         agree=f"the two fits in turn, {max(repeats, 5)} each"))
    return rows


def load_dem():
    from matplotlib import cbook

    z = np.asarray(cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"], dtype=float)
    n_s, n_t = z.shape
    return z, np.arange(n_s) / (n_s - 1), np.arange(n_t) / (n_t - 1)


def separable_lsq(s, t, z, U, V):
    """scipy's separable least squares on a grid: along s (axis 0), then along t."""
    C = make_lsq_spline(s, z, U, k=3, axis=0).c              # (M, n_t)
    return make_lsq_spline(t, C, V, k=3, axis=1).c.T          # BSpline keeps its axis first: (M, N)


def scipy_sweep(s, t, z, sizes):
    """The training RMS of every (M, N) with scipy: along s once per M, along t per cell."""
    knots = {M: uniform_knots(M, 3) for M in sizes}
    Bt = {N: BSpline.design_matrix(t, knots[N], 3) for N in sizes}
    rms = np.empty((len(sizes), len(sizes)))
    for i, M in enumerate(sizes):
        C1 = make_lsq_spline(s, z, knots[M], k=3, axis=0).c   # (M, n_t)
        Bs = BSpline.design_matrix(s, knots[M], 3)
        for j, N in enumerate(sizes):
            C = make_lsq_spline(t, C1.T, knots[N], k=3, axis=0).c.T
            rms[i, j] = np.sqrt(np.mean((z - (Bs @ C) @ Bt[N].T) ** 2))
    return rms


def dem_rows(repeats):
    z, s, t = load_dem()
    grid = z[..., None]
    surf = fit_surface(grid, params=(s, t), size=(80, 80))
    U, V = surf.knots
    # a millisecond row: 41 runs per contender, alternating, so that both see the same machine
    ours, peer = alternating([lambda: fit_surface(grid, params=(s, t), size=(80, 80)),
                              lambda: separable_lsq(s, t, z, U, V)], 41)
    diff = float(np.max(np.abs(surf.control_points[..., 0] - separable_lsq(s, t, z, U, V))))
    rows = [dict(name="5 DEM 344x403, 80x80, warm", ours=ours, peer=peer, peer_name="make_lsq_spline x2",
                 kind="time", limit=1.0, agree=f"control nets differ by {diff:.2g} m")]
    sizes = range(4, 41)
    t0 = clock()
    sel = select_surface(grid, params=(s, t), sizes=sizes)
    ours = clock() - t0
    t0 = clock()
    ref = scipy_sweep(s, t, z, sizes)
    peer = clock() - t0
    rel = float(np.max(np.abs(sel.tables["train_rms"][0] - ref) / ref))
    rows.append(dict(name="6 DEM selection 4..40 (1369 fits)", ours=ours, peer=peer,
                     peer_name="make_lsq_spline sweep", kind="time", limit=1.0,
                     agree=f"RMS tables: max rel. diff {rel:.2g}; best {sel.best[:2]}"))
    return rows


def dem_gcv_row(repeats):
    z, s, t = load_dem()
    grid = z[..., None]
    fit_surface(grid, params=(s, t), size=(80, 80))  # the simplification of this size, once
    surf = fit_surface(grid, params=(s, t), size=(80, 80), smoothing="gcv")
    cpu0 = time.process_time()
    ours = median_time(lambda: fit_surface(grid, params=(s, t), size=(80, 80), smoothing="gcv"), repeats)
    cpu = (time.process_time() - cpu0) / repeats  # both threads' (the energies run side by side)
    meta = surf.metadata
    return dict(name="9 DEM 80x80, smoothing='gcv'", ours=ours, peer=1.0, peer_name="target 1 s",
                kind="time", limit=1.0,
                agree=f"weight {meta['smoothing']:.6g} ({meta['roughness']}), edf {meta['edf']:.2f}, "
                      f"GCV {meta['gcv']:.10g}; CPU {cpu:.3f} s a fit, load {os.getloadavg()[0]:.1f}")


def evaluation_row(repeats):
    rng = np.random.default_rng(5)
    U = uniform_knots(43, 3)
    surf = BSplineSurface(rng.standard_normal((43, 43)), (U, U), 3)
    s, t = rng.random(1_000_000), rng.random(1_000_000)
    xi = np.c_[s, t]
    nd = NdBSpline((U, U), surf.control_points[..., 0], 3)
    ours = median_time(lambda: surf(s, t), repeats)
    peer = median_time(lambda: nd(xi), repeats)
    diff = float(np.max(np.abs(surf(s, t)[:, 0] - nd(xi))))
    return dict(name="7 evaluate 43x43 at 1e6 points", ours=ours, peer=peer, peer_name="NdBSpline",
                kind="time", limit=1.0, agree=f"max |difference| {diff:.2g} (target 1e-12)")


def streaming_row():
    from bench_streaming import run_cli, write_cloud

    folder = tempfile.mkdtemp(prefix="funcnets-bench-")
    try:
        measured = {}
        for n in (1_000_000, 10_000_000):
            path = os.path.join(folder, f"cloud_{n}.npy")
            write_cloud(path, n)
            wall, cpu, rss, _ = run_cli(path)  # wall s, CPU s, peak RSS, stdout
            measured[n] = (cpu if clock is time.process_time else wall, rss, os.path.getsize(path))
            os.remove(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    (small, _, _), (big, rss, size) = measured[1_000_000], measured[10_000_000]
    ok = rss <= size + (1 << 30)
    return dict(name="8 CLI .npy 1e7 vs 1e6 points, 43x43", ours=big, peer=small, peer_name="same command, 1e6",
                kind="time", limit=12.0,
                agree=f"peak RSS {rss / 2**20:.0f} MiB, file {size / 2**20:.0f} MiB: "
                      f"{'within' if ok else 'OVER'} file + 1 GiB")


def targets(quick, only=None):
    """The target rows (``only``: the set of row numbers to run, default all)."""
    repeats = 1 if quick else 3
    want = (lambda k: True) if only is None else (lambda k: k in only)
    rows = []
    if want(1):
        ours, peer, diff = scattered_target(300_000, 40, repeats)
        rows.append(dict(name="1 scattered 3e5, 40x40 interior knots", ours=ours, peer=peer,
                         peer_name="LSQBivariateSpline", kind="speedup", limit=25.0,
                         agree=f"max |value difference| {diff:.2g}"))
    if not quick and (want(2) or want(3)):
        rows += million_rows(want, repeats)
    if want(4):
        ours, peer, diff = scattered_target(1_000, 4, 41, peer_repeats=41)
        rows.append(dict(name="4 scattered 1e3, 8x8 control points", ours=ours, peer=peer,
                         peer_name="LSQBivariateSpline", kind="speedup", limit=1.0,
                         agree=f"max |value difference| {diff:.2g}"))
    if want(5) or want(6):
        rows += [r for r in dem_rows(repeats) if want(int(r["name"][0]))]
    if want(7):
        rows.append(evaluation_row(max(repeats, 3)))
    if not quick and want(8):
        rows.append(streaming_row())
    if want(9):
        rows.append(dem_gcv_row(repeats))
    return rows


def verdict(r):
    """(measured text, target text, passed)."""
    if r["kind"] == "speedup":
        value = r["peer"] / r["ours"]
        return f"{value:7.2f}x faster", f">= {r['limit']:g}x", value >= r["limit"]
    value = r["ours"] / r["peer"]
    return f"{value:7.2f}x the time", f"<= {r['limit']:g}x", value <= r["limit"]


def print_targets(rows):
    name = "cpu" if clock is time.process_time else "wall"
    print(f"\nissue 11 targets; median {name} seconds; BLAS threads "
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'as the environment has them')}; {kernels_used()}")
    head = f"{'row':<42} {'funcnets s':>10}  {'peer':<24} {'peer s':>8}  {'measured':>17} {'target':>7}  result"
    print(head)
    print("-" * len(head))
    for r in rows:
        measured, target, ok = verdict(r)
        print(f"{r['name']:<42} {r['ours']:10.4f}  {r['peer_name']:<24} {r['peer']:8.4f}  {measured:>17} "
              f"{target:>7}  {'PASS' if ok else 'FAIL'}")
        if r["agree"]:
            print(f"{'':<44}{r['agree']}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller run: skip the largest rows")
    parser.add_argument("--only", choices=("peers", "targets"), help="run one part only")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="time with the wall clock (default) or this process' CPU time")
    parser.add_argument("--rows", help="target rows to run, e.g. 1,2,7 (default: all)")
    parser.add_argument("--user-threads", action="store_true",
                        help="leave the BLAS thread variables as they are (default: 1 thread)")
    args = parser.parse_args(argv)
    global clock
    clock = {"wall": time.perf_counter, "cpu": time.process_time}[args.clock]
    only = None if args.rows is None else {int(k) for k in args.rows.split(",")}
    warm = np.random.default_rng(1).random((3, 5000))
    fit_surface(warm[0], params=(warm[1], warm[2]), size=(4, 4))  # imports, BLAS start-up, kernels
    BSplineSurface(np.zeros((4, 4)), (uniform_knots(4, 3),) * 2, 3)(warm[1], warm[2])
    if args.only != "targets":
        peers(args.quick)
    if args.only != "peers":
        print_targets(targets(args.quick, only))


if __name__ == "__main__":
    main()
