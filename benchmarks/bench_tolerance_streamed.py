"""A fit to a tolerance on streamed points beside the same fit in memory (issue 28, streamed and Dask).

Run: ``python benchmarks/bench_tolerance_streamed.py [--points 1000000] [--tolerance 1e-3]
[--chunk-rows 262144]``.

Franke's function at ``--points`` uniform random points (seed 0, noise-free), saved as a ``.npy``
file.  Each contender runs in a fresh process (its peak memory its own):

* ``streamed``: ``fit_surface(np.load(path, mmap_mode="r"), params="xy", tolerance=T)`` -- the
  points read ``--chunk-rows`` rows at a time, one pass a round on all points, the coarse rounds on
  the first pass's sample and knot removal from the last round's sums
  (:mod:`funcnets.surface.tolerance_streamed`);
* ``memory``: ``fit_surface(np.load(path), params="xy", tolerance=T)`` -- the rule in memory
  (coarse rounds on every k-th point, knot removal).

A row prints the seconds of the fit (after a warm-up fit of 2000 points in the same process: the
compiled kernels loaded), the rounds (those on every k-th point apart, the trims, the knots removed),
the passes over the file
(streamed: chunk reads counted by a wrapper in a second, untimed run, divided by the chunks of a
pass), the coefficients and the error, and the peak memory: the largest resident set of the process
(``resource.getrusage``) and the growth of the resident set over the fit.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def franke(x, y):
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-((9 * x + 1) ** 2) / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-((9 * x - 4) ** 2) - (9 * y - 7) ** 2))


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # (Linux: kilobytes)


def _current_rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def child(mode, path, tolerance, chunk_rows):
    """One contender in this process; prints a JSON line."""
    from funcnets.surface import fit_surface
    from funcnets.surface.tolerance_streamed import fit_streamed_to_tolerance

    xy = np.random.default_rng(1).random((2000, 2))
    fit_surface(np.c_[xy, franke(*xy.T)], params="xy", tolerance=1e-2)  # warm-up: kernels loaded
    before = _current_rss_mb()
    start = time.perf_counter()
    if mode == "streamed":
        surf = fit_streamed_to_tolerance(np.load(path, mmap_mode="r"), "xy", None, 3, "uniform", None,
                                         tolerance=tolerance, chunk_rows=chunk_rows)
    else:
        surf = fit_surface(np.load(path), params="xy", tolerance=tolerance)
    seconds = time.perf_counter() - start
    tol = surf.metadata["tolerance"]
    out = {"mode": mode, "seconds": seconds, "size": list(surf.size), "n_coefficients": int(np.prod(surf.size)),
           "rms_error": surf.metadata["rms_error"], "met": tol["met"],
           "rounds": len(tol["rounds"]), "coarse_rounds": sum(1 for r in tol["rounds"] if r.get("points")),
           "trim_rounds": sum(1 for r in tol["rounds"] if r.get("trim")),
           "removed": sum(r.get("removed", 0) for r in tol["rounds"]),
           "peak_rss_mb": _rss_mb(), "rss_growth_mb": _rss_mb() - before}
    if mode == "streamed":  # the passes, counted (a second run, not timed)
        reads = [0]
        mapped = np.load(path, mmap_mode="r")

        def chunks():
            reads[0] += 1
            for lo in range(0, len(mapped), chunk_rows):
                yield mapped[lo:lo + chunk_rows]

        fit_streamed_to_tolerance(chunks, "xy", None, 3, "uniform", None, tolerance=tolerance)
        out["passes"] = reads[0]
    print(json.dumps(out))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--tolerance", type=float, default=1e-3)
    parser.add_argument("--chunk-rows", type=int, default=1 << 18)
    parser.add_argument("--child", nargs=2, metavar=("MODE", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(args.child[0], args.child[1], args.tolerance, args.chunk_rows)
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "franke.npy")
        xy = np.random.default_rng(0).random((args.points, 2))
        np.save(path, np.c_[xy, franke(*xy.T)])
        print(f"Franke, {args.points} scattered points ({os.path.getsize(path) / 2**20:.0f} MB .npy), "
              f"tolerance {args.tolerance:g} (rms), chunks of {args.chunk_rows} rows")
        for mode in ("streamed", "memory"):
            line = subprocess.run([sys.executable, __file__, "--child", mode, path, "--tolerance",
                                   str(args.tolerance), "--chunk-rows", str(args.chunk_rows)],
                                  check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1]
            r = json.loads(line)
            passes = f"  passes {r['passes']}" if "passes" in r else ""
            print(f"{mode:9s} {r['seconds']:7.2f} s  rounds {r['rounds']} ({r['coarse_rounds']} coarse, "
                  f"{r['trim_rounds']} trim, {r['removed']} knots removed){passes}  {r['size'][0]} x {r['size'][1]} = {r['n_coefficients']} "
                  f"coefficients  rms {r['rms_error']:.3g} (met: {r['met']})  peak RSS {r['peak_rss_mb']:.0f} MB, "
                  f"growth over the fit {r['rss_growth_mb']:.0f} MB")


if __name__ == "__main__":
    main()
