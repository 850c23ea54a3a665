"""Export of B-spline surfaces: Rhino ``.3dm`` (exact NURBS) and meshes (OBJ, STL).

A :class:`~funcnets.surface.nurbs.NURBSSurface` is written rational, its
weights with it (openNURBS stores the homogeneous points ``(w x, w y, w z, w)``).
Rhino's knot convention drops the first and last knot of the textbook
vector: a direction with ``M`` control points of degree ``p`` stores
``M + p - 1`` knots (``U[1:-1]``).  Surfaces of ``d < 3`` are lifted to 3-D
first (:meth:`BSplineSurface.as_3d`: heights become the graph ``(s, t, z)``).

Meshes sample the surface on a uniform ``resolution x resolution`` parameter
grid and split each cell into two triangles, counter-clockwise seen from the
side the normal ``S_s x S_t`` points to.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> from funcnets.surface import BSplineSurface
>>> from funcnets.surface.knots import uniform_knots
>>> surf = BSplineSurface(np.random.default_rng(0).random((5, 5)),
...                       (uniform_knots(5, 3), uniform_knots(5, 3)), 3)
>>> path = os.path.join(tempfile.mkdtemp(), "patch.obj")
>>> write_obj(surf, path, resolution=4)
>>> text = open(path).read()
>>> text.count("\\nv "), text.count("\\nf ")
(16, 18)
"""

import os
import tempfile

import numpy as np

from ..errors import FileFormatError, FuncNetError
from .._io import atomic_write
from .._validation import check_int

__all__ = ["write_3dm", "to_rhino", "write_obj", "write_stl", "read_stl", "mesh"]


def to_rhino(surface):
    """The surface as a clamped ``rhino3dm.NurbsSurface``: rational with a NURBSSurface's weights."""
    try:
        import rhino3dm
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise FuncNetError(
            "Writing .3dm files needs the optional dependency rhino3dm: "
            "pip install 'funcnets[cad]'."
        ) from err
    surf3 = surface.as_3d()
    (M, N), (p, q) = surf3.size, surf3.degree
    U, V = surf3.knots
    weights = getattr(surf3, "weights", None)  # a NURBSSurface's; a BSplineSurface has none
    W = np.ones((M, N)) if weights is None else weights
    nurbs = rhino3dm.NurbsSurface.Create(3, weights is not None, p + 1, q + 1, M, N)
    for k, value in enumerate(U[1:-1]):
        nurbs.KnotsU[k] = float(value)
    for k, value in enumerate(V[1:-1]):
        nurbs.KnotsV[k] = float(value)
    P = surf3.control_points
    for i in range(M):
        for j in range(N):
            w = float(W[i, j])  # openNURBS keeps homogeneous control points (w x, w y, w z, w)
            x, y, z = (float(c) * w for c in P[i, j])
            nurbs.Points[i, j] = rhino3dm.Point4d(x, y, z, w)
    if not nurbs.IsValid:  # pragma: no cover - guarded by BSplineSurface validation
        raise FuncNetError("rhino3dm rejected the NURBS surface as invalid.")
    return nurbs


def write_3dm(surface, path):
    """Write ``surface`` to a Rhino ``.3dm`` file (version 7), atomically."""
    import rhino3dm

    model = rhino3dm.File3dm()
    model.Objects.AddSurface(to_rhino(surface))
    with tempfile.TemporaryDirectory() as tmp:
        scratch = os.path.join(tmp, "surface.3dm")
        if not model.Write(scratch, 7):  # pragma: no cover
            raise FuncNetError(f"rhino3dm could not write {path!r}.")
        with open(scratch, "rb") as handle:
            atomic_write(path, handle.read())


def mesh(surface, resolution=64):
    """Vertices ``(r*r, 3)`` and triangles ``(2(r-1)^2, 3)`` sampling the surface."""
    r = check_int(resolution, "resolution", "mesh", minimum=2)
    grid = np.linspace(0.0, 1.0, r)
    vertices = surface.as_3d()(grid, grid, grid=True).reshape(r * r, 3)
    a = (np.arange(r - 1)[:, None] * r + np.arange(r - 1)[None, :]).ravel()
    b, c, d = a + r, a + r + 1, a + 1  # (i+1, j), (i+1, j+1), (i, j+1)
    faces = np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])
    return vertices, faces


def write_obj(surface, path, resolution=64):
    """Write a Wavefront OBJ mesh (1-based face indices)."""
    vertices, faces = mesh(surface, resolution)
    lines = ["# funcnets B-spline surface mesh"]
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += [f"f {i} {j} {k}" for i, j, k in faces + 1]
    atomic_write(path, "\n".join(lines) + "\n")


def write_stl(surface, path, resolution=64):
    """Write a binary STL mesh (facet normals from the triangle winding)."""
    vertices, faces = mesh(surface, resolution)
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    body = np.zeros(len(faces), dtype=record)
    body["n"], body["v"] = normal, tri
    header = b"funcnets B-spline surface mesh".ljust(80, b" ")
    atomic_write(path, header + np.uint32(len(faces)).tobytes() + body.tobytes())


def read_stl(path):
    """Triangles ``(n, 3, 3)`` of a binary STL written by :func:`write_stl`."""
    with open(path, "rb") as handle:
        data = handle.read()
    if len(data) < 84:
        raise FileFormatError(f"{path!r} is too short to be a binary STL file.")
    count = int(np.frombuffer(data[80:84], "<u4")[0])
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(data[84 : 84 + count * record.itemsize], record)["v"]
