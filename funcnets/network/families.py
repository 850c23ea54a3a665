"""Families of functions as single symbolic objects.

A family ``net.functions("f", m)`` is the functions f_0 .. f_{m-1}.  Written
out, a network that uses a whole family -- the sum ``sum_j alpha_j(s) f*_j(t)``
of Fig. 1 of Iglesias et al. (2004), the tensor product
``sum_ij P_ij f_i(s) f*_j(t)`` of its Fig. 2 -- has one term per member, and
every symbolic step would grow with the family.  Here the family stays one
object:

- :class:`Member` is ``f_i(x)`` with a symbolic index ``i``;
- a coefficient matrix is ``IndexedBase("P")[i, j]``;
- a sum over a family is a ``sympy.Sum`` over its index;
- :func:`family_sum` recognizes, from the graph alone (no sympy), a SUM
  neuron whose links are the products ``A_k(u) B_k(v)`` over all members of two
  families, in any order;
- :func:`expand` writes an indexed expression out member by member, exactly
  as :meth:`Network.expressions` does by default.

Examples
--------
>>> import funcnets as fn
>>> net = fn.models.tensor_product_surface(2, 2)
>>> net.equations(indexed=True)
[Eq(Sum(alpha_k(s)*f*_k(t), (k, 0, 2)), Sum(beta_k(t)*f_k(s), (k, 0, 2)))]
>>> expand(net.equations(indexed=True)[0]) == net.equations()[0]
True
"""

import abc
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import sympy

from .mathtext import latex_head

__all__ = ["MAX_TENSOR_SIZE", "MAX_WRITTEN_SIZE", "check_tensor_shape", "Member", "FamilySum", "SeparableSum", "FamilyIndex", "TensorWeights", "FamilyRelations",
           "family_sum", "family_sums", "family_separable", "member_kinds", "tensor_sides", "expand",
           "member_name", "tensor_sum"]


def member_name(family, index):
    """The name of member ``index`` of ``family`` (as ``net.functions`` names it).

    >>> member_name("f*", 3)
    'f*_3'
    """
    return f"{family}_{index}"


class Member(sympy.Function):
    """``f_i(x)``: member ``i`` of the family ``f`` applied to ``x``; ``i`` may be symbolic.

    The arguments are ``(Symbol(family), index, *args)``.

    >>> i, s = sympy.symbols("i s")
    >>> m = Member(sympy.Symbol("f"), i, s)
    >>> m, m.subs(i, 2).expand_member()
    (f_i(s), f_2(s))
    """

    @classmethod
    def eval(cls, family, index, *args):
        """Leave the member unevaluated (:func:`expand` writes a concrete member out)."""
        return None

    @property
    def family(self):
        return self.args[0].name

    @property
    def index(self):
        return self.args[1]

    @property
    def arguments(self):
        return self.args[2:]

    def expand_member(self):
        """``f_2(x)`` as the plain applied function of that member (the index must be a number)."""
        if not self.index.is_Integer:
            return self
        return sympy.Function(member_name(self.family, int(self.index)))(*self.arguments)

    def _sympystr(self, printer):
        args = ", ".join(printer._print(a) for a in self.arguments)
        return f"{self.family}_{printer._print(self.index)}({args})"

    def _latex(self, printer):  # alpha_k(s) as \alpha_{k}, f*_k(t) as f^{*}_{k}
        args = ", ".join(printer._print(a) for a in self.arguments)
        return f"{latex_head(self.family)}_{{{printer._print(self.index)}}}\\left({args}\\right)"


class FamilyRelations(Sequence):
    """Relations over the members of families, written out one at a time when read.

    A sequence of sympy relations (what a written-out tuple would hold, and
    equal to it) that also states them at family level: :attr:`indexed`,
    and :attr:`functions`, the names of the functions they constrain, both
    without writing the relations out.  Subclasses implement ``__len__``,
    ``_relation(i)`` (the i-th relation, ``0 <= i < len``), ``functions``
    and ``indexed``; :class:`funcnets.simplify.aczel.DeltaConstraints` is one.
    """

    @abc.abstractmethod
    def _relation(self, i):
        """The relation at position ``i`` (``0 <= i < len(self)``)."""

    @property
    @abc.abstractmethod
    def functions(self):
        """The set of the names of the functions the relations apply."""

    @property
    @abc.abstractmethod
    def indexed(self):
        """The relations at family level (one sympy relation with symbolic indices)."""

    def __getitem__(self, item):
        if isinstance(item, slice):
            return [self._relation(i) for i in range(*item.indices(len(self)))]
        n = len(self)
        if not -n <= item < n:
            raise IndexError(f"relation {item} of {n}")
        return self._relation(item % n)

    def __eq__(self, other):
        if isinstance(other, (tuple, list, Sequence)) and not isinstance(other, str):
            return len(other) == len(self) and all(a == b for a, b in zip(self, other))
        return NotImplemented

    __hash__ = None


#: Most members (M x N) of one tensor neuron: checked before it is built or read from a file.
MAX_TENSOR_SIZE = 10**6
#: Most members of a tensor neuron written out term by term (larger ones stay indexed).
MAX_WRITTEN_SIZE = 4096


def check_tensor_shape(shape, where):
    """``shape`` (M, N) if ``M * N`` is within :data:`MAX_TENSOR_SIZE`, else a message naming ``where``.

    Returns None when the shape is fine, the message otherwise (the caller raises
    its own error class).
    """
    M, N = shape
    if M * N > MAX_TENSOR_SIZE:
        return (f"{where} declares {M} x {N} = {M * N} members; funcnets builds at most "
                f"{MAX_TENSOR_SIZE} (e.g. 1000 x 1000).")
    return None


@lru_cache(maxsize=64)
def _tensor_names(prefix, M, N):
    """``(f"{prefix}_{i}_{j}" for i < M, j < N)`` row-major, built by joining each row's stem to the
    column numbers: one formatting a row, not one a name (the 247 x 280 names of a DEM fit in 10 ms, not 23)."""
    columns = [str(j) for j in range(N)]
    return tuple([stem + j for stem in [f"{prefix}_{i}_" for i in range(M)] for j in columns])


@dataclass(frozen=True)
class TensorWeights:
    """The ``M x N`` unknown constants ``{prefix}_{i}_{j}`` of a tensor neuron, named lazily.

    >>> w = TensorWeights("P", (2, 3))
    >>> w.names[:4], w.name(1, 2)
    (('P_0_0', 'P_0_1', 'P_0_2', 'P_1_0'), 'P_1_2')
    """

    prefix: str
    shape: tuple

    def name(self, i, j):
        return f"{self.prefix}_{i}_{j}"

    @property
    def names(self):
        """All names, row-major (``P_0_0, P_0_1, ...``); one tuple per prefix and shape, shared."""
        return _tensor_names(self.prefix, *self.shape)

    @property
    def size(self):
        return self.shape[0] * self.shape[1]


@dataclass(frozen=True)
class FamilySum:
    """A SUM neuron equal to ``sum_k A_k(u) B_k(v)`` over all members of the families A and B.

    ``factors`` holds ``((A, u), (B, v))`` in a canonical order (by family
    name); ``size`` is the families' common size.
    """

    neuron: str
    factors: tuple
    size: int

    def indexed(self, index):
        """``Sum(A_k(u) B_k(v), (k, 0, size - 1))`` with ``index`` as k (units as symbols)."""
        body = sympy.Mul(*(Member(sympy.Symbol(fam), index, sympy.Symbol(unit)) for fam, unit in self.factors))
        return sympy.Sum(body, (index, 0, self.size - 1))


class FamilyIndex:
    """What a network's builder records about its families, one neuron at a time.

    Recognizing a sum over a family (:func:`family_sum`) or the families of a
    tensor neuron (:func:`tensor_sides`) reads each member once, when its
    neuron is made; afterwards the questions cost the same for a family of 4
    or of 400 members.  :class:`funcnets.Network` keeps one index and feeds it
    every function and neuron it declares.

    Attributes
    ----------
    members : dict
        Family -> names of its member functions, in order.
    applied : dict
        Neuron applying one member -> ``(family, index, argument unit)``.
    pairs : dict
        Unweighted PRODUCT of two members of distinct families with the same
        index -> ``(((family, unit), (family, unit)) by family name, index)``.
    products : dict
        Unweighted PRODUCT of two members of distinct families, any indices ->
        ``(((family, unit), (family, unit)) by family name, (index, index))``.
    sums : dict
        Unweighted SUM whose links are such products of one pair of families,
        each index once -> ``(pair, number of links, smallest index, largest index)``.
    separable : dict
        SUM with a distinct unknown constant on every link, whose links are
        products of one pair of families, each pair of indices once ->
        ``(pair, number of links, (largest index, largest index), prefix)``;
        ``prefix`` is ``c`` when the constant of ``(i, j)`` is ``c_i_j``, else None.
    tensors : dict
        TENSOR neuron whose rows and columns are each the members of one family
        on one unit, in index order -> ``((row family, unit), (column family, unit))``.
    """

    __slots__ = ("members", "member_of", "applied", "pairs", "products", "sums", "separable",
                 "tensors")

    def __init__(self):
        self.members, self.member_of, self.applied = {}, {}, {}
        self.pairs, self.products, self.sums, self.separable, self.tensors = {}, {}, {}, {}, {}

    def copy(self):
        new = FamilyIndex()
        new.members = {k: list(v) for k, v in self.members.items()}
        new.member_of = dict(self.member_of)
        new.applied, new.pairs, new.products = dict(self.applied), dict(self.pairs), dict(self.products)
        new.sums, new.separable, new.tensors = dict(self.sums), dict(self.separable), dict(self.tensors)
        return new

    def size(self, family):
        """The number of members of ``family`` (0 for a name that is no family)."""
        return len(self.members.get(family, ()))

    def add_function(self, func):
        if func.family is not None:
            self.members.setdefault(func.family, []).append(func.name)
            if func.name == member_name(func.family, func.index):
                self.member_of[func.name] = (func.family, func.index)

    def add_neuron(self, neuron):
        func = neuron.function
        if not func.is_operator:
            member = self.member_of.get(func.name)  # (an inverse's name is no member's)
            if member is not None and len(neuron.args) == 1:
                self.applied[neuron.name] = (*member, neuron.args[0])
        elif func.name == "x":
            self._add_pair(neuron)
        elif func.name == "+":
            self._add_sum(neuron)

    def _add_pair(self, neuron):
        args = neuron.args
        if len(args) != 2:
            return
        first, second = self.applied.get(args[0]), self.applied.get(args[1])
        if first is None or second is None or first[0] == second[0]:
            return
        if second[0] < first[0]:  # by family name (distinct)
            first, second = second, first
        pair = ((first[0], first[2]), (second[0], second[2]))
        self.products[neuron.name] = (pair, (first[1], second[1]))
        if first[1] == second[1]:
            self.pairs[neuron.name] = (pair, first[1])

    def _add_sum(self, neuron):
        if neuron.weights is not None and any(w != 1 for w in neuron.weights):
            self._add_separable(neuron)
            return
        terms = [self.pairs.get(a) for a in neuron.args]
        if None in terms or len({pair for pair, _ in terms}) != 1:
            return
        indices = {index for _, index in terms}
        if len(indices) != len(terms):
            return
        self.sums[neuron.name] = (terms[0][0], len(terms), min(indices), max(indices))

    def _add_separable(self, neuron):
        weights = neuron.weights
        if not all(isinstance(w, sympy.Symbol) for w in weights) or len(set(weights)) != len(weights):
            return
        terms = [self.products.get(a) for a in neuron.args]
        if None in terms or len({pair for pair, _ in terms}) != 1:
            return
        indices = [ij for _, ij in terms]
        if len(set(indices)) != len(indices):
            return
        largest = (max(i for i, _ in indices), max(j for _, j in indices))
        self.separable[neuron.name] = (terms[0][0], len(terms), largest, _prefix(weights, indices))

    def add_tensor(self, neuron):
        M = neuron.weights.shape[0]
        sides = []
        for units in (neuron.args[:M], neuron.args[M:]):
            members = [self.applied.get(u) for u in units]
            if None in members or len({(f, a) for f, _, a in members}) != 1:
                return
            if [i for _, i, _ in members] != list(range(len(units))):
                return
            sides.append((members[0][0], members[0][2]))
        self.tensors[neuron.name] = tuple(sides)


def _prefix(weights, indices):
    """``c`` when every weight is the constant ``c_i_j`` of its indices ``(i, j)``, else None."""
    suffix = "_{}_{}".format(*indices[0])
    first = weights[0].name
    if not first.endswith(suffix) or len(first) == len(suffix):
        return None
    prefix = first[: -len(suffix)]
    if any(w.name != f"{prefix}_{i}_{j}" for w, (i, j) in zip(weights, indices)):
        return None
    return prefix


@dataclass(frozen=True)
class SeparableSum:
    """A SUM neuron equal to ``sum_ij c_ij A_i(u) B_j(v)`` over all members of two families.

    ``factors`` is ``((A, u), (B, v))`` by family name, ``shape`` the sizes
    of A and B, ``prefix`` the stem ``c`` of the constants ``c_i_j`` (None
    when they are named otherwise).
    """

    neuron: str
    factors: tuple
    shape: tuple
    prefix: object = None

    def indexed(self, indices, arguments):
        """``Sum(c[i, j] A_i(u) B_j(v), (i, 0, M - 1), (j, 0, N - 1))`` (needs a ``prefix``).

        ``indices`` are the symbols i, j; ``arguments`` maps each unit to its
        sympy expression.

        >>> i, j, x, y = sympy.symbols("i j x y")
        >>> SeparableSum("n", (("phi", "x"), ("psi", "y")), (2, 3), "c").indexed((i, j), {"x": x, "y": y})
        Sum(phi_i(x)*psi_j(y)*c[i, j], (i, 0, 1), (j, 0, 2))
        """
        (fa, ua), (fb, ub) = self.factors
        i, j = indices
        body = (sympy.IndexedBase(self.prefix)[i, j] * Member(sympy.Symbol(fa), i, arguments[ua])
                * Member(sympy.Symbol(fb), j, arguments[ub]))
        return sympy.Sum(body, (i, 0, self.shape[0] - 1), (j, 0, self.shape[1] - 1))


def family_separable(net, name):
    """The :class:`SeparableSum` that the neuron ``name`` computes, or None.

    Structural, as :func:`family_sum`: a SUM whose every link carries its own
    unknown constant and is an unweighted PRODUCT ``A_i(u) B_j(v)`` of members
    of two families, every pair ``(i, j)`` exactly once.

    >>> import funcnets as fn
    >>> net = fn.models.separable(2, 1)
    >>> family_separable(net, net.outputs["z"][0])
    SeparableSum(neuron='+#0', factors=(('phi', 'x'), ('psi', 'y')), shape=(3, 2), prefix='c')
    """
    index = net._family_index
    found = index.separable.get(name)
    if found is None:
        return None
    pair, count, largest = found[:3]
    shape = tuple(index.size(fam) for fam, _ in pair)
    if count != shape[0] * shape[1] or largest != (shape[0] - 1, shape[1] - 1):
        return None
    return SeparableSum(name, pair, shape, found[3])


def member_kinds(net, family):
    """The kinds of the members of ``family``: a set of "unknown", "given", "concrete".

    >>> import funcnets as fn
    >>> member_kinds(fn.models.tensor_product_surface(1, 1), "f*")
    {'given'}
    """
    functions = net._functions
    return {"unknown" if f.is_unknown else "given" if f.is_given else "concrete"
            for f in (functions[name] for name in net._family_index.members[family])}


def _member(net, name):
    """``(family, index, argument unit)`` of a neuron applying one family member, else None."""
    return net._family_index.applied.get(name)


def family_sum(net, name):
    """The :class:`FamilySum` that the neuron ``name`` computes, or None.

    Structural (reads what the builder recorded, builds no sympy, costs the
    same for any family size): the neuron is an unweighted SUM whose every
    link is an unweighted PRODUCT of two members ``A_k(u), B_k(v)`` with the
    same index k, every k of the two families (of equal size) exactly once.
    """
    index = net._family_index
    found = index.sums.get(name)
    if found is None:
        return None
    pair, size, low, high = found
    if (low, high) != (0, size - 1) or any(index.size(fam) != size for fam, _ in pair):
        return None
    return FamilySum(name, pair, size)


def tensor_sides(net, name):
    """``((row family, unit), (column family, unit))`` of the tensor neuron ``name`` when its
    rows and columns are whole families in index order, each on one unit; else None."""
    index = net._family_index
    sides = index.tensors.get(name)
    if sides is None:
        return None
    shape = net._neurons[name].weights.shape
    if any(index.size(fam) != n for (fam, _), n in zip(sides, shape)):
        return None
    return sides


def family_sums(net):
    """``{neuron: FamilySum}`` for every SUM neuron of ``net`` that sums over whole families."""
    out = {}
    for name in net._family_index.sums:
        found = family_sum(net, name)
        if found is not None:
            out[name] = found
    return out


@lru_cache(maxsize=256)
def tensor_sum(prefix, rows, s, cols, t, i, j):
    """``Sum(P[i, j] * rows_i(s) * cols_j(t), (i, 0, M - 1), (j, 0, N - 1))``.

    ``rows`` and ``cols`` are ``(family, size)`` pairs; ``s`` and ``t`` sympy
    expressions of the arguments.  Made once per arguments (sympy expressions
    are immutable): the simplifier's Fig. 2 (its step's result) and the
    learner's model (``expressions(indexed="tensors")`` of that network) ask
    for the same sum.
    """
    (fr, M), (fc, N) = rows, cols
    P = sympy.IndexedBase(prefix)
    body = P[i, j] * Member(sympy.Symbol(fr), i, s) * Member(sympy.Symbol(fc), j, t)
    return sympy.Sum(body, (i, 0, M - 1), (j, 0, N - 1))


def _written_sum(total):
    """A Sum as the plain sum of its terms, one per index value (nothing else is expanded)."""
    indices = [limit[0] for limit in total.limits]
    ranges = [range(int(limit[1]), int(limit[2]) + 1) for limit in total.limits]
    return sympy.Add(*(total.function.xreplace(dict(zip(indices, map(sympy.Integer, values))))
                       for values in itertools.product(*ranges)))


def expand(expr):
    """``expr`` written out member by member: sums done, ``P[i, j]`` as the constant ``P_i_j``.

    The result equals what :meth:`Network.expressions` and
    :meth:`Network.equations` return by default.
    """
    if isinstance(expr, sympy.Equality):
        return sympy.Eq(expand(expr.lhs), expand(expr.rhs), evaluate=False)
    if isinstance(expr, sympy.Lambda):
        return sympy.Lambda(expr.variables, expand(expr.expr))
    done = expr.replace(lambda e: isinstance(e, sympy.Sum), _written_sum) if expr.has(sympy.Sum) else expr
    return done.replace(
        lambda e: isinstance(e, (Member, sympy.Indexed)),
        lambda e: e.expand_member() if isinstance(e, Member)
        else sympy.Symbol("_".join([e.base.label.name, *map(str, e.indices)])),
    )
