"""``funcnets fit`` and ``funcnets predict``: a network file and a CSV file in, a fitted network and
predictions out; every bad input is a one-line error (status 2, or 1 for files that cannot be written)."""

import json

import numpy as np
import pytest

import funcnets as fn
from funcnets.cli import main
from funcnets.cli.fit_cmd import DEFAULT_BASIS, parse_bases
from funcnets.files import atomic_write


def write_csv(path, columns):
    names = list(columns)
    rows = zip(*(columns[n] for n in names))
    atomic_write(path, ",".join(names) + "\n" + "".join(",".join(repr(float(v)) for v in row) + "\n"
                                                         for row in rows))


def read_csv(path):
    lines = path.read_text().splitlines()
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {name: values[:, j] for j, name in enumerate(lines[0].split(","))}


@pytest.fixture
def additive(tmp_path, monkeypatch):
    """add.json (fn.models.additive(2)), train.csv and test.csv of z = x_1**2 + 3 x_2, in tmp_path."""
    monkeypatch.chdir(tmp_path)
    fn.models.additive(2).save("add.json")
    rng = np.random.default_rng(3)
    x1, x2 = rng.random(140), rng.random(140)
    data = {"x_1": x1, "x_2": x2, "z": x1**2 + 3 * x2}
    write_csv(tmp_path / "train.csv", {k: v[:100] for k, v in data.items()})
    write_csv(tmp_path / "test.csv", {k: v[100:] for k, v in data.items()})
    write_csv(tmp_path / "inputs.csv", {k: data[k][100:] for k in ("x_2", "x_1")})
    return tmp_path, {k: v[100:] for k, v in data.items()}


def expect_error(argv, fragment, status, capsys):
    assert main(argv) == status
    captured = capsys.readouterr()
    assert captured.err.startswith("funcnets: error: ")
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n"), captured.err
    assert fragment in captured.err, captured.err
    assert "Traceback" not in captured.err + captured.out
    return captured.err


# ------------------------------------------------------------------ round trips
def test_fit_and_predict_recover_held_out_rows(additive, capsys):
    folder, test = additive
    assert main(["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "fitted.json"]) == 0
    out = capsys.readouterr().out
    assert "simplified: additive_uniqueness" in out
    assert "f_1(x) = 1.0*x**2" in out and "uniqueness constraints: f_1(x_1_0) = 0" in out
    assert "solver: lstsq (qr), rank 5 of 6 coefficients" in out
    assert fn.FittedNetwork.from_json((folder / "fitted.json").read_text()).output_names == ("z",)

    assert main(["predict", "fitted.json", "inputs.csv", "-o", "out.csv"]) == 0
    written = read_csv(folder / "out.csv")
    assert list(written) == ["x_2", "x_1", "z"]  # the file's input columns, then the outputs
    np.testing.assert_array_equal(written["x_1"], test["x_1"])  # written to read back exactly
    np.testing.assert_allclose(written["z"], test["z"], rtol=0, atol=1e-8)


def test_predict_reports_the_errors_against_output_columns(additive, capsys):
    assert main(["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "fitted.json"]) == 0
    assert main(["predict", "fitted.json", "test.csv", "-o", "out.csv"]) == 0
    line = capsys.readouterr().out.splitlines()[-2]
    assert line.startswith("z: rmse ") and "against the column of test.csv" in line
    assert float(line.split()[line.split().index("max") + 1]) < 1e-8


def test_the_default_bases_work(additive, capsys):
    folder, test = additive
    assert main(["fit", "add.json", "train.csv", "-o", "fitted.json"]) == 0
    out = capsys.readouterr().out
    assert "f_1(x) = BSpline(n_basis=8, degree=3" in out  # the documented default, shown by its basis
    fitted = fn.FittedNetwork.from_json((folder / "fitted.json").read_text())
    assert parse_bases(DEFAULT_BASIS) == {None: fn.bases.BSpline(8, degree=3)}
    basis = fitted.bases["f_2"]
    assert (type(basis), basis.n_basis, basis.degree) == (fn.bases.BSpline, 8, 3)
    np.testing.assert_allclose(fitted.predict(x_1=test["x_1"], x_2=test["x_2"]), test["z"], atol=1e-8)


def test_the_default_bases_of_a_given_family_have_one_function_per_member(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    fn.models.tensor_product_surface(2, 2).save("surface.json")
    rng = np.random.default_rng(0)
    s, t = rng.random(60), rng.random(60)
    write_csv(tmp_path / "points.csv", {"s": s, "t": t, "P": s * t + s})
    assert main(["fit", "surface.json", "points.csv", "-o", "surface_fit.json"]) == 0
    out = capsys.readouterr().out
    assert "learned functions: none" in out and "  P_2_2 = " in out  # nine constants, listed by name
    fitted = json.loads((tmp_path / "surface_fit.json").read_text())
    assert {k: (b["family"], b["n_basis"]) for k, b in fitted["given_bases"].items()} == {
        "f": ("bspline", 3), "f*": ("bspline", 3)}


def test_a_user_network_with_an_unknown_weight(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    net = fn.Network("mine")
    x, y = net.inputs("x", "y")
    g = net.function("g")
    net.output("z", net.neuron(fn.SUM, net.neuron(g, x), y, weights=[1, "c"]))
    net.save("mine.json")
    rng = np.random.default_rng(1)
    xs, ys = rng.random(60), rng.random(60)
    write_csv(tmp_path / "mine.csv", {"y": ys, "x": xs, "z": xs**3 - xs + 2.5 * ys})
    assert main(["fit", "mine.json", "mine.csv", "--bases", "g=poly:3", "-o", "mine_fit.json"]) == 0
    out = capsys.readouterr().out
    assert "simplified: no theorem applies" in out
    c = float(out.split("c = ")[1].split()[0])
    assert c == pytest.approx(2.5, abs=1e-9)
    fitted = fn.FittedNetwork.from_json((tmp_path / "mine_fit.json").read_text())
    assert fitted.coefficients("c") == pytest.approx(2.5, abs=1e-9)


def test_a_custom_basis_and_the_method_and_penalty_options(additive, capsys):
    argv = ["fit", "add.json", "train.csv", "--bases", "f_1=custom:1;x;x**2,f_2=poly:1"]
    assert main(argv + ["--method", "l1"]) == 0
    out = capsys.readouterr().out
    assert "f_1(x) = 1.0*x**2" in out and "solver: l1" in out
    assert main(["fit", "add.json", "train.csv", "--bases", "bspline:6", "--penalty", "gcv"]) == 0
    assert ", gcv " in capsys.readouterr().out


@pytest.mark.parametrize("text, expected", [
    ("poly:3", {None: fn.bases.Polynomial(3)}),
    ("f=bspline:12:2, g = fourier:5", {"f": fn.bases.BSpline(12, degree=2), "g": fn.bases.Fourier(5)}),
    ("exp:-1;0;1", {None: fn.bases.Exponential([-1, 0, 1])}),
    ("custom:1;atan2(x,1);x*log(x),f*=poly:2",
     {None: fn.bases.Custom(["1", "atan2(x, 1)", "x*log(x)"]), "f*": fn.bases.Polynomial(2)}),
])
def test_the_bases_grammar(text, expected):
    assert parse_bases(text) == expected


# ------------------------------------------------------------------ bad inputs
BAD_FIT = [
    (["--bases", "poly:2", "-o", "no/such/folder/f.json"], "No such file or directory: no/such/folder/f.json", 2),
    (["--bases", "poly:two"], "cannot read 'poly:two': DEGREE must be an integer", 2),
    (["--bases", "f_1=poly:2,f_2=spline:4"], "cannot read 'f_2=spline:4': unknown basis kind 'spline'", 2),
    (["--bases", "bspline:3"], "cannot read 'bspline:3': The 'n_basis' parameter of BSpline must be", 2),
    (["--bases", "f_1=poly:2,f_1=poly:3"], "gives two bases for the function 'f_1'", 2),
    (["--bases", "h=poly:2"], "names 'h', which is not a learned function or given family of 'additive(2)'", 2),
    (["--method", "ls"], "The '--method' option of fit must be one of lstsq, minimax, l1. Got 'ls'", 2),
    (["--penalty", "much"], "The '--penalty' option of fit must be 'gcv' or a number >= 0", 2),
    (["--bases", "bspline:60"], "cannot determine the 119 free coefficients", 2),
]


@pytest.mark.parametrize("options, fragment, status", BAD_FIT, ids=[" ".join(c[0]) for c in BAD_FIT])
def test_fit_bad_option(options, fragment, status, additive, capsys):
    folder, _ = additive
    expect_error(["fit", "add.json", "train.csv", *options], fragment, status, capsys)
    assert not (folder / "no").exists()


def test_fit_bad_columns(additive, capsys):
    folder, test = additive
    write_csv(folder / "extra.csv", {**test, "w": test["z"]})
    expect_error(["fit", "add.json", "extra.csv"], "extra.csv has the column 'w', which 'additive(2)' does not know", 2,
                 capsys)
    expect_error(["fit", "add.json", "inputs.csv"], "inputs.csv lacks the column 'z' of 'additive(2)'", 2, capsys)
    atomic_write(folder / "cells.csv", "x_1,x_2,z\n0.5,0.5,1\n0.1,oops,2\n")
    expect_error(["fit", "add.json", "cells.csv"], "cells.csv, line 3: 'oops' is not a number", 2, capsys)
    atomic_write(folder / "headless.csv", "0.5,0.5,1\n0.1,0.2,2\n")
    expect_error(["fit", "add.json", "headless.csv"], "headless.csv, line 1: the first line must name the columns",
                 2, capsys)
    expect_error(["fit", "add.json", "missing.csv"], "Cannot read points from missing.csv", 2, capsys)
    expect_error(["fit", "missing.json", "train.csv"], "Cannot read network file 'missing.json'", 2, capsys)


@pytest.mark.parametrize("formula", [
    "__import__('os').system('touch SENTINEL')",
    "open('SENTINEL','w').write('x')",
    "(lambda: __import__('os').system('touch SENTINEL'))()",
    "x.__class__.__init__.__globals__['os'].system('touch SENTINEL')",
])
def test_a_custom_basis_never_runs_code(formula, additive, capsys):
    folder, _ = additive
    message = expect_error(["fit", "add.json", "train.csv", "--bases", f"custom:1;x;{formula}"],
                           "is not a formula", 2, capsys)
    assert "cannot read " in message and "custom:1;x;" in message
    assert not (folder / "SENTINEL").exists()


def test_predict_bad_inputs(additive, capsys):
    folder, test = additive
    assert main(["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "fitted.json"]) == 0
    capsys.readouterr()
    write_csv(folder / "x1.csv", {"x_1": test["x_1"]})
    expect_error(["predict", "fitted.json", "x1.csv", "-o", "out.csv"], "x1.csv lacks the column 'x_2'", 2, capsys)
    write_csv(folder / "extra.csv", {**test, "w": test["z"]})
    expect_error(["predict", "fitted.json", "extra.csv", "-o", "out.csv"], "extra.csv has the column 'w'", 2, capsys)
    atomic_write(folder / "cells.csv", "x_1,x_2\n0.5,0.5\n0.1,\"\"\n")
    expect_error(["predict", "fitted.json", "cells.csv", "-o", "out.csv"], "cells.csv, line 3: empty field", 2,
                 capsys)
    atomic_write(folder / "broken.json", (folder / "fitted.json").read_text()[:200])
    expect_error(["predict", "broken.json", "test.csv", "-o", "out.csv"], "broken.json: Fitted-network file is not "
                 "valid JSON", 2, capsys)
    expect_error(["predict", "add.json", "test.csv", "-o", "out.csv"], "add.json: This JSON is not a fitted network",
                 2, capsys)
    expect_error(["predict", "missing.json", "test.csv", "-o", "out.csv"],
                 "Cannot read fitted-network file 'missing.json'", 2, capsys)
    expect_error(["predict", "fitted.json", "test.csv", "-o", "no/such/out.csv"],
                 "No such file or directory: no/such/out.csv", 2, capsys)
    assert not (folder / "out.csv").exists()


def test_predict_without_output_writes_the_csv_to_standard_output(additive, capsys):
    folder, test = additive
    assert main(["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "fitted.json"]) == 0
    capsys.readouterr()
    assert main(["predict", "fitted.json", "test.csv"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0] == "x_1,x_2,z" and len(lines) == 1 + len(test["z"])  # the CSV alone, as Unix tools
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    np.testing.assert_array_equal(values[:, :2], np.column_stack([test["x_1"], test["x_2"]]))
    np.testing.assert_allclose(values[:, 2], test["x_1"] ** 2 + 3 * test["x_2"], rtol=0, atol=1e-8)
    assert "z: rmse " in captured.err and "against the column of test.csv" in captured.err  # messages: stderr
    assert not list(folder.glob("out*"))


def test_predict_writes_the_inputs_as_they_were_read(additive, capsys):
    folder, _ = additive
    assert main(["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "fitted.json"]) == 0
    rows = ["1.041111,0.3", "0.1,2e-05", "0.7,0.25"]
    atomic_write(folder / "short.csv", "x_1,x_2\n" + "\n".join(rows) + "\n")
    assert main(["predict", "fitted.json", "short.csv", "-o", "out.csv"]) == 0
    written = (folder / "out.csv").read_text().splitlines()
    assert [line.rsplit(",", 1)[0] for line in written[1:]] == rows  # not 1.0411109999999999
    z = np.array([float(line.rsplit(",", 1)[1]) for line in written[1:]])
    x = np.array([[float(v) for v in row.split(",")] for row in rows])
    np.testing.assert_allclose(z, x[:, 0] ** 2 + 3 * x[:, 1], rtol=0, atol=1e-8)
