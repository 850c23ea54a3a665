"""Pictures of functional networks, drawn the way Castillo's papers draw them.

Inputs on the left, neurons as circles labelled with their function, storing
units as small black dots, arrows left to right, outputs on the right.  Link
weights (the unknown constants of a weighted sum, as in Fig. 2 of Iglesias et
al. 2004) are written on their links.

Examples
--------
>>> import funcnets as fn
>>> fig = fn.draw(fn.models.tensor_product_surface(2, 2))
>>> fig.axes[0].get_title()
'tensor_product_surface(2, 2)'
"""

import re

import networkx as nx

from ._figures import save_figure

# matplotlib is imported by the functions that draw, not here: `import funcnets` stays fast.
# They use matplotlib.figure.Figure, never pyplot, so the user's backend is left alone.

__all__ = ["draw", "label"]

_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
}
_RADIUS = 0.32


def label(name):
    """A mathtext label for a function, unit or constant name.

    >>> label("alpha_0"), label("f*_1"), label("f^-1"), label("P_1_2")
    ('$\\\\alpha_{0}$', '$f^{*}_{1}$', '$f^{-1}$', '$P_{1,2}$')
    """
    inverse = name.endswith("^-1")
    base = name[:-3] if inverse else name
    parts = base.split("_")
    head, subs = parts[0], [p for p in parts[1:] if p]
    star = head.endswith("*")
    head = head.rstrip("*")
    if head in _GREEK:
        head = "\\" + head
    elif len(head) > 1 and not re.fullmatch(r"[A-Za-z]", head):
        head = r"\mathrm{" + head.replace("#", r"\#") + "}"
    sup = "-1" if inverse else ""
    if star:
        sup = "*" + sup
    text = head + (f"^{{{sup}}}" if sup else "") + (f"_{{{','.join(subs)}}}" if subs else "")
    return f"${text}$"


def _network_of(obj):
    from .network import Network

    if isinstance(obj, Network):
        return obj
    net = getattr(obj, "network", None)
    if isinstance(net, Network):
        return net
    from .errors import ParameterError

    raise ParameterError(
        f"draw() takes a Network, a Simplification or a FittedNetwork. Got {type(obj).__name__}."
    )


def _layout(net):
    """Node positions: x by layer (outputs last), y by barycentre ordering."""
    g = net._graph
    depth = {}
    for node in nx.topological_sort(g):
        preds = list(g.predecessors(node))
        depth[node] = 0 if not preds else 1 + max(depth[p] for p in preds)
    last = max(depth.values()) if depth else 0
    for node in net.output_names:
        depth[node] = max(last, 1)
    columns = {}
    for node in g.nodes:  # creation order
        columns.setdefault(depth[node], []).append(node)
    ypos = {}
    for col in sorted(columns):
        nodes = columns[col]
        if col > 0:
            def bary(n):
                ps = [ypos[p] for p in g.predecessors(n) if p in ypos]
                return sum(ps) / len(ps) if ps else 0.0
            nodes.sort(key=lambda n: -bary(n))  # highest barycentre first = top
        for i, node in enumerate(nodes):
            ypos[node] = -(i - (len(nodes) - 1) / 2)
    # one backward sweep so that early columns follow what they feed
    for col in sorted(columns, reverse=True)[1:]:
        nodes = columns[col]

        def bary_succ(n):
            ss = [ypos[s] for s in g.successors(n)]
            return -(sum(ss) / len(ss)) if ss else -ypos[n]
        if col > 0:
            nodes.sort(key=bary_succ)
            for i, node in enumerate(nodes):
                ypos[node] = -(i - (len(nodes) - 1) / 2)
    height = max(len(c) for c in columns.values())
    # spread every column over the full height so columns of few nodes centre nicely
    gap = max(2.2, 0.1 * height)  # tall columns get more room, so arrows stay readable
    pos = {}
    for col, nodes in columns.items():
        k = len(nodes)
        # short columns spread out (up to 1.6 apart) so that they span the tallest one
        spacing = min(max((height - 1) / (k - 1), 1.0), 1.6) if k > 1 else 1.0
        for node in nodes:
            pos[node] = (col * gap, ypos[node] * spacing)
    return pos, height, last


def _draw_node(ax, net, node, xy, fontsize):
    from matplotlib.patches import Circle

    kind = net._graph.nodes[node]["kind"]
    x, y = xy
    if kind == "input":
        ax.text(x, y, label(node), ha="center", va="center", fontsize=fontsize + 2)
    elif kind == "neuron":
        func = net._neurons[node].function
        face = "white" if not func.is_operator else "#f0f0f0"
        ax.add_patch(Circle(xy, _RADIUS, facecolor=face, edgecolor="black", lw=1.2, zorder=3))
        text = {"+": "$+$", "x": r"$\times$"}[func.name] if func.is_operator else label(func.name)
        ax.text(x, y, text, ha="center", va="center", fontsize=fontsize, zorder=4)
    elif kind == "unit":
        ax.add_patch(Circle(xy, 0.07, color="black", zorder=3))
        ax.text(x, y + 0.18, label(node), ha="center", va="bottom", fontsize=fontsize - 2)
    else:
        ax.add_patch(Circle(xy, 0.07, color="black", zorder=3))
        ax.text(x + 0.25, y, label(node), ha="left", va="center", fontsize=fontsize + 2)


def _clearance(kind):
    """How far (in data units) an arrow stops short of a node of this kind."""
    return {"input": 0.28, "neuron": _RADIUS + 0.02, "unit": 0.1, "output": 0.1}[kind]


def _trimmed(p, q, start, end):
    """The segment p -> q shortened by ``start`` at p and ``end`` at q."""
    (x0, y0), (x1, y1) = p, q
    length = max(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5, 1e-9)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    return (x0 + ux * start, y0 + uy * start), (x1 - ux * end, y1 - uy * end)


def draw(network, path=None, *, ax=None, title=None, dpi=150):
    """Draw a functional network; optionally save the picture.

    Parameters
    ----------
    network : Network, Simplification or FittedNetwork
        What to draw (a simplification or a fitted network draws its network).
    path : str or Path, optional
        Where to save the picture, atomically, in the format of its suffix
        (``.png``, ``.svg``, ``.pdf``, ...; no suffix: PNG).
    ax : matplotlib Axes, optional
        Draw into these axes instead of a new figure.
    title : str, optional
        Defaults to the network's name.
    dpi : int, default 150

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If ``path`` has a suffix that is not a picture format matplotlib can
        write (the message lists those it can).
    """
    from matplotlib.figure import Figure

    net = _network_of(network)
    pos, height, last = _layout(net)
    fontsize = 11 if height <= 30 else 9
    if ax is None:
        gap = max(2.2, 0.1 * height)
        width = max(5.0, 0.9 * gap * (last + 1) + 1.5)
        fig = Figure(figsize=(width, max(3.0, 0.55 * height + 1.2)))
        ax = fig.subplots()
    else:
        fig = ax.figure
    g = net._graph
    weights = {}
    for name, neuron in net._neurons.items():
        if neuron.weights is not None:
            for a, w in zip(neuron.args, neuron.weights):
                weights[(a, name)] = str(w)
    for u, v in g.edges:
        (x0, y0), (x1, y1) = pos[u], pos[v]
        tail, head = _trimmed(pos[u], pos[v], _clearance(g.nodes[u]["kind"]), _clearance(g.nodes[v]["kind"]))
        ax.annotate(
            "", xy=head, xytext=tail,
            arrowprops=dict(arrowstyle="-|>", lw=0.8, color="black", mutation_scale=9,
                            shrinkA=0, shrinkB=0),
            zorder=5,
        )
        if (u, v) in weights:
            ax.text(x0 + 0.3 * (x1 - x0), y0 + 0.3 * (y1 - y0) + 0.06, label(weights[(u, v)]),
                    fontsize=fontsize - 3, ha="center", va="bottom", color="#333333")
    for node, xy in pos.items():
        _draw_node(ax, net, node, xy, fontsize)
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 0.8, max(xs) + 1.2)
    ax.set_ylim(min(ys) - 0.8, max(ys) + 0.8)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(net.name if title is None else title)
    if path is not None:
        save_figure(fig, path, dpi)
    return fig
