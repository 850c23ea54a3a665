"""Streamed fits (funcnets.learn.chunked, funcnets.surface.stream) equal the in-memory fits.

Chunked equals in-memory to 1e-10 for scattered surfaces, user-built networks,
weights and penalties; singular systems and bad data raise the in-memory errors;
the command line memory-maps .npy input and reads folders of .npy chunks.
"""

import re

import numpy as np
import pytest

import funcnets as fn
from funcnets import bases
from funcnets.cli import main
from funcnets.errors import BasisError, DataError, FileFormatError, ParameterError, SingularSystemError
from funcnets.files import open_points
from funcnets.learn.chunked import ArraySource, fit_streamed, is_streamed
from funcnets.learn.tensor import solve_tensor_lstsq
from funcnets.surface.api import surface_network
from funcnets.surface.knots import uniform_knots
from funcnets.surface.stream import fit_surface_streamed, point_chunks

TOL = 1e-10


def _surface_bases(M, N, degree=3):
    return {"f": bases.BSpline(M, degree, knots=uniform_knots(M, degree), domain=(0.0, 1.0)),
            "f*": bases.BSpline(N, degree, knots=uniform_knots(N, degree), domain=(0.0, 1.0))}


def _memmap(tmp_path, name, array):
    path = tmp_path / f"{name}.npy"
    np.save(path, array)
    return np.load(path, mmap_mode="r")


@pytest.fixture
def scattered():
    rng = np.random.default_rng(7)
    n = 30_000
    s, t = rng.random(n), rng.random(n)
    P = np.c_[s, t, np.sin(3 * s) * np.cos(2 * t) + 0.01 * rng.standard_normal(n)]
    return {"s": s, "t": t, "P": P}, rng.uniform(0.5, 2.0, n)


def _user_network():
    net = fn.Network("mine")
    x, y = net.inputs("x", "y")
    g, h = net.function("g"), net.function("h")
    net.output("z", net.neuron(fn.SUM, net.neuron(fn.PRODUCT, net.neuron(g, x), y), net.neuron(h, y)))
    return net


@pytest.fixture
def user_data():
    rng = np.random.default_rng(1)
    x, y = rng.random(5000), rng.random(5000)
    return {"x": x, "y": y, "z": (1 + x**2) * y + y**3 + 0.01 * rng.standard_normal(5000)}


def _close(a, b, tol=TOL):
    assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= tol * max(1.0, np.max(np.abs(b)))


def _masked(message):
    """An error message with its numbers blanked (condition numbers and ranks differ by solver)."""
    return re.sub(r"\d+(\.\d+)?(e[+-]?\d+)?|inf", "#", message)


# ------------------------------------------------------------------- the tensor path
@pytest.mark.parametrize("weighted", [False, True])
def test_scattered_surface_chunked_equals_in_memory(tmp_path, scattered, weighted):
    data, w = scattered
    weights = w if weighted else None
    net, family = surface_network(9, 7), _surface_bases(9, 7)
    direct = fn.fit(net, data, family, weights=weights)
    mapped = {k: _memmap(tmp_path, k, v) for k, v in data.items()}
    streamed = fit_streamed(net, mapped, family, weights=weights, chunk_rows=4096)
    assert streamed.diagnostics["n_chunks"] == 8
    _close(streamed.coefficients("P"), direct.coefficients("P"))
    assert streamed.diagnostics["condition"] == pytest.approx(direct.diagnostics["condition"], rel=1e-8)
    _close(streamed.diagnostics["rss"][2], direct.diagnostics["rss"][2], 1e-8)
    for key, value in direct.training_errors["P"].items():
        assert streamed.training_errors["P"][key] == pytest.approx(value, rel=1e-9)


def test_chunk_lists_and_functions_equal_in_memory(scattered):
    data, w = scattered
    net, family = surface_network(6, 6), _surface_bases(6, 6)
    direct = fn.fit(net, data, family, weights=w)
    cuts = [0, 1000, 12_345, 30_000]
    chunks = [{k: v[a:b] for k, v in data.items()} for a, b in zip(cuts, cuts[1:])]
    weights = [w[a:b] for a, b in zip(cuts, cuts[1:])]
    as_list = fit_streamed(net, chunks, family, weights=weights)
    as_function = fit_streamed(net, lambda: iter(chunks), family, weights=lambda: iter(weights))
    _close(as_list.coefficients("P"), direct.coefficients("P"))
    _close(as_function.coefficients("P"), direct.coefficients("P"))


def test_fit_surface_on_a_memory_mapped_file(tmp_path):
    rng = np.random.default_rng(2)
    xy = rng.random((40_000, 2)) * [3.0, 2.0] + [1.0, -1.0]
    cloud = np.c_[xy, np.sin(xy[:, 0]) * xy[:, 1]]
    points = _memmap(tmp_path, "cloud", cloud)
    st = (cloud[:, :2] - cloud[:, :2].min(axis=0)) / np.ptp(cloud[:, :2], axis=0)
    direct = fn.surface.fit_surface(cloud, params=(st[:, 0], st[:, 1]), size=(10, 8))
    by_xy = fit_surface_streamed(points, params="xy", size=(10, 8), chunk_rows=5000)
    given = fit_surface_streamed(points, params=(_memmap(tmp_path, "s", st[:, 0]),
                                                 _memmap(tmp_path, "t", st[:, 1])),
                                 size=(10, 8), chunk_rows=7000)
    for surf in (by_xy, given):
        _close(surf.control_points, direct.control_points)
        assert surf.metadata["rms_error"] == pytest.approx(direct.metadata["rms_error"], rel=1e-9)
        assert surf.metadata["n_points"] == 40_000
    in_memory = fn.surface.fit_surface(cloud, params="xy", size=(10, 8))
    for key in ("origin", "span"):
        assert by_xy.metadata["xy_frame"][key] == pytest.approx(in_memory.metadata["xy_frame"][key])
    _close(by_xy.at_xy([2.5, 3.0], [0.0, 0.5]), in_memory.at_xy([2.5, 3.0], [0.0, 0.5]))
    assert by_xy.parameters is None and by_xy.residuals is None  # n-sized: not kept


def test_plane_parameters_and_foot_points_stream(tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (6000, 2))
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    saddle = np.c_[xy, 0.3 * (xy[:, 0] ** 2 - xy[:, 1] ** 2)] @ Q.T
    direct = fn.surface.fit_surface(saddle, size=(5, 5))
    streamed = fit_surface_streamed(_memmap(tmp_path, "saddle", saddle), size=(5, 5), chunk_rows=1000)
    assert streamed.metadata["parameterization"] == "plane+foot-point(4)"
    # the plane's axes have one sign convention (the SVD and the scatter's eigenvectors agree)
    assert np.abs(direct.control_points - streamed.control_points).max() < 1e-9
    assert streamed.metadata["rms_error"] == pytest.approx(direct.metadata["rms_error"], rel=1e-6, abs=1e-12)


def test_point_chunks_of_several_files(tmp_path):
    rng = np.random.default_rng(4)
    s, t = rng.random(9000), rng.random(9000)
    z = np.cos(2 * s) * t
    direct = fn.surface.fit_surface(z, params=(s, t), size=(6, 6))
    files = [_memmap(tmp_path, f"z{k}", z[k * 3000:(k + 1) * 3000]) for k in range(3)]
    params = [_memmap(tmp_path, f"st{k}", np.c_[s, t][k * 3000:(k + 1) * 3000]) for k in range(3)]
    surf = fit_surface_streamed(point_chunks(files, 1000),
                                params=(lambda: (p[:, 0] for p in point_chunks(params, 1000)()),
                                        lambda: (p[:, 1] for p in point_chunks(params, 1000)())),
                                size=(6, 6))
    _close(surf.control_points, direct.control_points)


# ------------------------------------------------------------------ the general path
def test_user_network_chunked_equals_in_memory(tmp_path, user_data):
    net = _user_network()
    direct = fn.fit(net, user_data, bases.Polynomial(3), constraints=["g(0) - 1"])
    mapped = {k: _memmap(tmp_path, k, v) for k, v in user_data.items()}
    streamed = fit_streamed(net, mapped, bases.Polynomial(3), constraints=["g(0) - 1"], chunk_rows=700)
    for name in ("g", "h"):
        _close(streamed.coefficients(name), direct.coefficients(name))
    for key, value in direct.training_errors["z"].items():
        assert streamed.training_errors["z"][key] == pytest.approx(value, rel=1e-9)
    assert streamed.diagnostics["rank"] == direct.diagnostics["rank"]
    x = np.linspace(0, 1, 5)
    _close(streamed.predict(x=x, y=x), direct.predict(x=x, y=x))


def test_weights_and_penalty_stream(user_data):
    net = fn.simplify(fn.models.additive(2))
    rng = np.random.default_rng(5)
    data = {"x_1": user_data["x"], "x_2": user_data["y"], "z": user_data["z"]}
    w = rng.uniform(0.1, 3.0, 5000)
    spline = bases.BSpline(8)
    for options in ({"weights": w}, {"weights": w, "penalty": 1e-3}, {"penalty": "gcv"}):
        direct = fn.fit(net, data, spline, **options)
        streamed = fit_streamed(net, ArraySource(data, options.get("weights"), chunk_rows=999), spline,
                                **{k: v for k, v in options.items() if k != "weights"})
        for name in ("f_1", "f_2"):
            _close(streamed.coefficients(name), direct.coefficients(name), 1e-9)
        if options.get("penalty") == "gcv":
            assert streamed.diagnostics["penalty"] == pytest.approx(direct.diagnostics["penalty"], rel=1e-6)


def test_implicit_outputs_report_prediction_errors():
    net = fn.simplify(fn.models.associative())
    rng = np.random.default_rng(0)
    x, y, w = rng.uniform(0.1, 1.0, (3, 2000))
    data = {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}
    direct = fn.fit(net, data, bases.Polynomial(3), constraints={"x_0": 0.5})
    chunks = [{k: v[i:i + 500] for k, v in data.items()} for i in range(0, 2000, 500)]
    streamed = fit_streamed(net, chunks, bases.Polynomial(3), constraints={"x_0": 0.5})
    _close(streamed.coefficients("f"), direct.coefficients("f"))
    assert streamed.training_errors.keys() == direct.training_errors.keys()
    for name, errors in direct.training_errors.items():
        for key, value in errors.items():
            assert streamed.training_errors[name][key] == pytest.approx(value, rel=1e-6, abs=1e-12)


# ---------------------------------------------------------------- errors, as in memory
def test_singular_general_system_gives_the_same_error(user_data):
    net = _user_network()
    user_data = {**user_data, "y": user_data["x"]}  # y = x: g + p, h - p x fit alike for many p (g = c x here)
    with pytest.raises(SingularSystemError) as direct:
        fn.fit(net, user_data, {"g": bases.Polynomial(1), "h": bases.Polynomial(3)}, constraints=["g(0) - 1"])
    chunks = [{k: v[i:i + 1000] for k, v in user_data.items()} for i in range(0, 5000, 1000)]
    with pytest.raises(SingularSystemError) as streamed:
        fit_streamed(net, chunks, {"g": bases.Polynomial(1), "h": bases.Polynomial(3)},
                     constraints=["g(0) - 1"])
    assert _masked(str(streamed.value)) == _masked(str(direct.value))
    assert "Step 4" not in str(streamed.value) or "Step 4" in str(direct.value)


def test_empty_knot_span_gives_the_same_basis_error(scattered):
    data, _ = scattered
    keep = (data["s"] < 0.16) | (data["s"] > 0.84)  # basis function 4 of s sees no data
    data = {k: v[keep] for k, v in data.items()}
    net, family = surface_network(9, 7), _surface_bases(9, 7)
    with pytest.raises(BasisError) as direct:
        fn.fit(net, data, family)
    chunks = [{k: v[i:i + 5000] for k, v in data.items()} for i in range(0, len(data["s"]), 5000)]
    with pytest.raises(BasisError) as streamed:
        fit_streamed(net, chunks, family)
    assert str(streamed.value) == str(direct.value)


def test_starved_tensor_cell_gives_the_tensor_solver_error(scattered):
    data, _ = scattered
    corner = (data["s"] > 0.74) & (data["t"] > 0.74)  # under the corner function (8, 6) only
    data = {k: v[~corner] for k, v in data.items()}
    net, family = surface_network(9, 7), _surface_bases(9, 7)
    Bs, Bt = (family[f].design_matrix(data[v]) for f, v in (("f", "s"), ("f*", "t")))
    with pytest.raises(SingularSystemError) as direct:
        solve_tensor_lstsq(Bs, Bt, data["P"])
    with pytest.raises(SingularSystemError) as streamed:
        fit_streamed(net, data, family, chunk_rows=3000)
    assert str(streamed.value) == str(direct.value)


def test_non_finite_data_give_the_same_error(user_data):
    bad = dict(user_data, x=user_data["x"].copy())
    bad["x"][[3, 4000]] = np.nan
    with pytest.raises(DataError) as direct:
        fn.fit(_user_network(), bad, bases.Polynomial(3), constraints=["g(0) - 1"])
    with pytest.raises(DataError) as streamed:
        fit_streamed(_user_network(), ArraySource(bad, chunk_rows=1000), bases.Polynomial(3),
                     constraints=["g(0) - 1"])
    assert str(streamed.value) == str(direct.value)


def test_streamed_input_refusals(user_data):
    chunks = [user_data]
    with pytest.raises(DataError, match="generator can be read only once"):
        fit_streamed(_user_network(), (c for c in chunks), bases.Polynomial(3))
    with pytest.raises(ParameterError, match="'lstsq' for streamed data"):
        fit_streamed(_user_network(), chunks, bases.Polynomial(3), method="minimax")
    with pytest.raises(ParameterError, match="quantiles"):
        fit_streamed(_user_network(), chunks, bases.BSpline(6, knots="quantile"))
    with pytest.raises(DataError, match="Missing: \\['z'\\]"):
        fit_streamed(_user_network(), [{"x": user_data["x"], "y": user_data["y"]}], bases.Polynomial(3))
    with pytest.raises(ParameterError, match="'averaging'"):
        fit_surface_streamed(lambda: [np.zeros((10, 3))], size=4, knots="averaging")


def test_memory_mapped_minimax_is_fitted_in_memory(tmp_path, user_data):
    mapped = {k: _memmap(tmp_path, k, v) for k, v in user_data.items()}
    assert is_streamed(mapped) and not is_streamed(user_data)
    direct = fn.fit(_user_network(), user_data, bases.Polynomial(2), method="minimax",
                    constraints=["g(0) - 1"])
    fallback = fit_streamed(_user_network(), mapped, bases.Polynomial(2), method="minimax",
                            constraints=["g(0) - 1"])
    _close(fallback.coefficients("g"), direct.coefficients("g"))


# --------------------------------------------------------------------- the hooks
def test_fit_and_fit_surface_accept_memory_mapped_input(tmp_path, user_data):
    mapped = {k: _memmap(tmp_path, k, v) for k, v in user_data.items()}
    fitted = fn.fit(_user_network(), mapped, bases.Polynomial(3), constraints=["g(0) - 1"])
    assert fitted.diagnostics["streamed"] is True
    z = _memmap(tmp_path, "heights", user_data["z"])
    surf = fn.surface.fit_surface(z, params=(mapped["x"], mapped["y"]), size=(5, 5))
    direct = fn.surface.fit_surface(user_data["z"], params=(user_data["x"], user_data["y"]), size=(5, 5))
    _close(surf.control_points, direct.control_points)


# ------------------------------------------------------------------ the command line
def _cloud(n, seed=0):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2))
    return np.c_[xy, np.sin(3 * xy[:, 0]) * xy[:, 1]]


def test_cli_memory_maps_npy_and_reads_chunk_folders(tmp_path, capsys):
    cloud = _cloud(20_000)
    np.save(tmp_path / "cloud.npy", cloud)
    np.savetxt(tmp_path / "cloud.csv", cloud, delimiter=",")
    (tmp_path / "parts").mkdir()
    for k in range(4):
        np.save(tmp_path / "parts" / f"part{k}.npy", cloud[k * 5000:(k + 1) * 5000])
    outputs = {}
    for name in ("cloud.csv", "cloud.npy", "parts", str(tmp_path / "parts" / "part*.npy")):
        path = tmp_path / name
        out = tmp_path / f"{path.stem.replace('*', '')}.json"
        assert main(["fit-surface", str(path), "--size", "8x7", "--params", "xy", "-o", str(out)]) == 0
        outputs[name] = fn.surface.BSplineSurface.from_json(out)
        assert "20000 points, 8 x 7 control points" in capsys.readouterr().out
    reference = outputs.pop("cloud.csv").control_points
    for surf in outputs.values():
        _close(surf.control_points, reference)


def test_cli_reports_bad_npy_chunks(tmp_path, capsys):
    bad = _cloud(100)
    bad[42, 1] = np.inf
    np.save(tmp_path / "bad.npy", bad)
    assert main(["fit-surface", str(tmp_path / "bad.npy"), "--size", "4x4"]) == 2
    assert "bad.npy, row 42: column 1 is inf" in capsys.readouterr().err
    assert main(["fit-surface", str(tmp_path / "none*.npy"), "--size", "4x4"]) == 2
    assert "No .npy files" in capsys.readouterr().err
    np.save(tmp_path / "flat.npy", _cloud(100)[:, :2])
    assert main(["fit-surface", str(tmp_path / "flat.npy"), "--size", "4x4", "--params", "xy"]) == 2
    assert "needs x y z points" in capsys.readouterr().err
    with pytest.raises(FileFormatError, match="not a NumPy .npy file"):
        (tmp_path / "fake.npy").write_text("x,y,z\n")
        open_points(tmp_path / "fake.npy")


# a GCV weight is the minimum of a flat curve: summing the normal equations in another order moves it
@pytest.mark.parametrize("penalty, tol", [(1e-6, 1e-9), ("gcv", 1e-5)])
def test_penalized_surface_streams(scattered, penalty, tol):
    data, w = scattered
    net, family = surface_network(12, 12), _surface_bases(12, 12)
    direct = fn.fit(net, data, family, weights=w, penalty=penalty)
    streamed = fit_streamed(net, data, family, weights=w, penalty=penalty, chunk_rows=5000)
    _close(streamed.coefficients("P"), direct.coefficients("P"), tol)
    assert streamed.diagnostics["solver"] == direct.diagnostics["solver"]
    assert streamed.diagnostics["penalty"] == pytest.approx(direct.diagnostics["penalty"], rel=100 * tol)


def test_streaming_needs_no_dask(monkeypatch, user_data):
    from funcnets.learn.distributed import require_dask

    for name in ("dask", "dask.array", "dask.distributed"):
        monkeypatch.setitem(__import__("sys").modules, name, None)  # "import dask" now fails
    chunks = [{k: v[i:i + 2500] for k, v in user_data.items()} for i in (0, 2500)]
    fitted = fit_streamed(_user_network(), chunks, bases.Polynomial(3), constraints=["g(0) - 1"])
    assert fitted.diagnostics["n_chunks"] == 2
    with pytest.raises(ParameterError, match=r"pip install 'funcnets\[distributed\]'"):
        require_dask()
