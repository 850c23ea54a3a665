"""The :class:`Network` builder: units, neurons and links of a functional network.

A functional network (Castillo 1998) has a layer of input units, layers of
neurons that carry neural functions, optional intermediate storing units, and
output units, joined by directed links.  Several links into one unit
("coincident outputs") say that the values they carry are equal: a functional
equation.

The builder wraps a :class:`networkx.DiGraph` and exposes read-only views of it.

Examples
--------
The associativity equation as a network:

>>> import funcnets as fn
>>> net = fn.Network("associativity")
>>> x, y, w = net.inputs("x", "y", "w")
>>> F = net.function("F", arity=2)
>>> left = net.neuron(F, net.neuron(F, x, y), w)
>>> right = net.neuron(F, x, net.neuron(F, y, w))
>>> u = net.output("u", left, right)
>>> net.equations()
[Eq(F(F(x, y), w), F(x, F(y, w)))]
>>> list(net.inputs)
['x', 'y', 'w']
>>> len(net.neurons), net.layers[0]
(4, ['x', 'y', 'w'])
"""

import difflib
import re
import warnings
from dataclasses import dataclass
from types import MappingProxyType

import networkx as nx
import sympy

from .._render import render
from ..errors import NetworkStructureError, UnusedInputWarning
from . import symbolic  # imported here, not on first use: a fresh process fits without compiling it
from .families import FamilyIndex, TensorWeights, check_tensor_shape
from .functions import (PRODUCT, SUM, TENSOR, InverseFunction, NeuralFunction, Operator, _as_lambda,
                        is_inverse_name)
from ._evaluate import evaluate
from .._io import atomic_write

__all__ = ["Network", "Unit", "Neuron"]

_NAME = re.compile(r"^[^\s,()#\[\]]+$")
#: A link weight's constant name: a letter or '_' first, no operators (so no number in quotes).
_CONSTANT_NAME = re.compile(r"^[^\W\d][^\s,()#\[\]+\-*/^=<>!&|~%@]*$")
_new = object.__new__


def _record(cls, **fields):
    """An instance of the frozen dataclass ``cls`` holding ``fields`` (all of them, already
    checked), made without its ``__init__``: the builder's hot path makes one per function,
    neuron and handle, and the frozen ``__init__`` costs several times a dict update."""
    obj = _new(cls)
    obj.__dict__.update(fields)
    return obj


def _neuron(name, function, args, weights):
    """``Neuron(name, function, args, weights)`` on the hot path (see :func:`_record`)."""
    obj = _new(Neuron)
    d = obj.__dict__
    d["name"], d["function"], d["args"], d["weights"] = name, function, args, weights
    return obj


def _unit(name, kind, network):
    """``Unit(name, kind, network)`` on the hot path (see :func:`_record`)."""
    obj = _new(Unit)
    d = obj.__dict__
    d["name"], d["kind"], d["network"] = name, kind, network
    return obj
_NEURON_NAME = re.compile(r"^[^\s,()\[\]]+$")


@dataclass(frozen=True, eq=False)
class Unit:
    """A handle on a unit of a network: an input, a neuron's output, a storing unit, an output.

    Handles are what :meth:`Network.input`, :meth:`Network.neuron`,
    :meth:`Network.unit` and :meth:`Network.output` return; pass them as the
    arguments of later neurons.
    """

    name: str
    kind: str
    network: object

    def __repr__(self):
        return f"<Unit {self.name!r} ({self.kind}) of network {self.network.name!r}>"


@dataclass(frozen=True)
class Neuron:
    """A neuron: a function applied to the units it is linked from.

    Attributes
    ----------
    name : str
        The neuron's name (also the name of its output unit).
    function : NeuralFunction, InverseFunction or Operator
    args : tuple of str
        Names of the units linked into the neuron, in argument order.
    weights : tuple, TensorWeights or None
        For :data:`funcnets.SUM` neurons, the weight of each link: a
        ``sympy.Symbol`` (an unknown constant) or a sympy number.  For
        :data:`funcnets.TENSOR` neurons, the :class:`TensorWeights` naming the
        ``M x N`` unknown constants.
    """

    name: str
    function: object
    args: tuple
    weights: tuple | None = None


class _BuilderView:
    """Call it to add to the network; read it as a sequence or mapping."""

    def __init__(self, add, items):
        self._add = add
        self._items = items

    def __call__(self, *args, **kwargs):
        return self._add(*args, **kwargs)

    def __iter__(self):
        return iter(self._items())

    def __len__(self):
        return len(self._items())

    def __contains__(self, name):
        return name in self._items()

    def __getitem__(self, key):
        return self._items()[key]

    def keys(self):
        return self._items().keys()

    def values(self):
        return self._items().values()

    def items(self):
        return self._items().items()

    def __repr__(self):
        return repr(list(self._items()))


class Network:
    """A functional network, built unit by unit.

    Parameters
    ----------
    name : str
        A name for the network, used in messages, pictures and files.

    Notes
    -----
    Builder methods: :meth:`input` / ``inputs(*names)``, :meth:`function` /
    ``functions(name, count)``, :meth:`neuron`, :meth:`unit`, :meth:`output`,
    :meth:`connect`.  ``net.inputs`` and ``net.functions`` are also read-only
    views when not called (``list(net.inputs)``, ``net.functions["F"]``).

    Inspection (read-only): :attr:`inputs`, :attr:`outputs`, :attr:`neurons`,
    :attr:`functions`, :attr:`units`, :attr:`links`, :attr:`layers`,
    :attr:`constants`.

    Stage 2 of the method: :meth:`expressions` and :meth:`equations` (in
    :mod:`funcnets.network.symbolic`); evaluation: :meth:`evaluate`; files:
    :meth:`to_json`, :meth:`from_json`.

    Examples
    --------
    >>> import funcnets as fn
    >>> net = fn.Network("additive")
    >>> x1, x2 = net.inputs("x1", "x2")
    >>> f1, f2 = net.function("f1"), net.function("f2")
    >>> z = net.output("z", net.neuron(fn.SUM, net.neuron(f1, x1), net.neuron(f2, x2)))
    >>> net.expressions()
    {'z': [f1(x1) + f2(x2)]}
    """

    def __init__(self, name="network"):
        if not isinstance(name, str) or not name:
            raise NetworkStructureError(
                f"The 'name' parameter of Network must be a non-empty str. Got {name!r} instead."
            )
        self.name = name
        self._kinds = {}  # unit -> 'input', 'neuron', 'unit' or 'output', in creation order
        self._edges = []  # (source, target, position) of every link, in creation order
        self._used = set()  # units that feed a neuron or a storing unit
        self._nx = None  # the networkx graph, built when asked for (see _graph)
        self._family_index = FamilyIndex()
        self._log = []  # one hashable record per builder call: the network's history (_key)
        self._uses = {}  # function name -> neurons applying it (or its inverse)
        self._unknown_used = [0, 0]  # unknown functions applied by some neuron: multivariate, all
        self._functions = {}
        self._neurons = {}
        self._links = {}  # storing / output unit -> list of source names
        self._inputs = []
        self._outputs = []
        self._constants = {}  # name -> None: an ordered set
        self._counts = {}
        self._warned = set()

    # ------------------------------------------------------------ the graph
    @property
    def _graph(self):
        """The network as a :class:`networkx.DiGraph` (nodes with ``kind``, edges with ``position``).

        Built on first use and kept up to date afterwards: building a network
        touches only plain dicts, and the graph algorithms (layers, cycles,
        evaluation order) get the graph when they need it.
        """
        if self._nx is None:
            g = nx.DiGraph()
            g.add_nodes_from((name, {"kind": kind}) for name, kind in self._kinds.items())
            g.add_edges_from((a, b, {"position": pos}) for a, b, pos in self._edges)
            self._nx = g
        return self._nx

    def _add_node(self, name, kind):
        self._kinds[name] = kind
        if self._nx is not None:
            self._nx.add_node(name, kind=kind)

    def _add_edge(self, source, target, position):
        self._edges.append((source, target, position))
        self._used.add(source)
        if self._nx is not None:
            self._nx.add_edge(source, target, position=position)

    def _key(self):
        """A hashable record of how the network was built; equal records mean equal networks.

        Two networks built by the same calls in the same order have equal
        keys (a copy has its original's key); :func:`funcnets.simplify` caches
        its results on it.  Its size is the number of builder calls, and it
        costs no more than a tuple of them.
        """
        return (self.name, tuple(self._log))

    def _note_use(self, function):
        base = function.function if function.is_inverse else function
        count = self._uses.get(base.name, 0)
        self._uses[base.name] = count + 1
        if count == 0 and base.is_unknown:
            self._unknown_used[1] += 1
            self._unknown_used[0] += base.arity >= 2

    def _unknown_counts(self):
        """``(unknown functions of two or more arguments, unknown functions)`` applied by neurons."""
        return tuple(self._unknown_used)

    # ----------------------------------------------------------------- names
    def _check_name(self, name, what):
        pattern = _NEURON_NAME if what == "neuron" else _NAME
        extra = "" if what == "neuron" else " or '#'"
        if not isinstance(name, str) or not pattern.match(name):
            raise NetworkStructureError(
                f"The name of a {what} must be a non-empty str without spaces, commas, "
                f"brackets{extra}. Got {name!r} instead."
            )
        if name in self._kinds:
            raise NetworkStructureError(
                f"The network '{self.name}' already has a unit named '{name}'. Choose another name."
            )

    def _suggest(self, name, pool):
        close = difflib.get_close_matches(str(name), list(pool), n=3)
        return f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""

    def _resolve(self, unit, role):
        """The node name of ``unit`` (a handle or a name), checked to belong here."""
        if isinstance(unit, Unit):
            if unit.network is not self:
                raise NetworkStructureError(
                    f"Unit '{unit.name}' belongs to network '{unit.network.name}', not to "
                    f"'{self.name}'. Build every unit of a network with that network's methods."
                )
            return unit.name
        if isinstance(unit, str):
            if unit not in self._kinds:
                raise NetworkStructureError(
                    f"The network '{self.name}' has no unit named '{unit}' to use as {role}."
                    + self._suggest(unit, self._kinds)
                )
            return unit
        raise NetworkStructureError(
            f"{role[0].upper()}{role[1:]} must be a unit of network '{self.name}' (what input(), "
            f"neuron(), unit() return, or its name). Got {type(unit).__name__} {unit!r} instead."
        )

    def _handle(self, name):
        return _unit(name, self._kinds[name], self)

    # --------------------------------------------------------------- builder
    def input(self, name):
        """Add an input unit and return its handle.

        >>> import funcnets as fn
        >>> fn.Network("n").input("s")
        <Unit 's' (input) of network 'n'>
        """
        self._check_name(name, "unit")
        self._add_node(name, "input")
        self._inputs.append(name)
        self._log.append(("input", name))
        return self._handle(name)

    def _add_inputs(self, *names):
        if not names:
            raise NetworkStructureError("inputs() needs at least one name, e.g. net.inputs('x', 'y').")
        handles = [self.input(n) for n in names]
        return handles[0] if len(handles) == 1 else handles

    @property
    def inputs(self):
        """Names of the input units; call ``net.inputs("x", "y")`` to add inputs."""
        return _BuilderView(self._add_inputs, lambda: tuple(self._inputs))

    def function(self, name, arity=1, known=None, *, _family=None, _index=None):
        """Declare a neural function and return it.

        Parameters
        ----------
        name : str
            Its name in equations.
        arity : int, default 1
            Number of arguments.
        known : None, True, sympy expression or sympy.Lambda, default None
            ``None``: unknown, learned from data.  ``True``: given; its
            concrete form is supplied at learning time (for example a basis
            function).  A sympy expression or Lambda: concrete.

        Examples
        --------
        >>> import sympy, funcnets as fn
        >>> net = fn.Network("n")
        >>> net.function("F", arity=2)
        <NeuralFunction F/2 unknown>
        >>> a = sympy.Symbol("a")
        >>> net.function("sq", known=sympy.Lambda(a, a**2))
        <NeuralFunction sq/1 = Lambda(a, a**2)>
        """
        if not isinstance(name, str) or not _NAME.match(name) or is_inverse_name(name):
            raise NetworkStructureError(
                f"The name of a function must be a non-empty str without spaces, commas, "
                f"brackets, '#' or a trailing '^-1'. Got {name!r} instead."
            )
        if name in self._functions:
            old = self._functions[name]
            raise NetworkStructureError(
                f"The network '{self.name}' already has a function named '{name}' (arity "
                f"{old.arity}). Reuse that function object, or choose another name."
            )
        if not isinstance(arity, int) or isinstance(arity, bool) or arity < 1:
            raise NetworkStructureError(
                f"The 'arity' parameter of function '{name}' must be an int >= 1. Got {arity!r} instead."
            )
        if known is not None and known is not True:
            known = _as_lambda(name, arity, known)
        concrete = None if known is None or known is True else (
            tuple(v.name for v in known.variables), sympy.srepr(known.expr))
        return self._declare(name, arity, known, _family, _index, concrete)

    def _declare(self, name, arity, known, family, index, concrete):
        """Register the checked function ``name``; ``concrete`` is its form's record (or None)."""
        func = _record(NeuralFunction, name=name, arity=arity, known=known, family=family,
                       index=index, network=self)
        self._functions[name] = func
        self._family_index.add_function(func)
        self._log.append(("function", name, arity, known is True, concrete, family, index))
        return func

    def _add_functions(self, name, count, arity=1, known=None):
        if not isinstance(name, str) or not _NAME.match(name):
            raise NetworkStructureError(
                f"The 'name' parameter of functions() must be a family name (a str without "
                f"spaces, commas, brackets or '#'). Got {name!r} instead."
            )
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise NetworkStructureError(
                f"The 'count' parameter of functions('{name}', ...) must be an int >= 1. "
                f"Got {count!r} instead."
            )
        first = self.function(f"{name}_0", arity, known, _family=name, _index=0)  # every check
        concrete = self._log[-1][4]
        out = [first]
        for i in range(1, count):
            member = f"{name}_{i}"
            if member in self._functions:  # its error message
                self.function(member, arity, known, _family=name, _index=i)
            out.append(self._declare(member, arity, first.known, name, i, concrete))
        return out

    @property
    def functions(self):
        """Mapping name -> NeuralFunction; call ``net.functions("f", 3)`` for a family f_0, f_1, f_2."""
        return _BuilderView(self._add_functions, lambda: MappingProxyType(self._functions))

    def families(self):
        """Families made with ``functions()``: ``{family: [member functions in order]}``."""
        functions = self._functions
        return {family: [functions[n] for n in names]
                for family, names in self._family_index.members.items()}

    def _check_function(self, function, via_tensor=False):
        if function is TENSOR and not via_tensor:
            raise NetworkStructureError(
                "Build tensor-product neurons with net.tensor(rows, cols, constants='P'); "
                "net.neuron(fn.TENSOR, ...) cannot say which units are rows and which columns."
            )
        if isinstance(function, Operator):
            return
        if isinstance(function, (NeuralFunction, InverseFunction)):
            base = function.function if isinstance(function, InverseFunction) else function
            if base.network is not self or self._functions.get(base.name) is not base:
                owner = base.network.name if base.network is not None else "no network"
                raise NetworkStructureError(
                    f"Function '{base.name}' belongs to {owner!r}, not to network '{self.name}'. "
                    f"Declare it with net.function('{base.name}', ...) on this network."
                )
            return
        raise NetworkStructureError(
            f"The function of a neuron must be a neural function of network '{self.name}' "
            f"(from net.function()), its .inverse, fn.SUM or fn.PRODUCT. Got {function!r} instead."
        )

    def _check_arity(self, function, n_args, name):
        if isinstance(function, Operator):
            if n_args < 1:
                raise NetworkStructureError(
                    f"Neuron '{name}' ({function!r}) needs at least one input link."
                )
            return
        if n_args != function.arity:
            raise NetworkStructureError(
                f"Function '{function.name}' was declared with arity {function.arity} but neuron "
                f"'{name}' links {n_args} unit(s) into it. Link exactly {function.arity}, or "
                f"declare another function for this neuron."
            )

    def _check_weights(self, function, weights, n_args, name):
        if weights is None:
            return None
        if not (isinstance(function, Operator) and function.name == "+"):
            raise NetworkStructureError(
                f"Neuron '{name}': only fn.SUM neurons take link weights; got weights for "
                f"{function!r}."
            )
        weights = tuple(weights)
        if len(weights) != n_args:
            raise NetworkStructureError(
                f"Neuron '{name}' has {n_args} input link(s) but {len(weights)} weight(s). "
                f"Give one weight per link."
            )
        out = []
        for w in weights:
            if isinstance(w, str) and (not _NAME.match(w) or not _CONSTANT_NAME.match(w)):
                raise NetworkStructureError(
                    f"Neuron '{name}': the weight name {w!r} is not a valid constant name: it must "
                    "start with a letter or '_' and hold no operators (give a number as a number, "
                    "2.5, not '2.5')."
                )
            if isinstance(w, (str, sympy.Symbol)):
                w = sympy.Symbol(w) if isinstance(w, str) else w
                if w.name in self._inputs:
                    raise NetworkStructureError(
                        f"Neuron '{name}': the weight {w.name!r} has the name of an input unit; "
                        f"choose another name for the unknown constant."
                    )
                out.append(w)
            else:
                try:
                    value = sympy.sympify(w)
                except (sympy.SympifyError, TypeError) as err:
                    raise NetworkStructureError(
                        f"Neuron '{name}': weight {w!r} is neither a constant name nor a number."
                    ) from err
                if not value.is_number:
                    raise NetworkStructureError(
                        f"Neuron '{name}': weight {w!r} is neither a constant name nor a number."
                    )
                if value.is_finite is False or value.has(sympy.nan):
                    raise NetworkStructureError(
                        f"Neuron '{name}': weight {w!r} is not a finite number."
                    )
                out.append(value)
        return tuple(out)

    def neuron(self, function, *units, weights=None, name=None, _tensor=False):
        """Add a neuron applying ``function`` to ``units``; return its output unit.

        Parameters
        ----------
        function : NeuralFunction, InverseFunction, fn.SUM or fn.PRODUCT
        *units : Unit or str
            The units linked into the neuron, in argument order.
        weights : sequence, optional
            For ``fn.SUM`` only: one weight per link, a constant name (an
            unknown constant, learned) or a number.
        name : str, optional
            Defaults to ``"<function>#<k>"``.

        Examples
        --------
        >>> import funcnets as fn
        >>> net = fn.Network("n")
        >>> a, b = net.inputs("a", "b")
        >>> net.neuron(fn.SUM, a, b, weights=["c", 2])
        <Unit '+#0' (neuron) of network 'n'>
        >>> net.expression("+#0")
        a*c + 2*b
        """
        plain = type(function) is NeuralFunction  # the common case, checked inline
        if not (plain and function.network is self and self._functions.get(function.name) is function):
            self._check_function(function, via_tensor=_tensor)
        fname = function.name
        kinds = self._kinds
        if name is None:
            counts = self._counts
            k = counts.get(fname, 0)
            name = f"{fname}#{k}"
            while name in kinds:
                k += 1
                name = f"{fname}#{k}"
            counts[fname] = k + 1
        else:
            self._check_name(name, "neuron")
        args = []
        for u in units:
            if type(u) is Unit and u.network is self:
                args.append(u.name)
            elif type(u) is str and u in kinds:
                args.append(u)
            else:
                args.append(self._resolve(u, f"an input of neuron '{name}'"))
        args = tuple(args)
        if not plain or len(args) != function.arity:
            self._check_arity(function, len(args), name)
        for a in args:
            if kinds[a] == "output":
                raise NetworkStructureError(
                    f"Neuron '{name}' links from output unit '{a}'. Outputs end the network; "
                    f"store the value in an intermediate unit with net.unit() instead."
                )
        if weights is not None:
            weights = self._check_weights(function, weights, len(args), name)
        kinds[name] = "neuron"
        edges, used = self._edges, self._used
        for pos, a in enumerate(args):
            edges.append((a, name, pos))
            used.add(a)
        if self._nx is not None:
            self._nx.add_node(name, kind="neuron")
            self._nx.add_edges_from((a, name, {"position": pos}) for pos, a in enumerate(args))
        neuron = self._neurons[name] = _neuron(name, function, args, weights)
        if weights is not None:
            for w in weights:
                if isinstance(w, sympy.Symbol):
                    self._constants.setdefault(w.name, None)
        if plain:  # (inline _note_use and FamilyIndex.add_neuron: the builder's hot path)
            fkey = fname
            uses = self._uses
            count = uses.get(fname, 0)
            uses[fname] = count + 1
            if count == 0 and function.known is None:
                self._unknown_used[1] += 1
                self._unknown_used[0] += function.arity >= 2
            member = self._family_index.member_of.get(fname)
            if member is not None and len(args) == 1:
                self._family_index.applied[name] = (*member, args[0])
        elif function.is_inverse:
            fkey = (function.function.name, "^-1")
            self._note_use(function)
        else:
            fkey = (fname,)
        if not (_tensor or plain):
            self._family_index.add_neuron(neuron)
        self._log.append(("neuron", name, fkey, args, None if weights is None else tuple(
            w.name if isinstance(w, sympy.Symbol) else (sympy.srepr(w),) for w in weights)))
        return _unit(name, "neuron", self)

    def tensor(self, rows, cols, constants="P", name=None):
        """Add a tensor-product neuron ``sum_ij P_ij rows[i] cols[j]``; return its output unit.

        This is Fig. 2 of Iglesias et al. (2004) as one neuron: the ``M x N``
        products of the row and column units, each weighted by an unknown
        constant ``{constants}_{i}_{j}``.  :func:`funcnets.simplify` builds it
        from Fig. 1; build it by hand to state a tensor-product model directly.

        Parameters
        ----------
        rows, cols : sequence of Unit or str
            The M row units and the N column units (e.g. neurons of the
            members f_0(s) .. f_{M-1}(s) and f*_0(t) .. f*_{N-1}(t)).
        constants : str, default "P"
            Prefix of the unknown constants.
        name : str, optional
            Defaults to ``"tensor#<k>"``.

        Examples
        --------
        >>> import funcnets as fn
        >>> net = fn.Network("fig2")
        >>> s, t = net.inputs("s", "t")
        >>> f, g = net.functions("f", 2, known=True), net.functions("g", 2, known=True)
        >>> rows = [net.neuron(fi, s) for fi in f]
        >>> cols = [net.neuron(gj, t) for gj in g]
        >>> net.output("z", net.tensor(rows, cols))
        <Unit 'z' (output) of network 'fig2'>
        >>> net.expressions()["z"][0]
        P_0_0*f_0(s)*g_0(t) + P_0_1*f_0(s)*g_1(t) + P_1_0*f_1(s)*g_0(t) + P_1_1*f_1(s)*g_1(t)
        >>> net.expressions(indexed=True)["z"][0]
        Sum(f_i(s)*g_j(t)*P[i, j], (i, 0, 1), (j, 0, 1))
        """
        rows, cols = list(rows), list(cols)
        if not rows or not cols:
            raise NetworkStructureError(
                f"A tensor neuron needs at least one row and one column unit. Got {len(rows)} "
                f"row(s) and {len(cols)} column(s)."
            )
        too_big = check_tensor_shape((len(rows), len(cols)), "A tensor neuron")
        if too_big:
            raise NetworkStructureError(too_big + " Fit a smaller tensor product.")
        if not isinstance(constants, str) or not _NAME.match(constants):
            raise NetworkStructureError(
                f"The 'constants' parameter of tensor must be a constant-name prefix (a str). "
                f"Got {constants!r} instead."
            )
        weights = TensorWeights(constants, (len(rows), len(cols)))
        names = [c for c in self._constants if isinstance(c, str)]
        names += [c.prefix for c in self._constants if isinstance(c, TensorWeights)]
        taken = set(self._inputs) | set(self._functions) | set(names)
        clash = [n for n in (weights.name(0, 0), weights.name(len(rows) - 1, len(cols) - 1)) if n in taken]
        clash += [c for c in names if c == constants or c.startswith(f"{constants}_")]
        if clash:
            raise NetworkStructureError(
                f"The constants '{constants}_i_j' of a tensor neuron would clash with the name "
                f"{clash[0]!r} of network '{self.name}'. Choose another prefix with constants=..."
            )
        handle = self.neuron(TENSOR, *rows, *cols, name=name, _tensor=True)
        neuron = self._neurons[handle.name]
        neuron = self._neurons[handle.name] = Neuron(neuron.name, TENSOR, neuron.args, weights)
        self._constants[weights] = None  # its M x N names are written out when asked for
        self._family_index.add_tensor(neuron)
        self._log.append(("tensor", handle.name, constants, weights.shape))
        return handle

    def _add_storing(self, name, units, kind):
        self._check_name(name, "unit")
        what = "output unit" if kind == "output" else "intermediate unit"
        if not units:
            hint = "net.output('z', u)" if kind == "output" else "net.unit('m', u)"
            raise NetworkStructureError(
                f"The {what} '{name}' has no link into it. Give the neuron outputs it "
                f"stores, e.g. {hint}."
            )
        sources = [self._resolve(u, f"a link into {what} '{name}'") for u in units]
        self._storing_node(name, kind)
        for s in sources:
            self._link(s, name)
        return self._handle(name)

    def _storing_node(self, name, kind):
        """Add the storing or output unit ``name``, without links yet."""
        self._add_node(name, kind)
        self._links[name] = []
        if kind == "output":
            self._outputs.append(name)
        self._log.append((kind, name))

    def _link(self, source, target):
        kind = self._kinds[source]
        if kind == "output":
            raise NetworkStructureError(
                f"The link {source!r} -> {target!r} starts at an output unit. Outputs end the "
                f"network; use an intermediate unit (net.unit) to reuse a value."
            )
        if source in self._links[target]:
            raise NetworkStructureError(
                f"Unit {source!r} is already linked into {target!r}; a second identical link "
                f"states nothing."
            )
        # the new link closes a cycle exactly when the target already reaches the source
        if target in self._used and nx.has_path(self._graph, target, source):
            graph = self._graph
            graph.add_edge(source, target)
            cycle = nx.find_cycle(graph, source)
            graph.remove_edge(source, target)
            path = " -> ".join([e[0] for e in cycle] + [cycle[0][0]])
            raise NetworkStructureError(
                f"Linking {source!r} into {target!r} would close the cycle {path}. "
                f"Information must flow one way, from inputs to outputs."
            )
        self._add_edge(source, target, len(self._links[target]))
        self._links[target].append(source)
        self._log.append(("link", source, target))

    def unit(self, name, *units):
        """Add an intermediate storing unit fed by ``units`` (more than one: coincident).

        Examples
        --------
        >>> import funcnets as fn
        >>> net = fn.Network("n")
        >>> x = net.input("x")
        >>> f, g = net.function("f"), net.function("g")
        >>> m = net.unit("m", net.neuron(f, x), net.neuron(g, x))
        >>> net.equations()
        [Eq(f(x), g(x))]
        """
        return self._add_storing(name, units, "unit")

    def output(self, name, *units):
        """Add an output unit fed by ``units`` (more than one: coincident outputs)."""
        return self._add_storing(name, units, "output")

    def connect(self, source, unit):
        """Add one more link from ``source`` into the storing or output ``unit``."""
        target = self._resolve(unit, "the target of a link")
        src = self._resolve(source, "the source of a link")
        kind = self._kinds[target]
        if kind == "input":
            raise NetworkStructureError(
                f"Cannot link {src!r} into input unit {target!r}: inputs receive data, not links. "
                f"Link into an intermediate unit (net.unit) or an output instead."
            )
        if kind == "neuron":
            raise NetworkStructureError(
                f"Cannot link {src!r} into neuron {target!r} after it was made; a neuron's "
                f"inputs are fixed by net.neuron(function, *units)."
            )
        self._link(src, target)
        return self._handle(target)

    # ------------------------------------------------------------ inspection
    @property
    def input_names(self):
        return tuple(self._inputs)

    @property
    def output_names(self):
        return tuple(self._outputs)

    @property
    def outputs(self):
        """Mapping output name -> tuple of the units linked into it."""
        return MappingProxyType({n: tuple(self._links[n]) for n in self.output_names})

    @property
    def units(self):
        """Mapping intermediate storing unit name -> tuple of the units linked into it."""
        return MappingProxyType(
            {n: tuple(l) for n, l in self._links.items() if self._kinds[n] == "unit"}
        )

    @property
    def neurons(self):
        """Mapping neuron name -> :class:`Neuron`, in creation order."""
        return MappingProxyType(dict(self._neurons))

    @property
    def neural_functions(self):
        """Mapping function name -> :class:`NeuralFunction` (same as reading ``net.functions``)."""
        return MappingProxyType(self._functions)

    @property
    def constants(self):
        """Names of the unknown constants (link weights), in order of first use."""
        if len(self._constants) == 1:  # one tensor's names (Fig. 2): its shared tuple, not a copy
            (only,) = self._constants
            if isinstance(only, TensorWeights):
                return only.names
        out = []
        for c in self._constants:
            if isinstance(c, TensorWeights):
                out.extend(c.names)
            else:
                out.append(c)
        return tuple(out)

    @property
    def links(self):
        """All links as ``(source, target)`` pairs, in creation order of their targets."""
        out = []
        for node in self._kinds:
            if node in self._neurons:
                out += [(a, node) for a in self._neurons[node].args]
            elif node in self._links:
                out += [(s, node) for s in self._links[node]]
        return tuple(out)

    @property
    def layers(self):
        """The units and neurons by topological generation, inputs first."""
        order = {name: k for k, name in enumerate(self._kinds)}  # creation order
        return [sorted(g, key=order.__getitem__) for g in nx.topological_generations(self._graph)]

    def kind(self, name):
        """The kind of node ``name``: 'input', 'neuron', 'unit' or 'output'."""
        return self._kinds[self._resolve(name, "a unit")]

    def validate(self, need_output=True):
        """Check the network as a whole; warn about unused inputs. Returns self.

        Raises
        ------
        NetworkStructureError
            If the network has no output (when ``need_output``).
        """
        if need_output and not self.output_names:
            raise NetworkStructureError(
                f"The network '{self.name}' has no output unit. Add one with net.output(name, unit)."
            )
        for name in self._inputs:
            if name not in self._used and name not in self._warned:
                self._warned.add(name)
                warnings.warn(
                    f"Input '{name}' of network '{self.name}' feeds no neuron or unit; "
                    f"link it or remove it.",
                    UnusedInputWarning,
                    stacklevel=3,
                )
        return self

    def to_networkx(self):
        """A copy of the network as a :class:`networkx.DiGraph`.

        Nodes carry ``kind`` ('input', 'neuron', 'unit', 'output') and, for
        neurons, ``function`` (its name); edges carry ``position`` (argument
        position or link number) and, into weighted sums, ``weight`` (a str).
        """
        g = self._graph.copy()
        for name, neuron in self._neurons.items():
            g.nodes[name]["function"] = neuron.function.name
            for pos, a in enumerate(neuron.args):
                if neuron.weights is not None:
                    g.edges[a, name]["weight"] = str(neuron.weights[pos])
        g.graph["name"] = self.name
        return g

    def __repr__(self):
        return (
            f"<Network {self.name!r}: {len(self._inputs)} inputs, {len(self._neurons)} neurons, "
            f"{len(self._functions)} functions, {len(self.output_names)} outputs>"
        )

    # ------------------------------------------------ symbolic, numeric, files
    def expression(self, unit, indexed=False):
        """The sympy expression of one unit (of its first link for a storing unit).

        ``indexed=True`` keeps sums over whole families and tensor neurons as
        ``sympy.Sum`` objects (see :mod:`funcnets.network.families`).
        """
        return symbolic.unit_expression(self, self._resolve(unit, "a unit"), indexed)

    def expressions(self, indexed=False):
        """For each output, the sympy expression of each link into it.

        By default every family is written out member by member (as many
        terms as members); ``indexed=True`` keeps each sum over a whole family
        and each tensor neuron as one ``sympy.Sum``, whose size does not
        depend on the families' sizes.  :func:`funcnets.network.families.expand`
        turns the indexed form into the default one.
        """
        return symbolic.expressions(self, indexed)

    def equations(self, indexed=False):
        """The functional equations that coincident outputs impose (sympy ``Eq``).

        ``indexed=True``: families as ``sympy.Sum`` objects, as in :meth:`expressions`.
        """
        return symbolic.equations(self, indexed)

    def evaluate(self, data, functions=None, constants=None):
        """Evaluate the network on arrays; see :func:`funcnets.network.evaluate`."""
        return evaluate(self, data, functions, constants)

    # --------------------------------------------------------------- records
    def records(self):
        """The network as plain records: ``(name, functions, nodes)``, each list in creation order.

        :meth:`from_records` builds an equal network from them; :meth:`to_dict` writes them
        as JSON (funcnets.network.serialize).

        - a function: ``{"name", "arity", "known", "family", "index"}``, ``known`` None
          (unknown), True (given) or a sympy Lambda (concrete);
        - an input: ``{"kind": "input", "name"}``;
        - a neuron: ``{"kind": "neuron", "name", "function", "inverse", "args"}``, the name of
          its function (of the function inverted when ``inverse``); an operator's neuron also
          has ``"operator": True`` and ``function`` "SUM", "PRODUCT" or "TENSOR", a weighted
          sum ``"weights"`` (sympy Symbols and numbers), a tensor neuron ``"shape"`` (its
          ``[M, N]``: the first M args are the rows) and ``"constants"`` (the name ``P``);
        - an intermediate or output unit: ``{"kind": "unit" or "output", "name", "links"}``.

        Examples
        --------
        >>> import funcnets as fn
        >>> net = fn.models.associative()
        >>> name, functions, nodes = net.records()
        >>> functions
        [{'name': 'F', 'arity': 2, 'known': None, 'family': None, 'index': None}]
        >>> nodes[3]
        {'kind': 'neuron', 'name': 'F#0', 'function': 'F', 'inverse': False, 'args': ['x', 'y']}
        >>> fn.Network.from_records(name, functions, nodes) == net
        True
        """
        functions = [{"name": f.name, "arity": f.arity, "known": f.known, "family": f.family,
                      "index": f.index} for f in self._functions.values()]
        nodes = []
        for name, kind in self._kinds.items():
            if kind == "input":
                nodes.append({"kind": "input", "name": name})
            elif kind == "neuron":
                nodes.append(self._neuron_record(self._neurons[name]))
            else:
                nodes.append({"kind": kind, "name": name, "links": list(self._links[name])})
        return self.name, functions, nodes

    @staticmethod
    def _neuron_record(neuron):
        f = neuron.function
        record = {"kind": "neuron", "name": neuron.name,
                  "function": f.function.name if f.is_inverse else f.name,
                  "inverse": bool(f.is_inverse), "args": list(neuron.args)}
        if f.is_operator:
            record["function"] = {"+": "SUM", "x": "PRODUCT"}.get(f.name, "TENSOR")
            record["operator"] = True
        if f.is_operator and f.name == "tensor":
            record["shape"] = list(neuron.weights.shape)
            record["constants"] = neuron.weights.prefix
        elif neuron.weights is not None:
            record["weights"] = list(neuron.weights)
        return record

    @classmethod
    def from_records(cls, name, functions, nodes):
        """The network that :meth:`records` describes, built by replaying its builder calls.

        ``functions`` and ``nodes`` are iterables, read once in order (a reader may check
        each record as it is asked for); the links of the storing units are made after the
        last node, so that a unit may name a source made after it (:meth:`connect`).

        Raises
        ------
        NetworkStructureError
            If a record states an invalid network (the builder's messages).
        """
        net = cls(name)
        for f in functions:
            net.function(f["name"], f["arity"], f["known"], _family=f["family"], _index=f["index"])
        pending = []
        for node in nodes:
            kind, unit = node["kind"], node["name"]
            if kind == "input":
                net.input(unit)
            elif kind in ("unit", "output"):
                net._check_name(unit, "unit")
                net._storing_node(unit, kind)
                if not node["links"]:
                    raise NetworkStructureError(f"The {kind} '{unit}' has no link into it.")
                pending.append((unit, node["links"]))
            elif node.get("operator") and node["function"] == "TENSOR":
                args, rows = node["args"], node["shape"][0]
                net.tensor(args[:rows], args[rows:], constants=node["constants"], name=unit)
            else:
                net.neuron(net._record_function(node), *node["args"], weights=node.get("weights"),
                           name=unit)
        for unit, links in pending:
            for source in links:
                net._link(net._resolve(source, f"a link into '{unit}'"), unit)
        return net

    def _record_function(self, node):
        """The function a neuron record applies."""
        if node.get("operator"):
            return {"SUM": SUM, "PRODUCT": PRODUCT}[node["function"]]
        func = self._functions[node["function"]]
        return func.inverse if node.get("inverse") else func

    def to_dict(self):
        """The network as a plain dict, the content of its JSON file (:meth:`records`, as JSON)."""
        from .serialize import network_to_dict

        return network_to_dict(self)

    def to_json(self, indent=1):
        """The network as JSON text; :meth:`from_json` reads it back exactly."""
        from .serialize import network_to_json

        return network_to_json(self, indent=indent)

    @classmethod
    def from_dict(cls, data):
        """Read a network from :meth:`to_dict`'s dict."""
        from .serialize import network_from_dict

        return network_from_dict(data, cls)

    @classmethod
    def from_json(cls, text):
        """Read a network written by :meth:`to_json`.

        Raises
        ------
        FileFormatError
            If the text is not a complete funcnets network file.
        """
        from .serialize import network_from_json

        return network_from_json(text, cls)

    def save(self, path):
        """Write the network to ``path`` as JSON, atomically."""
        atomic_write(path, self.to_json())

    @classmethod
    def load(cls, path):
        """Read a network saved with :meth:`save`."""
        from .serialize import load_network

        return load_network(path, cls)

    def copy(self, name=None):
        """An independent copy, optionally renamed.

        Structural (no file round trip): the graph and the records are copied,
        every function is re-declared on the copy.
        """
        new = Network(self.name if name is None else name)
        new._kinds, new._edges, new._used = dict(self._kinds), list(self._edges), set(self._used)
        new._family_index = self._family_index.copy()
        new._log, new._uses, new._unknown_used = list(self._log), dict(self._uses), list(self._unknown_used)
        new._functions = {k: NeuralFunction(f.name, f.arity, f.known, f.family, f.index, new)
                          for k, f in self._functions.items()}

        def mapped(neuron):
            func = neuron.function
            if func.is_operator:
                return neuron  # records of operators hold nothing of the network: shared
            if func.is_inverse:
                func = InverseFunction(new._functions[func.function.name])
            else:
                func = new._functions[func.name]
            return Neuron(neuron.name, func, neuron.args, neuron.weights)

        new._neurons = {k: mapped(n) for k, n in self._neurons.items()}
        new._links = {k: list(v) for k, v in self._links.items()}
        new._inputs, new._outputs = list(self._inputs), list(self._outputs)
        new._constants = dict(self._constants)
        new._counts = dict(self._counts)
        return new

    def __eq__(self, other):
        if not isinstance(other, Network):
            return NotImplemented
        if len(self._kinds) != len(other._kinds) or list(self._constants) != list(other._constants):
            return False
        return self.to_dict() == other.to_dict()

    __hash__ = None

    # ------------------------------------------------------------- notebooks
    def _repr_mimebundle_(self, include=None, exclude=None):
        """IPython's display: the drawing (SVG), the equations (LaTeX), both (Markdown); see funcnets.display."""
        return render("network_bundle", self, include, exclude)
