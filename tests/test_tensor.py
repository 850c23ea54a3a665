"""Tests of funcnets.learn.tensor against independent least-squares oracles."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.interpolate import BSpline, LSQBivariateSpline

import funcnets.learn.tensor._normal as tensor_normal
import funcnets.learn.tensor._equations as tensor_equations
from funcnets.errors import DataError, SingularSystemError
from funcnets.learn.tensor import solve_tensor_lstsq


def clamped(M, p):
    return np.r_[[0.0] * (p + 1), np.linspace(0, 1, M - p + 1)[1:-1], [1.0] * (p + 1)]


def dm(x, M, p=3):
    return BSpline.design_matrix(x, clamped(M, p), p)


def face_split(Bs, Bt):
    """Dense row-wise Kronecker product, the naive oracle."""
    Bs, Bt = np.asarray(sp.csr_array(Bs).toarray()), np.asarray(sp.csr_array(Bt).toarray())
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(Bs), -1)


@pytest.fixture
def rng():
    return np.random.default_rng(42)


class TestGrid:
    @pytest.mark.parametrize("path", ["qr", "cholesky", "cholesky+refined"])
    def test_equals_dense_kronecker_lstsq(self, rng, monkeypatch, path):
        # the normal equations for well-conditioned directions (cond(Bs) cond(Bt) <= REFINE_ABOVE),
        # refined up to NORMAL_LIMIT, QR beyond: each path forced by its thresholds
        import funcnets.learn.tensor._grid as grid

        monkeypatch.setattr(grid, "REFINE_ABOVE", np.inf if path == "cholesky" else 0.0)
        monkeypatch.setattr(grid, "NORMAL_LIMIT", 0.0 if path == "qr" else np.inf)
        s, t = np.sort(rng.random(23)), np.sort(rng.random(17))
        Bs, Bt = dm(s, 7), dm(t, 5, p=2)
        Z = rng.standard_normal((23, 17))
        sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
        A = np.kron(Bs.toarray(), Bt.toarray())
        ref, res, *_ = np.linalg.lstsq(A, Z.ravel(), rcond=None)
        np.testing.assert_allclose(sol.coefficients, ref.reshape(7, 5), atol=1e-10)
        np.testing.assert_allclose(sol.rss[0], res[0], rtol=1e-9)
        assert sol.rank == 35 and sol.n_data == 23 * 17 and sol.method == f"grid-{path}"
        sv = np.linalg.svd(A, compute_uv=False)
        if path == "qr":
            assert sol.condition == pytest.approx(sv[0] / sv[-1], rel=1e-8)
        else:  # LAPACK's estimate of each direction's condition number
            assert 0.1 < sol.condition / (sv[0] / sv[-1]) < 10

    def test_well_conditioned_grids_take_the_cholesky_path(self, rng):
        s, t = np.linspace(0, 1, 60), np.linspace(0, 1, 50)
        Bs, Bt = dm(s, 8), dm(t, 6)
        Z = rng.standard_normal((60, 50, 2))
        sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
        assert sol.method == "grid-cholesky"
        A = np.kron(Bs.toarray(), Bt.toarray())
        ref = np.linalg.lstsq(A, Z.reshape(-1, 2), rcond=None)[0]
        np.testing.assert_allclose(sol.coefficients.reshape(48, 2), ref, atol=1e-11)

    def test_vector_values_share_the_factorization(self, rng):
        s, t = np.linspace(0, 1, 15), np.linspace(0, 1, 11)
        Bs, Bt = dm(s, 6), dm(t, 6)
        Z = rng.standard_normal((15, 11, 3))
        sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
        assert sol.coefficients.shape == (6, 6, 3)
        for k in range(3):
            one = solve_tensor_lstsq(Bs, Bt, Z[:, :, k], grid=True)
            np.testing.assert_allclose(sol.coefficients[:, :, k], one.coefficients, atol=1e-12)

    def test_separable_and_full_weights(self, rng):
        s, t = np.linspace(0, 1, 12), np.linspace(0, 1, 10)
        Bs, Bt = dm(s, 5), dm(t, 4)
        Z = rng.standard_normal((12, 10))
        ws, wt = rng.random(12) + 0.1, rng.random(10) + 0.1
        W = np.outer(ws, wt)
        A = np.kron(Bs.toarray(), Bt.toarray()) * np.sqrt(W.ravel())[:, None]
        ref = np.linalg.lstsq(A, Z.ravel() * np.sqrt(W.ravel()), rcond=None)[0].reshape(5, 4)
        sep = solve_tensor_lstsq(Bs, Bt, Z, grid=True, weights=(ws, wt))
        full = solve_tensor_lstsq(Bs, Bt, Z, grid=True, weights=W)
        np.testing.assert_allclose(sep.coefficients, ref, atol=1e-11)
        np.testing.assert_allclose(full.coefficients, ref, atol=1e-10)

    def test_empty_span_names_the_basis_functions(self):
        s = np.linspace(0, 0.4, 10)  # no data where the last s-functions live
        with pytest.raises(SingularSystemError, match="no data"):
            solve_tensor_lstsq(dm(s, 8), dm(np.linspace(0, 1, 9), 4), np.zeros((10, 9)), grid=True)

    def test_shape_mismatch_is_a_data_error(self):
        with pytest.raises(DataError, match="shape"):
            solve_tensor_lstsq(dm(np.linspace(0, 1, 9), 4), dm(np.linspace(0, 1, 8), 4),
                               np.zeros((8, 9)), grid=True)


class TestScattered:
    def test_equals_dense_face_split_lstsq(self, rng):
        n = 600
        u, v = rng.random(n), rng.random(n)
        Bs, Bt = dm(u, 6), dm(v, 8, p=2)
        z = rng.standard_normal((n, 2))
        w = rng.random(n) + 0.5
        sol = solve_tensor_lstsq(Bs, Bt, z, weights=w)
        A = face_split(Bs, Bt) * np.sqrt(w)[:, None]
        ref, res, *_ = np.linalg.lstsq(A, z * np.sqrt(w)[:, None], rcond=None)
        np.testing.assert_allclose(sol.coefficients, ref.reshape(6, 8, 2), atol=1e-10)
        np.testing.assert_allclose(sol.rss, res, rtol=1e-8)
        sv = np.linalg.svd(A, compute_uv=False)
        assert sol.condition == pytest.approx(sv[0] / sv[-1], rel=0.5)  # LAPACK estimate

    def test_equals_scipy_lsqbivariatespline(self, rng):
        n, M, N = 3000, 9, 12
        u, v = rng.random(n), rng.random(n)
        z = np.sin(4 * u) * np.cos(3 * v) + 0.05 * rng.standard_normal(n)
        ks, kt = clamped(M, 3), clamped(N, 3)
        ref = LSQBivariateSpline(u, v, z, ks[4:-4], kt[4:-4], bbox=[0, 1, 0, 1], kx=3, ky=3)
        sol = solve_tensor_lstsq(BSpline.design_matrix(u, ks, 3), BSpline.design_matrix(v, kt, 3), z)
        np.testing.assert_allclose(sol.coefficients, ref.get_coeffs().reshape(M, N), atol=1e-10)
        assert sol.rss[0] == pytest.approx(ref.get_residual(), rel=1e-9)

    @pytest.mark.parametrize("M,N", [(30, 30), (5, 40), (40, 5)])
    def test_banded_path_and_refinement(self, rng, monkeypatch, M, N):
        monkeypatch.setattr(tensor_equations, "DENSE_LIMIT", 10)  # force the banded Cholesky
        n = 4000
        u, v = rng.random(n), rng.random(n)
        z = np.cos(5 * u + 2 * v)
        ks, kt = clamped(M, 3), clamped(N, 3)
        ref = LSQBivariateSpline(u, v, z, ks[4:-4], kt[4:-4], bbox=[0, 1, 0, 1], kx=3, ky=3)
        sol = solve_tensor_lstsq(BSpline.design_matrix(u, ks, 3), BSpline.design_matrix(v, kt, 3), z)
        np.testing.assert_allclose(sol.coefficients, ref.get_coeffs().reshape(M, N), atol=1e-9)

    def test_sparse_cells_path_equals_per_cell_path(self, rng, monkeypatch):
        # few points per cell switches to the chunked reduceat accumulation (of the numpy path:
        # the compiled kernels add rows into cells directly, tests/test_kernels.py)
        monkeypatch.setenv("FUNCNETS_KERNELS", "numpy")
        n, M, N = 2500, 25, 25
        u, v = rng.random(n), rng.random(n)
        u[:300], v[:300] = np.repeat(np.linspace(0, 1, 30), 10), np.tile(np.linspace(0, 1, 10), 30)
        Bs, Bt = dm(u, M), dm(v, N)
        z = rng.standard_normal(n)
        A = face_split(Bs, Bt)
        assert np.linalg.matrix_rank(A) == M * N  # the seeded design gives every function data
        paths, original = [], tensor_normal._CellBlocks

        def blocks(per_cell=None):
            class Recorded(original):
                def __init__(self, *args):
                    super().__init__(*args)
                    if per_cell is not None:
                        self.per_cell = per_cell
                    paths.append(self.per_cell)

            return Recorded

        monkeypatch.setattr(tensor_normal, "_CellBlocks", blocks())
        sparse = solve_tensor_lstsq(Bs, Bt, z, max_condition=1e12)
        assert paths and not any(paths)  # this design takes the chunked path by itself
        paths.clear()
        monkeypatch.setattr(tensor_normal, "_CellBlocks", blocks(per_cell=True))
        per_cell = solve_tensor_lstsq(Bs, Bt, z, max_condition=1e12)
        assert paths and all(paths)
        ref = np.linalg.lstsq(A, z, rcond=None)[0]
        np.testing.assert_allclose(sparse.coefficients.ravel(), ref, atol=1e-7)
        np.testing.assert_allclose(sparse.coefficients, per_cell.coefficients, atol=1e-9)
        np.testing.assert_allclose(sparse.rss, per_cell.rss, rtol=1e-9)

    def test_dense_non_bspline_design_matrices(self, rng):
        n = 200
        u, v = rng.random(n), rng.random(n)
        Bs, Bt = np.vander(u, 3), np.vander(v, 4)  # polynomial bases, full rows
        z = rng.standard_normal(n)
        sol = solve_tensor_lstsq(Bs, Bt, z)
        ref = np.linalg.lstsq(face_split(Bs, Bt), z, rcond=None)[0]
        np.testing.assert_allclose(sol.coefficients.ravel(), ref, atol=1e-10)

    def test_reproduces_an_exact_spline(self, rng):
        n = 500
        u, v = rng.random(n), rng.random(n)
        Bs, Bt = dm(u, 7), dm(v, 6)
        C = rng.standard_normal((7, 6))
        z = np.einsum("ri,ij,rj->r", Bs.toarray(), C, Bt.toarray())
        np.testing.assert_allclose(solve_tensor_lstsq(Bs, Bt, z).coefficients, C, atol=1e-12)

    def test_starved_basis_functions_are_listed(self, rng):
        u, v = 0.5 * rng.random(300), rng.random(300)  # nothing for s > 0.5
        with pytest.raises(SingularSystemError, match=r"have no data.*\(7, 0\)"):
            solve_tensor_lstsq(dm(u, 8), dm(v, 4), np.zeros(300))

    def test_ill_conditioned_system_is_refused(self, rng):
        u = np.r_[rng.random(200) * 0.3, 0.99]  # one lonely point supports the last functions
        v = rng.random(201)
        with pytest.raises(SingularSystemError, match="condition number"):
            solve_tensor_lstsq(dm(u, 8), dm(v, 4), np.zeros(201))

    @pytest.mark.parametrize(
        "z, match", [(np.zeros(9), "shape"), (np.full(10, np.nan), "non-finite")]
    )
    def test_bad_values(self, z, match):
        x = np.linspace(0, 1, 10)
        with pytest.raises(DataError, match=match):
            solve_tensor_lstsq(dm(x, 4), dm(x, 4), z)

    def test_negative_weights_refused(self):
        x = np.linspace(0, 1, 10)
        with pytest.raises(DataError, match="nonnegative"):
            solve_tensor_lstsq(dm(x, 4), dm(x, 4), np.zeros(10), weights=-np.ones(10))
