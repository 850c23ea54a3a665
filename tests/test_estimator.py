"""Tests of the scikit-learn-compatible FunctionalNetworkRegressor (without scikit-learn)."""

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import Polynomial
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
    with pytest.raises(DataError, match="columns"):
        est.predict(np.zeros((3, 3)))


def test_sample_weight_zero_ignores_rows():
    X, y = _data()
    y_bad = y.copy()
    y_bad[:10] += 100.0
    w = np.r_[np.zeros(10), np.ones(70)]
    est = FunctionalNetworkRegressor(bases=Polynomial(3), constraints=["f_2(0)"]).fit(X, y_bad, sample_weight=w)
    np.testing.assert_allclose(est.predict(X[10:]), y[10:], atol=1e-10)
