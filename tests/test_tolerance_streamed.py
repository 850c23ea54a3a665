"""Streamed and Dask points to a tolerance (funcnets.surface.tolerance_streamed).

Oracles: the residual energies per cell against every point's residual of the
same coefficients (scipy's design matrices), the coefficients against
``np.linalg.lstsq``, and the rounds against a naive in-memory replay of the
same rule (dense least squares a round, FITPACK's ``PanelKnots`` on every
point's energy, the count rule, the prefix trim).
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

import funcnets as fn
from funcnets.learn.chunked import WEIGHTS
from funcnets.surface.knots import insert_knot
from funcnets.surface.noise import noise_level
from funcnets.surface.problem import prepare_data
from funcnets.surface.stream import point_chunks
from funcnets.surface import knot_removal
from funcnets.surface.tolerance import (COARSE_ABOVE, COARSE_PER_COEFFICIENT, COARSE_POINTS, _how_many,
                                        _scattered_insert, _shortest_prefix)
from funcnets.surface.tolerance_scattered import PanelKnots
from funcnets.surface.tolerance_streamed import PanelSums, RoundPass, StreamedRound, fit_streamed_to_tolerance


def franke(x, y):
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-((9 * x + 1) ** 2) / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-((9 * x - 4) ** 2) - (9 * y - 7) ** 2))


@pytest.fixture(scope="module")
def cloud():
    xy = np.random.default_rng(3).random((6000, 2))
    return np.c_[xy, franke(*xy.T)]


def _design(s, t, knots, degree=(3, 3)):
    Bs = BSpline.design_matrix(s, knots[0], degree[0]).toarray()
    Bt = BSpline.design_matrix(t, knots[1], degree[1]).toarray()
    return np.einsum("ri,rj->rij", Bs, Bt).reshape(len(s), -1)


KNOTS = (np.r_[0, 0, 0, 0, 0.3, 0.55, 0.55, 0.8, 1, 1, 1, 1], np.r_[0, 0, 0, 0, 0.4, 0.7, 1, 1, 1, 1])


@pytest.fixture(params=["numba", "numpy"])
def kernels_mode(request, monkeypatch):
    """Both ways of summing a cell's blocks: the compiled kernel and _CellBlocks (numpy)."""
    if request.param == "numba":
        pytest.importorskip("numba")
    monkeypatch.setenv("FUNCNETS_KERNELS", request.param)
    return request.param


@pytest.mark.parametrize("weighted", [False, True])
def test_cell_energies_are_every_points_residuals_summed(weighted, kernels_mode):
    rng = np.random.default_rng(0)
    s, t = rng.random(5000), rng.random(5000)
    s[:40] = 0.55  # points on a (double) knot belong to the span above it
    t[40:60] = 1.0
    X = np.c_[np.sin(3 * s) * t, np.cos(2 * t) + s] + 0.05 * rng.standard_normal((5000, 2))
    w = rng.uniform(0.5, 2.0, 5000) if weighted else np.ones(5000)
    mean = X.mean(axis=0)
    pass_ = RoundPass(KNOTS, (3, 3), mean)
    chunk = {"X": X, "s": s, "t": t} | ({WEIGHTS: w} if weighted else {})
    parts = [pass_({k: v[lo:lo + 1700] for k, v in chunk.items()}) for lo in range(0, 5000, 1700)]
    sums = sum(parts[1:], parts[0])
    fitted = StreamedRound(sums, KNOTS, (3, 3))
    # the coefficients: weighted least squares (lstsq, the oracle) of the centred values
    A = _design(s, t, KNOTS)
    root = np.sqrt(w)[:, None]
    C = np.linalg.lstsq(A * root, (X - mean) * root, rcond=None)[0]
    np.testing.assert_allclose(fitted.coefficients, C, rtol=1e-8, atol=1e-9)
    # every point's energy into its cell: the interval of s and of t holding it (scipy's convention)
    energy = w * np.sum((X - mean - A @ fitted.coefficients) ** 2, axis=1)
    M, N = len(KNOTS[0]) - 4, len(KNOTS[1]) - 4
    first = [np.clip(np.searchsorted(k, u, "right") - 1, 3, n - 1) - 3 for k, u, n in zip(KNOTS, (s, t), (M, N))]
    cell = first[0] * (N - 3) + first[1]
    n_cells = (M - 3) * (N - 3)
    for k, moment in enumerate((1.0, s, t)):
        naive = np.bincount(cell, energy * moment, n_cells)
        np.testing.assert_allclose(fitted.cells[k], naive, rtol=1e-9, atol=1e-9 * naive.max())
    assert fitted.fp == pytest.approx(energy.sum(), rel=1e-9)
    # the spans PanelKnots sums over every point: the same energies and centres
    panels = PanelKnots((s, t))
    for axis in (0, 1):
        edges, fpint, coord = fitted.spans(axis)
        e2, f2, c2 = panels._spans(axis, KNOTS[axis], energy)
        np.testing.assert_array_equal(edges, e2)
        np.testing.assert_allclose(fpint, f2, rtol=1e-9)
        np.testing.assert_allclose(coord, c2, rtol=1e-9)


def test_either_side_is_the_sorted_parameters_answer():
    rng = np.random.default_rng(1)
    s = np.r_[rng.choice([0.1, 0.2, 0.3, 0.55, 0.56], 50), 0.8, 1.0]
    t = rng.random(len(s))
    sums = RoundPass(KNOTS, (3, 3), np.zeros(1))({"X": np.ones((len(s), 1)), "s": s, "t": t})
    fitted = type("Round", (), {"sums": sums})
    panels = PanelKnots((s, t))
    edges = np.unique(KNOTS[0])
    for j, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        for x in np.linspace(a, b, 23)[1:-1]:
            want = panels._either_side(0, a, x, b, j == len(edges) - 2)
            assert StreamedRound.either_side(fitted, 0, a, x) == want, (a, x, b)


# ------------------------------------------------------------------------- the rule, replayed in memory


def _replay(X, s, t, tolerance, norm="rms", w=None, max_rounds=60, sample=None):
    """The streamed rule in memory, naively: the coarse rounds on every k-th point of ``sample`` (the
    indices of the points the first pass keeps), then dense weighted least squares on every point a round,
    PanelKnots on every point's energy, the count rule, the shortest prefix of the last round's knots where
    the net is too large for removal, and knot removal by refits (each knot taken away in turn)."""
    w = np.ones(len(X)) if w is None else w
    total = w.sum()
    target = tolerance**2 * total if norm == "rms" else tolerance
    panels = PanelKnots((s, t))
    rounds = []

    def fit(U, V, **mark):
        error, energy, fp = _lsq(X, s, t, w, U, V, total, norm)
        rounds.append({"size": [len(U) - 4, len(V) - 4], "error": error} | mark)
        return error, energy, fp

    U = V = np.r_[0, 0, 0, 0, 1, 1, 1, 1.0]
    sample = np.arange(len(X)) if sample is None else sample
    rms = tolerance if norm == "rms" else np.sqrt(tolerance / total)
    U, V, nplus, fpold = _coarse_replay(X[sample], s[sample], t[sample], w[sample], U, V, rms, total, rounds,
                                        max_rounds - 1)
    order, best = [], None
    for _ in range(max_rounds - len(rounds)):
        error, energy, fp = fit(U, V)
        if best is None or error < best[0]:
            best = (error, (U, V))
        if error <= tolerance:
            if len(order) > 1 and not knot_removal.removable((len(U) - 4) * (len(V) - 4)):
                def attempt(m):
                    U2, V2 = last
                    for axis, x in order[:m]:
                        U2, V2 = (insert_knot(U2, x), V2) if axis == 0 else (U2, insert_knot(V2, x))
                    err = fit(U2, V2, trim=True)[0]
                    return err <= tolerance, (err, (U2, V2))
                best = _shortest_prefix(len(order), attempt, best)
            break
        nplus = _how_many(nplus, fp, fpold, target)
        fpold, last = fp, (U, V)
        U, V, order, _ = _scattered_insert(panels, U, V, (3, 3), energy, nplus, (200, 200), True)
    if best[0] <= tolerance and knot_removal.removable((len(best[1][0]) - 4) * (len(best[1][1]) - 4)):
        best = _removal_replay(X, s, t, w, best, target, total, norm, rounds)
    return best, rounds


def _lsq(X, s, t, w, U, V, total, norm="rms"):
    """``(error, energy per point, fp)`` of the weighted least-squares fit (lstsq on scipy's design)."""
    A = _design(s, t, (U, V))
    C = np.linalg.lstsq(A * np.sqrt(w)[:, None], X * np.sqrt(w)[:, None], rcond=None)[0]
    energy = w * np.sum((X - A @ C) ** 2, axis=1)
    fp = energy.sum()
    return (fp if norm == "sse" else np.sqrt(fp / total)), energy, fp


def _coarse_replay(X, s, t, w, U, V, rms, total_all, rounds, max_rounds):
    """The coarse rounds on every k-th point of the sample (at most COARSE_POINTS), naively."""
    step = -(-len(X) // COARSE_POINTS)
    if step < 2:
        return U, V, 0, None
    X, s, t, w = X[::step], s[::step], t[::step], w[::step]
    panels, total, nplus, fpold = PanelKnots((s, t)), w.sum(), 0, None
    for _ in range(max_rounds):
        M, N = len(U) - 4, len(V) - 4
        if M * N * COARSE_PER_COEFFICIENT > len(X):
            break
        error, energy, fp = _lsq(X, s, t, w, U, V, total)
        if error <= COARSE_ABOVE * rms:
            break
        rounds.append({"size": [M, N], "error": error, "points": len(X)})
        nplus, fpold = _how_many(nplus, fp, fpold, rms**2 * total), fp
        U2, V2, order, _ = _scattered_insert(panels, U, V, (3, 3), energy, nplus, (200, 200), True)
        if not order:
            break
        U, V = U2, V2
    return U, V, nplus, None if fpold is None else fpold * total_all / total


def _removal_replay(X, s, t, w, best, target, total, norm, rounds):
    """Knot removal by refits: each step takes away the interior knot that removes the most coefficients
    while the refit's energy stays below (1 - 1e-9) target, the least energy among equals."""
    _, knots = best
    knots, removed, fp = list(knots), 0, None
    while True:
        tries = []
        for axis in (0, 1):
            for x in np.unique(knots[axis][4:-4]):
                fewer = list(knots)
                fewer[axis] = np.delete(knots[axis], np.searchsorted(knots[axis], x))
                energy = _lsq(X, s, t, w, *fewer, total, "sse")[0]
                gone = len(knots[1 - axis]) - 4
                if energy <= (1 - 1e-9) * target:
                    tries.append((-gone, energy, fewer))
        if not tries:
            break
        _, fp, knots = min(tries, key=lambda c: c[:2])
        removed += 1
    if not removed:
        return best
    error = fp if norm == "sse" else np.sqrt(fp / total)
    rounds.append({"size": [len(knots[0]) - 4, len(knots[1]) - 4], "error": error, "removed": removed})
    return error, tuple(knots)


def _same_rounds(got, want):
    """The streamed rounds are the replay's: sizes, marks and errors (and so the knots chosen)."""
    assert [r["size"] for r in got] == [r["size"] for r in want]
    for mark in ("trim", "points", "removed"):
        assert [r.get(mark) for r in got] == [r.get(mark) for r in want], mark
    np.testing.assert_allclose([r["error"] for r in got], [r["error"] for r in want], rtol=1e-7)


def _mapped(tmp_path, name, value):
    path = tmp_path / f"{name}.npy"
    np.save(path, value)
    return np.load(path, mmap_mode="r")


@pytest.mark.parametrize("chunk_rows", [997, 2500, None])
def test_the_rounds_are_the_in_memory_replay_of_the_rule(tmp_path, cloud, chunk_rows, kernels_mode):
    tolerance = 4e-3
    (error, (U, V)), rounds = _replay(cloud, *((cloud[:, :2] - cloud[:, :2].min(0)) / np.ptp(cloud[:, :2], 0)).T,
                                      tolerance)
    surf = fit_streamed_to_tolerance(_mapped(tmp_path, "cloud", cloud), "xy", None, 3, "uniform", None,
                                     tolerance=tolerance, chunk_rows=chunk_rows)
    tol = surf.metadata["tolerance"]
    _same_rounds(tol["rounds"], rounds)
    for got, want in zip(tol["knots"], (U, V)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert tol["met"] and tol["error"] == pytest.approx(error, rel=1e-7)
    assert surf.metadata["rms_error"] <= tolerance  # the learner's final fit meets it too
    assert surf.metadata["rms_error"] == pytest.approx(error, rel=1e-7)  # the removal's price is the refit's
    assert surf.metadata["n_points"] == len(cloud) and surf.metadata["parameterization"] == "xy"
    marks = [next((m for m in ("points", "removed") if r.get(m)), None) for r in tol["rounds"]]
    assert marks[0] == "points" and marks[-1] == "removed" and None in marks  # coarse, on all points, removal
    # on 6000 points the first pass keeps all of them, so the coarse rounds are in memory's too: the same fit
    memory = fn.surface.fit_surface(cloud, params="xy", tolerance=tolerance).metadata["tolerance"]
    _same_rounds(tol["rounds"], memory["rounds"])


def test_heights_with_streamed_params_weights_and_sse(tmp_path):
    rng = np.random.default_rng(5)
    s, t = rng.random(4000), rng.random(4000)
    z = np.tanh(8 * (s - 0.4)) * (1 + t) + 0.002 * rng.standard_normal(4000)
    w = rng.uniform(0.2, 3.0, 4000)
    tolerance = 4000 * (0.01**2)  # an SSE: about an RMS of 0.01
    best, rounds = _replay(z[:, None], s, t, tolerance, "sse", w)
    chunks = [np.array_split(v, 3) for v in (z, s, t, w)]
    surf = fn.surface.fit_surface(lambda: iter(chunks[0]), params=(lambda: iter(chunks[1]), lambda: iter(chunks[2])),
                                  weights=lambda: iter(chunks[3]), tolerance=tolerance, norm="sse")
    tol = surf.metadata["tolerance"]
    _same_rounds(tol["rounds"], rounds)
    assert tol["rounds"][0]["points"] == 2000 and tol["rounds"][-1]["removed"]
    np.testing.assert_allclose(tol["knots"][0], best[1][0], atol=1e-9)
    np.testing.assert_allclose(tol["knots"][1], best[1][1], atol=1e-9)
    assert tol["met"] and tol["error"] <= tolerance
    assert surf.control_points.shape[2] == 1


def test_the_passes_and_the_first_pass_as_the_first_round(cloud):
    # 1500 points: no coarse rounds (fewer than 2 COARSE_POINTS), so the first pass is the first round;
    # 6000 points: coarse rounds, the first pass only their sample. Removal reads no pass.
    for n, coarse in ((1500, False), (6000, True)):
        reads = [0]

        def chunks():
            reads[0] += 1
            return iter(np.array_split(cloud[:n], 4))

        st = ((cloud[:n, :2] - cloud[:n, :2].min(0)) / np.ptp(cloud[:n, :2], 0)).T
        _, rounds = _replay(cloud[:n], *st, 4e-3)
        surf = fn.surface.fit_surface(chunks, params="xy", tolerance=4e-3)
        got = surf.metadata["tolerance"]["rounds"]
        _same_rounds(got, rounds)
        assert any(r.get("points") for r in got) == coarse and got[-1].get("removed")
        on_all = sum(1 for r in got if not r.get("points") and not r.get("removed"))
        assert reads[0] == 1 + coarse + on_all + 2  # the scan, the sample, the rounds, the final fit


def test_the_trim_where_removal_does_not_apply(tmp_path, cloud, monkeypatch):
    monkeypatch.setattr(knot_removal, "REMOVAL_LIMIT", 60)  # (nets above 60 coefficients: no removal)
    st = ((cloud[:, :2] - cloud[:, :2].min(0)) / np.ptp(cloud[:, :2], 0)).T
    (error, (U, V)), rounds = _replay(cloud, *st, 4e-3)
    surf = fit_streamed_to_tolerance(_mapped(tmp_path, "cloud", cloud), "xy", None, 3, "uniform", None,
                                     tolerance=4e-3, chunk_rows=2500)
    tol = surf.metadata["tolerance"]
    _same_rounds(tol["rounds"], rounds)
    assert any(r.get("trim") for r in tol["rounds"]) and not any(r.get("removed") for r in tol["rounds"])
    for got, want in zip(tol["knots"], (U, V)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_the_coarse_rounds_run_on_every_kth_point_of_each_chunk(tmp_path):
    # 45000 points: the first pass keeps every 3rd point of each chunk of 7000 (the chunks' lengths are not
    # multiples of 3); the coarse rounds take every 8th of those 15000, as the replay does on the same ones
    xy = np.random.default_rng(11).random((45000, 2))
    cloud = np.c_[xy, franke(*xy.T)]
    sample = np.concatenate([np.arange(lo, min(lo + 7000, 45000))[::3] for lo in range(0, 45000, 7000)])
    st = ((cloud[:, :2] - cloud[:, :2].min(0)) / np.ptp(cloud[:, :2], 0)).T
    (error, (U, V)), rounds = _replay(cloud, *st, 4e-3, sample=sample)
    surf = fit_streamed_to_tolerance(_mapped(tmp_path, "cloud", cloud), "xy", None, 3, "uniform", None,
                                     tolerance=4e-3, chunk_rows=7000)
    tol = surf.metadata["tolerance"]
    _same_rounds(tol["rounds"], rounds)
    assert tol["rounds"][0]["points"] == len(sample[::8])
    for got, want in zip(tol["knots"], (U, V)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert surf.metadata["rms_error"] == pytest.approx(error, rel=1e-7) and error <= 4e-3


def test_dask_points_give_the_chunked_fit(tmp_path, cloud):
    dask = pytest.importorskip("dask")
    da = pytest.importorskip("dask.array")
    local = fit_streamed_to_tolerance(_mapped(tmp_path, "cloud", cloud), "xy", None, 3, "uniform", None,
                                      tolerance=4e-3, chunk_rows=1500)
    with dask.config.set(scheduler="synchronous"):
        blocks = fn.surface.fit_surface(da.from_array(cloud, chunks=(1500, 3)), params="xy", tolerance=4e-3)
    a, b = local.metadata["tolerance"], blocks.metadata["tolerance"]
    _same_rounds(b["rounds"], a["rounds"])
    for x, y in zip(a["knots"], b["knots"]):
        np.testing.assert_allclose(x, y, atol=1e-9)
    np.testing.assert_allclose(blocks.control_points, local.control_points, atol=1e-8)


def test_the_noise_is_estimated_on_every_kth_point_and_refused_below(tmp_path):
    rng = np.random.default_rng(7)
    xy = rng.random((45000, 2))
    cloud = np.c_[xy, np.sin(3 * xy[:, 0]) + 0.01 * rng.standard_normal(45000)]
    memory = noise_level(prepare_data(cloud, "xy"))
    points = _mapped(tmp_path, "noisy", cloud)
    with pytest.raises(fn.ToleranceError, match="lies below the noise the data show") as err:
        fit_streamed_to_tolerance(points, "xy", None, 3, "uniform", None, tolerance=1e-3, chunk_rows=9000)
    assert f"at least {0.5 * memory:.3g}" in str(err.value)  # chunks of 3 k: in memory's sample exactly
    surf = fit_streamed_to_tolerance(points, "xy", None, 3, "uniform", None, tolerance=0.0102, chunk_rows=7000)
    assert surf.metadata["tolerance"]["noise"] == pytest.approx(memory, rel=0.1)
    assert surf.metadata["tolerance"]["met"]


def test_limits_warn_with_the_best_fit(tmp_path, cloud):
    points = _mapped(tmp_path, "cloud", cloud)
    with pytest.warns(fn.ToleranceWarning, match="its limit of 3 rounds"):
        surf = fn.surface.fit_surface(points, params="xy", tolerance=1e-3, max_rounds=3)
    assert len(surf.metadata["tolerance"]["rounds"]) == 3 and not surf.metadata["tolerance"]["met"]
    with pytest.warns(fn.ToleranceWarning, match=r"the size limit 6 x 6 \(size=\)"):
        surf = fn.surface.fit_surface(points, params="xy", tolerance=1e-3, size=6)
    assert max(surf.size) <= 6
    assert "round  size" in surf.summary()


def test_a_memory_mapped_grid_is_fitted_in_memory(tmp_path):
    s = t = np.linspace(0, 1, 30)
    S, T = np.meshgrid(s, t, indexing="ij")
    grid = np.tanh(10 * (S - 0.5))[..., None] + T[..., None]
    streamed = fn.surface.fit_surface(_mapped(tmp_path, "grid", grid), params=(s, t), tolerance=1e-3)
    memory = fn.surface.fit_surface(grid, params=(s, t), tolerance=1e-3)
    assert streamed.metadata["tolerance"]["knots"] == memory.metadata["tolerance"]["knots"]


def test_the_cli_fits_a_npy_file_to_a_tolerance(tmp_path, monkeypatch, capsys, cloud):
    from funcnets.cli import main

    np.save(tmp_path / "points.npy", cloud)
    monkeypatch.chdir(tmp_path)
    assert main(["fit-surface", "points.npy", "--tolerance", "4e-3", "--params", "xy", "-o", "s.json"]) == 0
    out = capsys.readouterr().out
    assert "tolerance 0.004 (rms): met" in out
    surf = fn.surface.BSplineSurface.from_json(tmp_path / "s.json")
    assert surf.metadata["rms_error"] <= 4e-3 and surf.metadata["tolerance"]["met"]


def test_point_chunks_of_several_files(tmp_path, cloud):
    parts = [_mapped(tmp_path, f"part{k}", p) for k, p in enumerate(np.array_split(cloud, 3))]
    surf = fn.surface.fit_surface(point_chunks(parts, chunk_rows=1000), params="xy", tolerance=4e-3)
    whole = fit_streamed_to_tolerance(_mapped(tmp_path, "cloud", cloud), "xy", None, 3, "uniform", None,
                                      tolerance=4e-3)
    for a, b in zip(surf.metadata["tolerance"]["knots"], whole.metadata["tolerance"]["knots"]):
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_panel_sums_add_over_chunks():
    rng = np.random.default_rng(2)
    s, t, X = rng.random(300), rng.random(300), rng.random((300, 1))
    pass_ = RoundPass(KNOTS, (3, 3), np.zeros(1))
    whole = pass_({"X": X, "s": s, "t": t})
    halves = pass_({"X": X[:120], "s": s[:120], "t": t[:120]}) + pass_({"X": X[120:], "s": s[120:], "t": t[120:]})
    assert isinstance(halves, PanelSums) and halves.n_data == 300
    np.testing.assert_allclose(halves.gram, whole.gram, atol=1e-12)
    np.testing.assert_allclose(halves.zz, whole.zz, atol=1e-12)
    for a, b in zip(halves.low + halves.high, whole.low + whole.high):
        np.testing.assert_array_equal(a, b)
