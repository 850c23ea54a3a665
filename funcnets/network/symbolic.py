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

from .families import family_sum, tensor_sides, tensor_sum

__all__ = ["unit_expression", "expressions", "equations"]


class _Values:
    """The expression of each unit, computed on demand (only what is asked for is built).

    ``indexed``: False writes every family out; True keeps sums over whole
    families and tensor neurons as ``sympy.Sum``; ``"tensors"`` keeps only the
    tensor neurons indexed (what the theorems' matchers read).
    """

    def __init__(self, net, indexed=False):
        self.net, self.indexed, self.cache, self.plans = net, indexed, {}, {}
        taken = set(net._inputs) | {c for c in net._constants if isinstance(c, str)}
        self.k, self.i, self.j = (sympy.Symbol(_fresh(base, taken)) for base in ("k", "i", "j"))

    def __getitem__(self, name):
        # an explicit stack, not recursion: deep networks must not hit the recursion limit
        stack = [name]
        while stack:
            node = stack[-1]
            if node in self.cache:
                stack.pop()
                continue
            kind, deps, build = self._plan(node)
            missing = [d for d in deps if d not in self.cache]
            if missing:
                stack.extend(missing)
                continue
            self.cache[node] = build(*(self.cache[d] for d in deps))
            stack.pop()
        return self.cache[name]

    def _plan(self, name):
        """``(kind, dependencies, build)``: what the value of ``name`` is made from, and how."""
        if name in self.plans:
            return self.plans[name]
        net = self.net
        kind = net._kinds[name]
        if kind == "input":
            plan = (kind, (), lambda: sympy.Symbol(name))
        elif kind != "neuron":
            plan = (kind, (net._links[name][0],), lambda v: v)
        else:
            plan = self._neuron_plan(net._neurons[name])
        self.plans[name] = plan
        return plan

    def _neuron_plan(self, neuron):
        func = neuron.function
        if func.is_operator and func.name == "tensor" and self.indexed:
            found = _tensor_sides(self.net, neuron)
            if found is not None:
                (fr, s), (fc, t) = found
                M, N = neuron.weights.shape
                prefix = neuron.weights.prefix
                return ("neuron", (s, t),
                        lambda sv, tv: tensor_sum(prefix, (fr, M), sv, (fc, N), tv, self.i, self.j))
        if func.is_operator and func.name == "+" and self.indexed is True:
            found = family_sum(self.net, neuron.name)
            if found is not None:
                units = [u for _, u in found.factors]
                return ("neuron", tuple(units), lambda *v: found.indexed(self.k).xreplace(
                    {sympy.Symbol(u): value for u, value in zip(units, v)}))
        if func.is_operator:
            return ("neuron", neuron.args, lambda *a: func.apply(*a, weights=neuron.weights))
        return ("neuron", neuron.args, lambda *a: func.apply(*a))


def _tensor_sides(net, neuron):
    """``((row family, unit), (column family, unit))`` when the rows and columns of a tensor
    neuron are whole families in index order, each on one unit; else None."""
    return tensor_sides(net, neuron.name)


def _fresh(base, taken):
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}{k}"
    return name


def unit_expression(net, name, indexed=False):
    """The sympy expression of unit ``name`` of ``net``."""
    return _Values(net, indexed)[name]


def expressions(net, indexed=False):
    """``{output: [expression of each link into it]}``, in the network's own names."""
    net.validate()
    values = _Values(net, indexed)
    return {out: [values[s] for s in net._links[out]] for out in net.output_names}


def equations(net, indexed=False):
    """The functional equations coincident links impose, as a list of ``sympy.Eq``.

    One equation ``Eq(first link, k-th link)`` for every link after the first
    into a storing unit or output, units in creation order.  Trivial
    equations (both sides identical) are kept out.  Only the coincident
    units' expressions are built.
    """
    net.validate(need_output=False)
    values = _Values(net, indexed)
    eqs = []
    for name, sources in net._links.items():
        if len(sources) < 2:
            continue
        first = values[sources[0]]
        for other in sources[1:]:
            if first != values[other]:
                eqs.append(sympy.Eq(first, values[other], evaluate=False))
    return eqs
