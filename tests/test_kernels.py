"""The compiled B-spline kernels (funcnets[fast]) against the numpy path and independent oracles.

Oracles: scipy's ``NdBSpline`` and ``BSpline.design_matrix`` (dense), the
row-wise Kronecker product of the dense design matrices and ``numpy.linalg.lstsq``.
``FUNCNETS_KERNELS`` switches the paths: ``numba`` forces the kernels at any
size, ``numpy`` turns them off.
"""

import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.interpolate import BSpline, NdBSpline

from funcnets.bases import bspline_kernels as bk
from funcnets.bases.bspline_kernels import SplineRows, basis_rows
from funcnets.errors import DataError, ParameterError, SingularSystemError
from funcnets.learn.tensor_normal import solve_scattered, tensor_normal_equations
from funcnets.learn.tensor_result import ErrorStats
from funcnets.surface import BSplineSurface, fit_surface

numba = pytest.importorskip("numba", reason="the compiled kernels need numba (funcnets[fast])")

# (knots, degree): uniform, repeated interior knots (up to degree + 1: a discontinuity), linear
KNOTS = {
    "cubic": (np.r_[0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1], 3),
    "cubic-repeated": (np.r_[0, 0, 0, 0, 0.3, 0.3, 0.6, 0.6, 0.6, 0.6, 0.8, 1, 1, 1, 1], 3),
    "quadratic-repeated": (np.r_[0, 0, 0, 0.2, 0.5, 0.5, 0.9, 1, 1, 1], 2),
    "linear": (np.r_[0, 0, 0.1, 0.4, 0.4, 0.7, 1, 1], 1),
    "constant": (np.r_[0, 0.5, 1], 0),
    "cubic-one-cell": (np.r_[0, 0, 0, 0, 1, 1, 1, 1], 3),  # no interior knot: every row in one cell
}


@pytest.fixture
def use(monkeypatch):
    """``use("numba")`` / ``use("numpy")``: the path of the calls that follow."""
    return lambda mode: monkeypatch.setenv(bk.ENV_VAR, mode)


def points(knots, n, rng):
    """Random points plus the domain's ends and every knot (spans' edges)."""
    return np.r_[0.0, 1.0, np.unique(knots), rng.random(n)]


def dense_rows(first, values, n_basis):
    out = np.zeros((len(first), n_basis))
    for r, (f, v) in enumerate(zip(first, values)):
        out[r, f:f + len(v)] = v
    return out


@pytest.mark.parametrize("name", KNOTS)
def test_basis_rows_equal_design_matrix(use, name):
    knots, p = KNOTS[name]
    x = points(knots, 200, np.random.default_rng(0))
    oracle = BSpline.design_matrix(x, knots, p).toarray()
    use("numba")
    first, values = basis_rows(x, knots, p)
    np.testing.assert_allclose(dense_rows(first, values, oracle.shape[1]), oracle, rtol=0, atol=1e-13)
    use("numpy")
    f2, v2 = basis_rows(x, knots, p)
    np.testing.assert_array_equal(f2, first)
    np.testing.assert_allclose(v2, values, rtol=0, atol=1e-13)


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_basis_rows_where_bins_hold_several_knots(use, degree):
    """Knots bunched into one bin of the span guide (its guesses fail there and the chunk searches),
    uniform ones elsewhere; several chunks of points, knots, points just below them and the ends."""
    inner = np.r_[0.1, 0.2, 0.5, 0.5001, 0.5002, 0.5003, 0.5003, 0.7, 0.9]
    knots = np.r_[np.zeros(degree + 1), inner, np.ones(degree + 1)]
    rng = np.random.default_rng(12)
    x = np.r_[points(knots, 3000, rng), np.nextafter(inner, 0), 0.5 + 0.0004 * rng.random(500)]
    use("numba")
    first, values = basis_rows(x, knots, degree)
    oracle = BSpline.design_matrix(x, knots, degree).toarray()
    np.testing.assert_allclose(dense_rows(first, values, oracle.shape[1]), oracle, rtol=0, atol=1e-13)


@pytest.mark.parametrize("weighted", [False, True])
def test_bicubic_kernels_sum_as_the_general_ones(weighted):
    """The unrolled bicubic accumulation and residuals give the general loops' sums.

    They add in the same order, so here they agree bit for bit; the test allows a few units in the
    last place, so that a compiler or CPU that contracts a product and a sum into one FMA in one loop
    and not the other still passes (a wrong term would be off by far more)."""
    from funcnets.bases import _bspline_numba as kernels

    U, p = KNOTS["cubic-repeated"]
    s, t, Z, w = scattered(np.random.default_rng(13), 900, U, p, U, p, 3, weighted)
    rows = (*basis_rows(s, U, p), *basis_rows(t, U, p))
    n_t = len(U) - 2 * p - 1
    width, cells = kernels.moments_width(4, 4), n_t * n_t
    w = np.zeros(0) if w is None else w
    sums = []
    for accumulate in (kernels._accumulate_bicubic, kernels._accumulate_general):
        mom, rhs, bb = np.zeros((cells, width)), np.zeros((cells, 16, 3)), np.zeros(3)
        accumulate(*rows, n_t, Z, w, 0, mom, rhs, bb)
        sums.append((mom, rhs, bb))
    C = np.random.default_rng(14).standard_normal((len(U) - p - 1, len(U) - p - 1, 3))
    for residuals in (kernels._residual_bicubic, kernels._residual_general):
        rss, R, corr = np.zeros(3), np.zeros_like(Z), np.zeros((cells, 16, 3))
        residuals(*rows, n_t, Z, np.sqrt(w), 0, C, rss, R, corr)
        sums.append((rss, R, corr))
    for fast, general in (sums[:2], sums[2:]):
        for a, b in zip(fast, general):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * max(float(np.max(np.abs(b))), 1.0))
    assert np.any(sums[0][0]) and np.any(sums[2][2])


@pytest.mark.parametrize("pair", [("cubic", "cubic"), ("cubic-repeated", "quadratic-repeated"),
                                  ("linear", "cubic"), ("quadratic-repeated", "linear"),
                                  ("constant", "cubic-repeated")])
@pytest.mark.parametrize("d", [1, 3])
def test_surface_evaluation_equals_ndbspline(use, pair, d):
    (U, p), (V, q) = KNOTS[pair[0]], KNOTS[pair[1]]
    rng = np.random.default_rng(1)
    P = rng.standard_normal((len(U) - p - 1, len(V) - q - 1, d))
    surf = BSplineSurface(P, (U, V), (p, q))
    s = points(U, 300, rng)
    t = np.r_[points(V, 300, rng), np.ones(len(s))][: len(s)]
    t[::7] = 1.0  # t = 1 with every kind of s
    oracle = NdBSpline((U, V), P, (p, q), extrapolate=False)(np.c_[s, t])
    use("numba")
    fast = surf(s, t)
    use("numpy")
    slow = surf(s, t)
    np.testing.assert_allclose(fast, oracle, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)


def test_surface_derivatives_and_normals_with_kernels(use):
    U, p = np.r_[0, 0, 0, 0, 0.3, 0.3, 0.6, 0.6, 0.6, 0.8, 1, 1, 1, 1], 3  # multiplicities <= degree
    rng = np.random.default_rng(2)
    P = rng.standard_normal((len(U) - p - 1, len(U) - p - 1, 3))
    surf = BSplineSurface(P, (U, U), p)
    s, t = rng.random(500), np.r_[1.0, rng.random(499)]
    use("numba")
    fast = surf.derivative(1, 1)(s, t), surf.normals(s, t)
    use("numpy")
    slow = surf.derivative(1, 1)(s, t), surf.normals(s, t)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)


def test_evaluation_outside_the_domain_is_refused_as_before(use):
    U, p = KNOTS["cubic"]
    surf = BSplineSurface(np.zeros((7, 7)), (U, U), p)
    use("numba")
    with pytest.raises(DataError, match=r"outside \[0, 1\]"):
        surf(np.array([0.5, 1.0 + 1e-9]), 0.5)
    with pytest.raises(DataError, match=r"outside \[0, 1\]"):
        surf(np.array([np.nan]), 0.5)


# -- normal equations and the residual pass -----------------------------------------------
def scattered(rng, n, U, p, V, q, d, weighted):
    s, t = points(U, n, rng), np.r_[1.0, rng.random(len(points(U, n, rng)) - 1)]
    Z = np.stack([np.sin(3 * s) * t, np.cos(2 * t) + s, s * t], axis=1)[:, :d]
    Z = Z + 0.01 * rng.standard_normal(Z.shape)
    w = rng.random(len(s)) + 0.1 if weighted else None
    return s, t, Z, w


def kron_rows(s, t, U, p, V, q):
    Bs = BSpline.design_matrix(s, U, p).toarray()
    Bt = BSpline.design_matrix(t, V, q).toarray()
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(s), -1)


CASES = [("cubic", "cubic", 1, False), ("cubic-repeated", "quadratic-repeated", 3, True),
         ("linear", "cubic", 1, True), ("quadratic-repeated", "linear", 3, False),
         ("cubic", "cubic-repeated", 3, True), ("cubic-one-cell", "cubic-one-cell", 2, True)]


def split_points(monkeypatch, parts):
    """Make the kernels split the points over ``parts`` threads (1: one serial call)."""
    from funcnets.learn.tensor import _normal

    monkeypatch.setattr(_normal, "PARALLEL_ROWS", 1 if parts > 1 else 10**12)
    monkeypatch.setattr(_normal, "cores", lambda: parts)


@pytest.mark.parametrize("names_s, names_t, d, weighted", CASES)
@pytest.mark.parametrize("source", ["points", "matrices"])
@pytest.mark.parametrize("parts", [1, 3])
def test_normal_equations_equal_dense_oracle(use, monkeypatch, names_s, names_t, d, weighted, source, parts):
    (U, p), (V, q) = KNOTS[names_s], KNOTS[names_t]
    s, t, Z, w = scattered(np.random.default_rng(3), 800, U, p, V, q, d, weighted)
    A = kron_rows(s, t, U, p, V, q)
    W = np.ones(len(s)) if w is None else w
    use("numba")
    split_points(monkeypatch, parts)
    if source == "points":
        normal = tensor_normal_equations(SplineRows(s, U, p), SplineRows(t, V, q), Z, w)
    else:
        normal = tensor_normal_equations(BSpline.design_matrix(s, U, p), BSpline.design_matrix(t, V, q), Z, w)
    scale = np.max(np.abs(A.T @ (W[:, None] * A)))
    np.testing.assert_allclose(normal.G.toarray(), A.T @ (W[:, None] * A), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(normal.h, A.T @ (W[:, None] * Z), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(normal.bb, np.sum(W[:, None] * Z * Z, axis=0), rtol=1e-12)
    assert normal.support == (p + 1, q + 1) and normal.n_data == len(s)


@pytest.mark.parametrize("names_s, names_t, d, weighted", CASES)
def test_plain_solve_sums_its_normal_matrix_dense_as_the_sparse_one(use, monkeypatch, names_s, names_t, d, weighted):
    """A plain scattered solve sums ``G`` dense (``cells_to_dense``): the sparse sums of
    ``tensor_normal_equations`` bit for bit, the dense oracle to rounding, and the same solve."""
    from funcnets.bases import _bspline_numba as kernels
    from funcnets.learn.tensor import _solve

    (U, p), (V, q) = KNOTS[names_s], KNOTS[names_t]
    s, t, Z, w = scattered(np.random.default_rng(21), 700, U, p, V, q, d, weighted)
    A = kron_rows(s, t, U, p, V, q)
    W = np.ones(len(s)) if w is None else w
    use("numba")
    rows = SplineRows(s, U, p), SplineRows(t, V, q)
    sparse = tensor_normal_equations(*rows, Z, w).G
    sol = solve_scattered(*rows, Z, w, keep_normal=True)
    assert isinstance(sol.normal.G, np.ndarray) and np.array_equal(sol.normal.G, sparse.toarray())
    scale = np.max(np.abs(A.T @ (W[:, None] * A)))
    np.testing.assert_allclose(sol.normal.G, A.T @ (W[:, None] * A), rtol=0, atol=1e-12 * scale)
    M, N = len(U) - p - 1, len(V) - q - 1
    mom = np.random.default_rng(22).random(((M - p) * (N - q), kernels.moments_width(p + 1, q + 1)))
    data, indices, indptr = kernels.cells_to_csr(mom, M, N, p + 1, q + 1)
    as_csr = sp.csr_array((data, indices, indptr), shape=(M * N, M * N)).toarray()
    assert np.array_equal(kernels.cells_to_dense(mom, M, N, p + 1, q + 1), as_csr)
    accumulate = _solve._accumulate
    monkeypatch.setattr(_solve, "_accumulate", lambda *a, dense=False: accumulate(*a))  # the sparse G
    again = solve_scattered(*rows, Z, w, keep_normal=True)
    assert sp.issparse(again.normal.G)
    np.testing.assert_allclose(sol.coefficients, again.coefficients, rtol=1e-10, atol=1e-10)
    assert sol.condition == pytest.approx(again.condition, rel=1e-10)


@pytest.mark.parametrize("names_s, names_t, d, weighted", CASES)
def test_scattered_solve_equals_lstsq_and_numpy_path(use, names_s, names_t, d, weighted):
    (U, p), (V, q) = KNOTS[names_s], KNOTS[names_t]
    s, t, Z, w = scattered(np.random.default_rng(4), 1500, U, p, V, q, d, weighted)
    A = kron_rows(s, t, U, p, V, q)
    sw = np.ones(len(s)) if w is None else np.sqrt(w)
    c, *_ = np.linalg.lstsq(sw[:, None] * A, sw[:, None] * Z, rcond=None)
    rows = SplineRows(s, U, p), SplineRows(t, V, q)
    use("numba")
    fast = solve_scattered(*rows, Z, w)
    use("numpy")
    slow = solve_scattered(*rows, Z, w)
    M, N = len(U) - p - 1, len(V) - q - 1
    for sol in (fast, slow):
        np.testing.assert_allclose(np.reshape(sol.coefficients, (M * N, d)), c, rtol=0, atol=1e-10)
        rss = np.sum((sw[:, None] * (Z - A @ c)) ** 2, axis=0)
        np.testing.assert_allclose(sol.rss, rss, rtol=1e-9)
    if w is None:  # the errors at the data come from the residual pass
        stats = ErrorStats()
        stats.add(Z - A @ c)
        for key, value in stats.summary().items():
            assert fast.errors[key] == pytest.approx(value, rel=1e-9)
            assert slow.errors[key] == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("parts", [1, 3])
def test_residual_pass_gives_rss_errors_and_correction(use, monkeypatch, weighted, parts):
    """The per-cell A^T W r of the refinement step, summed, equals the dense A^T W (z - A c)."""
    from funcnets.learn.tensor_normal import _accumulate, _scatter, scattered_inputs

    (U, p), (V, q) = KNOTS["cubic-repeated"], KNOTS["quadratic-repeated"]
    s, t, Z, w = scattered(np.random.default_rng(5), 700, U, p, V, q, 3, weighted)
    A = kron_rows(s, t, U, p, V, q)
    c = np.random.default_rng(6).standard_normal((A.shape[1], 3))  # any coefficients
    W = np.ones(len(s)) if w is None else w
    use("numba")
    split_points(monkeypatch, parts)  # 3: the residuals R of each part land in their own rows
    normal, cells, local = _accumulate(*scattered_inputs(SplineRows(s, U, p), SplineRows(t, V, q), Z, w))
    stats = ErrorStats()
    rss, corr = cells.residuals(c, True, stats)
    r = Z - A @ c
    np.testing.assert_allclose(rss, np.sum(W[:, None] * r * r, axis=0), rtol=1e-12)
    np.testing.assert_allclose(_scatter(local, corr, A.shape[1]), A.T @ (W[:, None] * r), rtol=0,
                               atol=1e-11 * np.max(np.abs(A.T @ (W[:, None] * r))))
    expected = ErrorStats()
    expected.add(np.sqrt(W)[:, None] * r)
    for key, value in expected.summary().items():
        assert stats.summary()[key] == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("names_s, names_t, d, weighted", CASES)
def test_accumulation_strip_by_strip_equals_dense_oracle(names_s, names_t, d, weighted):
    """The accumulation strip by strip (large nets: their sums beyond a cache) gives the dense normal
    equations, and the point-order accumulation's sums (each cell adds its points in their order)."""
    from funcnets.bases import _bspline_numba as kernels

    (U, p), (V, q) = KNOTS[names_s], KNOTS[names_t]
    s, t, Z, w = scattered(np.random.default_rng(15), 2500, U, p, V, q, d, weighted)
    A = kron_rows(s, t, U, p, V, q)
    W = np.ones(len(s)) if w is None else w
    M, N = len(U) - p - 1, len(V) - q - 1
    cells = (M - p) * (N - q)
    w = np.zeros(0) if w is None else w
    sums = []
    for by_strips in (True, False):
        mom = np.zeros((cells, kernels.moments_width(p + 1, q + 1)))
        rhs, bb = np.zeros((cells, (p + 1) * (q + 1), d)), np.zeros(d)
        args = (s, U, p, M, t, V, q, N, Z, w, mom, rhs, bb)
        kernels._by_strips(*args) if by_strips else kernels._by_chunks(*args[:10], None, *args[10:], None, None)
        sums.append((mom, rhs, bb))
    data, indices, indptr = kernels.cells_to_csr(sums[0][0], M, N, p + 1, q + 1)
    G = np.zeros((M * N, M * N))
    for row in range(M * N):
        G[row, indices[indptr[row]:indptr[row + 1]]] = data[indptr[row]:indptr[row + 1]]
    oracle = A.T @ (W[:, None] * A)
    np.testing.assert_allclose(G, oracle, rtol=0, atol=1e-12 * np.max(np.abs(oracle)))
    for ordered, plain in zip(*sums):
        np.testing.assert_allclose(ordered, plain, rtol=0, atol=1e-12 * np.max(np.abs(plain)))


def test_singular_systems_raise_the_same_errors(use):
    U, p = KNOTS["cubic"]
    rng = np.random.default_rng(8)
    s, t = 0.45 * rng.random(600), rng.random(600)  # nothing beyond s = 0.45
    rows = SplineRows(s, U, p), SplineRows(t, U, p)
    messages = []
    for mode in ("numba", "numpy"):
        use(mode)
        with pytest.raises(SingularSystemError) as err:
            solve_scattered(*rows, np.sin(s + t))
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    # s = 0.45 lies in the second of four spans: the last two of the seven s-functions see no data
    assert "14 of the 49 tensor basis functions" in messages[0] and "(5, 0)" in messages[0]


# -- the engine and fit_surface ------------------------------------------------------------
@pytest.mark.parametrize("weighted", [False, True])
def test_fit_surface_equal_on_both_paths(use, weighted):
    rng = np.random.default_rng(9)
    n = 4000
    s, t = rng.random(n), rng.random(n)
    pts = np.c_[s, t, np.sin(3 * s) * np.cos(2 * t)] + 0.001 * rng.standard_normal((n, 3))
    w = rng.random(n) + 0.5 if weighted else None
    surfs = []
    for mode in ("numba", "numpy"):
        use(mode)
        surfs.append(fit_surface(pts, params=(s, t), size=(9, 7), degree=(3, 2), weights=w))
    np.testing.assert_allclose(surfs[0].control_points, surfs[1].control_points, rtol=0, atol=1e-10)
    for key in ("rms_error", "mean_error", "max_error"):
        assert surfs[0].metadata[key] == pytest.approx(surfs[1].metadata[key], rel=1e-8)
    np.testing.assert_allclose(surfs[0].residuals, surfs[1].residuals, rtol=0, atol=1e-10)


def test_kernels_switch(monkeypatch, use):
    use("numpy")
    assert bk.kernels() is None
    use("auto")
    assert bk.kernels(10, bk.MIN_FIT_ROWS) is None  # too small to pay
    assert bk.kernels(10 * bk.MIN_FIT_ROWS, bk.MIN_FIT_ROWS) is not None
    use("numba")
    assert bk.kernels(10, bk.MIN_FIT_ROWS) is not None
    use("fast")
    with pytest.raises(ParameterError, match="FUNCNETS_KERNELS must be one of auto, numpy, numba"):
        bk.kernels()
    use("numba")
    monkeypatch.setattr(bk, "_load", lambda: None)  # as without numba installed
    with pytest.raises(ParameterError, match=r"pip install \"funcnets\[fast\]\""):
        bk.kernels()
    use("auto")
    assert bk.kernels() is None


def _child(code, mode=None):
    env = {k: v for k, v in os.environ.items() if k != bk.ENV_VAR}
    if mode is not None:
        env[bk.ENV_VAR] = mode
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True, timeout=300)
    return out.stdout.strip()


def test_numba_is_not_imported_by_import_funcnets_nor_when_switched_off():
    assert _child("import sys, funcnets; print('numba' in sys.modules)") == "False"
    fit = ("import sys, numpy as np; from funcnets.surface import fit_surface\n"
           "rng = np.random.default_rng(0); s, t = rng.random((2, 5000))\n"
           "surf = fit_surface(np.sin(s + t), params=(s, t), size=8); surf(s, t)\n"
           "print('numba' in sys.modules)")
    assert _child(fit, "numpy") == "False"
    assert _child(fit) == "True"  # auto, numba installed: the kernels were used


@pytest.mark.parametrize("weighted", [False, True])
def test_engine_fit_errors_and_predictions_equal_on_both_paths(use, weighted):
    """fn.fit on the tensor network with bases whose domains are learned from the data (not [0, 1])."""
    import funcnets as fn
    from funcnets.bases import BSpline as Basis

    rng = np.random.default_rng(10)
    s, t = 2 + 3 * rng.random(3000), -1 + rng.random(3000)
    data = {"s": s, "t": t, "P": np.column_stack([s, t, np.sin(2 * s) * np.cos(3 * t)])}
    bases = {"f": Basis(6, degree=2).fitted(s), "f*": Basis(5).fitted(t)}
    w = rng.random(3000) + 0.5 if weighted else None
    net = fn.models.tensor_product_surface(5, 4)
    fits = []
    for mode in ("numba", "numpy"):
        use(mode)
        fitted = fn.learn.fit(net, data, bases=bases, weights=w)
        fits.append((fitted, fitted.predict(s=s[:500], t=t[:500])))
    (fast, pred_fast), (slow, pred_slow) = fits
    np.testing.assert_allclose(fast.coefficients("P"), slow.coefficients("P"), rtol=0, atol=1e-10)
    np.testing.assert_allclose(pred_fast, pred_slow, rtol=0, atol=1e-10)
    for key, value in slow.training_errors["P"].items():
        assert fast.training_errors["P"][key] == pytest.approx(value, rel=1e-8)


@pytest.mark.parametrize("d", [1, 3])
def test_derivatives_across_a_jump_equal_ndbspline(use, d):
    """A knot of multiplicity degree + 1 (a jump): the derivative surface drops the function of empty
    support and matches scipy's derivative evaluation on both paths."""
    U, p = KNOTS["cubic-repeated"]  # 0.6 four times
    V, q = KNOTS["quadratic-repeated"]
    rng = np.random.default_rng(11)
    P = rng.standard_normal((len(U) - p - 1, len(V) - q - 1, d))
    surf = BSplineSurface(P, (U, V), (p, q))
    s, t = points(U, 400, rng), points(V, 400, rng)[: len(points(U, 400, rng))]
    nd = NdBSpline((U, V), P, (p, q), extrapolate=False)
    for ds, dt in [(1, 0), (0, 1), (2, 1), (3, 2)]:
        oracle = nd(np.c_[s, t], nu=(ds, dt))
        scale = max(1.0, float(np.max(np.abs(oracle))))
        for mode in ("numba", "numpy"):
            use(mode)
            np.testing.assert_allclose(surf.derivative(ds, dt)(s, t), oracle, rtol=0, atol=1e-10 * scale)


def test_the_kernels_command_reports_the_mode_and_compiles(monkeypatch, capsys):
    """``funcnets kernels`` says which path runs; ``--compile`` warms numba's cache and restores
    FUNCNETS_KERNELS."""
    from funcnets.cli import main

    pytest.importorskip("numba", reason="the compiled kernels need numba (funcnets[fast])")
    monkeypatch.setenv("FUNCNETS_KERNELS", "numpy")
    assert main(["kernels"]) == 0
    assert "FUNCNETS_KERNELS=numpy" in capsys.readouterr().out
    assert main(["kernels", "--compile"]) == 0
    out = capsys.readouterr().out
    assert "compiled kernels ready in" in out and "switched off" in out
    assert os.environ["FUNCNETS_KERNELS"] == "numpy"
