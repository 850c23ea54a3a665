"""check_fit_to_points: the RMS distance and the spread it tests are those of the points of weight > 0."""

import re
import warnings

import numpy as np

from funcnets.surface import fit_surface
from funcnets.surface.fit_check import ERROR_SPREAD, check_fit_to_points


def test_the_error_and_the_spread_are_those_of_the_weighted_points():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-1, 1, (600, 2))
    points = np.c_[xy, 3 * np.sign(np.sin(9 * xy[:, 0]))]  # a square wave 3 high: missed by a 4 x 4 net
    weights = np.ones(600)
    weights[:40] = 0.0
    points[:40, 2] = 1e3  # no-data values kept in the file
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        surf = fit_surface(points, params="xy", size=(4, 4), weights=weights)
        message = check_fit_to_points(surf, points, weights)
    used = points[40:]
    rms = np.sqrt(np.mean(np.sum(surf.residuals[40:] ** 2, axis=1)))
    spread = np.sqrt(np.mean(np.sum((used - used.mean(axis=0)) ** 2, axis=1)))
    assert rms > ERROR_SPREAD * spread  # the naive figures say it misses them
    found = re.search(r"RMS distance to the data, ([0-9.e+-]+), is \d+% of their spread \(([0-9.e+-]+)\)", message)
    assert found, message
    assert found.groups() == (f"{rms:.3g}", f"{spread:.3g}")
    assert "outside the data's bounding box" not in message  # the box of the used points only
