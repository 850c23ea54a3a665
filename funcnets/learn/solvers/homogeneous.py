"""The homogeneous tensor learner: ``x_k W(s, t) - N_k(s, t) = 0`` with a scale gauge, by normal equations.

A model whose outputs are observed as zero and whose linear form is
:class:`~funcnets.learn.tensor._homogeneous.HomogeneousStructure`'s --
``r_k = x_k W(s, t) - N_k(s, t)``, tensor-product blocks over the same inputs,
``W`` shared and multiplied by each output's own input ``x_k``: the
simplified rational network (:func:`funcnets.models.rational_surface`,
``rational_curve``) -- has a homogeneous least squares ``sum_n p_n sum_k
(x_nk W_n - N_nk)^2``; one constraint ``c^T w = g`` (``g != 0``) on the
weights fixes its scale.  :class:`HomogeneousTensor` recognizes the
structure from the problem's linear form (:func:`homogeneous_structure`:
the form's own, found from the indexed sums where the model has them, as a
tensor block is) and solves it on the tensor path
(:func:`~funcnets.learn.tensor._homogeneous.solve_homogeneous`): the normal
matrices of the scattered tensor fit, the compiled kernels where they pay,
``N`` eliminated, the weights from a KKT system with the gauge row -- the
general least squares' answer to rounding (``tests/test_nurbs.py``) in a
fraction of its time, never forming the ``n d x K (d + 1)`` design.

What it does not take goes to the learners after it: a penalty, a linear
program, coefficient constraints, more or other constraints than one on the
weights, outputs not observed as zero.  A streamed fit is handed to
:class:`~funcnets.learn.solvers.learners.GeneralLeastSquares` (its passes
sum the general normal equations).
"""

from dataclasses import replace

import numpy as np
import sympy

from ...errors import SingularSystemError
from ..fitted import FittedNetwork
from ..form.linear_form import CONSTANTS, relation_residual
from ..solution import Solution, found_once
from ..tensor._block import TensorDesign
from ..tensor._homogeneous import solve_homogeneous
from .learners import GeneralLeastSquares, InMemory, Learner
from .system import diagnostics

__all__ = ["HomogeneousTensor", "homogeneous_structure"]


def _gauge(form, found):
    """``(c, g)``: the form's one constraint, ``c^T w = g`` with ``g != 0`` on the weights alone; else None."""
    if len(form.constraint_relations) != 1 or None in form.gauge.values():
        return None
    expr = sympy.expand(relation_residual(form.constraint_relations[0], form.gauge))
    position = {name: k for k, name in enumerate(form.spec.constants)}
    row, g = np.zeros(len(position)), 0.0
    for key, coeff in expr.as_coefficients_dict().items():
        if not coeff.is_number:
            return None
        if key == 1:
            g -= float(coeff)
        elif isinstance(key, sympy.Symbol) and key.name in position:
            row[position[key.name]] += float(coeff)
        else:  # a function, a product, an unknown symbol: not a linear row on the constants
            return None
    c = row[found.weights]
    if g == 0 or not np.any(c) or np.count_nonzero(row) != np.count_nonzero(c):
        return None
    return c, g


def homogeneous_structure(form):
    """The form's :attr:`~funcnets.learn.linear_form.LinearForm.homogeneous` structure with its gauge, or None.

    Found once per form.
    """
    return found_once(form, "_homogeneous_gauged", _gauged)


def _gauged(form):
    found = form.homogeneous
    gauge = None if found is None else _gauge(form, found)
    return None if gauge is None else replace(found, gauge=gauge)


class HomogeneousTensor(Learner):
    """Homogeneous least squares ``x_k W - N_k = 0`` on tensor-product blocks, with the scale gauge.

    Matches least squares without a penalty on a model whose linear form is
    :func:`homogeneous_structure`'s (the simplified rational network), with
    one constraint on the weights and, where the data are given, every
    output observed as zero; solved by :func:`solve_homogeneous`.
    """

    name = "homogeneous_tensor"

    def matches(self, problem):
        if (problem.method != "lstsq" or problem.penalty is not None or problem.numeric is not None
                or problem.grid or problem.tensor is not None):
            return False
        found = homogeneous_structure(problem.form)
        if found is None:
            return False
        data = problem.data
        return data is None or all(not np.any(np.asarray(data[o])) for o in problem.spec.outputs)

    def fit(self, problem, source=None):
        if source is not None:  # the streamed passes sum the general normal equations
            return GeneralLeastSquares().fit(problem, source)
        form, data, rows = problem.form, problem.data, InMemory(problem, structured=False)
        rows.attach()  # the bases learn their domains, as every linear-form learner's do
        found = homogeneous_structure(form)
        sol = self.solve(problem, data, problem.weights)
        if sol.N is None:
            raise SingularSystemError(
                f"The homogeneous system of '{problem.name}' leaves its weights free: the data lie in a "
                "smaller space (a polynomial fits them, and W times any factor does too). Fit the "
                "polynomial model, or use fewer functions.")
        coef = np.zeros((form.n_columns, 1))
        start = form.block(CONSTANTS).start
        coef[start + found.weights, 0] = sol.w
        for k, columns in enumerate(found.numerators):
            coef[start + columns, 0] = sol.N[:, k]
        d = len(found.coordinates)
        free = sol.w.size * (d + 1) - 1  # the columns less the gauge, all determined
        solution = Solution(coef, free, sol.condition, free, 1, "homogeneous-tensor", np.array([sol.rss]),
                            rows.n_samples * d)
        return FittedNetwork(form, coef, diagnostics(form, solution, problem.method, data), problem.vector,
                             training_errors=rows.errors(solution))

    @staticmethod
    def solve(problem, data, weights=None, design=None):
        """:func:`solve_homogeneous` on ``data`` for the checked ``problem``: the step :meth:`fit` runs.

        ``design``: the pair ``(Bs, Bt)`` at the data's points where the caller
        built it (the matrices or their spline rows; a curve: ``Bt`` one
        column of ones), else it is built from the form's attached bases on
        the data's inputs, their coverage checked.  A fit that keeps the
        problem and brings its own points (``fit_surface(..., rational=True)``,
        :class:`funcnets.surface.rational.LinearStage`) passes the design and
        the coordinates ``x_k`` alone.
        """
        found = homogeneous_structure(problem.form)
        if design is None:
            bases = tuple(problem.form.given_bases[f] for f in found.families)
            values = tuple(np.asarray(data[x], dtype=float) for x in found.inputs)
            for basis, x in zip(bases, values):
                basis.check_coverage(x)  # an empty knot span, by name
            if len(bases) == 2:
                design = TensorDesign(bases, values).scattered
            else:
                design = bases[0].design_matrix(values[0]), np.ones((len(values[0]), 1))
        X = np.column_stack([np.asarray(data[x], dtype=float) for x in found.coordinates])
        return solve_homogeneous(*design, X, weights, found.gauge)
