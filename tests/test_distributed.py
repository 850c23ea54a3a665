"""Fits on a Dask cluster (funcnets.learn.distributed) equal the in-memory fits.

A LocalCluster of 2 worker processes is started by the tests; the data are
generated on the workers (dask.array random), so the client holds them only
to compute the in-memory oracle.
"""

import numpy as np
import pytest

distributed = pytest.importorskip("dask.distributed", reason="dask[distributed] is not installed")
da = pytest.importorskip("dask.array", reason="dask is not installed")

import funcnets as fn  # noqa: E402
from funcnets import bases  # noqa: E402
from funcnets.errors import SingularSystemError  # noqa: E402
from funcnets.learn.distributed import DaskSource, fit_distributed, npy_array  # noqa: E402
from funcnets.surface.stream import fit_surface_streamed  # noqa: E402

TOL = 1e-9


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  memory_limit="1GiB", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def _gathered(lazy):
    """The in-memory oracle's copy (arrays a distributed client returns may be unaligned)."""
    return np.array(lazy.compute())


def _close(a, b, tol=TOL):
    assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= tol * max(1.0, np.max(np.abs(b)))


def test_surface_of_4e5_scattered_points(client):
    rng = da.random.default_rng(11)
    n = 400_000
    st = rng.random((n, 2), chunks=(50_000, 2))
    s, t = st[:, 0], st[:, 1]
    z = da.sin(3 * s) * da.cos(2 * t) + 0.01 * rng.standard_normal(n, chunks=50_000)
    points = da.stack([s, t, z], axis=1)
    surf = fit_surface_streamed(points, params=(s, t), size=(20, 20), client=client)
    S, T, X = _gathered(s), _gathered(t), _gathered(points)
    direct = fn.surface.fit_surface(X, params=(S, T), size=(20, 20))
    _close(surf.control_points, direct.control_points)
    assert surf.metadata["n_points"] == n
    assert surf.metadata["rms_error"] == pytest.approx(direct.metadata["rms_error"], rel=1e-9)


def test_user_built_network(client):
    net = fn.Network("mine")
    x, y = net.inputs("x", "y")
    g, h = net.function("g"), net.function("h")
    net.output("z", net.neuron(fn.SUM, net.neuron(fn.PRODUCT, net.neuron(g, x), y), net.neuron(h, y)))
    rng = da.random.default_rng(3)
    xs, ys = rng.random(60_000, chunks=15_000), rng.random(60_000, chunks=15_000)
    zs = (1 + xs**2) * ys + ys**3 + 0.01 * rng.standard_normal(60_000, chunks=15_000)
    w = rng.uniform(0.5, 1.5, 60_000, chunks=15_000)
    lazy = {"x": xs, "y": ys, "z": zs}
    fitted = fit_distributed(net, lazy, bases.Polynomial(3), constraints=["g(0) - 1"], weights=w,
                             client=client)
    data = {k: _gathered(v) for k, v in lazy.items()}
    direct = fn.fit(net, data, bases.Polynomial(3), constraints=["g(0) - 1"], weights=_gathered(w))
    for name in ("g", "h"):
        _close(fitted.coefficients(name), direct.coefficients(name))
    assert fitted.diagnostics["n_chunks"] == 4
    assert fitted.training_errors["z"]["rmse"] == pytest.approx(direct.training_errors["z"]["rmse"], rel=1e-9)
    # fn.fit takes the same dask arrays and runs on the current scheduler (this client)
    again = fn.fit(net, lazy, bases.Polynomial(3), constraints=["g(0) - 1"])
    unweighted = fn.fit(net, data, bases.Polynomial(3), constraints=["g(0) - 1"])
    _close(again.coefficients("g"), unweighted.coefficients("g"))
    # no constraint: the general Step 4 fixes the gauge (g -> g + c, h -> h - c y) as in memory
    free = fit_distributed(net, lazy, bases.Polynomial(3), weights=w, client=client)
    assert len(free._form.general_constraints) == 1
    inputs = {k: data[k] for k in ("x", "y")}
    np.testing.assert_allclose(free.predict(**inputs), direct.predict(**inputs), atol=1e-8)


def test_chunk_files_and_foot_points_on_the_cluster(client, tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (8000, 2))
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    saddle = np.c_[xy, 0.3 * (xy[:, 0] ** 2 - xy[:, 1] ** 2)] @ Q.T
    paths = []
    for k in range(4):
        paths.append(str(tmp_path / f"part{k}.npy"))
        np.save(paths[-1], saddle[k * 2000:(k + 1) * 2000])
    points = npy_array(paths, chunk_rows=1000)
    assert points.numblocks == (8, 1)
    surf = fit_surface_streamed(points, size=(5, 5), client=client)
    direct = fn.surface.fit_surface(saddle, size=(5, 5))
    assert surf.metadata["parameterization"] == "plane+foot-point(4)"
    diffs = [np.abs(direct.control_points - surf.control_points[::a, ::b]).max()
             for a in (1, -1) for b in (1, -1)]
    assert min(diffs) < 1e-9


def test_partial_sums_are_small(client):
    arr = da.ones((10_000, 3), chunks=(1000, 3))
    source = DaskSource({"X": arr}, client=client)
    total = source.reduce(_column_sums)
    assert total.shape == (3,) and float(total[0]) == 10_000.0


def _column_sums(chunk):
    return chunk["X"].sum(axis=0)


def test_cli_fits_chunk_files_on_a_scheduler(client, tmp_path, capsys):
    from funcnets.cli import main

    rng = np.random.default_rng(5)
    xy = rng.random((20_000, 2))
    cloud = np.c_[xy, np.sin(3 * xy[:, 0]) * xy[:, 1]]
    for k in range(4):
        np.save(tmp_path / f"part{k}.npy", cloud[k * 5000:(k + 1) * 5000])
    address = client.scheduler.address
    out = tmp_path / "surface.json"
    assert main(["fit-surface", str(tmp_path), "--params", "xy", "--size", "7x6", "--scheduler", address,
                 "-o", str(out)]) == 0
    assert "20000 points, 7 x 6 control points" in capsys.readouterr().out
    direct = fn.surface.fit_surface(cloud, params="xy", size=(7, 6))
    _close(fn.surface.BSplineSurface.from_json(out).control_points, direct.control_points)
    assert main(["fit-surface", str(tmp_path / "part0.npy"), "--size", "4x4", "--workers", "0"]) == 2
    assert "positive integer" in capsys.readouterr().err


class _Bars:
    """A stand-in for funcnets' progress bars that records what each pass showed."""

    def __init__(self):
        self.bars = []

    def __call__(self, iterable, total=None, desc=None, enabled=True):
        bar = _Bar(iterable, total, desc)
        self.bars.append(bar)
        return bar


class _Bar:
    def __init__(self, iterable, total, desc):
        self.iterable, self.total, self.desc, self.steps = iterable, total, desc, 0

    def __iter__(self):
        for item in self.iterable:
            self.steps += 1
            yield item

    def update(self, k):
        self.steps += k

    def close(self):
        pass


def _additive_lazy(seed):
    rng = da.random.default_rng(seed)
    x1, x2 = rng.random(8000, chunks=2000), rng.random(8000, chunks=2000)
    return {"x_1": x1, "x_2": x2, "z": da.exp(x1) + x2**2}


@pytest.mark.parametrize("where", ["cluster", "local threads"])
def test_every_pass_shows_a_progress_bar_over_the_blocks(client, monkeypatch, where):
    import dask

    from funcnets.learn.sources import blocks as module  # the Dask source's passes

    bars = _Bars()
    monkeypatch.setattr(module, "progress", bars)
    options = {"constraints": ["f_2(0)"]}
    if where == "cluster":
        fitted = fit_distributed(fn.models.additive(2), _additive_lazy(5), bases.Polynomial(4),
                                 client=client, **options)
    else:
        monkeypatch.setattr(module, "_default_client", lambda: None)
        with dask.config.set(scheduler="threads"):
            fitted = fit_distributed(fn.models.additive(2), _additive_lazy(5), bases.Polynomial(4), **options)
    assert fitted.diagnostics["n_chunks"] == 4
    assert len(bars.bars) >= 2  # the scan and the normal equations at least
    assert all(bar.total == 4 and bar.steps == 4 and bar.desc for bar in bars.bars)


@pytest.mark.parametrize("penalty", [None, 1e-3], ids=["no penalty", "fixed weight"])
def test_in_memory_chunked_and_dask_fits_agree_to_1e_10(client, penalty):
    """One data path: the same problem in memory (one chunk), as a list of chunks and as dask
    blocks gives the same coefficients to 1e-10, on the general path and on the tensor path."""
    rng = da.random.default_rng(21)
    n = 24_000
    x, y = rng.random(n, chunks=6_000), rng.random(n, chunks=6_000)
    w = rng.uniform(0.5, 2.0, n, chunks=6_000)
    cases = [
        (fn.simplify(fn.models.additive(2)), {"x_1": x, "x_2": y, "z": da.sin(3 * x) + y ** 2},
         bases.BSpline(8, domain=(0, 1)), ("f_1", "f_2")),
        (fn.models.tensor_product_surface(5, 4), {"s": x, "t": y, "P": da.sin(3 * x) * da.cos(2 * y)},
         {"f": bases.BSpline(6, domain=(0, 1)), "f*": bases.BSpline(5, domain=(0, 1))}, ("P",)),
    ]
    for net, lazy, basis, names in cases:
        if penalty is not None and "P" in names:
            options = {"penalty": penalty, "roughness": "thin-plate"}
        else:
            options = {} if penalty is None else {"penalty": penalty}
        data = {k: _gathered(v) for k, v in lazy.items()}
        weights = _gathered(w)
        direct = fn.fit(net, data, basis, weights=weights, **options)
        cuts = range(0, n + 1, 6_000)
        chunks = [{k: v[a:b] for k, v in data.items()} for a, b in zip(cuts, cuts[1:])]
        listed = fn.fit(net, chunks, basis, weights=[weights[a:b] for a, b in zip(cuts, cuts[1:])], **options)
        blocks = fn.fit(net, lazy, basis, weights=w, **options)
        for name in names:
            _close(listed.coefficients(name), direct.coefficients(name), 1e-10)
            _close(blocks.coefficients(name), direct.coefficients(name), 1e-10)
