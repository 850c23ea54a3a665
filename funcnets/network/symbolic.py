"""Stage 2 of the method: the sympy expressions and functional equations of a network.

Each unit's value is an expression in the input symbols: an input ``x`` is
``Symbol('x')``; a neuron is its function applied to the expressions of its
inputs (unknown and given functions as ``sympy.Function`` objects named as in
the network, concrete functions substituted, inverses named ``f^-1``); a
storing unit carries the expression of its first link.  Every further link
into a storing or output unit gives one equation ``Eq(first, other)``.

Examples
--------
Fig. 1 of Iglesias et al. (2004) with m = n = 1 gives their eq. (4):

>>> import funcnets as fn
>>> net = fn.models.tensor_product_surface(1, 1)
>>> net.equations()
[Eq(alpha_0(s)*f*_0(t) + alpha_1(s)*f*_1(t), beta_0(t)*f_0(s) + beta_1(t)*f_1(s))]
"""

import sympy

__all__ = ["unit_expression", "expressions", "equations"]


def _all_expressions(net):
    # Storing units may be linked from neurons made after them (connect), so
    # neurons depending on storing units are resolved in topological order.
    import networkx as nx

    cache = {}
    for name in nx.topological_sort(net._graph):
        kind = net._graph.nodes[name]["kind"]
        if kind == "input":
            cache[name] = sympy.Symbol(name)
        elif kind == "neuron":
            neuron = net._neurons[name]
            args = [cache[a] for a in neuron.args]
            if neuron.function.is_operator:
                cache[name] = neuron.function.apply(*args, weights=neuron.weights)
            else:
                cache[name] = neuron.function.apply(*args)
        else:
            cache[name] = cache[net._links[name][0]]
    return cache


def unit_expression(net, name):
    """The sympy expression of unit ``name`` of ``net``."""
    return _all_expressions(net)[name]


def expressions(net):
    """``{output: [expression of each link into it]}``, in the network's own names."""
    net.validate()
    cache = _all_expressions(net)
    return {out: [cache[s] for s in net._links[out]] for out in net.output_names}


def equations(net):
    """The functional equations coincident links impose, as a list of ``sympy.Eq``.

    One equation ``Eq(first link, k-th link)`` for every link after the first
    into a storing unit or output, units in creation order.  Trivial
    equations (both sides identical) are kept out.
    """
    net.validate(need_output=False)
    cache = _all_expressions(net)
    eqs = []
    for name, sources in net._links.items():
        first = cache[sources[0]]
        for other in sources[1:]:
            eq = sympy.Eq(first, cache[other], evaluate=False)
            if first != cache[other]:
                eqs.append(eq)
    return eqs
