"""A separable model z = sum_ij c_ij phi_i(x) psi_j(y) with model selection.

fn.models.separable(m, n) has given families phi_0..phi_m and psi_0..psi_n
(here monomials) and unknown constants c_i_j.  fn.select fits every (m, n)
of a grid and tabulates training and test errors (like Tables 2-10 of
Iglesias et al. 2004), 4-fold cross-validation and MDL; the data come from
z = (1 + x^2)(2 - y + y^3) plus small noise, so (m, n) = (2, 3) should win.

    python examples/separable_selection.py [--plot selection.png]
"""

import sys

import numpy as np

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn import select


def sample(n, rng, noise):
    x, y = rng.random((2, n))
    z = (1 + x**2) * (2 - y + y**3) + noise * rng.standard_normal(n)
    return {"x": x, "y": y, "z": z}


def main(plot=None, seed=3, noise=1e-4):
    rng = np.random.default_rng(seed)
    train, test = sample(150, rng, noise), sample(500, rng, 0.0)
    sel = select(lambda m, n: fn.models.separable(m, n), train, {"m": [1, 2, 3], "n": [2, 3, 4]},
                 bases=lambda m, n: {"phi": Polynomial(m), "psi": Polynomial(n)},
                 test=test, cv=4, progress=False)
    print(sel.to_text(["m", "n", "train_rmse", "test_rmse", "test_max", "cv_rmse", "mdl"]))
    best = sel.best_fitted
    print(f"best (m, n) = ({sel.best['m']}, {sel.best['n']}) by {sel.criterion}")
    print("c_ij =\n", np.round(best.coefficients("c"), 4))
    print(f"held-out error of the best model: {best.errors(test)['z']}")
    if plot:
        sel.plot().savefig(plot)
        print(f"heat map written to {plot}")
    return sel


if __name__ == "__main__":
    main(sys.argv[2] if len(sys.argv) > 2 and sys.argv[1] == "--plot" else None)
