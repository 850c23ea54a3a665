"""Tests of the scikit-learn-compatible FunctionalNetworkRegressor: its contract without scikit-learn, then
with it (cross-validation, grid search, pipelines and scikit-learn's own estimator checks, skipped without it)."""

import warnings

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.errors import DataError, NotFittedError, ParameterError
from funcnets.learn import FunctionalNetworkRegressor


def _data(n=80, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.random((n, 2))
    return X, X[:, 0] ** 3 - X[:, 1] + 0.5


def test_init_stores_parameters_only_and_get_set_params_round_trip():
    est = FunctionalNetworkRegressor(bases=Polynomial(3), method="l1")
    params = est.get_params()
    assert params == {"network": None, "bases": Polynomial(3), "method": "l1", "penalty": None,
                      "constraints": None, "input_names": None}
    clone = type(est)(**params)
    assert clone.get_params() == params
    assert est.set_params(method="lstsq") is est and est.method == "lstsq"
    assert not [k for k in vars(est) if k.endswith("_")]
    with pytest.raises(ParameterError, match="'degree' parameter is not a parameter"):
        est.set_params(degree=3)


def test_fit_returns_self_learns_attributes_and_scores_r2():
    X, y = _data()
    est = FunctionalNetworkRegressor(bases=Polynomial(3), constraints=["f_2(0)"])
    assert est.fit(X, y) is est
    assert est.n_features_in_ == 2 and est.output_name_ == "z"
    Xt, yt = _data(50, 1)
    np.testing.assert_allclose(est.predict(Xt), yt, atol=1e-12)
    noisy = yt + 0.1
    r2 = 1 - np.sum((noisy - est.predict(Xt)) ** 2) / np.sum((noisy - noisy.mean()) ** 2)
    assert est.score(Xt, noisy) == pytest.approx(r2, rel=1e-12)


def test_predict_before_fit_is_refused():
    with pytest.raises(NotFittedError, match="not fitted"):
        FunctionalNetworkRegressor().predict(np.zeros((2, 2)))


def test_input_names_map_columns_to_a_user_network():
    net = fn.Network("mine")
    a, b = net.inputs("a", "b")
    net.output("out", net.neuron(fn.SUM, net.neuron(net.function("g"), a), b, weights=[1, "c"]))
    X, y = _data()
    est = FunctionalNetworkRegressor(net, bases=Polynomial(3), input_names=["b", "a"])
    est.fit(X, X[:, 1] ** 2 + 2 * X[:, 0])
    assert est.fitted_.coefficients("c") == pytest.approx(2.0, abs=1e-12)
    with pytest.raises(DataError, match="X has 3 features, but .* expecting 2 features"):
        est.predict(np.zeros((3, 3)))


def test_sample_weight_zero_ignores_rows():
    X, y = _data()
    y_bad = y.copy()
    y_bad[:10] += 100.0
    w = np.r_[np.zeros(10), np.ones(70)]
    est = FunctionalNetworkRegressor(bases=Polynomial(3), constraints=["f_2(0)"]).fit(X, y_bad, sample_weight=w)
    np.testing.assert_allclose(est.predict(X[10:]), y[10:], atol=1e-10)


# ------------------------------------------------------------------ with scikit-learn
def _smooth(n=200, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.random((n, 2))
    return X, np.sin(3 * X[:, 0]) + X[:, 1] ** 2


def test_is_a_regressor_to_scikit_learn():
    base = pytest.importorskip("sklearn.base")
    assert base.is_regressor(FunctionalNetworkRegressor())
    assert base.clone(FunctionalNetworkRegressor(bases=BSpline(8))).get_params()["bases"] == BSpline(8)


def test_cross_validation_folds_predict_with_b_splines():
    """Each fold's test points lie a little outside its training range: B-splines continue there."""
    model_selection = pytest.importorskip("sklearn.model_selection")
    X, y = _smooth()
    est = FunctionalNetworkRegressor(bases=BSpline(8))
    for cv in (5, model_selection.KFold(5, shuffle=True, random_state=0)):
        scores = model_selection.cross_val_score(est, X, y, cv=cv, error_score="raise")
        assert np.all(scores > 0.9999), scores  # the true function: R^2 of a smooth fit is near 1
        predicted = model_selection.cross_val_predict(est, X, y, cv=cv)
        np.testing.assert_allclose(predicted, y, atol=2e-3)  # against the true function


def test_grid_search_and_pipeline():
    model_selection = pytest.importorskip("sklearn.model_selection")
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    X, y = _smooth()
    grid = model_selection.GridSearchCV(FunctionalNetworkRegressor(),
                                        {"bases": [Polynomial(1), BSpline(4), BSpline(8)]}, cv=3)
    grid.fit(X, y)
    assert grid.best_params_["bases"] == BSpline(8)  # sin(3x) needs the richest basis
    Xt, yt = _smooth(50, 1)
    np.testing.assert_allclose(grid.predict(Xt), yt, atol=2e-3)
    pipe = make_pipeline(StandardScaler(), FunctionalNetworkRegressor(bases=BSpline(8))).fit(X, y)
    np.testing.assert_allclose(pipe.predict(Xt), yt, atol=2e-3)
    assert pipe.score(Xt, yt) > 0.9999


def _estimator_checks():
    """scikit-learn's own checks of the default estimator and of one line per feature, or a skip."""
    try:
        import sklearn
        from sklearn.utils.estimator_checks import parametrize_with_checks
    except ImportError:
        return pytest.mark.parametrize("estimator, check", [
            pytest.param(None, None, marks=pytest.mark.skip(reason="scikit-learn is not installed"))])
    from funcnets.learn.estimator import expected_failed_checks

    estimators = [FunctionalNetworkRegressor(), FunctionalNetworkRegressor(bases=Polynomial(1))]
    kwargs = {"expected_failed_checks": expected_failed_checks}  # 1.5: the _xfail_checks tag, the same
    with warnings.catch_warnings():  # not a BaseEstimator by design: funcnets does not import sklearn
        warnings.filterwarnings("ignore", "Estimator FunctionalNetworkRegressor does not inherit")
        if tuple(int(v) for v in sklearn.__version__.split(".")[:2]) >= (1, 6):
            return parametrize_with_checks(estimators, **kwargs)
        return parametrize_with_checks(estimators)


@_estimator_checks()
def test_scikit_learn_estimator_checks(estimator, check):
    check(estimator)
