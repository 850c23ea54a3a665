"""The gauge point of a source (funcnets.learn.sources.quantile): ``np.quantile`` over chunks.

The learner places a gauge point it is left at a quantile of a function's
training arguments with one function, :func:`gauge_point`, whether the data
are in memory (one chunk) or streamed; checked against ``np.quantile`` (the
oracle) on values that need the histogram narrowing (more than GATHER), on
ties that straddle the quantile and on chunks of unequal size, and through
fits: the in-memory, the chunked and the rank-limited gauge are that quantile.
"""

import operator

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn.sources.arrays import ArraySource
from funcnets.learn.sources.quantile import GATHER, gauge_point


def _values():
    rng = np.random.default_rng(11)
    n = GATHER + 4_321
    return {
        "uniform": rng.random(n),
        "few": rng.random(200),
        "two values": np.r_[np.zeros(n // 2), np.ones(n - n // 2)],  # the quantile between the ties
        "clustered": np.r_[rng.normal(0, 1e-9, n), rng.normal(5, 1.0, 1_000)],
        "integers": rng.integers(0, 7, n).astype(float),
    }


@pytest.mark.parametrize("name", list(_values()))
@pytest.mark.parametrize("chunk_rows", [None, 9_999], ids=["one chunk", "chunks"])
def test_gauge_point_is_np_quantile(name, chunk_rows):
    x = _values()[name]
    source = ArraySource({"x": x}, chunk_rows=chunk_rows or len(x))
    for q in (0.0, 1 / 3, 0.5, 2 / 3, 0.999, 1.0):
        got = gauge_point(source, operator.itemgetter("x"), q)
        assert got == pytest.approx(float(np.quantile(x, q)), rel=1e-13, abs=1e-13), q


def _associative_data(n):
    rng = np.random.default_rng(2)
    x, y, w = rng.uniform(0.1, 1.0, (3, n))
    return {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}


def test_the_gauge_point_a_fit_is_left_is_the_same_in_memory_and_streamed():
    """Associativity's gauge F(x_0, ...) leaves x_0 to the learner: the median of f's training
    arguments (here more of them than one pass gathers), in memory and from chunks."""
    data = _associative_data(GATHER + 10_000)
    direct = fn.fit(fn.models.associative(), data, bases=Polynomial(3))
    form = direct._form
    (func, names), = form.gauge_owners(["x_0"]).items()
    want = np.quantile(form.argument_values(data)[func], (names.index("x_0") + 1) / (len(names) + 1))
    assert direct.diagnostics["gauge"]["x_0"] == pytest.approx(want, rel=1e-13)
    streamed = fn.fit(fn.models.associative(), ArraySource(data, chunk_rows=20_000), bases=Polynomial(3))
    assert streamed.diagnostics["gauge"]["x_0"] == pytest.approx(want, rel=1e-13)
    np.testing.assert_allclose(streamed.coefficients("f"), direct.coefficients("f"), rtol=1e-8, atol=1e-10)


def test_a_rank_limited_gauge_is_the_quantile_of_its_input():
    """p_k(s_l) = delta_kl at the (l + 1) / (r + 1) quantiles of s."""
    rng = np.random.default_rng(4)
    s, t = rng.random((2, 400))
    net = fn.Network("sum of products")
    si, ti = net.inputs("s", "t")
    terms = [net.neuron(fn.PRODUCT, net.neuron(net.function(f"p_{k}"), si), net.neuron(net.function(f"q_{k}"), ti))
             for k in range(2)]
    net.output("z", net.neuron(fn.SUM, *terms))
    fitted = fn.fit(net, {"s": s, "t": t, "z": np.exp(s * t) + np.sin(s) * t}, bases=Polynomial(3))
    points = fitted.diagnostics["rank_limited"]["gauge_points"]
    assert points == pytest.approx(list(np.quantile(s, [1 / 3, 2 / 3])), rel=1e-13)
