"""Fitting a network of your own, built with the API (not from fn.models).

    z = f(x) + g(x y) + c y

has two unknown functions (f of x, g of the product neuron x*y) and one
unknown constant (the weight c of the link from y).  f and g both absorb
constants, so one uniqueness constraint g(0) = 0 fixes the gauge.  The data
come from z = exp(-x) + sin(2 x y) + 0.5 y with noise; the functions are
learned as cubic B-splines with the smoothing weight chosen by GCV.

    python examples/user_network.py
"""

import numpy as np

import funcnets as fn
from funcnets.bases import BSpline
from funcnets.learn import FittedNetwork, fit


def build():
    net = fn.Network("my model")
    x, y = net.inputs("x", "y")
    f, g = net.function("f"), net.function("g")
    xy = net.neuron(fn.PRODUCT, x, y, name="xy")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, xy), y, weights=[1, 1, "c"]))
    return net


def truth(x, y):
    return np.exp(-x) + np.sin(2 * x * y) + 0.5 * y


def main(n=2000, noise=0.02, seed=4):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    x[:2], y[:2] = (0.0, 1.0), (1.0, 1.0)          # cover the corners of [0, 1]^2 for the splines
    data = {"x": x, "y": y, "z": truth(x, y) + noise * rng.standard_normal(n)}
    net = build()
    print(net.expressions())
    fitted = fit(net, data, bases={"f": BSpline(10), "g": BSpline(12)}, constraints=["g(0)"],
                 penalty="gcv")
    print(f"c = {fitted.coefficients('c'):.4f} (true 0.5); smoothing weight {fitted.diagnostics['penalty']:.3g}, "
          f"effective degrees of freedom {fitted.diagnostics['edf']:.1f}")
    xt, yt = rng.random((2, 2000))
    err = np.abs(fitted.predict(x=xt, y=yt) - truth(xt, yt))
    print(f"training rms error {fitted.training_errors['z']['rmse']:.4f} (noise level {noise})")
    print(f"held-out error against the noise-free truth: rms {np.sqrt(np.mean(err**2)):.4f}, "
          f"max {err.max():.4f}")
    again = FittedNetwork.from_json(fitted.to_json())
    print("JSON round trip identical:", bool(np.array_equal(again.predict(x=xt, y=yt), fitted.predict(x=xt, y=yt))))
    return err


if __name__ == "__main__":
    main()
