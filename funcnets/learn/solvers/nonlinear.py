"""Refine a fit whose outputs were learned through an inverted outer function.

:mod:`funcnets.learn.outer` makes ``z = g(S)`` linear by fitting
``g^-1(z) = S``; on exact data that is the solution, on noisy data it weighs
the errors by ``1 / g'``.  :func:`refine` then minimizes the errors in the
outputs' own units, ``sum (g(S(a)) - z)^2``, with
``scipy.optimize.least_squares`` started from the linear solution, keeping
the uniqueness constraints ``C a = d`` (the coefficients move in the null
space of ``C``).  ``fn.fit`` (least squares, no penalty) calls it itself
when the dense Jacobian has at most ``funcnets.learn.learners.REFINE_LIMIT``
entries; ``diagnostics["refined"]`` then says so.  The one-parameter families of Cauchy's and Pexider's
exponential and power equations (``exp(c (x + y))``, ``d (x y)^c``) are the
typical case: linearized by the logarithm, refined in the original space.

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

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse as sp

from ...errors import FitError, ParameterError
from ..fitted import FittedNetwork
from ..form.context import Context

__all__ = ["refine"]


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
        A new fitted network; ``diagnostics["refined"]`` holds the optimizer's
        ``nfev``, ``cost`` and ``status``.  A model without outer function
        comes back unchanged.
    """
    form = fitted._form
    if not any(o.transform is not None for o in form.outputs):
        return fitted
    if fitted._coef.shape[1] != 1:
        raise ParameterError("refine needs a fit with one right-hand side (scalar outputs). "
                             f"Got {fitted._coef.shape[1]} columns instead.")
    a0 = fitted._coef[:, 0]
    C, d = form.constraint_system(data)
    Z = scipy.linalg.null_space(C) if len(C) else np.eye(len(a0))
    parts = [_OutputPart(form, output, data, weights) for output in form.outputs]
    coef, sol = in_own_units(parts, a0, Z, max_nfev=max_nfev)
    if not np.all(np.isfinite(sol.x)):
        raise FitError(f"The refinement of '{form.spec.name}' diverged; keep the linear fit.")
    diagnostics = {**fitted.diagnostics, "refined": {"nfev": int(sol.nfev), "cost": float(sol.cost),
                                                    "status": int(sol.status)}}
    out = FittedNetwork(form, coef[:, None], diagnostics, fitted.vector_outputs)
    out.inverse_domains = dict(fitted.inverse_domains)
    out.training_errors = out.errors(data)
    return out


def in_own_units(parts, a0, Z, **options):
    """``(a, sol)``: the coefficients ``a = a0 + Z y`` that minimize the residuals of ``parts``
    (one :class:`_OutputPart` per output, in its own units), started at ``a0``; ``options`` go to
    ``scipy.optimize.least_squares`` (whose result is ``sol``)."""
    def residual(y):
        a = a0 + Z @ y
        return np.concatenate([part.residual(a) for part in parts])

    def jacobian(y):
        a = a0 + Z @ y
        return np.vstack([part.jacobian(a) for part in parts]) @ Z

    sol = scipy.optimize.least_squares(residual, np.zeros(Z.shape[1]), jac=jacobian, x_scale="jac", **options)
    return a0 + Z @ sol.x, sol


class _OutputPart:
    """One output's residual in its own units and its Jacobian in the coefficients."""

    def __init__(self, form, output, data, weights):
        self.form, self.output, self.data = form, output, data
        if output.transform is None:  # the linear residual as the solve saw it
            n = len(data[form.spec.inputs[0]])
            A, b = form._assemble_output(output, data, n)
            self.A, self.b = _dense(A), b[:, 0]
        else:
            A, offset = form.inner_matrix(output, data)
            self.A, self.offset = _dense(A), offset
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


def _dense(A):
    return A.toarray() if sp.issparse(A) else np.asarray(A)
