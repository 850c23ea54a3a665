"""Generalized associativity with three inputs: F(G(x, y), z) = K(x, N(y, z)).

fn.simplify gives u = k^-1(p(x) + q(y) + r(z)) (Aczel, Belousov and Hosszu
1960); the learner fits k(u) - p(x) - q(y) - r(z) = 0 with four cubic
polynomials and the constraints k(u_0) = 0, k(u_1) = 1, p(x_0) = 0,
q(y_0) = 0 that remove the gauge freedom.

The data come from u = sqrt(1 + x^2 + 2 y + z^3): k(u) = u^2, p(x) = x^2,
q(y) = 2 y, r(z) = z^3 + 1 up to the gauge -- all cubic polynomials, so the
learned network reproduces u to rounding error on held-out data.

    python examples/generalized_associativity.py
"""

import numpy as np

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn import fit


def truth(x, y, z):
    return np.sqrt(1 + x**2 + 2 * y + z**3)


def main(n_train=300, n_test=1000, seed=1):
    rng = np.random.default_rng(seed)
    x, y, z = rng.uniform(0, 1, (3, n_train))
    fitted = fit(fn.models.generalized_associative(), {"x": x, "y": y, "z": z, "u": truth(x, y, z)},
                 bases=Polynomial(3))
    for name, expr in fitted.functions.items():
        print(f"{name}(x) = {expr}")
    print("constraints' gauge values:", fitted.diagnostics["gauge"])
    xt, yt, zt = rng.uniform(0.02, 0.98, (3, n_test))
    err = np.abs(fitted.predict(x=xt, y=yt, z=zt) - truth(xt, yt, zt))
    print(f"training max error   {fitted.training_errors['u']['max']:.2e}")
    print(f"held-out max error   {err.max():.2e}  (rms {np.sqrt(np.mean(err**2)):.2e})")
    return err.max()


if __name__ == "__main__":
    main()
