"""Run the experiment of Iglesias et al. (2004) and print it in the paper's layout.

:func:`reproduce` fits every ``(M, N)`` in 4..8 x 4..8 to the four training
grids through the engine path (:func:`funcnets.surface.api.learn_control_points`:
Fig. 1 -> simplify -> Fig. 2 -> fit with B-spline bases), measures the
z errors as the paper does (:func:`funcnets.surface.paper.z_errors`) and
chooses the best size of each surface.  The four surfaces -- and, for
:func:`seed_band`, any number of noise draws -- are fitted together as the
columns of one multi-output fit per size, so the whole experiment costs 25
factorizations.

The best size is the most parsimonious one whose testing mean error is
within 5 % of the smallest (:mod:`funcnets.surface.select`): the paper picks
"the" minimum, but where a size already represents the surface (Surface II:
every cubic size does) the remaining differences are noise.

The command ``funcnets reproduce iglesias2004`` prints the result; the
tests (tests/test_reproduce.py) check it against the published tables; and
``python examples/reproduce_iglesias2004.py`` writes docs/reproduction.md.
"""

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

from .api import SurfaceData, learn_control_points
from .bspline_surface import BSplineSurface
from .knots import uniform_knots
from .paper import N_TEST, N_TRAIN, SIZES, SURFACES, noise_draw, published, published_table
from .paper import surface_points, z_errors
from .select import _parsimonious

__all__ = ["Reproduction", "reproduce", "seed_band", "format_tables", "format_table3",
           "reproduction_tables_markdown", "table3_markdown"]

DEGREE = 3
TOLERANCE = 0.05


@dataclass
class Reproduction:
    """Tables, best sizes and fitted surfaces of one run.

    ``tables[surface][which][measure]`` is a 5 x 5 array (rows M, columns N),
    ``which`` in train/test, ``measure`` in mean/rms; ``best[surface]`` is
    ``(M, N)``; ``surfaces[surface]`` the fit at the best size (a
    :class:`BSplineSurface`); ``control_points_I`` the 6 x 6 fit of Surface I
    (Table 3).
    """

    seed: int
    tables: dict
    best: dict
    surfaces: dict
    control_points_I: np.ndarray

    def to_dict(self):
        """The layout of ``funcnets reproduce iglesias2004 --json``."""
        return {
            "paper": "iglesias2004",
            "seed": self.seed,
            "sizes": list(SIZES),
            "surfaces": {
                name: {
                    "degree": DEGREE,
                    "best": list(self.best[name]),
                    **{
                        which: {m: self.tables[name][which][m].tolist() for m in ("mean", "rms")}
                        for which in ("train", "test")
                    },
                }
                for name in SURFACES
            },
            "control_points_I": self.control_points_I.tolist(),
        }


def _all_sizes(values):
    """Fit a stacked (16, 16, k) training grid at every size; z of train/test grids."""
    u_train, u_test = np.linspace(0, 1, N_TRAIN), np.linspace(0, 1, N_TEST)
    data = SurfaceData("grid", values, u_train, u_train, None, "given")
    out = {}
    for M in SIZES:
        for N in SIZES:
            U, V = uniform_knots(M, DEGREE), uniform_knots(N, DEGREE)
            C = learn_control_points(data, U, V, (DEGREE, DEGREE))
            evaluated = {}
            for which, u in (("train", u_train), ("test", u_test)):
                Bs = BSpline.design_matrix(u, U, DEGREE).toarray()
                Bt = BSpline.design_matrix(u, V, DEGREE).toarray()
                evaluated[which] = np.einsum("am,mnk,bn->abk", Bs, C, Bt)
            out[M, N] = C, evaluated
    return out


def _stacked_training(seeds):
    """(16, 16, 3 * 4 * len(seeds)) training grids: seed-major, then surface, then xyz."""
    clean = [surface_points(name, N_TRAIN) for name in SURFACES]
    blocks = []
    for seed in seeds:
        noise = noise_draw(np.random.default_rng(seed))
        for k in range(len(SURFACES)):
            pts = clean[k].copy()
            pts[..., 2] += noise[k]
            blocks.append(pts)
    return np.concatenate(blocks, axis=2)


def _error_tables(fits, n_seeds):
    """tables[name][which][measure] -> (n_seeds, 5, 5)."""
    truth = {
        which: [surface_points(name, n)[..., 2] for name in SURFACES]
        for which, n in (("train", N_TRAIN), ("test", N_TEST))
    }
    shape = (n_seeds, len(SIZES), len(SIZES))
    tables = {n: {w: {m: np.zeros(shape) for m in ("mean", "rms")} for w in truth} for n in SURFACES}
    for (M, N), (_, evaluated) in fits.items():
        i, j = SIZES.index(M), SIZES.index(N)
        for which, z in evaluated.items():
            for k, name in enumerate(SURFACES):
                cols = [3 * (len(SURFACES) * r + k) + 2 for r in range(n_seeds)]
                mean, rms = z_errors(z[:, :, cols], truth[which][k])
                tables[name][which]["mean"][:, i, j] = mean
                tables[name][which]["rms"][:, i, j] = rms
    return tables


def reproduce(seed=0):
    """Run the paper's experiment with one noise draw; a :class:`Reproduction`."""
    seed = int(seed)
    fits = _all_sizes(_stacked_training([seed]))
    tables = _error_tables(fits, 1)
    tables = {n: {w: {m: a[0] for m, a in d.items()} for w, d in t.items()} for n, t in tables.items()}
    best, surfaces = {}, {}
    for k, name in enumerate(SURFACES):
        M, N, _ = _parsimonious(
            tables[name]["test"]["mean"][None], SIZES, SIZES, (DEGREE,), TOLERANCE
        )
        best[name] = (int(M), int(N))
        C = fits[M, N][0][:, :, 3 * k : 3 * k + 3]
        surfaces[name] = BSplineSurface(C, (uniform_knots(M, DEGREE), uniform_knots(N, DEGREE)), DEGREE)
    control_points_I = fits[6, 6][0][:, :, 0:3]
    return Reproduction(seed, tables, best, surfaces, control_points_I)


def seed_band(seeds=range(50)):
    """Error tables over many noise draws: ``tables[name][which][measure]`` (n_seeds, 5, 5),
    plus how often each surface's best size is one of the paper's."""
    seeds = list(seeds)
    tables = _error_tables(_all_sizes(_stacked_training(seeds)), len(seeds))
    paper_best = published()["best"]
    hits = {}
    for name in SURFACES:
        picks = [
            _parsimonious(tables[name]["test"]["mean"][r][None], SIZES, SIZES, (DEGREE,), TOLERANCE)[:2]
            for r in range(len(seeds))
        ]
        hits[name] = sum(list(p) in paper_best[name] for p in picks)
    return tables, hits


def format_tables(result):
    """Tables 2 and 4-10 in the paper's layout: rows M, columns N, cells "mean (rms)"."""
    blocks = []
    for name in SURFACES:
        for which, n in (("train", N_TRAIN**2), ("test", N_TEST**2)):
            number = published_table(name, which)["table"]
            kind = "training" if which == "train" else "testing"
            title = (
                f"Table {number}. Mean and root mean squared errors of the z-coordinate of the "
                f"{n} {kind} points from the Surface {name}"
            )
            mean, rms = result.tables[name][which]["mean"], result.tables[name][which]["rms"]
            lines = [title, "M \\ N" + "".join(f"{N:^19d}" for N in SIZES)]
            for i, M in enumerate(SIZES):
                cells = "".join(f"  {mean[i, j]:.4f} ({rms[i, j]:.5f})" for j in range(len(SIZES)))
                lines.append(f"{M:<5d}" + cells)
            blocks.append("\n".join(lines))
        blocks.append(f"Best (M, N) for Surface {name}: {result.best[name]}")
    return "\n\n".join(blocks)


def format_table3(result):
    """Table 3: the reconstructed control points of Surface I, columns by y as in the paper."""
    P = result.control_points_I
    lines = ["Table 3. Control points of the reconstructed Surface I (x, y, z)"]
    for i in range(P.shape[0]):
        row = [f"({_g(P[i, j, 0])}, {_g(P[i, j, 1])}, {P[i, j, 2]:.4f})" for j in range(P.shape[1])]
        lines.append("  ".join(f"{c:<24}" for c in row).rstrip())
    return "\n".join(lines)


def _g(v):
    """An exact-looking coordinate: rounded to 1e-9, no negative zero."""
    return f"{round(float(v), 9) + 0.0:g}"


def _cell(ours, paper, digits):
    dev = 100 * (ours / paper - 1)
    return f"{ours:.{digits}f} / {paper:.{digits}f} ({dev:+.0f}%)"


def reproduction_tables_markdown(result, band=None):
    """Every published table side by side with ours: cells "ours / published (deviation)".

    With ``band = (tables, hits, n_seeds)`` from :func:`seed_band`, each table also
    states in how many cells the published value lies inside our 5-95 % range
    over the noise draws.
    """
    out = []
    for name in SURFACES:
        for which in ("train", "test"):
            pub = published_table(name, which)
            kind = "256 training" if which == "train" else "1024 testing"
            out.append(f"### Table {pub['table']}: Surface {name}, {kind} points\n")
            for measure, digits in (("mean", 4), ("rms", 5)):
                ours = result.tables[name][which][measure]
                paper = np.array(pub[measure])
                dev = np.abs(np.log(ours / paper))
                line = f"**{measure}** (seed {result.seed}; median |deviation| {100 * np.median(dev):.1f} %"
                if band is not None:
                    draws = band[0][name][which][measure]
                    lo, hi = np.percentile(draws, [5, 95], axis=0)
                    inside = int(np.sum((paper >= lo) & (paper <= hi)))
                    line += f"; published inside our 5-95 % range over {band[2]} draws in {inside}/25 cells"
                out.append(line + ")\n")
                out.append("| M \\ N | " + " | ".join(str(n) for n in SIZES) + " |")
                out.append("|---|" + "---|" * len(SIZES))
                for i, M in enumerate(SIZES):
                    cells = [_cell(ours[i, j], paper[i, j], digits) for j in range(len(SIZES))]
                    out.append(f"| **{M}** | " + " | ".join(cells) + " |")
                out.append("")
        paper_best = " or ".join(str(tuple(b)) for b in published()["best"][name])
        line = f"Best (M, N) of Surface {name}: ours {result.best[name]}, paper {paper_best}"
        if band is not None:
            line += f"; over {band[2]} noise draws ours is one of the paper's {band[1][name]} times"
        out.append(line + ".\n")
    return "\n".join(out)


def table3_markdown(result):
    """Table 3 side by side: ours, published, both minus Table 1 (the noise-free net)."""
    ours = result.control_points_I
    paper = np.array(published()["table3_control_points"])
    true = np.array(published()["table1_control_points"])
    lines = [
        "| x \\ y | " + " | ".join(str(j) for j in range(6)) + " |",
        "|---|" + "---|" * 6,
    ]
    for i in range(6):
        cells = [f"{ours[i, j, 2]:.4f} / {paper[i, j, 2]:.4f} (Table 1: {true[i, j, 2]:g})" for j in range(6)]
        lines.append(f"| **{i}** | " + " | ".join(cells) + " |")
    d_ours, d_paper = ours[..., 2] - true[..., 2], paper[..., 2] - true[..., 2]
    xy = np.max(np.abs(ours[..., :2] - true[..., :2]))
    summary = (
        f"\nz minus Table 1: ours rms {np.sqrt(np.mean(d_ours**2)):.4f}, max {np.max(np.abs(d_ours)):.4f}; "
        f"published rms {np.sqrt(np.mean(d_paper**2)):.4f}, max {np.max(np.abs(d_paper)):.4f}. "
        f"x and y equal Table 1 to {xy:.1e} (they carry no noise, and the 6 x 6 cubic basis "
        "contains the generating surface).\n"
    )
    return "\n".join(lines) + summary
