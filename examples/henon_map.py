"""The Henon map as a time series: least squares against minimax.

x_n = 1 - 1.4 x_{n-1}^2 + 0.3 x_{n-2}.  A user-built network predicts the
next value from the two previous ones, x_n = f(x_{n-1}) + g(x_{n-2}), with
f quadratic and g linear (and g(0) = 0 to separate the two constants).

On the exact series both methods recover the coefficients (1, 0, -1.4) and
(0, 0.3) to rounding error.  With uniform measurement noise on the targets,
least squares minimizes the mean squared one-step error and minimax the
worst one; the table prints the coefficient errors and the one-step errors on
a clean held-out orbit (uniform noise is where minimax, the maximum
likelihood estimator for it, shines).

    python examples/henon_map.py
"""

import numpy as np

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn import fit


def henon_series(n, x0=0.1, x1=0.2):
    s = [x0, x1]
    for _ in range(n):
        s.append(1 - 1.4 * s[-1] ** 2 + 0.3 * s[-2])
    return np.array(s)


def lagged(series):
    return {"a": series[1:-1], "b": series[:-2], "x": series[2:]}


def henon_network():
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")                       # x_{n-1}, x_{n-2}
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


def main(n=500, noise=0.01, seed=2):
    net = henon_network()
    bases = {"f": Polynomial(2), "g": Polynomial(1)}
    exact = lagged(henon_series(n))
    rng = np.random.default_rng(seed)
    noisy = {k: v.copy() for k, v in exact.items()}
    noisy["x"] = noisy["x"] + rng.uniform(-noise, noise, n)
    test = lagged(henon_series(n, 0.3, -0.1))        # a clean held-out orbit

    print(f"{'data':<7}{'method':<9}{'f = 1 + 0 a - 1.4 a^2':>36}{'g = 0.3 b':>22}{'coef error':>12}"
          f"{'test rms':>11}{'test max':>11}")
    for label, data in (("exact", exact), ("noisy", noisy)):
        for method in ("lstsq", "minimax"):
            fitted = fit(net, data, bases=bases, constraints=["g(0)"], method=method)
            cf, cg = fitted.coefficients("f"), fitted.coefficients("g")
            coef_err = np.max(np.abs(np.r_[cf - [1, 0, -1.4], cg - [0, 0.3]]))
            err = fitted.errors(test)["x"]
            print(f"{label:<7}{method:<9}{np.array2string(cf, precision=6):>36}"
                  f"{np.array2string(cg, precision=6):>22}{coef_err:>12.2e}{err['rmse']:>11.2e}"
                  f"{err['max']:>11.2e}")


if __name__ == "__main__":
    main()
