"""Behaviour that a mutation of the library once left unnoticed, pinned against independent oracles.

Each test here was written after a hand-made mutation of a decision point
(a validation check, a solver's choice, a tie rule, the gauge, the mean
shift) passed the rest of the suite; the test fails on that mutation.  The
oracles are naive: a dense hat matrix and its trace, scipy's B-spline design
matrices, ``numpy.linalg.lstsq``, the true function.
"""

import numpy as np
import pytest
import scipy.interpolate as si
import scipy.linalg as sla

import funcnets as fn
from funcnets.bases import BSpline, Polynomial


def rng(seed):
    return np.random.default_rng(seed)


def cubic_design(x, n_basis):
    """scipy's design matrix of the uniform clamped cubic B-splines on [0, 1] (funcnets' "uniform")."""
    knots = np.r_[[0.0] * 3, np.linspace(0, 1, n_basis - 2), [1.0] * 3]
    return si.BSpline.design_matrix(np.atleast_1d(x), knots, 3).toarray()


def difference_penalty(n_basis):
    """The P-spline penalty of Eilers & Marx: squared second differences of the coefficients."""
    D = np.diff(np.eye(n_basis), 2, axis=0)
    return D.T @ D


# --------------------------------------------------------------- GCV of the general path
def additive_problem(n=200, m=12, seed=3):
    """z = f_1(x_1) + f_2(x_2) + noise, the gauge f_1(0.5) = 0, and its naive hat matrix."""
    r = rng(seed)
    x1, x2 = r.random((2, n))
    z = np.sin(3 * x1) + x2**2 + 0.1 * r.standard_normal(n)
    A = np.hstack([cubic_design(x1, m), cubic_design(x2, m)])
    P = sla.block_diag(difference_penalty(m), difference_penalty(m))
    Z = sla.null_space(np.hstack([cubic_design(0.5, m), np.zeros((1, m))]))  # f_1(0.5) = 0
    return {"x_1": x1, "x_2": x2, "z": z}, A @ Z, Z.T @ P @ Z, m


def brute_force_gcv(M, Pr, z, lam, w=None):
    """n RSS / (n - trace H)^2 with the hat matrix H formed densely (weights: W^1/2 scaling)."""
    sw = np.ones(len(z)) if w is None else np.sqrt(w)
    Ms, zs = M * sw[:, None], z * sw
    H = Ms @ np.linalg.solve(Ms.T @ Ms + lam * Pr, Ms.T)
    res = zs - H @ zs
    n = np.count_nonzero(sw)
    return n * (res @ res) / (n - np.trace(H)) ** 2


@pytest.mark.parametrize("streamed", [False, True], ids=["in memory", "streamed"])
@pytest.mark.parametrize("weighted", [False, True], ids=["unweighted", "weighted"])
def test_the_general_paths_gcv_weight_minimizes_a_brute_force_gcv_score(streamed, weighted):
    """penalty='gcv' on a non-tensor model picks the weight that minimizes GCV, not merely one that
    solves: the brute-force score over 721 weights (10^-10 .. 10^8) has its minimum within one step
    of the learner's grid (0.2 decades) of the chosen weight, at a score within 1 %; and the score
    reported is the brute-force score at that weight."""
    data, M, Pr, m = additive_problem()
    w = rng(4).uniform(0.5, 2.0, len(data["z"])) if weighted else None
    kwargs = {"bases": {"f_1": BSpline(m, domain=(0, 1)), "f_2": BSpline(m, domain=(0, 1))},
              "penalty": "gcv", "constraints": ["f_1(0.5)"]}
    if streamed:
        data = [{k: v[a:a + 50] for k, v in data.items()} for a in range(0, 200, 50)]
        if weighted:
            w = [w[a:a + 50] for a in range(0, 200, 50)]
    fitted = fn.fit(fn.models.additive(2), data, weights=w, **kwargs)
    lam = fitted.diagnostics["penalty"]
    z = np.concatenate([c["z"] for c in data]) if streamed else data["z"]
    wv = None if w is None else np.concatenate(w) if streamed else w
    grid = np.logspace(-10, 8, 721)
    scores = np.array([brute_force_gcv(M, Pr, z, g, wv) for g in grid])
    best = int(np.argmin(scores))
    assert 0 < best < len(grid) - 1  # an interior minimum: the grid brackets it
    assert abs(np.log10(lam / grid[best])) <= 0.2 + 1e-9
    assert brute_force_gcv(M, Pr, z, lam, wv) <= scores[best] * 1.01
    assert fitted.diagnostics["gcv"] == pytest.approx(brute_force_gcv(M, Pr, z, lam, wv), rel=1e-6)


# --------------------------------------------------------------- weights of fn.fit
def weights_problem():
    r = rng(5)
    x1, x2 = r.random((2, 50))
    return {"x_1": x1, "x_2": x2, "z": np.sin(3 * x1) + x2**2}


@pytest.mark.parametrize("penalty", [None, "gcv"])
@pytest.mark.parametrize("weights, message", [
    (np.where(np.arange(50) == 7, -1.0, 1.0),
     "The 'weights' parameter of fit must be finite and nonnegative: 1 of the 50 are not (the first "
     "at index 7: -1). Give each sample a weight >= 0 (0 leaves it out)."),
    (np.where(np.arange(50) % 10 == 3, np.nan, 1.0),
     "The 'weights' parameter of fit must be finite and nonnegative: 5 of the 50 are not (the first "
     "at index 3: nan). Give each sample a weight >= 0 (0 leaves it out)."),
    (np.zeros(50),
     "The 'weights' parameter of fit is all zero: no sample enters the fit. Give the 50 samples "
     "positive weights (0 leaves a sample out)."),
], ids=["negative", "nan", "all zero"])
def test_fit_refuses_bad_weights_by_name(weights, message, penalty):
    """Without the check a negative weight dies inside scipy (a raw ValueError from sqrt of the
    weights) and all-zero weights read as a singular system that blames the basis."""
    with pytest.raises(fn.DataError) as err:
        fn.fit(fn.models.additive(2), weights_problem(), bases=Polynomial(3), weights=weights,
               penalty=penalty)
    assert str(err.value) == message


def test_streamed_fit_refuses_negative_weights_by_name():
    data = weights_problem()
    chunks = [{k: v[a:a + 25] for k, v in data.items()} for a in (0, 25)]
    w = [np.ones(25), np.where(np.arange(25) < 2, -1.0, 1.0)]
    with pytest.raises(fn.DataError, match=r"finite and nonnegative: 2 of the 50 are not \(the first at index 25: -1\)"):
        fn.fit(fn.models.additive(2), chunks, bases=Polynomial(3), weights=w)


@pytest.mark.parametrize("streamed", [False, True], ids=["in memory", "streamed"])
def test_a_given_weights_gcv_score_does_not_count_rows_of_weight_zero(streamed):
    """The GCV score reported for a fixed penalty weight is the brute-force score with the rows of
    weight 0 left out of n, as it is when GCV chooses the weight (it had counted them: the same
    weight scored 0.0015 given and 0.0023 chosen)."""
    data, M, Pr, m = additive_problem(n=200, seed=6)
    w = np.where(np.arange(200) % 3 == 0, 0.0, 1.0)
    kwargs = {"bases": {"f_1": BSpline(m, domain=(0, 1)), "f_2": BSpline(m, domain=(0, 1))},
              "penalty": 0.5, "constraints": ["f_1(0.5)"]}
    if streamed:
        fitted = fn.fit(fn.models.additive(2), [{k: v[a:a + 50] for k, v in data.items()}
                                                for a in range(0, 200, 50)],
                        weights=[w[a:a + 50] for a in range(0, 200, 50)], **kwargs)
    else:
        fitted = fn.fit(fn.models.additive(2), data, weights=w, **kwargs)
    assert fitted.diagnostics["gcv"] == pytest.approx(brute_force_gcv(M, Pr, data["z"], 0.5, w), rel=1e-6)


# --------------------------------------------------------------- parameter checks at their bounds
def test_check_int_refuses_bools_and_values_just_past_its_bounds():
    """True is an int to Python but not a degree; the bounds are inclusive and no wider."""
    from funcnets._validation import check_int

    with pytest.raises(fn.ParameterError, match=r"^The 'degree' parameter of BSpline must be an int >= 0\. "
                                                r"Got True instead\.$"):
        BSpline(8, degree=True)
    assert check_int(4, "k", "X", minimum=1, maximum=4) == 4 and check_int(1, "k", "X", 1, 4) == 1
    for bad in (0, 5):
        with pytest.raises(fn.ParameterError, match=rf"^The 'k' parameter of X must be an int in \[1, 4\]\. "
                                                    rf"Got {bad} instead\.$"):
            check_int(bad, "k", "X", minimum=1, maximum=4)


def henon_net():
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


def henon_data(n):
    a, b = rng(0).uniform(-1, 1, (2, n))
    return {"a": a, "b": b, "x": a**2 + b}


@pytest.mark.parametrize("kwargs, message", [
    ({"max_condition": 0.5}, "The 'max_condition' parameter of fit must be a number >= 1 (the largest "
                             "condition number of the design to trust). Got 0.5 instead."),
    ({"penalty": True}, "The 'penalty' parameter of fit must be None, a float >= 0 or 'gcv'. Got True instead."),
    ({"penalty": np.inf}, "The 'penalty' parameter of fit must be None, a float >= 0 or 'gcv'. Got inf instead."),
], ids=["max_condition 0.5", "penalty True", "penalty inf"])
def test_fit_refuses_parameters_just_outside_their_range(kwargs, message):
    with pytest.raises(fn.ParameterError) as err:
        fn.fit(henon_net(), henon_data(50), bases=Polynomial(2), constraints=["g(0)"], **kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize("constraints", [None, ["g(0)"]], ids=["Step 4's gauge", "the user's gauge"])
def test_as_many_samples_as_free_coefficients_fit_and_one_fewer_is_refused(constraints):
    """x = f(a) + g(b) with quadratics: 6 coefficients, one gauge, so 5 samples determine the fit
    (it is then the true function, which the bases hold) and 4 are refused by count -- whether
    the gauge is the user's or Step 4's."""
    fitted = fn.fit(henon_net(), henon_data(5), bases=Polynomial(2), constraints=constraints)
    a, b = rng(1).uniform(-1, 1, (2, 20))
    np.testing.assert_allclose(fitted.predict(a=a, b=b), a**2 + b, atol=1e-8)
    with pytest.raises(fn.DataError) as err:
        fn.fit(henon_net(), henon_data(4), bases=Polynomial(2), constraints=constraints)
    assert str(err.value) == ("4 equations (4 samples) cannot determine the 5 free coefficients of f, g "
                              "(6 coefficients, 1 constraint). Use fewer basis functions or more data.")


# --------------------------------------------------------------- tie rule of the roughness choice
@pytest.mark.parametrize("seed", [2, 4])
def test_two_energies_that_both_fit_a_plane_exactly_tie_and_the_first_is_kept(seed):
    """A plane lies in the null space of both thin-plate energies, so both fit it exactly and their
    GCV scores are equal up to rounding (here 1e-9 against data of mean square 1e6): the tie goes
    to the earlier candidate, order 2. A rule without the absolute tolerance picked order 3 on
    rounding alone."""
    from funcnets.learn.roughness import AUTO_ORDERS, tensor_penalties
    from funcnets.learn.tensor_gcv import choose_roughness
    from funcnets.learn.tensor_normal import tensor_normal_equations

    f = BSpline(8, domain=(0, 1))
    u, v = rng(seed).random((2, 400))
    normal = tensor_normal_equations(f.design_matrix(u), f.design_matrix(v), 1e3 * (0.3 + 2 * u - v))
    name, *_ = choose_roughness(normal, tensor_penalties(f, f, AUTO_ORDERS))
    assert name == "thin-plate"
