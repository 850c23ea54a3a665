"""What the learner needs to know about a model, independent of where it came from.

:class:`ModelSpec` collects the output expressions (sympy), which function
names are unknown (learned), which are *given* (members of a family whose
concrete form is a basis chosen at learning time), the unknown constants, the
Step 4 uniqueness constraints with their gauge values, and the solutions that
express the original network's functions in terms of the learned ones.

It is built from a :class:`~funcnets.Network` (simplified first when it has
coincident outputs), from a :class:`~funcnets.simplify.Simplification`, or
directly from expressions (:meth:`ModelSpec.from_expressions`), and it
serializes to JSON so that a fitted network can be saved and reloaded without
its network.

Examples
--------
>>> import sympy
>>> from funcnets.learn.spec import ModelSpec
>>> x, y = sympy.symbols("x y")
>>> f, g = sympy.Function("f"), sympy.Function("g")
>>> spec = ModelSpec.from_expressions({"z": f(x) + 2 * g(y)}, inputs=["x", "y"])
>>> spec.unknown, spec.outputs
({'f': 1, 'g': 1}, ('z',))
"""

import json
from dataclasses import dataclass, field

import sympy
from sympy.core.function import AppliedUndef

from ...errors import FileFormatError, FitError, ParameterError
from ...network.functions import INVERSE_SUFFIX, base_name
from ...network.srepr import parse_srepr
from ...simplify import simplify
from ...network import Network
from ...simplify.result import Simplification

__all__ = ["ModelSpec", "INVERSE_SUFFIX"]  # (INVERSE_SUFFIX: funcnets.network's, the suffix of f^-1)


@dataclass
class ModelSpec:
    """The learner's view of a model.

    Attributes
    ----------
    name : str
        For messages.
    inputs, outputs : tuple of str
        Data names.
    expressions : dict
        Output name -> sympy expression in the input symbols.
    unknown : dict
        Learned function name -> arity.
    given : dict
        Given function name -> ``(family, index)`` (``(None, None)`` outside a family).
    constants : tuple of str
        Unknown constants (link weights).
    constraints : tuple of sympy relations
        Step 4 uniqueness conditions.
    gauge : dict
        Free symbol name of ``constraints`` -> suggested value or None
        (None: the learner picks a point of the function's training range).
    solutions : dict
        Original function name -> sympy Lambda in the learned functions.
    network, original : Network or None
        The simplified and the user's network, when known (not serialized).
    branches : dict
        Branch name -> Simplification, where the last step states several
        families of solutions (:mod:`funcnets.simplify.branches`; ``fn.fit``
        chooses among them); empty otherwise (not serialized).
    """

    name: str
    inputs: tuple
    outputs: tuple
    expressions: dict
    unknown: dict
    given: dict = field(default_factory=dict)
    constants: tuple = ()
    constraints: tuple = ()
    gauge: dict = field(default_factory=dict)
    solutions: dict = field(default_factory=dict)
    network: object = field(default=None, repr=False, compare=False)
    original: object = field(default=None, repr=False, compare=False)
    branches: dict = field(default_factory=dict, repr=False, compare=False)
    _families: tuple = field(default=None, init=False, repr=False, compare=False)
    _constant_set: tuple = field(default=None, init=False, repr=False, compare=False)

    # -- constructors ---------------------------------------------------------
    @classmethod
    def from_expressions(cls, expressions, inputs, *, given=(), constants=None,
                         constraints=(), gauge=None, solutions=None, name="model"):
        """Build a spec from output expressions.

        Function names in the expressions are unknown unless listed in
        ``given`` (a mapping name -> (family, index), or a sequence of names);
        inverses ``f^-1`` refer to ``f``.  Free symbols that are not inputs
        are unknown constants unless ``constants`` lists them explicitly.
        """
        expressions = {str(k): sympy.sympify(v) for k, v in expressions.items()}
        inputs = tuple(str(v) for v in inputs)
        if not isinstance(given, dict):
            given = {str(n): (None, None) for n in given}
        unknown = {}
        for expr in expressions.values():
            for app in sorted(expr.atoms(AppliedUndef), key=str):
                base = base_name(app.func.__name__)
                if base not in given:
                    unknown.setdefault(base, len(app.args))
        if constants is None:
            names = set(inputs) | set(expressions)
            free = set().union(*(e.free_symbols for e in expressions.values()))
            constants = tuple(sorted(s.name for s in free if s.name not in names))
        gauge = _gauge_values(gauge or {})
        return cls(name, inputs, tuple(expressions), expressions, unknown, dict(given),
                   tuple(constants), tuple(constraints), gauge, dict(solutions or {}))

    @classmethod
    def from_network(cls, net):
        """Build a spec from a Network; networks with coincident links are simplified first."""
        if net.equations():
            return cls.from_simplification(simplify(net))
        expressions = {out: links[0] for out, links in net.expressions().items()}
        return cls._from_parts(net, net, expressions)

    @classmethod
    def from_simplification(cls, simp):
        """Build a spec from a :class:`~funcnets.simplify.Simplification` (once: it is cached there)."""
        cached = simp._cache.get("spec")
        if cached is not None and cached.network is simp.network:
            return cached
        spec = cls._from_simplification(simp)
        simp._cache["spec"] = spec
        return spec

    @classmethod
    def _from_simplification(cls, simp):
        unsolved = getattr(simp, "unsolved", ())
        if unsolved:
            raise FitError(
                f"The simplification of '{simp.original.name}' left equations unsolved "
                f"({', '.join(str(u) for u in unsolved)}); the learner needs outputs given by "
                "explicit expressions. Restructure the network or add the missing theorem."
            )
        gauge = _gauge_values(dict(simp.gauge))
        # tensor neurons stay indexed (one Sum, not a term per coefficient); solutions built on demand
        expressions = {out: links[0] for out, links in simp.network.expressions(indexed="tensors").items()}
        return cls._from_parts(simp.network, simp.original, expressions,
                               constraints=tuple(simp.constraints), gauge=gauge,
                               solutions=simp.solutions, branches=simp.branches)

    @classmethod
    def _from_parts(cls, net, original, expressions, **extra):
        unknown, given = {}, {}
        for name, func in net.neural_functions.items():
            if func.is_unknown:
                unknown[name] = func.arity
            elif func.is_given:
                given[name] = (func.family, func.index)
        spec = cls(net.name, tuple(net.input_names), tuple(net.output_names),
                   {str(k): v for k, v in expressions.items()}, unknown, given,
                   tuple(net.constants), **extra)  # names (str) already
        spec.network, spec.original = net, original
        return spec

    @classmethod
    def coerce(cls, model):
        """Return a spec for a Network, Simplification or ModelSpec."""
        if isinstance(model, ModelSpec):
            return model

        if isinstance(model, Simplification):
            return cls.from_simplification(model)
        if isinstance(model, Network):
            return cls.from_network(model)
        raise ParameterError(
            "The 'network' parameter of fit must be a Network, a Simplification or a "
            f"ModelSpec. Got {type(model).__name__} instead."
        )

    # -- queries ---------------------------------------------------------------
    def families(self):
        """Family name -> list of member names ordered by index (computed once per ``given``)."""
        return {fam: list(names) for fam, names in self._given_index()[0].items()}

    def is_constant(self, name):
        """Whether ``name`` is one of ``constants``: by a set made on the first question, once per
        ``constants`` (a tensor model has ``M N`` names, whose indexed expressions never ask: the
        247 x 280 of a DEM fit take several ms to hash).

        >>> spec = ModelSpec.from_expressions({"z": sympy.Symbol("a") * sympy.Symbol("x")}, inputs=["x"])
        >>> spec.is_constant("a"), spec.is_constant("x")
        (True, False)
        """
        if self._constant_set is None or self._constant_set[0] is not self.constants:
            self._constant_set = (self.constants, frozenset(self.constants))
        return name in self._constant_set[1]

    def given_key(self, name):
        """The basis key of given function ``name``: its family, or itself outside a family."""
        family, _ = self.given[name]
        return family if family is not None else name

    def given_keys(self):
        """The given families and standalone given functions, in order (once per ``given``)."""
        return self._given_index()[1]

    def _given_index(self):
        key = (id(self.given), len(self.given))
        if self._families is None or self._families[0] != key:
            out = {}
            for name, (family, index) in self.given.items():
                if family is not None:
                    out.setdefault(family, []).append((index, name))
            self._families = (key, {fam: [n for _, n in sorted(members)] for fam, members in out.items()},
                              tuple(dict.fromkeys(self.given_key(n) for n in self.given)))
        return self._families[1:]

    # -- serialization ------------------------------------------------------------
    def to_dict(self):
        """JSON-ready dict (expressions as sympy ``srepr``)."""
        return {
            "name": self.name,
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "expressions": {k: sympy.srepr(v) for k, v in self.expressions.items()},
            "unknown": dict(self.unknown),
            "given": {k: list(v) for k, v in self.given.items()},
            "constants": list(self.constants),
            "constraints": [sympy.srepr(c) for c in self.constraints],
            "gauge": _gauge_values(self.gauge),
            "solutions": {k: sympy.srepr(v) for k, v in self.solutions.items()},
            # what the solutions may name beyond the model (a Pexider solution's free constant,
            # generalized associativity's operators): allowed in 'solutions' only
            **self._solution_names(),
        }

    def _solution_names(self):
        known_symbols = {*self.inputs, *self.outputs, *self.constants, *self.gauge}
        known_functions = {*self.unknown, *self.given}
        symbols, functions = set(), set()
        for solution in self.solutions.values():
            symbols |= {str(x) for x in solution.free_symbols} - known_symbols
            functions |= {base_name(f.func.__name__) for f in solution.atoms(AppliedUndef)} - known_functions
        if not (symbols or functions):
            return {}
        return {"solution_symbols": sorted(symbols), "solution_functions": sorted(functions)}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict` (the fields' JSON types checked by the file's reader:
        ``spec`` of :data:`funcnets._schemas.FITTED_FILE`)."""
        functions = [*data["unknown"], *data["given"]]
        functions += [f + INVERSE_SUFFIX for f in functions]
        symbols = {*data["inputs"], *data["outputs"], *data["constants"], *data["gauge"]}
        # family-level (indexed) expressions name the given families and the tensor constants' prefix
        symbols |= {entry[0] for entry in data["given"].values() if entry[0] is not None}
        symbols |= {c.rsplit("_", 2)[0] for c in data["constants"] if c.count("_") >= 2}

        extra_symbols, extra_functions = _names(data, "solution_symbols"), _names(data, "solution_functions")
        extra_functions += [f + INVERSE_SUFFIX for f in extra_functions]

        def parse(text, field, kinds=(sympy.Expr,)):
            return _parse_srepr(text, field, symbols, functions, kinds)

        def parse_solution(text, field):
            return _parse_srepr(text, field, symbols | set(extra_symbols), functions + extra_functions,
                                (sympy.Lambda,))

        try:
            return cls(
                data["name"], tuple(data["inputs"]), tuple(data["outputs"]),
                {k: parse(v, f"expressions[{k!r}]") for k, v in data["expressions"].items()},
                dict(data["unknown"]), {k: tuple(v) for k, v in data["given"].items()},
                tuple(data["constants"]),
                tuple(parse(c, f"constraints[{i}]", (sympy.Expr, sympy.Equality))
                      for i, c in enumerate(data["constraints"])),
                dict(data["gauge"]),
                {k: parse_solution(v, f"solutions[{k!r}]") for k, v in data["solutions"].items()},
            )
        except (KeyError, TypeError) as err:
            raise FileFormatError(f"The model description is incomplete or malformed: {err}.") from None

    def to_json(self):
        return json.dumps(self.to_dict())


def _names(data, key):
    """The optional list of names ``data[key]`` (absent in files written before it existed)."""
    names = data.get(key, [])
    if not isinstance(names, list) or not all(isinstance(n, str) and n.isidentifier() for n in names):
        raise FileFormatError(f"The model description's field {key!r} must list names (identifiers).")
    return list(names)


def _gauge_values(gauge):
    return {str(k): (None if v is None else float(v)) for k, v in gauge.items()}


def _parse_srepr(text, field, symbols, functions, kinds):
    if not isinstance(text, str):
        raise FileFormatError(
            f"The model description's field {field} must be sympy srepr text. Got {text!r}."[:300])
    try:
        value = parse_srepr(text, symbols=symbols, functions=functions)
    except ValueError as err:
        raise FileFormatError(
            f"The model description's field {field} is refused: {err} (read {text[:60]!r}).") from None
    nested = [a for a in sympy.preorder_traversal(value) if isinstance(a, sympy.Lambda) and a is not value]
    if not isinstance(value, kinds) or (sympy.Lambda not in kinds and isinstance(value, sympy.Lambda)) or nested:
        expected = " or ".join({sympy.Expr: "an expression", sympy.Equality: "an equation",
                                sympy.Lambda: "a Lambda"}[k] for k in kinds)
        raise FileFormatError(
            f"The model description's field {field} must be {expected}. Got {type(value).__name__} "
            f"{str(value)[:60]!r}.")
    return value
