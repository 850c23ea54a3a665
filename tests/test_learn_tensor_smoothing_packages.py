"""The tensor numerics and the smoothing engine as packages, with every old import path working.

``funcnets.learn.tensor`` and ``funcnets.learn.smoothing`` hold the code; the old
modules (``tensor_block``, ``tensor_normal``, ``tensor_result``, ``tensor_gcv``,
``roughness``, ``selected_inverse``, ``penalty``) re-export the same objects, so
that every documented path (docs, benchmarks, other packages) keeps working and
means the same thing.  Oracle for the one ``edf``: the trace of the dense hat
matrix ``A (A^T A + lam P)^-1 A^T``.
"""

import importlib

import numpy as np
import pytest
import scipy.sparse as sp

from funcnets.bases import BSpline

OLD_PATHS = {
    "tensor": ("funcnets.learn.tensor", ["solve_tensor_lstsq", "solve_tensor_normal", "tensor_normal_equations",
                                         "TensorNormal", "TensorSolution", "ErrorStats", "tensor_path", "PATHS",
                                         "GridFactor", "solve_grid_factors", "grid_normal_equations"]),
    "tensor_block": ("funcnets.learn.tensor", ["TensorBlock", "TensorDesign"]),
    "tensor_normal": ("funcnets.learn.tensor", ["TensorNormal", "tensor_normal_equations", "solve_tensor_normal",
                                                "solve_scattered"]),
    "tensor_result": ("funcnets.learn.tensor", ["TensorSolution", "ErrorStats"]),
    "tensor_gcv": ("funcnets.learn.smoothing", ["choose_weight", "choose_roughness", "reduce_penalized",
                                                "NormalEquations", "LAMBDA_GRID", "BANDED_ABOVE", "DENSE_LIMIT"]),
    "roughness": ("funcnets.learn.smoothing", ["thin_plate_penalty", "tensor_penalties", "roughness_order",
                                               "check_tensor_roughness", "ROUGHNESS", "AUTO_ORDERS"]),
    "selected_inverse": ("funcnets.learn.smoothing", ["bandwidth", "upper_band", "inverse_band", "trace_of_product"]),
    "penalty": ("funcnets.learn.smoothing", ["choose_penalty", "penalized_solve", "penalty_matrix", "LAMBDA_GRID"]),
}


@pytest.mark.parametrize("old", sorted(OLD_PATHS))
def test_every_old_path_names_the_objects_of_the_package(old):
    package, names = OLD_PATHS[old]
    module, new = importlib.import_module(f"funcnets.learn.{old}"), importlib.import_module(package)
    for name in names:
        assert getattr(module, name) is getattr(new, name), f"funcnets.learn.{old}.{name}"


def test_the_packages_export_what_they_list():
    for package in ("funcnets.learn.tensor", "funcnets.learn.smoothing"):
        module = importlib.import_module(package)
        assert all(hasattr(module, name) for name in module.__all__), package


@pytest.mark.parametrize("K_side", [6, 24])  # 36 unknowns: dense; 576: from the band of the inverse
def test_the_one_edf_is_the_trace_of_the_hat_matrix(K_side):
    from funcnets.learn.smoothing import edf, thin_plate_penalty
    from funcnets.learn.tensor import solve_tensor_normal, tensor_normal_equations

    b = BSpline(K_side, domain=(0, 1))
    rng = np.random.default_rng(3)
    s, t = rng.random((2, 3000))
    Bs, Bt = b.design_matrix(s), b.design_matrix(t)
    z = np.sin(3 * s) * t + 0.01 * rng.standard_normal(3000)
    P, lam = thin_plate_penalty(b, b), 1e-3
    A = np.repeat(Bs.toarray(), K_side, axis=1) * np.tile(Bt.toarray(), (1, K_side))
    G = A.T @ A
    hat = np.trace(A @ np.linalg.solve(G + lam * P.toarray(), A.T))
    assert edf(sp.csr_array(G), sp.csr_array(G) + lam * P) == pytest.approx(hat, rel=1e-9)
    sol = solve_tensor_normal(tensor_normal_equations(Bs, Bt, z), penalty=(P, lam))
    assert sol.smoothing["edf"] == pytest.approx(hat, rel=1e-9)
