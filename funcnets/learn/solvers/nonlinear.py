"""The one nonlinear least-squares core of the learners whose unknowns enter nonlinearly.

Three learners minimize a sum of squares that is not linear in their unknowns,
and all three run the loop here, :func:`minimize` (scipy's trust-region
Levenberg-Marquardt, ``scipy.optimize.least_squares``, its steps scaled by the
Jacobian's columns, stopped when the cost, the step or the gradient moves by
less than ``tolerance`` relative, or after ``max_nfev`` residuals; its
result is the convergence report every learner keeps).  Each learner
supplies its residual, and where part of its unknowns enter linearly, that
linear part (*variable projection*, Golub and Pereyra): for the nonlinear
unknowns ``P`` the residual is ``M(P) y - rhs(P)`` at the least-squares ``y``
(:func:`eliminate`), and what moving ``P`` changes once ``y`` has adapted is
Kaufman's Jacobian (:func:`projected_jacobian`).

- :func:`refine` (here): an output learned through its inverted outer function.
  :mod:`funcnets.learn.outer` makes ``z = g(S)`` linear by fitting
  ``g^-1(z) = S``; on exact data that is the solution, on noisy data it weighs
  the errors by ``1 / g'``.  :func:`refine` then minimizes the errors in the
  outputs' own units, ``sum (g(S(a)) - z)^2``, started from the linear
  solution, keeping the uniqueness constraints ``C a = d`` (the coefficients
  move in the null space of ``C``, :func:`in_own_units`).  ``fn.fit`` (least
  squares, no penalty) calls it itself when the dense Jacobian has at most
  ``funcnets.learn.learners.REFINE_LIMIT`` entries; ``diagnostics["refined"]``
  then says so.  The one-parameter families of Cauchy's and Pexider's
  exponential and power equations (``exp(c (x + y))``, ``d (x y)^c``) are the
  typical case: linearized by the logarithm, refined in the original space.
- :mod:`~funcnets.learn.solvers.projection`: constants that multiply unknown
  functions (bisymmetry), projected out of the linear unknowns.
- :mod:`~funcnets.learn.solvers.rank`: a rank-limited sum of products, the
  ``q_k`` projected out of the ``p_k``.

A residual that is not finite (a model undefined at the trial point) is a
wall for the loop, :data:`UNDEFINED` in every row (:func:`walled`).

Examples
--------
>>> import numpy as np, sympy, funcnets as fn
>>> from funcnets.bases import Polynomial
>>> from funcnets.simplify import simplify
>>> from funcnets.simplify.cauchy import PexiderExponential
>>> result = simplify(PexiderExponential.examples()[0])
>>> result.expressions["z"]
d*exp(c*x + c*y)
>>> rng = np.random.default_rng(0)
>>> x, y = rng.uniform(0, 1, (2, 200))
>>> z = 2.0 * np.exp(0.5 * (x + y)) + 0.01 * rng.standard_normal(200)
>>> refined = fn.fit(result, {"x": x, "y": y, "z": z}, bases=Polynomial(1))
>>> "refined" in refined.diagnostics
True
>>> abs(float(refined.coefficients("d")) - 2.0) < 0.05
True
"""

import copy

import numpy as np
import scipy.optimize

from ...errors import FitError, ParameterError
from .._null_space import dense, null_space
from ..form.context import Context

__all__ = ["refine", "minimize", "eliminate", "projected_jacobian", "walled", "in_own_units",
           "UNDEFINED"]

#: Residual reported where the model is not finite at a trial point (a wall for the loop).
UNDEFINED = 1e100


def minimize(residual, x0, jacobian="2-point", tolerance=1e-8, max_nfev=200):
    """The one loop: ``x`` minimizing ``|residual(x)|^2`` from ``x0``.

    ``jacobian(x)`` is the residual's Jacobian (default: forward differences);
    the loop stops when the cost, the step or the gradient changes by less than
    ``tolerance`` (relative), or after ``max_nfev`` residuals.  Returns scipy's
    ``OptimizeResult`` (``x``, ``fun``, ``cost`` = half the sum of squares,
    ``nfev``, ``status``: > 0 a tolerance was met, 0 ``max_nfev`` ran out),
    the convergence report every learner keeps, with ``converged``: a
    tolerance met at a finite point.
    """
    sol = scipy.optimize.least_squares(residual, np.asarray(x0, dtype=float), jac=jacobian, x_scale="jac",
                                       xtol=tolerance, ftol=tolerance, gtol=tolerance, max_nfev=max_nfev)
    sol.converged = sol.status > 0 and bool(np.all(np.isfinite(sol.x)))
    return sol


def walled(residual, rows):
    """``residual`` with its wall: :data:`UNDEFINED` in each of ``rows`` rows where the residual
    is not finite, or where evaluating it fails (a model not invertible or not finite there)."""
    def guarded(x):
        try:
            with np.errstate(all="ignore"):
                r = residual(x)
        except (FitError, np.linalg.LinAlgError, ValueError):
            return np.full(rows, UNDEFINED)
        return r if np.all(np.isfinite(r)) else np.full(len(r), UNDEFINED)
    return guarded


def eliminate(M, rhs):
    """``(y, rank, sigma)``: the least-squares ``y`` of ``M y = rhs`` (the linear unknowns of a
    variable projection), the numerical rank of ``M`` (singular values above 1e-10 of the
    largest) and its singular values."""
    if M.shape[1] == 0:
        return np.zeros(0), 0, np.zeros(0)
    y, _, _, sigma = np.linalg.lstsq(M, rhs, rcond=None)
    rank = int(np.count_nonzero(sigma > 1e-10 * max(float(sigma[0]), np.finfo(float).tiny))) if len(sigma) else 0
    return y, rank, sigma


def projected_jacobian(M, moved):
    """Kaufman's Jacobian of the projected residual: ``moved`` (what the nonlinear unknowns
    change with the linear ones held, ``d(M y - rhs)/dP``) less what the columns of ``M``
    take back once the linear unknowns adapt."""
    return moved - M @ np.linalg.lstsq(M, moved, rcond=None)[0] if M.shape[1] else moved


def refine(fitted, data, weights=None, max_nfev=200):
    """Minimize the errors of a fitted network in its outputs' own units.

    Parameters
    ----------
    fitted : FittedNetwork
        A least-squares fit (``fn.fit``) of a model with a known outer function
        on some output (``fitted.spec`` outputs such as ``exp(f(x) + g(y))``).
    data : dict
        The training data (input and output name -> array).
    weights : array, optional
        Nonnegative per-sample weights.
    max_nfev : int
        Largest number of residual evaluations.

    Returns
    -------
    FittedNetwork
        A new fitted network of the same kind (a fit by variable projection
        stays one); ``diagnostics["refined"]`` holds the optimizer's ``nfev``,
        ``cost`` and ``status``.  A model without outer function comes back
        unchanged.
    """
    form = fitted._form
    if not any(o.transform is not None for o in form.outputs):
        return fitted
    if fitted._coef.shape[1] != 1:
        raise ParameterError("refine needs a fit with one right-hand side (scalar outputs). "
                             f"Got {fitted._coef.shape[1]} columns instead.")
    a0 = fitted._coef[:, 0]
    C, d = form.constraint_system(data)
    _, Z, _ = null_space(dense(C), d, len(a0), 1)
    Z = np.eye(len(a0)) if Z is None else Z
    parts = [_OutputPart(form, output, data, weights) for output in form.outputs]
    coef, report = in_own_units(parts, a0, Z, max_nfev=max_nfev)
    if not np.all(np.isfinite(report.x)):
        raise FitError(f"The refinement of '{form.spec.name}' diverged; keep the linear fit.")
    out = copy.copy(fitted)  # its kind and views kept, its coefficients and errors new
    out._coef = coef[:, None]
    out.diagnostics = {**fitted.diagnostics, "refined": {"nfev": int(report.nfev), "cost": float(report.cost),
                                                        "status": int(report.status)}}
    out.inverse_domains = dict(fitted.inverse_domains)
    out.training_errors = out.errors(data)
    return out


def in_own_units(parts, a0, Z, **options):
    """``(a, report)``: the coefficients ``a = a0 + Z y`` that minimize the residuals of ``parts``
    (one :class:`_OutputPart` per output, in its own units), started at ``a0``; ``options``
    (``tolerance``, ``max_nfev``) go to :func:`minimize` (whose result is ``report``)."""
    def residual(y):
        a = a0 + Z @ y
        return np.concatenate([part.residual(a) for part in parts])

    def jacobian(y):
        a = a0 + Z @ y
        return np.vstack([part.jacobian(a) for part in parts]) @ Z

    report = minimize(residual, np.zeros(Z.shape[1]), jacobian, **options)
    return a0 + Z @ report.x, report


class _OutputPart:
    """One output's residual in its own units and its Jacobian in the coefficients."""

    def __init__(self, form, output, data, weights):
        self.form, self.output, self.data = form, output, data
        if output.transform is None:  # the linear residual as the solve saw it
            n = len(data[form.spec.inputs[0]])
            A, b = form._assemble_output(output, data, n)
            self.A, self.b = dense(A), b[:, 0]
        else:
            A, offset = form.inner_matrix(output, data)
            self.A, self.offset = dense(A), offset
            self.z = np.asarray(data[output.name], dtype=float)
        self.root = 1.0 if weights is None else np.sqrt(np.asarray(weights, dtype=float))

    def residual(self, a):
        if self.output.transform is None:
            return self.root * (self.A @ a - self.b)
        inside = (self.A @ a + self.offset)[:, None]
        return self.root * (self.form.apply_outer(self.output, inside, self.data)[:, 0] - self.z)

    def jacobian(self, a):
        if self.output.transform is None:
            return self.A * np.reshape(self.root, (-1, 1)) if np.ndim(self.root) else self.A
        inside = self.A @ a + self.offset
        slope = self._slope(inside)
        return (np.reshape(self.root, (-1, 1)) if np.ndim(self.root) else 1.0) * slope[:, None] * self.A

    def _slope(self, inside):
        ctx = Context(self.form, self.data, len(inside))
        sign = self.form.signs.get(self.output.name, 1)
        return self.output.transform.derivative(inside, ctx.value, sign)
