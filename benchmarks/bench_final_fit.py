"""The learner's final fit of a tolerance fit, at sizes it has not built before, step by step.

Run: ``python benchmarks/bench_final_fit.py dem|franke [reps]``.  Each rep runs ``fit_data`` (no
foot-point rounds) at a size not fitted before in the process (the DEM grid at 236..252 x 252/253,
Franke's function at 1e4 scattered points around 9 x 10), after one warm-up fit, and the line gives
the medians (ms) of building Fig. 1 (``models.tensor_product_surface``), simplifying it,
``check_problem``, ``learner_for``, the learner's call (design, solve, errors) and the whole fit.
"""

import gc
import os
import sys
import time

import numpy as np
from matplotlib import cbook

from funcnets import models
from funcnets.surface import learner
from funcnets.surface.knots import uniform_knots
from funcnets.surface.problem import prepare_data

STEPS = ("fig1_build", "simplify", "check_problem", "learner_for", "learner_call", "fit_data")
spent = {}


def timed(name, f):
    def call(*a, **k):
        t = time.perf_counter()
        out = f(*a, **k)
        spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
        return out
    return call


def main(which, reps):
    if which == "dem":
        z = np.asarray(cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"], dtype=float)
        data = prepare_data(z[..., None], params=(np.linspace(0, 1, z.shape[0]), np.linspace(0, 1, z.shape[1])))
        sizes = [(236 + 2 * r, 252 + r % 2) for r in range(reps)]
    else:
        rng = np.random.default_rng(0)
        x, y = rng.random(10000), rng.random(10000)
        f = 0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4) + 0.5 * np.exp(
            -((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
        data = prepare_data(np.c_[x, y, f], params=(x, y))
        sizes = [(9 + (r + 1) // 2, 10 + r // 2) for r in range(reps)]
    models.tensor_product_surface = timed("fig1_build", models.tensor_product_surface)
    learner.simplify = timed("simplify", learner.simplify)
    learner.check_problem = timed("check_problem", learner.check_problem)
    learner.learner_for = timed("learner_for", learner.learner_for)
    learner.SurfaceLearner.__call__ = timed("learner_call", learner.SurfaceLearner.__call__)
    learner.fit_data(data, (7, 7), (3, 3), (uniform_knots(7, 3), uniform_knots(7, 3)), iterations=0)
    rows = []
    for M, N in sizes:
        gc.collect()
        spent.clear()
        timed("fit_data", learner.fit_data)(data, (M, N), (3, 3), (uniform_knots(M, 3), uniform_knots(N, 3)),
                                            iterations=0)
        rows.append(dict(spent))
    medians = {k: round(1e3 * float(np.median([r.get(k, 0.0) for r in rows])), 2) for k in STEPS}
    print(f"{which} {sizes[0]}..{sizes[-1]}, {reps} cold sizes, load {os.getloadavg()[0]:.2f}: medians ms {medians}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 9)
