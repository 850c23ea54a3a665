"""STEP and IGES files through OpenCASCADE (the optional extra ``step``, cadquery-ocp).

The oracle is OpenCASCADE itself: the files are read back by OCCT and its
``Geom_BSplineSurface`` / ``Geom_BSplineCurve`` evaluated at parameters of our
choosing, independently of funcnets' evaluation; and the round trip must give
the same degrees, knots (hence multiplicities) and control points, exactly.
"""

import numpy as np
import pytest

pytest.importorskip("OCP", reason="STEP/IGES tests need the optional extra step (cadquery-ocp)")

from funcnets.errors import FileFormatError  # noqa: E402
from funcnets.surface import BSplineCurve, BSplineSurface, fit_surface  # noqa: E402
from funcnets.surface import cad_occt  # noqa: E402

FORMATS = ("step", "iges")


def _odd_surface(rng):
    """Cubic x quadratic, a double interior knot, coordinates of every magnitude (exactness is not luck)."""
    U = np.r_[0, 0, 0, 0, np.sort(rng.random(2)), 1, 1, 1, 1]
    V = np.r_[0, 0, 0, 1 / 3, 1 / 3, 0.9, 1, 1, 1]
    P = rng.normal(size=(6, 6, 3)) * np.array([1e-7, 1.0, 3e5])
    return BSplineSurface(P, (U, V), (3, 2))


def _occt_shape(path, fmt):
    occ = cad_occt._occt()
    reader = (occ["STEPControl"].STEPControl_Reader() if fmt == "step"
              else occ["IGESControl"].IGESControl_Reader())
    reader.ReadFile(str(path))
    reader.TransferRoots()
    return occ, reader.OneShape()


@pytest.mark.parametrize("fmt", FORMATS)
def test_surface_round_trip_is_exact(fmt, tmp_path):
    surf = _odd_surface(np.random.default_rng(0))
    path = tmp_path / f"s.{fmt}"
    getattr(surf, f"to_{fmt}")(path)
    back = getattr(BSplineSurface, f"from_{fmt}")(path)
    assert back.degree == (3, 2)
    for a, b in zip(back.knots, surf.knots):
        np.testing.assert_array_equal(a, b)  # the knots with their multiplicities
    np.testing.assert_array_equal(back.control_points, surf.control_points)
    assert back == surf and back.metadata["parameter_range"] == [[0.0, 1.0], [0.0, 1.0]]


@pytest.mark.parametrize("fmt", FORMATS)
def test_occt_evaluates_the_written_surface_as_funcnets_does(fmt, tmp_path):
    surf = _odd_surface(np.random.default_rng(1))
    path = tmp_path / f"s.{fmt}"
    surf.to_step(path) if fmt == "step" else surf.to_iges(path)
    occ, shape = _occt_shape(path, fmt)
    walk = occ["TopExp"].TopExp_Explorer(shape, occ["TopAbs"].TopAbs_FACE)
    geom = occ["BRep"].BRep_Tool.Surface_s(occ["TopoDS"].TopoDS.Face(walk.Current()))
    assert not (geom.IsURational() or geom.IsVRational())
    assert [geom.UMultiplicity(k) for k in range(1, geom.NbUKnots() + 1)] == [4, 1, 1, 4]
    assert [geom.VMultiplicity(k) for k in range(1, geom.NbVKnots() + 1)] == [3, 2, 1, 3]
    st = np.random.default_rng(2).random((50, 2))
    theirs = np.array([[(p := geom.Value(s, t)).X(), p.Y(), p.Z()] for s, t in st])
    np.testing.assert_allclose(theirs, surf(st[:, 0], st[:, 1]), rtol=1e-12, atol=1e-12 * 3e5)


@pytest.mark.parametrize("fmt", FORMATS)
def test_curve_round_trip_is_exact_and_plane_curves_get_z_0(fmt, tmp_path):
    rng = np.random.default_rng(3)
    curve = BSplineCurve(rng.normal(size=(7, 3)) * 1e4, np.r_[0, 0, 0, 0.2, 0.2, 0.7, 0.8, 1, 1, 1], 2)
    getattr(curve, f"to_{fmt}")(tmp_path / f"c.{fmt}")
    assert getattr(BSplineCurve, f"from_{fmt}")(tmp_path / f"c.{fmt}") == curve  # one curve, not split at 0.2
    plane = BSplineCurve(rng.normal(size=(4, 2)), [0, 0, 0, 0, 1, 1, 1, 1], 3)
    getattr(plane, f"to_{fmt}")(tmp_path / f"p.{fmt}")
    back = getattr(BSplineCurve, f"from_{fmt}")(tmp_path / f"p.{fmt}")
    np.testing.assert_array_equal(back.control_points, np.c_[plane.control_points, np.zeros(4)])


def test_height_surfaces_are_written_as_their_3d_graph(tmp_path):
    xy = np.random.default_rng(4).random((300, 2))
    surf = fit_surface(np.c_[xy, np.sin(3 * xy[:, 0]) * xy[:, 1]], params="xy", size=5)
    surf.to_step(tmp_path / "h.stp")
    back = BSplineSurface.from_step(tmp_path / "h.stp")
    assert back == surf.as_3d() and back.dim == 3


def test_a_file_in_another_parameter_range_is_mapped_onto_the_unit_square(tmp_path):
    occ = cad_occt._occt()
    rng = np.random.default_rng(5)
    P = rng.normal(size=(4, 4, 3))
    poles = occ["col"].Array2_gp_Pnt(1, 4, 1, 4)
    for i in range(4):
        for j in range(4):
            poles.SetValue(i + 1, j + 1, occ["gp"].gp_Pnt(*P[i, j]))
    knots = cad_occt._array(occ["col"].Array1_double, [2.0, 5.0])
    mults = cad_occt._array(occ["col"].Array1_int, [4, 4])
    geom = occ["Geom"].Geom_BSplineSurface(poles, knots, knots, mults, mults, 3, 3)
    face = occ["MakeFace"](geom, 1e-7).Face()
    with cad_occt._quiet(occ):
        data = cad_occt._step_bytes(occ, face)
    (tmp_path / "range.step").write_bytes(data)
    back = BSplineSurface.from_step(tmp_path / "range.step")
    assert back.metadata["parameter_range"] == [[2.0, 5.0], [2.0, 5.0]]
    np.testing.assert_array_equal(back.control_points, P)
    p = geom.Value(2.0 + 3 * 0.3, 2.0 + 3 * 0.6)
    np.testing.assert_allclose(back(0.3, 0.6)[0], [p.X(), p.Y(), p.Z()], rtol=1e-13, atol=1e-13)


def test_rational_surfaces_are_refused(tmp_path):
    occ = cad_occt._occt()
    poles = occ["col"].Array2_gp_Pnt(1, 2, 1, 2)
    weights = occ["col"].Array2_double(1, 2, 1, 2)
    for i in range(2):
        for j in range(2):
            poles.SetValue(i + 1, j + 1, occ["gp"].gp_Pnt(i, j, i * j))
            weights.SetValue(i + 1, j + 1, 1.0 + i + j)
    knots = cad_occt._array(occ["col"].Array1_double, [0.0, 1.0])
    mults = cad_occt._array(occ["col"].Array1_int, [2, 2])
    geom = occ["Geom"].Geom_BSplineSurface(poles, weights, knots, knots, mults, mults, 1, 1)
    with cad_occt._quiet(occ):
        data = cad_occt._step_bytes(occ, occ["MakeFace"](geom, 1e-7).Face())
    (tmp_path / "nurbs.step").write_bytes(data)
    with pytest.raises(FileFormatError, match="rational \\(NURBS\\) surface"):
        BSplineSurface.from_step(tmp_path / "nurbs.step")


def test_a_failed_export_leaves_the_old_file(tmp_path, monkeypatch):
    surf = _odd_surface(np.random.default_rng(6))
    path = tmp_path / "s.step"
    path.write_text("the user's old file")

    def broken(occ, shape):
        raise RuntimeError("OpenCASCADE failed half way")

    monkeypatch.setattr(cad_occt, "_step_bytes", broken)
    with pytest.raises(RuntimeError):
        surf.to_step(path)
    assert path.read_text() == "the user's old file"
    assert [p.name for p in tmp_path.iterdir()] == ["s.step"]  # no temporary file left


def test_occt_prints_nothing(tmp_path, capfd):
    surf = _odd_surface(np.random.default_rng(7))
    surf.to_step(tmp_path / "s.step")
    surf.to_iges(tmp_path / "s.igs")
    BSplineSurface.from_step(tmp_path / "s.step")
    BSplineSurface.from_iges(tmp_path / "s.igs")
    (tmp_path / "bad.step").write_text("not STEP")
    with pytest.raises(FileFormatError):
        BSplineSurface.from_step(tmp_path / "bad.step")
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_reading_refusals_name_the_file(tmp_path):
    surf = _odd_surface(np.random.default_rng(8))
    curve = BSplineCurve(np.eye(3), [0, 0, 0, 1, 1, 1], 2)
    curve.to_step(tmp_path / "c.step")
    surf.to_step(tmp_path / "s.step")
    with pytest.raises(FileFormatError, match="holds no non-rational B-spline surface"):
        BSplineSurface.from_step(tmp_path / "c.step")
    with pytest.raises(FileFormatError, match="holds no non-rational B-spline curve"):
        BSplineCurve.from_step(tmp_path / "s.step")  # the face's boundary edges are not free curves
    with pytest.raises(FileFormatError, match="holds 1 B-spline surfaces; index 1 is out of range"):
        BSplineSurface.from_step(tmp_path / "s.step", index=1)
    with pytest.raises(FileFormatError, match="no such file"):
        BSplineSurface.from_iges(tmp_path / "missing.igs")


@pytest.mark.parametrize("suffix", [".step", ".igs"])
def test_cli_writes_step_and_iges_with_o(suffix, tmp_path, capsys):
    from funcnets.cli import main

    xy = np.random.default_rng(9).random((400, 2))
    np.savetxt(tmp_path / "p.csv", np.c_[xy, xy[:, 0] ** 2 - xy[:, 1]], delimiter=",")
    args = ["fit-surface", str(tmp_path / "p.csv"), "--size", "5x5", "--params", "xy"]
    assert main(args + ["-o", str(tmp_path / "s.json")]) == 0
    assert main(args + ["-o", str(tmp_path / f"s{suffix}")]) == 0
    assert f"wrote {tmp_path / f's{suffix}'}" in capsys.readouterr().out
    read = BSplineSurface.from_step if suffix == ".step" else BSplineSurface.from_iges
    assert read(tmp_path / f"s{suffix}") == BSplineSurface.from_json(tmp_path / "s.json").as_3d()
