"""Networks as JSON: a lossless round trip, concrete functions included.

The file lists the network's functions and its nodes in creation order, so
reading it back replays the builder calls and gives an equal network (equal
equations, equal evaluation).  Concrete functions are stored as ``sympy.srepr``
text, which is read back by a restricted parser that accepts only nested calls of
sympy classes on literals (never ``eval``).

Examples
--------
>>> import funcnets as fn
>>> net = fn.models.associative()
>>> fn.Network.from_json(net.to_json()) == net
True
"""

import json
from pathlib import Path

import sympy

from .._fields import check_file
from .._io import read_text_file
from .._schemas import NETWORK_FILE
from ..errors import FileFormatError, FuncNetError
from .families import check_tensor_shape
from .srepr import parse_srepr
from .._io import parse_json

__all__ = ["network_to_dict", "network_to_json", "network_from_dict", "network_from_json", "load_network"]

FORMAT = "funcnets.network"
#: Version 2 added tensor neurons (``"function": "TENSOR"``); version 1 files are read as before.
VERSION = 2
READS = (1, 2)


def _function_to_dict(record):
    known = record["known"]
    if isinstance(known, sympy.Lambda):
        known = {"args": [v.name for v in known.variables], "expr": sympy.srepr(known.expr)}
    return dict(record, known=known)


def _weight_to_json(w):
    if isinstance(w, sympy.Symbol):
        return {"constant": w.name}
    return {"value": sympy.srepr(w)}


def _node_to_dict(record):
    if record.get("weights") is not None:
        return dict(record, weights=[_weight_to_json(w) for w in record["weights"]])
    return record


def network_to_dict(net):
    """The network as a plain dict (the content of its JSON file): its :meth:`~Network.records`."""
    name, functions, nodes = net.records()
    return {"format": FORMAT, "version": VERSION, "name": name,
            "functions": [_function_to_dict(f) for f in functions],
            "nodes": [_node_to_dict(n) for n in nodes]}


def network_to_json(net, indent=1):
    """The network as JSON text."""
    return json.dumps(network_to_dict(net), indent=indent)


def _need(d, key, where, types):
    if not isinstance(d, dict) or key not in d:
        raise FileFormatError(f"Network file: {where} has no field {key!r}. Is the file complete?")
    value = d[key]
    if not isinstance(value, types):
        raise FileFormatError(
            f"Network file: field {key!r} of {where} has the wrong type "
            f"({type(value).__name__}). Was the file edited by hand?"
        )
    return value


def _known_from_dict(entry, where):
    known = entry.get("known")
    if known is None or known is True:
        return known
    if not isinstance(known, dict):
        raise FileFormatError(f"Network file: {where} has an unreadable 'known' field {known!r}.")
    args = _need(known, "args", where, list)
    if not all(isinstance(a, str) and a for a in args):
        raise FileFormatError(
            f"Network file: the 'args' field of the concrete form of {where} must list "
            f"argument names (strings). Got {args!r}."
        )
    expr_text = _need(known, "expr", where, str)
    try:
        expr = parse_srepr(expr_text, symbols=args)
    except ValueError as err:
        raise FileFormatError(
            f"Network file: the concrete form ('known'.'expr') of {where} is refused: {err}."
        ) from None
    if not isinstance(expr, sympy.Expr) or expr.has(sympy.Lambda):
        raise FileFormatError(
            f"Network file: the concrete form ('known'.'expr') of {where} must be a scalar "
            f"expression. Got a {type(expr).__name__}."
        )
    return sympy.Lambda(tuple(sympy.Symbol(a) for a in args), expr)


def _weight_from_json(w, where):
    if isinstance(w, dict) and "constant" in w and isinstance(w["constant"], str):
        return w["constant"]
    if isinstance(w, dict) and isinstance(w.get("value"), str):
        try:
            value = parse_srepr(w["value"])
        except ValueError as err:
            raise FileFormatError(
                f"Network file: weight {w['value'][:60]!r} of {where} is refused: {err}.") from None
        if not value.is_number:
            raise FileFormatError(
                f"Network file: weight {w!r} of {where} must be a number; unknown constants "
                f"are written {{\"constant\": name}}."
            )
        return value
    raise FileFormatError(f"Network file: weight {w!r} of {where} is unreadable.")


def _tensor_record(node, name, where):
    shape = _need(node, "shape", where, list)
    args = _need(node, "args", where, list)
    if len(shape) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in shape) \
            or shape[0] + shape[1] != len(args):
        raise FileFormatError(
            f"Network file: the tensor neuron {where} needs \"shape\": [M, N] (ints >= 1) with "
            f"M + N = the number of its args ({len(args)}). Got {shape!r}."
        )
    too_big = check_tensor_shape(shape, f"The \"shape\" of the tensor neuron {where}")
    if too_big:
        raise FileFormatError(f"Network file: {too_big}")
    return {"kind": "neuron", "name": name, "function": "TENSOR", "inverse": False, "args": args,
            "operator": True, "shape": shape, "constants": _need(node, "constants", where, str)}


def _function_records(data, declared):
    """The function records of the file, checked one at a time (``declared`` gets their names)."""
    for i, f in enumerate(_need(data, "functions", "the file", list)):
        where = f"function #{i}"
        name = _need(f, "name", where, str)
        where = f"function {name!r}"
        family, index = f.get("family"), f.get("index")
        if not (family is None or isinstance(family, str)) or not (
            index is None or (isinstance(index, int) and not isinstance(index, bool))
        ) or (family is None) != (index is None):
            raise FileFormatError(
                f"Network file: {where} has an invalid family {family!r} / index {index!r}; "
                f"both must be null, or a name and an int."
            )
        arity = _need(f, "arity", where, int)
        declared.add(name)
        yield {"name": name, "arity": arity, "known": _known_from_dict(f, where),
               "family": family, "index": index}


def _neuron_record(node, name, where, declared):
    fname = _need(node, "function", where, str)
    if node.get("operator") and fname == "TENSOR":
        return _tensor_record(node, name, where)
    if node.get("operator"):
        if fname not in ("SUM", "PRODUCT"):
            raise FileFormatError(f"Network file: {where} has unknown operator {fname!r}.")
    elif fname not in declared:
        raise FileFormatError(f"Network file: {where} uses undeclared function {fname!r}.")
    weights = node.get("weights")
    if weights is not None:
        if not isinstance(weights, list):
            raise FileFormatError(f"Network file: 'weights' of {where} must be a list.")
        weights = [_weight_from_json(w, where) for w in weights]
    if not isinstance(node.get("inverse", False), bool) or not isinstance(node.get("operator", False), bool):
        raise FileFormatError(f"Network file: 'inverse' and 'operator' of {where} must be true or false.")
    record = {"kind": "neuron", "name": name, "function": fname,
              "inverse": bool(node.get("inverse")) and not node.get("operator"),
              "args": _need(node, "args", where, list)}
    if node.get("operator"):
        record["operator"] = True
    if weights is not None:
        record["weights"] = weights
    return record


def _node_records(data, declared):
    """The node records of the file, checked one at a time, in the file's order."""
    for i, node in enumerate(_need(data, "nodes", "the file", list)):
        kind = _need(node, "kind", f"node #{i}", str)
        name = _need(node, "name", f"node #{i}", str)
        where = f"node {name!r}"
        if kind == "input":
            yield {"kind": "input", "name": name}
        elif kind == "neuron":
            yield _neuron_record(node, name, where, declared)
        elif kind in ("unit", "output"):
            yield {"kind": kind, "name": name, "links": _need(node, "links", where, list)}
        else:
            raise FileFormatError(f"Network file: {where} has unknown kind {kind!r}.")


def network_from_dict(data, cls):
    """Rebuild a network of class ``cls`` from :func:`network_to_dict` output.

    The file's records are read and checked one at a time while
    ``cls.from_records`` builds the network from them.

    Raises
    ------
    FileFormatError
        If a field is missing or malformed, or the structure is invalid.
    """
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FileFormatError(
            f"This is not a funcnets network file (expected \"format\": \"{FORMAT}\")."
        )
    if data.get("version") not in READS or isinstance(data.get("version"), bool):
        raise FileFormatError(
            f"Network file version {data.get('version')!r:.40} is not supported (this funcnets reads "
            f"versions {', '.join(map(str, READS))})."
        )
    check_file(data, NETWORK_FILE, "Network file")
    try:
        name = _need(data, "name", "the file", str)
        declared = set()
        return cls.from_records(name, _function_records(data, declared), _node_records(data, declared))
    except FileFormatError:
        raise
    except FuncNetError as err:
        raise FileFormatError(f"Network file describes an invalid network: {err}") from err


def network_from_json(text, cls):
    """Read a network of class ``cls`` from JSON text."""
    return network_from_dict(parse_json(text, "Network file"), cls)


def load_network(path, cls):
    """Read a network file written by :meth:`Network.save` into a network of class ``cls``."""
    path = Path(path)
    text = read_text_file(path, "Network file")
    try:
        return network_from_json(text, cls)
    except FileFormatError as err:
        raise FileFormatError(f"{path}: {err}") from err
