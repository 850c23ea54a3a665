"""One data path: in memory is one chunk (issue 25, "Done when").

The same problem in memory, as an ArraySource of small chunks, as a list of
chunk dicts (IterableSource) and as dask arrays (the threaded scheduler; no
cluster) gives the same coefficients to 1e-10, with a fixed penalty weight or
none, over several model kinds: an additive model with a user constraint, a
tensor-product block (scattered, weighted, with coefficient constraints),
weighted Pexider (a projected constant that Step 4 pins: the rest streams
through the general learner) and a user-built network.
"""

import numpy as np
import pytest

import funcnets as fn
from funcnets import bases
from funcnets.errors import DataError
from funcnets.learn.form.constraints import CoefficientConstraints
from funcnets.learn.sources.arrays import ArraySource, IterableSource
from test_streaming import _user_network

TOL = 1e-10
N = 3_000


def _close(a, b, tol=TOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= tol * max(1.0, float(np.max(np.abs(b))))


def _weighted_pexider():
    net = fn.Network("weighted pexider")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("z", net.neuron(f, net.neuron(fn.SUM, x, y, weights=["a", "b"])),
               net.neuron(fn.SUM, net.neuron(g, x), net.neuron(h, y)))
    return net


def _cases():
    """(id, model, data, bases, options, coefficient names) of each model kind."""
    rng = np.random.default_rng(25)
    x, y = rng.random((2, N))
    noise = 0.01 * rng.standard_normal(N)
    spline = bases.BSpline(7, domain=(0.0, 1.0))
    surface = {"f": bases.BSpline(6, domain=(0.0, 1.0)), "f*": bases.BSpline(5, domain=(0.0, 1.0))}
    first_row = np.zeros((2, 30))
    first_row[[0, 1], [0, 29]] = 1.0
    return [
        ("additive, constrained", fn.models.additive(2), {"x_1": x, "x_2": y, "z": np.exp(x) + y**2 + noise},
         spline, {"constraints": ["f_2(0)"]}, ("f_1", "f_2")),
        ("tensor block", fn.simplify(fn.models.tensor_product_surface(5, 4)),
         {"s": x, "t": y, "P": np.c_[x, y, np.sin(3 * x) * np.cos(2 * y) + noise]}, surface,
         {"roughness": "thin-plate"}, ("P",)),
        ("tensor block, coefficient constraints", fn.simplify(fn.models.tensor_product_surface(5, 4)),
         {"s": x, "t": y, "P": np.sin(3 * x) * np.cos(2 * y) + noise}, surface,
         {"constraints": CoefficientConstraints(first_row, [0.5, -0.25])}, ("P",)),
        ("weighted pexider", _weighted_pexider(), {"x": 2 * x - 1, "y": 2 * y - 1,
                                                   "z": 2.0 * (0.7 * (2 * x - 1) - 1.3 * (2 * y - 1)) + 0.4 + noise},
         bases.Polynomial(2), {}, ("a", "b", "c", "d")),
        ("user network", _user_network(), {"x": x, "y": y, "z": (1 + x**2) * y + y**3 + noise},
         bases.Polynomial(3), {"constraints": ["g(0) - 1"]}, ("g", "h")),
    ]


CASES = _cases()
IDS = [case[0] for case in CASES]


def _options(options, penalty, kind):
    if penalty is None:
        return options
    if kind == "weighted pexider":  # variable projection takes no penalty (its refusal is a bad-input row)
        pytest.skip("a model learned by variable projection is fitted without a penalty")
    return {**options, "penalty": penalty}


@pytest.mark.parametrize("penalty", [None, 1e-3], ids=["no penalty", "fixed weight"])
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_in_memory_and_chunked_fits_give_the_same_coefficients(case, penalty):
    kind, model, data, basis, options, names = case
    options = _options(options, penalty, kind)
    weights = np.random.default_rng(3).uniform(0.5, 2.0, N)
    direct = fn.fit(model, data, basis, weights=weights, **options)
    assert "streamed" not in direct.diagnostics
    small = fn.fit(model, ArraySource(data, weights, chunk_rows=701), basis, **options)
    cuts = [0, 500, 1700, 2900, N]
    listed = IterableSource([{k: v[a:b] for k, v in data.items()} for a, b in zip(cuts, cuts[1:])],
                            [weights[a:b] for a, b in zip(cuts, cuts[1:])])
    chunked = fn.fit(model, listed, basis, **options)
    for fitted, chunks in ((small, 5), (chunked, 4)):
        assert fitted.diagnostics["streamed"] and fitted.diagnostics["n_chunks"] == chunks
        for name in names:
            _close(fitted.coefficients(name), direct.coefficients(name))
        for output, errors in direct.training_errors.items():
            _close(fitted.training_errors[output]["rmse"], errors["rmse"], 1e-8)


@pytest.mark.parametrize("penalty", [None, 1e-3], ids=["no penalty", "fixed weight"])
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_dask_fits_give_the_in_memory_coefficients(case, penalty):
    da = pytest.importorskip("dask.array", reason="dask is not installed")
    kind, model, data, basis, options, names = case
    options = _options(options, penalty, kind)
    weights = np.random.default_rng(4).uniform(0.5, 2.0, N)
    direct = fn.fit(model, data, basis, weights=weights, **options)
    lazy = {k: da.from_array(v, chunks=(1_000,) + np.shape(v)[1:]) for k, v in data.items()}
    blocks = fn.fit(model, lazy, basis, weights=da.from_array(weights, chunks=1_000), **options)
    assert blocks.diagnostics["n_chunks"] == 3
    for name in names:
        _close(blocks.coefficients(name), direct.coefficients(name))


def test_weighted_pexider_streams_as_its_pinned_linear_model():
    """Step 4 pins c = 1; what is left is linear, learned by the general learner from the
    chunks (its normal equations), and the fit still answers for every constant."""
    kind, model, data, basis, options, names = CASES[IDS.index("weighted pexider")]
    fitted = fn.fit(model, ArraySource(data, chunk_rows=500), basis)
    assert fitted.diagnostics["solver"].startswith("cholesky")
    assert float(fitted.coefficients("c")) == 1.0
    # the gauge-invariant truth: c a = 2 * 0.7, c b = 2 * -1.3, d = 0.4 (noise 0.01)
    np.testing.assert_allclose([float(fitted.coefficients(k)) for k in "abd"], [1.4, -2.6, 0.4], atol=2e-3)


def test_projected_constants_left_free_still_need_the_rows():
    """Bisymmetry's a, b stay projected: the streamed refusal says why and how to stream."""
    from funcnets.simplify.bisymmetry import Bisymmetry

    rng = np.random.default_rng(0)
    x, y, u, v = rng.uniform(0.1, 1.0, (4, 300))
    F = lambda p, q: np.sqrt(0.3 * p**2 + 0.5 * q**2 + 0.1)  # noqa: E731
    data = {"x": x, "y": y, "u": u, "v": v, "z": F(F(x, y), F(u, v))}
    with pytest.raises(DataError, match="every trial value of those constants re-solves"):
        fn.fit(fn.simplify(Bisymmetry.examples()[0]), ArraySource(data), bases.Polynomial(2))


@pytest.mark.parametrize("n", [50, 3_000], ids=["design matrices", "compiled kernels"])
def test_the_refinement_pass_is_the_dense_gradient(n):
    """A streamed tensor block's refinement pass, ``A^T W (z - A c)`` from the block's own
    prediction and transpose, against the dense Kronecker design of the chunk."""
    from funcnets.learn.solution import CONSTANTS
    from funcnets.learn.solvers.streamed import ChunkJob
    from funcnets.learn.sources.protocol import WEIGHTS

    kind, model, data, basis, options, names = CASES[IDS.index("tensor block")]
    chunk = {k: v[:n] for k, v in data.items()}
    form = fn.fit(model, chunk, basis)._form
    rng = np.random.default_rng(5)
    coef = rng.standard_normal((form.n_columns, 3))
    w = rng.uniform(0.5, 2.0, n)
    got = ChunkJob(form, None).gradient(coef, {**chunk, WEIGHTS: w})
    tensor = form.tensor
    Bs, Bt = (np.asarray(B.toarray() if hasattr(B, "toarray") else B) for B in tensor.design(form, chunk))
    A = (Bs[:, :, None] * Bt[:, None, :]).reshape(n, -1)  # column i * N + j
    c = coef[form.block(CONSTANTS).start + tensor.order.ravel()]
    want = A.T @ (w[:, None] * (chunk["P"] - A @ c))
    _close(got, want, 1e-12)


@pytest.mark.parametrize("weighted", [False, True])
def test_the_tensor_gradient_of_the_streamed_fit_and_the_sweep_is_the_kronecker_transpose(weighted):
    """The one ``A^T W r`` of a chunk's tensor rows (:func:`tensor_gradient`: the streamed fit's
    refinement and the size sweep's), from sparse or dense ``Bs``, ``Bt``, against the dense
    Kronecker design: column ``i * N + j`` is ``Bs[:, i] * Bt[:, j]``."""
    import scipy.sparse as sp
    from scipy.interpolate import BSpline

    from funcnets.learn.solvers.streamed import tensor_gradient

    rng = np.random.default_rng(6)
    s, t = rng.random((2, 80))
    Bs = BSpline.design_matrix(s, np.r_[[0.0] * 3, np.linspace(0, 1, 5), [1.0] * 3], 3)  # (80, 7)
    Bt = BSpline.design_matrix(t, np.r_[[0.0] * 2, np.linspace(0, 1, 4), [1.0] * 2], 2)  # (80, 5)
    r = rng.standard_normal((80, 2))
    w = rng.uniform(0.5, 2.0, 80) if weighted else None
    A = (Bs.toarray()[:, :, None] * Bt.toarray()[:, None, :]).reshape(80, 35)
    want = A.T @ (r if w is None else w[:, None] * r)
    for pair in ((Bs, Bt), (Bs, Bt.toarray()), (Bs.toarray(), sp.csr_array(Bt))):
        _close(tensor_gradient(*pair, r, w), want, 1e-12)


@pytest.mark.parametrize("kind", ["additive, constrained", "tensor block"])
def test_a_knot_span_without_data_is_the_same_basis_error_from_memory_and_chunks(kind):
    """One coverage check (funcnets.learn.solvers.system.covered) on the counts of the one
    chunk or of all chunks: the same BasisError, naming the same empty spans."""
    from funcnets.errors import BasisError

    _, model, data, basis, options, _ = CASES[IDS.index(kind)]
    linear = lambda n: bases.BSpline(n, degree=1, domain=(0.0, 1.0))  # noqa: E731 (supports of 2 spans)
    basis = linear(20) if kind.startswith("additive") else {"f": linear(6), "f*": linear(5)}
    first = "x_1" if "x_1" in data else "s"
    keep = (data[first] < 0.19) | (data[first] > 0.61)  # the supports of some functions on it
    data = {k: v[keep] for k, v in data.items()}
    options = {k: v for k, v in options.items() if k != "roughness"}
    with pytest.raises(BasisError) as direct:
        fn.fit(model, data, basis, **options)
    with pytest.raises(BasisError) as chunked:
        fn.fit(model, ArraySource(data, chunk_rows=400), basis, **options)
    assert str(chunked.value) == str(direct.value)
    assert "has no data in the knot spans" in str(direct.value)


def test_a_fitted_tensor_block_in_memory_takes_no_coverage_counts(monkeypatch):
    """The structured solve of a covered block succeeds without counting its data per span."""
    _, model, data, basis, _, _ = CASES[IDS.index("tensor block")]
    calls = []
    original = bases.BSpline.coverage_counts
    monkeypatch.setattr(bases.BSpline, "coverage_counts", lambda self, x: calls.append(1) or original(self, x))
    fn.fit(model, data, basis)
    assert calls == []
    fn.fit(model, ArraySource(data, chunk_rows=1000), basis)  # the normal-equations pass counts per chunk
    assert len(calls) == 2 * 3


def test_a_gridded_block_by_a_linear_program_is_its_scattered_rows():
    """minimax and L1 read every row at once: a grid goes to the linear program as its n_s n_t
    scattered rows (system.expand_grid).  Oracle: scipy's linprog on the Kronecker design,
    for the optimal objective (the coefficients of an LP optimum need not be unique)."""
    from scipy.optimize import linprog

    s, t = np.linspace(0, 1, 9), np.linspace(0, 1, 7)
    S, T = np.meshgrid(s, t, indexing="ij")
    Z = np.sin(2 * S) + T**2
    model = fn.simplify(fn.models.tensor_product_surface(3, 3))
    family = {"f": bases.BSpline(4, domain=(0.0, 1.0)), "f*": bases.BSpline(4, domain=(0.0, 1.0))}
    A = np.kron(family["f"].dense_design_matrix(s), family["f*"].dense_design_matrix(t))  # row a * 7 + b
    z = Z.ravel()
    for method in ("minimax", "l1"):
        fitted = fn.fit(model, {"s": s, "t": t, "P": Z}, family, grid=True, method=method)
        residual = z - fitted.predict(s=S.ravel(), t=T.ravel())
        n, p = A.shape
        if method == "minimax":  # min e subject to |A c - z| <= e
            cost = np.r_[np.zeros(p), 1.0]
            bound = np.block([[A, -np.ones((n, 1))], [-A, -np.ones((n, 1))]])
            achieved = np.max(np.abs(residual))
        else:  # min sum e subject to |A c - z| <= e
            cost = np.r_[np.zeros(p), np.ones(n)]
            bound = np.block([[A, -np.eye(n)], [-A, -np.eye(n)]])
            achieved = np.sum(np.abs(residual))
        oracle = linprog(cost, A_ub=bound, b_ub=np.r_[z, -z], bounds=[(None, None)] * p + [(0, None)] * (len(cost) - p))
        assert oracle.status == 0
        assert achieved == pytest.approx(oracle.fun, rel=1e-7, abs=1e-12)
        assert fitted.diagnostics["objective"][0] == pytest.approx(oracle.fun, rel=1e-7)


def test_a_zero_dimensional_array_is_a_penalty_weight_as_for_fit_surface():
    """One check of a smoothing weight (solvers.problem.check_smoothing_weight) for fit's ``penalty``
    and fit_surface's ``smoothing``: a 0-d array is its number in both."""
    kind, model, data, basis, options, names = CASES[IDS.index("additive, constrained")]
    by_array = fn.fit(model, data, basis, penalty=np.array(1e-3), **options)
    by_float = fn.fit(model, data, basis, penalty=1e-3, **options)
    assert by_array.diagnostics["penalty"] == by_float.diagnostics["penalty"] == 1e-3
    _close(by_array.coefficients("f_1"), by_float.coefficients("f_1"), 0.0)
