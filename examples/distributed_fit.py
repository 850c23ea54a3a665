"""A B-spline surface from a point cloud in chunked .npy files, fitted on a Dask LocalCluster.

    python examples/distributed_fit.py [--points 2e6] [--files 8] [--workers 2]
                                       [--memory-limit 500MiB] [--size 30] [--big]

The cloud -- a terrain-like height field z = f(x, y) with noise -- is written
as ``--files`` ``.npy`` chunk files in a temporary folder, standing for the
shared storage of a real cluster.  A ``LocalCluster`` of ``--workers`` worker
processes, each limited to ``--memory-limit`` (dask pauses a worker at 80 % of
it and restarts it at 95 %), fits ``--size`` x ``--size`` control points: every
task memory-maps one block of one file on its worker and returns the block's
partial normal equations; the client adds them up in a tree and solves once.
The client never holds the cloud, and no worker holds more than a block.

By default the run is small (2e6 points, 46 MiB, well under a minute).  With
``--big`` the cloud is 6e7 points in 48 files, 1.3 GiB: larger than the whole
cluster's memory (2 workers x 500 MiB), which is the point -- the fit still
runs, in a few minutes on two cores.  On a real cluster, replace the
LocalCluster by ``Client("tcp://scheduler:8786")`` and the temporary folder by
a path every worker mounts (docs/distributed.md).
"""

import argparse
import os
import resource
import tempfile
import time

import numpy as np


def write_cloud(folder, n, files, seed=0):
    """The cloud as ``files`` .npy files, written one file at a time (bounded memory)."""
    rng = np.random.default_rng(seed)
    paths, per = [], -(-n // files)
    for k in range(files):
        m = min(per, n - k * per)
        xy = rng.random((m, 2)) * [1000.0, 800.0]                    # metres
        z = (30 * np.sin(xy[:, 0] / 170) * np.cos(xy[:, 1] / 130) + 0.004 * xy[:, 0]
             + rng.normal(0, 0.3, m))                                  # a rolling terrain, 0.3 m noise
        paths.append(os.path.join(folder, f"tile{k:03d}.npy"))
        np.save(paths[-1], np.c_[xy, z])
    return paths


def peak_rss():
    """Peak resident memory of this process, in bytes."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", default="2e6", help="number of points (default 2e6)")
    parser.add_argument("--files", type=int, default=8, help="number of .npy files (default 8)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--memory-limit", default="500MiB", help="memory limit per worker (default 500MiB)")
    parser.add_argument("--size", type=int, default=30, help="control points per direction (default 30)")
    parser.add_argument("--big", action="store_true", help="6e7 points in 48 files (1.3 GiB)")
    args = parser.parse_args(argv)
    n, files = (60_000_000, 48) if args.big else (int(float(args.points)), args.files)

    from dask.distributed import Client, LocalCluster
    from dask.utils import parse_bytes

    from funcnets.learn.distributed import npy_array
    from funcnets.surface.stream import fit_surface_streamed

    with tempfile.TemporaryDirectory(prefix="funcnets-cloud-") as folder:
        paths = write_cloud(folder, n, files)
        size = sum(os.path.getsize(p) for p in paths)
        limit = parse_bytes(args.memory_limit) * args.workers
        print(f"{n} points in {files} files: {size / 2**20:.0f} MiB on disk; cluster memory limit "
              f"{args.workers} x {args.memory_limit} = {limit / 2**20:.0f} MiB "
              f"({'larger' if size > limit else 'smaller'} than the cloud)")
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          memory_limit=args.memory_limit, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            points = npy_array(paths, chunk_rows=1 << 18)                 # headers only, here
            start = time.perf_counter()
            surf = fit_surface_streamed(points, params="xy", size=(args.size, args.size), client=client)
            seconds = time.perf_counter() - start
            workers = sorted(client.run(peak_rss).values())
        meta = surf.metadata
        print(f"fitted {args.size} x {args.size} control points in {seconds:.1f} s "
              f"({n / seconds:,.0f} points/s)")
        print(f"distance to the data: rms {meta['rms_error']:.3f} m, max {meta['max_error']:.3f} m "
              f"(the noise is 0.3 m)")
        print("peak memory: workers " + ", ".join(f"{m / 2**20:.0f}" for m in workers)
              + f" MiB; this process {peak_rss() / 2**20:.0f} MiB")
        x0, y0 = meta["xy_frame"]["origin"]
        print(f"surface over x in [{x0:.1f}, {x0 + meta['xy_frame']['span'][0]:.1f}] m: "
              f"height at the centre {surf(0.5, 0.5)[0, 2]:.2f} m")


if __name__ == "__main__":
    main()
