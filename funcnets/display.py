"""Rich display in notebooks: what IPython's display protocol shows for funcnets objects.

IPython asks an object for its ``_repr_*_`` methods (``_repr_svg_``,
``_repr_html_``, ``_repr_mimebundle_``, ...); the classes keep one-line
methods that call the functions here through the render hook
(:func:`funcnets._render.render`, the one place that imports this module, on
first use), so ``import funcnets`` stays as fast as it was and no core module
imports this one.  Nothing here imports IPython.

- :class:`~funcnets.Network`: its drawing (``image/svg+xml``, by
  :func:`funcnets.draw`), its equations (``text/latex``; the output
  expressions when it states none), and both together as ``text/markdown``;
- :class:`~funcnets.Simplification`: the derivation, as ``text/markdown``
  and as ``text/latex`` (:meth:`~funcnets.Simplification.to_latex`);
- :class:`~funcnets.FittedNetwork`: a summary as an HTML table
  (:func:`fitted_html`) and as text (:func:`fitted_summary`, returned by
  ``fitted.summary()``);
- :class:`~funcnets.surface.BSplineSurface`: a small picture (``image/png``)
  and its size, degree and errors, both together as ``text/html``.

Jupyter shows one type of a bundle, the first it knows of in its order (HTML,
Markdown, LaTeX, SVG, PNG, text): the Markdown and HTML entries therefore hold
the picture and the text together; the others are there for nbconvert (LaTeX
for PDF) and for front ends that show only pictures.

Networks with a family of more than :data:`funcnets.draw.MAX_MEMBERS` members
are shown at family level: one node per family in the drawing, and equations,
solutions and results as ``sympy.Sum`` (see docs/families.md), so an 80 x 80
surface displays as fast as a 3 x 3 one.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.display import network_latex
>>> print(network_latex(fn.models.associative()))
$$\\begin{aligned} F{\\left(F{\\left(x,y \\right)},w \\right)} &= F{\\left(x,F{\\left(y,w \\right)} \\right)} \\end{aligned}$$
>>> sorted(fn.models.associative()._repr_mimebundle_())
['image/svg+xml', 'text/latex', 'text/markdown']
"""

import base64
import functools
import html
import io
import re
import warnings
from collections import namedtuple
from dataclasses import replace

import sympy

from .draw import MAX_MEMBERS, draw
from .errors import FuncNetError, FuncNetWarning
from .simplify.tensor import TensorSolutions
from .network.mathtext import MathText
from .simplify.result import _derivation, _formulas
from .learn.fitted import _prefix

__all__ = [
    "SHOWN_VALUES",
    "has_large_family",
    "network_bundle",
    "network_latex",
    "derivation_markdown",
    "derivation_latex",
    "fitted_html",
    "fitted_summary",
    "surface_bundle",
]

#: Resolution of the PNG pictures (the surface); SVG pictures have none.
PNG_DPI = 80
#: A coefficient array with more values than this is shown as its shape and range.
SHOWN_VALUES = 6
#: Constants of a model without a tensor block listed one a row, at most.
SHOWN_CONSTANTS = 12


# ------------------------------------------------------------------ shared
def _wanted(mime, include, exclude):
    """Whether a bundle asked for with ``include`` / ``exclude`` (IPython's) holds ``mime``."""
    return (not include or mime in include) and not (exclude and mime in exclude)


def _picture(fig, fmt, dpi=PNG_DPI):
    """The bytes of a matplotlib figure saved as ``fmt`` ('svg' or 'png'), trimmed."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=dpi, bbox_inches="tight")
    return buffer.getvalue()


def _data_uri(data, mime):
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _bundle(parts, include, exclude):
    """``{mime: value}`` of the ``(mime, make)`` pairs asked for and not None."""
    out = {}
    for mime, make in parts:
        if _wanted(mime, include, exclude):
            value = make()
            if value is not None:
                out[mime] = value
    return out


def has_large_family(net):
    """True when a family of ``net`` has more than :data:`funcnets.draw.MAX_MEMBERS` members."""
    return any(len(members) > MAX_MEMBERS for members in net.families().values())


# ----------------------------------------------------------------- Network
def _relations(net):
    """``[(lhs, rhs)]``: the equations of ``net``, or its outputs' expressions when it states none.

    Indexed (families as sums) when ``net`` has a large family; None when
    ``net`` is not complete enough to have expressions (no output yet).
    """
    indexed = has_large_family(net)
    with warnings.catch_warnings():  # a network being built is shown, not validated
        warnings.simplefilter("ignore", FuncNetWarning)
        try:
            equations = net.equations(indexed=indexed)
            if equations:
                return [(eq.lhs, eq.rhs) for eq in equations]
            expressions = net.expressions(indexed=indexed)
        except FuncNetError:
            return None
    return [(sympy.Symbol(out), expr) for out, links in expressions.items() for expr in links]


def network_latex(net):
    """The equations of a network (or its output expressions) as displayed LaTeX; None if none.

    A network with a family of more than :data:`funcnets.draw.MAX_MEMBERS`
    members is written with ``net.equations(indexed=True)``: one ``Sum`` a
    family sum, whatever the family's size.
    """
    relations = _relations(net)
    if not relations:
        return None
    body = r" \\ ".join(f"{sympy.latex(lhs)} &= {sympy.latex(rhs)}" for lhs, rhs in relations)
    return rf"$$\begin{{aligned}} {body} \end{{aligned}}$$"


def _network_svg(net):
    if not net.layers:  # nothing to draw yet
        return None
    return _picture(draw(net), "svg").decode("utf-8")


def _network_markdown(net, svg, latex):
    parts = []
    if svg is not None:
        alt = _markdown_escape(f"drawing of the network '{net.name}'")
        parts.append(f"![{alt}]({_data_uri(svg.encode('utf-8'), 'image/svg+xml')})")
    if latex is not None:
        parts.append(latex)
    return "\n\n".join(parts) or None


def network_bundle(net, include=None, exclude=None):
    """IPython's mime bundle of a :class:`~funcnets.Network`: SVG drawing, LaTeX equations, both as Markdown.

    The drawing is made once for the SVG and the Markdown entries, and only
    for the types asked for (IPython's ``include`` / ``exclude``).  A network
    with nothing to draw has no picture; one without outputs no equations.
    """
    svg = functools.cache(lambda: _network_svg(net))
    latex = functools.cache(lambda: network_latex(net))
    return _bundle([("image/svg+xml", svg), ("text/latex", latex),
                    ("text/markdown", lambda: _network_markdown(net, svg(), latex()))],
                   include, exclude)


# ---------------------------------------------------------- Simplification
_MARKDOWN_SPECIALS = re.compile(r"([\\`*_{}\[\]<>#|$~])")


def _markdown_escape(text):
    """Text for Markdown (and Jupyter's ``$`` math): backslash its special characters."""
    return _MARKDOWN_SPECIALS.sub(r"\\\1", str(text))


class _Markdown:
    """Markdown pieces of a derivation (the interface of ``simplify.result._Text``), math as ``$$``."""

    def title(self, text):
        return f"#### {_markdown_escape(text)}\n"

    def heading(self, text):
        return f"**{_markdown_escape(text)}**\n"

    def text(self, text):
        return f"{_formulas(text, _markdown_escape)}\n"

    def item(self, text):
        return f"- {_formulas(text, _markdown_escape)}\n"

    def math(self, lhs, rhs=None):
        body = sympy.latex(lhs) + ("" if rhs is None else f" = {sympy.latex(rhs)}")
        return f"$$ {body} $$\n"


def _family_solution(solution):
    """A step's solutions at family level: ``{"alpha_k": Lambda(s, Sum(...))}`` for a tensor step.

    Other steps' solutions are returned as they are; the lazy per-member
    mapping of the tensor step is never iterated.
    """
    if not isinstance(solution, TensorSolutions):
        return solution
    out = {}
    for family, lam in solution.indexed.items():
        k, x = lam.variables
        out[f"{family}_{k}"] = sympy.Lambda(x, lam.expr)
    return out


#: A braced list of names in a condition ("{f_0, f_1, ..., f_79} linearly independent").
_LISTED = re.compile(r"\{([^{}]+)\}")
_MEMBER = re.compile(r"\s*(.+?)_(\d+)\s*")


def _indexed_condition(text):
    """A condition with every braced list of a large family's members written as the family.

    The formulas of a :class:`~funcnets.network.mathtext.MathText` stay formulas.

    >>> _indexed_condition("{f_1, f_0, f_10, f_2, f_3, f_4, f_5, f_6, f_7, f_8, f_9} linearly independent")
    '{f_k : k = 0..10} linearly independent'
    >>> _indexed_condition("{f_0, f_1} linearly independent, {a_0, b_0}")
    '{f_0, f_1} linearly independent, {a_0, b_0}'
    >>> _indexed_condition(MathText("${" + ", ".join(f"g_{i}" for i in range(9)) + "}$ free")).marked
    '${g_k : k = 0..8}$ free'
    """
    def family(match):
        members = [_MEMBER.fullmatch(part) for part in match.group(1).split(",")]
        if len(members) <= MAX_MEMBERS or not all(members) or len({m.group(1) for m in members}) != 1:
            return match.group(0)
        indices = sorted(int(m.group(2)) for m in members)
        if indices != list(range(indices[0], indices[-1] + 1)):
            return match.group(0)
        return f"{{{members[0].group(1)}_k : k = {indices[0]}..{indices[-1]}}}"

    if isinstance(text, MathText):
        return MathText(_LISTED.sub(family, text.marked))
    return _LISTED.sub(family, text)


def _family_level(result):
    """A view of a :class:`~funcnets.Simplification` with every sum over a family kept as one ``Sum``.

    Its conditions name a large family once (``{f_k : k = 0..79}``), not member by member.
    """
    steps = tuple(
        replace(step, solution=_family_solution(step.solution),
                conditions=tuple(_indexed_condition(c) for c in step.conditions))
        for step in result.steps
    )
    network = result.network
    expressions = {out: links[0] for out, links in network.expressions(indexed=True).items()}
    unsolved = tuple(network.equations(indexed=True)) if result.unsolved else ()
    return replace(result, steps=steps, unsolved=unsolved, _cache={"expressions": expressions})


def shown(result):
    """The simplification to print: itself, or its family-level view when a family is large.

    ``str(result)``, :meth:`~funcnets.Simplification.to_latex` and the notebook display
    all print this view, so the three formats say the same.
    """
    if has_large_family(result.original) or has_large_family(result.network):
        return _family_level(result)
    return result


def derivation_markdown(result):
    """The derivation of a :class:`~funcnets.Simplification` as Markdown with ``$$`` math.

    The same text as ``str(result)`` and :meth:`~funcnets.Simplification.to_latex`
    (one derivation, three formats); large families at family level.
    """
    return _derivation(shown(result), _Markdown())


def derivation_latex(result):
    """:meth:`~funcnets.Simplification.to_latex`, large families at family level."""
    return result.to_latex()


# ----------------------------------------------------------- FittedNetwork
#: One table of a summary: ``header`` None for a table of ``key:``, value pairs;
#: ``align`` one letter a column, "l" or "r" (the text summary only).
_Table = namedtuple("_Table", "caption header rows align")


def _number(value):
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _values(array):
    """A coefficient array in one cell: its values when few, else its shape and range."""
    if array.size <= SHOWN_VALUES and array.ndim <= 1:
        return "[" + ", ".join(_number(float(v)) for v in array.ravel()) + "]"
    shape = " x ".join(map(str, array.shape))
    return f"{shape} values in [{_number(float(array.min()))}, {_number(float(array.max()))}]"


def _diagnostics_table(fitted):
    """Method, solver, sizes, rank and condition (and penalty, gauge where they apply), two pairs a row."""
    d = fitted.diagnostics
    pairs = [("Method", d.get("method")), ("Solver", d.get("solver")),
             ("Data rows", d.get("n_equations")), ("Coefficients", d.get("n_coefficients")),
             ("Constraints", d.get("n_constraints")),
             ("Rank", f"{d.get('rank')} of {d.get('n_free', d.get('n_coefficients'))}"),
             ("Condition", d.get("condition"))]
    if d.get("rss") is not None:
        pairs.append(("RSS", ", ".join(_number(float(v)) for v in d["rss"])))
    labels = {"penalty": "Penalty", "gcv": "GCV", "edf": "EDF"}
    pairs += [(label, d[key]) for key, label in labels.items() if d.get(key) is not None]
    if d.get("gauge"):
        pairs.append(("Gauge", ", ".join(f"{k} = {_number(v)}" for k, v in d["gauge"].items())))
    if d.get("step4"):  # the general Step 4's constraints (funcnets.learn.form.step4), also from a file
        pairs.append(("Step 4", ", ".join(d["step4"])))
    if d.get("branch"):  # the branch of the general solution the data chose (learn.solvers.branches)
        pairs.append(("Branch", d["branch"]["chosen"]))
    cells = [[f"{key}:", _number(value)] for key, value in pairs]
    half = (len(cells) + 1) // 2
    rows = [left + right for left, right in zip(cells[:half], cells[half:] + [["", ""]])]
    return _Table(f"FittedNetwork '{fitted.spec.name}'", None, rows, "lrlr")


def _coefficient_tables(fitted):
    """The learned functions, the given ones, and the constants or the tensor coefficient array."""
    form = fitted._form
    functions = [[name, repr(form.bases[name]), _values(fitted.coefficients(name))]
                 for name in form.functions]
    tables = []
    if functions:
        tables.append(_Table("Learned functions", ["function", "basis", "coefficients"], functions, "lll"))
    if form.given_bases:
        given = [[name, repr(basis)] for name, basis in form.given_bases.items()]
        tables.append(_Table("Given functions", ["function", "basis"], given, "ll"))
    if form.tensor is not None:  # the shape and range of the M x N array, not its values
        name = _prefix(fitted.spec.constants[int(form.tensor.order[0, 0])])
        rows, cols = form.tensor.families
        tables.append(_Table(f"Tensor-product coefficients ({rows} x {cols})", ["constants", "values"],
                             [[name, _values(fitted.coefficients(name))]], "ll"))
    elif fitted.spec.constants:
        constants = list(fitted.spec.constants)
        body = [[c, _values(fitted.coefficients(c))] for c in constants[:SHOWN_CONSTANTS]]
        if len(constants) > SHOWN_CONSTANTS:
            body.append([f"... {len(constants) - SHOWN_CONSTANTS} more", ""])
        tables.append(_Table("Constants", ["constant", "value"], body, "ll"))
    return tables


def _errors_table(fitted):
    """Output -> its training errors (every numeric entry of ``fitted.training_errors``)."""
    keys = []
    for errors in fitted.training_errors.values():
        keys += [k for k, v in errors.items() if k not in keys and not isinstance(v, bool)]
    rows = [[out + (" (residual)" if errors.get("residual") else "")]
            + [_number(errors[k]) if k in errors else "" for k in keys]
            for out, errors in fitted.training_errors.items()]
    return _Table("Training errors", ["output"] + keys, rows, "l" + "r" * len(keys))


def _branch_tables(fitted):
    """Every branch of the general solution with its score, the chosen one marked (none or one table)."""
    choice = fitted.diagnostics.get("branch")
    if not choice:
        return []
    rows = []
    for name, s in choice["scores"].items():
        mark = "chosen" if name == choice["chosen"] else ""
        if "bic" in s:
            rows.append([name, str(s["parameters"]), _number(float(s["rss"])), f"{s['bic']:.1f}", mark])
        else:  # the first sentence of why it could not be fitted
            reason = s["error"].split(": ", 1)[0].split(". ", 1)[0]
            rows.append([name, "", "", "", "not fitted: " + (reason[:44] + "..." if len(reason) > 44 else reason)])
    return [_Table("Branches of the general solution (BIC; a near tie to the fewest constants)",
                   ["branch", "constants", "RSS", "BIC", ""], rows, "lrrrl")]


def _fitted_tables(fitted):
    """The tables of a summary: diagnostics, branches chosen among, coefficients, training errors."""
    return [_diagnostics_table(fitted), *_branch_tables(fitted), *_coefficient_tables(fitted),
            _errors_table(fitted)]


def _text_lines(table):
    """``(header line or None, body lines)`` of one table, columns padded to their widest cell."""
    cells = ([table.header] if table.header is not None else []) + table.rows
    widths = [max(len(row[k]) for row in cells) for k in range(len(table.align))]

    def line(row):
        padded = (c.rjust(w) if a == "r" else c.ljust(w) for c, w, a in zip(row, widths, table.align))
        return "   ".join(padded).rstrip()

    return None if table.header is None else line(table.header), [line(row) for row in table.rows]


def fitted_summary(fitted):
    """A fitted network's summary as plain text (statsmodels' ``summary()`` style).

    The tables of :func:`fitted_html`: diagnostics (method, solver, data
    rows, rank, condition, ...), the learned functions with their bases and
    coefficients (an array of more than :data:`SHOWN_VALUES` values as its
    shape and range, as is a tensor-product model's coefficient array), the
    constants, and the training errors; numbers to 4 significant digits.
    """
    tables = _fitted_tables(fitted)
    lines = [_text_lines(table) for table in tables]
    width = max(len(text) for head, body in lines for text in [head or ""] + body)
    width = max(width, len(tables[0].caption))
    out = [tables[0].caption.center(width).rstrip(), "=" * width]
    for table, (head, body) in zip(tables, lines):
        out += [] if table is tables[0] else [table.caption]
        out += [] if head is None else [head, "-" * width]
        out += body + ["=" * width]
    return _Summary("\n".join(out))


class _Summary(str):
    """The text of :func:`fitted_summary`: a ``str`` whose repr is itself, so that it reads at a prompt."""

    def __repr__(self):
        return str(self)


def _html_table(table):
    esc = html.escape
    head = ""
    if table.header is not None:
        head = "<thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in table.header) + "</tr></thead>"

    def cell(k, text):  # the keys of a key-value table are header cells
        tag = "th" if table.header is None and k % 2 == 0 else "td"
        return f"<{tag}>{esc(text)}</{tag}>"

    rows = "".join("<tr>" + "".join(cell(k, c) for k, c in enumerate(row)) + "</tr>" for row in table.rows)
    return f"<table><caption>{esc(table.caption)}</caption>{head}<tbody>{rows}</tbody></table>"


def fitted_html(fitted):
    """A fitted network's summary as HTML tables (those of :func:`fitted_summary`)."""
    return "<div>" + "".join(_html_table(table) for table in _fitted_tables(fitted)) + "</div>"


# ---------------------------------------------------------- BSplineSurface
#: Resolution of a surface's picture: its 8-point tick labels some 11 px high (at 80 dpi, 9 px).
SURFACE_DPI = 100
#: Surfaces with more control points a side are pictured without their control net.
NET_SHOWN = 12
_SURFACE_ERRORS = (("rms_error", "RMS error"), ("mean_error", "mean error"), ("max_error", "max error"))


def _surface_png(surface):
    from .surface.plots import plot_surface  # imports matplotlib: only when a picture is asked for

    fig = plot_surface(surface, control_net=max(surface.size) <= NET_SHOWN, resolution=24)
    fig.set_size_inches(4.8, 4.0)
    return _picture(fig, "png", SURFACE_DPI)


def _surface_facts(surface):
    """``[(label, value)]``: size, degree, dimension, and what ``metadata`` says of the fit."""
    (M, N), (p, q), meta = surface.size, surface.degree, surface.metadata
    facts = [("size", f"{M} x {N} control points"), ("degree", f"({p}, {q})"), ("dimension", str(surface.dim))]
    weights = getattr(surface, "weights", None)  # a NURBSSurface's
    if weights is not None:
        facts.append(("weights", f"{_number(float(weights.min()))} .. {_number(float(weights.max()))}"))
    if "n_points" in meta:
        facts.append(("data points", str(meta["n_points"])))
    if "parameterization" in meta:
        facts.append(("parameterization", str(meta["parameterization"])))
    facts += [(label, _number(float(meta[key]))) for key, label in _SURFACE_ERRORS if key in meta]
    return facts


def _surface_html(surface, png):
    """The picture beside the table of :func:`_surface_facts`."""
    facts = _Table(type(surface).__name__, None, [list(fact) for fact in _surface_facts(surface)], "lr")
    picture = f'<img src="{_data_uri(png, "image/png")}" alt="{type(surface).__name__}">'
    return f'<div style="display: flex; align-items: center; gap: 1em">{picture}{_html_table(facts)}</div>'



def surface_bundle(surface, include=None, exclude=None):
    """IPython's mime bundle of a :class:`~funcnets.surface.BSplineSurface`: a PNG, and it with the facts as HTML."""
    png = functools.cache(lambda: _surface_png(surface))
    return _bundle([("image/png", png), ("text/html", lambda: _surface_html(surface, png()))],
                   include, exclude)
