"""One fit_surface of a cloud builds its linear form and penalties once and checks its points once.

The foot-point rounds of ``params="plane"`` re-solve the tensor block of one
:class:`~funcnets.surface.learner.SurfaceLearner` on the new parameters
(funcnets.surface.learner); the result is the least-squares surface on the
final parameters, checked against FITPACK (``LSQBivariateSpline``) and against
the public ``fn.fit`` on those parameters.  Streamed points
(funcnets.surface.stream) are the same fit with another source: one learner,
the points checked in one pass (the scan), each round one pass that sums the
normal equations.
"""

import collections

import numpy as np
import pytest
from scipy.interpolate import LSQBivariateSpline

import funcnets as fn
from funcnets.learn import linear_form
from funcnets.learn.smoothing import _penalty as roughness
from funcnets.learn import problem as learn_problem
from funcnets.learn.chunked import ArraySource
from funcnets.surface import learner, problem, stream
from funcnets.surface.api import surface_network


@pytest.fixture
def cloud():
    """3000 points of a gently curved patch, tilted out of every coordinate plane."""
    rng = np.random.default_rng(0)
    xy = rng.random((3000, 2))
    X = np.c_[xy, 0.3 * np.sin(3 * xy[:, 0]) * xy[:, 1] + 0.002 * rng.standard_normal(3000)]
    a = np.radians(20)
    tilt = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    return X @ tilt.T


@pytest.fixture
def counts(monkeypatch):
    """Calls of LinearForm(), thin_plate_penalty (by order), and the checks of the points.

    The points are checked by the surface's ``prepare_data`` and, in every
    call of ``fn.fit``, by its data check (counted alike).
    """
    seen = collections.Counter()

    def counted(key, original):
        def call(*args, **kwargs):
            seen[key(*args, **kwargs) if callable(key) else key] += 1
            return original(*args, **kwargs)
        return call

    init = linear_form.LinearForm.__init__
    monkeypatch.setattr(linear_form.LinearForm, "__init__", counted("LinearForm", init))
    roughness._CACHE.clear()  # count the builds of this fit (the cache keeps penalties across fits)
    learner._shared_learner.cache_clear()  # and the learners that fits of the same knots share
    monkeypatch.setattr(roughness, "_build_thin_plate",
                        counted(lambda bs, bt, order: f"penalty order {order}", roughness._build_thin_plate))
    check = counted("points checked", problem.prepare_data)
    for module in (problem, learner):  # every module that binds the one check
        monkeypatch.setattr(module, "prepare_data", check)
    monkeypatch.setattr(learn_problem, "check_data", counted("points checked", learn_problem.check_data))
    monkeypatch.setattr(stream, "_scan", counted("chunks checked", stream._scan))  # the streamed check
    return seen


class _CountedPasses(ArraySource):
    """The cloud in chunks of 1000 points, counting the passes over it."""

    def __init__(self, X, weights=None):
        super().__init__({"X": X}, weights, chunk_rows=1000)
        self.passes = 0

    def chunks(self):
        self.passes += 1
        return super().chunks()


def test_a_cloud_fit_builds_its_linear_form_once_and_checks_its_points_once(cloud, counts):
    surf = fn.surface.fit_surface(cloud, params="plane", size=(8, 8), iterations=4)
    assert surf.metadata["parameterization"] == "plane+foot-point(4)"
    assert counts == {"LinearForm": 1, "points checked": 1}


def test_a_gcv_cloud_fit_builds_each_penalty_once(cloud, counts):
    surf = fn.surface.fit_surface(cloud, params="plane", size=(8, 8), smoothing="gcv", iterations=4)
    assert set(surf.metadata["roughness_gcv"]) == {"thin-plate", "thin-plate-3"}  # both energies searched
    assert counts == {"LinearForm": 1, "points checked": 1, "penalty order 2": 1, "penalty order 3": 1}


def test_the_rounds_give_fitpacks_least_squares_surface_on_the_final_parameters(cloud):
    surf = fn.surface.fit_surface(cloud, params="plane", size=(8, 7), iterations=4)
    s, t = surf.parameters
    (U, V), (p, q) = surf.knots, surf.degree
    for k in range(3):
        oracle = LSQBivariateSpline(s, t, cloud[:, k], U[p + 1:-p - 1], V[q + 1:-q - 1], kx=p, ky=q,
                                    bbox=[0, 1, 0, 1])
        expected = oracle.get_coeffs().reshape(8, 7)
        np.testing.assert_allclose(surf.control_points[..., k], expected, rtol=0, atol=1e-10)


def test_the_rounds_of_a_gcv_fit_equal_fn_fit_on_the_final_parameters(cloud):
    surf = fn.surface.fit_surface(cloud, params="plane", size=(8, 8), smoothing="gcv", iterations=3)
    s, t = surf.parameters
    family = learner.spline_family(*surf.knots, surf.degree)
    fitted = fn.fit(surface_network(8, 8), {"s": s, "t": t, "P": cloud}, family, penalty="gcv")
    P = np.asarray(fitted.coefficients("P"), dtype=float).reshape(8, 8, 3)
    np.testing.assert_allclose(surf.control_points, P, rtol=0, atol=1e-10)
    assert surf.metadata["smoothing"] == pytest.approx(fitted.diagnostics["penalty"], rel=1e-10)
    assert surf.metadata["roughness"] == fitted.diagnostics["roughness"]


# -- streamed points: the same fit with another source ---------------------------------------------
ROUNDS = 4
#: The passes of a streamed "plane" fit: the scan, the plane's hull, the first parameters stored,
#: then one pass of normal equations per solve (1 + ROUNDS) and one per foot-point round (ROUNDS),
#: and the errors of the final surface.
PLANE_PASSES = 3 + (1 + ROUNDS) + ROUNDS + 1


def test_a_streamed_cloud_fit_builds_its_form_once_and_checks_each_chunk_once(cloud, counts):
    source = _CountedPasses(cloud)
    surf = fn.surface.fit_surface(source, params="plane", size=(8, 8), smoothing=1e-4, iterations=ROUNDS)
    assert surf.metadata["parameterization"] == f"plane+foot-point({ROUNDS})"
    assert counts == {"LinearForm": 1, "chunks checked": 3, "penalty order 2": 1}
    assert source.passes == PLANE_PASSES


def test_a_streamed_gcv_cloud_fit_builds_each_penalty_once(cloud, counts):
    source = _CountedPasses(cloud)
    surf = fn.surface.fit_surface(source, params="plane", size=(8, 8), smoothing="gcv", iterations=ROUNDS)
    assert set(surf.metadata["roughness_gcv"]) == {"thin-plate", "thin-plate-3"}
    assert counts == {"LinearForm": 1, "chunks checked": 3, "penalty order 2": 1, "penalty order 3": 1}
    assert source.passes == PLANE_PASSES


def test_the_streamed_rounds_give_the_in_memory_surface(cloud):
    """Same parameters, same control net: FITPACK's on the in-memory fit's final parameters."""
    memory = fn.surface.fit_surface(cloud, params="plane", size=(8, 7), iterations=ROUNDS)
    streamed = fn.surface.fit_surface(_CountedPasses(cloud), params="plane", size=(8, 7), iterations=ROUNDS)
    np.testing.assert_allclose(streamed.control_points, memory.control_points, rtol=0, atol=1e-10)
    for key in ("rms_error", "mean_error", "max_error"):
        assert streamed.metadata[key] == pytest.approx(memory.metadata[key], rel=1e-8)
    assert streamed.parameters is None and memory.parameters is not None  # streamed: the points not kept


def test_a_streamed_surface_is_solved_by_the_streamed_fits_passes(cloud, monkeypatch):
    """Every solve of a streamed surface fit (the first and each foot-point round) is the streamed
    ``fn.fit``'s :func:`~funcnets.learn.solvers.streamed.solve_block` over the points; the
    control net of the final round equals ``fn.fit`` on an ArraySource at those parameters."""
    from funcnets.learn.solvers import streamed

    solved = []  # the points and their parameters at each solve

    def solve_block(job, source, *args):
        chunks = list(source.chunks())
        solved.append({k: np.concatenate([c[col] for c in chunks]) for k, col in (("s", "s"), ("t", "t"), ("P", "X"))})
        return streamed.solve_block(job, source, *args)

    monkeypatch.setattr(learner, "solve_block", solve_block)
    source = _CountedPasses(cloud)
    surf = fn.surface.fit_surface(source, params="plane", size=(8, 7), smoothing=1e-4, iterations=ROUNDS)
    assert len(solved) == 1 + ROUNDS
    data = solved[-1]
    family = learner.spline_family(*surf.knots, surf.degree)
    fitted = fn.fit(surface_network(8, 7), ArraySource(data, chunk_rows=1000), family, penalty=1e-4)
    P = np.asarray(fitted.coefficients("P"), dtype=float).reshape(8, 7, 3)
    np.testing.assert_allclose(surf.control_points, P, rtol=0, atol=1e-10)


@pytest.mark.parametrize("streamed", [False, True], ids=["in memory", "streamed"])
def test_a_surface_without_data_in_some_knot_spans_is_refused_by_the_one_coverage_check(cloud, counts, streamed):
    """A singular solve names the empty knot spans by fn.fit's coverage check (system.covered),
    without a second check of the points or a second linear form (no fall-back to ``fn.fit``)."""
    rng = np.random.default_rng(1)
    s, t = 0.55 * rng.random(len(cloud)), rng.random(len(cloud))  # no point at s > 0.55
    if streamed:
        halves = lambda v: lambda: iter([v[:1500], v[1500:]])  # noqa: E731
        points, params = halves(cloud), (halves(s), halves(t))
    else:
        points, params = cloud, (s, t)
    with pytest.raises(fn.BasisError, match="has no data in the knot spans") as refused:
        fn.surface.fit_surface(points, params=params, size=(10, 4), iterations=0)
    assert "knot spans [0.5714, 0.7143), [0.7143, 0.8571), [0.8571, 1) of the domain [0, 1]" in str(refused.value)
    assert counts == ({"LinearForm": 1, "chunks checked": 2} if streamed else {"LinearForm": 1, "points checked": 1})
