"""NURBS fits (``rational=True``) against polynomial fits of the same points, one process.

    python benchmarks/bench_nurbs.py [--noise 1e-3] [--repeats 7] [--only exact|polynomial|noisy|som|scattered]

Five tables, on a quarter circle (200 points, chord parameters), a quarter
cylinder (radius 2, height 3, a 40 x 6 grid), a sphere octant (40 x 40 grid,
uniform in the two angles) and a torus patch (radii 2 and 0.7, 40 x 40
grid), every fit of degree 2, parameters ``"chord"``, one BLAS thread:

1. **exact**: the rational fit of the minimal net (3 control points, 3 x 3)
   and its largest distance from the analytic shape (at 4000 random
   parameters; the patch is measured where it is, beyond the data too);
2. **polynomial size for 1e-6**: the smallest polynomial net (``M = N``;
   the cylinder ``M x 3``; uniform knots, degree 2, and degree 3 as a second
   column) whose largest distance from the data at their (chord) parameters
   is <= 1e-6 on the same points, and its largest distance from the shape at
   4000 random parameters;
3. **noisy** (Gaussian noise of standard deviation ``--noise`` on every
   coordinate): rational and polynomial fits of the same size (3 and 4 per
   direction), the RMS of the data's distances from each surface (their foot
   points: 20 Gauss-Newton steps from the fitted parameters, for both; curves:
   the nearest of 200001 points along the curve), the
   largest distance from the shape, the rational fit's Levenberg-Marquardt
   steps, and the time of each: the two fits run in turns ``--repeats``
   times (after one warm run each), medians of the CPU (process) time and of
   the wall time, and their ratios rational / polynomial (the issue asks
   <= 10).  On a machine shared with other jobs the CPU time is the steadier
   figure: the wall time of a few milliseconds swings with the load;
4. **SOM**: clouds that fold over every plane -- three quarters
   of a cylinder seen edge-on, a saddle, a helicoid strip -- fitted with
   ``params="plane"`` without and with foot-point rounds and ``params="som"``
   (with the same rounds), 8 x 8 cubic; the RMS of the foot-point distances;
5. **scattered**: 150 points of each shape at random angles inside the patch
   (none on its rim; the circle: 150 angles), the angles as parameters, the
   minimal rational net; the largest distance from the shape at the data's
   final parameters, and the Levenberg-Marquardt steps.
"""

import argparse
import time
import warnings

import numpy as np
from scipy.spatial import cKDTree
from threadpoolctl import threadpool_limits

import funcnets as fn
from funcnets.surface.parameterize import foot_points


def arc(n=200):
    theta = np.linspace(0, np.pi / 2, n)
    return np.c_[np.cos(theta), np.sin(theta)]


def cylinder():
    th, z = np.meshgrid(np.linspace(0, np.pi / 2, 40), np.linspace(0, 3, 6), indexing="ij")
    return np.stack([2 * np.cos(th), 2 * np.sin(th), z], axis=-1)


def sphere():
    th, ph = np.meshgrid(np.linspace(0, np.pi / 2, 40), np.linspace(0, np.pi / 2, 40), indexing="ij")
    return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)


def torus():
    th, ph = np.meshgrid(np.linspace(0, np.pi / 2, 40), np.linspace(0, np.pi / 2, 40), indexing="ij")
    return np.stack([(2 + 0.7 * np.cos(th)) * np.cos(ph), (2 + 0.7 * np.cos(th)) * np.sin(ph),
                     0.7 * np.sin(th)], axis=-1)


#: name -> (points, distance of points (n, d) from the shape)
SHAPES = {
    "quarter circle": (arc, lambda X: np.abs(np.hypot(X[:, 0], X[:, 1]) - 1)),
    "quarter cylinder": (cylinder, lambda X: np.abs(np.hypot(X[:, 0], X[:, 1]) - 2)),
    "sphere octant": (sphere, lambda X: np.abs(np.linalg.norm(X, axis=1) - 1)),
    "torus patch": (torus, lambda X: np.abs(np.hypot(np.hypot(X[:, 0], X[:, 1]) - 2, X[:, 2]) - 0.7)),
}


def fit(points, size, degree, rational):
    if points.ndim == 2:
        return fn.surface.fit_curve(points, size=size, degree=degree, rational=rational)
    if points.shape[1] < 10:  # the cylinder: straight along its axis
        size = (size, degree + 1)
    return fn.surface.fit_surface(points, size=size, degree=degree, rational=rational)


def foot_rms(spline, points):
    """RMS of the distances of ``points`` from ``spline`` at their foot points (from the fitted parameters)."""
    if points.ndim == 2:  # a curve: the nearest of 200001 points along it (spacing ~1e-5, error ~1e-11)
        dist, _ = cKDTree(spline(np.linspace(0, 1, 200001))).query(points)
        return float(np.sqrt(np.mean(dist**2)))
    X = points.reshape(-1, points.shape[-1])
    s, t = spline.parameters
    if len(s) != len(X):  # a polynomial grid fit keeps one parameter per grid line
        s, t = (a.ravel() for a in np.meshgrid(s, t, indexing="ij"))
    s, t = foot_points(spline, X, s, t, iterations=20)
    return float(np.sqrt(np.mean(np.sum((spline(s, t) - X) ** 2, axis=1))))


def dense(spline, curve):
    u = np.random.default_rng(0).random((4000, 2))
    return spline(u[:, 0]) if curve else spline(u[:, 0], u[:, 1])


def timed(points, size, degree, rational, repeats):
    """The fit, and the medians of its wall and CPU (process) times over ``repeats`` runs."""
    wall, cpu, result = [], [], None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = fit(points, size, degree, rational)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return result, float(np.median(wall)), float(np.median(cpu))


def alternated(points, size, degree, repeats):
    """The rational and the polynomial fit, timed in turns (pair by pair, so that load hits both alike)."""
    runs = {True: ([], []), False: ([], [])}
    fits = {}
    for _ in range(repeats):
        for rational in (True, False):
            fits[rational], wall, cpu = timed(points, size, degree, rational, 1)
            runs[rational][0].append(wall)
            runs[rational][1].append(cpu)
    medians = {k: (float(np.median(w)), float(np.median(c))) for k, (w, c) in runs.items()}
    return fits[True], fits[False], medians[True], medians[False]


def exact_table():
    print("1. exact: the minimal rational net, degree 2")
    for name, (make, distance) in SHAPES.items():
        X = make()
        spline, seconds, _ = timed(X, 3, 2, True, 1)
        err = float(np.max(distance(dense(spline, X.ndim == 2))))
        print(f"   {name:17s} size 3  max distance from the shape {err:.2e}  "
              f"(at the data {spline.metadata['max_error']:.2e}; {spline.metadata['parameterization']}; "
              f"{seconds:.2f} s)")


def polynomial_table():
    print("2. polynomial: the smallest size with max distance <= 1e-6 (uniform knots, chord parameters)")
    for name, (make, distance) in SHAPES.items():
        X = make()
        limit = X.shape[0] if X.ndim == 2 or X.shape[1] < 10 else min(X.shape[:2])
        cells = []
        for degree in (2, 3):
            found = None
            for size in range(degree + 1, limit + 1):
                spline = fit(X, size, degree, False)
                if spline.metadata["max_error"] <= 1e-6:
                    found = (size, float(np.max(distance(dense(spline, X.ndim == 2)))))
                    break
            cells.append(f"degree {degree}: " + (f"size {found[0]} (at the data <= 1e-6, from the shape "
                                                 f"{found[1]:.1e})" if found else
                                                 f"none up to size {limit} (the data's own count)"))
        print(f"   {name:17s} " + "; ".join(cells))


def noisy_table(noise, repeats):
    print(f"3. noisy (sigma = {noise:g} per coordinate): same size, degree 2; times are medians of {repeats} "
          "runs in turns, CPU (process) time and wall time")
    rng = np.random.default_rng(0)
    for name, (make, distance) in SHAPES.items():
        clean = make()
        X = clean + rng.normal(scale=noise, size=clean.shape)
        for size in (3, 4):
            fit(X, size, 2, True), fit(X, size, 2, False)  # warm (caches, the kernels' first call)
            rat, pol, (w_rat, c_rat), (w_pol, c_pol) = alternated(X, size, 2, repeats)
            curve = X.ndim == 2
            rr, rp = foot_rms(rat, X), foot_rms(pol, X)
            print(f"   {name:17s} size {size}  RMS distance: rational {rr:.3g}  "
                  f"polynomial {rp:.3g}  | from the shape (max): "
                  f"{np.max(distance(dense(rat, curve))):.1e} / {np.max(distance(dense(pol, curve))):.1e}  "
                  f"| {rat.metadata['parameterization']} | CPU {c_rat * 1e3:.1f} / {c_pol * 1e3:.1f} ms = "
                  f"{c_rat / c_pol:.1f}x, wall {w_rat * 1e3:.1f} / {w_pol * 1e3:.1f} ms = {w_rat / w_pol:.1f}x")


#: name -> (points at angles a, b in [0, pi/2] (b unused by the curve), curve?) for table 5
ANGLES = {
    "quarter circle": (lambda a, b: np.c_[np.cos(a), np.sin(a)], True),
    "quarter cylinder": (lambda a, b: np.c_[2 * np.cos(a), 2 * np.sin(a), 3 * b / (np.pi / 2)], False),
    "sphere octant": (lambda a, b: np.c_[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)], False),
    "torus patch": (lambda a, b: np.c_[(2 + 0.7 * np.cos(a)) * np.cos(b), (2 + 0.7 * np.cos(a)) * np.sin(b),
                                       0.7 * np.sin(a)], False),
}


def scattered_table(n=150):
    print(f"5. scattered: {n} points at random angles inside the patch (none on its rim), the angles / (pi/2) "
          "as parameters, the minimal rational net, degree 2")
    rng = np.random.default_rng(1)
    for name, (make, curve) in ANGLES.items():
        u = rng.random((n, 2))
        u[:, 0] = np.sort(u[:, 0]) if curve else u[:, 0]  # a curve's points in order along it
        X = make(u[:, 0] * np.pi / 2, u[:, 1] * np.pi / 2)
        start_cpu = time.process_time()
        if curve:
            spline = fn.surface.fit_curve(X, params=u[:, 0], size=3, degree=2, rational=True)
            at_data = spline(np.linspace(0, 1, 2001))  # the whole arc (a curve keeps no parameters)
        else:
            size, degree = ((3, 2), (2, 1)) if name == "quarter cylinder" else (3, 2)  # straight along z
            spline = fn.surface.fit_surface(X, params=(u[:, 0], u[:, 1]), size=size, degree=degree,
                                            rational=True)
            at_data = spline(*spline.parameters)
        seconds = time.process_time() - start_cpu
        distance = SHAPES[name][1]
        print(f"   {name:17s} max distance from the shape {'along the arc' if curve else 'at the data'} "
              f"{np.max(distance(at_data)):.1e} "
              f"(the fit's own: {spline.metadata['max_error']:.1e}; {spline.metadata['parameterization']}; "
              f"{seconds:.2f} s CPU)")


def folded_clouds(n=3000, seed=0):
    """name -> (n, 3) points of a cloud that folds over every plane (or, the saddle, is steep)."""
    rng = np.random.default_rng(seed)
    a, b = rng.random(n), rng.random(n)
    theta = 1.5 * np.pi * a - 0.25 * np.pi
    x, y = 2 * a - 1, 2 * b - 1
    phi, r = 2 * np.pi * a, 0.3 + 0.7 * b
    return {
        "cylinder 3/4 turn, edge-on": np.c_[np.cos(theta), 2 * b, np.sin(theta)],
        "saddle z = 2(x^2 - y^2)": np.c_[x, y, 2 * (x**2 - y**2)],
        "helicoid strip, one turn": np.c_[r * np.cos(phi), r * np.sin(phi), 0.3 * phi],
    }


def som_table():
    print("4. SOM against plane parameters, 8 x 8 cubic, RMS of the foot-point distances (3000 points)")
    for name, X in folded_clouds().items():
        cells = []
        for label, params, rounds in (("plane", "plane", 0), ("plane+foot-point(4)", "plane", 4),
                                      ("som", "som", 0), ("som+foot-point(4)", "som", 4)):
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", fn.errors.SurfaceFitWarning)
                    surf = fn.surface.fit_surface(X, params=params, size=8, iterations=rounds)
                s, t = surf.parameters
                s, t = foot_points(surf, X, s, t, iterations=20)
                strays = "*" if caught else ""
                cells.append(f"{label} {np.sqrt(np.mean(np.sum((surf(s, t) - X) ** 2, axis=1))):.3g}{strays}")
            except fn.FuncNetError as err:
                cells.append(f"{label} refused ({type(err).__name__}: {str(err)[:60]}...)")
        print(f"   {name:28s} " + "  ".join(cells))
    print("   (* the fit warned that its surface strays from the data: SurfaceFitWarning)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise", type=float, default=1e-3)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--only", choices=("exact", "polynomial", "noisy", "som", "scattered"))
    args = parser.parse_args()
    with threadpool_limits(1):
        for table, run in (("exact", exact_table), ("polynomial", polynomial_table),
                           ("noisy", lambda: noisy_table(args.noise, args.repeats)), ("som", som_table),
                           ("scattered", scattered_table)):
            if args.only in (None, table):
                run()


if __name__ == "__main__":
    main()
