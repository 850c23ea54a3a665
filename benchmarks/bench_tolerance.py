"""Fits to a tolerance beside their peers, in one process (issue 28's "Done when" rows).

Run: ``python benchmarks/bench_tolerance.py [dem] [franke] [feature] [curves] [exact]`` (all by
default).  Every row prints the coefficients (control points) and the seconds of each method.

* dem: the Jacksboro DEM (344 x 403, index-uniform parameters) at RMS 10, 5 and 2 m:
  ``fit_surface(tolerance=T)`` vs ``RectBivariateSpline`` with ``s = T^2 n`` (FITPACK meets
  ``fp <= s``: the same RMS), vs the smallest uniform square net meeting T (bisection on M) and vs the
  fewest coefficients of a uniform M x N net, M within 40 of that square's (:class:`UniformNets`, an
  oracle on scipy's design matrices: for each M the smallest N, the staircase).
* franke: Franke's function at 1e4 scattered points, noise-free and with noise 0.01, vs
  ``SmoothBivariateSpline`` with ``s = T^2 n``: the median seconds of 3 calls of each, in turn, and
  the ratio of the medians.
* feature: a narrow ridge; tolerance vs the smallest uniform square net that meets it and the
  smallest uniform M x N net (every M), their ratio and the knots the grid removal took away.
* curves: ``fit_curve(tolerance=s, norm="sse")`` vs ``make_splrep(s=s)`` on scipy's splrep test
  data and on a noisy curve with a kink: knots, residual sums, median milliseconds of 101 calls
  in turn and the median ratio of the pairs, and the oracle (``make_lsq_spline`` on our knots: the same residual to rounding).
* exact: data from a spline with non-uniform knots (60 x 60 grid), to 1e-10, without and with
  ``refine_positions=True``.
* franke 100000: ``python benchmarks/bench_tolerance.py franke100k``.
* dem-processes: the DEM rows' times again as medians over 7 fresh processes (each one warm-up fit,
  then every tolerance once, ours then ``RectBivariateSpline``): ``python benchmarks/bench_tolerance.py
  dem-processes``.  A row of ``dem`` is one cold call of each, which at 2 m reads either way.
"""

import gc
import json
import subprocess
import sys
import time
import warnings

import numpy as np
from matplotlib import cbook
from scipy.interpolate import BSpline, RectBivariateSpline, SmoothBivariateSpline, make_lsq_spline, make_splrep

from funcnets.errors import FuncNetError
from funcnets.surface import fit_curve, fit_surface
from funcnets.surface.knots import uniform_knots


def timed(f, *a, collect=True, **k):
    """``(f(*a, **k), seconds)``, after a full garbage collection (``collect``): the uniform-net
    bisections before a row leave thousands of cached objects, and a collection of them (about 0.2 s
    on the DEM) would otherwise land in whichever timed call happens to cross the threshold, ours or
    the peer's.  :func:`alternate` collects once before its loop instead: a full collection before
    each millisecond call leaves the caches cold, which a user's loop of calls never sees (it made
    the curves rows read 1.0-1.15 of make_splrep's time instead of 0.8-0.98)."""
    if collect:
        gc.collect()
    t = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t


def smallest_uniform(points, params, tol, lo=4, hi=200):
    """The smallest M with an M x M uniform net whose RMS error is at most tol (bisection)."""
    def ok(M):
        return fit_surface(points, params=params, size=M).metadata["rms_error"] <= tol
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid + 1, hi)
    return lo


class UniformNets:
    """The RMS error of every uniform M x N net on a grid, by an oracle of its own: scipy's B-spline
    design matrices, numpy's QR per direction and size (kept), ``|Z'|^2 - |Qs^T Z' Qt|^2`` (``Z'`` the
    data less their mean)."""

    def __init__(self, z, s, t):
        self.z = z - z.mean()
        self.params, self.Q, self.rows = (s, t), ({}, {}), {}
        self.total = float(np.sum(self.z**2))

    def _q(self, axis, m):
        if m not in self.Q[axis]:
            B = BSpline.design_matrix(self.params[axis], uniform_knots(m, 3), 3).toarray()
            self.Q[axis][m] = np.linalg.qr(B)[0]
        return self.Q[axis][m]

    def rms(self, M, N):
        if M not in self.rows:
            self.rows = {M: self._q(0, M).T @ self.z}  # (M, n_t): one M at a time in the staircase
        inside = float(np.sum((self.rows[M] @ self._q(1, N)) ** 2))
        return np.sqrt(max(self.total - inside, 0.0) / self.z.size)

    def smallest(self, tol, Ms):
        """``(M N, M, N)``, the fewest coefficients over ``M`` in ``Ms`` (ascending) of the smallest N that
        meets tol: the staircase (N falls as M grows), N from the t size down to 4."""
        best, N = None, len(self.params[1])
        for M in Ms:
            if self.rms(M, N) > tol:
                continue
            while N > 4 and self.rms(M, N - 1) <= tol:
                N -= 1
            if best is None or M * N < best[0]:
                best = (M * N, M, N)
        return best


def dem():
    z = np.asarray(cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"], dtype=float)
    s, t = np.arange(344) / 343, np.arange(403) / 402
    fit_surface(z[..., None], params=(s, t), tolerance=20.0)  # warm-up
    print("DEM 344 x 403: tolerance | ours coef, s, rms | RectBivariateSpline coef, s, rms | uniform M x M "
          "| uniform M x N (M within 40 of the square's)")
    nets = UniformNets(z, s, t)
    for tol in (10.0, 5.0, 2.0):
        surf, t_ours = timed(fit_surface, z[..., None], params=(s, t), tolerance=tol)
        rbs, t_rbs = timed(RectBivariateSpline, s, t, z, s=tol**2 * z.size)
        tx, ty = rbs.get_knots()
        rms_rbs = np.sqrt(np.mean((rbs(s, t) - z) ** 2))
        M = smallest_uniform(z[..., None], (s, t), tol, hi=344)
        count, Mr, Nr = nets.smallest(tol, range(max(4, M - 40), min(344, M + 40) + 1))
        print(f"  {tol:4.0f} m | {np.prod(surf.size):6d} {t_ours:6.2f} {surf.metadata['rms_error']:.3f} "
              f"{len(surf.metadata['tolerance']['rounds'])} rounds | {(len(tx) - 4) * (len(ty) - 4):6d} "
              f"{t_rbs:6.2f} {rms_rbs:.3f} | {M} x {M} = {M * M} | {Mr} x {Nr} = {count}")


def franke_function(x, y):
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-(9 * x + 1) ** 2 / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-(9 * x - 4) ** 2 - (9 * y - 7) ** 2))


def franke(n=10_000):
    rng = np.random.default_rng(0)
    x, y = rng.random((2, n))
    f = franke_function(x, y)
    fit_surface(f[:500], params=(x[:500], y[:500]), tolerance=1e-2)  # warm-up (the compiled kernels load)
    print(f"Franke, {n} points: case, tolerance | ours coef, s, rms | SmoothBivariateSpline coef, s, rms | "
          "time SmoothBivariateSpline / ours (median seconds of 3 calls each, in turn)")
    for name, z, tol in (("noise-free", f, 2e-3), ("noise 0.01", f + 0.01 * rng.standard_normal(n), 0.0105)):
        t_ours, t_sbs = [], []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for _ in range(3):
                surf, t = timed(fit_surface, z, params=(x, y), tolerance=tol)
                t_ours.append(t)
                sbs, t = timed(SmoothBivariateSpline, x, y, z, s=tol**2 * n, kx=3, ky=3)
                t_sbs.append(t)
        t_ours, t_sbs = float(np.median(t_ours)), float(np.median(t_sbs))
        tx, ty = sbs.get_knots()
        rms = np.sqrt(np.mean((sbs.ev(x, y) - z) ** 2))
        print(f"  {name} {tol:g} | {np.prod(surf.size)} {t_ours:.3f} {surf.metadata['rms_error']:.4g} | "
              f"{(len(tx) - 4) * (len(ty) - 4)} {t_sbs:.3f} {rms:.4g} | {t_sbs / t_ours:.1f}x")


def feature():
    s = t = np.linspace(0, 1, 200)
    S, T = np.meshgrid(s, t, indexing="ij")
    z = 0.2 * S + 0.1 * T + np.exp(-((S - 0.5 - 0.1 * T) / 0.02) ** 2)  # a narrow ridge across the square
    tol = 5e-3
    surf, t_ours = timed(fit_surface, z[..., None], params=(s, t), tolerance=tol)
    M = smallest_uniform(z[..., None], (s, t), tol)
    count, Mr, Nr = UniformNets(z, s, t).smallest(tol, range(4, 201))
    print(f"ridge 200 x 200, RMS {tol}: ours {surf.size} = {np.prod(surf.size)} coefficients ({t_ours:.2f} s); "
          f"smallest uniform {M} x {M} = {M * M}, M x N {Mr} x {Nr} = {count} ({count / np.prod(surf.size):.2f} "
          f"times ours); {sum(r.get('removed', 0) for r in surf.metadata['tolerance']['rounds'])} knots removed")


def alternate(a, b, repeats=101):
    """Median seconds of ``a()`` and of ``b()``, called in turn ``repeats`` times (same process), and the
    median of the pairs' ratios ``b / a`` (each pair ran under about the same load)."""
    ta, tb = [], []
    gc.collect()
    for k in range(repeats):  # a first in even pairs, b first in odd ones: no order favoured
        if k % 2:
            tb.append(timed(b, collect=False)[1])
        ta.append(timed(a, collect=False)[1])
        if not k % 2:
            tb.append(timed(b, collect=False)[1])
    ta, tb = np.array(ta), np.array(tb)
    return float(np.median(ta)), float(np.median(tb)), float(np.median(tb / ta))


def curves():
    x = np.linspace(0, 2 * np.pi + 0.1, 71)  # scipy's test_splrep data: sin(x) on [0, 2 pi + 0.1]
    rng = np.random.default_rng(1)
    u = np.linspace(0, 1, 400)
    kink = np.abs(u - 0.4) + 0.3 * np.sin(6 * u) + 0.01 * rng.standard_normal(u.size)
    print("curves: data, s | make_splrep interior knots, fp, ms | ours interior knots, fp, ms | time ours/scipy"
          " (median of 101 pairs)"
          " | |fp - fp of make_lsq_spline on our knots|")
    for name, xs, y, svals in (("splrep sin", x, np.sin(x), (1e-2, 1e-4, 1e-6)),
                               ("noisy kink", u, kink, (0.1, 0.05, 0.04))):
        params = (xs - xs[0]) / (xs[-1] - xs[0])
        fit_curve(y, params=params, tolerance=svals[0], norm="sse")  # warm-up
        for sv in svals:
            b = make_splrep(xs, y, s=sv)
            c = fit_curve(y, params=params, tolerance=sv, norm="sse")
            tb, tc, ratio = alternate(lambda: make_splrep(xs, y, s=sv),
                                      lambda: fit_curve(y, params=params, tolerance=sv, norm="sse"))
            fp_b, fp_c = np.sum((b(xs) - y) ** 2), np.sum((c(params)[:, 0] - y) ** 2)
            oracle = make_lsq_spline(params, y, c.knots, 3)
            gap = abs(np.sum((oracle(params) - y) ** 2) - fp_c)
            print(f"  {name} {sv:g} | {len(b.t) - 8} {fp_b:.4g} {tb * 1e3:.2f} | {c.size - 4} {fp_c:.4g} "
                  f"{tc * 1e3:.2f} | {ratio:.2f} | {gap:.1e}")


def exact():
    s = np.linspace(0, 1, 60)
    U = np.r_[0, 0, 0, 0, 0.05, 0.1, 0.13, 0.5, 0.9, 1, 1, 1, 1]
    V = np.r_[0, 0, 0, 0, 0.3, 0.35, 1, 1, 1, 1]
    C = np.random.default_rng(2).standard_normal((len(U) - 4, len(V) - 4))
    z = np.einsum("ia,ab,jb->ij", BSpline.design_matrix(s, U, 3).toarray(), C, BSpline.design_matrix(s, V, 3).toarray())
    for positions in (False, True):
        try:
            surf, t_ours = timed(fit_surface, z[..., None], params=(s, s), tolerance=1e-10,
                                 refine_positions=positions)
        except FuncNetError as err:  # the split points are data parameters: the true knots are not found
            print(f"exact spline {len(U) - 4} x {len(V) - 4}, refine_positions={positions}: not recovered: "
                  f"{str(err)[:120]}...")
            continue
        print(f"exact spline {len(U) - 4} x {len(V) - 4}, refine_positions={positions}: {surf.size}, rms "
              f"{surf.metadata['rms_error']:.2e}, knots off by {max(np.abs(surf.knots[0] - U).max(), np.abs(surf.knots[1] - V).max()) if surf.size == (len(U) - 4, len(V) - 4) else float('nan'):.1e} ({t_ours:.2f} s)")


def franke100k():
    franke(100_000)


def dem_once():
    """One process's DEM times: a warm-up fit, then per tolerance ours then RectBivariateSpline (JSON)."""
    z = np.asarray(cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"], dtype=float)
    s, t = np.arange(344) / 343, np.arange(403) / 402
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit_surface(z[..., None], params=(s, t), tolerance=20.0)
        times = {}
        for tol in (10.0, 5.0, 2.0):
            surf, t_ours = timed(fit_surface, z[..., None], params=(s, t), tolerance=tol)
            _, t_rbs = timed(RectBivariateSpline, s, t, z, s=tol**2 * z.size)
            times[tol] = (int(np.prod(surf.size)), t_ours, t_rbs)
    print(json.dumps(times))


def dem_processes(n=7):
    runs = [json.loads(subprocess.run([sys.executable, __file__, "dem-once"], capture_output=True, text=True,
                                      check=True).stdout) for _ in range(n)]
    print(f"DEM 344 x 403, {n} processes: tolerance | ours coef | median s ours, RectBivariateSpline | "
          "median of the ratios ours / RectBivariateSpline")
    for tol in runs[0]:
        rows = np.array([run[tol] for run in runs])
        print(f"  {float(tol):4.0f} m | {int(rows[0, 0]):6d} | {np.median(rows[:, 1]):.3f} {np.median(rows[:, 2]):.3f} | "
              f"{np.median(rows[:, 1] / rows[:, 2]):.2f}")


if __name__ == "__main__":
    chosen = sys.argv[1:] or ["dem", "franke", "feature", "curves", "exact"]
    names = ("dem", "franke", "feature", "curves", "exact", "franke100k", "dem-processes", "dem-once")
    if any(name not in names for name in chosen):
        sys.exit(__doc__)
    for name in chosen:
        globals()[name.replace("-", "_")]()
