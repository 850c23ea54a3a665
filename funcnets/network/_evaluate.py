"""Evaluate a network on numpy arrays, and see whether coincident links agree.

Examples
--------
Check a candidate solution of the associativity equation, F(x, y) = x + y:

>>> import numpy as np, funcnets as fn
>>> net = fn.models.associative()
>>> rng = np.random.default_rng(0)
>>> data = {n: rng.uniform(0, 1, 100) for n in ("x", "y", "w")}
>>> ev = net.evaluate(data, functions={"F": np.add})
>>> bool(ev.max_disagreement < 1e-12)
True
>>> ev = net.evaluate(data, functions={"F": lambda a, b: a - b})
>>> bool(ev.max_disagreement > 0.1)
True
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import sympy

from ..errors import DataError
from .numeric import as_real, lambdify

__all__ = ["Evaluation", "evaluate"]


@dataclass
class Evaluation:
    """The values of a network evaluated on data.

    Attributes
    ----------
    outputs : dict
        Output name -> array (the value of its first link).
    links : dict
        Storing or output unit -> list of arrays, one per link into it.
    disagreement : dict
        Coincident unit -> largest absolute difference between its links.
    values : dict
        Every unit and neuron -> its array.
    """

    outputs: dict
    links: dict
    disagreement: dict
    values: dict = field(repr=False)

    @property
    def max_disagreement(self):
        """The largest disagreement over all coincident units (0.0 if there are none)."""
        return max(self.disagreement.values(), default=0.0)

    def __repr__(self):
        outs = ", ".join(f"{k}: shape {np.shape(v)}" for k, v in self.outputs.items())
        dis = ", ".join(f"{k}: {v:.3g}" for k, v in self.disagreement.items())
        return f"<Evaluation outputs {{{outs}}} disagreement {{{dis}}}>"


def _callables(net, functions):
    if functions is not None and not isinstance(functions, Mapping):
        raise DataError(
            f"The 'functions' of evaluate must map function names to callables, e.g. "
            f"{{'F': numpy.add}}. Got {type(functions).__name__} instead."
        )
    functions = dict(functions or {})
    table = {}
    for name, func in net._functions.items():
        if func.is_concrete:
            table[name] = lambdify(func.known.variables, func.known.expr,
                                   what=f"The concrete form of function {name!r}")
    for key, value in functions.items():
        family = net.families().get(key)
        if family is not None and not callable(value):
            if not isinstance(value, Sequence) or len(value) != len(family):
                raise DataError(
                    f"functions[{key!r}] must be a list of {len(family)} callables, one per "
                    f"member {family[0].name}..{family[-1].name}."
                )
            for member, f in zip(family, value):
                table[member.name] = f
        elif callable(value):
            table[key] = value
        else:
            raise DataError(f"functions[{key!r}] must be a callable. Got {type(value).__name__}.")
    return table


def _inputs(net, data):
    if not isinstance(data, Mapping):
        raise DataError(
            f"The data must map input names to arrays, e.g. {{'x': x}}. Got {type(data).__name__}."
        )
    values = {}
    for name in net.input_names:
        if name not in data:
            raise DataError(
                f"No data for input '{name}' of network '{net.name}'. Give data[{name!r}]."
            )
        try:
            values[name] = np.asarray(data[name], dtype=float)
        except (TypeError, ValueError) as err:
            raise DataError(f"data[{name!r}] is not numeric: {err}.") from err
    try:
        np.broadcast_shapes(*(v.shape for v in values.values()))
    except ValueError as err:
        listed = ", ".join(f"{k}: {v.shape}" for k, v in values.items())
        raise DataError(f"The input arrays do not broadcast together ({listed}).") from err
    return values


def evaluate(net, data, functions=None, constants=None):
    """Evaluate ``net`` on arrays, vectorized.

    Parameters
    ----------
    net : Network
    data : mapping
        Input name -> array (arrays broadcast together).
    functions : mapping, optional
        Function name -> vectorized callable, for every unknown or given
        function the network uses; ``"f^-1"`` for an inverse; a family name
        (``"f"``) -> list of callables for its members.  Concrete functions
        need none.
    constants : mapping, optional
        Constant name -> number or array (broadcast against the data).

    Returns
    -------
    Evaluation
    """
    net.validate()
    table = _callables(net, functions)
    if constants is not None and not isinstance(constants, Mapping):
        raise DataError(
            f"The 'constants' of evaluate must map constant names to numbers. "
            f"Got {type(constants).__name__} instead."
        )
    constants = dict(constants or {})
    missing = [c for c in net.constants if c not in constants]
    if missing:
        raise DataError(
            f"Evaluation of network '{net.name}' needs values for its constants "
            f"{missing[:5]}{'...' if len(missing) > 5 else ''}; pass constants={{name: value}}."
        )
    values = _inputs(net, data)
    for name in nx.topological_sort(net._graph):
        kind = net._graph.nodes[name]["kind"]
        if kind == "input":
            continue
        if kind != "neuron":
            values[name] = values[net._links[name][0]]
            continue
        neuron = net._neurons[name]
        args = [values[a] for a in neuron.args]
        func = neuron.function
        if func.is_operator and func.name == "tensor":
            out = _tensor(neuron, args, constants)
        elif func.is_operator:
            if neuron.weights is not None:
                args = [_weight(w, constants) * a for w, a in zip(neuron.weights, args)]
            out = sum(args[1:], args[0]) if func.name == "+" else np.prod(np.broadcast_arrays(*args), axis=0)
        else:
            if func.name not in table:
                raise DataError(
                    f"Evaluating neuron '{name}' needs a callable for function '{func.name}'. "
                    f"Pass functions={{{func.name!r}: callable}}."
                )
            out = as_real(table[func.name](*args), f"The function '{func.name}' of neuron '{name}'")
        values[name] = out
    links, disagreement = {}, {}
    for unit, sources in net._links.items():
        links[unit] = [values[s] for s in sources]
        if len(sources) > 1:
            first = links[unit][0]
            disagreement[unit] = float(
                max(np.max(np.abs(np.asarray(v) - first), initial=0.0) for v in links[unit][1:])
            )
    outputs = {o: values[o] for o in net.output_names}
    return Evaluation(outputs, links, disagreement, values)


def _tensor(neuron, args, constants):
    """``sum_ij P_ij rows_i cols_j`` of a tensor neuron, one contraction."""
    M, N = neuron.weights.shape
    P = np.array([constants[n] for n in neuron.weights.names], dtype=float).reshape(M, N)
    values = np.broadcast_arrays(*args)  # one common sample shape
    return np.einsum("i...,ij,j...->...", np.stack(values[:M]), P, np.stack(values[M:]))


def _weight(w, constants):
    if isinstance(w, sympy.Symbol):
        return np.asarray(constants[w.name], dtype=float)
    return float(w)
