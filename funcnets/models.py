"""Prebuilt functional networks, each built with the public API.

Every function here returns a fresh :class:`~funcnets.Network`; its docstring
gives the functional equation the network states.

Examples
--------
>>> import funcnets as fn
>>> fn.models.additive(2).expressions()
{'z': [f_1(x_1) + f_2(x_2)]}
>>> sorted(fn.models.MODELS)
['additive', 'associative', 'generalized_associative', 'parametric_curve', 'rational_curve', 'rational_surface', 'separable', 'tensor_product_surface']
"""

from ._validation import check_int
from .network import PRODUCT, SUM, Network

__all__ = [
    "tensor_product_surface",
    "parametric_curve",
    "rational_surface",
    "rational_curve",
    "associative",
    "generalized_associative",
    "additive",
    "separable",
    "MODELS",
]


def tensor_product_surface(m, n):
    """Fig. 1 of Iglesias et al. (2004): surfaces whose isoparametric curves lie in given spans.

    The network states the paper's eq. (4)::

        P(s, t) = sum_{j=0}^{n} alpha_j(s) f*_j(t) = sum_{i=0}^{m} beta_i(t) f_i(s)

    with the families f_0..f_m (of s) and f*_0..f*_n (of t) given and the
    alpha_j, beta_i unknown.  :func:`funcnets.simplify` turns it into Fig. 2,
    the tensor product ``sum_ij P_ij f_i(s) f*_j(t)`` (the paper's Theorem 1).

    Parameters
    ----------
    m, n : int >= 0
        The families have m + 1 and n + 1 members.

    Examples
    --------
    >>> import funcnets as fn
    >>> net = fn.models.tensor_product_surface(5, 5)
    >>> len(net.neurons), net.output_names
    (38, ('P',))
    """
    m = check_int(m, "m", "tensor_product_surface", minimum=0)
    n = check_int(n, "n", "tensor_product_surface", minimum=0)
    net = Network(f"tensor_product_surface({m}, {n})")
    s, t = net.inputs("s", "t")
    f = net.functions("f", m + 1, known=True)
    fstar = net.functions("f*", n + 1, known=True)
    alpha = net.functions("alpha", n + 1)
    beta = net.functions("beta", m + 1)
    left = [net.neuron(PRODUCT, net.neuron(alpha[j], s), net.neuron(fstar[j], t)) for j in range(n + 1)]
    right = [net.neuron(PRODUCT, net.neuron(beta[i], t), net.neuron(f[i], s)) for i in range(m + 1)]
    net.output("P", net.neuron(SUM, *left), net.neuron(SUM, *right))
    return net


def parametric_curve(m):
    """A curve whose coordinates lie in a given span: the one-parameter case of Fig. 2.

    The network states ::

        x(s) = sum_{i=0}^{m} P_i f_i(s)

    with the family f_0..f_m given and the constants ``P_0..P_m`` unknown.
    With B-spline bases for ``f`` the ``P_i`` are the control polygon of a
    B-spline curve (:func:`funcnets.surface.fit_curve`); an output ``x`` of
    shape ``(n, d)`` learns the ``d`` coordinates in one solve.

    Parameters
    ----------
    m : int >= 0
        The family has m + 1 members.

    Examples
    --------
    >>> import funcnets as fn
    >>> fn.models.parametric_curve(2).expressions()
    {'x': [P_0*f_0(s) + P_1*f_1(s) + P_2*f_2(s)]}
    """
    m = check_int(m, "m", "parametric_curve", minimum=0)
    net = Network(f"parametric_curve({m})")
    s = net.input("s")
    f = net.functions("f", m + 1, known=True)
    weights = [f"P_{i}" for i in range(m + 1)]
    net.output("x", net.neuron(SUM, *(net.neuron(fi, s) for fi in f), weights=weights))
    return net


def coordinate_names(d):
    """The inputs of a rational model's ``d`` point coordinates: ``x_1 .. x_d``."""
    return [f"x_{k}" for k in range(1, d + 1)]


def rational_surface(m, n, d=3):
    """A rational tensor-product surface (NURBS) as a network with implicit outputs.

    ``x = N(s, t) / W(s, t)`` with ``W = sum_ij w_ij f_i(s) f*_j(t)`` and, per
    coordinate ``k``, ``N_k = sum_ij Nk_ij f_i(s) f*_j(t)``, multiplied out::

        r_k = x_k W(s, t) - N_k(s, t) = 0,        k = 1 .. d

    linear in the unknown constants ``w_i_j`` (the weights) and ``Nk_i_j``
    (the homogeneous control points ``w_ij P_ij``), with the point's
    coordinates ``x_k`` as inputs and the residual outputs ``r_k`` observed as
    zero: a homogeneous system, whose scale (a common factor of ``w`` and
    ``N``) a gauge row fixes (:func:`funcnets.surface.rational` passes
    ``sum_ij w_ij = (m + 1)(n + 1)``).  The families ``f``, ``f*`` are given,
    as in Fig. 2; with all ``w_ij = 1`` it is Fig. 2 itself.

    Examples
    --------
    >>> import funcnets as fn
    >>> net = fn.models.rational_surface(1, 1, 1)
    >>> net.expressions(indexed=True)["r_1"][0]
    x_1*Sum(f_i(s)*f*_j(t)*w[i, j], (i, 0, 1), (j, 0, 1)) - Sum(f_i(s)*f*_j(t)*N1[i, j], (i, 0, 1), (j, 0, 1))
    """
    m = check_int(m, "m", "rational_surface", minimum=0)
    n = check_int(n, "n", "rational_surface", minimum=0)
    d = check_int(d, "d", "rational_surface", minimum=1, limit=3)
    net = Network(f"rational_surface({m}, {n}, {d})")
    s, t = net.inputs("s", "t")
    coords = [net.input(name) for name in coordinate_names(d)]
    rows = [net.neuron(fi, s) for fi in net.functions("f", m + 1, known=True)]
    cols = [net.neuron(fj, t) for fj in net.functions("f*", n + 1, known=True)]
    W = net.tensor(rows, cols, constants="w")
    for k, x in enumerate(coords, start=1):
        N = net.tensor(rows, cols, constants=f"N{k}")
        net.output(f"r_{k}", net.neuron(SUM, net.neuron(PRODUCT, x, W), N, weights=[1, -1]))
    return net


def rational_curve(m, d=2):
    """A rational curve (NURBS) as a network with implicit outputs: the one-parameter rational model.

    ``r_k = x_k sum_i w_i f_i(s) - sum_i Nk_i f_i(s) = 0`` for ``k = 1 .. d``
    (:func:`rational_surface` with one parameter).

    Examples
    --------
    >>> import funcnets as fn
    >>> fn.models.rational_curve(1, 1).expressions()
    {'r_1': [-N1_0*f_0(s) - N1_1*f_1(s) + x_1*(w_0*f_0(s) + w_1*f_1(s))]}
    """
    m = check_int(m, "m", "rational_curve", minimum=0)
    d = check_int(d, "d", "rational_curve", minimum=1)
    net = Network(f"rational_curve({m}, {d})")
    s = net.input("s")
    coords = [net.input(name) for name in coordinate_names(d)]
    f = [net.neuron(fi, s) for fi in net.functions("f", m + 1, known=True)]
    W = net.neuron(SUM, *f, weights=[f"w_{i}" for i in range(m + 1)])
    for k, x in enumerate(coords, start=1):
        N = net.neuron(SUM, *f, weights=[f"N{k}_{i}" for i in range(m + 1)])
        net.output(f"r_{k}", net.neuron(SUM, net.neuron(PRODUCT, x, W), N, weights=[1, -1]))
    return net


def associative():
    """The associativity equation ``F(F(x, y), w) = F(x, F(y, w))``.

    Inputs x, y, w; one unknown function F of two arguments; output u with
    two coincident links.  Its general continuous, cancellative solution is
    ``F(x, y) = f^-1(f(x) + f(y))`` (Aczel 1966, sec. 6.2).

    Examples
    --------
    >>> import funcnets as fn
    >>> fn.models.associative().equations()
    [Eq(F(F(x, y), w), F(x, F(y, w)))]
    """
    net = Network("associative")
    x, y, w = net.inputs("x", "y", "w")
    F = net.function("F", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, x, y), w), net.neuron(F, x, net.neuron(F, y, w)))
    return net


def generalized_associative():
    """Generalized associativity ``F(G(x, y), z) = K(x, N(y, z))``.

    Four unknown functions of two arguments; its general solution (Aczel,
    Belousov and Hosszu 1960) is ``F(x, y) = k^-1(f(x) + r(y))``,
    ``G(x, y) = f^-1(p(x) + q(y))``, ``K(x, y) = k^-1(p(x) + n(y))``,
    ``N(x, y) = n^-1(q(x) + r(y))``.

    Examples
    --------
    >>> import funcnets as fn
    >>> fn.models.generalized_associative().equations()
    [Eq(F(G(x, y), z), K(x, N(y, z)))]
    """
    net = Network("generalized_associative")
    x, y, z = net.inputs("x", "y", "z")
    F, G, K, N = (net.function(name, arity=2) for name in "FGKN")
    net.output("u", net.neuron(F, net.neuron(G, x, y), z), net.neuron(K, x, net.neuron(N, y, z)))
    return net


def additive(k):
    """The additive model ``z = f_1(x_1) + ... + f_k(x_k)``, the f_i unknown.

    Examples
    --------
    >>> import funcnets as fn
    >>> fn.models.additive(3).expressions()["z"]
    [f_1(x_1) + f_2(x_2) + f_3(x_3)]
    """
    k = check_int(k, "k", "additive", minimum=1)
    net = Network(f"additive({k})")
    xs = [net.input(f"x_{i}") for i in range(1, k + 1)]
    fs = [net.function(f"f_{i}") for i in range(1, k + 1)]
    net.output("z", net.neuron(SUM, *(net.neuron(f, x) for f, x in zip(fs, xs))))
    return net


def separable(m, n):
    """The separable model ``z = sum_{i=0}^{m} sum_{j=0}^{n} c_ij phi_i(x) psi_j(y)``.

    The families phi_0..phi_m and psi_0..psi_n are given (chosen at learning
    time); the constants ``c_i_j`` are unknown.  When both families are
    linearly independent the c_ij are unique.

    Examples
    --------
    >>> import funcnets as fn
    >>> net = fn.models.separable(1, 1)
    >>> net.constants
    ('c_0_0', 'c_0_1', 'c_1_0', 'c_1_1')
    """
    m = check_int(m, "m", "separable", minimum=0)
    n = check_int(n, "n", "separable", minimum=0)
    net = Network(f"separable({m}, {n})")
    x, y = net.inputs("x", "y")
    phi = net.functions("phi", m + 1, known=True)
    psi = net.functions("psi", n + 1, known=True)
    px = [net.neuron(p, x) for p in phi]
    py = [net.neuron(q, y) for q in psi]
    products = [net.neuron(PRODUCT, px[i], py[j]) for i in range(m + 1) for j in range(n + 1)]
    weights = [f"c_{i}_{j}" for i in range(m + 1) for j in range(n + 1)]
    net.output("z", net.neuron(SUM, *products, weights=weights))
    return net


MODELS = {
    "tensor_product_surface": tensor_product_surface,
    "parametric_curve": parametric_curve,
    "rational_surface": rational_surface,
    "rational_curve": rational_curve,
    "associative": associative,
    "generalized_associative": generalized_associative,
    "additive": additive,
    "separable": separable,
}
"""The prebuilt networks by name (what the CLI's ``MODEL[:args]`` refers to)."""
