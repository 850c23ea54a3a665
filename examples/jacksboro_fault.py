"""A B-spline surface for a real terrain: matplotlib's Jacksboro fault DEM, with model selection.

    python examples/jacksboro_fault.py [OUTDIR]

The digital elevation model (344 x 403 heights, metres, 3-arc-second spacing) ships
with matplotlib (``cbook.get_sample_data("jacksboro_fault_dem.npz")``).  The heights
on every 4th row and column (86 x 101) are the training grid; the grid shifted by
two rows and columns is the testing grid -- points the fit never saw.  Every size
in SIZES x SIZES is fitted through the engine path (``select_surface``), scored on
the testing grid, and the most parsimonious size within 5 % of the best testing
error is kept.  Writes ``jacksboro_selection.png`` (the error tables) and
``jacksboro_surface.png`` (the surface over a sample of the data) into OUTDIR.
"""

import os
import sys

import numpy as np
from matplotlib import cbook

from funcnets.surface import select_surface
from funcnets.surface.plots import plot_selection, plot_surface

SIZES = (8, 14, 20, 26)


def load():
    dem = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = np.asarray(dem["elevation"], dtype=float)
    n_s, n_t = z.shape
    s, t = np.arange(n_s) / (n_s - 1), np.arange(n_t) / (n_t - 1)
    return z, s, t


def main(outdir="."):
    z, s, t = load()
    train = z[::4, ::4, None]
    test = z[2::4, 2::4, None]
    sel = select_surface(train, params=(s[::4], t[::4]), sizes=SIZES,
                         test=(test, (s[2::4], t[2::4])))
    print(f"{train.shape[0]} x {train.shape[1]} training heights, {test.shape[0]} x {test.shape[1]} testing")
    print(sel.table("train_rms"))
    print(sel.table("test_rms"))
    M, N, degree = sel.best
    k = sel.degrees.index(degree)
    i, j = SIZES.index(M), SIZES.index(N)
    print(f"best (M, N) = ({M}, {N}): testing RMS {sel.tables['test_rms'][k, i, j]:.2f} m, "
          f"mean {sel.tables['test_mean'][k, i, j]:.2f} m (heights {z.min():.0f}-{z.max():.0f} m)")
    plot_selection(sel, os.path.join(outdir, "jacksboro_selection.png"))
    sample = np.stack([*np.meshgrid(s[::12], t[::12], indexing="ij"), z[::12, ::12]], axis=-1)
    plot_surface(sel.surface, points=sample, control_net=False, resolution=80,
                 path=os.path.join(outdir, "jacksboro_surface.png"),
                 title=f"Jacksboro fault DEM, {M} x {N} control points")
    return sel


if __name__ == "__main__":
    main(*sys.argv[1:])
