"""Pictures of functional networks, drawn the way Castillo's papers draw them.

Inputs on the left, neurons as circles labelled with their function, storing
units as small black dots, arrows left to right, outputs on the right.  Link
weights (the unknown constants of a weighted sum, as in Fig. 2 of Iglesias et
al. 2004) are written on their links.  The module is callable: ``funcnets.draw(net)``
is :func:`draw` (``funcnets._callable``).

Examples
--------
>>> import funcnets as fn
>>> fig = fn.draw(fn.models.tensor_product_surface(2, 2))
>>> fig.axes[0].get_title()
'tensor_product_surface(2, 2)'
"""


from collections import Counter

import networkx as nx
import numpy as np

from ._figures import save_figure
from .network.mathtext import latex_name

# matplotlib is imported by the functions that draw, not here: `import funcnets` stays fast.
# They use matplotlib.figure.Figure, never pyplot, so the user's backend is left alone.

__all__ = ["draw", "label", "MAX_MEMBERS"]

_RADIUS = 0.32
#: Inches per unit of the layout (the distance of two neighbours in a column) in a new figure.
_INCH = 0.55


def label(name):
    """A mathtext label for a function, unit or constant name.

    >>> label("alpha_0"), label("f*_1"), label("f^-1"), label("P_1_2")
    ('$\\\\alpha_{0}$', '$f^{*}_{1}$', '$f^{-1}$', '$P_{1,2}$')
    """
    return f"${latex_name(name)}$"


def _default_title(obj, net):
    """The network's name; a simplification's drawing says that it is one."""
    original = getattr(obj, "original", None)
    if isinstance(original, Network) and not isinstance(obj, Network):
        return f"{net.name}, simplified"
    return net.name


def _network_of(obj):
    if isinstance(obj, Network):
        return obj
    net = getattr(obj, "network", None)
    if isinstance(net, Network):
        return net

    raise ParameterError(
        f"draw() takes a Network, a Simplification or a FittedNetwork. Got {type(obj).__name__}."
    )


#: Families with more members than this are drawn as one node (``f_0..f_79``).
MAX_MEMBERS = 8


def _display_graph(net, max_members):
    """The graph to draw: one node per unit, or per family above ``max_members``.

    Node attributes: ``kind`` ('input', 'neuron', 'unit', 'output'), ``text``
    (a mathtext label) and ``operator``; edge attribute ``weight`` (a label or
    None).  Members of a large family applied to one unit become one node;
    products that pair members of such groups index by index become one node.
    """
    families = net.families()
    big = {f for f, members in families.items() if max_members is not None and len(members) > max_members}
    group = {}
    for name in net._graph.nodes:  # creation order, so groups are named after their first node
        found = _member(net, name) if big else None
        if found is not None and found[0] in big:
            family, _, arg = found
            group[name] = ("member", family, arg)
            continue
        neuron = net._neurons.get(name)
        if big and neuron is not None and neuron.function.is_operator and neuron.function.name == "x":
            members = [_member(net, a) for a in neuron.args]
            if all(m is not None and m[0] in big for m in members) and len({m[1] for m in members}) == 1:
                group[name] = ("product", tuple(group[a] for a in neuron.args))
                continue
        group[name] = name
    g = nx.DiGraph()
    for name in net._graph.nodes:
        key = group[name]
        if key in g:
            continue
        kind = net._graph.nodes[name]["kind"]
        if isinstance(key, tuple) and key[0] == "member":
            size = len(families[key[1]])
            text = label(f"{key[1]}_0..{size - 1}")
            g.add_node(key, kind="neuron", text=text, operator=False)
        elif isinstance(key, tuple):
            g.add_node(key, kind="neuron", text=r"$\times_k$", operator=True)
        elif kind == "neuron":
            func = net._neurons[name].function
            if func.is_operator:
                text = {"+": "$+$", "x": r"$\times$"}.get(func.name, r"$\Sigma P_{ij}$")
                if func.name == "tensor":
                    text = rf"$\Sigma {label(net._neurons[name].weights.prefix).strip('$')}_{{ij}}$"
            else:
                text = label(func.name)
            g.add_node(key, kind=kind, text=text, operator=func.is_operator)
        else:
            g.add_node(key, kind=kind, text=label(name), operator=False)
    for name, neuron in net._neurons.items():
        if neuron.function.is_operator and neuron.function.name == "tensor" and not big:
            _expand_tensor(g, net, neuron, group)
            continue
        weights = neuron.weights if isinstance(neuron.weights, tuple) else None
        for pos, a in enumerate(neuron.args):
            u, v = group[a], group[name]
            if u != v and not g.has_edge(u, v):
                g.add_edge(u, v, weight=None if weights is None or u != a else _weight_text(weights[pos]))
    for target, sources in net._links.items():
        for a in sources:
            if not g.has_edge(group[a], group[target]):
                g.add_edge(group[a], group[target], weight=None)
    g.graph["outputs"] = [group[o] for o in net.output_names]
    return g


def _weight_text(weight):
    """A link weight as it is written on its link: a name, or a number in few digits.

    >>> import sympy
    >>> _weight_text(sympy.Float(0.5)), _weight_text(sympy.Rational(1, 4)), _weight_text(sympy.Symbol("c"))
    ('0.5', '1/4', 'c')
    """
    if getattr(weight, "is_Float", False) or isinstance(weight, float):
        return f"{float(weight):.4g}"
    return str(weight)


def _expand_tensor(g, net, neuron, group):
    """A small tensor neuron drawn as the paper's Fig. 2: a product per pair, one weighted sum."""
    M, N = neuron.weights.shape
    total = group[neuron.name]
    g.nodes[total].update(text="$+$")
    rows, cols = neuron.args[:M], neuron.args[M:]
    # the paper's order: the f family above the f* family, the products row-major between
    for i, member in enumerate(rows):
        g.nodes[group[member]]["rank"] = (0, i)
    for j, member in enumerate(cols):
        g.nodes[group[member]]["rank"] = (1, j)
    for i in range(M):
        for j in range(N):
            product = (neuron.name, i, j)
            g.add_node(product, kind="neuron", text=r"$\times$", operator=True, rank=(i, j))
            g.add_edge(group[rows[i]], product, weight=None)
            g.add_edge(group[cols[j]], product, weight=None)
            g.add_edge(product, total, weight=neuron.weights.name(i, j))


def _layout(g):
    """Node positions: x by layer (outputs last), y by barycentre ordering."""
    depth = {}
    for node in nx.topological_sort(g):
        preds = list(g.predecessors(node))
        depth[node] = 0 if not preds else 1 + max(depth[p] for p in preds)
    last = max(depth.values()) if depth else 0
    for node in g.graph["outputs"]:
        depth[node] = max(last, 1)
    columns = {}
    for node in g.nodes:  # creation order
        columns.setdefault(depth[node], []).append(node)
    ypos = {}
    def ranked(nodes):  # a column laid out in a fixed order (an expanded tensor neuron)
        return all("rank" in g.nodes[n] for n in nodes)

    for col in sorted(columns):
        nodes = columns[col]
        if ranked(nodes):
            nodes.sort(key=lambda n: g.nodes[n]["rank"])
        elif col > 0:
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
        if col > 0 and not ranked(nodes):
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


def _draw_node(ax, g, node, xy, fontsize):
    from matplotlib.patches import Circle

    kind, text = g.nodes[node]["kind"], g.nodes[node]["text"]
    x, y = xy
    if kind == "input":
        ax.text(x, y, text, ha="center", va="center", fontsize=fontsize + 2)
    elif kind == "neuron":
        face = "#f0f0f0" if g.nodes[node]["operator"] else "white"
        radius = _radius(g, node)
        ax.add_patch(Circle(xy, radius, facecolor=face, edgecolor="black", lw=1.2, zorder=3))
        ax.text(x, y, text, ha="center", va="center", fontsize=fontsize,
                zorder=4)
    elif kind == "unit":
        ax.add_patch(Circle(xy, 0.07, color="black", zorder=3))
        ax.text(x, y + 0.18, text, ha="center", va="bottom", fontsize=fontsize - 2)
    else:
        ax.add_patch(Circle(xy, 0.07, color="black", zorder=3))
        ax.text(x + 0.25, y, text, ha="left", va="center", fontsize=fontsize + 2)


def _radius(g, node):
    """Neurons drawn for a whole family (or a tensor) are larger circles."""
    text = g.nodes[node]["text"]
    return _RADIUS * (1.5 if ".." in text or "Sigma" in text else 1.0)


def _clearance(g, node):
    """How far (in data units) an arrow stops short of ``node``."""
    kind = g.nodes[node]["kind"]
    return _radius(g, node) + 0.02 if kind == "neuron" else {"input": 0.28, "unit": 0.1, "output": 0.1}[kind]


#: Bends tried, in order, for an edge whose straight line would cross another node
#: (the control point's offset from the midpoint, as a fraction of the edge's length).
_BENDS = (0.0, 0.18, -0.18, 0.3, -0.3, 0.45, -0.45)


def _control(p, q, bend):
    """The control point of the quadratic Bezier p -> q bent by ``bend`` (0: a straight line)."""
    (x0, y0), (x1, y1) = p, q
    return ((x0 + x1) / 2 + bend * (y1 - y0), (y0 + y1) / 2 - bend * (x1 - x0))


def _bezier(p, c, q, t):
    t = np.asarray(t, dtype=float)[..., None]
    p, c, q = (np.asarray(a, dtype=float) for a in (p, c, q))
    return ((1 - t) ** 2 * p + 2 * t * (1 - t) * c + t**2 * q).squeeze()


def _bend(g, pos, u, v):
    """The first bend of :data:`_BENDS` whose curve u -> v keeps clear of every other neuron.

    Only the neurons (circles) of the columns between u's and v's are
    obstacles: an edge that skips a layer bends around it, while the fans
    between neighbouring columns (Fig. 1) stay straight.
    """
    t = np.linspace(0.0, 1.0, 41)
    lo, hi = sorted((pos[u][0], pos[v][0]))
    others = [n for n in g.nodes if n not in (u, v) and g.nodes[n]["kind"] == "neuron"
              and lo + 1e-9 < pos[n][0] < hi - 1e-9]
    if not others:
        return 0.0
    centres = np.array([pos[n] for n in others])
    room = np.array([_clearance(g, n) + 0.06 for n in others])
    for bend in _BENDS:
        curve = _bezier(pos[u], _control(pos[u], pos[v], bend), pos[v], t)
        gaps = np.linalg.norm(curve[:, None, :] - centres[None, :, :], axis=2)
        if np.all(gaps > room[None, :]):
            return bend
    return 0.0


def _trimmed_curve(p, c, q, start, end):
    """The vertices of the Bezier p -> c -> q cut ``start`` after p and ``end`` before q.

    The piece of a quadratic Bezier between parameters ``a < b`` is again one,
    with the control point ``(1-a)(1-b) p + ((1-a) b + a (1-b)) c + a b q``.
    """
    t = np.linspace(0.0, 1.0, 401)
    curve = _bezier(p, c, q, t)
    a = t[np.argmax(np.linalg.norm(curve - np.asarray(p), axis=1) >= start)]
    b = t[::-1][np.argmax(np.linalg.norm(curve[::-1] - np.asarray(q), axis=1) >= end)]
    p, c, q = (np.asarray(x, dtype=float) for x in (p, c, q))
    middle = (1 - a) * (1 - b) * p + ((1 - a) * b + a * (1 - b)) * c + a * b * q
    return np.array([_bezier(p, c, q, a), middle, _bezier(p, c, q, b)])


def draw(network, path=None, *, ax=None, title=None, dpi=150, max_members=MAX_MEMBERS):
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
    max_members : int or None, default MAX_MEMBERS
        A family with more members is drawn as one node (``f_0..f_79``), and
        the products pairing two such families index by index as one node
        ``x_k``; ``None`` draws every member.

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
    from matplotlib.patches import FancyArrowPatch
    from matplotlib.path import Path

    net = _network_of(network)
    g = _display_graph(net, max_members)
    pos, height, last = _layout(g)
    fontsize = 11 if height <= 30 else 9
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    xlim, ylim = (min(xs) - 0.8, max(xs) + 1.2), (min(ys) - 0.8, max(ys) + 0.8)
    if ax is None:
        # one scale for every drawing (its circles and labels the same size in each picture), the
        # figure as wide and as tall as the network, so that no blank margin shrinks it when shown
        width, depth = _INCH * (xlim[1] - xlim[0]), _INCH * (ylim[1] - ylim[0])
        fig = Figure(figsize=(max(width, 3.0), depth + 0.4))
        ax = fig.add_axes((0.5 - width / max(width, 3.0) / 2, 0, width / max(width, 3.0),
                           depth / (depth + 0.4)))
    else:
        fig = ax.figure
    weights = {(u, v): w for u, v, w in g.edges(data="weight") if w is not None}
    weighted_out = Counter(u for u, _ in weights)
    for u, v in g.edges:
        bend = _bend(g, pos, u, v)
        curve = _trimmed_curve(pos[u], _control(pos[u], pos[v], bend), pos[v],
                               _clearance(g, u), _clearance(g, v))
        ax.add_patch(FancyArrowPatch(path=Path(curve, [Path.MOVETO, Path.CURVE3, Path.CURVE3]),
                                     arrowstyle="-|>", lw=0.8, color="black", mutation_scale=9,
                                     shrinkA=0, shrinkB=0, zorder=5))
        if (u, v) in weights:  # beside its tail's circle, where the link leaves it (on the link near an
            # input or a circle with several weighted links), so that it reads as that link's weight
            if weighted_out[u] == 1 and g.nodes[u]["kind"] == "neuron":
                (x, y), align = (pos[u][0] + _clearance(g, u) + 0.04, pos[u][1]), ("left", "center")
            else:  # just above the link, so that a sign does not run into its line
                x, y = _bezier(pos[u], _control(pos[u], pos[v], bend), pos[v], 0.3)
                y, align = y + 0.06, ("center", "bottom")
            ax.text(x, y, label(weights[(u, v)]), fontsize=fontsize - 1, ha=align[0], va=align[1],
                    color="#222222", zorder=6,
                    bbox=dict(boxstyle="round,pad=0.12", facecolor="white", edgecolor="none", alpha=0.9))
    for node, xy in pos.items():
        _draw_node(ax, g, node, xy, fontsize)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(_default_title(network, net) if title is None else title)
    if path is not None:
        save_figure(fig, path, dpi)
    return fig


from ._callable import make_callable  # noqa: E402
from .network import Network
from .errors import ParameterError
from .network.families import _member

make_callable(__name__, draw)  # funcnets.draw(net) is draw(net)
