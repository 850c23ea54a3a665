"""NURBS fits (``rational=True``) against polynomial fits of the same points, one process.

    python benchmarks/bench_nurbs.py [--noise 1e-3] [--repeats 3] [--only exact|polynomial|noisy|som]

Four tables, on a quarter circle (200 points, chord parameters), a quarter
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
   largest distance from the shape, and the time of each (median of
   ``--repeats``; the ratio rational / polynomial; the issue asks <= 10);
4. **SOM**: clouds that fold over every plane -- three quarters
   of a cylinder seen edge-on, a saddle, a helicoid strip -- fitted with
   ``params="plane"`` without and with foot-point rounds and ``params="som"``
   (with the same rounds), 8 x 8 cubic; the RMS of the foot-point distances.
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
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fit(points, size, degree, rational)
        times.append(time.perf_counter() - start)
    return result, float(np.median(times))


def exact_table():
    print("1. exact: the minimal rational net, degree 2")
    for name, (make, distance) in SHAPES.items():
        X = make()
        spline, seconds = timed(X, 3, 2, True, 1)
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
    print(f"3. noisy (sigma = {noise:g} per coordinate): same size, degree 2; times are medians of {repeats}")
    rng = np.random.default_rng(0)
    for name, (make, distance) in SHAPES.items():
        clean = make()
        X = clean + rng.normal(scale=noise, size=clean.shape)
        for size in (3, 4):
            rat, t_rat = timed(X, size, 2, True, repeats)
            pol, t_pol = timed(X, size, 2, False, repeats)
            curve = X.ndim == 2
            rr, rp = foot_rms(rat, X), foot_rms(pol, X)
            print(f"   {name:17s} size {size}  RMS distance: rational {rr:.2e}  "
                  f"polynomial {rp:.2e}  | from the shape (max): "
                  f"{np.max(distance(dense(rat, curve))):.1e} / {np.max(distance(dense(pol, curve))):.1e}  "
                  f"| time {t_rat:.3f} s / {t_pol:.4f} s = {t_rat / t_pol:.0f}x")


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
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only", choices=("exact", "polynomial", "noisy", "som"))
    args = parser.parse_args()
    with threadpool_limits(1):
        for table, run in (("exact", exact_table), ("polynomial", polynomial_table),
                           ("noisy", lambda: noisy_table(args.noise, args.repeats)), ("som", som_table)):
            if args.only in (None, table):
                run()


if __name__ == "__main__":
    main()
