"""The checked problem: what a fit was asked, validated once at the public boundary.

:func:`check_problem` turns the arguments of :func:`funcnets.fit` (the model,
its data, weights, bases, constraints, penalty and options) into a
:class:`Problem`, a frozen dataclass that every learner
(:mod:`funcnets.learn.learners`, chosen by :mod:`funcnets.learn.registry`)
trusts: nothing inside the learner validates its data again.  A learner that
reduces its problem to another (the rank-limited model to its full tensor
product, variable projection with a pinned constant to the rest of the
model) derives the new problem with :meth:`Problem.derive`, which keeps the
checked data.

The streamed fit (:mod:`funcnets.learn.chunked`) checks its model and options
through the same builder (``streamed=True``); its data are checked chunk by
chunk by the scan pass there, and its weights by
:class:`funcnets._validation.WeightTally`.

Examples
--------
>>> import numpy as np, funcnets as fn
>>> from funcnets.bases import Polynomial
>>> x = np.linspace(0, 1, 20)
>>> problem = check_problem(fn.models.additive(2), {"x_1": x, "x_2": x, "z": 2 * x}, Polynomial(2))
>>> problem.method, problem.penalty, problem.data["z"].shape, problem.vector
('lstsq', None, (20,), {'z': False})
>>> problem.method = "l1"
Traceback (most recent call last):
...
dataclasses.FrozenInstanceError: cannot assign to field 'method'
"""

import dataclasses
import functools
import numbers
from typing import Any

import numpy as np

from ..._validation import check_choice, check_weights
from ...errors import DataError, ParameterError
from ..form.constraints import CoefficientConstraints
from ..form.linear_form import LinearForm
from .lstsq import MAX_CONDITION
from ..smoothing._penalty import roughness_order
from ..sources.protocol import float_array
from ..form.spec import ModelSpec
from ...network import Network
from ...simplify import simplify

__all__ = ["Problem", "check_problem", "with_uniqueness", "check_data", "check_penalty", "check_smoothing_weight",
           "check_sample_weights", "check_names", "check_rows", "METHODS"]

#: The solvers, by ``method=`` name.
METHODS = ("lstsq", "minimax", "l1")


@dataclasses.dataclass(frozen=True)
class Problem:
    """A fit's model, data and options, checked (see :func:`check_problem`).

    Attributes
    ----------
    spec : ModelSpec
        The model (a Network is simplified first: Steps 3 and 4).
    data : dict or None
        Input and output name -> float array, checked (None for a streamed fit:
        its chunks are checked as they are read).
    vector : dict or None
        Output name -> whether it has columns (``(n, d)``).
    bases : Basis or dict
        As passed (each learner attaches them to its form).
    method, penalty, grid, max_condition, energy
        The checked options (``energy``: the thin-plate order, or the pair of
        orders of ``roughness="auto"``).
    constraints
        The constraints as equations / gauge values (None when ``numeric``).
    numeric : CoefficientConstraints or None
        Constraints on the constants of a tensor-product model.
    weights : array or None
        One nonnegative weight per sample (``(n_s, n_t)`` on a grid).

    The fields are never reassigned and the arrays never written; the
    model's linear form (:attr:`form`) is built once, on first use.
    """

    spec: Any
    data: Any
    vector: Any
    bases: Any
    method: str = "lstsq"
    penalty: Any = None
    constraints: Any = None
    numeric: Any = None
    weights: Any = None
    grid: bool = False
    max_condition: float = MAX_CONDITION
    energy: Any = 2

    @functools.cached_property
    def form(self):
        """The model's :class:`~funcnets.learn.linear_form.LinearForm` (built on first use)."""
        return LinearForm(self.spec, self.constraints)

    @property
    def tensor(self):
        """The form's single tensor-product block, or None."""
        return self.form.tensor

    @property
    def name(self):
        return self.spec.name

    def derive(self, **changes):
        """The same checked problem with ``changes`` (a new model, bases, constraints, data subset)."""
        return dataclasses.replace(self, **changes)


def check_problem(network, data, bases, method="lstsq", penalty=None, constraints=None,
                  weights=None, grid=False, max_condition=MAX_CONDITION, roughness="auto", *,
                  streamed=False):
    """Validate the arguments of :func:`funcnets.fit` once, into a :class:`Problem`.

    Raises ParameterError for a bad option, DataError for bad data or
    weights, each naming what is wrong.  With ``streamed=True`` the model and
    the options are checked and ``data`` / ``weights`` are left to the
    streamed fit's scan (:mod:`funcnets.learn.chunked`).
    """
    if not (isinstance(max_condition, numbers.Real) and max_condition >= 1):
        raise ParameterError(
            f"The 'max_condition' parameter of fit must be a number >= 1 (the largest condition "
            f"number of the design to trust). Got {max_condition!r} instead.")
    spec = ModelSpec.coerce(with_uniqueness(network))
    check_choice(method, "method", "fit", METHODS)
    penalty = check_penalty(penalty, method)
    energy = roughness_order(roughness, "fit")
    numeric = constraints if isinstance(constraints, CoefficientConstraints) else None
    problem = Problem(spec, None, None, bases, method, penalty, None if numeric is not None else constraints,
                      numeric, None, bool(grid), max_condition, energy)
    if numeric is not None and problem.tensor is None:
        raise ParameterError(
            f"CoefficientConstraints apply to tensor-product models; '{spec.name}' is not one. "
            "Pass its constraints as equations: constraints=['f(0) - 1', ...].")
    if streamed:
        return problem
    checked, vector = check_data(spec, data, grid, problem.tensor if grid else None)
    weights = check_sample_weights(weights, checked, spec, grid)
    return problem.derive(data=checked, vector=vector, weights=weights)


def with_uniqueness(model):
    """Steps 3 and 4 for a plain Network: its :func:`~funcnets.simplify.simplify` result
    (the simplified network and its uniqueness constraints); other models as they are."""
    return simplify(model) if isinstance(model, Network) else model


def check_smoothing_weight(weight, name="penalty", owner="fit"):
    """A roughness penalty's weight, checked: None, a finite number >= 0 (a float; a 0-d array
    gives its number) or ``"gcv"``; the one check of ``fit(penalty=)`` and ``fit_surface(smoothing=)``."""
    if weight is None or (isinstance(weight, str) and weight == "gcv"):
        return weight
    if isinstance(weight, np.ndarray) and weight.ndim == 0 and weight.dtype.kind in "iuf":
        weight = weight.item()
    if not (isinstance(weight, numbers.Real) and not isinstance(weight, bool) and np.isfinite(weight)
            and weight >= 0):
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be None, a float >= 0 or 'gcv'. Got {weight!r} instead.")
    return float(weight)


def check_penalty(penalty, method):
    """``penalty=`` of fit: :func:`check_smoothing_weight`, least squares only."""
    penalty = check_smoothing_weight(penalty)
    if penalty is not None and method != "lstsq":
        raise ParameterError(
            f"The 'penalty' parameter of fit must be None with method={method!r} (penalties apply "
            f"to least squares only). Got {penalty!r} instead.")
    return penalty


def check_data(spec, data, grid, tensor):
    """The data of ``spec`` as float arrays: ``(arrays, vector)`` (vector: output -> has columns)."""
    if not isinstance(data, dict):
        raise DataError(f"The data for '{spec.name}' must be a dict name -> array. Got {type(data).__name__}.")
    check_names(spec, data)
    arrays = {name: float_array(data[name], name, copy=False) for name in list(spec.inputs) + list(spec.outputs)}
    check_finite(spec, {name: int(np.sum(~np.isfinite(arr))) for name, arr in arrays.items()},
                 {name: arr.shape for name, arr in arrays.items()})
    if grid:
        return _check_grid(spec, arrays, tensor)
    check_samples(spec, check_rows(spec, arrays))
    return arrays, {name: arrays[name].ndim == 2 for name in spec.outputs}


def check_finite(spec, nonfinite, shapes):
    """Refuse data with non-finite values: ``nonfinite`` name -> their count (in memory or
    summed over the chunks of a scan), ``shapes`` name -> the entry's shape, for the message."""
    for name in list(spec.inputs) + list(spec.outputs):
        if nonfinite.get(name, 0):
            raise DataError(f"The data entry '{name}' has {int(nonfinite[name])} non-finite value(s) "
                            f"(shape {shapes[name]}). Remove or impute them.")


def check_samples(spec, n):
    """Refuse data without samples."""
    if n == 0:
        raise DataError(f"The data for '{spec.name}' have no samples.")


def check_names(spec, data, allowed=()):
    """Refuse data missing an input or output of ``spec``, or naming one it does not have."""
    expected = list(spec.inputs) + list(spec.outputs)
    missing = [n for n in expected if n not in data]
    extra = [n for n in data if n not in expected and n not in allowed]
    if missing or extra:
        raise DataError(
            f"The data for '{spec.name}' must hold the inputs {list(spec.inputs)} and outputs "
            f"{list(spec.outputs)}." + (f" Missing: {missing}." if missing else "")
            + (f" Not in the network: {extra}." if extra else ""))


def check_rows(spec, arrays, where=""):
    """The number of samples: 1-D inputs and 1-D or ``(n, d)`` outputs of one length, else a DataError."""
    first = arrays[spec.inputs[0]] if spec.inputs else next(iter(arrays.values()))
    n = first.shape[0] if first.ndim else -1
    for name in list(spec.inputs) + list(spec.outputs):
        arr = arrays[name]
        if arr.ndim not in ((1, 2) if name in spec.outputs else (1,)) or arr.shape[0] != n:
            shapes = {k: v.shape for k, v in arrays.items() if k in spec.inputs or k in spec.outputs}
            raise DataError(
                f"The data for '{spec.name}' must be 1-D arrays of one length (outputs may be "
                f"(n, d)). Got shapes {shapes}{where}.")
    return n


def _check_grid(spec, arrays, tensor):
    if tensor is None:
        raise ParameterError(
            f"The 'grid' parameter of fit must be False for '{spec.name}': gridded data need a "
            "tensor-product model (one output sum_ij P_ij f_i(s) f*_j(t)). Got True instead.")
    s, t = tensor.inputs
    out = spec.outputs[0]
    z = arrays[out]
    ns, nt = len(arrays[s]), len(arrays[t])
    if arrays[s].ndim != 1 or arrays[t].ndim != 1 or z.ndim not in (2, 3) or z.shape[:2] != (ns, nt):
        raise DataError(
            f"With grid=True the data must be {s} (n_s,), {t} (n_t,) and {out} (n_s, n_t) or "
            f"(n_s, n_t, d). Got {s} {arrays[s].shape}, {t} {arrays[t].shape}, {out} {z.shape}.")
    return arrays, {out: z.ndim == 3}


def check_sample_weights(weights, data, spec, grid):
    """One weight per sample (``(n_s, n_t)`` on a grid), by :func:`funcnets._validation.check_weights`."""
    shape = tuple(len(data[name]) for name in spec.inputs[:2 if grid else 1])
    return check_weights(weights, shape, "fit")
