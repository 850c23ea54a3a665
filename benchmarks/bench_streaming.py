"""Streaming: ``funcnets fit-surface FILE.npy --params xy --size 43x43`` at 1e6 and 1e7 points.

    python benchmarks/bench_streaming.py [--sizes 1e6,1e7] [--folder DIR] [--keep]

Writes a height field of n points (x, y, z) as a ``.npy`` file per size (1e7
points: 240 MB), then runs the command line on it in a child process and
reports the wall time (and the child's CPU time: on a shared machine the
wall time also counts waiting for a core) and the child's peak resident memory (``ru_maxrss`` of
``os.wait4``, what ``/usr/bin/time -v`` prints as "Maximum resident set
size").  The targets (issue 11): peak RSS <= file size + 1 GiB, and the
1e7-point time <= 12 x the 1e6-point time.  The file is memory-mapped and
fitted chunk by chunk (:mod:`funcnets.surface.stream`): the memory holds one
chunk (2^20 rows) and the 1849 x 1849 banded normal matrix, plus the pages of
the mapped file that the kernel keeps resident (they count in RSS while they
are mapped, and are given back under memory pressure).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

GIB = 1 << 30


def write_cloud(path, n, seed=0, block=1 << 21):
    """A smooth height field of n points, written block by block (bounded memory)."""
    out = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(n, 3))
    rng = np.random.default_rng(seed)
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        xy = rng.random((hi - lo, 2)) * [4.0, 3.0]
        z = np.sin(xy[:, 0]) * np.cos(xy[:, 1]) + 0.01 * rng.standard_normal(hi - lo)
        out[lo:hi] = np.c_[xy, z]
    out.flush()
    del out


def run_cli(path, size="43x43"):
    """(wall seconds, CPU seconds, peak RSS in bytes, stdout) of the command in a child process."""
    cmd = [sys.executable, "-m", "funcnets", "fit-surface", path, "--params", "xy", "--size", size]
    env = dict(os.environ, FUNCNETS_PROGRESS="0")
    start = time.perf_counter()
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    output = child.stdout.read().decode()
    _, status, usage = os.wait4(child.pid, 0)
    seconds = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{output}")
    return seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024, output


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1e6,1e7", help="point counts (default 1e6,1e7)")
    parser.add_argument("--folder", help="where to write the .npy files (default: a temporary folder)")
    parser.add_argument("--keep", action="store_true", help="keep the files")
    args = parser.parse_args(argv)
    sizes = [int(float(v)) for v in args.sizes.split(",")]
    folder = args.folder or tempfile.mkdtemp(prefix="funcnets-bench-")
    rows = []
    for n in sizes:
        path = os.path.join(folder, f"cloud_{n}.npy")
        if not os.path.exists(path):
            write_cloud(path, n)
        seconds, cpu, rss, output = run_cli(path)
        size = os.path.getsize(path)
        rows.append((n, seconds, rss, size))
        print(f"n={n:>10}  file {size / 2**20:8.1f} MiB  time {seconds:7.2f} s (CPU {cpu:6.2f} s)  peak RSS "
              f"{rss / 2**20:8.1f} MiB  (target <= file + 1 GiB = {(size + GIB) / 2**20:.0f} MiB: "
              f"{'ok' if rss <= size + GIB else 'MISSED'})")
        print("    " + output.strip().replace("\n", "\n    "))
        if not args.keep:
            os.remove(path)
    if len(rows) >= 2:
        (n0, t0, _, _), (n1, t1, _, _) = rows[0], rows[-1]
        print(f"time ratio {n1:g} / {n0:g} points: {t1 / t0:.2f}x (target <= 12x: "
              f"{'ok' if t1 / t0 <= 12 else 'MISSED'})")
    if not args.folder and not args.keep:
        os.rmdir(folder)


if __name__ == "__main__":
    main()
