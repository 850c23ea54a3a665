"""The declared fields of each kind of funcnets file (types from :mod:`funcnets._fields`).

One place lists what every field of a network, fitted-model, B-spline surface
and B-spline curve file may hold; the readers check the parsed JSON against it
before building anything.  Expression fields (``srepr`` text) are declared as
bounded text here and parsed by :mod:`funcnets.network.srepr`.  docs/files.md
("What a file's fields may hold") shows these tables.
"""

from ._fields import ELSEWHERE, REAL, AnyOf, Choice, Flag, Int, Map, Number, Numbers, Record, Seq, Text
from ._validation import MAX_BASIS, MAX_DEGREE, MAX_NAME, MAX_VERSION

__all__ = ["spline_file", "NETWORK_FILE", "FITTED_FILE", "BASIS", "basis_sizes"]

NAME = Text(MAX_NAME)
VERSION = Int(1, MAX_VERSION)
#: Data points a file may say it was fitted to (a count, not an allocation).
_COUNT = Int(0, 10**15)
_ERROR = Number(lo=0)
_KNOTS = Numbers(1, max_side=MAX_BASIS + 2 * MAX_DEGREE + 2)

#: Metadata both spline kinds write (:func:`fit_surface`, :func:`fit_curve`).
_METADATA = {
    "n_points": _COUNT, "parameterization": NAME, "layout": NAME,
    "rms_error": _ERROR, "mean_error": _ERROR, "max_error": _ERROR,
}
_SURFACE_METADATA = {
    **_METADATA,
    "size": Seq(Int(1, MAX_BASIS), length=2), "degree": Seq(Int(0, MAX_DEGREE), length=2),
    "smoothing": Number(lo=0, null=True), "gcv_weight": Number(lo=0, null=True),
    "edf": REAL, "gcv": REAL, "roughness": NAME, "roughness_gcv": Map(REAL, null=True),
    "gcv_curve": Record({"weights": Numbers(1), "scores": Seq(REAL)}, required=("weights", "scores"),
                        null=True),
    "xy_frame": Record({"origin": Seq(Number(), length=2), "span": Seq(Number(positive=True), length=2)},
                       required=("origin", "span")),
}
_CURVE_METADATA = {**_METADATA, "size": Int(1, MAX_BASIS), "degree": Int(0, MAX_DEGREE)}

_SPLINE_FILES = {
    "surface": Record({
        "version": VERSION,
        "degree": AnyOf(Int(0, MAX_DEGREE), Seq(Int(0, MAX_DEGREE), length=2)),
        "knots": Seq(_KNOTS, length=2),
        "control_points": Numbers((2, 3), max_side=MAX_BASIS),
        "weights": Numbers(2, max_side=MAX_BASIS),  # a NURBS surface's (funcnets.NURBSSurface)
        "metadata": Record(_SURFACE_METADATA, null=True),
    }, required=("degree", "knots", "control_points")),
    "curve": Record({
        "version": VERSION,
        "degree": Int(0, MAX_DEGREE),
        "knots": _KNOTS,
        "control_points": Numbers((1, 2), max_side=MAX_BASIS),
        "weights": Numbers(1, max_side=MAX_BASIS),  # a NURBS curve's (funcnets.NURBSCurve)
        "metadata": Record(_CURVE_METADATA, null=True),
    }, required=("degree", "knots", "control_points")),
}


def spline_file(kind):
    """The declared fields of a B-spline ``kind`` ("surface" or "curve") file."""
    return _SPLINE_FILES[kind]


#: A network file's fields that its record reader (:mod:`funcnets.network.serialize`, which
#: types the rest by node) does not bound: not its expressions (concrete forms and weights,
#: parsed by :mod:`funcnets.network.srepr`), nor its tensor and family sizes.
NETWORK_FILE = Record({
    "version": VERSION,
    "name": NAME,
    "functions": Seq(AnyOf(Record({"name": NAME}), ELSEWHERE)),
    "nodes": Seq(AnyOf(Record({"name": NAME, "function": NAME, "args": Seq(NAME), "links": Seq(NAME),
                               "constants": NAME}), ELSEWHERE)),
})

#: A basis as :meth:`Basis.to_dict` writes it (the family's constructor checks the rest).
BASIS = Record({
    "family": NAME, "n_basis": Int(1, MAX_BASIS), "degree": Int(0, MAX_BASIS), "n": Int(0, MAX_BASIS),
    "constant": Flag(), "knots": AnyOf(Choice("uniform", "quantile"), _KNOTS),
    "domain": Seq(Number(), length=2, null=True), "period": Number(positive=True, null=True),
    "rates": Seq(Number(), max_len=MAX_BASIS), "exprs": Seq(Text(), max_len=MAX_BASIS),
    "symbol": Text(MAX_NAME, null=True),
}, required=("family",))

#: The solver's diagnostics that funcnets reads back (summaries, the CLI); others are kept as written.
_DIAGNOSTICS = {
    "method": NAME, "solver": NAME, "rank": _COUNT, "n_free": _COUNT, "n_coefficients": _COUNT,
    "n_constraints": _COUNT, "n_equations": _COUNT, "condition": REAL, "rss": Seq(REAL),
    "penalty": AnyOf(Choice("gcv"), REAL), "gcv": REAL, "edf": REAL, "objective": REAL,
    "gauge": Map(Number(null=True)), "output_signs": Map(Choice(1, -1)), "step4": Seq(Text()),
    "branch": Record({"chosen": NAME, "rule": Text(), "scores": Map(Record({
        "bic": REAL, "rss": Number(lo=0), "parameters": _COUNT, "n": _COUNT, "error": Text()}))},
        required=("chosen", "rule", "scores")),
}

#: A fitted file's model (ModelSpec.to_dict); srepr.py parses its expressions, constraints, solutions.
_SPEC_FIELDS = ("name", "inputs", "outputs", "expressions", "unknown", "given", "constants",
                "constraints", "gauge", "solutions")
_SPEC = Record({
    "name": NAME, "inputs": Seq(NAME), "outputs": Seq(NAME), "constants": Seq(NAME),
    "expressions": Map(Text()), "constraints": Seq(Text()), "solutions": Map(Text()),
    "unknown": Map(Int(0, MAX_BASIS)), "given": Map(Seq((Text(MAX_NAME, null=True), Int(0, MAX_BASIS, null=True)))),
    "gauge": Map(Number(null=True)),
}, required=_SPEC_FIELDS)

FITTED_FILE = Record({
    "version": VERSION, "spec": _SPEC,
    # no rows: a model with nothing linear left to learn (d'Alembert's cos(a x), its a projected)
    "coefficients": AnyOf(Seq(REAL, length=0), Numbers(2)),
    "bases": Map(BASIS), "given_bases": Map(BASIS),
    "vector_outputs": Map(Flag()),
    "diagnostics": Record(_DIAGNOSTICS),
    "training_errors": Map(Record({"rmse": REAL, "mae": REAL, "max": REAL, "residual": Flag()})),
    "inverse_domains": Map(Seq(Number(), length=2)),
}, required=("version", "spec", "bases", "given_bases", "coefficients", "vector_outputs",
             "diagnostics", "training_errors", "inverse_domains"))


def basis_sizes(entry):
    """The fields of a basis dict that grow with its number of functions (``n_basis``, ``degree``, ...)."""
    return {key: entry[key] for key in ("n_basis", "degree", "n") if isinstance(entry.get(key), int)} | (
        {key: len(entry[key]) for key in ("rates", "exprs") if isinstance(entry.get(key), list)})
