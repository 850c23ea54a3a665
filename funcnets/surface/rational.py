"""Rational (NURBS) fitting: the homogeneous linear fit through the engine, then the weights refined.

``fit_surface(..., rational=True)`` and ``fit_curve(..., rational=True)`` run
three stages on the data ``x_k`` at parameters ``(s_k, t_k)``:

1. **Linear, through the engine.**  The network
   :func:`funcnets.models.rational_surface` (or ``rational_curve``) states
   ``x W(s, t) - N(s, t) = 0`` with ``W`` and each coordinate of ``N`` tensor
   products of the B-spline families, linear in the weights ``w_ij`` and the
   homogeneous control points ``N_ij = w_ij P_ij``.  :func:`funcnets.simplify`
   returns it unchanged (no functional equation: it is already Fig. 2's form)
   and :func:`funcnets.fit` solves the homogeneous least squares with the scale
   gauge ``sum_ij w_ij = M N`` (a constraint row).  This is the *algebraic*
   error ``|W x - N|``, which weighs points by ``W``.
2. **Weights on the geometric error** (variable projection, Golub and
   Pereyra), from the linear fit's weights and from weights 1 (the
   polynomial fit; the better end goes on).  For fixed weights the control
   points are linear least squares on the rational basis ``R_ij = w_ij B_ij / W``; the weights are optimized on
   what that leaves, ``sum_k |x_k - S(s_k, t_k)|^2``, by
   ``scipy.optimize.least_squares`` in ``z = log w`` (weights stay positive)
   with Kaufman's Jacobian.
3. **Parameters with the net** (orthogonal distance regression).  The
   chord or plane parameters of the data are not those of a rational shape
   (the angle of a circle is not a rational function of the NURBS
   parameter), so the weights alone cannot reach the exact shape.
   Levenberg-Marquardt then moves the control points, the log-weights and
   every point's parameters together on ``sum_k |x_k - S(u_k)|^2``, the
   parameters eliminated point by point (:class:`_Orthogonal`), for at most
   :data:`ROUNDS` steps (``iterations=0`` skips the stage), until a step
   gains less than :data:`GAIN` of the cost.  :func:`gauges` fixes the
   weights' scale and, in a Bezier direction, the Moebius
   reparameterization.  On points that reach the rim of the patch (grids)
   it converges in about 10 steps to rounding; on scattered points inside
   the patch, whose rim the data hold only weakly, it converges slowly
   (docs/nurbs.md).  Moving the parameters
   alone (foot-point rounds between fits, as ``params="plane"`` does) was
   tried first: on a quarter circle it was still at 1e-3 after 60 rounds.
   A grid's points are parameterized one by one here (the result's
   ``parameters`` are per point).

Weights must be positive: a linear fit that leaves a weight ``<= 0`` (the
denominator would vanish or change sign inside the patch) is refused by name
(:class:`~funcnets.errors.FitError`) -- use fewer control points or a
polynomial fit.

What ``rational=True`` takes: grids, scattered points and heights, point
``weights``, every parameterization and knot rule.  Not (refused by name):
``smoothing`` (the roughness penalties are quadratic in the control points,
not in the rational surface), prescribed ``curves``, streamed points; size
selection (:func:`~funcnets.surface.select_surface`) has no rational option.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> theta = np.linspace(0, np.pi / 2, 25)
>>> arc = fn.surface.fit_curve(np.c_[np.cos(theta), np.sin(theta)], size=3, degree=2, rational=True)
>>> arc
NURBSCurve(size=3, degree=2, dim=2)
>>> r = np.hypot(*arc(np.linspace(0, 1, 200)).T)          # on the unit circle everywhere
>>> bool(np.max(np.abs(r - 1)) < 1e-10), np.round(arc.weights / arc.weights[0], 8).tolist()
(True, [1.0, 0.70710678, 1.0])
"""

from functools import lru_cache
from math import comb

import numpy as np
import scipy.optimize
from scipy.interpolate import BSpline

from .._progress import progress
from ..errors import DataError, FileFormatError, FitError, ParameterError, SingularSystemError
from .. import bases, models
from ..learn import fit
from ..simplify import simplify

__all__ = ["basis_values", "rational_derivatives", "check_positive_weights", "rational_network",
           "rational_curve_network", "linear_rational", "check_weights_positive", "refine_weights",
           "gauges", "fit_weights_and_parameters", "tensor_rows", "fit_rational_curve",
           "check_rational_options", "ROUNDS"]

#: The parameter rounds stop when a round lowers the RMS distance by less than this fraction of it.
#: Levenberg-Marquardt steps of stage 3 unless ``iterations`` says otherwise (it stops earlier
#: when a step gains less than GAIN of the cost, or the distance is zero to rounding).
ROUNDS = 300
#: A step that lowers the squared distances by less than this fraction of them ends stage 3.
GAIN = 1e-5
#: The Levenberg part of the damping (relative to the largest diagonal entry): it keeps the damped
#: system regular along directions the data leave free.
FLOOR = 1e-12
#: A point's own block is kept at least this fraction of the typical one (relative to the median).
POINT_FLOOR = 1e-8


def basis_values(knots, degree, x, nu=0):
    """The ``nu``-th derivatives of every B-spline of ``(knots, degree)`` at ``x``: dense ``(len(x), n)``."""
    n = len(knots) - degree - 1
    x = np.asarray(x, dtype=float).ravel()
    if nu > degree:
        return np.zeros((x.size, n))
    if nu == 0:
        return BSpline.design_matrix(x, knots, degree).toarray()
    return BSpline(knots, np.eye(n), degree, extrapolate=True)(x, nu)


def check_positive_weights(weights, shape, owner):
    """``weights`` as a finite, positive float array of ``shape``, or DataError naming the first bad one."""
    w = np.array(weights, dtype=float)
    if w.shape != tuple(shape):
        raise DataError(f"The weights of a {owner} must have shape {tuple(shape)}, one per control "
                        f"point. Got shape {w.shape} instead.")
    bad = ~(np.isfinite(w) & (w > 0))
    if np.any(bad):
        index = tuple(int(k) for k in np.argwhere(bad)[0])
        raise DataError(f"The weights of a {owner} must be finite and positive: weight {index} is "
                        f"{float(w[index])!r}. Use positive weights (a non-positive weight makes the "
                        "denominator vanish or change sign).")
    return w


def rational_derivatives(H, ds, dt):
    """The partials ``d^(a+b) S / ds^a dt^b`` for ``a <= ds``, ``b <= dt`` from homogeneous ones.

    ``H[a][b]`` is the ``(n, d + 1)`` partial of the homogeneous map
    ``(w S, w)``; returns ``S[a][b]`` (``(n, d)``), NURBS Book Algorithm A4.4.
    """
    S = [[None] * (dt + 1) for _ in range(ds + 1)]
    w = H[0][0][:, -1:]
    for a in range(ds + 1):
        for b in range(dt + 1):
            v = H[a][b][:, :-1].copy()
            for j in range(1, b + 1):
                v -= comb(b, j) * H[0][j][:, -1:] * S[a][b - j]
            for i in range(1, a + 1):
                v -= comb(a, i) * H[i][0][:, -1:] * S[a - i][b]
                for j in range(1, b + 1):
                    v -= comb(a, i) * comb(b, j) * H[i][j][:, -1:] * S[a - i][b - j]
            S[a][b] = v / w
    return S


NO_CAD = ("A NURBS {kind} has weights, and funcnets' {fmt} writer writes non-rational B-splines "
           "only (it would drop them); write it with to_3dm (Rhino keeps the weights) or to_json.")


def weights_field(data):
    if "weights" not in data:
        raise FileFormatError("The NURBS file has no 'weights' field; a NURBS needs one weight per "
                              "control point.")
    try:
        return np.array(data["weights"], dtype=float)
    except (TypeError, ValueError) as err:
        raise FileFormatError(f"The NURBS file's 'weights' are not numbers ({err}).") from None



@lru_cache(maxsize=64)
def rational_network(M, N, d):
    """The simplified :func:`funcnets.models.rational_surface` of ``M x N`` control points (cached)."""
    return simplify(models.rational_surface(M - 1, N - 1, d), cache=False)


@lru_cache(maxsize=64)
def rational_curve_network(M, d):
    """The simplified :func:`funcnets.models.rational_curve` of ``M`` control points (cached)."""
    return simplify(models.rational_curve(M - 1, d), cache=False)


def check_rational_options(smoothing=None, curves=None, owner="fit_surface"):
    """Refuse the options that ``rational=True`` does not take, by name."""
    if smoothing is not None:
        raise ParameterError(
            f"{owner}(..., rational=True) takes no 'smoothing': the roughness penalty is quadratic "
            "in the control points of a polynomial surface, not in a rational one. Fit without "
            "smoothing, or with rational=False.")
    if curves is not None:
        raise ParameterError(
            f"{owner}(..., rational=True) takes no prescribed 'curves': the curve constraints are "
            "linear in a polynomial net only. Fit with rational=False to interpolate curves.")


def linear_rational(network, data, family, n_weights, weights=None):
    """Stage 1: the engine's homogeneous fit ``x W - N = 0``; returns ``(w (K,), N (K, d))`` flat.

    ``data`` holds the inputs (``s`` [, ``t``], ``x_1 .. x_d``); the residual
    outputs are observed as zero and the gauge is ``sum w = K``.  Where
    the system is singular -- the data lie in a smaller rational space, as
    points of a polynomial surface do, so that ``W`` times any spline factor
    fits them too -- the weights start at 1 (one of the solutions) and ``N``
    is None.
    """
    d = sum(1 for name in data if name.startswith("x_"))
    n = len(data["s"])
    values = {**data, **{f"r_{k}": np.zeros(n) for k in range(1, d + 1)}}
    names = [c for c in network.network.constants if c.startswith("w_")]
    gauge = " + ".join(names) + f" - {n_weights}"
    try:
        fitted = fit(network, values, bases=family, constraints=[gauge], weights=weights)
    except SingularSystemError:  # the data leave the weights free (a polynomial fits them exactly)
        return np.ones(n_weights), None
    w = np.array([float(fitted.coefficients(c)) for c in names])
    N = np.column_stack([[float(fitted.coefficients(c.replace("w_", f"N{k}_", 1))) for c in names]
                         for k in range(1, d + 1)])
    return w, N


def check_weights_positive(w, shape):
    if np.sum(w) < 0:
        w = -w
    bad = np.flatnonzero(w <= 1e-12 * np.max(np.abs(w)))
    if bad.size:
        index = np.unravel_index(int(bad[0]), shape)
        name = "w_" + "_".join(str(int(i)) for i in index)
        raise FitError(
            f"The rational fit needs the weight {name} = {w[bad[0]] / np.mean(w):.3g} (relative to "
            f"their mean; {bad.size} of the {w.size} weights are <= 0): a NURBS needs positive "
            "weights, or its denominator vanishes inside the patch. Use fewer control points, "
            "other knots, or a polynomial fit (rational=False).")
    return w


class _Projected:
    """The geometric residual of a rational fit at fixed parameters, the control points projected out.

    ``B`` is the ``(n, K)`` tensor basis at the points, ``X`` the ``(n, d)``
    points, ``root`` the square roots of the point weights (or None).
    """

    def __init__(self, B, X, root):
        self.B, self.X, self.root = B, X, root

    def _rows(self, A):
        return A if self.root is None else A * self.root[:, None]

    def solve(self, z):
        """``(R, P, residual)`` for log-weights ``z``."""
        w = np.exp(z - z.max())
        R = self.B * w / (self.B @ w)[:, None]
        P = np.linalg.lstsq(self._rows(R), self._rows(self.X), rcond=None)[0]
        return R, P, self.X - R @ P

    def cost(self, w):
        """The squared geometric error at weights ``w``."""
        return float(np.sum(self._rows(self.solve(np.log(w))[2]) ** 2))

    def residual(self, z):
        _, _, e = self.solve(z)
        return np.r_[self._rows(e).ravel(), np.mean(z)]

    def jacobian(self, z):
        """Kaufman's Jacobian: ``-(I - Q Q^T) dR/dz_k P`` per weight, and the gauge row."""
        R, P, _ = self.solve(z)
        F = R @ P
        T = self._rows(R)[:, :, None] * (P[None, :, :] - F[:, None, :])  # (n, K, d): dR/dz_k P
        Q, _ = np.linalg.qr(self._rows(R))
        T = T - np.einsum("nr,rkd->nkd", Q, np.einsum("nr,nkd->rkd", Q, T))
        J = -T.transpose(0, 2, 1).reshape(-1, len(z))
        return np.vstack([J, np.full((1, len(z)), 1.0 / len(z))])


def refine_weights(B, X, w, root=None):
    """Stage 2: weights ``(K,)`` minimizing the geometric error at fixed parameters, and the control points.

    ``root``: the square roots of the point weights (or None).
    """
    problem = _Projected(B, X, root)
    z0 = np.log(w) - np.mean(np.log(w))
    result = scipy.optimize.least_squares(problem.residual, z0, jac=problem.jacobian, method="lm",
                                          xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    z = result.x if result.cost <= 0.5 * np.sum(problem.residual(z0) ** 2) else z0
    w = np.exp(z - z.max())
    _, P, _ = problem.solve(z)
    return w, P


def tensor_rows(Bs, Bt):
    """``(n, M N)`` rows ``B_i(s_k) B_j(t_k)`` of scattered points (column ``i N + j``)."""
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(Bs), -1)


def fit_weights_and_parameters(rows, X, u, w, point_weights, iterations, gauge):
    """Stages 2 and 3: ``(u, w, P, steps)``; ``rows(u)`` gives the basis rows and their parameter derivatives."""
    root = None if point_weights is None else np.sqrt(np.asarray(point_weights, dtype=float).ravel())
    B = rows(u)[0]
    # from the linear fit's weights and from weights 1 (the polynomial fit): the better one goes on
    w, P = min((refine_weights(B, X, start, root) for start in (w, np.ones_like(w))),
               key=lambda wP: _Projected(B, X, root).cost(wP[0]))
    limit = ROUNDS if iterations is None else int(iterations)
    return _Orthogonal(rows, X, root, gauge).solve(u, w, P, limit)


def gauges(shape, degree):
    """Rows ``G`` (over the log-weights, flat in C order) with ``G z = 0`` fixing what the data leave free.

    The first fixes the scale (``mean(z) = 0``).  A direction with a single
    knot span (``size = degree + 1``, a Bezier direction) has one more
    freedom when the parameters move: the Moebius reparameterization
    ``w_i -> c^i w_i`` gives the same shape.  Its row makes the end weights
    equal on average (``mean(z[0]) = mean(z[-1])`` along that direction, the
    standard form of a conic arc).  With more spans the reparameterization
    would move the knots, so there is no such freedom and no row.

    >>> gauges((3,), (2,)).round(3).tolist()
    [[0.333, 0.333, 0.333], [1.0, 0.0, -1.0]]
    """
    K = int(np.prod(shape))
    rows = [np.full(K, 1.0 / K)]
    for axis, (n, p) in enumerate(zip(shape, degree)):
        if n == p + 1 and n > 1:
            g = np.zeros(shape)
            first, last = [slice(None)] * len(shape), [slice(None)] * len(shape)
            first[axis], last[axis] = 0, n - 1
            g[tuple(first)], g[tuple(last)] = 1.0, -1.0
            rows.append(g.ravel() * (n / K))
    return np.array(rows)


class _Orthogonal:
    """Stage 3: Levenberg-Marquardt on control points, log-weights and every point's parameters.

    The residual is the geometric one, ``x_k - S(u_k)``.  Each point's
    parameters enter only its own residual, so the normal equations are
    solved with the parameters eliminated point by point (the Schur
    complement, as in bundle adjustment): one dense system of the size of
    the net per step, whatever the number of points.  Parameters are clipped
    to [0, 1]; the rows :func:`gauges` fix the weights' scale and, in a
    Bezier direction, the reparameterization.
    """

    def __init__(self, rows, X, root, gauge):
        self.rows, self.X, self.gauge = rows, X, gauge
        self.root = np.ones(len(X)) if root is None else root

    def evaluate(self, u, z, P):
        B, dB = self.rows(u)
        w = np.exp(z)
        W = B @ w
        R = B * w / W[:, None]
        F = R @ P
        T = [((dBk * w - R * (dBk @ w)[:, None]) / W[:, None]) @ P for dBk in dB]  # dS/du_m: (n, d) each
        return R, F, np.stack(T, axis=-1)

    def cost(self, u, z, P):
        """The squared distances, and the gauge rows' squares (the steps solve for both)."""
        _, F, _ = self.evaluate(u, z, P)
        return float(np.sum((self.root[:, None] * (self.X - F)) ** 2) + np.sum((self.gauge @ z) ** 2))

    def solve(self, u, w, P, limit):
        z = np.log(w)
        z = z - self.gauge[0] * (self.gauge[0] @ z) / (self.gauge[0] @ self.gauge[0])
        cost, lam, steps = self.cost(u, z, P), 1e-3, 0
        scale = max(float(np.sum(self.root[:, None] ** 2 * self.X ** 2)), 1e-300)
        for _ in progress(range(limit), total=limit, desc="rational: orthogonal distance"):
            if cost <= 1e-28 * scale:
                break
            step = self._step(u, z, P, lam)
            frozen = ((u <= 0.0) & (step[0] < 0)) | ((u >= 1.0) & (step[0] > 0))
            if np.any(frozen):  # parameters held at an end of [0, 1]: the step without them
                step = self._step(u, z, P, lam, frozen)
            trial = (np.clip(u + step[0], 0.0, 1.0), z + step[1], P + step[2])
            new = self.cost(*trial)
            if new < cost:
                gain = (cost - new) / cost
                u, z, P, cost, lam, steps = *trial, new, lam / 3, steps + 1
                if gain < GAIN:
                    break
            else:
                lam *= 4
                if lam > 1e12:
                    break
        return u, np.exp(z - z.max()), P, steps

    def _step(self, u, z, P, lam, frozen=None):
        R, F, T = self.evaluate(u, z, P)
        if frozen is not None:
            T = np.where(frozen[:, None, :], 0.0, T)
        n, K = R.shape
        d, m = P.shape[1], T.shape[-1]
        r = self.root
        e = r[:, None] * (self.X - F)                                          # (n, d)
        Jz = r[:, None, None] * (R[:, None, :] * (P.T[None, :, :] - F[:, :, None]))  # (n, d, K)
        Jp = r[:, None] * R                                                    # dF_kc / dP_jc
        Tu = r[:, None, None] * T                                              # (n, d, m)
        G = K * (d + 1)
        # global normal equations over (P (K d, ordered j*d + c), z (K))
        A = np.zeros((G, G))
        A[:K * d, :K * d] = np.kron(Jp.T @ Jp, np.eye(d))
        Jzf = Jz.reshape(n * d, K)
        Apz = np.tensordot(Jp, Jz, axes=(0, 0)).reshape(K * d, K)
        A[:K * d, K * d:], A[K * d:, :K * d] = Apz, Apz.T
        Gz = self.gauge
        A[K * d:, K * d:] = Jzf.T @ Jzf + Gz.T @ Gz
        b = np.r_[(Jp.T @ e).ravel(), Jzf.T @ e.ravel() - Gz.T @ (Gz @ z)]
        # per point: coupling with the globals, its own m x m block
        Bp = (Jp[:, :, None, None] * Tu[:, None, :, :]).reshape(n, K * d, m)
        Bz = np.matmul(Jz.transpose(0, 2, 1), Tu)
        Bk = np.concatenate([Bp, Bz], axis=1)                                  # (n, G, m)
        D = np.matmul(Tu.transpose(0, 2, 1), Tu)
        bu = np.matmul(Tu.transpose(0, 2, 1), e[:, :, None])[..., 0]
        diag = np.diagonal(A).copy()
        A[np.diag_indices(G)] += lam * (diag + FLOOR * max(diag.max(), 1e-300))
        # a point where S_s or S_t vanishes (a pole, a collapsed edge) leaves its parameter free: the
        # floor is relative to the typical block, so that its step stays small instead of blowing up
        typical = float(np.median(np.trace(D, axis1=1, axis2=2))) / m + 1e-300
        D = D + (lam * D * np.eye(m)) + (POINT_FLOOR * typical) * np.eye(m)
        if frozen is not None:
            D = D + frozen[:, :, None] * np.eye(m)  # a frozen parameter's block: 1, and no coupling
        Dinv = np.linalg.inv(D) if m > 0 else D                                # (n, m, m): 1 x 1 or 2 x 2 blocks
        BD = np.matmul(Bk, Dinv).transpose(1, 0, 2).reshape(G, n * m)
        S = A - BD @ Bk.transpose(1, 0, 2).reshape(G, n * m).T
        rhs = b - BD @ bu.ravel()
        dg = np.linalg.lstsq(S, rhs, rcond=None)[0]
        du = np.matmul(Dinv, (bu - np.matmul(Bk.transpose(0, 2, 1), dg))[:, :, None])[..., 0]
        return du, dg[K * d:], dg[:K * d].reshape(K, d)


def fit_rational_curve(X, s, U, degree, weights=None, iterations=None):
    """``(P (M, d), w (M,), final parameters, steps)`` of a rational curve fit to ``X`` at ``s``."""
    M = len(U) - degree - 1
    family = bases.BSpline(M, degree=degree, knots=np.asarray(U), domain=(0.0, 1.0))
    family.check_coverage(s)
    inputs = {"s": s, **{f"x_{k + 1}": X[:, k] for k in range(X.shape[1])}}
    w, _ = linear_rational(rational_curve_network(M, X.shape[1]), inputs, {"f": family}, M, weights)
    w = check_weights_positive(w, (M,))

    def rows(u):
        return basis_values(U, degree, u[:, 0]), [basis_values(U, degree, u[:, 0], 1)]

    u, w, P, steps = fit_weights_and_parameters(rows, X, s[:, None], w, weights, iterations,
                                                 gauges((M,), (degree,)))
    return P, w, u[:, 0], steps
