"""The text summary of a fitted spline (surface or curve): size, errors and, for a fit to a
tolerance, its knots and the error of every round.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface import fit_curve
>>> u = np.linspace(0, 1, 200)
>>> print(fit_curve(np.abs(u - 0.4), params=u, tolerance=1e-3).summary().splitlines()[0])
BSplineCurve: 10 control points, degree 3, 200 points
"""

import numpy as np

__all__ = ["summary_text"]


class SummaryText(str):
    """A ``str`` whose repr is itself, so that a summary reads at a prompt."""

    def __repr__(self):
        return str(self)


def summary_text(spline):
    """The summary of ``spline`` (a ``BSplineSurface`` or ``BSplineCurve``) from its metadata."""
    meta = spline.metadata
    size = spline.size if np.ndim(spline.size) == 0 else " x ".join(str(v) for v in spline.size)
    degree = spline.degree if np.ndim(spline.degree) == 0 else " x ".join(str(v) for v in spline.degree)
    lines = [f"{type(spline).__name__}: {size} control points, degree {degree}"
             + (f", {meta['n_points']} points" if "n_points" in meta else "")]
    if "rms_error" in meta:
        lines.append(f"distance to the data: rms {meta['rms_error']:.6g}  mean {meta['mean_error']:.6g}  "
                     f"max {meta['max_error']:.6g}")
    tol = meta.get("tolerance")
    if tol:
        lines.append(f"tolerance {tol['value']:g} ({tol['norm']}): {'met' if tol['met'] else 'NOT met'}, "
                     f"noise estimate {tol['noise']:.3g}")
        for name, knots in zip("st", tol["knots"]):
            lines.append(f"knots in {name}: {_short(knots)}")
        lines.append("round  size        coefficients  error")
        for k, r in enumerate(tol["rounds"], 1):
            size = r["size"] if np.ndim(r["size"]) == 0 else " x ".join(str(v) for v in r["size"])
            lines.append(f"{k:5d}  {size:<10}  {r['n_coefficients']:12d}  {r['error']:.6g}"
                         + ("  (trim)" if r.get("trim") else "")
                         + ("  (uniform)" if r.get("uniform") else "")
                         + (f"  (on every k-th point: {r['points']})" if r.get("points") else "")
                         + (f"  ({r['removed']} knots removed)" if r.get("removed") else ""))
    return SummaryText("\n".join(lines))


def _short(knots, show=8):
    """A knot vector in a line: its length and its interior knots (the first and last few)."""
    knots = np.asarray(knots, dtype=float)
    inner = knots[(knots > 0) & (knots < 1)]
    values = [f"{v:.4g}" for v in inner]
    text = ", ".join(values if len(values) <= 2 * show else values[:show] + ["..."] + values[-show:])
    return f"{len(inner)} interior [{text}]"
