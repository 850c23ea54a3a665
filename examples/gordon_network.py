"""A curve network and its Gordon surface (the paper's Sec. 7, Theorem 3).

    python examples/gordon_network.py [PICTURE]

Four curves g_i(t) at s = 0, 1/3, 2/3, 1 and three curves f_j(s) at
t = 0, 1/2, 1, all given as callables, meet at their 12 crossings (eq. 19).
``gordon_surface`` blends them into a surface through all seven curves; the
picture (default ``docs/img/gordon_network.png``) shows the network on the
left and the surface with the network on it on the right.  Prints the largest
distance between the surface and the curves (rounding: about 1e-16).
"""

import sys

import numpy as np
from matplotlib.figure import Figure

from funcnets._figures import save_figure
from funcnets.surface import gordon_surface

S_VALUES = np.linspace(0, 1, 4)
T_VALUES = np.linspace(0, 1, 3)


def shape(s, t):
    """The shape the curves are taken from: a hull-like sheet in 3-D."""
    s, t = np.broadcast_arrays(np.asarray(s, float), np.asarray(t, float))
    width = 0.6 + 0.4 * np.sin(np.pi * s)
    return np.stack([2 * s, width * (t - 0.5), 0.5 * width * (2 * t - 1) ** 2 - 0.2 * np.sin(np.pi * s)],
                    axis=-1)


def network():
    g = [lambda t, s=s: shape(s, t) for s in S_VALUES]
    f = [lambda s, t=t: shape(s, t) for t in T_VALUES]
    return g, f


def picture(surf, g, f, path):
    x = np.linspace(0, 1, 60)
    fig = Figure(figsize=(11, 4.8))
    for k, title in enumerate(["the curve network (eq. 18) and its crossings (eq. 19)",
                               "its Gordon surface (Theorem 3)"]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        if k == 1:
            P = surf(x, x, grid=True)
            ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], cmap="viridis", alpha=0.8, linewidth=0,
                            rcount=60, ccount=60)
        for curve in g:
            c = curve(x)
            ax.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:blue", lw=2)
        for curve in f:
            c = curve(x)
            ax.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:orange", lw=2)
        U = surf.crossings.reshape(-1, 3)
        ax.scatter(U[:, 0], U[:, 1], U[:, 2], color="k", s=18, depthshade=False)
        ax.set_title(title, fontsize=10)
        ax.view_init(elev=28, azim=-60)
        ax.set_box_aspect((2, 1, 0.75))
        ax.set_xticks([0, 1, 2])  # few ticks: the short y and z axes of a 3-D box crowd theirs otherwise
        ax.set_yticks([-0.4, 0, 0.4])
        ax.set_zticks([-0.2, 0, 0.2])
        ax.tick_params(labelsize=8, pad=1)
    fig.subplots_adjust(left=0.0, right=0.95, wspace=0.12)
    fig.text(0.5, 0.14, "blue: g_i(t) at s = s_i;  orange: f_j(s) at t = t_j;  black: u_ij",
             ha="center", fontsize=9)
    save_figure(fig, path, 110)


def main(path="docs/img/gordon_network.png"):
    g, f = network()
    surf = gordon_surface(g, S_VALUES, f, T_VALUES)
    x = np.linspace(0, 1, 101)
    gap = max([np.max(np.abs(surf(s, x) - c(x))) for s, c in zip(S_VALUES, g)]
              + [np.max(np.abs(surf(x, t) - c(x))) for t, c in zip(T_VALUES, f)])
    print(f"{surf}: largest distance to the curves {gap:.1e}")
    picture(surf, g, f, path)
    return surf


if __name__ == "__main__":
    main(*sys.argv[1:])
