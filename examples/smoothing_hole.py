"""Smoothing a noisy height field with a hole: the same cloud fitted with and without a penalty.

    python examples/smoothing_hole.py [OUTDIR]

3000 heights of ``sin(3x) cos(2y) + x y / 2`` with noise 0.05, and no data in a disk of
radius 0.2.  A 16 x 16 cubic net fitted by plain least squares follows the noise and
flares in the hole (the functions whose support lies in the hole see no data: at this
size the plain fit is still determined, but barely); ``smoothing="gcv"`` adds a
roughness penalty, with the energy (the thin-plate energy of order 2 or 3) and its
weight chosen by generalized cross-validation.  Prints both
RMS errors against the true surface (over the whole square, and in the hole) and writes
``smoothing_compare.png`` (the two surfaces over the data) and ``smoothing_gcv.png``
(the GCV curve) into OUTDIR.
"""

import os
import sys

import numpy as np
from matplotlib.figure import Figure

from funcnets._figures import save_figure
from funcnets.surface import fit_surface
from funcnets.surface.plots import plot_gcv


def truth(x, y):
    return np.sin(3 * x) * np.cos(2 * y) + 0.5 * x * y


def cloud(seed=0, n=3000, noise=0.05):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    keep = (x - 0.55) ** 2 + (y - 0.45) ** 2 > 0.2**2
    x, y = np.r_[x[keep], 0, 1, 0, 1], np.r_[y[keep], 0, 0, 1, 1]  # corners fix the x-y frame
    return x, y, truth(x, y) + noise * rng.standard_normal(len(x))


def errors(surf):
    g = np.linspace(0, 1, 81)
    X, Y = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    err = surf.at_xy(X, Y)[:, 2] - truth(X, Y)
    hole = (X - 0.55) ** 2 + (Y - 0.45) ** 2 <= 0.2**2
    return float(np.sqrt(np.mean(err**2))), float(np.sqrt(np.mean(err[hole] ** 2)))


def main(outdir="."):
    x, y, z = cloud()
    points = np.c_[x, y, z]
    plain = fit_surface(points, params="xy", size=16)
    smooth = fit_surface(points, params="xy", size=16, smoothing="gcv")
    for name, surf in (("least squares", plain), ('smoothing="gcv"', smooth)):
        rms, hole = errors(surf)
        print(f"{name:16s} RMS vs truth {rms:.4f} (in the hole {hole:.4f})")
    meta = smooth.metadata
    print(f"chosen energy {meta['roughness']}, weight {meta['smoothing']:.3g}, effective degrees of "
          f"freedom {meta['edf']:.1f} of 256, GCV {meta['gcv']:.3g}")
    print("GCV score of each energy: " + ", ".join(f"{k} {v:.5g}" for k, v in meta["roughness_gcv"].items()))
    fig = Figure(figsize=(10, 4.2))
    g = np.linspace(0, 1, 60)
    X, Y = np.meshgrid(g, g, indexing="ij")
    for k, (title, surf) in enumerate((("least squares, 16 x 16 (clipped)", plain),
                                       ('smoothing="gcv", 16 x 16', smooth))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        P = surf.at_xy(X.ravel(), Y.ravel()).reshape(60, 60, 3)
        Z = np.clip(P[..., 2], -1.2, 1.4)  # the plain fit leaves the chart in the hole: clipped
        ax.plot_surface(P[..., 0], P[..., 1], Z, cmap="viridis", linewidth=0, alpha=0.85)
        ax.scatter(x[::6], y[::6], z[::6], s=1, c="k")
        ax.set_zlim(-1.2, 1.4)
        ax.set_title(title)
    fig.tight_layout()
    os.makedirs(outdir, exist_ok=True)
    save_figure(fig, os.path.join(outdir, "smoothing_compare.png"), 110)
    plot_gcv(smooth, os.path.join(outdir, "smoothing_gcv.png"))
    print(f"wrote {outdir}/smoothing_compare.png and {outdir}/smoothing_gcv.png")


if __name__ == "__main__":
    main(*sys.argv[1:2])
