"""Learner overhead: ``fn.fit`` against a hand-written numpy least-squares solve, one process.

    python benchmarks/bench_learner.py [--n 1000000] [--repeats 3] [--quick]

The model is the additive network ``z = f_1(x_1) + f_2(x_2)`` with
``f_1`` a cubic B-spline with 47 functions and ``f_2`` a cubic polynomial
without constant (3 functions): 50 coefficients, no gauge freedom, so both
contenders solve exactly the same unconstrained least-squares problem.

Contenders (same data, same design matrix):

* ``fn.fit``: the whole learner path (network -> linear form -> chunked
  design assembly -> normal equations with Cholesky and the conditioning
  guard -> FittedNetwork, including its training errors);
* ``numpy lstsq``: the design matrix built by hand with
  ``scipy.interpolate.BSpline.design_matrix`` and ``np.column_stack``, solved
  with ``np.linalg.lstsq`` (SVD-based LAPACK gelsd) -- reported with and
  without the time to build the matrix.

Printed: median seconds over the repeats, the ratio ``fn.fit / numpy``
(<= 1.5 is the target; < 1 means the learner is faster) and the largest
coefficient difference between the two solutions.
"""

import argparse
import time

import numpy as np
from scipy.interpolate import BSpline as ScipyBSpline

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.learn import fit


def median_time(func, repeats):
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = func()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), result


def make_data(n, seed=0):
    rng = np.random.default_rng(seed)
    x1 = np.concatenate([[0.0, 1.0], rng.random(n - 2)])
    x2 = rng.random(n)
    z = np.sin(6 * x1) + x2 - 0.5 * x2**3 + 0.01 * rng.standard_normal(n)
    return {"x_1": x1, "x_2": x2, "z": z}


def by_hand(data, knots):
    A = np.column_stack([
        ScipyBSpline.design_matrix(data["x_1"], knots, 3).toarray(),
        data["x_2"], data["x_2"] ** 2, data["x_2"] ** 3,
    ])
    return A


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="n = 100000, 1 repeat")
    args = parser.parse_args(argv)
    n, repeats = (100_000, 1) if args.quick else (args.n, args.repeats)

    data = make_data(n)
    net = fn.models.additive(2)
    bases = {"f_1": BSpline(47, degree=3), "f_2": Polynomial(3, constant=False)}
    t_fit, fitted = median_time(lambda: fit(net, data, bases=bases), repeats)

    knots = fitted.bases["f_1"].knots
    t_build, A = median_time(lambda: by_hand(data, knots), repeats)
    t_solve, solved = median_time(lambda: np.linalg.lstsq(A, data["z"], rcond=None)[0], repeats)

    ours = np.concatenate([fitted.coefficients("f_1"), fitted.coefficients("f_2")])
    diff = float(np.max(np.abs(ours - solved)))
    print(f"n = {n}, coefficients = {A.shape[1]}, repeats = {repeats} "
          f"(solver: {fitted.diagnostics['solver']}, condition {fitted.diagnostics['condition']:.3g})")
    print(f"{'contender':<34}{'seconds':>10}")
    print(f"{'fn.fit (whole learner path)':<34}{t_fit:>10.3f}")
    print(f"{'numpy: build design matrix':<34}{t_build:>10.3f}")
    print(f"{'numpy: np.linalg.lstsq':<34}{t_solve:>10.3f}")
    print(f"ratio fn.fit / numpy lstsq (solve only)     = {t_fit / t_solve:.3f}")
    print(f"ratio fn.fit / numpy lstsq (build + solve)  = {t_fit / (t_build + t_solve):.3f}")
    print(f"max |coefficient difference|                = {diff:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
