"""STEP and IGES files of B-spline surfaces and curves, through OpenCASCADE (optional extra ``step``).

OpenCASCADE (OCCT, the ``cadquery-ocp`` wheel) builds the CAD entities: a
surface becomes a ``Geom_BSplineSurface`` on a face (STEP
``B_SPLINE_SURFACE_WITH_KNOTS``, IGES entity 128), a curve a
``Geom_BSplineCurve`` on an edge (STEP ``B_SPLINE_CURVE_WITH_KNOTS``, IGES
entity 126).  OCCT stores a knot vector as its distinct knots and their
multiplicities; funcnets' clamped vectors map to them one to one.

Numbers are written with 17 significant digits (OCCT's default is 12 for
STEP and fewer for IGES), so that reading a file back gives the same
doubles: degrees, knots, multiplicities and control points round-trip
exactly, weights are 1 (the surfaces are non-rational).  Surfaces of
``d < 3`` are lifted to 3-D first (:meth:`BSplineSurface.as_3d`), curves of
``d = 2`` get ``z = 0`` and heights ``d = 1`` become the graph ``(xi, x, 0)``
over their Greville abscissae.

Reading takes the B-spline faces (and, for curves, the free B-spline edges)
of a file, in file order.  A periodic spline is converted to its clamped
form; a parameter range other than [0, 1] is mapped affinely onto it (the
original range is kept in ``metadata["parameter_range"]``).  Rational
(NURBS) splines are refused: funcnets has no rational class yet.  OCCT
converts lengths to millimetres on reading, the unit it writes in.

Every file is written whole to memory and then atomically
(:func:`funcnets._io.atomic_write`): a failed export never leaves half a file.
"""

import contextlib
import io
import os

import numpy as np

from .._io import atomic_write
from .._validation import check_int
from ..errors import FileFormatError, FuncNetError

__all__ = ["write_cad", "read_cad", "CAD_FORMATS"]

#: File suffixes and the format each one means.
CAD_FORMATS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges"}
#: Significant digits of every real number written (a double needs 17 to read back exactly).
_DIGITS = 17


def _occt():
    """The OCP modules used here (imported on first use, the extra's messages silenced)."""
    try:
        from OCP import BRep, BRepBuilderAPI, Geom, IFSelect, IGESControl, IGESData, IGESSelect
        from OCP import Interface, STEPControl, StepData, TopAbs, TopExp, TopoDS, collections, gp
        from OCP.Message import Message
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise FuncNetError("STEP and IGES files need the optional dependency cadquery-ocp "
                           "(OpenCASCADE): pip install 'funcnets[step]'.") from err
    return {"Message": Message, "BRep": BRep, "MakeFace": BRepBuilderAPI.BRepBuilderAPI_MakeFace,
            "MakeEdge": BRepBuilderAPI.BRepBuilderAPI_MakeEdge, "Geom": Geom, "IFSelect": IFSelect,
            "IGESControl": IGESControl, "IGESData": IGESData, "IGESSelect": IGESSelect, "Interface": Interface,
            "STEPControl": STEPControl, "StepData": StepData, "TopAbs": TopAbs, "TopExp": TopExp,
            "TopoDS": TopoDS, "col": collections, "gp": gp}


@contextlib.contextmanager
def _quiet(occ):
    """OCCT's messages (statistics, parse errors) off stdout while funcnets calls it; its printers restored."""
    messenger = occ["Message"].DefaultMessenger_s()
    printers = list(messenger.Printers())
    for printer in printers:
        messenger.RemovePrinter(printer)
    try:
        yield
    finally:
        for printer in printers:
            messenger.AddPrinter(printer)


def cad_format(path):
    """``"step"`` or ``"iges"`` from the suffix of ``path``; FileFormatError for any other."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in CAD_FORMATS:
        raise FileFormatError(f"{os.fspath(path)!r} is not a STEP or IGES file: use one of the "
                              f"suffixes {', '.join(CAD_FORMATS)}.")
    return CAD_FORMATS[suffix]


# ---------------------------------------------------------------------- writing
def write_cad(spline, path, fmt=None):
    """Write a :class:`BSplineSurface` or :class:`BSplineCurve` to a STEP or IGES file, atomically.

    ``fmt`` ("step" or "iges") defaults to the suffix of ``path``.
    """
    occ = _occt()
    fmt = fmt or cad_format(path)
    with _quiet(occ):
        if spline.control_points.ndim == 3:  # a surface's net (M, N, d); a curve's polygon is (n, d)
            shape = occ["MakeFace"](_geom_surface(occ, spline.as_3d()), 1e-7).Face()
        else:
            shape = occ["MakeEdge"](_geom_curve(occ, spline)).Edge()
        data = _step_bytes(occ, shape) if fmt == "step" else _iges_bytes(occ, shape)
    atomic_write(path, data)


def _knot_arrays(occ, knots):
    values, counts = np.unique(np.asarray(knots), return_counts=True)
    return _array(occ["col"].Array1_double, values.tolist()), _array(occ["col"].Array1_int, counts.tolist())


def _array(cls, values):
    out = cls(1, len(values))
    for k, value in enumerate(values, start=1):
        out.SetValue(k, value)
    return out


def _geom_surface(occ, surface):
    P, (M, N), (p, q) = surface.control_points, surface.size, surface.degree
    poles = occ["col"].Array2_gp_Pnt(1, M, 1, N)
    for i in range(M):
        for j in range(N):
            poles.SetValue(i + 1, j + 1, occ["gp"].gp_Pnt(*(float(c) for c in P[i, j])))
    (u, um), (v, vm) = (_knot_arrays(occ, k) for k in surface.knots)
    return occ["Geom"].Geom_BSplineSurface(poles, u, v, um, vm, p, q)


def _curve_points_3d(curve):
    """The control polygon in 3-D: ``d = 2`` gets ``z = 0``, ``d = 1`` the graph over its Greville abscissae."""
    P, p, knots = curve.control_points, curve.degree, curve.knots
    out = np.zeros((curve.size, 3))
    if curve.dim == 1:
        out[:, 0] = [knots[i + 1 : i + p + 1].mean() if p else (knots[i] + knots[i + 1]) / 2
                     for i in range(curve.size)]
        out[:, 1] = P[:, 0]
    else:
        out[:, : curve.dim] = P
    return out


def _geom_curve(occ, curve):
    poles = _array(occ["col"].Array1_gp_Pnt,
                   [occ["gp"].gp_Pnt(*(float(c) for c in point)) for point in _curve_points_3d(curve)])
    knots, mults = _knot_arrays(occ, curve.knots)
    return occ["Geom"].Geom_BSplineCurve(poles, knots, mults, curve.degree)


def _step_bytes(occ, shape):
    writer = occ["STEPControl"].STEPControl_Writer()
    if writer.Transfer(shape, occ["STEPControl"].STEPControl_AsIs) != occ["IFSelect"].IFSelect_RetDone:
        raise FuncNetError("OpenCASCADE could not translate the spline to STEP.")  # pragma: no cover
    text = occ["StepData"].StepData_StepWriter(writer.Model())
    text.FloatWriter().SetFormat(f"%.{_DIGITS}g", True)
    text.SendModel(writer.WS().Protocol())
    return _printed(text)


def _iges_bytes(occ, shape):
    writer = occ["IGESControl"].IGESControl_Writer()
    if not writer.AddShape(shape):
        raise FuncNetError("OpenCASCADE could not translate the spline to IGES.")  # pragma: no cover
    writer.ComputeModel()
    text = occ["IGESData"].IGESData_IGESWriter(writer.Model())
    text.FloatWriter().SetFormat(f"%.{_DIGITS}g", True)
    text.SendModel(occ["IGESSelect"].IGESSelect_WorkLibrary.DefineProtocol_s())
    return _printed(text)


def _printed(text_writer):
    buffer = io.BytesIO()
    if not text_writer.Print(buffer):
        raise FuncNetError("OpenCASCADE could not print the file.")  # pragma: no cover
    return buffer.getvalue()


# ---------------------------------------------------------------------- reading
def read_cad(path, cls, fmt=None):
    """The B-spline surfaces (``cls`` a :class:`BSplineSurface`) or free curves (a :class:`BSplineCurve`)
    of a STEP or IGES file.

    ``fmt`` ("step" or "iges") defaults to the suffix of ``path``.  Returns a
    list of ``cls``, in file order; FileFormatError if the file cannot be read.
    """
    occ = _occt()
    fmt = fmt or cad_format(path)
    with _quiet(occ):
        return _read(occ, os.fspath(path), cls, fmt)


def _kind(cls):
    return "surface" if hasattr(cls, "as_3d") else "curve"


def _read(occ, name, cls, fmt):
    if not os.path.isfile(name):
        raise FileFormatError(f"Cannot read {fmt.upper()} file {name!r}: no such file.")
    reader = (occ["STEPControl"].STEPControl_Reader() if fmt == "step"
              else occ["IGESControl"].IGESControl_Reader())
    if reader.ReadFile(name) != occ["IFSelect"].IFSelect_RetDone:
        raise FileFormatError(f"{name!r} is not a readable {fmt.upper()} file (OpenCASCADE refused it).")
    with _iges_splines_whole(occ, fmt):
        reader.TransferRoots()
    shape = reader.OneShape()
    TopAbs, tool, topods = occ["TopAbs"], occ["BRep"].BRep_Tool, occ["TopoDS"].TopoDS
    found = []
    if _kind(cls) == "surface":
        for face in _distinct(occ, shape, TopAbs.TopAbs_FACE):
            geom = tool.Surface_s(topods.Face(face))
            if isinstance(geom, occ["Geom"].Geom_BSplineSurface):
                found.append(_surface_from_geom(geom, name, cls))
    else:
        for edge in _distinct(occ, shape, TopAbs.TopAbs_EDGE, TopAbs.TopAbs_FACE):  # on no face
            geom = tool.Curve_s(topods.Edge(edge), 0.0, 0.0)
            geom = geom.BasisCurve() if hasattr(geom, "BasisCurve") else geom  # a trimmed curve
            if isinstance(geom, occ["Geom"].Geom_BSplineCurve):
                found.append(_curve_from_geom(geom, name, cls))
    return found


@contextlib.contextmanager
def _iges_splines_whole(occ, fmt):
    """OCCT's IGES reader splits splines at their C0/C1 knots unless told not to; the setting is restored."""
    static, key = occ["Interface"].Interface_Static, "read.iges.bspline.continuity"
    before = static.IVal_s(key) if fmt == "iges" else None
    if before is not None:
        static.SetIVal_s(key, 0)
    try:
        yield
    finally:
        if before is not None:
            static.SetIVal_s(key, before)


def _distinct(occ, shape, what, avoid=None):
    """The sub-shapes of type ``what`` of ``shape``, each once (a wire read from IGES repeats its edge)."""
    walk = occ["TopExp"].TopExp_Explorer(shape, what) if avoid is None else \
        occ["TopExp"].TopExp_Explorer(shape, what, avoid)
    seen = []
    while walk.More():
        current = walk.Current()
        if not any(current.IsSame(other) for other in seen):
            seen.append(current)
        walk.Next()
    return seen


def _clamped_knots(values, mults, what):
    """The full knot vector on [0, 1] and the original range."""
    knots = np.repeat(np.array(values, dtype=float), mults)
    lo, hi = float(knots[0]), float(knots[-1])
    if not hi > lo:
        raise FileFormatError(f"{what} has an empty parameter range [{lo}, {hi}].")
    return (knots - lo) / (hi - lo), [lo, hi]


def _surface_from_geom(geom, name, cls):
    if geom.IsURational() or geom.IsVRational():
        raise FileFormatError(f"{name!r} holds a rational (NURBS) surface; funcnets reads "
                              "non-rational B-spline surfaces only.")
    for periodic, clamp in ((geom.IsUPeriodic(), geom.SetUNotPeriodic), (geom.IsVPeriodic(), geom.SetVNotPeriodic)):
        if periodic:
            clamp()
    M, N = geom.NbUPoles(), geom.NbVPoles()
    P = np.array([[_xyz(geom.Pole(i, j)) for j in range(1, N + 1)] for i in range(1, M + 1)])
    U, u_range = _clamped_knots([geom.UKnot(k) for k in range(1, geom.NbUKnots() + 1)],
                                [geom.UMultiplicity(k) for k in range(1, geom.NbUKnots() + 1)],
                                f"A surface of {name!r}")
    V, v_range = _clamped_knots([geom.VKnot(k) for k in range(1, geom.NbVKnots() + 1)],
                                [geom.VMultiplicity(k) for k in range(1, geom.NbVKnots() + 1)],
                                f"A surface of {name!r}")
    try:
        return cls(P, (U, V), (geom.UDegree(), geom.VDegree()),
                              {"source": name, "parameter_range": [u_range, v_range]})
    except FuncNetError as err:
        raise FileFormatError(f"A surface of {name!r} is not a clamped B-spline surface: {err}") from err


def _curve_from_geom(geom, name, cls):
    if geom.IsRational():
        raise FileFormatError(f"{name!r} holds a rational (NURBS) curve; funcnets reads "
                              "non-rational B-spline curves only.")
    if geom.IsPeriodic():
        geom.SetNotPeriodic()
    P = np.array([_xyz(geom.Pole(i)) for i in range(1, geom.NbPoles() + 1)])
    knots, s_range = _clamped_knots([geom.Knot(k) for k in range(1, geom.NbKnots() + 1)],
                                    [geom.Multiplicity(k) for k in range(1, geom.NbKnots() + 1)],
                                    f"A curve of {name!r}")
    try:
        return cls(P, knots, geom.Degree(), {"source": name, "parameter_range": s_range})
    except FuncNetError as err:
        raise FileFormatError(f"A curve of {name!r} is not a clamped B-spline curve: {err}") from err


def _xyz(point):
    return point.X(), point.Y(), point.Z()


def read_one(path, cls, index=None, fmt=None):
    """The one B-spline ``cls`` of ``path`` (or the ``index``-th); FileFormatError naming the count."""
    kind = _kind(cls)
    if index is not None:
        index = check_int(index, "index", f"{cls.__name__}.from_{fmt or 'step'}", minimum=0)
    found = read_cad(path, cls, fmt)
    if index is None:
        if len(found) != 1:
            raise FileFormatError(
                f"{os.fspath(path)!r} holds {len(found)} B-spline {kind}s; pass index=k to choose one"
                if found else f"{os.fspath(path)!r} holds no non-rational B-spline {kind}.")
        return found[0]
    if index >= len(found):
        raise FileFormatError(f"{os.fspath(path)!r} holds {len(found)} B-spline {kind}s; "
                              f"index {index} is out of range.")
    return found[index]
