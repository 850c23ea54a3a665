"""Interactive 3-D views of a B-spline surface with pyvista (optional extra ``view``).

:func:`to_pyvista` returns a ``pyvista.MultiBlock`` that a notebook can
rotate (``surface.to_pyvista().plot()``, or any VTK tool):

``"surface"``
    The triangulated surface (:func:`funcnets.surface.export.mesh`: a
    ``resolution x resolution`` parameter grid, two triangles a cell), with
    the point arrays ``"s"``, ``"t"`` (the parameters) and ``"height"`` (z).
``"control_net"``
    The control points, joined along both index directions by lines.
``"data"`` (only with data)
    The points fitted (``points=``, or those of a surface fitted in this
    session: ``S(s, t) + residuals``), with the point array ``"distance"``
    (the length of each residual, when it is known).
"""

import numpy as np

from ..errors import DataError, FuncNetError
from .export import mesh

__all__ = ["to_pyvista"]


def _pyvista():
    try:
        import pyvista
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise FuncNetError("to_pyvista needs the optional dependency pyvista: "
                           "pip install 'funcnets[view]'.") from err
    return pyvista


def to_pyvista(surface, resolution=64, points=None):
    """The surface, its control net and its data as a ``pyvista.MultiBlock`` (see the module)."""
    pv = _pyvista()
    vertices, faces = mesh(surface, resolution)
    sheet = pv.PolyData(vertices, np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    grid = np.linspace(0.0, 1.0, int(np.sqrt(len(vertices))))
    sheet.point_data["s"] = np.repeat(grid, len(grid))
    sheet.point_data["t"] = np.tile(grid, len(grid))
    sheet.point_data["height"] = vertices[:, 2]
    blocks = pv.MultiBlock()
    blocks["surface"] = sheet
    blocks["control_net"] = _net(pv, surface.as_3d().control_points)
    data, distance = _data(surface, points)
    if data is not None:
        cloud = pv.PolyData(data)
        if distance is not None:
            cloud.point_data["distance"] = distance
        blocks["data"] = cloud
    return blocks


def _net(pv, P):
    """The control net as lines: each row and each column of ``P`` (M, N, 3) a polyline."""
    M, N = P.shape[:2]
    index = np.arange(M * N).reshape(M, N)
    lines = [np.r_[N, index[i]] for i in range(M)] + [np.r_[M, index[:, j]] for j in range(N)]
    return pv.PolyData(P.reshape(M * N, 3), lines=np.concatenate(lines))


def _data(surface, points):
    """The data points in 3-D and their distances to the surface (None where unknown)."""
    if points is not None:
        return _as_3d(np.asarray(points, dtype=float), surface), None
    residuals = surface.residuals
    if residuals is None:
        return None, None
    s, t = surface.parameters
    grid = residuals.ndim == 3
    fitted = surface(s, t, grid=grid) + residuals
    fitted = fitted.reshape(-1, surface.dim)
    distance = np.linalg.norm(residuals.reshape(-1, surface.dim), axis=1)
    if surface.dim == 1:  # heights over the parameters
        ss, tt = np.meshgrid(s, t, indexing="ij") if grid else (s, t)
        fitted = np.c_[np.ravel(ss), np.ravel(tt), fitted]
    return _as_3d(fitted, surface), distance


def _as_3d(points, surface):
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise DataError(f"points must be an (n, 2) or (n, 3) array. Got shape {points.shape} instead.")
    return points if points.shape[1] == 3 else np.c_[points, np.zeros(len(points))]
