"""Every field of every file is typed and bounded; declared sizes are checked before allocation.

The second security issue's cases on files' fields, point files and CLI paths
(its expression cases are in tests/test_file_security.py): each crafted input
is refused with a FuncNetError that names the field, or handled correctly.
Inputs that would allocate gigabytes on the code before the fix run in a
subprocess under a memory limit (``resource.RLIMIT_AS``), and their peak
memory is checked; the others under the hang guard of test_file_security.
"""

import json
import os
import struct
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import funcnets as fn
from funcnets.files import atomic_write, read_points
from funcnets.learn import FittedNetwork, fit
from funcnets.surface import BSplineCurve, BSplineSurface, fit_surface
from test_bad_inputs import henon_network as henon
from test_file_security import time_limit

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The memory a crafted file may make funcnets use (the issue's bound), in MB of peak RSS.
MEMORY_MB = 500


@pytest.fixture(scope="module")
def fitted_bspline():
    rng = np.random.default_rng(0)
    a, b = rng.random((2, 60))
    fitted = fit(henon(), {"a": a, "b": b, "x": 1 - 1.4 * a**2 + 0.3 * b},
                 bases=fn.bases.BSpline(6, domain=(0, 1)), constraints=["g(0)"])
    return json.loads(fitted.to_json())


def surface_dict(**metadata):
    xy = np.random.default_rng(1).random((200, 2))
    surface = fit_surface(np.c_[xy, xy[:, 0] * xy[:, 1]], params="xy", size=4)
    data = surface.to_dict()
    data["metadata"].update(metadata)
    return data


def run_limited(code, tmp_path):
    """Run ``code`` in a fresh interpreter limited to 3 GB of address space; (stdout, peak RSS in MB).

    The peak is the process's own high-water mark (``VmHWM``, Linux): ``ru_maxrss`` carries
    the parent's peak across ``exec``, so under a large pytest process it measured pytest.

    The limit keeps a regression from taking the machine's memory; the peak
    resident memory measured is what the test bounds.
    """
    body = textwrap.indent(textwrap.dedent(code).strip(), "    ")
    script = "\n".join([
        "import resource, sys",
        "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))",
        "import funcnets",
        "try:", body, '    print("ACCEPTED")',
        "except funcnets.FuncNetError as err:",
        '    print(type(err).__name__ + ": " + str(err))',
        # VmHWM: the peak of this process's own memory (ru_maxrss keeps the parent's across exec)
        'print("PEAK", next(int(line.split()[1]) for line in open("/proc/self/status")'
        ' if line.startswith("VmHWM")) // 1024)'])
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    return lines[-2], int(lines[-1].split()[1])


# -- fitted-model files ---------------------------------------------------------------------------


@pytest.mark.parametrize("sign", [7, "abc", True, 1.5, None])
def test_output_signs_are_plus_or_minus_one(fitted_bspline, sign):
    data = json.loads(json.dumps(fitted_bspline))
    data["diagnostics"]["output_signs"] = {"x": sign}
    with pytest.raises(fn.FileFormatError, match=r"field 'diagnostics.output_signs.x' must be one of 1, -1"):
        FittedNetwork.from_json(json.dumps(data))


def test_output_signs_name_outputs_and_a_valid_sign_still_predicts(fitted_bspline):
    data = json.loads(json.dumps(fitted_bspline))
    data["diagnostics"]["output_signs"] = {"x": 1}
    fitted = FittedNetwork.from_json(json.dumps(data))
    original = FittedNetwork.from_json(json.dumps(fitted_bspline))
    a = np.linspace(0.1, 0.9, 5)
    np.testing.assert_allclose(fitted.predict(a=a, b=a), original.predict(a=a, b=a), rtol=1e-12)
    data["diagnostics"]["output_signs"] = {"nope": -1}
    with pytest.raises(fn.FileFormatError, match="names 'nope', which is not an output"):
        FittedNetwork.from_json(json.dumps(data))


@pytest.mark.parametrize("field, value, fragment", [
    ("training_errors", {"x": {"rmse": "abc", "mae": 0, "max": 0}}, "'training_errors.x.rmse'"),
    ("inverse_domains", {"f": [0, float("inf")]}, "'inverse_domains.f[1]' must be a finite number"),
])
def test_fitted_fields_have_types(fitted_bspline, field, value, fragment):
    data = json.loads(json.dumps(fitted_bspline))
    data[field] = value
    with pytest.raises(fn.FileFormatError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        FittedNetwork.from_json(json.dumps(data))


def test_a_basis_declaring_1e9_functions_is_refused_before_its_knots_are_built(fitted_bspline, tmp_path):
    data = json.loads(json.dumps(fitted_bspline))
    data["bases"]["f"] = {"family": "bspline", "n_basis": 10**9, "degree": 3, "knots": "uniform",
                          "domain": [0.0, 1.0]}
    atomic_write(tmp_path / "fitted.json", json.dumps(data))
    result, peak = run_limited("""
        from funcnets.learn import FittedNetwork
        FittedNetwork.from_json(open("fitted.json").read())
    """, tmp_path)
    assert result.startswith("FileFormatError:"), result
    assert "field 'bases.f.n_basis' must be an integer in [1, 100000]. Got 1000000000." in result
    assert peak < MEMORY_MB
    data["bases"]["f"]["n_basis"] = 5000  # under the fixed limit, over the file's own size
    with pytest.raises(fn.FileFormatError, match="basis of 'f' declares n_basis = 5000, more than the 12 "
                                                 "coefficient rows of the file"):
        FittedNetwork.from_json(json.dumps(data))


@pytest.mark.parametrize("kind", ["network", "fitted", "surface", "curve"])
def test_a_version_of_5000_digits_is_a_file_format_error(kind, fitted_bspline):
    texts = {"network": fn.models.associative().to_json(), "fitted": json.dumps(fitted_bspline),
             "surface": json.dumps(surface_dict()),
             "curve": BSplineCurve([[0.0, 0.0], [1.0, 1.0]], [0, 0, 1, 1], 1).to_json()}
    data = json.loads(texts[kind])
    data["version"] = 0
    text = json.dumps(data).replace('"version": 0', '"version": ' + "9" * 5000)
    readers = {"network": fn.Network.from_json, "fitted": FittedNetwork.from_json,
               "surface": BSplineSurface.from_json, "curve": BSplineCurve.from_json}
    with pytest.raises(fn.FileFormatError, match="a number of more than 4300 digits"):
        readers[kind](text)


@pytest.mark.parametrize("version", [True, 1.0])
def test_a_network_version_is_a_small_integer(version):
    data = json.loads(fn.models.associative().to_json())
    data["version"] = version
    with pytest.raises(fn.FileFormatError, match="version"):
        fn.Network.from_json(json.dumps(data))


# -- network files ----------------------------------------------------------------------------------


def test_a_network_file_with_one_byte_that_is_not_utf8_is_a_file_format_error(tmp_path):
    text = fn.models.associative().to_json().replace('"name": "associative"', '"name": "assoc\\u00e9"')
    raw = text.encode("utf-8").replace(b"\\u00e9", b"\xe9")
    (tmp_path / "net.json").write_bytes(raw)
    with pytest.raises(fn.FileFormatError, match=r"net.json' is not UTF-8 text \(line \d+, byte \d+: 0xe9\)"):
        fn.Network.load(tmp_path / "net.json")
    with pytest.raises(fn.FileFormatError, match="Network file is not UTF-8 text"):
        fn.Network.from_json(raw)


def test_a_network_name_with_a_nul_is_refused():
    data = json.loads(fn.models.associative().to_json())
    data["name"] = "a\x00b"
    with pytest.raises(fn.FileFormatError, match="field 'name' must be a string of at most 1000 characters"):
        fn.Network.from_json(json.dumps(data))


# -- surface and curve files -----------------------------------------------------------------------------


@pytest.mark.parametrize("degree, fragment", [
    (float("inf"), "'degree' must be an integer in [0, 32] or an array of 2 items"),
    ([3, float("inf")], "'degree[1]' must be an integer in [0, 32]"),
    ([3.0, 3], "'degree[0]' must be an integer in [0, 32]"),
    ([100000, 3], "'degree[0]' must be an integer in [0, 32]"),
])
def test_a_surface_degree_is_a_small_integer(degree, fragment):
    data = surface_dict()
    data["degree"] = degree
    with pytest.raises(fn.FileFormatError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        BSplineSurface.from_dict(data)


def test_a_surface_of_degree_100000_is_refused_by_name_not_built():
    """A (100001 x 1) control net of degree (100000, 0): 2 MB of JSON, hours of evaluation."""
    n = 100001
    data = {"format": "funcnets.BSplineSurface", "version": 1, "degree": [n - 1, 0],
            "knots": [[0.0] * n + [1.0] * n, [0.0, 1.0]], "control_points": [[[0.0]]] * n}
    with time_limit(), pytest.raises(fn.FileFormatError, match=r"'degree\[0\]' must be an integer in \[0, 32\]"):
        BSplineSurface.from_json(json.dumps(data))
    with pytest.raises(fn.ParameterError, match="'degree' parameter of fit_surface must be an int <= 32"):
        fit_surface(np.random.default_rng(0).random((50, 3)), size=4, degree=100000)


def test_a_nul_in_surface_json_text_is_a_file_format_error():
    text = json.dumps(surface_dict())
    with pytest.raises(fn.FileFormatError, match="neither JSON text .* nor a path .*NUL"):
        BSplineSurface.from_json("\x00" + text)
    with pytest.raises(fn.FileFormatError, match="neither JSON text"):
        BSplineCurve.from_json("curve\x00.json")


XY_FRAMES = [
    (5, "'metadata.xy_frame' must be a JSON object"),
    ([1, 2], "'metadata.xy_frame' must be a JSON object"),
    ({"origin": [0, 0]}, "'metadata.xy_frame.span' must be present"),
    ({"origin": [0, 0], "span": [1, 0]}, r"'metadata.xy_frame.span\[1\]' must be a finite number > 0"),
    ({"origin": ["a", 0], "span": [1, 1]}, r"'metadata.xy_frame.origin\[0\]' must be a finite number"),
]


def test_a_surface_xy_frame_is_a_mapping_of_two_pairs():
    for frame, fragment in XY_FRAMES:
        with pytest.raises(fn.FileFormatError, match=fragment):
            BSplineSurface.from_dict(surface_dict(xy_frame=frame))
    data = surface_dict()  # a valid frame still loads and maps (x, y) to (s, t)
    surface = BSplineSurface.from_json(json.dumps(data))
    frame = data["metadata"]["xy_frame"]
    x = frame["origin"][0] + 0.5 * frame["span"][0]
    y = frame["origin"][1] + 0.25 * frame["span"][1]
    np.testing.assert_allclose(surface.at_xy([x], [y]), surface(0.5, 0.25) * [0, 0, 1] + [x, y, 0], atol=1e-12)


@pytest.mark.parametrize("key, value", [("rms_error", "abc"), ("n_points", -3), ("n_points", 1.5),
                                        ("roughness_gcv", [1]), ("gcv_curve", {"weights": "x", "scores": []})])
def test_surface_metadata_keys_have_types(key, value):
    with pytest.raises(fn.FileFormatError, match=f"field 'metadata.{key}"):
        BSplineSurface.from_dict(surface_dict(**{key: value}))


def test_a_ragged_control_net_is_refused_by_name():
    data = surface_dict()
    data["control_points"][1].append([0.0, 0.0, 0.0])
    with pytest.raises(fn.FileFormatError, match="'control_points' must be .* Got a ragged array"):
        BSplineSurface.from_dict(data)


# -- declared sizes from the CLI and the API ------------------------------------------------------------


def test_cli_bases_of_a_billion_bsplines_are_refused():
    from funcnets.cli.fit_cmd import parse_bases

    with pytest.raises(fn.ParameterError, match="'n_basis' parameter of BSpline must be an int <= 100000"):
        parse_bases("bspline:1000000000")


def test_cli_bases_of_a_billion_bsplines_exit_2_in_one_line(tmp_path):
    net = tmp_path / "henon.json"
    henon().save(net)
    atomic_write(tmp_path / "data.csv", "a,b,x\n" + "".join(f"{v},{v},{v}\n" for v in np.linspace(0, 1, 20)))
    env = dict(os.environ, PYTHONPATH=ROOT, OPENBLAS_NUM_THREADS="1")
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30)); "
            "from funcnets.cli import main; sys.exit(main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", code, "fit", str(net), str(tmp_path / "data.csv"),
                           "--bases", "bspline:1000000000"], capture_output=True, text=True, timeout=120,
                          env=env, cwd=tmp_path)
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stderr.count("\n") == 1 and "must be an int <= 100000" in done.stderr


# -- point files ------------------------------------------------------------------------------------


def test_a_64_byte_npy_declaring_1e12_rows_is_refused_before_allocation(tmp_path):
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 3), }"
    header = header.ljust(64 - 10 - 1) + "\n"
    raw = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1")
    (tmp_path / "huge.npy").write_bytes(raw)
    result, peak = run_limited("""
        from funcnets.files import read_points
        read_points("huge.npy")
    """, tmp_path)
    assert result.startswith("FileFormatError:"), result
    assert "declares an array of shape (1000000000000, 3) (24000000000000 bytes), but the file holds 0" in result
    assert peak < MEMORY_MB


def test_a_short_npy_is_refused_and_a_valid_one_still_reads(tmp_path):
    np.save(tmp_path / "ok.npy", np.arange(12.0).reshape(4, 3))
    np.testing.assert_array_equal(read_points(tmp_path / "ok.npy"), np.arange(12.0).reshape(4, 3))
    (tmp_path / "cut.npy").write_bytes((tmp_path / "ok.npy").read_bytes()[:-8])
    with pytest.raises(fn.FileFormatError, match=r"shape \(4, 3\) \(96 bytes\), but the file holds 88"):
        read_points(tmp_path / "cut.npy")


def test_a_csv_header_of_1e5_names_is_refused_at_once(tmp_path):
    from funcnets.cli.fit_cmd import read_columns

    n = 100_000
    atomic_write(tmp_path / "wide.csv", ",".join(f"c{i}" for i in range(n)) + "\n" + ",".join(["1"] * n) + "\n")
    with time_limit(), pytest.raises(fn.FileFormatError, match="the header names 100000 columns; funcnets "
                                                             "reads at most 10000"):
        read_columns(tmp_path / "wide.csv")
    names = [f"c{i}" for i in range(10_000)]  # at the limit: read, and checked for repeats
    names[-1] = "c17"
    atomic_write(tmp_path / "wide.csv", ",".join(names) + "\n" + ",".join(["1"] * len(names)) + "\n")
    with time_limit(), pytest.raises(fn.FileFormatError, match="the column 'c17' is named twice"):
        read_columns(tmp_path / "wide.csv")


def test_a_ply_header_with_a_10_mb_comment_is_refused(tmp_path):
    pytest.importorskip("plyfile")
    header = ("ply\nformat ascii 1.0\ncomment " + "x" * 10_000_000 + "\nelement vertex 1\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n")
    atomic_write(tmp_path / "big.ply", header)
    with time_limit(), pytest.raises(fn.FileFormatError, match="no 'end_header' line in its first 1048576 bytes"):
        read_points(tmp_path / "big.ply")


def write_las(path, points, patch_max_x=None):
    """A LAS 1.2 file of ``points`` (laspy); ``patch_max_x`` overwrites the header's max x afterwards."""
    laspy = pytest.importorskip("laspy")
    header = laspy.LasHeader(point_format=0, version="1.2")
    header.scales, header.offsets = [0.001] * 3, [0.0] * 3
    las = laspy.LasData(header)
    las.x, las.y, las.z = points.T
    las.write(str(path))
    if patch_max_x is not None:
        raw = bytearray(path.read_bytes())
        struct.pack_into("<d", raw, 179, patch_max_x)  # the header's Max X (LAS 1.2, offset 179)
        path.write_bytes(bytes(raw))


def test_a_las_point_outside_its_header_bounding_box_is_refused(tmp_path):
    points = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [5.0, 1.0, 1.0]])
    write_las(tmp_path / "ok.las", points)
    np.testing.assert_allclose(read_points(tmp_path / "ok.las"), points, atol=1e-3)
    write_las(tmp_path / "bad.las", points, patch_max_x=2.0)
    with pytest.raises(fn.FileFormatError, match=r"bad.las, point 2: x = 5 lies outside the bounding box "
                                                 r"its header declares \(x in \[0, 2\]; 1 points"):
        read_points(tmp_path / "bad.las")


# -- paths the CLI derives ------------------------------------------------------------------------------


def cli_points(folder):
    s, t = np.meshgrid(np.linspace(0, 1, 12), np.linspace(0, 1, 12))
    table = np.column_stack([s.ravel(), t.ravel(), np.sin(s + t).ravel()])
    atomic_write(folder / "points.csv", "x,y,z\n" + "".join(f"{a},{b},{c}\n" for a, b, c in table.tolist()))


def test_the_selection_picture_stays_in_the_folder_asked_for(tmp_path, monkeypatch, capsys):
    from funcnets.cli import main

    monkeypatch.chdir(tmp_path)
    cli_points(tmp_path)
    (tmp_path / "a.d").mkdir()
    assert main(["fit-surface", "points.csv", "--select", "4:5", "--cv", "2", "--plot", "a.d/pic"]) == 0
    assert sorted(os.listdir(tmp_path / "a.d")) == ["pic", "pic_selection.png"]
    assert not (tmp_path / "a_selection.png").exists()
    assert f"wrote {os.path.join('a.d', 'pic_selection.png')}" in capsys.readouterr().out


def test_the_selection_picture_path_is_checked_before_the_work(tmp_path, monkeypatch, capsys):
    from funcnets.cli import main

    monkeypatch.chdir(tmp_path)
    cli_points(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "s_selection.png").mkdir()  # a folder where the picture would go
    assert main(["fit-surface", "points.csv", "--select", "4:5", "--plot", "out/s.png"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # refused before the selection, not after it
    assert captured.err == f"funcnets: error: Is a directory: {os.path.join('out', 's_selection.png')}\n"
