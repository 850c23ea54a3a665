"""Stage 2 of a rational fit: the geometric error, the parameters with the net (orthogonal distance regression).

The homogeneous linear fit (:mod:`funcnets.surface.rational`, stage 1)
weighs points by the denominator ``W``, and the chord or plane parameters of
the data are not those of a rational shape (the angle of a circle is not a
rational function of the NURBS parameter), so the weights alone cannot reach
the exact shape.  :func:`refine` starts from the linear fit's weights and
control points ``P = N / w`` and moves the control points, the log-weights
(so the weights stay positive) and every point's parameters together on
``sum_k |x_k - S(u_k)|^2`` by Levenberg-Marquardt (:class:`_Orthogonal`),
with the analytic Jacobian, the parameters eliminated point by point and the
reduced system built from Kronecker blocks (no Jacobian of the size of the
data is formed).

- It stops when a step gains less than :data:`GAIN` of the squared
  distances, at :data:`ROUNDS` steps, or at rounding; it does not run where
  the linear fit is already within :data:`EXACT` of the points (they lie on
  a NURBS at their parameters).  ``iterations=0`` holds the parameters (the
  net and the weights still move).
- The rim.  Parameters that start at an end of [0, 1] (a grid's rim, a
  curve's end points) stay there: the data's rim is the patch's, or a larger
  patch of the same shape would fit as well; the other parameters of that
  direction are kept in [0, 1].  In a direction where no point starts at an
  end (scattered points inside the patch, their own parameters given) the
  data do not hold the patch's rim: every patch of the same shape that covers
  them fits them (for a cylinder or a torus, any angle range), so the
  minimum is not isolated.  There the parameters move freely, beyond [0, 1]
  if the patch they converge to is smaller than the data, and at the end
  :func:`stretch` gives the same NURBS on a domain that covers them, mapped
  to [0, 1] (exactly: the end knots move, the pieces are the same
  polynomials).  Clipping them instead (as before) held points at an end of
  a patch too small for them, and the fit stalled near 1e-6.
- The damping.  A point's parameter block is damped with the net, in
  proportion to the damping (Marquardt's ``lam D`` and Levenberg's ``lam``
  times the typical block, so that a point on a degenerate edge or at a
  pole, where a tangent vanishes, takes small steps while the model is
  poor), and not at all once ``lam`` has fallen (a floor of
  :data:`POINT_FLOOR`): a fixed floor of 1e-8 damped the directions that the
  data determine only weakly for ever, and the fit crept.
- Where a direction's rim is free, the minimum is a curved family of
  patches, and the steps gain about half what the linear model predicts:
  there each step takes Transtrum and Sethna's geodesic acceleration
  (:meth:`_Orthogonal._accelerated`), and the torus reaches 1e-12 instead of
  creeping at 1e-10.
- :func:`gauges` fixes the weights' scale and, in a Bezier direction, the
  Moebius reparameterization, and :func:`standard_form` puts the result in
  that form exactly.

Moving the parameters alone (foot-point rounds between fits, as
``params="plane"`` does) was tried first: on a quarter circle it was still at
1e-3 after 60 rounds.
"""

import copy
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .._progress import progress

__all__ = ["ROUNDS", "GAIN", "EXACT", "basis_and_slope", "tensor_rows", "tensor_basis", "Refined", "refine",
           "stretch", "standard_form", "gauges"]

#: Levenberg-Marquardt steps of stage 2 at most, unless ``iterations`` says otherwise (it stops
#: earlier when a step gains less than GAIN of the cost, or the distance is zero to rounding).
ROUNDS = 300
#: A step that lowers the squared distances by less than this fraction of them (the RMS distance by
#: less than half of it) ends stage 2.
GAIN = 1e-2
#: The damping of the first step (relative to the diagonal of the normal equations).
LAM0 = 1e-5
#: A geodesic acceleration larger than this fraction of twice the step refuses the step.
ALPHA = 0.75
#: The Levenberg part of the damping (relative to the largest diagonal entry): it keeps the damped
#: system regular along directions the data leave free.
FLOOR = 1e-12
#: A point's own block is damped by ``lam`` times the typical one (its mean), and at least by this
#: fraction of it (a point where a tangent vanishes, a pole, stays regular as ``lam`` falls).
POINT_FLOOR = 1e-14
#: Stage 2 does not run where the homogeneous fit is within this fraction of the points' extent of
#: every point (the points lie on a NURBS at their parameters).
EXACT = 1e-12


def basis_and_slope(knots, degree, x):
    """Dense ``(B, dB)``, each ``(len(x), n)``: the B-splines of ``(knots, degree)`` and their first derivatives.

    The Cox-de Boor recursion (NURBS Book, Algorithms A2.2 and A2.3)
    vectorized over the points: the ``degree + 1`` nonzero functions of each
    point's knot span, and the derivatives from the values of one degree
    less.  ``x`` must lie in the knots' range; the last span is closed.

    >>> from scipy.interpolate import BSpline
    >>> knots = np.r_[0, 0, 0, 0.4, 1, 1, 1]
    >>> x = np.array([0.0, 0.3, 0.4, 1.0])
    >>> B, dB = basis_and_slope(knots, 2, x)
    >>> spline = BSpline(knots, np.eye(4), 2)
    >>> bool(np.allclose(B, spline(x)) and np.allclose(dB, spline(x, 1)))
    True
    """
    knots = np.asarray(knots, dtype=float)
    x = np.asarray(x, dtype=float).ravel()
    p, n = int(degree), len(knots) - int(degree) - 1
    span = np.clip(np.searchsorted(knots, x, side="right") - 1, p, n - 1)
    left = [None] + [x - knots[span + 1 - j] for j in range(1, p + 1)]
    right = [None] + [knots[span + j] - x for j in range(1, p + 1)]
    values, lower = [np.ones_like(x)], [np.ones_like(x)]
    for j in range(1, p + 1):
        lower = values
        saved, nxt = np.zeros_like(x), []
        for r in range(j):
            temp = lower[r] / (right[r + 1] + left[j - r])
            nxt.append(saved + right[r + 1] * temp)
            saved = left[j - r] * temp
        values = nxt + [saved]
    slopes = []
    for r in range(p + 1):  # function i = span - p + r, from the degree p - 1 values (functions span - p + 1 ..)
        i = span - p + r
        slope = np.zeros_like(x)
        if p > 0 and r > 0:
            gap = knots[i + p] - knots[i]
            slope += np.where(gap > 0, lower[r - 1] / np.where(gap > 0, gap, 1.0), 0.0)
        if p > 0 and r < p:
            gap = knots[i + p + 1] - knots[i + 1]
            slope -= np.where(gap > 0, lower[r] / np.where(gap > 0, gap, 1.0), 0.0)
        slopes.append(p * slope)
    B, dB = np.zeros((x.size, n)), np.zeros((x.size, n))
    rows, cols = np.arange(x.size)[:, None], span[:, None] - p + np.arange(p + 1)
    B[rows, cols], dB[rows, cols] = np.column_stack(values), np.column_stack(slopes)
    return B, dB


def tensor_rows(Bs, Bt):
    """``(n, M N)`` rows ``B_i(s_k) B_j(t_k)`` of scattered points (column ``i N + j``)."""
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(Bs), -1)


def tensor_basis(knots, degree):
    """``rows(u)``: the tensor-product basis rows at the parameters ``u`` ``(n, m)`` and their derivatives.

    ``knots`` and ``degree`` hold one knot vector and degree per direction
    (one: a curve, two: a surface); ``rows(u)`` returns ``(B, [dB/du_1, ..])``,
    each ``(n, K)`` with the columns in C order of the net.
    """
    def rows(u):
        pairs = [basis_and_slope(U, p, u[:, k]) for k, (U, p) in enumerate(zip(knots, degree))]
        if len(pairs) == 1:
            return pairs[0][0], [pairs[0][1]]
        (Bs, dBs), (Bt, dBt) = pairs
        return tensor_rows(Bs, Bt), [tensor_rows(dBs, Bt), tensor_rows(Bs, dBt)]
    return rows


class Refined(NamedTuple):
    """What :func:`refine` returns: the final net, knots and parameters, and the fitted points."""

    parameters: np.ndarray      #: ``(n, m)``, in [0, 1]
    weights: np.ndarray         #: ``(K,)``, flat in C order, largest 1
    control_points: np.ndarray  #: ``(K, d)``
    knots: list                 #: one knot vector per direction (moved only by :func:`stretch`)
    steps: int                  #: the accepted Levenberg-Marquardt steps
    fitted: np.ndarray          #: ``(n, d)``: the surface (curve) at the final parameters


def refine(knots, degree, X, u, w, N, point_weights=None, iterations=None):
    """Stage 2: a :class:`Refined` from the homogeneous fit's ``w`` and ``N`` (None: the polynomial fit).

    ``knots`` and ``degree`` hold one knot vector and one degree per
    direction (:func:`tensor_basis`); ``u`` ``(n, m)`` are the points'
    starting parameters.  Levenberg-Marquardt (:class:`_Orthogonal`) starts
    from the control points ``P = N / w``; where they already fit the points
    to :data:`EXACT` of their extent (the points lie on a NURBS at their
    parameters), it does not run.  ``iterations=0`` holds the parameters (only
    the net and the weights move, and ``steps`` is 0).  The knots come back
    changed only where the parameters left [0, 1] (:func:`stretch`); the
    result is in the standard form of :func:`gauges` (:func:`standard_form`).
    """
    knots = [np.asarray(U, dtype=float) for U in knots]
    shape = tuple(len(U) - p - 1 for U, p in zip(knots, degree))
    root = None if point_weights is None else np.sqrt(np.asarray(point_weights, dtype=float).ravel())
    hold = iterations is not None and int(iterations) == 0
    gauge = gauges(shape, degree)
    solver = _Orthogonal(tensor_basis(knots, degree), X, root, gauge[:1] if hold else gauge)
    z = np.log(w) - np.mean(np.log(w))  # the scale gauge (the first row of gauge)
    if N is None:  # weights 1: the polynomial least squares at the parameters
        B = solver.rows(u)[0] * solver.root[:, None]
        P = np.linalg.lstsq(B, X * solver.root[:, None], rcond=None)[0]
    else:
        P = N / w[:, None]
    state, steps = solver.state(u, z, P), 0
    if np.max(np.abs(state.e)) > EXACT * solver.extent:
        state, steps = solver.solve(state, ROUNDS if hold or iterations is None else int(iterations), hold)
    u, z, P = state.u, state.z, state.P
    if hold:  # the parameters are the given ones: no orthogonal steps to report
        return Refined(u, np.exp(z - z.max()), P, knots, 0, state.F)
    u, P, w, knots, clipped = stretch(u, P, np.exp(z), knots, degree)
    fitted = state.F
    if clipped:  # some parameters moved to an end of [0, 1]: the surface there, not where they were
        B = solver.rows(u)[0]
        fitted = (B * w) @ P / (B @ w)[:, None]
    u, z = standard_form(u, np.log(w), shape, degree)
    return Refined(u, np.exp(z - z.max()), P, knots, steps, fitted)


def stretch(u, P, w, knots, degree):
    """``(u, P, w, knots, clipped)``: the same NURBS on a domain that covers the parameters ``u``, mapped to [0, 1].

    In a direction where some parameters lie outside [0, 1] (the refinement
    leaves them free where no point holds the rim), the clamped end knots
    move to ``a = min(0, min u)`` and ``b = max(1, max u)``: the B-spline
    pieces are the same polynomials, continued beyond the old ends, so the
    homogeneous net on the new knots is found exactly by collocation at
    their Greville points; then knots and parameters are mapped from
    ``[a, b]`` to [0, 1].  Where that would leave a weight ``<= 0`` (the
    continued denominator vanishes), the parameters are clipped to [0, 1]
    instead (``clipped`` says so).  ``P`` ``(K, d)`` and ``w`` ``(K,)`` are
    flat in C order.

    >>> knots, u = [np.r_[0, 0, 1, 1.0]], np.array([[-0.5], [1.0]])
    >>> u2, P2, w2, (U2,), clipped = stretch(u, np.array([[0.0], [2.0]]), np.ones(2), knots, (1,))
    >>> u2.ravel().tolist(), P2.ravel().tolist(), U2.tolist(), clipped
    ([0.0, 1.0], [-1.0, 2.0], [0.0, 0.0, 1.0, 1.0], False)
    """
    u, knots, clipped = np.array(u, dtype=float), list(knots), False
    shape = tuple(len(U) - p - 1 for U, p in zip(knots, degree))
    H = np.concatenate([P * w[:, None], w[:, None]], axis=1).reshape(*shape, -1)
    for axis, (U, p) in enumerate(zip(knots, degree)):
        a, b = min(0.0, float(u[:, axis].min())), max(1.0, float(u[:, axis].max()))
        if a == 0.0 and b == 1.0:
            continue
        wide = np.r_[[a] * (p + 1), U[p + 1:len(U) - p - 1], [b] * (p + 1)]
        greville = np.array([wide[i + 1:i + p + 1].mean() if p else wide[i:i + 2].mean()
                             for i in range(shape[axis])])
        change = np.linalg.solve(basis_and_slope(wide, p, greville)[0], basis_and_slope(U, p, greville)[0])
        moved = np.moveaxis(np.tensordot(change, np.moveaxis(H, axis, 0), axes=1), 0, axis)
        if np.any(moved[..., -1] <= 0):
            u[:, axis], clipped = np.clip(u[:, axis], 0.0, 1.0), True
            continue
        H, knots[axis] = moved, (wide - a) / (b - a)
        u[:, axis] = (u[:, axis] - a) / (b - a)
    H = H.reshape(-1, H.shape[-1])
    return u, H[:, :-1] / H[:, -1:], H[:, -1], knots, clipped


def standard_form(u, z, shape, degree):
    """``(u, z)`` moved along the reparameterization that :func:`gauges` fixes, so that its rows hold exactly.

    In a Bezier direction (``size = degree + 1``) the weights ``c^i w_i``
    at the parameters ``u' = u / (c (1 - u) + u)`` are the same shape; ``c``
    makes the end weights equal on average (the standard form of a conic).
    ``z`` are the log-weights, flat in C order; ``u`` is ``(n, len(shape))``.

    >>> u, z = standard_form(np.array([[0.0], [0.5], [1.0]]), np.log([1.0, 1.0, 4.0]), (3,), (2,))
    >>> np.exp(z - z[0]).round(6).tolist(), u[:, 0].round(6).tolist()
    ([1.0, 0.5, 1.0], [0.0, 0.666667, 1.0])
    """
    u, z = np.array(u, dtype=float), np.array(z, dtype=float).reshape(shape)
    for axis, (n, p) in enumerate(zip(shape, degree)):
        if n == p + 1 and n > 1:
            first = np.take(z, 0, axis=axis).mean()
            last = np.take(z, n - 1, axis=axis).mean()
            log_c = (first - last) / (n - 1)
            power = np.arange(n).reshape([-1 if a == axis else 1 for a in range(len(shape))])
            z = z + power * log_c
            c, x = np.exp(log_c), u[:, axis]
            u[:, axis] = np.clip(x / (c * (1 - x) + x), 0.0, 1.0)
    return u, z.ravel() - z.mean()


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


class _State:
    """One point of the Levenberg-Marquardt path: the parameters, the net and what the steps need."""

    def __init__(self, u, z, P, rows, X, root, gauge):
        self.u, self.z, self.P = u, z, P
        self.B, self.dB = rows(u)
        self.w = np.exp(z)
        self.W = self.B @ self.w
        self.R = self.B * self.w / self.W[:, None]
        self.F = self.R @ P
        self.e = root[:, None] * (X - self.F)
        self.cost = float(np.sum(self.e ** 2) + np.sum((gauge @ z) ** 2))
        self._tangents = None

    def tangents(self):
        """``dS/du_m`` at the points: ``(n, d, m)`` (computed once)."""
        if self._tangents is None:
            self._tangents = self._slopes()
        return self._tangents

    def _slopes(self):
        return np.stack([((dB * self.w - self.R * (dB @ self.w)[:, None]) / self.W[:, None]) @ self.P
                         for dB in self.dB], axis=-1)


class _Orthogonal:
    """Stage 2: Levenberg-Marquardt on control points, log-weights and every point's parameters.

    The residual is the geometric one, ``x_k - S(u_k)``, with the analytic
    Jacobian: ``dS/dP_j = R_j`` (the same for every coordinate),
    ``dS/dz_j = R_j (P_j - S)`` and the surface's tangents for the
    parameters.  Each point's parameters enter only its own residual, so the
    normal equations are solved with the parameters eliminated point by point
    (the Schur complement, as in bundle adjustment): with ``E_k = T_k
    (T_k^T T_k)^-1 T_k^T`` (the damped projection onto point ``k``'s tangent
    plane) and ``Q_k = I - E_k`` the reduced system is ``sum_k J_k^T Q_k J_k``
    over the net alone, one dense system of the size of the net per step
    whatever the number of points, built from the ``(n, d, d)`` blocks
    ``Q_k`` and the Kronecker structure of ``dS/dP`` (no ``n x K d``
    Jacobian is formed).  Parameters are clipped to [0, 1]; the rows
    :func:`gauges` fix the weights' scale and, in a Bezier direction, the
    reparameterization.  It stops when a step lowers the squared distances by
    less than :data:`GAIN` of them, at :data:`ROUNDS` steps, or when they are
    zero to rounding.
    """

    def __init__(self, rows, X, root, gauge):
        self.rows, self.X, self.gauge = rows, X, gauge
        self.root = np.ones(len(X)) if root is None else root
        self.extent = max(float(np.max(np.ptp(X, axis=0))), 1e-300)

    def state(self, u, z, P):
        return _State(u, z, P, self.rows, self.X, self.root, self.gauge)

    def solve(self, state, limit, hold=False):
        """``(final state, steps)`` from ``state``; ``hold``: the parameters stay where they are."""
        lam, grow, steps = LAM0, 2.0, 0
        scale = max(float(np.sum(self.root[:, None] ** 2 * self.X ** 2)), 1e-300)
        # the points that start at an end of [0, 1] (a grid's rim, a curve's end points) stay there:
        # the data's rim is the patch's, or a larger patch of the same shape would fit them as well;
        # a direction that has such points keeps every parameter in [0, 1], the others leave them free
        rim = np.ones(state.u.shape, dtype=bool) if hold else (state.u <= 0.0) | (state.u >= 1.0)
        bounded = np.any(rim, axis=0)
        lo, hi = np.where(bounded, 0.0, -np.inf), np.where(bounded, 1.0, np.inf)
        held = rim
        # where no point holds a direction's rim, the minimum is a curved family of patches: the steps
        # follow its curvature (geodesic acceleration), or they gain half what the model predicts
        accelerate = not np.all(bounded)
        for _ in progress(range(limit), total=limit, desc="rational: orthogonal distance"):
            if state.cost <= 1e-28 * scale:
                break
            u = state.u
            # parameters at an end of [0, 1] that the last step pushed outwards are held from the start,
            # and released where the descent direction points back into [0, 1]
            g = np.einsum("ndm,nd->nm", state.tangents(), state.e)
            held = rim | (held & (((u <= lo) & (g <= 0)) | ((u >= hi) & (g >= 0))))
            frozen = held if np.any(held) else None
            *step, model = self._step(state, lam, frozen)
            out = ~held & (((u <= lo) & (step[0] < 0)) | ((u >= hi) & (step[0] > 0)))
            if np.any(out):  # held at an end of [0, 1]: the step without them
                held = frozen = held | out
                *step, model = self._step(state, lam, frozen)
            predicted = state.cost - model
            if predicted <= GAIN * state.cost and lam <= LAM0:  # the model itself gains too little
                break
            if accelerate:
                step = self._accelerated(state, step, lam, frozen)
                if step is None:  # the path bends too much for this damping
                    lam, grow = lam * grow, grow * 2
                    continue
            moved = u + step[0]
            trial = self.state(np.clip(moved, lo, hi), state.z + step[1], state.P + step[2])
            ratio = (state.cost - trial.cost) / max(predicted, 1e-300)
            if trial.cost < state.cost:
                gain = (state.cost - trial.cost) / state.cost
                state, steps = trial, steps + 1
                lam, grow = lam * max(1 / 3, 1 - (2 * min(ratio, 1.0) - 1) ** 3), 2.0  # Nielsen's rule
                held = held | (moved < lo) | (moved > hi)  # clipped: held until they point back in
                if gain < GAIN:
                    break
            else:
                lam, grow = lam * grow, grow * 2
                if lam > 1e12:
                    break
        return state, steps

    def _accelerated(self, state, step, lam, frozen):
        """``step`` with Transtrum and Sethna's geodesic acceleration, or None where it is too large.

        The second derivative of the points along the step, ``S_vv``, by
        central differences (a tenth of the step each way), and the
        acceleration ``a`` from the same damped system with ``S_vv`` for the
        residual; the step is ``v + a / 2``, refused where ``2 |a| > ALPHA |v|``.
        """
        h = 0.1
        plus, minus = (self.state(state.u + c * step[0], state.z + c * step[1], state.P + c * step[2])
                       for c in (h, -h))
        probe = copy.copy(state)  # the same point blocks; the residual S_vv, no gauge residual
        probe.e = self.root[:, None] * (plus.F - 2 * state.F + minus.F) / h ** 2
        probe.z = np.zeros_like(state.z)
        accel = [-a for a in self._step(probe, lam, frozen)[:3]]
        size = np.sqrt(sum(float(np.sum(v ** 2)) for v in step))
        if 2 * np.sqrt(sum(float(np.sum(a ** 2)) for a in accel)) > ALPHA * size:
            return None
        return [v + a / 2 for v, a in zip(step, accel)]

    def _step(self, state, lam, frozen=None):
        """``(du (n, m), dz (K,), dP (K, d))``: one damped Gauss-Newton step, the parameters eliminated.

        It is solved in homogeneous coordinates ``(N_j, w_j) = (w_j P_j,
        w_j)``, where a point's row of the Jacobian is a Kronecker product,
        ``J_k = b_k^T (x) M_k`` with ``b_k = B_k / W_k`` and ``M_k = [I,
        -S_k]``: the reduced system is ``sum_k (b_k b_k^T) (x) (M_k^T Q_k
        M_k)``, one product of the ``(n, K)`` rows with ``(n, K (d + 1)^2)``
        blocks.  The step goes back to ``(P, log w)`` (``dz = dw / w``, ``dP
        = (dN - P dw) / w``), so the weights stay positive.
        """
        R, P, F, e, z, w = state.R, state.P, state.F, state.e, state.z, state.w
        n, K = R.shape
        d = P.shape[1]
        r = self.root
        T = r[:, None, None] * state.tangents()                                 # (n, d, m)
        m = T.shape[-1]
        if frozen is not None:
            T = np.where(frozen[:, None, :], 0.0, T)
        # the point blocks are m x m (m <= 2) and d x d (d <= 3): written out over their entries, each
        # entry a vector over the points (numpy's stacked products of tiny matrices are slow)
        Tc = [np.ascontiguousarray(T[:, :, i]) for i in range(m)]              # the tangents, (n, d)
        D = [[np.sum(Tc[i] * Tc[j], axis=1) for j in range(m)] for i in range(m)]  # T^T T
        # a point where S_s or S_t vanishes (a pole, a collapsed edge) leaves its parameter free: its
        # damping is relative to the typical block and falls with lam, so that its step stays small
        # while the model is poor and the weakly determined directions converge once it is good
        typical = float(np.mean(sum(D[i][i] for i in range(m)))) / m + 1e-300
        for i in range(m):
            D[i][i] = D[i][i] * (1 + lam) + max(lam, POINT_FLOOR) * typical
            if frozen is not None:
                D[i][i] = D[i][i] + frozen[:, i]  # a frozen parameter's block: 1, and no coupling
        Dinv = _small_inverse(D)
        TD = [sum(Tc[j] * Dinv[j][i][:, None] for j in range(m)) for i in range(m)]  # T D^-1, (n, d)

        def project(v):  # Q v with Q = I - T D^-1 T^T (a point's residual off its tangent plane)
            return v - sum(TD[i] * np.sum(Tc[i] * v, axis=1)[:, None] for i in range(m))

        QF, Qe = project(F), project(e)
        h = d + 1
        # M_k^T Q_k M_k, its distinct entries (upper triangle, row by row): Q, -Q F and F^T Q F
        upper = []
        for i in range(h):
            for j in range(i, h):
                if j < d:
                    upper.append((i == j) - sum(TD[a][:, i] * Tc[a][:, j] for a in range(m)))
                else:
                    upper.append(-QF[:, i] if i < d else np.sum(F * QF, axis=1))
        iu, ju = np.triu_indices(h)
        b = (r / state.W)[:, None] * state.B
        upper = (b.T @ (b[:, :, None] * np.stack(upper, axis=1)[:, None, :]).reshape(n, -1))
        S = np.empty((K, K, h, h))
        S[:, :, iu, ju] = S[:, :, ju, iu] = upper.reshape(K, K, len(iu))
        # Marquardt's damping on the diagonal in (P, log w), moved to (N, w): a block per control point
        inv = np.zeros((K, h, h))                                              # d(P_j, z_j) / d(N_j, w_j)
        inv[:, :d, :d] = np.eye(d) / w[:, None, None]
        inv[:, :d, d], inv[:, d, d] = -P / w[:, None], 1.0 / w
        lift = np.linalg.inv(inv)
        own = S[np.arange(K), np.arange(K)]                                    # (K, h, h) diagonal blocks
        diag = np.einsum("jab,jac,jcb->jb", lift, own, lift)
        diag[:, d] += np.sum(self.gauge ** 2, axis=0)
        damp = lam * (diag + FLOOR * max(diag.max(), 1e-300))
        S[np.arange(K), np.arange(K)] += np.einsum("jab,jb,jbc->jac", inv.transpose(0, 2, 1), damp, inv)
        S = S.transpose(0, 2, 1, 3).reshape(K * h, K * h)
        rhs = (b.T @ np.c_[Qe, -np.sum(F * Qe, axis=1)]).ravel()
        wi = np.arange(K) * h + d                                              # the weights' rows
        G = self.gauge / w                                                     # the gauge rows on dw: G dz
        S[np.ix_(wi, wi)] += G.T @ G
        rhs[wi] -= G.T @ (self.gauge @ z)
        try:
            dg = scipy.linalg.cho_solve(scipy.linalg.cho_factor(S), rhs)
        except np.linalg.LinAlgError:  # a direction the damping does not hold: the least-norm step
            dg = np.linalg.lstsq(S, rhs, rcond=None)[0]
        dg = dg.reshape(K, h)
        dN, dw = dg[:, :d], dg[:, d]
        dz, dP = dw / w, (dN - P * dw[:, None]) / w[:, None]                  # back to (P, log w)
        moved = (state.B @ dN - F * (state.B @ dw)[:, None]) / state.W[:, None]
        left = e - r[:, None] * moved
        along = [np.sum(Tc[j] * left, axis=1) for j in range(m)]
        du = np.stack([sum(Dinv[i][j] * along[j] for j in range(m)) for i in range(m)], axis=1)
        # the cost the linear model predicts after the step (for the gain ratio and the stop)
        linear = left - sum(Tc[i] * du[:, i, None] for i in range(m))
        model = float(np.sum(linear ** 2) + np.sum((self.gauge @ (z + dz)) ** 2))
        return du, dz, dP, model


def _small_inverse(D):
    """The inverses of the ``m x m`` point blocks ``D[i][j]`` (each a vector over the points), ``m <= 2``."""
    if len(D) == 1:
        return [[1.0 / D[0][0]]]
    if len(D) == 2:
        (a, b), (c, e) = D
        det = a * e - b * c
        return [[e / det, -b / det], [-c / det, a / det]]
    raise ValueError(f"point blocks of size {len(D)}: the parameters are one or two per point")
