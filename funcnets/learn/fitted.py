"""The result of learning: :class:`FittedNetwork`.

A fitted network keeps the linearized model (its :class:`~funcnets.learn.linear_form.LinearForm`
with the bases fitted on the training data), the coefficients, the solver's
diagnostics and its errors on the training data.  It predicts vectorized over
samples; where an output is ``k^-1(S)`` (implicit models, associative
operators) it inverts the learned ``k`` numerically, after checking that
``k`` is monotone on the range it is inverted on (else
:class:`~funcnets.errors.NotMonotoneError`).

Examples
--------
>>> import numpy as np, sympy
>>> import funcnets as fn
>>> from funcnets.learn import fit
>>> from funcnets.bases import Polynomial
>>> net = fn.models.additive(2)
>>> rng = np.random.default_rng(0)
>>> x1, x2 = rng.random(50), rng.random(50)
>>> fitted = fit(net, {"x_1": x1, "x_2": x2, "z": x1**2 + 3 * x2}, bases=Polynomial(2),
...              constraints=["f_2(0)"])
>>> np.allclose(fitted.coefficients("f_1"), [0.0, 0.0, 1.0])
True
>>> fitted.functions["f_1"], fitted.functions["f_2"]
(1.0*x**2, 3.0*x)
>>> float(np.round(fitted.predict(x_1=0.5, x_2=1.0)[0], 12))
3.25
"""

import json
import numbers

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from .._io import jsonable, parse_json
from .._fields import check_file
from .._render import render
from .._schemas import FITTED_FILE, basis_sizes
from ..bases import from_dict as basis_from_dict
from ..errors import DataError, FileFormatError, ParameterError
from ..network.functions import base_name, inverse_name, is_inverse_name
from ..network.numeric import lambdify
from .invert import MONOTONE_GRID, invert_monotone  # noqa: F401  (MONOTONE_GRID: its old home)
from .form.linear_form import CONSTANTS, LinearForm
from .solution import CHUNK_ROWS
from .tensor._result import ErrorStats
from .form.spec import ModelSpec
from ..network import Network

__all__ = ["FittedNetwork", "error_summary"]

#: :attr:`FittedNetwork.functions` leaves out the terms whose coefficient is at most this
#: fraction of the largest coefficient magnitude of the same function (rounding noise).
NEGLIGIBLE_COEFFICIENT = 1e-12
_FORMAT = "funcnets.FittedNetwork"
#: Version 2 may hold family-level (indexed) expressions; version 1 files are read as before.
_VERSION = 2
_READS = (1, 2)


class FittedNetwork:
    """A functional network with learned neural functions.

    Built by :func:`funcnets.fit`; not meant to be constructed by hand.

    Attributes
    ----------
    spec : ModelSpec
        What was learned (expressions, function roles, constraints).
    network, original : Network or None
        The simplified and the user's networks (``fn.draw(fitted.network)``).
    diagnostics : dict
        Solver diagnostics: ``method``, ``solver``, ``rank``, ``condition``,
        ``n_coefficients``, ``n_constraints``, ``n_equations``, ``rss``, and
        ``penalty`` / ``gcv`` / ``edf`` / ``objective`` where they apply; for a
        penalized tensor block also ``gcv_curve``, ``roughness`` (the energy
        used) and, for ``roughness="auto"``, ``roughness_gcv`` (each energy's
        best GCV score).
    training_errors : dict
        Output name -> ``{"rmse", "mae", "max"}`` of the prediction on the
        training data (``"residual": True`` when an implicit output could not
        be predicted there and the errors are those of the residual).
    inverse_domains : dict
        Function name -> ``(a, b)``: where a learned function is inverted
        numerically (default: its training range).  Widen it to predict
        outside the training range.
    choices : tuple or None
        ``(constant, [(value, fit), ...])`` when fits of equal cost that the
        data do not tell apart give different original functions (bisymmetry's
        ``(a, b)`` and ``(-a, -b)``): :meth:`function` then refuses such a
        function until ``values={constant: value}`` picks one.  None otherwise.
    """

    def __init__(self, form, coefficients, diagnostics, vector_outputs, training_errors=None):
        self._form = form
        self._coef = np.asarray(coefficients, dtype=float)
        self.diagnostics = dict(diagnostics)
        self.vector_outputs = dict(vector_outputs)
        self.training_errors = dict(training_errors or {})
        self.inverse_domains = {name: form.bases[name].domain for name in form.functions}
        self.choices = None  # (constant, [(value, fit), ...]): fits the data do not tell apart
        if form.signs:
            self.diagnostics["output_signs"] = dict(form.signs)

    # -- views ------------------------------------------------------------------
    @property
    def spec(self):
        return self._form.spec

    @property
    def network(self):
        return self._model.network

    @property
    def original(self):
        return self._model.original

    @property
    def _model(self):
        """The spec of the model the user fitted (its networks, the solutions of its original
        functions); :class:`~funcnets.learn.rank.RankFittedNetwork` fits another spec in its place."""
        return self.spec

    @property
    def input_names(self):
        return tuple(self.spec.inputs)

    @property
    def output_names(self):
        return tuple(self.spec.outputs)

    @property
    def bases(self):
        """Learned function name -> its fitted :class:`~funcnets.bases.Basis`."""
        return dict(self._form.bases)

    @property
    def functions(self):
        """Learned function name -> sympy expression in ``x`` with the fitted coefficients.

        A vector-valued function gives a one-row ``sympy.Matrix``, one
        expression a component.  Terms whose coefficient magnitude is at most
        :data:`NEGLIGIBLE_COEFFICIENT` (1e-12) times the largest coefficient
        magnitude of the same function (or component) are left out: they are
        rounding noise of the solver, and their last bits differ between
        BLAS builds.  :meth:`coefficients` and :meth:`predict` keep every
        coefficient as it was fitted.
        """
        x = sympy.Symbol("x")
        out = {}
        for name, (basis, coef) in self._learned().items():
            symbolic = basis.symbolic(x)
            if coef.shape[1] == 1:
                out[name] = _expression(coef[:, 0], symbolic)
            else:
                out[name] = sympy.Matrix([[_expression(col, symbolic) for col in coef.T]])
        return out

    def coefficients(self, name):
        """Coefficients of a learned function, or the value(s) of unknown constants.

        ``name`` is a learned function (its basis coefficients, shape
        ``(n_basis,)`` or ``(n_basis, d)``), one unknown constant, or the
        common prefix of constants named ``prefix_i_j`` (an array indexed
        ``[i, j]``, e.g. the control points ``P`` of a tensor-product surface).
        """
        coef = self._coef if self._coef.shape[1] > 1 else self._coef[:, 0]
        form, learned = self._form, self._learned()
        if name in learned:
            return _squeeze(learned[name][1]).copy()
        tensor = form.tensor
        if tensor is not None and name == _prefix(self.spec.constants[int(tensor.order[0, 0])]):
            return tensor.control_net(form, self._coef).reshape(tensor.shape + coef.shape[1:])
        constants = list(self.spec.constants)
        if name in constants:
            value = coef[form.block(CONSTANTS).start + constants.index(name)].copy()
            return form.decode_constant(name, value)
        indexed = _indexed_constants(constants, name)
        if indexed:
            shape = tuple(max(idx[k] for idx, _ in indexed) + 1 for k in range(len(indexed[0][0])))
            out = np.zeros(shape + coef.shape[1:])
            start = form.block(CONSTANTS).start
            for idx, col in indexed:
                out[idx] = coef[start + col]
            return out
        known = ", ".join(list(learned) + constants)
        raise ParameterError(
            f"The 'name' parameter of coefficients must be a learned function, an unknown constant "
            f"or a constant prefix of '{self.spec.name}' ({known}). Got {name!r} instead."
        )

    # -- prediction ---------------------------------------------------------------
    def predict(self, **inputs):
        """Predict the outputs; an ndarray for a single output, else a dict name -> ndarray.

        Inputs are given by name (arrays of equal length, or scalars).
        """
        data, tensor = self._check_inputs(inputs), self._form.tensor
        if data and len(next(iter(data.values()))) == 0:  # no samples: empty predictions
            width = self._coef.shape[1]
            out = {name: np.zeros((0, width)) if self.vector_outputs.get(name) else np.zeros(0)
                   for name in self.output_names}
        elif tensor is not None:  # the structured path: no sympy
            value = tensor.predict(self._form, self._coef, data)
            return value if self.vector_outputs.get(tensor.output) else value[:, 0]
        else:
            out = {output.name: self._predict_output(output, data) for output in self._form.outputs}
        return out[self.output_names[0]] if len(out) == 1 else out

    def function(self, name, values=None):
        """A vectorized callable for a learned function, its inverse ``"f^-1"``, a given
        function or a function of the original network (its solution, e.g. ``F(x, y) =
        f^-1(f(x) + f(y))``).

        Where the solution of an original function is not determined by the fit
        (Pexider's ``g(x) = c x + a``: ``a`` splits a constant between ``g`` and
        ``h``; generalized associativity's ``F = k^-1(f(x) + r(y))``: ``f`` is any
        invertible function), a ParameterError names the free parts and how to fix
        them; ``values`` fixes them: symbol name -> number, function name (and
        ``"f^-1"`` for its inverse) -> vectorized callable.  Where the data fit
        several such functions equally (:attr:`choices`), the ParameterError
        lists them all and ``values={constant: value}`` picks one.
        """
        values = dict(values or {})
        learned = self._learned()
        if name in learned:
            basis, coef = learned[name]
            return lambda x: _squeeze(basis.evaluate(coef, _vector(x)))
        if is_inverse_name(name) and base_name(name) in learned:
            return lambda v: self._inverse(base_name(name), _vector(v))
        if name in self.spec.given:
            return lambda x: self._given(name, _vector(x))
        if name in self._model.solutions:
            chosen, values = self._chosen(name, values)
            return chosen._solution(name, values)
        known = list(learned) + [inverse_name(f) for f in learned] + list(self._model.solutions)
        raise ParameterError(
            f"The 'name' parameter of function must be one of {', '.join(map(repr, known))}. "
            f"Got {name!r} instead."
        )

    def _solution(self, name, values):
        """The callable of the original function ``name`` of this fit, its free parts fixed by ``values``."""
        lam = self._model.solutions[name]
        variables = lam.variables if isinstance(lam, sympy.Lambda) else ()
        body = lam.expr if isinstance(lam, sympy.Lambda) else lam
        body, fixed = self._fix_free_parts(name, variables, body, values)

        def original(*args):
            if len(args) != len(variables):
                raise ParameterError(
                    f"The function '{name}' takes {len(variables)} argument{'s' * (len(variables) != 1)}. "
                    f"Got {len(args)} instead.")
            arrays = _broadcast("argument", f"'{name}'", dict(zip(map(str, variables), args)))
            env = {v: _vector(a) for v, a in zip(variables, arrays)}
            return self._evaluate(body, env, fixed).reshape(arrays[0].shape)

        return original

    def _chosen(self, name, values):
        """The fit among :attr:`choices` that ``values`` picks for the original function ``name``,
        and the rest of ``values``; a ParameterError listing every choice when none is picked.

        ``choices`` are fits of equal cost that the data do not tell apart (bisymmetry's
        ``(a, b)`` and ``(-a, -b)``); they are one free part of ``name``, fixed as the others
        are, by ``values={constant: value}`` with the value of one of the fits.
        """
        if self.choices is None:
            return self, values
        key, options = self.choices
        bodies = [fit._model.solutions.get(name) for _, fit in options]
        if all(b == bodies[0] for b in bodies):
            return self, values  # the same whichever fit: determined
        values = dict(values or {})
        shown = [(v, _solution_text(name, fit)) for v, fit in options]
        if key not in values:
            raise ParameterError(_choice_message(name, key, shown))
        value = values.pop(key)
        for v, fit in options:
            if isinstance(value, numbers.Real) and abs(value - v) <= 1e-6 * max(1.0, abs(v)):
                return fit, values
        raise ParameterError(
            f"The 'values' parameter of function must give {key!r} one of the values the data "
            f"allow ({', '.join(f'{v:.6g}' for v, _ in options)}). Got {value!r:.40} instead.")

    def errors(self, data):
        """Errors of the prediction on ``data``: output -> ``{"rmse", "mae", "max"}``."""
        inputs = {k: data[k] for k in self.input_names if k in data}
        pred = self.predict(**inputs)
        pred = pred if isinstance(pred, dict) else {self.output_names[0]: pred}
        return {name: error_summary(np.asarray(data[name], float) - pred[name]) for name in pred}

    # -- serialization ---------------------------------------------------------------
    def to_dict(self):
        form = self._form
        out = {
            "format": _FORMAT,
            "version": _VERSION,
            "spec": self.spec.to_dict(),
            "bases": {n: b.to_dict() for n, b in form.bases.items()},
            "given_bases": {n: b.to_dict() for n, b in form.given_bases.items()},
            "coefficients": self._coef.tolist(),
            "vector_outputs": self.vector_outputs,
            "diagnostics": jsonable(self.diagnostics),
            "training_errors": jsonable(self.training_errors),
            "inverse_domains": {k: list(v) for k, v in self.inverse_domains.items()},
        }
        if self.network is not None and hasattr(self.network, "to_json"):
            out["network"] = json.loads(self.network.to_json())
        if self.choices is not None:
            key, options = self.choices
            out["choices"] = {"constant": key, "options": [
                [v, None if fit is self else fit.to_dict()] for v, fit in options]}
        return out

    def to_json(self, indent=None):
        """JSON text; :meth:`from_json` restores a network that predicts identically."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text):
        data = parse_json(text, "Fitted-network file")
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise FileFormatError(
                f"This JSON is not a fitted network (its 'format' is "
                f"{data.get('format') if isinstance(data, dict) else None!r}, expected {_FORMAT!r}).")
        if data.get("version") not in _READS or isinstance(data.get("version"), bool):
            raise FileFormatError(
                f"Fitted-network file version {data.get('version')!r:.40} is not supported (this funcnets "
                f"reads versions {', '.join(map(str, _READS))}).")
        data = check_file(data, FITTED_FILE, "The fitted-network JSON")
        _check_basis_sizes(data)
        try:
            spec = ModelSpec.from_dict(data["spec"])
            if "network" in data:
                spec.network = Network.from_json(json.dumps(data["network"]))
            form = LinearForm(spec)
            bases = {}
            for n, d in {**data["bases"], **data["given_bases"]}.items():
                try:
                    bases[n] = basis_from_dict(d)
                except (ParameterError, DataError) as err:  # a file's field, not a fit argument
                    raise FileFormatError(f"The fitted-network JSON's basis of {n!r} is invalid: {err}") from None
            missing = [n for n in sum(form.basis_names(), []) if n not in bases]
            if missing:
                raise FileFormatError(
                    f"The fitted-network JSON has no basis for {', '.join(map(repr, missing))}, which its "
                    "model learns or is given ('bases' and 'given_bases'). Was the file edited?")
            form.signs = _output_signs(data["diagnostics"].get("output_signs", {}), spec)
            form.attach_bases(bases, None, refit=False)
            coef = np.array(data["coefficients"], dtype=float).reshape(len(data["coefficients"]), -1) \
                if data["coefficients"] else np.zeros((0, 1))  # rows of finite numbers (FITTED_FILE), or none
            if coef.shape[1] != 1 and not any(data["vector_outputs"].values()):
                raise FileFormatError(
                    f"The fitted-network JSON's 'coefficients' have {coef.shape[1]} columns, but its "
                    "outputs are scalar (one column). Was the file edited?")
            if coef.shape[0] != form.n_columns:
                raise FileFormatError(
                    f"The fitted-network JSON's 'coefficients' has shape {coef.shape}, but its model "
                    f"and bases need {form.n_columns} rows. Was the file edited or truncated?"
                )
            fitted = cls(form, coef, data["diagnostics"], data["vector_outputs"])
            fitted.training_errors = data["training_errors"]
            fitted.inverse_domains = {k: tuple(v) for k, v in data["inverse_domains"].items()}
            fitted.choices = _file_choices(cls, data, fitted)
        except KeyError as err:
            raise FileFormatError(f"The fitted-network JSON lacks the entry {err}.") from None
        return fitted

    def __repr__(self):
        funcs = ", ".join(self._learned()) or "none"
        return (f"<FittedNetwork {self.spec.name!r}: learned {funcs}; "
                f"{len(self.spec.constants)} constants; method {self.diagnostics.get('method')}>")

    def summary(self):
        """The learned functions, coefficients, training errors and solver diagnostics, as text.

        A ``str`` (``print(fitted.summary())``), laid out as statsmodels'
        summaries; a notebook shows the same tables as HTML.  A tensor-product
        model's coefficient array is given by its shape and range.
        """
        return render("fitted_summary", self)

    def _repr_html_(self):
        """IPython's display: :meth:`summary` as HTML tables; see funcnets.display."""
        return render("fitted_html", self)

    # -- internals -------------------------------------------------------------------
    def _free_parts(self, variables, body):
        """Constants and functions of a solution that the fit does not determine."""
        known = set(self.spec.constants) | {str(v) for v in variables}
        symbols = sorted(s.name for s in body.free_symbols if s.name not in known)
        learned = set(self._learned()) | set(self.spec.given)
        conventional = getattr(self._form, "conventional", {})
        funcs = sorted({a.func.__name__ for a in body.atoms(AppliedUndef)
                        if base_name(a.func.__name__) not in learned
                        or base_name(a.func.__name__) in conventional})
        return symbols, funcs

    def _fix_free_parts(self, name, variables, body, values):
        """``(body, fixed)``: ``body`` with the user's ``values`` for its free constants and ``fixed``,
        free function name -> the user's callable; or a ParameterError saying what is free."""
        symbols, funcs = self._free_parts(variables, body)
        missing = [k for k in symbols + funcs if k not in values]
        if missing:
            raise ParameterError(_unidentifiable_message(
                name, variables, body, symbols, funcs, missing, getattr(self._form, "conventional", {})))
        pairs = set(funcs) | {base_name(f) if is_inverse_name(f) else inverse_name(f) for f in funcs}
        extra = [k for k in values if k not in symbols and k not in pairs]  # f with f^-1 is fine
        if extra:
            free = ", ".join(map(repr, symbols + funcs)) or "nothing"
            raise ParameterError(
                f"The 'values' parameter of function fixes the parts of '{name}' that the fit leaves "
                f"free ({free}). Got {', '.join(map(repr, extra))}, which the fit determines or "
                f"'{name}' does not contain.")
        for key in symbols:
            value = values[key]
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and np.isfinite(value)):
                raise ParameterError(
                    f"The 'values' parameter of function must give the free constant {key!r} of "
                    f"'{name}' a finite number. Got {type(value).__name__} {value!r:.40}.")
            body = body.xreplace({sympy.Symbol(key): sympy.Float(float(value))})
        for key in funcs:
            if not callable(values[key]):
                raise ParameterError(
                    f"The 'values' parameter of function must give the free function {key!r} of "
                    f"'{name}' a vectorized callable (e.g. np.exp). Got {type(values[key]).__name__}.")
        return body, {k: values[k] for k in funcs}

    def _learned(self):
        """Learned function name -> ``(basis, coefficients (n_basis, width))``: the functions
        :meth:`function`, :meth:`coefficients` and :attr:`functions` give by name."""
        return {name: (self._form.bases[name], self._coef[self._form.block(name).columns])
                for name in self._form.functions}

    def _check_inputs(self, inputs):
        missing = [n for n in self.input_names if n not in inputs]
        unknown = [n for n in inputs if n not in self.input_names]
        if missing or unknown:
            raise DataError(
                f"predict of '{self.spec.name}' needs the inputs {list(self.input_names)}. "
                + (f"Missing: {missing}. " if missing else "")
                + (f"Not inputs: {unknown}." if unknown else ""))
        arrays = _broadcast("input", "predict", {n: inputs[n] for n in self.input_names})
        return {n: _vector(a) for n, a in zip(self.input_names, arrays)}

    def _predict_output(self, output, data):
        n = len(next(iter(data.values()))) if data else 1
        parts = []
        for lo in range(0, n, CHUNK_ROWS):
            chunk = {k: v[lo:lo + CHUNK_ROWS] for k, v in data.items()}
            A, offset = self._form.inner_matrix(output, chunk)
            parts.append(np.asarray(A @ self._coef) + offset[:, None])
        value = np.vstack(parts)
        if output.outer is not None:
            value = self._inverse(output.outer, value[:, 0])[:, None]
        value = self._form.apply_outer(output, value, data)
        return value if self.vector_outputs.get(output.name) else value[:, 0]

    def _given(self, name, x):
        family, index = self.spec.given[name]
        key = family if family is not None else name
        matrix = self._form.given_bases[key].dense_design_matrix(x)
        return matrix[:, index if family is not None else 0]

    def _inverse(self, name, values):
        basis, coef = self._learned()[name]
        if coef.shape[1] != 1:
            raise DataError(f"The learned function '{name}' is vector-valued and cannot be inverted.")
        domain = self.inverse_domains.get(name) or basis.domain
        return invert_monotone(basis, coef[:, 0], values, domain, name)

    def _evaluate(self, expr, env, fixed):
        """Numeric value of a sympy expression in learned functions (vectorized over ``env``), the
        free ones ``fixed`` (name -> callable) by the caller."""
        n = len(next(iter(env.values()))) if env else 1
        expr = expr.xreplace({c: sympy.Float(float(self.coefficients(c.name))) for c in expr.free_symbols
                              if c.name in self.spec.constants and c not in env})
        functions = {a.func.__name__: fixed.get(a.func.__name__) or self.function(a.func.__name__)
                     for a in expr.atoms(AppliedUndef)}
        value = lambdify(tuple(env), expr, functions, what=f"The function {expr}")(*env.values())
        return np.broadcast_to(np.asarray(value, dtype=float), (n,))


def _solution_text(name, fit):
    """``M(x, y) = f^-1(0.4*f(x) - 0.6*f(y) + 0.3)``: a solution with the fit's constants."""
    lam = fit._model.solutions[name]
    body = lam.expr if isinstance(lam, sympy.Lambda) else lam
    subs = {sympy.Symbol(c): sympy.Float(float(fit.coefficients(c))) for c in fit.spec.constants
            if sympy.Symbol(c) in body.free_symbols}
    body = body.xreplace(subs)
    body = body.xreplace({v: sympy.Float(float(f"{float(v):.6g}")) for v in body.atoms(sympy.Float)})
    variables = ", ".join(map(str, lam.variables)) if isinstance(lam, sympy.Lambda) else ""
    return f"{name}({variables}) = {body}"


def _choice_message(name, key, shown):
    """Every fit of ``name`` the data allow, and how to pick one (see FittedNetwork._chosen)."""
    listed = " and ".join(text for _, text in shown)
    picks = " or ".join(f"fitted.function({name!r}, values={{{key!r}: {v:.6g}}})" for v, _ in shown)
    return (f"The function '{name}' of the original network is not determined by the fit: the data "
            f"fit {listed} equally well (the outputs do not tell them apart). Choose one with "
            f"{picks}.")


def _file_choices(cls, data, fitted):
    """The :attr:`FittedNetwork.choices` of a fitted-network file (None when it has none)."""
    choices = data.get("choices")
    if choices is None:
        return None
    try:
        options = [(float(v), fitted if d is None else cls.from_json(json.dumps(d)))
                   for v, d in choices["options"]]
        return str(choices["constant"]), options
    except (TypeError, ValueError, KeyError, IndexError) as err:
        raise FileFormatError(f"The fitted-network JSON's 'choices' entry is invalid ({err!r:.80}). "
                              "Was the file edited?") from None


def _unidentifiable_message(name, variables, body, symbols, funcs, missing, conventional):
    """Which part of an original function's solution is free, and what fixes it."""
    shown = f"{name}({', '.join(map(str, variables))}) = {body}"
    parts = []
    if symbols:
        point = _fixing_point(name, variables, body, symbols[0])
        parts.append(
            f"the constant{'s' if len(symbols) > 1 else ''} {', '.join(symbols)} "
            f"{'are' if len(symbols) > 1 else 'is'} not identifiable from the outputs (any value "
            "gives the same predictions)" + (f"; fixing {symbols[0]} is the uniqueness "
                                             f"constraint {point}" if point else ""))
    free = [f for f in funcs if base_name(f) not in conventional]
    if free:
        funcs = free
        parts.append(
            f"the function{'s' if len(funcs) > 1 else ''} {', '.join(funcs)} "
            f"{'are' if len(funcs) > 1 else 'is'} arbitrary (only the composition the network "
            "computes is determined)")
    for func in funcs:
        base = base_name(func)
        if base in conventional and base == func:
            rel, composite = conventional[base]
            parts.append(
                f"the level of {base} was fixed by convention ({rel}): the new function "
                f"{composite} absorbed the unknown inside it, and the network does not determine "
                f"that level (fit with your own constraints=[...] fixing {base} completely, or "
                f"pass {base} and {base}^-1)")
    example = ", ".join(f"{k!r}: 1.0" if k in symbols else f"{k!r}: <callable>" for k in missing)
    return (f"The function '{name}' of the original network is not determined by the fit: "
            f"{shown}, where {' and '.join(parts)}. Fix the free part with "
            f"fitted.function({name!r}, values={{{example}}}).")


def _fixing_point(name, variables, body, symbol):
    """``g(0) = a``: the value of the solution at 0 (or 1) that fixing ``symbol`` sets."""
    if len(variables) != 1:
        return ""
    for point in (0, 1):
        value = body.xreplace({variables[0]: sympy.Integer(point)})
        zero_power = any(p.base == 0 for p in value.atoms(sympy.Pow))
        if value.has(sympy.Symbol(symbol)) and not zero_power and not value.has(sympy.zoo, sympy.nan):
            return f"{name}({point}) = {value}"
    return ""


def _prefix(name):
    """``P`` of a tensor constant ``P_i_j``."""
    return name.rsplit("_", 2)[0]


def _broadcast(kind, owner, values):
    """``values`` (name -> value) as float arrays of one shape: the one check of the inputs of
    :meth:`FittedNetwork.predict` and of the arguments of a function of several variables.

    >>> _broadcast("argument", "'F'", {"x": [1, 2], "y": 3.0})[1].tolist()
    [3.0, 3.0]
    >>> _broadcast("input", "predict", {"a": [1, 2], "b": [1, 2, 3]})
    Traceback (most recent call last):
    ...
    funcnets.errors.DataError: The inputs of predict must have one shape (or broadcast to one). Got shapes [(2,), (3,)] ('a', 'b').
    """
    arrays = []
    for name, value in values.items():
        try:
            arrays.append(np.asarray(value, dtype=float))
        except (TypeError, ValueError) as err:
            raise DataError(f"The {kind} {name!r} of {owner} must be numeric ({err}).") from None
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        raise DataError(f"The {kind}s of {owner} must have one shape (or broadcast to one). Got shapes "
                        f"{[a.shape for a in arrays]} ({', '.join(map(repr, values))}).") from None


def _check_basis_sizes(data):
    """Refuse a learned basis larger than the file's coefficients, before it is built.

    Each learned function owns rows of 'coefficients', so no size field of its
    basis (``n_basis``, ``degree``, ``n``, the number of ``exprs``) can exceed
    their number; a basis of 1e9 functions would allocate its knots first.
    """
    rows = len(data["coefficients"])
    for name, entry in data["bases"].items():
        for key, size in basis_sizes(entry).items():
            if size > rows:
                raise FileFormatError(
                    f"The fitted-network JSON's basis of {name!r} declares {key} = {size}, more than "
                    f"the {rows} coefficient rows of the file. Was the file edited?")


def _output_signs(signs, spec):
    """The checked 'output_signs' (+1 or -1 by output): names that are not outputs are refused."""
    unknown = [k for k in signs if k not in spec.outputs]
    if unknown:
        raise FileFormatError(
            f"The fitted-network JSON's field 'diagnostics.output_signs' names {unknown[0]!r:.60}, "
            f"which is not an output (outputs: {', '.join(spec.outputs)}).")
    return {k: int(v) for k, v in signs.items()}


def error_summary(residual):
    """``{"rmse", "mae", "max"}`` of a residual array (all columns together), by the one error sum
    of every learner (:class:`~funcnets.learn.tensor.ErrorStats`).

    >>> error_summary(np.array([[3.0, -4.0], [0.0, 0.0]]))
    {'rmse': 2.5, 'mae': 1.75, 'max': 4.0}
    """
    return ErrorStats.of(np.reshape(np.asarray(residual, dtype=float), (-1, 1))).basic()


def _indexed_constants(constants, prefix):
    out = []
    for col, name in enumerate(constants):
        if name.startswith(prefix + "_"):
            parts = name[len(prefix) + 1:].split("_")
            if all(p.isdigit() for p in parts):
                out.append((tuple(int(p) for p in parts), col))
    if out and len({len(idx) for idx, _ in out}) == 1:
        return out
    return []


def _expression(coef, symbolic):
    """``sum_k coef[k] * symbolic[k]`` without the negligible terms (see :attr:`FittedNetwork.functions`)."""
    magnitude = np.abs(coef)
    negligible = magnitude <= NEGLIGIBLE_COEFFICIENT * np.max(magnitude, initial=0.0)
    return sympy.Add(*[sympy.Float(c) * phi for c, phi, drop in zip(coef, symbolic, negligible) if not drop])


def _vector(x):
    return np.atleast_1d(np.asarray(x, dtype=float)).ravel()


def _squeeze(value):
    return value[:, 0] if value.ndim == 2 and value.shape[1] == 1 else value


