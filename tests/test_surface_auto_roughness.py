"""roughness="auto" (the default): GCV chooses between the thin-plate energies of orders 2 and 3.

Oracles: the fits with each energy forced (their GCV scores and surfaces), the
brute-force GCV score over a grid of weights of the dense penalized solve, and
the cases where order 3 is impossible (degree 2, data on a circle) or not
comparable (a fixed weight).
"""

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import BSpline
from funcnets.cli import main
from funcnets.errors import DataError, SingularSystemError
from funcnets.learn.roughness import AUTO_ORDERS, tensor_penalties, thin_plate_penalty
from funcnets.learn.tensor_gcv import choose_roughness, choose_weight
from funcnets.learn.tensor_normal import solve_scattered, tensor_normal_equations
from funcnets.surface import BSplineSurface, fit_surface
from funcnets.surface.plots import plot_gcv
from funcnets.surface.stream import fit_surface_streamed


def cloud(n=900, seed=12, noise=0.05, fun=lambda s, t: np.sin(3 * s) * np.cos(2 * t) + 0.5 * s * t):
    rng = np.random.default_rng(seed)
    s, t = rng.random((2, n))
    return s, t, fun(s, t) + noise * rng.standard_normal(n)


def brute_force_gcv(s, t, z, size, order, weights):
    """The smallest GCV score of the dense penalized solve over ``weights``."""
    b = BSpline(size, domain=(0, 1))
    Bs, Bt = b.design_matrix(s).toarray(), b.design_matrix(t).toarray()
    A = (Bs[:, :, None] * Bt[:, None, :]).reshape(len(s), -1)
    P, n = thin_plate_penalty(b, b, order=order).toarray(), len(z)
    scores = []
    for lam in weights:
        H = A @ np.linalg.solve(A.T @ A + lam * P, A.T)
        scores.append(n * np.sum((z - H @ z) ** 2) / (n - np.trace(H)) ** 2)
    return min(scores)


def test_auto_keeps_the_energy_with_the_lower_gcv_score_and_is_that_fit():
    s, t, z = cloud()
    fits = {r: fit_surface(z, params=(s, t), size=9, smoothing="gcv", roughness=r)
            for r in ("auto", "thin-plate", "thin-plate-3")}
    auto = fits["auto"].metadata
    scores = auto["roughness_gcv"]
    assert list(scores) == ["thin-plate", "thin-plate-3"]
    for name in scores:
        assert scores[name] == pytest.approx(fits[name].metadata["gcv"], rel=1e-10)
    chosen = min(scores, key=scores.get)
    assert auto["roughness"] == chosen == "thin-plate-3"  # a smooth surface: order 3 scores lower
    assert fits["auto"] == fits[chosen]  # the same control net, knots and degree
    assert auto["smoothing"] == fits[chosen].metadata["smoothing"]
    # each candidate's score is its own GCV minimum: a brute-force scan finds nothing lower
    for name, order in (("thin-plate", 2), ("thin-plate-3", 3)):
        w = fits[name].metadata["smoothing"] * np.logspace(-1.5, 1.5, 13)
        assert scores[name] <= brute_force_gcv(s, t, z, 9, order, w) * (1 + 1e-6)


def test_choose_roughness_is_choose_weight_of_the_best_candidate():
    s, t, z = cloud(seed=3)
    b = BSpline(8, domain=(0, 1))
    normal = tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), z)
    candidates = tensor_penalties(b, b, AUTO_ORDERS)
    name, P, weight, info = choose_roughness(normal, candidates)
    singles = {k: choose_weight(normal, M) for k, M in candidates.items()}
    assert name == min(singles, key=lambda k: singles[k][1]["gcv"])
    assert weight == singles[name][0] and P is candidates[name]
    assert info["roughness_gcv"] == {k: v[1]["gcv"] for k, v in singles.items()}
    # the same choice through the solver, which reports it
    sol = solve_scattered(b.design_matrix(s), b.design_matrix(t), z, penalty=(candidates, "gcv"))
    assert sol.smoothing["roughness"] == name and sol.smoothing["weight"] == weight


def test_several_candidates_need_gcv():
    s, t, z = cloud(n=200)
    b = BSpline(6, domain=(0, 1))
    candidates = tensor_penalties(b, b, AUTO_ORDERS)
    with pytest.raises(DataError, match="need the weight 'gcv'"):
        solve_scattered(b.design_matrix(s), b.design_matrix(t), z, penalty=(candidates, 1e-3))


def test_a_fixed_weight_uses_the_thin_plate_energy():
    s, t, z = cloud(n=400)
    auto = fit_surface(z, params=(s, t), size=8, smoothing=1e-4)
    plate = fit_surface(z, params=(s, t), size=8, smoothing=1e-4, roughness="thin-plate")
    assert auto.metadata["roughness"] == "thin-plate" and "roughness_gcv" not in auto.metadata
    assert auto == plate


def test_where_order_3_is_impossible_auto_is_the_thin_plate_energy():
    s, t, z = cloud(n=400)
    quadratic = fit_surface(z, params=(s, t), size=8, degree=2, smoothing="gcv")
    assert quadratic.metadata["roughness"] == "thin-plate"
    assert "roughness_gcv" not in quadratic.metadata  # one candidate: nothing was compared
    # points on a circle fix a plane, not a quadratic: order 3 drops out, order 2 is kept
    th = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    x, y = 0.5 + 0.4 * np.cos(th), 0.5 + 0.4 * np.sin(th)
    ring = np.c_[x, y, 1 + x - 2 * y + 0.05 * np.random.default_rng(1).standard_normal(60)]
    surf = fit_surface(ring, params="xy", size=6, smoothing="gcv")
    assert surf.metadata["roughness"] == "thin-plate"
    assert surf.metadata["roughness_gcv"]["thin-plate-3"] is None
    with pytest.raises(SingularSystemError, match="quadratic"):
        fit_surface(ring, params="xy", size=6, smoothing="gcv", roughness="thin-plate-3")


def test_exact_plane_data_tie_and_keep_the_thin_plate_energy():
    rng = np.random.default_rng(0)
    x, y = rng.random((2, 9))
    surf = fit_surface(np.c_[x, y, 1 + 2 * x - 3 * y], params="xy", size=4, smoothing="gcv")
    assert surf.metadata["roughness"] == "thin-plate"
    g = np.linspace(0, 1, 11)
    (x0, y0), (sx, sy) = surf.metadata["xy_frame"]["origin"], surf.metadata["xy_frame"]["span"]
    X, Y = (a.ravel() for a in np.meshgrid(x0 + sx * g, y0 + sy * g))
    assert np.max(np.abs(surf.at_xy(X, Y)[:, 2] - (1 + 2 * X - 3 * Y))) < 1e-8


def test_fit_on_a_tensor_model_reports_the_energy():
    s, t, z = cloud(n=600)
    net = fn.simplify(fn.models.tensor_product_surface(7, 7))
    spline = BSpline(8, domain=(0, 1))
    fitted = fn.fit(net, data={"s": s, "t": t, "P": z}, bases={"f": spline, "f*": spline}, penalty="gcv")
    diag = fitted.diagnostics
    assert diag["roughness"] == "thin-plate-3" and set(diag["roughness_gcv"]) == {"thin-plate", "thin-plate-3"}
    forced = fn.fit(net, data={"s": s, "t": t, "P": z}, bases={"f": spline, "f*": spline}, penalty="gcv",
                    roughness="thin-plate")
    assert forced.diagnostics["roughness"] == "thin-plate" and "roughness_gcv" not in forced.diagnostics


def test_streamed_auto_matches_memory_and_survives_json(tmp_path):
    s, t, z = cloud(n=1500)
    path = tmp_path / "pts.npy"
    np.save(path, np.c_[s, t, z])
    streamed = fit_surface_streamed(np.load(path, mmap_mode="r"), params="xy", size=8, smoothing="gcv",
                                    chunk_rows=400)
    memory = fit_surface(np.c_[s, t, z], params="xy", size=8, smoothing="gcv")
    assert streamed.metadata["roughness"] == memory.metadata["roughness"]
    np.testing.assert_allclose(streamed.control_points, memory.control_points, atol=1e-8)
    again = BSplineSurface.from_json(memory.to_json())
    assert again.metadata["roughness_gcv"] == memory.metadata["roughness_gcv"]


def test_the_cli_and_the_picture_say_what_gcv_compared(tmp_path, capsys):
    s, t, z = cloud(n=600)
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.c_[s, t, z], delimiter=",")
    assert main(["fit-surface", str(path), "--size", "8x8", "--params", "xy", "--smoothing", "gcv"]) == 0
    out = capsys.readouterr().out
    assert "smoothing: thin-plate-3 weight" in out
    assert "energy chosen by GCV score: thin-plate " in out and ", thin-plate-3 " in out
    surf = fit_surface(np.c_[s, t, z], params="xy", size=8, smoothing="gcv")
    labels = [line.get_label() for line in plot_gcv(surf).axes[0].lines]
    assert "GCV score, thin-plate-3" in labels and "best score of thin-plate (not chosen)" in labels


def test_a_gcv_weight_too_small_to_trust_is_raised_to_the_first_that_solves():
    # noise-free heights on a circle: the spline interpolates them at every tiny weight (GCV
    # about 0 there), and the tiniest leaves the system too ill-conditioned to trust
    th = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    x, y = 0.5 + 0.4 * np.cos(th), 0.5 + 0.4 * np.sin(th)
    z = 1 + x - 2 * y + 0.1 * np.cos(3 * th)
    with pytest.warns(fn.SmoothingWeightWarning, match="the smallest searched weight above it that solves"):
        surf = fit_surface(np.c_[x, y, z], params="xy", size=6, smoothing="gcv")
    meta = surf.metadata
    assert meta["roughness"] == "thin-plate" and meta["roughness_gcv"]["thin-plate-3"] is None
    searched = np.asarray(meta["gcv_curve"]["weights"])
    assert meta["smoothing"] in searched  # a searched weight, the first above GCV's that solves
    assert meta["gcv_weight"] < meta["smoothing"]  # GCV's own, kept in the metadata
    assert meta["rms_error"] < 1e-6  # the points are still (nearly) interpolated
    # a fixed weight at that value gives the same surface, without a warning
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = fit_surface(np.c_[x, y, z], params="xy", size=6, smoothing=meta["smoothing"])
    np.testing.assert_allclose(again.control_points, surf.control_points, atol=1e-10)


def _circle(seed, n=300):
    th = np.random.default_rng(seed).random(n) * 2 * np.pi
    return 0.5 + 0.4 * np.cos(th), 0.5 + 0.4 * np.sin(th)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_raised_weight_is_searched_as_far_as_needed_and_scored_where_used(seed, tmp_path, capsys):
    cx, cy = _circle(seed)
    with pytest.warns(fn.SmoothingWeightWarning) as caught:
        surf = fit_surface(np.c_[cx, cy, np.sin(3 * cx)], params=(cx, cy), size=8, smoothing="gcv")
    assert caught[0].filename == __file__  # the warning points at the user's call
    meta = surf.metadata
    assert meta["rms_error"] < 1e-6
    assert meta["roughness_gcv"][meta["roughness"]] == meta["gcv"]  # the score of the weight used
    assert meta["roughness_gcv"]["thin-plate-3"] is None  # a circle fixes no quadratic
    path = tmp_path / "circle.csv"
    np.savetxt(path, np.c_[cx, cy, np.sin(3 * cx)], delimiter=",")
    assert main(["fit-surface", str(path), "--size", "8x8", "--params", "xy", "--smoothing", "gcv"]) == 0
    captured = capsys.readouterr()
    assert "(chosen by GCV, raised from GCV's " in captured.out
    err = captured.err
    assert err.startswith("funcnets: warning: The smoothing weight GCV chose") and err.count("\n") == 1


@pytest.mark.parametrize("z", [lambda x, y: np.full_like(x, 5.0), lambda x, y: 1 + 2 * x - 3 * y,
                               lambda x, y: 1e6 * (1 + 2 * x - 3 * y)], ids=["constant", "plane", "plane x 1e6"])
def test_exact_data_in_both_null_spaces_keep_the_thin_plate_energy(z):
    for seed in (1, 3):
        x, y = np.random.default_rng(seed).random((2, 400))
        surf = fit_surface(np.c_[x, y, z(x, y)], params="xy", size=8, smoothing="gcv")
        assert surf.metadata["roughness"] == "thin-plate"  # a tie within rounding goes to order 2
        scale = max(1.0, float(np.max(np.abs(z(x, y)))))
        assert np.max(np.abs(surf.at_xy(x, y)[:, 2] - z(x, y))) < 1e-8 * scale


@pytest.mark.parametrize("params", ["xy", "plane"])
def test_map_coordinates_give_the_fit_of_the_same_cloud_at_the_origin(params, tmp_path):
    # UTM-like offsets: GCV must score the surface, not the rounding of the offsets
    rng = np.random.default_rng(0)
    x, y = rng.random((2, 1500))
    z = np.sin(3 * x) * np.cos(2 * y) + 0.05 * rng.standard_normal(1500)
    offset = np.array([500000.0, 4e6, 300.0])
    near = fit_surface(np.c_[1000 * x, 1000 * y, z], params=params, size=8, smoothing="gcv")
    far = fit_surface(np.c_[1000 * x, 1000 * y, z] + offset, params=params, size=8, smoothing="gcv")
    for key in ("roughness", "roughness_gcv"):
        assert far.metadata[key] == pytest.approx(near.metadata[key], rel=1e-6) if key != "roughness" \
            else far.metadata[key] == near.metadata[key]
    # the GCV minimum is flat: rounding in the plane's foot points moves the weight a little
    assert far.metadata["smoothing"] == pytest.approx(near.metadata["smoothing"], rel=1e-2)
    for key in ("edf", "rms_error"):
        assert far.metadata[key] == pytest.approx(near.metadata[key], rel=1e-3)
    if params == "xy":  # the same frame: the same control net, moved (the plane's axes may turn)
        np.testing.assert_allclose(far.control_points - offset, near.control_points, atol=1e-5)
    path = tmp_path / "far.npy"
    np.save(path, np.c_[1000 * x, 1000 * y, z] + offset)
    streamed = fit_surface_streamed(np.load(path, mmap_mode="r"), params=params, size=8, smoothing="gcv",
                                    chunk_rows=400)
    assert streamed.metadata["roughness"] == far.metadata["roughness"]
    assert streamed.metadata["smoothing"] == pytest.approx(far.metadata["smoothing"], rel=1e-2)
    assert streamed.metadata["edf"] == pytest.approx(far.metadata["edf"], rel=1e-3)
    if params == "xy":
        np.testing.assert_allclose(streamed.control_points, far.control_points, atol=1e-3)


def test_the_cli_refuses_a_roughness_without_smoothing(tmp_path, capsys):
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.random.default_rng(0).random((100, 3)), delimiter=",")
    assert main(["fit-surface", str(path), "--size", "4x4", "--roughness", "thin-plate-3"]) == 2
    err = capsys.readouterr().err
    assert "--roughness thin-plate-3 chooses the energy that --smoothing weighs" in err
    assert main(["fit-surface", str(path), "--size", "4x4"]) == 0  # the default roughness says nothing


def test_the_energy_chosen_does_not_depend_on_the_extent_of_the_cloud():
    rng = np.random.default_rng(0)
    u, v = rng.random((2, 3000))
    z = 300 + 40 * np.sin(3 * u) * np.cos(2 * v) + 0.5 * rng.standard_normal(3000)
    metas = [fit_surface(np.c_[span * u, span * v, z], params="xy", size=12, smoothing="gcv").metadata
             for span in (1.0, 3e3, 3e4)]
    assert {m["roughness"] for m in metas} == {"thin-plate-3"}  # the 1 % gap is not a tie
    for m in metas[1:]:  # the flat minimum moves a little with the rounding of the x, y columns
        assert m["smoothing"] == pytest.approx(metas[0]["smoothing"], rel=2e-2)
        assert m["edf"] == pytest.approx(metas[0]["edf"], rel=1e-2)
