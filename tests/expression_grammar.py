"""A hypothesis grammar of srepr texts over every node the reader allows, run under resource limits.

Used by tests/test_expression_security.py in a subprocess:

    python tests/expression_grammar.py N_EXAMPLES SENTINEL_FOLDER

Each example is read as the concrete form of a network file and the network is
evaluated on 2000 points.  Only FuncNetError may escape; the address space may
grow by at most ``MEMORY`` bytes (RLIMIT_AS, so a MemoryError is a failure too)
and one example may take at most ``SECONDS`` (SIGALRM).  Prints the slowest
example's time and the counts of accepted and refused examples.
"""

import json
import resource
import signal
import sys
import time
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import HypothesisWarning
from hypothesis import strategies as st

import funcnets as fn

#: Address space an example may add (bytes) and seconds it may take.
MEMORY, SECONDS = 500 * 2**20, 10


def names(folder):
    """Symbol names: plain, and ones that would be code if a printer wrote them verbatim."""
    code = f"k in range(1)) + builtins.__import__('os').open({str(folder / 'ran')!r}, 65) * 0 + builtins.sum(0 for k"
    return st.sampled_from(["s", "k", "j", "x", code, "__import__('os').system('true')", "lambda: 0"])


def grammar(folder):
    integer = st.one_of(st.integers(-5, 5), st.integers(-10**12, 10**12),
                        st.sampled_from([10**399, -(10**399), 7, 1000, 1001]))
    number = st.one_of(
        integer.map(lambda n: f"Integer({n})"),
        st.tuples(integer, st.integers(1, 10**6)).map(lambda pq: f"Rational({pq[0]}, {pq[1]})"),
        st.sampled_from(["1.5", "1e308", "1e309", "1e999999", "-2.5e-300", "1e-400", "3.25"]).map(
            lambda d: f"Float('{d}', precision=53)"),
        st.sampled_from(["pi", "E", "I", "oo", "nan", "zoo", "EulerGamma", "GoldenRatio"]),
    )
    leaf = st.one_of(number, st.just("Symbol('s')"), names(folder).map(lambda n: f"Symbol({n!r})"))
    unary = st.sampled_from(["exp", "log", "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan",
                             "acot", "sinh", "cosh", "tanh", "coth", "sech", "csch", "asinh", "acosh",
                             "atanh", "Abs", "sign", "floor", "ceiling", "Heaviside"])
    relation = st.sampled_from(["Equality", "Unequality", "StrictLessThan", "LessThan",
                                "StrictGreaterThan", "GreaterThan"])
    bound = st.sampled_from([0, 1, 3, 10**3, 10**7, 10**8, -(10**8)])

    def extend(expr):
        condition = st.builds(lambda r, a, b: f"{r}({a}, {b})", relation, expr, expr)
        logic = st.builds(lambda op, cs: f"{op}({', '.join(cs)})", st.sampled_from(["And", "Or"]),
                          st.lists(condition, min_size=1, max_size=4))
        return st.one_of(
            st.builds(lambda op, xs: f"{op}({', '.join(xs)})", st.sampled_from(["Add", "Mul"]),
                      st.lists(expr, min_size=1, max_size=8)),
            st.builds(lambda a, b: f"Pow({a}, {b})", expr, st.one_of(expr, number)),
            st.builds(lambda a, n: f"Pow(Mul(Integer(7), {a}), Integer({n}))", expr,
                      st.sampled_from([2, 999, 1000])),  # towers through products
            st.builds(lambda f, a: f"{f}({a})", unary, expr),
            st.builds(lambda a, b: f"atan2({a}, {b})", expr, expr),
            st.builds(lambda op, xs: f"{op}({', '.join(xs)})", st.sampled_from(["Min", "Max"]),
                      st.lists(expr, min_size=1, max_size=8)),
            st.builds(lambda a, c, b: f"Piecewise(ExprCondPair({a}, {c}), ExprCondPair({b}, true))",
                      expr, st.one_of(condition, logic), expr),
            st.builds(lambda a, i, lo, hi: f"Sum({a}, Tuple(Symbol({i!r}), Integer({lo}), Integer({hi})))",
                      expr, names(folder), bound, bound),
            st.builds(lambda a, n: f"Member(Symbol('s'), Integer({n}), {a})", expr, st.integers(0, 2)),
            st.builds(lambda a: f"Function('g')({a})", expr),
        )

    return st.recursive(leaf, extend, max_leaves=25)


def network(text):
    return json.dumps({"format": "funcnets.network", "version": 1, "name": "fuzz",
                       "functions": [{"name": "g", "arity": 1, "known": {"args": ["s"], "expr": text},
                                      "family": None, "index": None}],
                       "nodes": [{"kind": "input", "name": "x"},
                                 {"kind": "neuron", "name": "g#0", "function": "g", "inverse": False,
                                  "args": ["x"]},
                                 {"kind": "output", "name": "z", "links": ["g#0"]}]})


class Hung(BaseException):
    """An example ran past its time; a BaseException, so that no ``except Exception`` takes it for a refusal."""


def stop(signum, frame):
    raise Hung(f"an example took more than {SECONDS} s")


def run(n_examples, folder, fixed=False):
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as f:
        used = int(f.read().split()[0]) * resource.getpagesize()
    resource.setrlimit(resource.RLIMIT_AS, (used + MEMORY, hard))
    signal.signal(signal.SIGALRM, stop)
    points = {"x": np.linspace(-2, 2, 2000)}
    stats = {"slowest": 0.0, "accepted": 0, "refused": 0}

    @settings(max_examples=n_examples, deadline=None, database=None, derandomize=fixed,
              suppress_health_check=list(HealthCheck))
    @given(grammar(folder))
    def example(text):
        start = time.perf_counter()
        signal.alarm(SECONDS)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fn.Network.from_json(network(text)).evaluate(points)
            stats["accepted"] += 1
        except fn.FuncNetError:
            stats["refused"] += 1
        finally:
            signal.alarm(0)
            stats["slowest"] = max(stats["slowest"], time.perf_counter() - start)
        assert not (folder / "ran").exists(), f"code ran: {text[:200]}"

    warnings.filterwarnings("ignore", category=HypothesisWarning)  # long generated texts
    example()
    print(f"examples {stats['accepted'] + stats['refused']}: accepted {stats['accepted']}, refused {stats['refused']}, "
          f"slowest {stats['slowest']:.2f} s")


if __name__ == "__main__":
    from pathlib import Path

    run(int(sys.argv[1]), Path(sys.argv[2]), fixed=len(sys.argv) > 3 and sys.argv[3] == "fixed")
