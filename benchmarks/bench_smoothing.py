"""Smoothing for real data: the targets of the "surfaces for real data" issue, side by side.

    python benchmarks/bench_smoothing.py [--quick] [--repeat N] [--seed S]

Rows:

1. 5000 noisy scattered heights (noise 0.05) of a smooth surface with a hole (a disk of
   radius 0.2 without data), cubic, 30 x 30 control points, ``fit_surface(...,
   params="xy", smoothing="gcv")`` against pygam's ``LinearGAM(te(0, 1, n_splines=[20,
   20])).gridsearch(X, z)`` on the same data, in the same process: the RMS error against
   the true surface over a 101 x 101 grid of the square (hole included), and the time.
   Targets: funcnets' RMS <= pygam's, and funcnets >= 10x faster.
2. 9 points on a plane, 4 x 4 control points, ``smoothing="gcv"``: the largest deviation
   from the plane over a grid.  Target: <= 1e-8.

BLAS is limited to one thread (``OPENBLAS_NUM_THREADS`` etc. = 1 unless set).  pygam is a
benchmark-only peer (``pip install pygam``); without it row 1 prints funcnets alone.
"""

import argparse
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np

from funcnets.surface import fit_surface


def truth(x, y):
    return np.sin(3 * x) * np.cos(2 * y) + 0.5 * x * y


def holey_cloud(seed, n=5000, noise=0.05):
    rng = np.random.default_rng(seed)
    x, y = rng.random(n), rng.random(n)
    keep = (x - 0.6) ** 2 + (y - 0.4) ** 2 > 0.2**2
    x, y = x[keep], y[keep]
    # the corners pin the x-y frame to the unit square, so both fits see the same domain
    x, y = np.r_[x, 0, 1, 0, 1], np.r_[y, 0, 0, 1, 1]
    return x, y, truth(x, y) + noise * rng.standard_normal(len(x))


def median_time(run, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def row_hole(seed, repeats):
    x, y, z = holey_cloud(seed)
    g = np.linspace(0, 1, 101)
    GX, GY = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    ours_t, surf = median_time(lambda: fit_surface(np.c_[x, y, z], params="xy", size=30,
                                                   smoothing="gcv"), repeats)
    ours_rms = float(np.sqrt(np.mean((surf.at_xy(GX, GY)[:, 2] - truth(GX, GY)) ** 2)))
    print(f"1 hole, 30 x 30, gcv: funcnets {ours_t:.3f} s, RMS vs truth {ours_rms:.5f} "
          f"(weight {surf.metadata['smoothing']:.3g}, edf {surf.metadata['edf']:.1f}, "
          f"{len(z)} points)")
    try:
        from pygam import LinearGAM, te
    except ImportError:
        print("  pygam not installed: pip install pygam to compare")
        return None
    X = np.c_[x, y]
    peer_t, gam = median_time(lambda: LinearGAM(te(0, 1, n_splines=[20, 20])).gridsearch(
        X, z, progress=False), max(1, repeats // 2))
    peer_rms = float(np.sqrt(np.mean((gam.predict(np.c_[GX, GY]) - truth(GX, GY)) ** 2)))
    speed = peer_t / ours_t
    ok = ours_rms <= peer_rms and speed >= 10
    print(f"  pygam LinearGAM(te(0, 1, n_splines=[20, 20])).gridsearch: {peer_t:.3f} s, RMS "
          f"{peer_rms:.5f}")
    print(f"  RMS funcnets / pygam = {ours_rms / peer_rms:.3f} (target <= 1), speed-up "
          f"{speed:.1f}x (target >= 10x): {'PASS' if ok else 'FAIL'}")
    return ok


def row_plane(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.random(9), rng.random(9)
    z = 1 + 2 * x - 3 * y
    surf = fit_surface(np.c_[x, y, z], params="xy", size=4, smoothing="gcv")
    g = np.linspace(0, 1, 21)
    (x0, y0), (sx, sy) = surf.metadata["xy_frame"]["origin"], surf.metadata["xy_frame"]["span"]
    GX, GY = (a.ravel() for a in np.meshgrid(x0 + sx * g, y0 + sy * g, indexing="ij"))
    P = surf.at_xy(GX, GY)
    dev = float(np.max(np.abs(P[:, 2] - (1 + 2 * GX - 3 * GY))))
    print(f"2 plane, 9 points, 4 x 4, gcv: max deviation {dev:.2e} (target <= 1e-8): "
          f"{'PASS' if dev <= 1e-8 else 'FAIL'}")
    return dev <= 1e-8


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeat
    row_hole(args.seed, repeats)
    row_plane(args.seed)


if __name__ == "__main__":
    main()
