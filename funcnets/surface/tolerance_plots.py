"""The picture of a fit to a tolerance: its knots over the data, and its error per round.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface import fit_surface
>>> s = t = np.linspace(0, 1, 40)
>>> z = np.tanh(15 * (np.add.outer(s, 0 * t) - 0.3))
>>> fig = plot_refinement(fit_surface(z[..., None], params=(s, t), tolerance=1e-2))
>>> [ax.get_title() for ax in fig.axes[:2]]
['knots over the data', 'error per round']
"""

import numpy as np
from matplotlib.figure import Figure  # no pyplot: the user's backend is left alone

from .._figures import save_figure
from ..errors import ParameterError

__all__ = ["plot_refinement"]


def plot_refinement(result, path=None):
    """Two panels: the knot lines of each direction over the data's parameters, and the error per round.

    ``result`` is a surface (or curve) from ``fit_surface`` / ``fit_curve`` with ``tolerance=``;
    the error panel joins the rule's rounds and marks the uniform nets tried beside them and a knot
    removal apart (:data:`KINDS`: they are tries and a pricing, not rounds of the rule);
    the data (at their parameters, shaded by their last coordinate) are drawn where the surface was
    fitted in this session.
    """
    meta = getattr(result, "metadata", {}).get("tolerance")
    if meta is None:
        raise ParameterError("plot_refinement needs a fit to a tolerance: fit_surface(..., tolerance=T) "
                             "or fit_curve(..., tolerance=T).")
    fig = Figure(figsize=(9.0, 3.8))
    ax, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    data = getattr(result, "_fit_data", None)  # the points fitted in this session
    if data is not None:
        s, t, z = data.s, data.t, data.values[..., -1]
        if data.layout == "grid":  # its nodes
            s, t = (a.ravel() for a in np.meshgrid(s, t, indexing="ij"))
        z = z.ravel()
        step = -(-len(s) // 6000)
        dots = ax.scatter(s[::step], t[::step], c=z[::step], s=2, cmap="Greys", linewidths=0)
        fig.colorbar(dots, ax=ax, label="data (last coordinate)")
    knots = meta["knots"]
    for x in np.unique(knots[0]):
        ax.axvline(x, color="tab:red", lw=0.6)
    for y in np.unique(knots[1]) if len(knots) > 1 else ():
        ax.axhline(y, color="tab:blue", lw=0.6)
    ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="s (red: knots in s)", ylabel="t (blue: knots in t)",
           title="knots over the data")
    _plot_rounds(ax2, meta["rounds"])
    ax2.axhline(meta["value"], color="tab:red", ls="--", lw=1, label=f"tolerance {meta['value']:g} ({meta['norm']})")
    ax2.set(xlabel="round (fit or try)", ylabel=f"error ({meta['norm']})", title="error per round")
    ax2.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, 120)
    return fig


#: How the error per round marks a round that is not the rule's (its key in the round's record).
KINDS = (("uniform", "uniform nets tried", dict(marker="x", ls="none", color="tab:gray", ms=4)),
         ("removed", "knots removed", dict(marker="v", ls="none", color="tab:green", ms=6)))


def _plot_rounds(ax, rounds):
    """The error of each round at its number: the rule's rounds as a line (``"rounds"``), the uniform
    nets tried beside it and the knot removal as marks of their own (:data:`KINDS`), not joined to it."""
    at = np.arange(1, len(rounds) + 1)
    errors = np.array([r["error"] for r in rounds], dtype=float)
    other = np.zeros(len(rounds), dtype=bool)
    for key, label, style in KINDS:
        mine = np.array([bool(r.get(key)) for r in rounds], dtype=bool)
        if mine.any():
            ax.semilogy(at[mine], errors[mine], label=label, **style)
        other |= mine
    ax.semilogy(at[~other], errors[~other], "o-", ms=3, label="rounds")
