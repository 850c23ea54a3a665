"""params="som": a Kohonen map parameterizes clouds that fold over every plane."""

import numpy as np
import pytest

import funcnets as fn
from funcnets.surface.parameterize import foot_points
from funcnets.surface.som import lattice_shape, som_parameters, train_map
from funcnets.surface.parameterize import Moments


def _three_quarter_cylinder(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    theta, y = rng.uniform(-0.25 * np.pi, 1.25 * np.pi, n), rng.uniform(0, 2, n)
    return np.c_[np.cos(theta), y, np.sin(theta)], theta, y


def _foot_rms(surf, X):
    s, t = foot_points(surf, X, *surf.parameters, iterations=20)
    return float(np.sqrt(np.mean(np.sum((surf(s, t) - X) ** 2, axis=1))))


def test_the_map_orders_the_points_along_the_fold():
    X, theta, y = _three_quarter_cylinder()
    s, t = som_parameters(X)
    assert s.min() >= 0 and t.max() <= 1
    corr = np.corrcoef(np.c_[s, t, theta, y].T)[:2, 2:]
    # one parameter follows the angle, the other the axis, each monotonically (up to orientation)
    assert max(abs(corr[0, 0]), abs(corr[1, 0])) > 0.98
    assert max(abs(corr[0, 1]), abs(corr[1, 1])) > 0.98


def test_som_fits_a_folded_cloud_better_than_the_plane():
    X, _, _ = _three_quarter_cylinder()
    with pytest.warns(fn.errors.SurfaceFitWarning):  # the projection folds: the plane fit strays
        plane = fn.surface.fit_surface(X, params="plane", size=8)
    som = fn.surface.fit_surface(X, params="som", size=8)
    assert som.metadata["parameterization"] == "som+foot-point(4)"
    assert _foot_rms(som, X) < 0.2 * _foot_rms(plane, X)
    assert _foot_rms(som, X) < 0.02


def test_lattice_shape_follows_the_cloud_and_training_is_deterministic():
    rng = np.random.default_rng(1)
    X = np.c_[4 * rng.random(800), rng.random(800), 0.01 * rng.random(800)]
    K = lattice_shape(Moments.of(X))
    assert K[0] > 2.5 * K[1]
    np.testing.assert_array_equal(train_map(X, K, epochs=5), train_map(X, K, epochs=5))
