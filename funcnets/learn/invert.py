"""Numeric inversion of a learned monotone function of one variable.

An implicit output ``u = k^-1(S)`` is predicted by solving ``k(u) = S`` for
``u``, ``k`` the learned combination of basis functions: :func:`invert_monotone`
checks that ``k`` is monotone, brackets every value on a grid and refines it by
safeguarded Newton steps.
"""

import numpy as np

from ..errors import DataError, NotMonotoneError

__all__ = ["invert_monotone", "MONOTONE_GRID", "TANGENT_MARGIN"]

#: Grid points used to check monotonicity before a numeric inversion.
MONOTONE_GRID = 4097


#: How far beyond its domain (a fraction of the domain's width) a function that does not
#: extrapolate (B-splines) is continued by its tangent line, for inversion only.
TANGENT_MARGIN = 0.1


def invert_monotone(basis, coef, values, domain, name="f", extend=None):
    """Solve ``f(x) = v`` for ``x`` in ``domain``, ``f = basis @ coef`` monotone there.

    Checks monotonicity on a grid of ``MONOTONE_GRID`` points (else
    :class:`NotMonotoneError` naming where ``f`` turns), brackets every value
    on the grid and refines with safeguarded Newton steps to full precision.
    Values beyond ``f``'s range on ``domain``:

    - widen the domain step by step (5 %, 10 %, 20 % ... of its width), as
      long as ``f`` stays monotone, for bases that extrapolate (``extend``
      overrides);
    - for bases that do not (B-splines), are inverted on ``f``'s tangent line
      at the nearer end of ``domain`` when that lands within
      :data:`TANGENT_MARGIN` of its width beyond the end: near the ends of
      the training range the model's error can carry a value just past ``f``'s
      end values, even at training points.  Further out is a ``DataError``.

    >>> import numpy as np
    >>> from funcnets.bases import Polynomial
    >>> x = invert_monotone(Polynomial(2), np.array([0.0, 0.0, 1.0]), np.array([0.25, 4.0]), (0, 1))
    >>> np.round(x, 14)
    array([0.5, 2. ])
    """
    if extend is None:
        extend = basis.extrapolates
    lo, hi = float(domain[0]), float(domain[1])
    v = np.asarray(values, dtype=float)
    for attempt in range(12 if extend else 1):
        grid = np.linspace(lo, hi, MONOTONE_GRID)
        fg = basis.evaluate(coef, grid)
        sign = _monotone_sign(fg, grid, name, (lo, hi), attempt > 0)
        g = sign * fg
        scale = max(float(np.max(np.abs(fg))), np.finfo(float).tiny)
        slack = 1e-10 * scale
        low, high = (sign * v < g[0] - slack), (sign * v > g[-1] + slack)
        if not (np.any(low) or np.any(high)):
            return _bracketed_newton(basis, coef, sign, grid, g, sign * v, scale)
        if not extend:
            x = _tangent(basis, coef, sign, (lo, hi), (g[0], g[-1]), sign * v, low, high)
            if x is not None:
                inside = ~(low | high)
                if np.any(inside):
                    x[inside] = _bracketed_newton(basis, coef, sign, grid, g, sign * v[inside], scale)
                return x
            break
        step = 0.05 * (float(domain[1]) - float(domain[0])) * 2.0**attempt
        left, right = (low, high) if sign > 0 else (high, low)
        lo, hi = lo - step * np.any(left), hi + step * np.any(right)
    outside = low | high
    if extend:
        advice = (f"Predict within the training range or widen fitted.inverse_domains['{name}'] "
                  "further.")
    else:
        advice = (f"'{name}' is learned on that range only and its basis does not extrapolate; near "
                  f"the ends of the training range the model's error can carry the sum past {name}'s "
                  f"end values, and these lie more than {TANGENT_MARGIN:.0%} of the range beyond on "
                  f"{name}'s tangent lines. Predict away from the ends of the training range, or use "
                  f"a basis that extrapolates (e.g. Polynomial) and widen "
                  f"fitted.inverse_domains['{name}'].")
    raise DataError(
        f"{int(outside.sum())} value(s) to invert lie outside the range [{fg.min():.6g}, "
        f"{fg.max():.6g}] of the learned function '{name}' on [{float(domain[0]):.6g}, "
        f"{float(domain[1]):.6g}]. {advice}"
    )


def _tangent(basis, coef, sign, domain, ends, v, low, high):
    """``x`` (all values; those beyond the ends set) on the tangent lines at the domain's ends of
    the increasing ``sign * f``, or None when one lands beyond :data:`TANGENT_MARGIN`."""
    lo, hi = domain
    slopes = sign * (basis.derivative_matrix(np.array([lo, hi]), 1) @ coef)
    if not np.all(slopes > 0):
        return None
    x = np.full(v.shape, np.nan)
    x[low] = lo + (v[low] - ends[0]) / slopes[0]
    x[high] = hi + (v[high] - ends[1]) / slopes[1]
    margin = TANGENT_MARGIN * (hi - lo)
    if np.any(x[low] < lo - margin) or np.any(x[high] > hi + margin):
        return None
    return x


def _monotone_sign(fg, grid, name, domain, extended):
    diff = np.diff(fg)
    tol = 1e-12 * max(float(np.max(np.abs(fg))), np.finfo(float).tiny)
    if np.all(diff >= -tol):
        return 1.0
    if np.all(diff <= tol):
        return -1.0
    turn = np.flatnonzero(np.sign(diff[1:]) * np.sign(diff[:-1]) < 0)
    where = ", ".join(f"{grid[k + 1]:.4g}" for k in turn[:3])
    beyond = " (widened beyond the training range to reach the requested values)" if extended else ""
    raise NotMonotoneError(
        f"The learned function '{name}' is not monotone on [{domain[0]:.6g}, {domain[1]:.6g}]"
        f"{beyond}: it turns near x = {where}, so its inverse {name}^-1, which the model needs, "
        f"is not defined there. Predict within the training range, narrow "
        f"fitted.inverse_domains['{name}'] to a monotone range, use a smaller or monotone basis, "
        "or add training data."
    )


def _bracketed_newton(basis, coef, sign, grid, g, v, scale):
    eps = np.finfo(float).eps
    k = np.clip(np.searchsorted(g, v), 1, grid.size - 1)
    a, b = grid[k - 1], grid[k]
    ga, gb = g[k - 1] - v, g[k] - v
    x = np.where(gb > ga, a - ga * (b - a) / np.where(gb > ga, gb - ga, 1.0), 0.5 * (a + b))
    x = np.clip(x, a, b)
    for _ in range(100):
        gx = sign * basis.evaluate(coef, x) - v
        a = np.where(gx <= 0, x, a)
        b = np.where(gx >= 0, x, b)
        done = (np.abs(gx) <= 4 * eps * scale) | (b - a <= 4 * eps * np.maximum(1.0, np.abs(x)))
        if np.all(done):
            break
        dg = sign * (basis.derivative_matrix(x, 1) @ coef)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - gx / dg
        inside = np.isfinite(newton) & (newton > a) & (newton < b)
        x = np.where(done, x, np.where(inside, newton, 0.5 * (a + b)))
    return x
