"""Reading a coincident unit as the bilinear equation sum_k a_k(s) b_k(t) = sum_l c_l(s) d_l(t).

The paper's Theorem 1 (tensor products) and Aczel's Theorem 2 both start
from equations whose two sides are sums of products of one function of a
variable ``s`` and one function of a variable ``t``.  :func:`bilinear_site`
recognises that shape whatever the names, the sizes of the sums, the order of
the links or of the factors, and whatever ``s`` and ``t`` are (inputs or
expressions computed upstream from disjoint sets of inputs).

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify.matching import sites
>>> net = fn.models.tensor_product_surface(1, 2)
>>> site = next(sites(net))
>>> form = bilinear_site(net, site)
>>> form.s, form.t
(s, t)
>>> [len(side) for side in form.sides]
[3, 2]
>>> form.sides[0][0]
(alpha_0(s), f*_0(t))
"""

from dataclasses import dataclass

import sympy

from .matching import function_of, independent, input_position, product_pairs, sites

__all__ = ["BilinearForm", "bilinear_site", "bilinear_sites"]


@dataclass(frozen=True)
class BilinearForm:
    """The two sides of a bilinear equation, each a tuple of ``(a(s), b(t))`` pairs."""

    s: sympy.Expr
    t: sympy.Expr
    sides: tuple

    def unknown_sides(self, net):
        """For each side, which variable carries the unknown factors ('s', 't', 'both', 'none' or 'mixed')."""
        out = []
        for side in self.sides:
            kinds = set()
            for a, b in side:
                ua, ub = function_of(net, a).is_unknown, function_of(net, b).is_unknown
                kinds.add({(True, False): "s", (False, True): "t", (True, True): "both"}.get((ua, ub), "none"))
            out.append(kinds.pop() if len(kinds) == 1 else "mixed")
        return out


def bilinear_sites(net, orientation):
    """Yield ``(site, form)`` for every two-link output whose unknown factors sit as ``orientation``.

    ``orientation`` is a predicate on the sorted list of
    :meth:`BilinearForm.unknown_sides` (e.g. ``["s", "t"]``).
    """
    for site in sites(net, n_links=2):
        form = bilinear_site(net, site)
        if form is not None and orientation(sorted(form.unknown_sides(net))):
            yield site, form


def bilinear_site(net, site):
    """The :class:`BilinearForm` of a two-link ``site``, or None when it has another shape.

    Both links must be sums of products of two functions of one argument
    each, with exactly two distinct, independent arguments overall, every
    function a function of the network (not an inverse), and no unknown
    function applied to both arguments.
    """
    if len(site.links) != 2:
        return None
    parsed = [product_pairs(link) for link in site.links]
    if any(p is None for p in parsed):
        return None
    args = {arg for pairs in parsed for pair in pairs for _, arg in pair}
    if len(args) != 2:
        return None
    s, t = sorted(args, key=lambda a: (input_position(net, a), sympy.default_sort_key(a)))
    if not independent(s, t):
        return None
    sides, on = [], {}
    for pairs in parsed:
        side = []
        for (e1, a1), (e2, a2) in pairs:
            if a1 == a2:
                return None
            fs, ft = (e1, e2) if a1 == s else (e2, e1)
            for expr, var in ((fs, s), (ft, t)):
                fn = function_of(net, expr)
                if fn is None:
                    return None
                if fn.is_unknown and on.setdefault(fn.name, var) != var:
                    return None
            side.append((fs, ft))
        sides.append(tuple(side))
    return BilinearForm(s, t, tuple(sides))
