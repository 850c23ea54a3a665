"""Where a new user waits: `funcnets --help` and surface selection, as whole processes.

    python benchmarks/bench_select.py [--runs N] [--points N]

Writes a CSV of noisy points of sin(3x) cos(2y) + 0.5 y^2 on [0, 1]^2 minus a disc
of radius 0.2 (the hole), then times, each as its own `funcnets` process (start-up,
reading, fitting, printing): `funcnets --help`, one fit of the largest size of the
selection (12 x 12), `--select 4:12` (5-fold cross-validation), and both again with
`--smoothing gcv`.  Prints the median wall and CPU time (user + system, of the process)
of each, and the ratios of issue 27: selection / one fit at most 2 (5 with GCV),
`--help` at most 0.5 s.  The commands run interleaved, so that a change of load on the
machine touches every row alike.
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

COMMANDS = {
    "help": ["--help"],
    "fit 12x12": ["fit-surface", "{csv}", "--params", "xy", "--size", "12x12"],
    "select 4:12": ["fit-surface", "{csv}", "--params", "xy", "--select", "4:12"],
    "fit 12x12 gcv": ["fit-surface", "{csv}", "--params", "xy", "--size", "12x12", "--smoothing", "gcv"],
    "select 4:12 gcv": ["fit-surface", "{csv}", "--params", "xy", "--select", "4:12", "--smoothing", "gcv"],
}
#: (row, the row it is compared with, the most the ratio may be)
TARGETS = [("select 4:12", "fit 12x12", 2.0), ("select 4:12 gcv", "fit 12x12 gcv", 5.0)]
HELP_TARGET = 0.5


def hole_points(n, seed=27):
    """``n`` noisy heights (sd 0.02) on [0, 1]^2 outside the disc of radius 0.2 about its centre."""
    rng = np.random.default_rng(seed)
    chunks = []
    while sum(len(c) for c in chunks) < n:
        x, y = rng.uniform(0, 1, (2, 2 * n))
        keep = (x - 0.5) ** 2 + (y - 0.5) ** 2 > 0.2**2
        chunks.append(np.column_stack([x[keep], y[keep]]))
    xy = np.vstack(chunks)[:n]
    z = np.sin(3 * xy[:, 0]) * np.cos(2 * xy[:, 1]) + 0.5 * xy[:, 1] ** 2 + rng.normal(0, 0.02, n)
    return np.column_stack([xy, z])


def timed(argv):
    """Wall and CPU seconds of one ``funcnets`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "funcnets", *argv], check=True, capture_output=True,
                   env=dict(os.environ, MPLBACKEND="Agg"))
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of each command (median; default 3)")
    parser.add_argument("--points", type=int, default=5000, help="points of the CSV (default 5000)")
    args = parser.parse_args()
    folder = tempfile.mkdtemp()
    csv = os.path.join(folder, "hole.csv")
    np.savetxt(csv, hole_points(args.points), delimiter=",", header="x,y,z", comments="")
    timed(["fit-surface", csv, "--params", "xy", "--size", "12x12"])  # numba's cache, once
    times = {name: [] for name in COMMANDS}
    for _ in range(args.runs):
        for name, argv in COMMANDS.items():
            times[name].append(timed([a.format(csv=csv) for a in argv]))
    wall = {name: statistics.median(w for w, _ in v) for name, v in times.items()}
    cpu = {name: statistics.median(c for _, c in v) for name, v in times.items()}
    print(f"{args.points} points with a hole, medians of {args.runs} whole processes "
          f"(load average {os.getloadavg()[0]:.1f}):")
    for name in COMMANDS:
        print(f"  funcnets {name:18s} wall {wall[name]:7.2f} s   cpu {cpu[name]:7.2f} s")
    print(f"  --help: {wall['help']:.2f} s wall (target <= {HELP_TARGET} s)")
    for row, base, target in TARGETS:
        print(f"  {row} / {base}: {wall[row] / wall[base]:.2f}x wall, {cpu[row] / cpu[base]:.2f}x cpu "
              f"(target <= {target:g}x)")


if __name__ == "__main__":
    main()
