"""Tests of fn.select: tables over a grid, test errors, k-fold CV, MDL, heat map."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.errors import ParameterError
from funcnets.learn import fit, select


def _separable_data(n, seed):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    return {"x": x, "y": y, "z": (1 + x**2) * (2 - y + y**3)}


def _separable(degree):
    return fn.models.separable(degree, degree)


def test_select_tabulates_train_and_test_errors_and_picks_the_exact_model():
    train, test = _separable_data(120, 0), _separable_data(200, 1)
    sel = select(_separable, train, {"degree": [1, 2, 3, 4]}, bases=lambda degree: Polynomial(degree),
                 test=test, progress=False)
    assert [row["degree"] for row in sel.table] == [1, 2, 3, 4]
    assert sel.criterion == "test_rmse" and sel.best == {"degree": 3}
    assert sel.table[2]["test_rmse"] < 1e-12 and sel.table[1]["test_rmse"] > 1e-3
    # an independent check of one table entry
    fitted = fit(_separable(2), train, bases=Polynomial(2))
    residual = fitted.predict(x=test["x"], y=test["y"]) - test["z"]
    assert sel.table[1]["test_max"] == pytest.approx(np.abs(residual).max(), rel=1e-12)
    assert sel.best_fitted.training_errors["z"]["max"] < 1e-12


def test_cross_validation_and_mdl_columns():
    train = _separable_data(90, 2)
    rng = np.random.default_rng(3)
    train["z"] = train["z"] + 1e-3 * rng.standard_normal(90)
    sel = select(_separable, train, {"degree": [1, 3, 5]}, bases=lambda degree: Polynomial(degree),
                 cv=3, criterion="mdl", progress=False)
    assert sel.best == {"degree": 3}
    for row in sel.table:
        n, p = 90, row["n_free"]
        rss = 90 * row["train_rmse"] ** 2
        assert row["mdl"] == pytest.approx(0.5 * n * np.log(rss / n) + 0.5 * p * np.log(n), rel=1e-9)
    assert sel.table[1]["cv_rmse"] < sel.table[0]["cv_rmse"]


def test_two_parameter_grid_over_network_structure_and_heat_map():
    rng = np.random.default_rng(4)
    s, t = rng.random((2, 400))
    data = {"s": s, "t": t, "P": np.sin(2 * s) * t**2}
    sel = select(lambda M, N: fn.models.tensor_product_surface(M - 1, N - 1), data,
                 {"M": [4, 5], "N": [4, 6]}, bases=lambda M, N: {"f": BSpline(M), "f*": BSpline(N)},
                 progress=False)
    values, axes = sel.values("train_rmse")
    assert values.shape == (2, 2) and axes == [[4, 5], [4, 6]]
    assert values[1, 1] < values[0, 0]
    figure = sel.plot()
    assert figure.axes and "M" in str(sel) and "*" in sel.to_text()


def test_candidates_that_cannot_be_fitted_are_recorded():
    x = np.linspace(0, 1, 12)
    data = {"x_1": x, "x_2": np.random.default_rng(6).random(12), "z": x}
    sel = select(fn.models.additive(2), data, {"n": [3, 30]},
                 bases=lambda n: {"f_1": BSpline(n, degree=1), "f_2": Polynomial(1, constant=False)},
                 progress=False)
    assert sel.table[1]["error"].startswith("DataError: 12 equations")
    assert sel.best == {"n": 3}
    lines = sel.to_text().splitlines()
    assert lines[1].startswith("*") and lines[2].startswith("!")
    assert lines[-1].startswith("! n=30: DataError: 12 equations")


def test_grid_parameters_must_be_used_and_criteria_need_their_data():
    data = _separable_data(20, 5)
    with pytest.raises(ParameterError, match="neither 'model' nor 'bases'"):
        select(_separable(1), data, {"degree": [1]}, bases=Polynomial(1), progress=False)
    with pytest.raises(ParameterError, match="needs test data"):
        select(_separable, data, {"degree": [1]}, bases=lambda degree: Polynomial(degree),
               criterion="test_rmse", progress=False)


def test_cross_validated_rmse_equals_refits_on_each_training_fold():
    """cv_rmse (select's folds summed by learn.cross_validated) against fit on the other folds'
    samples and the residuals at the fold, on the folds of kfold_labels."""
    from funcnets.learn import kfold_labels

    rng = np.random.default_rng(11)
    x, y = rng.random((2, 60))
    train = {"x": x, "y": y, "z": (1 + x**2) * (2 - y) + 1e-2 * rng.standard_normal(60)}
    sel = select(_separable, train, {"degree": [1, 2]}, bases=lambda degree: Polynomial(degree), cv=4,
                 random_state=5, progress=False)
    folds = kfold_labels(60, 4, 5)
    for row in sel.table:
        residual = []
        for k in range(4):
            part = {name: v[folds != k] for name, v in train.items()}
            fitted = fit(_separable(row["degree"]), part, bases=Polynomial(row["degree"]))
            residual.append(fitted.predict(x=x[folds == k], y=y[folds == k]) - train["z"][folds == k])
        assert row["cv_rmse"] == pytest.approx(np.sqrt(np.mean(np.concatenate(residual) ** 2)), rel=1e-9)



def test_select_passes_grid_true_to_fit_and_scores_every_grid_point_in_its_order():
    """``select(..., grid=True)`` fits every candidate on gridded data (its third parameter,
    ``candidates``, no longer takes fit's ``grid=`` keyword): each row's training and test
    errors are those of ``fit(..., grid=True)`` predicted at every grid point, looped over
    naively (a non-square grid, so that another order would show); the best candidate is
    refitted on the grid; the old keyword ``grid={...}`` for the candidates still works."""
    s, t = np.linspace(0, 1, 11), np.linspace(0, 1, 7) ** 1.5
    Z = np.sin(3 * s)[:, None] * np.exp(t)[None, :] + s[:, None] * t[None, :] ** 2
    data = {"s": s, "t": t, "P": Z}
    model = lambda n: fn.models.tensor_product_surface(n, n)  # noqa: E731
    sel = select(model, data, {"n": [3, 4]}, bases=lambda n: BSpline(n + 1), test=data, grid=True,
                 progress=False)
    for row in sel.table:
        fitted = fit(model(row["n"]), data, bases=BSpline(row["n"] + 1), grid=True)
        residual = [Z[i, j] - float(np.ravel(fitted.predict(s=np.array([s[i]]), t=np.array([t[j]])))[0])
                    for i in range(len(s)) for j in range(len(t))]
        assert row["error"] is None
        for prefix in ("train", "test"):
            assert row[f"{prefix}_rmse"] == pytest.approx(np.sqrt(np.mean(np.square(residual))), rel=1e-9)
            assert row[f"{prefix}_max"] == pytest.approx(np.max(np.abs(residual)), rel=1e-9)
    assert sel.best == {"n": 4} and "grid" in sel.best_fitted.diagnostics["solver"]
    flat = {"s": np.repeat(s, len(t)), "t": np.tile(t, len(s)), "P": Z.ravel()}  # scattered points
    old = select(model, flat, bases=lambda n: BSpline(n + 1), grid={"n": [3, 4]}, progress=False)
    assert [row["n"] for row in old.table] == [3, 4] and all(row["error"] is None for row in old.table)


def test_a_candidate_that_cannot_be_fitted_has_the_columns_of_a_fitted_one_in_their_order():
    """A failed candidate's row holds NaN in every column a fitted row has, in the same order (the
    table's columns are its first row's), and the reason in ``error``."""
    train, test = _separable_data(30, 0), _separable_data(30, 1)
    sel = select(_separable, train, {"degree": [7, 2]}, bases=lambda degree: Polynomial(degree), test=test,
                 cv=3, progress=False)
    failed, fitted = sel.table
    assert list(failed) == list(fitted) and failed["error"] and fitted["error"] is None
    assert all(np.isnan(failed[c]) for c in failed if c.endswith(("rmse", "mae", "max")) or c == "mdl")
    assert sel.columns == list(fitted) and sel.best == {"degree": 2}
