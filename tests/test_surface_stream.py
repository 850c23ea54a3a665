"""Streamed surface fits (funcnets.surface.stream) are the in-memory fit with another source.

In memory, memory-mapped in chunks, and as Dask blocks, one ``fit_surface`` gives
the same control net (to 1e-10) with no smoothing or a fixed weight, weights and
curve constraints; the oracle is the in-memory fit, itself checked against
FITPACK and ``fn.fit`` (tests/test_surface_once.py, tests/test_surface.py).
Collinear points are refused alike, however the rounding of the scatter matrix falls.
"""

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline

import funcnets as fn
from funcnets.errors import DataError
from funcnets.surface.parameterize import COLLINEAR, Moments, plane_axes
from funcnets.surface.stream import fit_surface_streamed

TOL = 1e-10


def _memmap(tmp_path, name, array):
    path = tmp_path / f"{name}.npy"
    np.save(path, array)
    return np.load(path, mmap_mode="r")


@pytest.fixture(scope="module")
def heights():
    """8000 noisy points of a height field z = f(x, y), their (s, t) and positive weights."""
    rng = np.random.default_rng(7)
    xy = rng.random((8000, 2))
    X = np.c_[2 + 3 * xy[:, 0], -1 + 2 * xy[:, 1], np.sin(3 * xy[:, 0]) * xy[:, 1]]
    X[:, 2] += 0.01 * rng.standard_normal(8000)
    return X, xy, rng.uniform(0.5, 2.0, 8000)


def _curves():
    """The data's isoparametric curve s = 0.5, for the surface to interpolate (in the t-knots' spline space)."""
    V = np.r_[0, 0, 0, 0, np.linspace(0, 1, 5)[1:-1], 1, 1, 1, 1]
    t = np.linspace(0, 1, 50)
    return {"s": [(0.5, make_lsq_spline(t, np.c_[np.full(50, 3.5), 2 * t - 1, np.sin(1.5) * t], V, k=3))]}


CASES = {
    "xy": dict(params="xy", size=(9, 8)),
    "xy, weights": dict(params="xy", size=(9, 8), weighted=True),
    "xy, fixed smoothing, weights": dict(params="xy", size=(12, 12), smoothing=1e-3, weighted=True),
    "xy, third-order smoothing": dict(params="xy", size=(12, 12), smoothing=1e-4, roughness="thin-plate-3"),
    "given (s, t), heights": dict(given=True, size=(8, 8)),
    "given (s, t), curves": dict(given=True, size=(7, 7), curves=True),
}


def _fit(kind, X, st, w, tmp_path, options):
    options = dict(options)
    weights = w if options.pop("weighted", False) else None
    given, curves = options.pop("given", False), options.pop("curves", False)
    if curves:
        options["curves"] = _curves()
    points = X[:, 2] if given and not curves else X
    params = (st[:, 0], st[:, 1]) if given else options.pop("params")
    if kind == "memory":
        return fn.surface.fit_surface(points, params=params, weights=weights, **options)
    if kind == "chunked":
        mapped = [_memmap(tmp_path, name, v) for name, v in (("X", points), ("s", st[:, 0]), ("t", st[:, 1]))]
        return fit_surface_streamed(mapped[0], params=tuple(mapped[1:]) if given else params,
                                    weights=None if weights is None else _memmap(tmp_path, "w", weights),
                                    chunk_rows=1500, **options)
    da = pytest.importorskip("dask.array", reason="dask is not installed")
    dask = [da.from_array(np.ascontiguousarray(v), chunks=2000) for v in (points, st[:, 0], st[:, 1])]
    return fit_surface_streamed(dask[0], params=tuple(dask[1:]) if given else params,
                                weights=None if weights is None else da.from_array(weights, chunks=2000),
                                **options)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", ["chunked", "dask"])
def test_in_memory_chunked_and_dask_fits_agree(tmp_path, heights, case, kind):
    X, st, w = heights
    memory = _fit("memory", X, st, w, tmp_path, CASES[case])
    streamed = _fit(kind, X, st, w, tmp_path, CASES[case])
    scale = max(1.0, np.abs(memory.control_points).max())
    assert np.abs(streamed.control_points - memory.control_points).max() <= TOL * scale
    for key, value in memory.metadata.items():
        if key in ("rms_error", "mean_error", "max_error", "edf"):
            assert streamed.metadata[key] == pytest.approx(value, rel=1e-8)
        elif key == "xy_frame":
            np.testing.assert_allclose(np.r_[streamed.metadata[key]["origin"], streamed.metadata[key]["span"]],
                                       np.r_[value["origin"], value["span"]], rtol=1e-12)
        else:
            assert streamed.metadata[key] == value, key


@pytest.fixture
def collinear():
    """4000 points exactly on a line (to rounding) far from the origin: no plane through them."""
    u = np.random.default_rng(1).random(4000)
    return np.array([300.0, -1000.0, 2000.0]) + u[:, None] * np.array([1.0, 2.0, -0.5])


@pytest.mark.parametrize("params", ["plane", None])
def test_collinear_points_are_refused_alike_in_memory_and_streamed(tmp_path, collinear, params):
    with pytest.raises(DataError) as memory:
        fn.surface.fit_surface(collinear, params=params, size=4)
    with pytest.raises(DataError) as streamed:
        fit_surface_streamed(_memmap(tmp_path, "line", collinear), params=params, size=4, chunk_rows=1000)
    assert str(streamed.value) == str(memory.value)
    assert "The 4000 points are collinear (or coincide): no plane to project them on" in str(memory.value)


def test_the_collinear_threshold_is_relative_to_the_cloud():
    """Points spread across their line by more than COLLINEAR of their extent span a plane, at any scale."""
    rng = np.random.default_rng(2)
    u, v = rng.random(2000), rng.standard_normal(2000)
    for scale in (1e-6, 1.0, 1e6):
        line = scale * (u[:, None] * [1.0, 2.0, -0.5])
        thin = line + scale * 10 * COLLINEAR * v[:, None] * [0.0, 0.25, 1.0]  # 10x above the threshold
        _, normal = plane_axes(Moments.of(thin))
        expected = np.cross([1.0, 2.0, -0.5], [0.0, 0.25, 1.0])
        assert abs(normal @ expected) / np.linalg.norm(expected) > 0.99
        with pytest.raises(DataError, match="collinear"):
            plane_axes(Moments.of(line))
        halves = Moments.of(line[:1000]) + Moments.of(line[1000:])  # the streamed sum of chunks
        with pytest.raises(DataError, match="collinear"):
            plane_axes(halves)


@pytest.mark.parametrize("given", [False, True], ids=["points", "heights"])
def test_streamed_errors_are_the_streamed_fits_error_pass(monkeypatch, heights, given):
    """The errors of a streamed surface are ``fn.fit``'s error pass (error_pass, chunk by chunk,
    in threads), one pass for the final surface, equal to the distances computed in memory."""
    from funcnets.learn.solvers import streamed
    from funcnets.surface import learner

    X, st, _ = heights
    passes = []
    monkeypatch.setattr(learner, "error_pass", lambda *a, **k: passes.append(k) or streamed.error_pass(*a, **k))
    points = X[:, 2] if given else X
    surf = fit_surface_streamed(points, params=(st[:, 0], st[:, 1]) if given else "plane", size=(7, 6),
                                smoothing=None if given else 1e-3, iterations=2, chunk_rows=1500)
    assert [k["output"] for k in passes] == ["X"]
    s, t = (st[:, 0], st[:, 1]) if given else _parameters_of(surf, X)
    dist = np.linalg.norm(surf(s, t) - points.reshape(len(points), -1), axis=1)
    naive = np.sqrt(np.mean(dist**2)), np.mean(dist), np.max(dist)
    got = [surf.metadata[k] for k in ("rms_error", "mean_error", "max_error")]
    np.testing.assert_allclose(got, naive, rtol=1e-12, atol=0)


def _parameters_of(surf, X):
    """The parameters a streamed "plane" fit ended with: the in-memory fit's (same plane, same
    foot-point rounds, to rounding), read from its fitted data."""
    memory = fn.surface.fit_surface(X, params="plane", size=(7, 6), smoothing=1e-3, iterations=2)
    assert np.abs(memory.control_points - surf.control_points).max() <= 1e-9
    data = memory._fit_data
    return data.s, data.t


def test_the_streamed_mean_is_the_weighted_mean_by_mean_sums(monkeypatch, heights):
    """The surface's scan sums its (weighted) mean by mean_sums, as fn.fit's streamed scan does:
    the mean a penalized solve takes out is numpy's weighted average, chunk by chunk."""
    from funcnets.learn.tensor._block import mean_sums
    from funcnets.surface import learner, stream

    X, _, w = heights
    calls, means = [], []
    monkeypatch.setattr(stream, "mean_sums", lambda *a: calls.append(len(a[0])) or mean_sums(*a))
    solve = learner.solve_block
    monkeypatch.setattr(learner, "solve_block", lambda job, source, limit, mean, *a: means.append(mean)
                        or solve(job, source, limit, mean, *a))
    fit_surface_streamed(X, params="xy", size=(8, 8), smoothing=1e-3, weights=w, chunk_rows=1500)
    assert calls == [1500] * 5 + [500]
    total, weight = means[0]
    np.testing.assert_allclose(total / weight, np.average(X, axis=0, weights=w), rtol=1e-12)
