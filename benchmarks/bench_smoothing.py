"""Smoothing for real data: the targets of the "surfaces for real data" issue, side by side.

    python benchmarks/bench_smoothing.py [--quick] [--repeat N] [--seeds S ...] [--study | --surfaces]

Rows:

1. 5000 noisy scattered heights (noise 0.05) of a smooth surface with a hole (a disk of
   radius 0.2 without data), cubic, 30 x 30 control points, ``fit_surface(...,
   params="xy", smoothing="gcv")`` with the default ``roughness="auto"`` (GCV chooses
   the energy) and with each energy forced (``"thin-plate"``, order 2;
   ``"thin-plate-3"``), against pygam's ``LinearGAM(te(0, 1, n_splines=[20,
   20])).gridsearch(X, z)`` on the same data, in the same process: the RMS error
   against the true surface over a 101 x 101 grid of the square (hole included), and the
   time.  Every seed is a new draw of the points and the noise; the default is the
   eight seeds 0..7.  Targets: the default's RMS <= pygam's, judged over the draws (the
   geometric mean of the ratio <= 1; the count of seeds where it holds is printed with
   it), and funcnets >= 10x faster on every seed.  Times are medians over ``--repeat``
   fits, after one untimed fit that builds the 30 x 30 network (once per process).
2. 9 points on a plane, 4 x 4 control points, ``smoothing="gcv"``: the largest deviation
   from the plane over a grid.  Target: <= 1e-8.

``--study`` prints, per seed and penalty order, the RMS at the weight chosen by GCV, by
REML (``tensor_gcv.choose_weight(criterion="reml")``) and at the best fixed weight
against the truth (a scan), with the edf of each: what bounds each choice.
``--surfaces`` fits other surfaces (:data:`SURFACES`) with the default and both orders, on
the hole cloud and on a disk cloud whose corners hold no data (mean RMS over the seeds,
and how often the default chose order 3).

BLAS is limited to one thread (``OPENBLAS_NUM_THREADS`` etc. = 1 unless set).  pygam is a
benchmark-only peer (``pip install pygam``); without it row 1 prints funcnets alone.
"""

import argparse
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np

from funcnets.surface import fit_surface


def truth(x, y):
    return np.sin(3 * x) * np.cos(2 * y) + 0.5 * x * y


def holey_cloud(seed, n=5000, noise=0.05):
    rng = np.random.default_rng(seed)
    x, y = rng.random(n), rng.random(n)
    keep = (x - 0.6) ** 2 + (y - 0.4) ** 2 > 0.2**2
    x, y = x[keep], y[keep]
    # the corners pin the x-y frame to the unit square, so both fits see the same domain
    x, y = np.r_[x, 0, 1, 0, 1], np.r_[y, 0, 0, 1, 1]
    return x, y, truth(x, y) + noise * rng.standard_normal(len(x))


def median_time(run, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


GRID = np.linspace(0, 1, 101)


def rms_vs_truth(evaluate):
    """RMS of ``evaluate(X, Y) - truth`` over the 101 x 101 grid of the unit square."""
    GX, GY = (a.ravel() for a in np.meshgrid(GRID, GRID, indexing="ij"))
    return float(np.sqrt(np.mean((evaluate(GX, GY) - truth(GX, GY)) ** 2)))


#: The fits of row 1: the default first (the target's), then each energy forced.
ENERGIES = ("auto", "thin-plate", "thin-plate-3")


def row_hole(seed, repeats):
    """Row 1 for one seed; returns ``{name: (seconds, rms)}``."""
    x, y, z = holey_cloud(seed)
    out = {}
    print(f"1 hole, seed {seed}, 30 x 30, gcv ({len(z)} points):")
    for roughness in ENERGIES:
        t, surf = median_time(lambda: fit_surface(np.c_[x, y, z], params="xy", size=30, smoothing="gcv",
                                                  roughness=roughness), repeats)
        meta = surf.metadata
        out[roughness] = (t, rms_vs_truth(lambda X, Y: surf.at_xy(X, Y)[:, 2]))
        used = f", used {meta['roughness']}" if roughness == "auto" else ""
        print(f"  funcnets fit_surface(roughness={roughness!r}{used}): {t:.3f} s, RMS vs truth "
              f"{out[roughness][1]:.5f} (weight {meta['smoothing']:.3g}, edf {meta['edf']:.1f})")
    try:
        from pygam import LinearGAM, te
    except ImportError:
        print("  pygam not installed: pip install pygam to compare")
        return out
    t, gam = median_time(lambda: LinearGAM(te(0, 1, n_splines=[20, 20])).gridsearch(
        np.c_[x, y], z, progress=False), max(1, repeats // 2))
    out["pygam"] = (t, rms_vs_truth(lambda X, Y: gam.predict(np.c_[X, Y])))
    print(f"  pygam LinearGAM(te(0, 1, n_splines=[20, 20])).gridsearch: {t:.3f} s, RMS "
          f"{out['pygam'][1]:.5f} (lam {float(np.ravel(gam.lam)[0]):.3g}, edf "
          f"{gam.statistics_['edof']:.1f})")
    for name in ENERGIES:
        ratio, speed = out[name][1] / out["pygam"][1], out["pygam"][0] / out[name][0]
        print(f"  {name}: RMS funcnets / pygam = {ratio:.3f}, speed-up {speed:.1f}x")
    return out


def summary(rows, seeds):
    """Per energy over the seeds: RMS ratios to pygam, worst speed-up; the target's verdict."""
    verdict = None
    for name in ENERGIES:
        ratios = np.array([r[name][1] / r["pygam"][1] for r in rows])
        speed = min(r["pygam"][0] / r[name][0] for r in rows)
        mean = float(np.exp(np.mean(np.log(ratios))))
        lost = ", ".join(f"seed {seed}: {ratio:.3f}" for seed, ratio in zip(seeds, ratios) if ratio > 1)
        print(f"over {len(rows)} seeds, {name}: RMS / pygam {ratios.min():.3f} .. {ratios.max():.3f} "
              f"(geometric mean {mean:.3f}), RMS <= pygam on {int(np.sum(ratios <= 1))} of {len(rows)}"
              f"{f' (not on {lost})' if lost else ''}, slowest speed-up {speed:.1f}x")
        if verdict is None:  # the default's
            verdict = mean <= 1 and speed >= 10
    print(f"1 target, fit_surface(smoothing='gcv') with its defaults: RMS <= pygam's over the draws "
          f"(geometric mean of the ratio <= 1) and >= 10x faster on every seed: "
          f"{'PASS' if verdict else 'FAIL'}")
    return verdict


def study(seed):
    """RMS vs truth at the GCV, REML and best fixed weights, for the orders 2 and 3."""
    import scipy.linalg as sla

    from funcnets.bases import BSpline
    from funcnets.learn.roughness import thin_plate_penalty
    from funcnets.learn.tensor_gcv import choose_weight
    from funcnets.learn.tensor_normal import solve_tensor_normal, tensor_normal_equations

    x, y, z = holey_cloud(seed)
    basis = BSpline(30, domain=(0, 1))
    Bs, Bt = basis.design_matrix(x), basis.design_matrix(y)  # the corners make the frame the unit square
    normal = tensor_normal_equations(Bs, Bt, z)
    G, E = normal.G.toarray(), basis.design_matrix(GRID).toarray()
    F = truth(GRID[:, None], GRID[None, :])
    for order in (2, 3):
        P = thin_plate_penalty(basis, basis, order=order)

        def rms(weight):  # (RMS vs truth, edf) at a fixed weight
            sol = solve_tensor_normal(normal, penalty=(P, weight))
            C = np.asarray(sol.coefficients).reshape(30, 30)
            edf = np.trace(sla.solve(G + weight * P.toarray(), G, assume_a="pos"))
            return float(np.sqrt(np.mean((E @ C @ E.T - F) ** 2))), float(edf)

        line = f"study seed {seed}, order {order}:"
        for criterion in ("gcv", "reml"):
            error, edf = rms(choose_weight(normal, P, criterion=criterion)[0])
            line += f" {criterion} RMS {error:.5f} (edf {edf:.1f}),"
        scan = [rms(w) for w in choose_weight(normal, P)[0] * np.logspace(-2, 2, 41)]
        error, edf = min(scan)
        print(f"{line} best fixed weight RMS {error:.5f} (edf {edf:.1f})")
    print(f"study seed {seed}, other penalties (GCV): " + ", ".join(
        f"{name} RMS {error:.5f}" for name, error in other_penalties(x, y, z)))


def other_penalties(x, y, z, size=30):
    """``(name, RMS vs truth)`` of penalties that are not thin-plate energies, weight by GCV.

    The bending energy without its mixed term; pygam's P-spline penalty (second
    differences of the coefficients along each axis, identity across) on our clamped
    basis and on pygam's basis, the uniform B-splines whose knots continue past [0, 1]
    (the same spline space on [0, 1], other coefficients).
    """
    import scipy.sparse as sp
    from scipy.interpolate import BSpline as SciBSpline

    from funcnets.bases import BSpline
    from funcnets.learn.tensor_normal import solve_scattered

    D = np.diff(np.eye(size), 2, axis=0)
    I, S = np.eye(size), D.T @ D
    pspline = np.kron(S, I) + np.kron(I, S)
    clamped = BSpline(size, domain=(0, 1))
    h = 1.0 / (size - 3)
    unclamped = np.arange(-3, size + 1) * h  # uniform cubic knots, base interval [0, 1]
    G = [clamped.gram(k) for k in range(3)]
    bases = {"clamped": lambda u: clamped.design_matrix(u),
             "unclamped": lambda u: SciBSpline.design_matrix(np.clip(u, 0, 1), unclamped, 3)}
    for name, design, P in (("no mixed term", bases["clamped"], np.kron(G[2], G[0]) + np.kron(G[0], G[2])),
                            ("P-spline, clamped basis", bases["clamped"], pspline),
                            ("P-spline, pygam's unclamped basis", bases["unclamped"], pspline)):
        sol = solve_scattered(design(x), design(y), z, penalty=(sp.csr_array(P), "gcv"))
        E = design(GRID).toarray()
        C = np.asarray(sol.coefficients).reshape(size, size)
        yield name, float(np.sqrt(np.mean((E @ C @ E.T - truth(GRID[:, None], GRID[None, :])) ** 2)))


def franke(x, y):
    x, y = 9 * x, 9 * y
    return (0.75 * np.exp(-((x - 2) ** 2 + (y - 2) ** 2) / 4) + 0.75 * np.exp(-(x + 1) ** 2 / 49 - (y + 1) / 10)
            + 0.5 * np.exp(-((x - 7) ** 2 + (y - 3) ** 2) / 4) - 0.2 * np.exp(-(x - 4) ** 2 - (y - 7) ** 2))


#: Other test surfaces for --surfaces: smooth, rotated, bumpy, steep, kinked, wavy.
SURFACES = {
    "target": truth,
    "rotated": lambda x, y: np.sin(3 * (x + y) / np.sqrt(2)) * np.cos(2 * (x - y) / np.sqrt(2)) + 0.5 * x * y,
    "franke": franke,
    "bump": lambda x, y: np.exp(-((x - 0.3) ** 2 + (y - 0.7) ** 2) / 0.02),
    "ridge": lambda x, y: np.tanh(10 * (x + y - 1)),
    "kink": lambda x, y: np.abs(x - 0.5) + 0.3 * y,
    "wave": lambda x, y: np.sin(8 * x) * np.sin(6 * y),
}


def surfaces(seeds):
    """Each energy (GCV) on other surfaces: the hole cloud, and a disk cloud (empty corners)."""
    for name, fun in SURFACES.items():
        for layout in ("hole", "disk"):
            line = f"surface {name:8s} {layout}:"
            for roughness in ENERGIES:
                errors, chosen = [], []
                for seed in seeds:
                    x, y, _ = holey_cloud(seed)
                    rng = np.random.default_rng(1000 + seed)
                    if layout == "disk":  # data only within 0.45 of the centre: the corners extrapolate
                        x, y = rng.random((2, 6000))
                        inside = (x - 0.5) ** 2 + (y - 0.5) ** 2 <= 0.45**2
                        x, y = np.r_[x[inside], 0, 1], np.r_[y[inside], 0, 1]  # the frame: the unit square
                    z = fun(x, y) + 0.05 * rng.standard_normal(len(x))
                    surf = fit_surface(np.c_[x, y, z], params="xy", size=30, smoothing="gcv",
                                       roughness=roughness)
                    chosen.append(surf.metadata["roughness"] == "thin-plate-3")
                    GX, GY = (a.ravel() for a in np.meshgrid(GRID, GRID, indexing="ij"))
                    errors.append(float(np.sqrt(np.mean((surf.at_xy(GX, GY)[:, 2] - fun(GX, GY)) ** 2))))
                picks = f" (order 3 on {sum(chosen)} of {len(chosen)})" if roughness == "auto" else ""
                line += f"  {roughness} RMS {np.mean(errors):.5f}{picks}"
            print(line, flush=True)


def row_plane(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.random(9), rng.random(9)
    z = 1 + 2 * x - 3 * y
    surf = fit_surface(np.c_[x, y, z], params="xy", size=4, smoothing="gcv")
    g = np.linspace(0, 1, 21)
    (x0, y0), (sx, sy) = surf.metadata["xy_frame"]["origin"], surf.metadata["xy_frame"]["span"]
    GX, GY = (a.ravel() for a in np.meshgrid(x0 + sx * g, y0 + sy * g, indexing="ij"))
    P = surf.at_xy(GX, GY)
    dev = float(np.max(np.abs(P[:, 2] - (1 + 2 * GX - 3 * GY))))
    print(f"2 plane, 9 points, 4 x 4, gcv: max deviation {dev:.2e} (target <= 1e-8): "
          f"{'PASS' if dev <= 1e-8 else 'FAIL'}")
    return dev <= 1e-8


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, help="one seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(8)),
                        help="the seeds of row 1 (default 0 .. 7), then a summary")
    parser.add_argument("--study", action="store_true",
                        help="RMS at the GCV, REML and best fixed weights per penalty order")
    parser.add_argument("--surfaces", action="store_true",
                        help="each energy on other surfaces, with a hole and with empty corners")
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeat
    seeds = args.seeds if args.seed is None else [args.seed]
    if args.study:
        for seed in seeds:
            study(seed)
        return
    if args.surfaces:
        return surfaces(seeds)
    x, y, z = holey_cloud(seeds[0])  # the first fit of a size builds and caches its network (~0.6 s):
    fit_surface(np.c_[x, y, z], params="xy", size=30, smoothing="gcv")  # once, untimed
    rows = [row_hole(seed, repeats) for seed in seeds]
    if all("pygam" in r for r in rows):
        summary(rows, seeds)
    row_plane(seeds[0])


if __name__ == "__main__":
    main()
