"""A scattered fit under a concurrent CPU load: the 3e5-point, 40 x 40 fit quiet and loaded.

    python benchmarks/bench_load.py [--rounds 5] [--fits 3] [--n 300000] [--interior 40] [--busy N]

The problem of row 1 of ``bench_surface.py --only targets`` (3e5 scattered heights
``sin(4 s) cos(3 t)`` plus noise, cubic, 40 x 40 interior knots), fitted with
``fit_surface`` in the default environment (the script sets no thread variables).
The script itself makes the load: ``--busy`` processes (default one per core
this process may run on, ``os.sched_getaffinity``), each a Python loop that
never sleeps, started before a loaded batch and killed (by their process ids)
after it.  Rounds alternate a quiet batch and a loaded batch of ``--fits`` fits;
printed: the median wall time of each, their ratio (target: loaded <= 1.5 x
quiet, issue 27), the load average before and after, and the threads the fit
may use (cores, the compiled kernels' split, BLAS).

"Quiet" means without this script's load: on a shared machine other jobs run
during both batches, so read the load average with the ratio.
"""

import argparse
import os
import subprocess
import sys
import time

import numpy as np

from funcnets._blas import cores
from funcnets.learn.tensor import _normal
from funcnets.surface import fit_surface

BUSY = "while True:\n    pass\n"  # one core's worth of work, forever


def heights(n, seed=0):
    """Row 1's data: (s, t, z) of n scattered points."""
    rng = np.random.default_rng(seed)
    s, t = rng.random(n), rng.random(n)
    return s, t, np.sin(4 * s) * np.cos(3 * t) + 0.01 * rng.standard_normal(n)


class Load:
    """``count`` busy child processes while the context is open."""

    def __init__(self, count, own_session=True):
        self.count, self.own_session, self.children = count, own_session, []

    def __enter__(self):
        self.children = [subprocess.Popen([sys.executable, "-c", BUSY], start_new_session=self.own_session)
                         for _ in range(self.count)]
        time.sleep(0.5)  # (the children start and take their cores)
        return self

    def __exit__(self, *exc):
        for child in self.children:
            child.kill()
        for child in self.children:
            child.wait()
        self.children = []


def batch(fit, fits):
    times = []
    for _ in range(fits):
        start = time.perf_counter()
        fit()
        times.append(time.perf_counter() - start)
    return times


def blas_threads():
    from threadpoolctl import threadpool_info

    return ", ".join(f"{lib['internal_api']} {lib['num_threads']}" for lib in threadpool_info()
                     if lib["user_api"] == "blas") or "none found"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="quiet/loaded rounds (default 5)")
    parser.add_argument("--fits", type=int, default=3, help="fits per batch (default 3)")
    parser.add_argument("--n", type=float, default=3e5, help="scattered points (default 3e5)")
    parser.add_argument("--interior", type=int, default=40, help="interior knots per direction (default 40)")
    parser.add_argument("--busy", type=int, help="busy processes of the load (default: one per core)")
    parser.add_argument("--same-session", action="store_true",
                        help="run the load in this script's session (default: a session of its own)")
    args = parser.parse_args(argv)
    n, M = int(args.n), args.interior + 4
    busy = cores() if args.busy is None else args.busy
    s, t, z = heights(n)

    def fit():
        return fit_surface(z, params=(s, t), size=(M, M))

    fit()  # imports, the simplification of this size, the kernels' cache
    before = os.getloadavg()
    quiet, loaded = [], []
    for _ in range(args.rounds):
        quiet += batch(fit, args.fits)
        with Load(busy, own_session=not args.same_session):
            loaded += batch(fit, args.fits)
    after = os.getloadavg()
    q, ld = float(np.median(quiet)), float(np.median(loaded))
    ratio = ld / q
    print(f"fit_surface, {n} scattered points, {args.interior}x{args.interior} interior knots; "
          f"{args.rounds} rounds of {args.fits} fits each, quiet then loaded")
    print(f"threads: {cores()} cores (affinity); kernels split above {_normal.PARALLEL_ROWS} rows a thread; "
          f"BLAS: {blas_threads()}; load: {busy} busy processes "
          f"({'in this session' if args.same_session else 'in a session of their own'})")
    print(f"load average before {before[0]:.2f}, after {after[0]:.2f} (1 min)")
    print(f"quiet  median {q:.4f} s  (min {min(quiet):.4f}, max {max(quiet):.4f})")
    print(f"loaded median {ld:.4f} s  (min {min(loaded):.4f}, max {max(loaded):.4f})")
    print(f"loaded / quiet = {ratio:.2f}x  (target <= 1.5x): {'PASS' if ratio <= 1.5 else 'FAIL'}")


if __name__ == "__main__":
    main()
