"""Write the files of tests/data/release-<version>/ with the installed funcnets.

Run once per release, with that release installed, to keep a sample of every
saved type as that release writes it (tests/test_file_compat.py reads them
back with the current code and compares the recorded values)::

    python tests/data/make_release_files.py tests/data/release-0.1.0

Each file sits next to ``expected.json``: the inputs it is evaluated at and
the values the writing release computed there.
"""

import json
import sys
from pathlib import Path

import numpy as np
import sympy

import funcnets as fn
from funcnets.bases import BSpline, Custom, Polynomial
from funcnets.learn import fit

X = np.linspace(0.1, 0.9, 7)
Y = np.linspace(0.2, 0.8, 7)


def concrete_network():
    """Concrete forms with the functions and numbers a user may write."""
    a, b = sympy.symbols("a b")
    net = fn.Network("concrete forms")
    x, y = net.inputs("x", "y")
    g = net.function("g", 2, known=sympy.Lambda((a, b), sympy.exp(-a) * sympy.sin(b) + sympy.Rational(1, 3)))
    h = net.function("h", 1, known=sympy.Lambda(a, sympy.log(1 + a**2) + sympy.Float(0.25) * sympy.sqrt(a)))
    k = net.function("k", 1, known=sympy.Lambda(a, sympy.pi * sympy.cos(a) + sympy.Abs(a - sympy.E)))
    net.output("z", net.neuron(fn.SUM, net.neuron(g, x, y), net.neuron(h, x), net.neuron(k, y),
                               weights=[1, sympy.Rational(-2, 5), "c"]))
    return net


def henon():
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


def main(folder):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    expected = {"x": X.tolist(), "y": Y.tolist()}

    net = concrete_network()
    (folder / "network_concrete.json").write_text(net.to_json())
    expected["network_concrete"] = np.asarray(
        net.evaluate({"x": X, "y": Y}, constants={"c": 0.5}).outputs["z"]).tolist()
    for name, model in {"tensor_3x3": fn.models.tensor_product_surface(3, 3),
                        "associative": fn.models.associative()}.items():
        (folder / f"network_{name}.json").write_text(model.to_json())
    (folder / "simplified_tensor_3x3.json").write_text(
        fn.simplify(fn.models.tensor_product_surface(3, 3)).network.to_json())

    rng = np.random.default_rng(0)
    a, b = rng.random((2, 60))
    data = {"a": a, "b": b, "x": 1 - 1.4 * a**2 + 0.3 * b}
    for name, bases in {"polynomial": Polynomial(2), "bspline": BSpline(6, domain=(0, 1)),
                        "custom": Custom(["1", "x", "x**2", "exp(x)"])}.items():
        fitted = fit(henon(), data, bases=bases, constraints=["g(0)"])
        (folder / f"fitted_henon_{name}.json").write_text(fitted.to_json())
        expected[f"fitted_henon_{name}"] = fitted.predict(a=X, b=Y).tolist()

    x, y, w = rng.uniform(0.1, 1.0, (3, 100))
    assoc = fit(fn.models.associative(), {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)},
                bases=Polynomial(3), constraints={"x_0": 0.5})
    (folder / "fitted_associative.json").write_text(assoc.to_json())
    expected["fitted_associative"] = np.asarray(assoc.predict(x=X, y=Y, w=X * Y)).tolist()

    s, t = np.meshgrid(np.linspace(0, 1, 12), np.linspace(0, 1, 12))
    points = np.column_stack([s.ravel(), t.ravel(), np.sin(s + t).ravel()])
    surface = fn.surface.fit_surface(points, size=(5, 5))
    (folder / "surface.json").write_text(surface.to_json())
    expected["surface"] = np.asarray(surface(X, Y)).tolist()
    (folder / "expected.json").write_text(json.dumps(expected, indent=1))


if __name__ == "__main__":
    main(sys.argv[1])
