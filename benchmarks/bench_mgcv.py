"""Smoothing at scale against R's mgcv: the anchor row of the performance issue, side by side.

    python benchmarks/bench_mgcv.py [--n N] [--seed S] [--size K] [--repeat R]

One row: ``N`` (default 1e5) noisy scattered heights (noise 0.05) of the smooth surface of
``bench_smoothing.py`` with its hole (a disk of radius 0.2 without data), cubic, ``K x K``
(default 30) control points:

* funcnets: ``fit_surface(np.c_[x, y, z], params="xy", size=K, smoothing="gcv")`` (the
  default ``roughness="auto"``), median of ``--repeat`` fits after one untimed fit;
* mgcv: ``bam(z ~ te(x, y, k = c(K, K)), discrete = TRUE, method = "fREML", nthreads = 1)``,
  run by ``Rscript`` on the same points (written to a temporary CSV); its time is that of
  ``bam`` alone, measured inside R (``system.time``), so R's start-up and the CSV are not
  counted; its prediction over the grid comes back through a second CSV.

Both are scored by the RMS error against the true surface over the 101 x 101 grid of the
unit square (hole included).  Targets: funcnets' RMS at most mgcv's (the ratio <= 1) and
funcnets at least 10x faster.  mgcv is a benchmark-only peer (Debian: ``apt-get install
r-cran-mgcv``); without ``Rscript`` and mgcv the row prints funcnets alone and says so.
BLAS on one thread for both (``OPENBLAS_NUM_THREADS`` etc. = 1 unless set), as mgcv's
``nthreads = 1``.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_smoothing import GRID, holey_cloud, median_time, rms_vs_truth  # noqa: E402

from funcnets.surface import fit_surface  # noqa: E402

R_SCRIPT = r"""
suppressMessages(library(mgcv))
args <- commandArgs(trailingOnly = TRUE)
d <- read.csv(args[1])
k <- as.integer(args[4])
t <- system.time(m <- bam(z ~ te(x, y, k = c(k, k)), data = d, discrete = TRUE,
                          method = "fREML", nthreads = 1))[["elapsed"]]
g <- read.csv(args[2])
write.csv(data.frame(z = predict(m, g)), args[3], row.names = FALSE)
cat(sprintf("%.6f %.3f\n", t, sum(m$edf)))
"""


def mgcv_fit(x, y, z, size):
    """``(seconds, edf, predict)`` of mgcv's bam on the points, or None without R and mgcv."""
    rscript = shutil.which("Rscript")
    if rscript is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        np.savetxt(tmp / "d.csv", np.c_[x, y, z], delimiter=",", header="x,y,z", comments="")
        GX, GY = (a.ravel() for a in np.meshgrid(GRID, GRID, indexing="ij"))
        np.savetxt(tmp / "g.csv", np.c_[GX, GY], delimiter=",", header="x,y", comments="")
        (tmp / "fit.R").write_text(R_SCRIPT)
        run = subprocess.run([rscript, str(tmp / "fit.R"), str(tmp / "d.csv"), str(tmp / "g.csv"),
                              str(tmp / "p.csv"), str(size)], capture_output=True, text=True)
        if run.returncode != 0:
            print(f"  mgcv failed (is r-cran-mgcv installed?): {run.stderr.strip().splitlines()[-1:]}")
            return None
        seconds, edf = (float(v) for v in run.stdout.split()[-2:])
        values = np.loadtxt(tmp / "p.csv", delimiter=",", skiprows=1)
    lookup = dict(zip(zip(GX.tolist(), GY.tolist()), values.tolist()))
    return seconds, edf, lambda X, Y: np.array([lookup[p] for p in zip(X.tolist(), Y.tolist())])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=float, default=1e5, help="points before the hole (default 1e5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=30, help="control points a direction (mgcv's k)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    x, y, z = holey_cloud(args.seed, n=int(args.n))
    print(f"mgcv row: {len(z)} points, noise 0.05, a hole, {args.size} x {args.size}, seed {args.seed}")
    fit = lambda: fit_surface(np.c_[x, y, z], params="xy", size=args.size, smoothing="gcv")  # noqa: E731
    fit()  # builds the network once per process, as every row of the benchmarks does
    t_fn, surf = median_time(fit, args.repeat)
    rms_fn = rms_vs_truth(lambda X, Y: surf.at_xy(X, Y)[:, 2])
    print(f"  funcnets fit_surface(smoothing='gcv'): {t_fn:.3f} s, RMS vs truth {rms_fn:.5f} "
          f"(edf {surf.metadata['edf']:.1f}, {surf.metadata['roughness']})")
    peer = mgcv_fit(x, y, z, args.size)
    if peer is None:
        print("  mgcv not available (Rscript with r-cran-mgcv): funcnets alone")
        return
    t_r, edf_r, predict = peer
    rms_r = rms_vs_truth(predict)
    print(f"  mgcv bam(te(x, y, k = c({args.size}, {args.size})), discrete, fREML, nthreads = 1): "
          f"{t_r:.3f} s, RMS vs truth {rms_r:.5f} (edf {edf_r:.1f})")
    ratio, speed = rms_fn / rms_r, t_r / t_fn
    print(f"  RMS funcnets / mgcv = {ratio:.3f} (target <= 1: {'PASS' if ratio <= 1 else 'FAIL'}), "
          f"speed-up {speed:.1f}x (target >= 10: {'PASS' if speed >= 10 else 'FAIL'})")


if __name__ == "__main__":
    main()
