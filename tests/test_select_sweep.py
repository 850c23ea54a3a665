"""The size sweep of select_surface: every cell equals an engine fit at that size.

Oracle: the selection as it was computed before the sweep, one ``fit_surface``
per cell and one zero-weight ``fit_surface`` per cross-validation fold.
"""

import numpy as np
import pytest

from funcnets.errors import FuncNetError
from funcnets.surface import fit_surface, select_surface
from funcnets.surface.sweep import SizeSweep


def reference_tables(points, params, sizes, degrees=3, knots="uniform", weights=None, test=None,
                     cv=None, seed=0):
    """The tables and failures of select_surface, cell by cell through fit_surface."""
    X = np.asarray(points, dtype=float)
    X = X[:, None] if X.ndim == 1 else X
    grid = X.ndim == 3
    s, t = (np.asarray(p, dtype=float) for p in params)
    sizes_s, sizes_t = sizes if isinstance(sizes, tuple) else (sizes, sizes)
    degrees = tuple(np.atleast_1d(degrees))
    if grid:  # cross-validation splits the grid's points one by one
        S, T = np.meshgrid(s, t, indexing="ij")
        flat = (X.reshape(-1, X.shape[-1]), S.ravel(), T.ravel(), None if weights is None else weights.ravel())
    else:
        flat = (X, s, t, weights)
    n = flat[0].shape[0]
    folds = np.random.default_rng(seed).permutation(n) % cv if cv else None
    shape = (len(degrees), len(sizes_s), len(sizes_t))
    tables = {name: np.full(shape, np.nan) for name in ("train_mean", "train_rms", "test_mean", "test_rms", "cv_rms")}
    failures = {}
    for k, p in enumerate(degrees):
        for i, M in enumerate(sizes_s):
            for j, N in enumerate(sizes_t):
                try:
                    surf = fit_surface(X, params=(s, t), size=(M, N), degree=p, knots=knots, weights=weights)
                    tables["train_mean"][k, i, j] = surf.metadata["mean_error"]
                    tables["train_rms"][k, i, j] = surf.metadata["rms_error"]
                    if test is not None:
                        e = np.linalg.norm(surf(*test[1]) - test[0], axis=-1)
                        tables["test_mean"][k, i, j], tables["test_rms"][k, i, j] = np.mean(e), np.sqrt(np.mean(e**2))
                    if cv:
                        values, fs, ft, w = flat
                        w0 = np.ones(n) if w is None else w
                        sq = 0.0
                        for f in range(cv):
                            held = folds == f
                            part = fit_surface(values, params=(fs, ft), size=(M, N), degree=p, knots=knots,
                                               weights=np.where(held, 0.0, w0))
                            sq += np.sum(np.linalg.norm(part(fs[held], ft[held]) - values[held], axis=1) ** 2)
                        tables["cv_rms"][k, i, j] = np.sqrt(sq / n)
                except FuncNetError as err:
                    failures[(M, N, p)] = str(err)
    return tables, failures


def assert_same_selection(points, params, **options):
    sel = select_surface(points, params=params, **options)
    tables, failures = reference_tables(points, params, **options)
    for name, table in sel.tables.items():
        ref = tables[name]
        assert np.array_equal(np.isnan(table), np.isnan(ref)), name
        ok = np.isfinite(ref)
        np.testing.assert_allclose(table[ok], ref[ok], rtol=1e-9, atol=0, err_msg=name)
    assert sel.failures == failures
    return sel


@pytest.fixture
def scattered():
    rng = np.random.default_rng(0)
    s, t = rng.random(500), rng.random(500)
    return np.sin(3 * s) * np.cos(2 * t) + 0.01 * rng.standard_normal(500), (s, t)


def test_scattered_cross_validation_equals_fold_by_fold_fits(scattered):
    z, params = scattered
    sel = assert_same_selection(z, params, sizes=range(3, 8), cv=4, seed=2)
    assert (3, 3, 3) in sel.failures  # fewer control points than the degree needs: the engine's message


def test_degrees_averaging_knots_weights_and_test_points(scattered):
    z, (s, t) = scattered
    w = np.random.default_rng(1).random(500) + 0.1
    assert_same_selection(z, (s, t), sizes=(range(4, 7), range(3, 6)), degrees=(2, 3), knots="averaging",
                          weights=w, test=(z[:80, None], (s[:80], t[:80])), cv=3)


def test_sizes_the_data_cannot_determine_fail_as_in_the_engine(scattered):
    z, (s, t) = scattered
    keep = (s < 0.3) | (s > 0.75)  # a gap: ill-conditioned fits, refined or left to the engine
    sel = assert_same_selection(z[keep][:150], (s[keep][:150], t[keep][:150]), sizes=range(5, 14), cv=3)
    assert sel.failures  # 150 points cannot determine 13 x 13 control points


def test_grids_are_swept_separably_with_and_without_weights():
    rng = np.random.default_rng(2)
    s, t = np.linspace(0, 1, 21), np.linspace(0, 1, 17)
    S, T = np.meshgrid(s, t, indexing="ij")
    grid = np.stack([S, T, np.sin(3 * S) * T + 0.01 * rng.standard_normal(S.shape)], axis=-1)
    sel = assert_same_selection(grid, (s, t), sizes=range(4, 19))
    assert any(size[1] > 17 for size in sel.failures)  # more control points than grid lines
    assert_same_selection(grid[..., 2:], (s, t), sizes=range(4, 8), cv=3)
    assert_same_selection(grid[..., 2:], (s, t), sizes=range(4, 8), weights=rng.random(S.shape) + 0.5)


def test_a_grid_cell_is_the_engine_fit():
    s, t = np.linspace(0, 1, 30), np.linspace(0, 1, 25)
    S, T = np.meshgrid(s, t, indexing="ij")
    grid = (np.exp(S) * np.cos(2 * T))[..., None]
    from funcnets.surface.api import prepare_data

    sweep = SizeSweep(prepare_data(grid, params=(s, t)), "uniform")
    for M, N in ((6, 9), (9, 6), (12, 12)):
        cell, engine = sweep.fit(M, N, 3), fit_surface(grid, params=(s, t), size=(M, N))
        assert not cell.engine
        np.testing.assert_allclose(cell.surface.control_points, engine.control_points, rtol=0, atol=1e-12)
        assert cell.rms == pytest.approx(engine.metadata["rms_error"], rel=1e-12)


def test_a_sweep_that_keeps_few_design_matrices_gives_the_same_tables(monkeypatch, scattered):
    import funcnets.surface.sweep as sweep_module

    z, (s, t) = scattered
    monkeypatch.setattr(sweep_module, "_KEEP_BYTES", 0)  # large data: sides are remade, not kept
    assert_same_selection(z[:300], (s[:300], t[:300]), sizes=range(4, 7), cv=3)
    from funcnets.surface.api import SurfaceData

    sweep = SizeSweep(SurfaceData("scattered", z[:, None], s, t), "uniform")
    for M in range(4, 9):
        sweep.fit(M, M, 3)
    assert len(sweep._sides) == 2


def test_the_refinement_pass_is_the_dense_gradient_at_the_points_of_a_part():
    """A^T W (z - A c) of the sweep's refinement against the dense row-wise Kronecker design, and
    against the streamed fit's refinement pass (ChunkJob.gradient) on the part as one chunk, at
    coefficients that are no solution."""
    from funcnets.learn.solvers.streamed import ChunkJob
    from funcnets.learn.sources.protocol import WEIGHTS
    from funcnets.surface.api import SurfaceData
    from funcnets.surface.learner import shared_learner

    rng = np.random.default_rng(7)
    s, t, w = rng.random(300), rng.random(300), rng.random(300) + 0.2
    values = np.c_[np.sin(3 * s) * t, np.cos(2 * t) + s]
    folds = np.random.default_rng(0).permutation(300) % 3
    sweep = SizeSweep(SurfaceData("scattered", values, s, t, w), "uniform", folds)
    M, N = 6, 5
    side_s, side_t = sweep.side("s", M, 3), sweep.side("t", N, 3)
    learner = shared_learner(side_s.knots, side_t.knots, (3, 3), "scattered")
    for part, rows in (("all", np.arange(300)), (("train", 1), np.flatnonzero(folds != 1))):
        c = rng.standard_normal((M * N, 2))
        Bs, Bt = side_s.B.toarray()[rows], side_t.B.toarray()[rows]
        A = np.einsum("ri,rj->rij", Bs, Bt).reshape(len(rows), M * N)
        expected = A.T @ (w[rows, None] * (values[rows] - A @ c))
        gradient = sweep._gradient(side_s, side_t, part, c)
        np.testing.assert_allclose(gradient, expected, rtol=1e-10, atol=1e-12)
        chunk = {"s": s[rows], "t": t[rows], "X": values[rows], WEIGHTS: w[rows]}
        streamed = ChunkJob(learner.form, None, output="X").gradient(learner.block.columns(learner.form, c), chunk)
        np.testing.assert_allclose(gradient, streamed, rtol=1e-10, atol=1e-12)


def test_a_grid_cells_errors_are_the_distances_at_its_points():
    """The grid cells' training errors (the residual of the separable solve summed in place) against
    the distances of the cell's surface from every point, for one and three coordinates."""
    from funcnets.surface.api import prepare_data

    rng = np.random.default_rng(8)
    s, t = np.linspace(0, 1, 23), np.linspace(0, 1, 19)
    S, T = np.meshgrid(s, t, indexing="ij")
    for grid in ((np.sin(3 * S) * T)[..., None], np.stack([S, T, np.exp(S) * T], axis=-1)):
        grid = grid + 0.01 * rng.standard_normal(grid.shape)
        sweep = SizeSweep(prepare_data(grid, params=(s, t)), "uniform")
        for M, N in ((4, 7), (9, 5)):
            cell = sweep.fit(M, N, 3)
            distance = np.linalg.norm(cell.surface(s, t, grid=True) - grid, axis=-1)
            assert cell.mean == pytest.approx(np.mean(distance), rel=1e-10)
            assert cell.rms == pytest.approx(np.sqrt(np.mean(distance**2)), rel=1e-10)


def test_grid_cross_validation_equals_refits_on_the_training_points():
    """cv_rms of a grid (its points split one by one) against fit_surface on each training fold's
    own points, scattered, and the distances at the held-out points."""
    from funcnets.learn import kfold_labels

    rng = np.random.default_rng(9)
    s, t = np.linspace(0, 1, 15), np.linspace(0, 1, 13)
    S, T = np.meshgrid(s, t, indexing="ij")
    grid = np.stack([S, T, np.sin(3 * S) * T + 0.01 * rng.standard_normal(S.shape)], axis=-1)
    sel = select_surface(grid, params=(s, t), sizes=(4, 6), cv=4, seed=3, progress=False)
    points, fs, ft = grid.reshape(-1, 3), S.ravel(), T.ravel()
    folds = kfold_labels(len(points), 4, 3)
    for i, M in enumerate((4, 6)):
        for j, N in enumerate((4, 6)):
            squares = 0.0
            for f in range(4):
                train, held = folds != f, folds == f
                surf = fit_surface(points[train], params=(fs[train], ft[train]), size=(M, N))
                squares += np.sum((surf(fs[held], ft[held]) - points[held]) ** 2)
            assert sel.tables["cv_rms"][0, i, j] == pytest.approx(np.sqrt(squares / len(points)), rel=1e-9)


def test_a_grid_as_scattered_points_is_row_major_with_its_weights():
    """The one flattening of a grid (:meth:`SurfaceData.scattered`, used by the sweep and the
    rational fit) against a naive loop: point ``i * n_t + j`` is ``X[i, j]`` at ``(s[i], t[j])``
    with weight ``w[i, j]``; scattered data are returned as they are."""
    from funcnets.surface.problem import prepare_data

    rng = np.random.default_rng(4)
    s, t = np.sort(rng.random(5)), np.sort(rng.random(3))
    X, w = rng.random((5, 3, 3)), rng.random((5, 3)) + 0.5
    flat = prepare_data(X, (s, t), w).scattered()
    loop = [(i, j) for i in range(5) for j in range(3)]
    assert flat.layout == "scattered"
    np.testing.assert_array_equal(flat.values, [X[i, j] for i, j in loop])
    np.testing.assert_array_equal(np.c_[flat.s, flat.t], [(s[i], t[j]) for i, j in loop])
    np.testing.assert_array_equal(flat.weights, [w[i, j] for i, j in loop])
    assert flat.scattered() is flat and prepare_data(X, (s, t)).scattered().weights is None
