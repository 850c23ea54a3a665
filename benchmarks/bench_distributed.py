"""Fitting on a Dask cluster: points per second with 1 and 2 workers, and memory per worker.

    python benchmarks/bench_distributed.py [--points 2e6] [--files 8] [--size 43] [--workers 1,2]

The point cloud (a height field x, y, z) is written as ``--files`` ``.npy``
chunk files in a temporary folder (the "shared storage" of a real cluster);
each run starts a ``LocalCluster`` of N worker processes (one thread each),
fits ``--size`` x ``--size`` control points with ``params="xy"`` through
:func:`funcnets.surface.stream.fit_surface_streamed` on the client, and
reports the wall time of the fit, points per second, and the peak resident
memory of every worker process (``ru_maxrss``, asked of each worker after
the fit).  For comparison, the same fit streamed in this process without
Dask.  Each worker holds one block (``--block`` rows) at a time plus the
partial normal equations; the client receives only the summed partial
results.
"""

import argparse
import os
import resource
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from bench_streaming import write_cloud  # noqa: E402  (the same height field)


def peak_rss():
    """This process's peak resident memory in bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def write_files(folder, n, files):
    """The cloud as ``files`` .npy chunks; returns their paths."""
    paths, per = [], -(-n // files)
    whole = os.path.join(folder, "whole.npy")
    write_cloud(whole, n)
    cloud = np.load(whole, mmap_mode="r")
    for k in range(files):
        paths.append(os.path.join(folder, f"part{k:03d}.npy"))
        np.save(paths[-1], cloud[k * per:(k + 1) * per])
    del cloud
    os.remove(whole)
    return paths


def fit_on_cluster(paths, workers, size, block):
    from dask.distributed import Client, LocalCluster

    from funcnets.learn.distributed import npy_array
    from funcnets.surface.stream import fit_surface_streamed

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("funcnets.surface.stream"))  # imports out of the timing
        points = npy_array(paths, chunk_rows=block)
        start = time.perf_counter()
        surf = fit_surface_streamed(points, params="xy", size=(size, size), client=client)
        seconds = time.perf_counter() - start
        memory = client.run(peak_rss)
    return surf, seconds, sorted(memory.values())


def fit_in_process(paths, size, block):
    from funcnets.surface.stream import fit_surface_streamed, point_chunks

    arrays = [np.load(p, mmap_mode="r") for p in paths]
    start = time.perf_counter()
    surf = fit_surface_streamed(point_chunks(arrays, block), params="xy", size=(size, size))
    return surf, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", default="2e6", help="number of points (default 2e6)")
    parser.add_argument("--files", type=int, default=8, help="number of .npy chunk files (default 8)")
    parser.add_argument("--size", type=int, default=43, help="control points per direction (default 43)")
    parser.add_argument("--block", type=int, default=1 << 18, help="rows per task (default 262144)")
    parser.add_argument("--workers", default="1,2", help="worker counts to run (default 1,2)")
    args = parser.parse_args(argv)
    n = int(float(args.points))
    os.environ.setdefault("FUNCNETS_PROGRESS", "0")
    with tempfile.TemporaryDirectory(prefix="funcnets-bench-") as folder:
        paths = write_files(folder, n, args.files)
        size_mib = sum(os.path.getsize(p) for p in paths) / 2**20
        print(f"{n} points in {args.files} .npy files ({size_mib:.0f} MiB), {args.size} x {args.size} "
              f"control points, blocks of {args.block} rows")
        reference, seconds = fit_in_process(paths, args.size, args.block)
        print(f"in process, streamed   {seconds:7.2f} s  {n / seconds:12.0f} points/s")
        for workers in (int(v) for v in args.workers.split(",")):
            surf, seconds, memory = fit_on_cluster(paths, workers, args.size, args.block)
            agree = np.abs(surf.control_points - reference.control_points).max()
            per = ", ".join(f"{m / 2**20:.0f}" for m in memory)
            print(f"{workers} worker(s)            {seconds:7.2f} s  {n / seconds:12.0f} points/s  "
                  f"peak RSS per worker {per} MiB  (max |diff| to in-process {agree:.1e})")


if __name__ == "__main__":
    main()
