"""One self-contained HTML page of a reproduction of Iglesias et al. (2004).

:func:`html_report` turns a :class:`~funcnets.surface.reproduce.Reproduction`
into a page that needs nothing beside it -- no picture files, no scripts, no
network -- for ``funcnets reproduce iglesias2004 --html report.html``.  It holds

* Tables 2 and 4-10 side by side with the published ones: every cell shows
  our value over the paper's and is shaded by its deviation
  ``|ours - published| / published`` (:data:`DEVIATION_BOUNDS`; the page's
  legend gives the classes);
* the best sizes, ours and the paper's;
* Table 3, the control points of Surface I, shaded the same way;
* Figs. 1-3 (:func:`reproduction_figures`), embedded as base64 PNG;
* the readings of the paper the reproduction had to settle
  (:data:`AMBIGUITIES`; docs/reproduction.md gives the evidence).

Text goes through :func:`html.escape`.  The pictures are matplotlib
Figures (never pyplot), imported only when they are drawn.

Examples
--------
>>> deviation_class(0.0085, 0.0085), deviation_class(0.0087, 0.0085), deviation_class(0.012, 0.0085)
(0, 2, 5)
"""

import base64
import io
from html import escape
from typing import NamedTuple

import numpy as np

from .paper import NOISE, N_TEST, N_TRAIN, SIZES, SURFACES, published, published_table
from .reproduce import DEGREE, TOLERANCE
from ..draw import draw
from ..models import tensor_product_surface
from ..simplify import simplify

__all__ = ["html_report", "reproduction_figures", "deviation_class", "PaperFigure",
           "DEVIATION_BOUNDS", "DEVIATION_COLOURS", "AMBIGUITIES"]

#: Upper bounds of the shading classes of ``|ours - published| / published``; the last class is open.
DEVIATION_BOUNDS = (0.01, 0.02, 0.05, 0.10, 0.25)
#: The background of each class, from agreement (white) to a deviation of 25 % or more.
DEVIATION_COLOURS = ("#ffffff", "#fff0db", "#fedcb0", "#fdbf80", "#fb9d5e", "#f57a45")

#: What the paper leaves open and what the reproduction uses: ``(question, the paper, ours)``.
AMBIGUITIES = (
    ("Degree of Surface I and of the fits",
     "The prose gives \"k = l = 3\" and \"third-order\" B-splines, an order (degree 2) by its "
     "eqs. (1)-(2); the Surface II paragraph says \"order 4 (i.e., degree 3)\".",
     f"Degree {DEGREE} for both: it reproduces Tables 2 and 4 to about 1 %, where degree 2 is "
     "some 70 % off and makes 8 x 8 the best size."),
    ("Domain of Surfaces II-IV",
     "Not stated.",
     "[-1, 1] x [-1, 1], x along the rows (M): [0, 1] makes Surfaces III and IV far too easy, "
     "[-2, 2] too hard, and swapping x and y spoils the asymmetric Surface IV."),
    ("Noise",
     "Eq. (9) says both \"variance 0.05\" and \"(-0.05, 0.05)\".",
     f"Uniform on (-{NOISE}, {NOISE}), on z of the training points only; a variance of 0.05 "
     "would make every error at least ten times the published one."),
    ("What the errors are measured against",
     "Not stated.",
     "The noise-free surface, for training and testing points alike: against the noisy points "
     "the mean error could not go below about 0.023, yet Table 2 has 0.0085."),
    ("The \"RMS\" column",
     "Called the root mean squared error.",
     f"sqrt(sum e^2) / n, the true RMS over {N_TRAIN} (256 points) or {N_TEST} (1024 points): "
     "only this gives the published ratios mean / RMS of about 12 and 25.  Table 2's cell "
     "M = N = 4 breaks the bound mean <= sqrt(n) RMS it implies: a misprint."),
    ("Table layout",
     "The text lists each table column by column.",
     "Rows M, columns N: the statement \"(M, N) = (6, 7): 0.0095 and 0.00073\" fixes the "
     "orientation."),
    ("Best size",
     "\"The\" minimum; two answers, (6, 7) and (7, 7), for Surface III.",
     f"The most parsimonious size within {TOLERANCE:.0%} of the smallest testing mean error: "
     "where several sizes represent the surface (all of them for Surface II) the rest is noise."),
)

_CSS = """
body { font-family: system-ui, sans-serif; color: #222;
       margin: 1.5em auto; padding: 0 1em; max-width: 1400px; }
h1 { font-size: 1.5em; } h2 { margin-top: 1.8em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.4em 0 1.2em; font-variant-numeric: tabular-nums; }
caption { text-align: left; font-weight: bold; padding-bottom: 0.3em; }
caption small { font-weight: normal; color: #555; }
th, td { border: 1px solid #bbb; padding: 1px 3px; }
th { background: #f2f2f2; font-size: 0.9em; }
td { text-align: right; font-size: 0.85em; }
td .pub { color: #444; font-size: 0.9em; }
td.best { outline: 3px solid #1f62b4; outline-offset: -3px; }
td.paper-best .pub { font-style: italic; font-weight: bold; }
.pair { display: flex; flex-wrap: wrap; gap: 0 1em; align-items: flex-start; }
.pair > table.paper-table { flex: 1 1 36em; }  /* two tables share the page's width, or one takes it */
table.paper-table td, table.paper-table th { padding: 2px 6px; }
ul.legend { list-style: none; padding: 0; display: flex; flex-wrap: wrap; gap: 0.4em 1.6em; }
.swatch { display: inline-block; width: 2.2em; height: 1.1em; border: 1px solid #999;
          vertical-align: middle; }
#settled-ambiguities td, #settled-ambiguities th { text-align: left; vertical-align: top; font-size: 0.95em; }
figure { margin: 1em 0; } img { max-width: 100%; height: auto; }
figcaption { max-width: 40em; }
"""
_CSS += "".join(f"td.d{k} {{ background: {c}; }}\n" for k, c in enumerate(DEVIATION_COLOURS))


class PaperFigure(NamedTuple):
    """One of the paper's figures drawn for a run: file stem, caption, Figure, raster resolution."""

    name: str
    caption: str
    figure: object
    dpi: int


def reproduction_figures(result):
    """Figs. 1-3 of the paper drawn for a run: the networks and the four fitted surfaces.

    Parameters
    ----------
    result : Reproduction
        A run of :func:`funcnets.surface.reproduce.reproduce`.

    Returns
    -------
    list of PaperFigure
        ``fig1`` (the network of the surface), ``fig2`` (its simplification)
        and ``fig3`` (each surface at our best size), as matplotlib Figures.
    """
    from ..surface.plots import plot_surfaces

    net = tensor_product_surface(2, 2)
    titles = [f"Surface {name}: {result.best[name][0]} x {result.best[name][1]} control points"
              for name in SURFACES]
    fig3 = plot_surfaces([result.surfaces[name] for name in SURFACES], titles)
    return [
        PaperFigure("fig1", f"Fig. 1. The functional network of a surface, {net.name}.", draw(net), 150),
        PaperFigure("fig2", "Fig. 2. The same network simplified (Theorem 1): one tensor product.",
                    draw(simplify(net)), 150),  # titled "..., simplified": not Fig. 1's title
        PaperFigure("fig3", "Fig. 3. The four surfaces fitted at our best sizes.", fig3, 120),
    ]


def deviation_class(ours, paper):
    """The shading class of a cell: 0 under 1 %, ..., 5 for 25 % or more (:data:`DEVIATION_BOUNDS`)."""
    return int(np.searchsorted(DEVIATION_BOUNDS, abs(ours - paper) / abs(paper), side="right"))


def _cell(ours, paper, digits, classes=(), note=""):
    """A ``<td>``: ours over the published value, shaded by the deviation."""
    names = " ".join([f"d{deviation_class(ours, paper)}", *classes])
    tip = f"ours {ours:.{digits}f}, published {paper:.{digits}f}: {100 * (ours / paper - 1):+.1f} %"
    return (f'<td class="{names}" title="{escape(tip)}">{ours:.{digits}f}<br>'
            f'<span class="pub">{paper:.{digits}f}</span>{note}</td>')


def _median_deviation(ours, paper):
    return 100 * float(np.median(np.abs(np.asarray(ours) / np.asarray(paper) - 1)))


def _error_table(result, name, which):
    """One of Tables 2, 4-10: rows M; for every N, a mean and an RMS column."""
    pub = published_table(name, which)
    ours = result.tables[name][which]
    paper_best = [tuple(b) for b in published()["best"][name]]
    points = f"{N_TRAIN**2} training" if which == "train" else f"{N_TEST**2} testing"
    spread = ", ".join(f"{m} {_median_deviation(ours[m], pub[m]):.1f} %" for m in ("mean", "rms"))
    rows = [f'<table id="table-{pub["table"]}" class="paper-table">',
            f"<caption>Table {pub['table']}: Surface {name}, {points} points "
            f"<br><small>median deviation: {escape(spread)}</small></caption>",
            '<tr><th rowspan="2">M \\ N</th>' + "".join(f'<th colspan="2">{N}</th>' for N in SIZES) + "</tr>",
            "<tr>" + "<th>mean</th><th>RMS</th>" * len(SIZES) + "</tr>"]
    for i, M in enumerate(SIZES):
        cells = []
        for j, N in enumerate(SIZES):
            classes = ["best"] * ((M, N) == result.best[name]) + ["paper-best"] * ((M, N) in paper_best)
            cells += [_cell(ours[m][i, j], pub[m][i][j], d, classes) for m, d in (("mean", 4), ("rms", 5))]
        rows.append(f"<tr><th>{M}</th>{''.join(cells)}</tr>")
    return "\n".join(rows + ["</table>"])


def _best_sizes(result):
    """Our best (M, N) of each surface beside the paper's."""
    rows = ['<table id="best-sizes"><caption>Best (M, N)</caption>',
            "<tr><th>surface</th><th>ours</th><th>the paper's</th><th>agree</th></tr>"]
    for name in SURFACES:
        paper = [tuple(b) for b in published()["best"][name]]
        agree = "yes" if result.best[name] in paper else "no"
        shown = " or ".join(str(b) for b in paper)
        rows.append(f"<tr><th>{name}</th><td>{result.best[name]}</td><td>{shown}</td><td>{agree}</td></tr>")
    return "\n".join(rows + ["</table>"])


def _table3(result):
    """Table 3: z of the 6 x 6 control points of Surface I, ours over the paper's, Table 1 below."""
    ours = result.control_points_I
    paper = np.array(published()["table3_control_points"])
    true = np.array(published()["table1_control_points"])
    rows = ['<table id="table-3" class="paper-table">',
            "<caption>Table 3: z of the control points of Surface I</caption>",
            "<tr><th>x \\ y</th>" + "".join(f"<th>{j}</th>" for j in range(ours.shape[1])) + "</tr>"]
    for i in range(ours.shape[0]):
        notes = [f'<br><span class="pub">Table 1: {z:g}</span>' for z in true[i, :, 2]]
        cells = [_cell(ours[i, j, 2], paper[i, j, 2], 4, note=notes[j]) for j in range(ours.shape[1])]
        rows.append(f"<tr><th>{i}</th>{''.join(cells)}</tr>")
    rms = [np.sqrt(np.mean((P[..., 2] - true[..., 2]) ** 2)) for P in (ours, paper)]
    xy = np.max(np.abs(ours[..., :2] - true[..., :2]))
    rows.append(f"</table>\n<p>Below each pair, the noise-free value of Table 1: z minus Table 1 has an "
                f"RMS of {rms[0]:.4f} for ours and {rms[1]:.4f} for the paper's.  x = i and y = j "
                f"equal Table 1 to {xy:.0e}, as the paper finds (they carry no noise).</p>")
    return "\n".join(rows)


def _legend(seed):
    """What a cell shows and what its shading and outline mean."""
    bounds = (0.0, *DEVIATION_BOUNDS)
    labels = [f"{100 * lo:g} to {100 * hi:g} %" for lo, hi in zip(bounds, bounds[1:])]
    labels.append(f"{100 * DEVIATION_BOUNDS[-1]:g} % or more")
    swatches = "".join(f'<li><span class="swatch" style="background: {c}"></span> {escape(t)}</li>'
                       for c, t in zip(DEVIATION_COLOURS, labels))
    return (
        '<section id="legend"><h2>Reading the tables</h2>\n'
        f"<p>Each cell shows our value (top, noise seed {seed}) over the published one (below, grey). "
        "Its background is the deviation |ours - published| / published:</p>\n"
        f'<ul class="legend">{swatches}</ul>\n'
        '<p>A <span style="outline: 3px solid #1f62b4; padding: 0 4px">blue outline</span> marks our '
        "best size; the published values in <b><i>bold italics</i></b> are the paper's best. Our draw "
        "of the noise is not the paper's, so cells dominated by noise (the best sizes, all of "
        "Surface II) can only agree statistically.  Hover over a cell for its signed deviation.</p>"
        "</section>"
    )


def _ambiguities():
    """The settled readings of the paper as a table."""
    rows = ['<section id="settled-ambiguities"><h2>Settled ambiguities</h2>',
            "<p>What the paper leaves open, and the reading the reproduction uses because its own "
            "tables support it (the evidence is in docs/reproduction.md).</p>",
            '<table id="ambiguities"><tr><th>question</th><th>the paper</th><th>the reproduction</th></tr>']
    rows += [f"<tr><th>{escape(q)}</th><td>{escape(p)}</td><td>{escape(o)}</td></tr>"
             for q, p, o in AMBIGUITIES]
    return "\n".join(rows + ["</table></section>"])


def _png_img(figure, dpi, alt):
    """An ``<img>`` of a Figure (a ``data:`` URI of a PNG) at its size in print, 96 CSS px an inch.

    Every picture then shows at the scale it was drawn at, so that Fig. 1 and
    Fig. 2 side by side have the same circles and letters (a picture wider
    than the page shrinks to fit it).
    """
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    png = buffer.getvalue()
    width = int.from_bytes(png[16:20], "big")  # the IHDR chunk: width, then height
    uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return f'<img src="{uri}" width="{round(width * 96 / dpi)}" alt="{escape(alt)}">'


def _figures(figures):
    """The figures, the networks (all but the last) side by side."""
    blocks = [f'<figure id="{f.name}">{_png_img(f.figure, f.dpi, f.caption)}'
              f"<figcaption>{escape(f.caption)}</figcaption></figure>" for f in figures]
    return ('<section id="figures"><h2>Figures</h2>\n<div class="pair">' + "\n".join(blocks[:-1])
            + "</div>\n" + "\n".join(blocks[-1:]) + "</section>")


def html_report(result, figures=None):
    """The page of a run: tables beside the paper's, best sizes, Table 3, figures, ambiguities.

    Parameters
    ----------
    result : Reproduction
        A run of :func:`funcnets.surface.reproduce.reproduce`.
    figures : list of PaperFigure, optional
        The pictures to embed; by default :func:`reproduction_figures` of ``result``.

    Returns
    -------
    str
        One HTML5 document with its style sheet and its pictures inside it; it
        loads nothing else and runs no script.
    """
    figures = reproduction_figures(result) if figures is None else figures
    title = f"Reproduction of Iglesias, Echevarria & Galvez (2004), seed {result.seed}"
    tables = [f'<div class="pair">{_error_table(result, name, "train")}\n{_error_table(result, name, "test")}'
              "</div>" for name in SURFACES]
    body = [
        f"<h1>{escape(title)}</h1>",
        f"<p>{escape(published()['paper'])}.  Every (M, N) in {SIZES[0]}..{SIZES[-1]} x "
        f"{SIZES[0]}..{SIZES[-1]} fitted by funcnets with B-splines of degree {DEGREE}.</p>",
        _legend(result.seed),
        '<section id="tables"><h2>Tables 2 and 4-10: z errors</h2>', *tables, "</section>",
        f'<section id="best"><h2>Best sizes</h2>{_best_sizes(result)}</section>',
        f'<section id="control-points"><h2>Control points of Surface I</h2>{_table3(result)}</section>',
        _figures(figures),
        _ambiguities(),
    ]
    head = f'<meta charset="utf-8">\n<title>{escape(title)}</title>\n<style>{_CSS}</style>'
    body = "\n".join(body)
    return f'<!DOCTYPE html>\n<html lang="en">\n<head>\n{head}\n</head>\n<body>\n{body}\n</body>\n</html>\n'
