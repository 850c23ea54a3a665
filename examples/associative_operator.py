"""Learning an associative operator from samples (Castillo's associative model).

The network states F(F(x, y), w) = F(x, F(y, w)); fn.simplify replaces F by
its general solution F(x, y) = f^-1(f(x) + f(y)) (Aczel 1966), so the output
is u = f^-1(f(x) + f(y) + f(w)).  The learner applies f to both sides,
fits f(x) + f(y) + f(w) - f(u) = 0 with a cubic polynomial basis under the
Step-4 constraint f(x_0) = 1, and predicts by inverting the learned f.

The data come from F(x, y) = sqrt(x^2 + y^2) (generator f(x) = x^2), which
the cubic basis represents exactly: the held-out error is at rounding level.

    python examples/associative_operator.py
"""

import numpy as np

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn import fit


def main(n_train=200, n_test=1000, seed=0):
    rng = np.random.default_rng(seed)
    x, y, w = rng.uniform(0.1, 1.0, (3, n_train))
    data = {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}
    fitted = fit(fn.models.associative(), data, bases=Polynomial(3))

    print("learned generator f(x) =", fitted.functions["f"])
    a = fitted.coefficients("f")
    print(f"f / f[x^2] = {np.round(a / a[2], 14)}   (x^2 up to the gauge)")
    print("diagnostics:", {k: fitted.diagnostics[k] for k in ("solver", "rank", "condition", "gauge")})

    xt, yt, wt = rng.uniform(0.1, 1.0, (3, n_test))
    u_err = np.abs(fitted.predict(x=xt, y=yt, w=wt) - np.sqrt(xt**2 + yt**2 + wt**2))
    F = fitted.function("F")                      # F(x, y) = f^-1(f(x) + f(y))
    F_err = np.abs(F(xt, yt) - np.hypot(xt, yt))
    print(f"training max error          {fitted.training_errors['u']['max']:.2e}")
    print(f"held-out max error of u     {u_err.max():.2e}  (rms {np.sqrt(np.mean(u_err**2)):.2e})")
    print(f"held-out max error of F     {F_err.max():.2e}")
    return u_err.max()


if __name__ == "__main__":
    main()
