"""A scikit-learn regressor over functional networks (scikit-learn is not needed to use it).

:class:`FunctionalNetworkRegressor` follows the estimator contract: ``__init__``
only stores its keyword parameters, ``fit(X, y)`` returns ``self``, learned
state ends in ``_``, ``predict`` refuses to run before ``fit``,
``get_params`` / ``set_params`` work with ``sklearn.base.clone`` and grid
search, and ``score`` is the coefficient of determination R^2.  ``X`` is a 2-D
array whose columns are the network's inputs in order (or ``input_names``);
``y`` is the single output, ``(n,)`` or ``(n, d)``.

It is a regressor to scikit-learn 1.5 and later (``is_regressor``,
``cross_val_score``, ``GridSearchCV``, ``Pipeline``): it gives its estimator
tags (``__sklearn_tags__``, and ``_more_tags`` for scikit-learn < 1.6) without
importing scikit-learn until scikit-learn asks for them.  scikit-learn's
``check_estimator`` passes for it, except the checks that
:func:`expected_failed_checks` names, each with its reason (tests/test_estimator.py
runs them against the installed release).

Examples
--------
>>> import numpy as np
>>> from funcnets.bases import Polynomial
>>> from funcnets.learn import FunctionalNetworkRegressor
>>> rng = np.random.default_rng(0)
>>> X = rng.random((60, 2)); y = np.exp(X[:, 0]) + X[:, 1] ** 2
>>> est = FunctionalNetworkRegressor(bases=Polynomial(6), constraints=["f_2(0)"]).fit(X, y)
>>> round(est.score(X, y), 8)
1.0
>>> est.n_features_in_, est.input_names_
(2, ('x_1', 'x_2'))
"""

import inspect

import numpy as np

from ..errors import DataError, NotFittedError, ParameterError
from .solvers._fit import fit
from .solvers._fit import with_uniqueness
from .form.spec import ModelSpec
from ..bases import Polynomial
from ..models import additive

__all__ = ["FunctionalNetworkRegressor", "expected_failed_checks", "CONVENTION_CHECKS", "SMALL_DATA_CHECKS"]

#: scikit-learn's estimator checks that do not pass for any configuration, by name, with the reason.
CONVENTION_CHECKS = {
    "check_estimators_unfitted": (
        "predict before fit raises funcnets.NotFittedError (a FuncNetError and an AttributeError, as "
        "scikit-learn's own is); it cannot be scikit-learn's class without importing scikit-learn"),
    "check_dtype_object": (
        "an X that numpy cannot read as numbers is refused with funcnets' DataError, a ValueError "
        "(funcnets' one error for bad data), where scikit-learn expects numpy's TypeError"),
    "check_sample_weight_equivalence_on_dense_data": (
        "27 samples of 30 features: fewer samples than an additive model has coefficients (an "
        "intercept and a slope per feature at least); the fit is refused with a DataError"),
    "check_sample_weight_equivalence_on_sparse_data": (
        "X must be dense (the sparse input tag is False) and a sparse X is refused with a DataError; "
        "scikit-learn 1.6 runs this check whatever the tag"),
}

#: Checks whose data cannot determine a model richer than a line per feature: refused by name.
SMALL_DATA_CHECKS = dict.fromkeys(
    ("check_estimators_dtypes", "check_sample_weights_not_an_array", "check_sample_weights_shape",
     "check_sample_weights_pandas_series",
     "check_sample_weights_not_overwritten", "check_regressor_multioutput",
     "check_regressors_no_decision_function",
     "check_sample_weights_invariance",  # (scikit-learn < 1.6)
     "check_n_features_in_after_fitting"),  # (scikit-learn 1.6: 10 samples of 4 features)
    "the check's data cannot determine more than a line per feature (integer X with 2 or 3 distinct "
    "values a column, 10 or 11 samples of 4 or 10 features); funcnets refuses such a fit with a "
    "SingularSystemError or DataError that names the fix")


def expected_failed_checks(estimator):
    """scikit-learn's estimator checks that ``estimator`` does not pass, by name, with the reason.

    Given to ``check_estimator`` / ``parametrize_with_checks`` as
    ``expected_failed_checks`` (scikit-learn >= 1.6) and as the
    ``_xfail_checks`` tag (scikit-learn < 1.6).  A model of one line per
    feature (``bases=Polynomial(1)``) passes every check but those of
    :data:`CONVENTION_CHECKS`; the default (cubic polynomials) also meets
    :data:`SMALL_DATA_CHECKS`.

    >>> from funcnets.bases import Polynomial
    >>> sorted(expected_failed_checks(FunctionalNetworkRegressor(bases=Polynomial(1))))[:3]
    ['check_dtype_object', 'check_estimators_unfitted', 'check_sample_weight_equivalence_on_dense_data']
    >>> len(expected_failed_checks(FunctionalNetworkRegressor()))
    13
    """
    linear = estimator.network is None and getattr(estimator.bases, "n_basis", 3) <= 2
    return {**CONVENTION_CHECKS, **({} if linear else SMALL_DATA_CHECKS)}


class FunctionalNetworkRegressor:
    """Fit a functional network with the scikit-learn API.

    Parameters
    ----------
    network : Network, Simplification, ModelSpec or None
        The model; None builds the additive model ``z = f_1(x_1) + ... + f_k(x_k)``
        for the ``k`` columns of ``X`` (``fn.models.additive``).
    bases : Basis or dict or None
        As for :func:`funcnets.fit`; None means ``Polynomial(3)``.
    method, penalty, constraints : see :func:`funcnets.fit`.
    input_names : sequence of str or None
        Network input fed by each column of ``X`` (default: the network's order).

    Attributes
    ----------
    fitted_ : FittedNetwork
    n_features_in_ : int
    input_names_ : tuple of str
    output_name_ : str
    diagnostics_ : dict
    """

    def __init__(self, network=None, bases=None, method="lstsq", penalty=None, constraints=None,
                 input_names=None):
        self.network = network
        self.bases = bases
        self.method = method
        self.penalty = penalty
        self.constraints = constraints
        self.input_names = input_names

    # -- scikit-learn plumbing ---------------------------------------------------------
    _estimator_type = "regressor"  # what scikit-learn < 1.6 reads (is_regressor, cross-validation)

    def __sklearn_tags__(self):
        """scikit-learn's tags (>= 1.6): a regressor of dense 2-D numbers, one or several outputs."""
        from sklearn.utils import InputTags, RegressorTags, Tags, TargetTags

        return Tags(estimator_type="regressor", target_tags=TargetTags(required=True, multi_output=True),
                    regressor_tags=RegressorTags(), input_tags=InputTags())

    def _more_tags(self):
        """scikit-learn's tags before 1.6."""
        return {"multioutput": True, "requires_y": True, "_xfail_checks": expected_failed_checks(self)}

    def __sklearn_is_fitted__(self):
        return hasattr(self, "fitted_")

    @classmethod
    def _get_param_names(cls):
        return [p for p in inspect.signature(cls.__init__).parameters if p != "self"]

    def get_params(self, deep=True):
        """Parameters of this estimator (``deep`` is accepted for compatibility)."""
        return {name: getattr(self, name) for name in self._get_param_names()}

    def set_params(self, **params):
        """Set parameters; returns self."""
        valid = self._get_param_names()
        for key, value in params.items():
            if key not in valid:
                raise ParameterError(
                    f"The '{key}' parameter is not a parameter of FunctionalNetworkRegressor "
                    f"(those are {', '.join(valid)}). Got {key}={value!r}.")
            setattr(self, key, value)
        return self

    def __repr__(self):
        changed = {k: v for k, v in self.get_params().items()
                   if v is not inspect.signature(self.__init__).parameters[k].default}
        return f"FunctionalNetworkRegressor({', '.join(f'{k}={v!r}' for k, v in changed.items())})"

    # -- learning -----------------------------------------------------------------------
    def fit(self, X, y, sample_weight=None):
        """Learn from ``X`` (n, k) and ``y`` (n,) or (n, d); returns self."""
        X = _as_2d(X)
        if y is None:
            raise DataError("FunctionalNetworkRegressor requires y to be passed, but the target y is None.")
        y = _as_y(y)
        if len(y) != len(X):
            raise DataError(f"X and y must have the same number of rows. Got {len(X)} and {len(y)}.")
        if len(X) < 2:
            raise DataError(f"FunctionalNetworkRegressor needs at least 2 samples to fit. Got "
                            f"{len(X)} sample{'' if len(X) == 1 else 's'} (n_samples = {len(X)}).")
        network = self.network
        if network is None:
            network = additive(X.shape[1])

        spec = ModelSpec.coerce(with_uniqueness(network))  # Steps 3 and 4, as fn.fit does
        names = tuple(self.input_names) if self.input_names is not None else tuple(spec.inputs)
        if self.input_names is not None and set(names) != set(spec.inputs):
            unknown = [n for n in names if n not in spec.inputs]
            missing = [n for n in spec.inputs if n not in names]
            raise ParameterError(
                f"The 'input_names' parameter of FunctionalNetworkRegressor must name the network's "
                f"inputs {list(spec.inputs)}, one per column of X."
                + (f" Not inputs: {unknown}." if unknown else "") + (f" Missing: {missing}." if missing else ""))
        if len(names) != X.shape[1] or set(names) != set(spec.inputs):
            raise DataError(
                f"X has {X.shape[1]} columns but the network's inputs are {list(spec.inputs)}; "
                "pass input_names to map columns to inputs.")
        if len(spec.outputs) != 1:
            raise ParameterError("FunctionalNetworkRegressor needs a network with one output. "
                                 f"Got outputs {list(spec.outputs)}.")

        data = {name: X[:, k] for k, name in enumerate(names)}
        data[spec.outputs[0]] = y
        self.fitted_ = fit(spec, data, bases=self.bases if self.bases is not None else Polynomial(3),
                           method=self.method, penalty=self.penalty, constraints=self.constraints,
                           weights=sample_weight)
        self.n_features_in_ = X.shape[1]
        self.input_names_ = names
        self.output_name_ = spec.outputs[0]
        self.diagnostics_ = self.fitted_.diagnostics
        return self

    def predict(self, X):
        """Predicted output for the rows of ``X``."""
        if not hasattr(self, "fitted_"):
            raise NotFittedError("This FunctionalNetworkRegressor is not fitted yet; call fit(X, y) first.")
        X = _as_2d(X)
        if X.shape[1] != self.n_features_in_:
            raise DataError(f"X has {X.shape[1]} features, but FunctionalNetworkRegressor is expecting "
                            f"{self.n_features_in_} features as input (one column per network input "
                            f"{list(self.input_names_)}).")
        return self.fitted_.predict(**{name: X[:, k] for k, name in enumerate(self.input_names_)})

    def score(self, X, y, sample_weight=None):
        """Coefficient of determination R^2 (averaged over output columns)."""
        y = _as_y(y)
        pred = self.predict(X)
        w = np.ones(len(y)) if sample_weight is None else np.asarray(sample_weight, dtype=float)
        y2, p2 = y.reshape(len(y), -1), pred.reshape(len(y), -1)
        mean = np.average(y2, axis=0, weights=w)
        ss_res = np.sum(w[:, None] * (y2 - p2) ** 2, axis=0)
        ss_tot = np.sum(w[:, None] * (y2 - mean) ** 2, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            r2 = np.where(ss_tot > 0, 1 - ss_res / ss_tot, np.where(ss_res == 0, 1.0, 0.0))
        return float(np.mean(r2))


def _numeric(value, name, shape_hint):
    """``value`` as a finite float array, or a DataError in scikit-learn's words (its checks match them)."""
    if hasattr(value, "toarray") or hasattr(value, "tocsr"):
        raise DataError(f"{name} is a sparse matrix; FunctionalNetworkRegressor needs a dense array. "
                        f"Pass {name}.toarray().")
    try:
        arr = np.asarray(value)
        if arr.dtype.kind == "c":
            raise DataError(f"Complex data not supported: {name} holds complex numbers; "
                            "FunctionalNetworkRegressor needs real data.")
        arr = arr.astype(float)
    except (TypeError, ValueError) as err:
        if isinstance(err, DataError):
            raise
        raise DataError(
            f"{name} must be a numeric array of shape {shape_hint} with rows of equal length ({err})."
        ) from None
    if not np.all(np.isfinite(arr)):
        what = "NaN" if np.any(np.isnan(arr)) else "infinity or a value too large for dtype('float64')"
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise DataError(f"Input {name} contains {what} ({bad} non-finite of {arr.size} values). "
                        "Remove or impute them before fitting or predicting.")
    return arr


def _as_y(y):
    y = _numeric(y, "y", "(n_samples,) or (n_samples, n_outputs)")
    if y.ndim not in (1, 2):
        raise DataError(f"y must be a 1-D or 2-D array (n_samples[, n_outputs]). Got shape {y.shape}.")
    return y


def _as_2d(X):
    X = _numeric(X, "X", "(n_samples, n_features)")
    if X.ndim != 2:
        raise DataError(f"X must be a 2-D array (n_samples, n_features). Got shape {X.shape}. Reshape "
                        "your data: X.reshape(-1, 1) for a single feature, X.reshape(1, -1) for a single sample.")
    if X.shape[1] == 0:
        raise DataError(f"X has 0 feature(s) (shape={X.shape}) while a minimum of 1 is required.")
    return X
