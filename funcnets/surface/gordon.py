"""Gordon-Coons surfaces: transfinite interpolation of a network of curves (paper Sec. 7).

Given curves ``g_i(t)`` meant to be the isoparametric curves ``v(s_i, t)`` and
curves ``f_j(s)`` meant to be ``v(s, t_j)``, with parameters ``s_0 < ... <
s_{M-1}`` and ``t_0 < ... < t_{N-1}`` in [0, 1], that meet where they cross
(the compatibility conditions, eq. 19 of Iglesias et al. 2004)::

    g_i(t_j) = f_j(s_i) = u_ij

Gordon's theorem (the paper's Theorem 3) gives a surface through all of them
for any *cardinal* blending functions (``phi_i(s_k) = delta_ik``,
``psi_j(t_l) = delta_jl``)::

    v(s, t) = sum_i g_i(t) phi_i(s) + sum_j f_j(s) psi_j(t) - sum_ij u_ij phi_i(s) psi_j(t)

that is, the Boolean sum of the surface skinned through the g's (first sum),
the surface skinned through the f's (second) minus their tensor-product
interpolant of the crossing points (third).  Here the blending functions are
the cardinal splines of degree ``min(blend_degree, M - 1)`` on clamped knots
placed by averaging the parameters (NURBS Book eq. 9.8): linear for two
curves (the Coons patch, :func:`coons_patch`), cubic from four curves on.

When every curve is a B-spline (``scipy.interpolate.BSpline`` with vector
coefficients, or a :class:`~funcnets.surface.curve.BSplineCurve`), the three
terms are B-spline surfaces and the result is returned as one exact
:class:`~funcnets.surface.BSplineSurface`: the curves of each family are
brought into their common spline space (knot insertion and degree elevation,
:func:`~funcnets.surface.curve.common_space`), and the three control nets are
moved into the spline space of their sum and added.  Otherwise the result is a
:class:`GordonSurface`, which evaluates the formula above.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> import funcnets as fn
>>> line = lambda a, b: BSpline([0, 0, 1, 1], np.array([a, b], dtype=float), 1)
>>> A, B, C, D = [0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]     # corners, D raised
>>> patch = fn.surface.coons_patch(line(A, C), line(B, D), line(A, B), line(C, D))
>>> patch, patch.control_points.reshape(4, 3).tolist()          # the bilinear patch
(BSplineSurface(size=(2, 2), degree=(1, 1), dim=3), [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
"""

import numpy as np
from scipy.interpolate import BSpline

from .._validation import check_int
from ..errors import DataError, ParameterError
from .bspline_surface import BSplineSurface, _params
from .curve import as_bspline, common_space, embedding_matrix

__all__ = ["gordon_surface", "coons_patch", "GordonSurface", "check_crossings", "curve_evaluator"]

#: Default tolerance of the compatibility conditions, relative to the size of the curve network.
TOLERANCE = 1e-8


def gordon_surface(g, s_values, f, t_values, *, tol=TOLERANCE, blend_degree=3):
    """The Gordon surface through two families of curves (Theorem 3).

    Parameters
    ----------
    g : list of curves
        ``g[i]`` is the curve ``t -> v(s_values[i], t)``: a
        ``scipy.interpolate.BSpline`` with coefficients ``(n, d)`` (or
        ``(n,)`` for ``d = 1``), a :class:`~funcnets.surface.curve.BSplineCurve`,
        or a callable mapping a 1-D array of parameters to an ``(n, d)`` array.
    s_values : array_like, shape (M,)
        Strictly increasing parameters in [0, 1], one per curve of ``g``.
    f : list of curves
        ``f[j]`` is the curve ``s -> v(s, t_values[j])``, as ``g``.
    t_values : array_like, shape (N,)
        Strictly increasing parameters in [0, 1], one per curve of ``f``.
    tol : float, default 1e-8
        Largest accepted distance ``|g_i(t_j) - f_j(s_i)|`` where two curves
        cross, relative to the size of the network (``max(1, largest
        coordinate magnitude of the crossing points)``).
    blend_degree : int, default 3
        Degree of the blending splines (at most ``M - 1`` in s, ``N - 1`` in t).

    Returns
    -------
    BSplineSurface or GordonSurface
        ``surf(s, t) -> (n, d)``: an exact B-spline surface when every curve
        is a B-spline clamped on [0, 1], else a :class:`GordonSurface`.  It
        interpolates every curve (up to the crossing mismatch, at most ``tol``).

    Raises
    ------
    DataError
        Empty families, lengths that differ from the parameters, parameters
        outside [0, 1] or not strictly increasing, curves returning the wrong
        shape or different dimensions, a B-spline curve not clamped on
        [0, 1], or two curves that do not meet (the message names the first
        such pair).

    Examples
    --------
    Three curves of a paraboloid in each direction; the Gordon surface passes
    through all six (and, the paraboloid being quadratic, is the paraboloid):

    >>> import numpy as np
    >>> v = lambda s, t: np.stack(np.broadcast_arrays(s, t, s**2 + t**2), axis=-1)
    >>> values = [0.0, 0.5, 1.0]
    >>> surf = gordon_surface([lambda t, s=s: v(s, t) for s in values], values,
    ...                       [lambda s, t=t: v(s, t) for t in values], values)
    >>> surf
    GordonSurface(curves=(3, 3), blend_degree=(2, 2), dim=3)
    >>> bool(np.allclose(surf([0.1, 0.7], [0.3, 0.9]), v(np.array([0.1, 0.7]), np.array([0.3, 0.9]))))
    True
    """
    tol = _check_tol(tol)
    blend_degree = check_int(blend_degree, "blend_degree", "gordon_surface", minimum=1)
    s_values = parameter_values(s_values, g, "s_values", "g")
    t_values = parameter_values(t_values, f, "t_values", "f")
    g_eval = [curve_evaluator(c, f"g[{i}]") for i, c in enumerate(g)]
    f_eval = [curve_evaluator(c, f"f[{j}]") for j, c in enumerate(f)]
    splines = ([as_bspline(c, f"g[{i}]") for i, c in enumerate(g)],
               [as_bspline(c, f"f[{j}]") for j, c in enumerate(f)])
    crossings = check_crossings(g_eval, s_values, f_eval, t_values, tol)
    blend_s = _Blending(s_values, min(blend_degree, len(s_values) - 1))
    blend_t = _Blending(t_values, min(blend_degree, len(t_values) - 1))
    if all(b is not None for family in splines for b in family):
        return _bspline_gordon(*splines, blend_s, blend_t, crossings)
    return GordonSurface(g_eval, f_eval, blend_s, blend_t, crossings)


def coons_patch(g0, g1, f0, f1, *, tol=TOLERANCE):
    """The bilinearly blended Coons patch of four boundary curves.

    ``g0(t) = v(0, t)``, ``g1(t) = v(1, t)``, ``f0(s) = v(s, 0)``,
    ``f1(s) = v(s, 1)``; the corners must agree (``g0(0) = f0(0)``, ...).
    It is :func:`gordon_surface` with ``M = N = 2`` curves at parameters 0 and
    1 and linear blending ``phi_0(s) = 1 - s``, ``phi_1(s) = s``::

        v = (1-s) g0(t) + s g1(t) + (1-t) f0(s) + t f1(s) - bilinear(corners)

    Curves are given as for :func:`gordon_surface`; four B-splines give an
    exact :class:`~funcnets.surface.BSplineSurface`.

    Examples
    --------
    >>> import numpy as np
    >>> arc = lambda x: np.c_[np.cos(np.pi / 2 * x), np.sin(np.pi / 2 * x), 0 * x]
    >>> g0 = lambda t: np.c_[0 * t, 0 * t, t]                  # the s = 0 edge: a segment
    >>> g1 = lambda t: arc(np.ones_like(t)) + np.c_[0 * t, 0 * t, t] - [1, 0, 0]
    >>> f0 = lambda s: arc(s) - [1, 0, 0]
    >>> f1 = lambda s: arc(s) - [1, 0, -1]
    >>> patch = coons_patch(g0, g1, f0, f1)
    >>> patch(1.0, [0.0, 0.5]).round(12).tolist()
    [[-1.0, 1.0, 0.0], [-1.0, 1.0, 0.5]]
    """
    return gordon_surface([g0, g1], [0.0, 1.0], [f0, f1], [0.0, 1.0], tol=tol, blend_degree=1)


class GordonSurface:
    """The Gordon surface of curves given as callables: ``surf(s, t) -> (n, d)``.

    Made by :func:`gordon_surface`; evaluates Theorem 3's formula with the
    cardinal blending splines.  ``s_values``, ``t_values``: the parameters of
    the curves; ``crossings``: the ``(M, N, d)`` points ``u_ij`` (the mean of
    ``g_i(t_j)`` and ``f_j(s_i)``); ``blend_degree``: the degrees of the
    blending splines in s and t.
    """

    def __init__(self, g_eval, f_eval, blend_s, blend_t, crossings):
        self._g, self._f, self._bs, self._bt = g_eval, f_eval, blend_s, blend_t
        self.crossings = crossings
        self.crossings.setflags(write=False)

    @property
    def s_values(self):
        return self._bs.values

    @property
    def t_values(self):
        return self._bt.values

    @property
    def blend_degree(self):
        return self._bs.degree, self._bt.degree

    @property
    def dim(self):
        return self.crossings.shape[2]

    def __repr__(self):
        M, N, d = self.crossings.shape
        return f"GordonSurface(curves=({M}, {N}), blend_degree={self.blend_degree}, dim={d})"

    def __call__(self, s, t, grid=False):
        """Evaluate at scattered parameters (``(n, d)``) or on a grid (``(n_s, n_t, d)``)."""
        if grid:
            s, t = _params(s, "s").ravel(), _params(t, "t").ravel()
            S, T = np.meshgrid(s, t, indexing="ij")
            return self(S.ravel(), T.ravel()).reshape(len(s), len(t), self.dim)
        s, t = np.broadcast_arrays(_params(s, "s"), _params(t, "t"))
        s, t = s.ravel(), t.ravel()
        phi, psi = self._bs.cardinal(s), self._bt.cardinal(t)          # (n, M), (n, N)
        G = np.stack([g(t) for g in self._g])                          # (M, n, d)
        F = np.stack([f(s) for f in self._f])                          # (N, n, d)
        return (np.einsum("nm,mnd->nd", phi, G) + np.einsum("nk,knd->nd", psi, F)
                - np.einsum("nm,nk,mkd->nd", phi, psi, self.crossings))


# ---------------------------------------------------------------------- checks
def parameter_values(values, curves, name, family):
    """``values`` as a strictly increasing float array in [0, 1], one per curve."""
    try:
        n_curves = len(curves)
    except TypeError:
        raise DataError(f"{family} must be a list of curves. Got {type(curves).__name__}.") from None
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise DataError(f"{name} must be a 1-D numeric array ({err}).") from None
    if n_curves == 0:
        raise DataError(f"{family} holds no curves; a curve network needs at least one curve in "
                        "each family.")
    if v.shape != (n_curves,):
        raise DataError(f"{name} must hold one parameter per curve of {family}: shape ({n_curves},). "
                        f"Got shape {v.shape} instead.")
    bad = ~((v >= 0) & (v <= 1))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise DataError(f"{name} must lie in [0, 1] (the surface's parameter square). "
                        f"Got {name}[{k}] = {v[k]!r}.")
    steps = np.flatnonzero(np.diff(v) <= 0)
    if steps.size:
        k = int(steps[0])
        raise DataError(
            f"{name} must be strictly increasing: {name}[{k + 1}] = {v[k + 1]:.6g} <= "
            f"{name}[{k}] = {v[k]:.6g}. List the curves of {family} in the order of their parameters."
        )
    return v


def curve_evaluator(curve, name):
    """A function ``x (n,) -> (n, d)`` evaluating ``curve``, with shape checks naming it."""
    if not callable(curve):
        raise DataError(f"The curve {name} must be a scipy BSpline, a BSplineCurve or a callable. "
                        f"Got {type(curve).__name__}.")

    def evaluate(x):
        x = np.asarray(x, dtype=float).ravel()
        try:
            y = np.asarray(curve(x), dtype=float)
        except Exception as err:  # a user's callable: say what it is called with
            raise DataError(
                f"The curve {name} failed when called with a 1-D array of {len(x)} parameters "
                f"({err!r}). Curves must map an array of parameters to an (n, d) array."
            ) from err
        if y.ndim == 1 and len(x) != 1 and y.shape == x.shape:
            y = y[:, None]
        if y.ndim == 1 and len(x) == 1:
            y = y[None, :]
        if y.ndim != 2 or y.shape[0] != len(x):
            raise DataError(f"The curve {name} must map {len(x)} parameters to a ({len(x)}, d) "
                            f"array. Got shape {y.shape} instead.")
        if not np.all(np.isfinite(y)):
            raise DataError(f"The curve {name} returned non-finite values (is it defined on [0, 1]?).")
        return y

    return evaluate


def check_crossings(g_eval, s_values, f_eval, t_values, tol=TOLERANCE, names=("g", "f")):
    """The crossing points ``u_ij`` ``(M, N, d)``, after checking eq. 19 to ``tol``.

    ``g_eval[i]`` and ``f_eval[j]`` are :func:`curve_evaluator` functions;
    ``names`` are the families' names in messages.  Raises DataError naming
    the first pair ``(i, j)`` (row by row) whose points ``g_i(t_j)`` and
    ``f_j(s_i)`` are farther apart than ``tol`` times ``max(1, largest
    coordinate magnitude)``, or the first curve whose dimension differs from
    that of the first g.
    """
    gn, fn_ = names
    G = [g(t_values) for g in g_eval]                     # g_i(t_j): (N, d) each
    F = [f(s_values) for f in f_eval]                     # f_j(s_i): (M, d) each
    dims = [(gn, i, a.shape[1]) for i, a in enumerate(G)] + [(fn_, j, b.shape[1]) for j, b in enumerate(F)]
    odd = [(fam, k, d) for fam, k, d in dims if d != dims[0][2]]
    if odd:
        fam, k, d = odd[0]
        raise DataError(f"Every curve must have the dimension of {gn}[0] (d = {dims[0][2]}); "
                        f"{fam}[{k}] has d = {d}.")
    G, F = np.stack(G), np.stack(F).transpose(1, 0, 2)    # both (M, N, d): [i, j]
    scale = max(1.0, float(np.max(np.abs(G))), float(np.max(np.abs(F))))
    gap = np.linalg.norm(G - F, axis=2)
    bad = np.argwhere(gap > tol * scale)
    if len(bad):
        i, j = (int(v) for v in bad[0])
        si, tj = f"{s_values[i]:.6g}", f"{t_values[j]:.6g}"
        raise DataError(
            f"The curves {gn}[{i}] (at s = {si}) and {fn_}[{j}] (at t = {tj}) do not meet: "
            f"{gn}[{i}]({tj}) = {_point(G[i, j])} but {fn_}[{j}]({si}) = {_point(F[i, j])}, "
            f"{gap[i, j]:.3g} apart (tolerance {tol * scale:.3g}). Gordon's compatibility "
            f"conditions (eq. 19) need g_i(t_j) = f_j(s_i) for every pair; {len(bad)} of the "
            f"{gap.size} pairs fail."
        )
    return (G + F) / 2


def _point(p):
    return "(" + ", ".join(f"{v:.6g}" for v in p[:3]) + (", ..." if len(p) > 3 else "") + ")"


def _check_tol(tol):
    ok = isinstance(tol, (int, float, np.floating)) and not isinstance(tol, bool) and np.isfinite(tol)
    if not ok or tol < 0:
        raise ParameterError(f"The 'tol' parameter of gordon_surface must be a float >= 0. "
                             f"Got {tol!r} instead.")
    return float(tol)


# ---------------------------------------------------------------------- blending
class _Blending:
    """The cardinal splines ``phi_i`` of ``values`` (``phi_i(values[k]) = delta_ik``).

    Degree ``degree`` on the clamped knots of the NURBS Book's averaging rule
    for interpolation (eq. 9.8), which satisfies the Schoenberg-Whitney
    condition for any strictly increasing values in [0, 1].
    """

    def __init__(self, values, degree):
        self.values, self.degree = values, degree
        inner = [values[j: j + degree].mean() for j in range(1, len(values) - degree)]
        self.knots = np.r_[np.zeros(degree + 1), inner, np.ones(degree + 1)]
        self.collocation = self.design(values)                        # [k, a] = B_a(values[k])

    def design(self, x):
        return BSpline.design_matrix(np.asarray(x, dtype=float), self.knots, self.degree).toarray()

    def interpolate(self, Y):
        """Control coefficients of the spline through ``Y[k]`` at ``values[k]`` (axis 0)."""
        flat = np.linalg.solve(self.collocation, Y.reshape(len(Y), -1))
        return flat.reshape(Y.shape)

    def cardinal(self, x):
        """``(len(x), M)``: the blending functions at ``x``."""
        return np.linalg.solve(self.collocation.T, self.design(x).T).T


# ---------------------------------------------------------------------- the exact B-spline case
def _family_space(splines):
    """Common ``(knots, degree)`` of a family of B-splines and their coefficients ``(K, n, d)``."""
    knots, degree = common_space([(t, k) for t, k, _ in splines])
    coef = [embedding_matrix(t, k, knots, degree) @ c for t, k, c in splines]
    return knots, degree, np.stack(coef)


def _bspline_gordon(g_splines, f_splines, blend_s, blend_t, crossings):
    """Theorem 3 with B-splines: the three control nets, moved into one space and added."""
    Vg, qg, G = _family_space(g_splines)                     # G[i]: coefficients of g_i in t
    Uf, pf, F = _family_space(f_splines)                     # F[j]: coefficients of f_j in s
    U, p = common_space([(Uf, pf), (blend_s.knots, blend_s.degree)])
    V, q = common_space([(Vg, qg), (blend_t.knots, blend_t.degree)])
    skin_g = blend_s.interpolate(G)                          # (M_b, n_g, d) over (blend_s, Vg)
    skin_f = blend_t.interpolate(F).transpose(1, 0, 2)       # (m_f, N_b, d) over (Uf, blend_t)
    corners = blend_t.interpolate(blend_s.interpolate(crossings).transpose(1, 0, 2)).transpose(1, 0, 2)
    lift = {
        "bs": embedding_matrix(blend_s.knots, blend_s.degree, U, p),
        "bt": embedding_matrix(blend_t.knots, blend_t.degree, V, q),
        "f": embedding_matrix(Uf, pf, U, p),
        "g": embedding_matrix(Vg, qg, V, q),
    }
    net = (_move(skin_g, lift["bs"], lift["g"]) + _move(skin_f, lift["f"], lift["bt"])
           - _move(corners, lift["bs"], lift["bt"]))
    meta = {"construction": "gordon", "s_values": blend_s.values.tolist(),
            "t_values": blend_t.values.tolist(), "blend_degree": [blend_s.degree, blend_t.degree]}
    return BSplineSurface(net, (U, V), (p, q), meta)


def _move(net, Rs, Rt):
    """The control net ``(m, n, d)`` in the spaces of ``Rs (M, m)`` and ``Rt (N, n)``."""
    return np.einsum("am,mnd,bn->abd", Rs, net, Rt)
