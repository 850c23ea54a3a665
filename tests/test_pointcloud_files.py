"""read_points on PLY and LAS/LAZ files, written by plyfile and laspy themselves.

Grouped by what is exercised: files read back, the bad-input table (each row
an exact error class and a message fragment, the message one line), every
truncation of a small file, a missing optional dependency, and the
``fit-surface`` command on such files.

The tests that need plyfile or laspy skip when it is not installed (the
``test`` extra installs both); LAZ tests also skip without a LAZ backend.
"""

import importlib.util
import struct
import sys

import numpy as np
import pytest

import funcnets.surface.pointfiles
from funcnets.errors import FileFormatError
from funcnets.files import read_points

HAS_PLYFILE = importlib.util.find_spec("plyfile") is not None
HAS_LASPY = importlib.util.find_spec("laspy") is not None

needs_plyfile = pytest.mark.skipif(not HAS_PLYFILE, reason="needs plyfile: pip install 'funcnets[ply]'")
needs_laspy = pytest.mark.skipif(not HAS_LASPY, reason="needs laspy: pip install 'funcnets[las]'")


def has_laz_backend():
    if not HAS_LASPY:
        return False
    import laspy

    return bool(laspy.LazBackend.detect_available())


needs_laz = pytest.mark.skipif(not has_laz_backend(), reason="needs a LAZ backend: pip install 'funcnets[las]'")


def laspy_reads_las_1_5():
    if not HAS_LASPY:
        return False
    import laspy

    return "1.5" in laspy.supported_versions()


needs_las_1_5 = pytest.mark.skipif(not laspy_reads_las_1_5(), reason="needs a laspy that reads LAS 1.5")


# ------------------------------------------------------------------ writers


def height_field(n=60, seed=0):
    """(n, 3) points of the height field z = sin(2x) cos(y) + x y over a rectangle."""
    xy = np.random.default_rng(seed).uniform([-1.0, 0.0], [2.0, 1.5], (n, 2))
    return np.column_stack([xy, np.sin(2 * xy[:, 0]) * np.cos(xy[:, 1]) + xy[:, 0] * xy[:, 1]])


def cubic_height_field(n=400):
    """(n, 3) points of z = x^3 - 2 x y^2 + y: with --params xy, bicubic splines reproduce it."""
    x, y = np.random.default_rng(1).uniform([-1.0, 0.0], [2.0, 1.5], (n, 2)).T
    return np.column_stack([x, y, x**3 - 2 * x * y**2 + y])


def vertex_array(points, dtype="f8", names="xyz"):
    """A structured array with one field per name, as PlyElement.describe takes."""
    array = np.empty(len(points), dtype=[(name, dtype) for name in names])
    for column, name in enumerate(names):
        array[name] = points[:, column]
    return array


def write_ply(path, elements, text=True, byte_order="="):
    """Write ``{element name: structured array}`` with plyfile's own writer."""
    from plyfile import PlyData, PlyElement

    described = [PlyElement.describe(array, name) for name, array in elements.items()]
    PlyData(described, text=text, byte_order=byte_order).write(str(path))
    return path


def write_las(path, points, point_format=3, version="1.2", offsets=(0.0, 0.0, 0.0)):
    """Write ``points`` with laspy (LAZ when ``path`` ends in .laz); return laspy's scaled x, y, z."""
    import laspy

    header = laspy.LasHeader(point_format=point_format, version=version)
    header.scales = [0.001, 0.001, 0.001]
    header.offsets = list(offsets)
    las = laspy.LasData(header)
    las.x, las.y, las.z = (points + np.asarray(offsets)).T
    las.write(str(path))
    return np.column_stack([las.x, las.y, las.z])


def ply_bytes(header_lines, body=b""):
    """A PLY file written by hand (to build what plyfile's writer refuses to)."""
    return ("\n".join(["ply", *header_lines, "end_header"]) + "\n").encode("ascii") + body


def read_bytes(path, content):
    """Write ``content`` to ``path`` and read its points."""
    path.write_bytes(content)
    return read_points(path)


def read_cut(path, end):
    """Cut the file at ``path`` to its bytes ``[:end]`` (a truncated file) and read it."""
    read_bytes(path, path.read_bytes()[:end])


def edit(path, layout, offset, value):
    """Overwrite one binary field of the file at ``path`` (a corrupt header), then read it."""
    content = bytearray(path.read_bytes())
    struct.pack_into(layout, content, offset, value)
    read_bytes(path, bytes(content))


# ------------------------------------------------------------------ files read back


@needs_plyfile
@pytest.mark.parametrize("text, byte_order, dtype", [
    (True, "=", "f8"), (True, "=", "f4"), (False, "<", "f8"), (False, ">", "f4"), (False, "<", "i4"),
], ids=["ascii-double", "ascii-float", "binary-le-double", "binary-be-float", "binary-le-int"])
def test_ply_reads_back_the_written_vertices(tmp_path, text, byte_order, dtype):
    points = height_field() * (100 if dtype == "i4" else 1)
    vertex = vertex_array(points, dtype)
    path = write_ply(tmp_path / "cloud.ply", {"vertex": vertex}, text=text, byte_order=byte_order)
    got = read_points(path, dim=3)
    expected = np.column_stack([vertex["x"], vertex["y"], vertex["z"]]).astype(np.float64)
    assert got.dtype == np.float64 and got.shape == (60, 3)
    np.testing.assert_array_equal(got, expected)


@needs_plyfile
def test_ply_takes_x_y_z_by_name_and_ignores_other_properties_and_elements(tmp_path):
    points = height_field(20)
    vertex = np.empty(20, dtype=[("red", "u1"), ("z", "f8"), ("nx", "f4"), ("y", "f8"), ("x", "f8")])
    vertex["red"], vertex["nx"] = 200, 0.5
    vertex["x"], vertex["y"], vertex["z"] = points.T
    faces = np.array([([0, 1, 2],), ([1, 2, 3],)], dtype=[("vertex_indices", "i4", (3,))])
    path = write_ply(tmp_path / "mesh.ply", {"vertex": vertex, "face": faces}, text=False)
    np.testing.assert_array_equal(read_points(path), points)


@needs_laspy
@pytest.mark.parametrize("point_format, version", [(0, "1.2"), (3, "1.2"), (6, "1.4")])
def test_las_reads_back_the_scaled_coordinates_laspy_reports(tmp_path, point_format, version):
    points = height_field()
    expected = write_las(tmp_path / "cloud.las", points, point_format, version)
    got = read_points(tmp_path / "cloud.las", dim=3)
    np.testing.assert_array_equal(got, expected)
    assert np.abs(got - points).max() <= 0.0005 + 1e-12  # half the 0.001 scale


@needs_laz
def test_laz_reads_back_the_scaled_coordinates_laspy_reports(tmp_path):
    points = height_field()
    expected = write_las(tmp_path / "cloud.laz", points, offsets=(500000.0, 4.6e6, 20.0))
    np.testing.assert_array_equal(read_points(tmp_path / "cloud.laz"), expected)


@needs_laspy
@pytest.mark.parametrize("name", ["cloud.las", pytest.param("cloud.laz", marks=needs_laz)])
def test_las_is_read_in_chunks_that_join_in_order(tmp_path, monkeypatch, name):
    expected = write_las(tmp_path / name, height_field(50))
    monkeypatch.setattr(funcnets.surface.pointfiles, "_LAS_CHUNK", 7)
    np.testing.assert_array_equal(read_points(tmp_path / name), expected)


# ------------------------------------------------------------------ the bad-input table

BAD = []


def bad(id, expected, fragment, needs=()):
    """Decorator adding a factory (tmp_path -> the call that must fail) to :data:`BAD`."""

    def add(factory):
        BAD.append(pytest.param(factory, expected, fragment, id=id, marks=list(needs)))
        return factory

    return add


@bad("ply: no vertex element", FileFormatError,
     "cloud.ply has no 'vertex' element (elements: 'face'); the points of a PLY file are its vertices",
     [needs_plyfile])
def _(tmp_path):
    faces = np.array([([0, 1, 2],)], dtype=[("vertex_indices", "i4", (3,))])
    read_points(write_ply(tmp_path / "cloud.ply", {"face": faces}))


@bad("ply: no z property", FileFormatError,
     "cloud.ply, element 'vertex': no property 'z' (properties: 'x', 'y'); x, y and z are needed",
     [needs_plyfile])
def _(tmp_path):
    read_points(write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(), names="xy")}))


@bad("ply: x is a list property", FileFormatError,
     "cloud.ply, element 'vertex': property 'x' is a list; x, y and z must be scalar properties",
     [needs_plyfile])
def _(tmp_path):
    content = ply_bytes(["format ascii 1.0", "element vertex 1", "property list uchar float x",
                         "property float y", "property float z"], b"1 0.5 0 1\n")
    read_bytes(tmp_path / "cloud.ply", content)


@bad("ply: NaN coordinate", FileFormatError,
     "cloud.ply, vertex 1: y is nan; all coordinates must be finite", [needs_plyfile])
def _(tmp_path):
    points = height_field(3)
    points[1, 1] = np.nan
    read_points(write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(points)}))


@bad("ply: infinite coordinate, binary", FileFormatError,
     "cloud.ply, vertex 2: z is inf; all coordinates must be finite", [needs_plyfile])
def _(tmp_path):
    points = height_field(3)
    points[2, 2] = np.inf
    read_points(write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(points)}, text=False))


@bad("ply: no vertices", FileFormatError,
     "cloud.ply holds no points (its 'vertex' element is empty)", [needs_plyfile])
def _(tmp_path):
    read_points(write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(np.empty((0, 3)))}))


for suffix, kind, start, needs in [(".ply", "a PLY file", "ply", needs_plyfile),
                                   (".las", "a LAS file", "LASF", needs_laspy),
                                   (".laz", "a LAS file", "LASF", needs_laspy)]:
    bad(f"{suffix[1:]}: empty file", FileFormatError,
        f"cloud{suffix} holds no points: the file is empty (0 bytes)", [needs])(
        lambda tmp_path, suffix=suffix: read_bytes(tmp_path / f"cloud{suffix}", b""))
    bad(f"{suffix[1:]}: another kind of file", FileFormatError,
        f"cloud{suffix} is not {kind} (it does not start with '{start}')", [needs])(
        lambda tmp_path, suffix=suffix: read_bytes(tmp_path / f"cloud{suffix}", b"x,y,z\n0,0,1\n"))


@bad("ply: truncated binary", FileFormatError,
     ("cloud.ply is not a readable PLY file (element 'vertex': row 3: ", "early end-of-file). "
      "It may be truncated or corrupt."), [needs_plyfile])
def _(tmp_path):
    path = write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(10))}, text=False)
    read_cut(path, -7 * 24)


@bad("ply: truncated ascii", FileFormatError,
     "cloud.ply is not a readable PLY file (element 'vertex': row 10: early end-of-file)",
     [needs_plyfile])
def _(tmp_path):
    path = write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(12))})
    read_bytes(path, b"\n".join(path.read_bytes().split(b"\n")[:-3]) + b"\n")


@bad("ply: bad header line", FileFormatError,
     "cloud.ply is not a readable PLY file (line 3: expected one of {element, ", [needs_plyfile])
def _(tmp_path):
    content = ply_bytes(["format ascii 1.0", "vertices 2", "property float x"], b"0\n1\n")
    read_bytes(tmp_path / "cloud.ply", content)


@bad("ply: header that is not ASCII", FileFormatError,
     ("cloud.ply is not a readable PLY file (", "can't decode byte 0xe9"), [needs_plyfile])
def _(tmp_path):
    content = b"ply\nformat binary_little_endian 1.0\ncomment caf\xe9\nend_header\n"
    read_bytes(tmp_path / "cloud.ply", content)


@bad("ply: absurd vertex count", FileFormatError, "cloud.ply is not a readable PLY file (",
     [needs_plyfile])
def _(tmp_path):
    content = ply_bytes(["format binary_little_endian 1.0", "element vertex 10000000000000000000",
                         "property float x", "property float y", "property float z"], bytes(12))
    read_bytes(tmp_path / "cloud.ply", content)


@bad("ply: the library runs out of memory", FileFormatError,
     "cloud.ply: not enough memory for the points its header declares; the header may be corrupt",
     [needs_plyfile])
def _(tmp_path):
    import plyfile

    def read(stream):
        raise MemoryError

    path = write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(3))})
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plyfile.PlyData, "read", staticmethod(read))
        read_points(path)


@bad("las: no points", FileFormatError, "cloud.las holds no points (its header declares 0)",
     [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", np.empty((0, 3)))
    read_points(tmp_path / "cloud.las")


@bad("laz: no points", FileFormatError, "cloud.laz holds no points (its header declares 0)",
     [needs_laz])
def _(tmp_path):
    write_las(tmp_path / "cloud.laz", np.empty((0, 3)))
    read_points(tmp_path / "cloud.laz")


@bad("las: truncated header", FileFormatError,
     ("cloud.las is not a readable LAS file (", "It may be truncated or corrupt."), [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", height_field())
    read_cut(tmp_path / "cloud.las", 100)


@bad("las: truncated inside a point", FileFormatError,
     "cloud.las: the header declares 60 points but the file holds 20. The file may be truncated.",
     [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", height_field())  # point format 3: 34 bytes a point
    content = (tmp_path / "cloud.las").read_bytes()
    read_bytes(tmp_path / "cloud.las", content[: len(content) - 40 * 34 + 5])


@bad("las: truncated between points", FileFormatError,
     "cloud.las: the header declares 60 points but the file holds 59.", [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", height_field())
    read_cut(tmp_path / "cloud.las", -34)


@bad("las: point count edited up", FileFormatError,
     "cloud.las: the header declares 100000000 points but the file holds 60.", [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", height_field())
    edit(tmp_path / "cloud.las", "<I", 107, 10**8)  # the legacy point count of a LAS 1.2 header


@bad("las: scale edited to NaN", FileFormatError,
     ("cloud.las, point 0: z is nan; all coordinates must be finite.",
      "the header's scale plus its offset"), [needs_laspy])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", height_field())
    edit(tmp_path / "cloud.las", "<d", 147, np.nan)  # the z scale factor of the header


@bad("las: header field cut short", FileFormatError,
     "cloud.las is not a readable LAS file (unpack requires a buffer of 8 bytes)", [needs_las_1_5])
def _(tmp_path):
    write_las(tmp_path / "cloud.las", np.empty((0, 3)))
    edit(tmp_path / "cloud.las", "<B", 25, 5)  # version 1.2 -> 1.5: 1.5 fields past the end


@bad("las: VLR count edited up", FileFormatError,
     "cloud.las: the header declares 1000000 variable-length records, more than fit before its "
     "points; the header is corrupt.", [needs_laspy])
def _(tmp_path):
    # unchecked, laspy reads them all first (a count of 2**32 - 1 takes it hours)
    write_las(tmp_path / "cloud.las", height_field())
    edit(tmp_path / "cloud.las", "<I", 100, 10**6)


@bad("laz: chunk count edited up", FileFormatError,
     ("cloud.laz: its LAZ chunk table declares 1000000 chunks in a file of ", "the file is corrupt"),
     [needs_laz])
def _(tmp_path):
    # unchecked, lazrs reserves memory for every chunk; 2**32 - 1 aborts the interpreter
    write_las(tmp_path / "cloud.laz", height_field())
    content = (tmp_path / "cloud.laz").read_bytes()
    points = struct.unpack_from("<I", content, 96)[0]  # the offset to the points
    table = struct.unpack_from("<q", content, points)[0]  # where they start: the chunk table's
    edit(tmp_path / "cloud.laz", "<I", table + 4, 10**6)


@bad("laz: the decompressor panics", FileFormatError,
     "cloud.laz is not a readable LAS file (mid > len). It may be truncated or corrupt.", [needs_laz])
def _(tmp_path):
    import laspy

    # what pyo3 raises for a Rust panic (lazrs on some corrupt chunks): not an Exception
    PanicException = type("PanicException", (BaseException,), {"__module__": "pyo3_runtime"})

    def panicking_open(*args, **kwargs):
        raise PanicException("mid > len")

    write_las(tmp_path / "cloud.laz", height_field())
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(laspy, "open", panicking_open)
        read_points(tmp_path / "cloud.laz")


@bad("laz: truncated", FileFormatError,
     ("cloud.laz is not a readable LAS file (", "It may be truncated or corrupt."), [needs_laz])
def _(tmp_path):
    write_las(tmp_path / "cloud.laz", height_field())
    read_cut(tmp_path / "cloud.laz", -100)


@bad("laz: laspy without a LAZ backend", FileFormatError,
     ("Cannot read points from ", "cloud.laz: it is compressed (LAZ), and laspy has no LAZ backend; "
      "pip install 'funcnets[las]'"), [needs_laz])
def _(tmp_path):
    import laspy

    write_las(tmp_path / "cloud.laz", height_field())
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(laspy.LazBackend, "detect_available", staticmethod(lambda: ()))
        read_points(tmp_path / "cloud.laz")


@bad("ply: plyfile not installed", FileFormatError,
     ("Cannot read points from ", "cloud.ply: .ply files need the optional dependency plyfile; "
      "pip install 'funcnets[ply]'."))
def _(tmp_path):
    (tmp_path / "cloud.ply").write_bytes(ply_bytes(["format ascii 1.0"]))
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "plyfile", None)  # import plyfile now raises ImportError
        read_points(tmp_path / "cloud.ply")


@bad("las: laspy not installed", FileFormatError,
     ("Cannot read points from ", "cloud.LAZ: .laz files need the optional dependency laspy; "
      "pip install 'funcnets[las]'."))
def _(tmp_path):
    (tmp_path / "cloud.LAZ").write_bytes(b"LASF")
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "laspy", None)
        read_points(tmp_path / "cloud.LAZ")


@pytest.mark.parametrize("factory, expected, fragment", BAD)
def test_bad_point_cloud_file(factory, expected, fragment, tmp_path):
    with pytest.raises(Exception) as info:
        factory(tmp_path)
    error = info.value
    assert type(error) is expected, f"{type(error).__name__}: {error}"
    for part in (fragment,) if isinstance(fragment, str) else fragment:
        assert part in str(error)
    assert "\n" not in str(error)


# ------------------------------------------------------------------ every truncation


def small_files(tmp_path):
    """Small files of each kind this environment can write, as (name, bytes)."""
    files = []
    if HAS_PLYFILE:
        for text in (True, False):
            path = write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(4))}, text=text)
            files.append((f"{'ascii' if text else 'binary'}.ply", path.read_bytes()))
    if HAS_LASPY:
        for name in ("cloud.las", "cloud.laz") if has_laz_backend() else ("cloud.las",):
            write_las(tmp_path / name, height_field(4))
            files.append((name, (tmp_path / name).read_bytes()))
    return files


def test_every_truncation_gives_points_or_a_one_line_file_format_error(tmp_path):
    files = small_files(tmp_path)
    if not files:
        pytest.skip("needs plyfile or laspy")
    for name, content in files:
        path = tmp_path / ("cut" + name[name.index("."):])
        outcomes = set()
        for length in range(len(content)):
            path.write_bytes(content[:length])
            try:
                points = read_points(path)
            except FileFormatError as err:
                assert "\n" not in str(err) and str(err).startswith(("Cannot", str(path))), err
                outcomes.add("error")
            else:  # only an ASCII PLY cut inside its last number still parses
                assert name == "ascii.ply" and points.shape == (4, 3), (name, length)
                outcomes.add("points")
        assert "error" in outcomes, name


# ------------------------------------------------------------------ the command line


@needs_plyfile
@pytest.mark.parametrize("text", [True, False], ids=["ascii", "binary"])
def test_fit_surface_command_reads_a_ply_height_field(tmp_path, monkeypatch, capsys, text):
    from funcnets.cli import main

    write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(cubic_height_field())}, text=text)
    monkeypatch.chdir(tmp_path)
    assert main(["fit-surface", "cloud.ply", "--size", "6x6", "--params", "xy", "-o", "s.json"]) == 0
    out = capsys.readouterr().out
    assert "400 points, 6 x 6 control points" in out
    assert float(out.split("rms ")[1].split()[0]) < 1e-9  # bicubic B-splines reproduce a cubic
    assert (tmp_path / "s.json").exists()


@needs_laz
def test_fit_surface_command_reads_a_laz_height_field(tmp_path, monkeypatch, capsys):
    from funcnets.cli import main

    scaled = write_las(tmp_path / "cloud.laz", cubic_height_field(), offsets=(500000.0, 4.6e6, 20.0))
    np.savetxt(tmp_path / "cloud.csv", scaled, fmt="%.17g", delimiter=",")  # the same floats
    monkeypatch.chdir(tmp_path)
    outputs = []
    for name in ("cloud.laz", "cloud.csv"):
        assert main(["fit-surface", name, "--size", "6x6", "--params", "xy"]) == 0
        outputs.append(capsys.readouterr().out)
    assert "400 points, 6 x 6 control points" in outputs[0]
    assert outputs[0] == outputs[1]


@needs_plyfile
def test_fit_surface_command_reports_a_bad_ply_file_in_one_line(tmp_path, monkeypatch, capsys):
    from funcnets.cli import main

    write_ply(tmp_path / "cloud.ply", {"vertex": vertex_array(height_field(), names="xy")})
    monkeypatch.chdir(tmp_path)
    assert main(["fit-surface", "cloud.ply", "--size", "6x6"]) == 2
    err = capsys.readouterr().err
    assert err == ("funcnets: error: cloud.ply, element 'vertex': no property 'z' "
                   "(properties: 'x', 'y'); x, y and z are needed.\n")
