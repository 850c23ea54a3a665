"""Points in memory: the surface learner's solve against ``solve_block`` on one ArraySource chunk.

    python benchmarks/bench_one_chunk.py [--repeats 5]

Issue 25 asks whether the in-memory surface solve can be the streamed one
(:func:`funcnets.learn.solvers.streamed.solve_block`) on one chunk.  Three
problems, each solved both ways in turn in one process (medians of
``--repeats`` pairs):

1. bench_surface.py's row 1 (3e5 scattered heights, 44 x 44 control points):
   time and the largest coefficient difference;
2. a scattered 12 x 12 system whose condition number (about 2e6) is above
   the normal equations' limit (1e6): the held rows go to QR, one chunk has
   no rows to give it;
3. a 344 x 403 grid (bench row 5's shape) at 43 x 43: a grid is not a chunk
   of scattered points; flattened, it is a scattered solve.
"""

import argparse
import time
import warnings

import numpy as np

from funcnets._blas import blas_threads
from funcnets.errors import FuncNetError
from funcnets.learn.chunked import ArraySource
from funcnets.learn.solvers.streamed import ChunkJob, solve_block
from funcnets.surface.knots import uniform_knots
from funcnets.surface.learner import SurfaceLearner
from funcnets.surface.problem import prepare_data


def one_chunk(learner, data):
    """The control net by ``solve_block`` on the points as one chunk, and the solver's method."""
    job = ChunkJob(learner.form, None, learner.problem.numeric, learner.problem.energy, output="X", label="points")
    source = ArraySource({"X": data.values, "s": data.s, "t": data.t}, data.weights, chunk_rows=data.n_points)
    with blas_threads(learner.M * learner.N, banded=True):
        sol = solve_block(job, source, learner.problem.max_condition, None, learner.coverage)
    return learner.block.control_net(learner.form, sol.coefficients), sol.method


def held(learner, data):
    """The control net and method of the learner's in-memory solve (the rows kept)."""
    values = {"s": data.s, "t": data.t, "P": data.values}
    with blas_threads(learner.M * learner.N, banded=True):  # as SurfaceLearner.__call__
        sol = learner.learner.solve(learner.problem, values, data.weights, learner.block.design(learner.form, values),
                                    None)
    return learner.block.control_net(learner.form, sol.coefficients), sol.method


def compare(name, held_data, chunk_data, M, repeats):
    U = uniform_knots(M, 3)
    a_learner = SurfaceLearner(U, U, (3, 3), held_data.layout)
    b_learner = SurfaceLearner(U, U, (3, 3), chunk_data.layout)
    (a, method), (b, chunk_method) = held(a_learner, held_data), one_chunk(b_learner, chunk_data)
    times = [], []
    for _ in range(repeats):
        for k, run in enumerate((lambda: held(a_learner, held_data), lambda: one_chunk(b_learner, chunk_data))):
            start = time.perf_counter()
            run()
            times[k].append(time.perf_counter() - start)
    ta, tb = np.median(times[0]), np.median(times[1])
    print(f"{name}: held {ta:.4f} s ({method}), one chunk {tb:.4f} s ({chunk_method}), one chunk / held "
          f"{tb / ta:.2f}; max |coefficient difference| {np.abs(a - b).max():.2e}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    repeats = parser.parse_args().repeats
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(0)
    s, t = rng.random(300_000), rng.random(300_000)
    data = prepare_data(np.sin(4 * s) * np.cos(3 * t) + 0.01 * rng.standard_normal(300_000), params=(s, t))
    compare("1 scattered 3e5, 44x44", data, data, 44, repeats)

    s, t = rng.random(20_000), rng.random(20_000)
    s = np.where(np.arange(20_000) < 200, 8 / 9 + 0.004 * rng.random(20_000), s * 8 / 9)  # the last span barely seen
    data = prepare_data(np.sin(4 * s) * np.cos(3 * t), params=(s, t))
    U = uniform_knots(12, 3)
    learner = SurfaceLearner(U, U, (3, 3), "scattered")
    print("2 ill-conditioned scattered 12x12: held", held(learner, data)[1], end="; ")
    try:
        print("one chunk", one_chunk(learner, data)[1])
    except FuncNetError as err:
        print(f"one chunk refuses ({type(err).__name__}: {str(err).split(' Add ')[0]})")

    gs, gt = np.linspace(0, 1, 344), np.linspace(0, 1, 403)
    Z = np.sin(4 * gs)[:, None] * np.cos(3 * gt)[None, :]
    S, T = np.meshgrid(gs, gt, indexing="ij")
    compare("3 grid 344x403, 43x43 (one chunk: the grid flattened)", prepare_data(Z[..., None], params=(gs, gt)),
            prepare_data(Z.ravel(), params=(S.ravel(), T.ravel())), 43, repeats)


if __name__ == "__main__":
    main()
