"""The noise along lines (surface/noise.py: line_noise, grid_noise) against a naive reference: the
divided difference of ORDER + 1 neighbours written out per window, normalized, and the median of its
squares per coordinate; the data are left as they were given."""

import numpy as np
import pytest

from funcnets.surface.noise import CHI2_MEDIAN, ORDER, grid_noise, line_noise


def _reference(u, X):
    """The estimate of one set of lines, window by window (X (n, m, d), u sorted and distinct)."""
    k = ORDER + 1
    e = []
    for r in range(len(u) - k + 1):
        nodes = u[r:r + k]
        w = np.array([1.0 / np.prod([nodes[j] - nodes[i] for i in range(k) if i != j]) for j in range(k)])
        w /= np.linalg.norm(w)
        e.append(np.tensordot(w, X[r:r + k], axes=1))  # (m, d)
    e = np.concatenate(e).reshape(-1, X.shape[-1])
    return float(np.sqrt(np.sum(np.median(e**2, axis=0)) / CHI2_MEDIAN))


@pytest.mark.parametrize("d", [1, 3])
def test_the_noise_of_lines_is_the_written_out_divided_difference(d):
    rng = np.random.default_rng(d)
    u = np.sort(rng.random(40))
    X = np.sin(3 * u)[:, None, None] + 0.1 * rng.standard_normal((40, 7, d))
    kept = X.copy()
    assert line_noise(u, X) == pytest.approx(_reference(u, X), rel=1e-12)
    np.testing.assert_array_equal(X, kept)  # the in-place sums work on their own arrays


def test_repeated_parameters_count_once_and_a_grid_takes_its_smaller_direction():
    rng = np.random.default_rng(5)
    u = np.sort(rng.random(30))
    X = rng.standard_normal((30, 2))
    doubled = np.repeat(u, 2), np.repeat(X, 2, axis=0)
    assert line_noise(*doubled) == pytest.approx(_reference(u, X[:, None, :]), rel=1e-12)
    s, t = np.linspace(0, 1, 20), np.linspace(0, 1, 25)
    Z = np.add.outer(s, t)[..., None] + 0.01 * rng.standard_normal((20, 25, 1))
    kept = Z.copy()
    expected = min(_reference(s, Z), _reference(t, np.swapaxes(Z, 0, 1)))
    assert grid_noise(Z, s, t) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(Z, kept)
