"""The HTML page of a reproduction (funcnets.surface.report_html and ``reproduce --html``)."""

import base64
from html.parser import HTMLParser

import pytest

from funcnets.cli import main
from funcnets.surface import paper
from funcnets.surface.report_html import (AMBIGUITIES, DEVIATION_COLOURS, deviation_class,
                                          html_report)
from funcnets.surface.reproduce import reproduce
from test_bad_inputs import run_cli_expecting

PAPER_TABLES = [(name, which) for name in paper.SURFACES for which in ("train", "test")]


class Page(HTMLParser):
    """The parts of a page the tests look at: title, tables (cells by row), images, links, ids."""

    def __init__(self, text):
        super().__init__()
        self.title, self.tables, self.images, self.links, self.ids, self.tags = "", {}, [], [], {}, []
        self._stack, self._table, self._cell = [], None, None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append(tag)
        self._stack.append(tag)
        if "id" in attrs:
            self.ids[attrs["id"]] = tag
        if tag == "table":
            self._table = self.tables.setdefault(attrs.get("id", f"table #{len(self.tables)}"), [])
        elif tag == "tr":
            self._table.append([])
        elif tag in ("td", "th"):
            self._cell = {"tag": tag, "class": attrs.get("class", ""), "text": []}
            self._table[-1].append(self._cell)
        elif tag == "img":
            self.images.append(attrs.get("src", ""))
        for name in ("href", "src"):
            if name in attrs and tag != "img":
                self.links.append(attrs[name])

    def handle_endtag(self, tag):
        while self._stack and self._stack.pop() != tag:
            pass
        if tag in ("td", "th"):
            self._cell = None

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if tag != "img" and self._stack:
            self._stack.pop()

    def handle_data(self, data):
        if self._stack and self._stack[-1] == "title":
            self.title += data
        if self._cell is not None:
            self._cell["text"].append(data.strip())

    def text_of(self, element_id):
        """The text of every cell of a table, row by row."""
        return [[" ".join(filter(None, c["text"])) for c in row] for row in self.tables[element_id]]


@pytest.fixture(scope="module")
def result():
    return reproduce(seed=0)  # the only setting the reproduction has; about 3 s


@pytest.fixture(scope="module")
def text(result):
    return html_report(result)


@pytest.fixture(scope="module")
def page(text):
    return Page(text)


def test_title_names_the_paper_and_the_seed(page):
    assert "Iglesias" in page.title and "seed 0" in page.title


@pytest.mark.parametrize("name, which", PAPER_TABLES)
def test_one_table_per_paper_table_rows_M_and_mean_rms_per_N(page, name, which):
    rows = page.tables[f"table-{paper.published_table(name, which)['table']}"]
    assert len(rows) == 2 + len(paper.SIZES)  # N, then mean / RMS, then one row per M
    n = len(paper.SIZES)
    assert [len(r) for r in rows] == [1 + n, 2 * n] + [1 + 2 * n] * n
    assert [r[0]["text"] for r in rows[2:]] == [[str(M)] for M in paper.SIZES]


@pytest.mark.parametrize("name, which", PAPER_TABLES)
def test_cells_show_ours_over_the_published_shaded_by_the_deviation(page, result, name, which):
    pub = paper.published_table(name, which)
    rows = page.tables[f"table-{pub['table']}"][2:]
    for i in range(len(paper.SIZES)):
        for j in range(len(paper.SIZES)):
            for k, (measure, digits) in enumerate((("mean", 4), ("rms", 5))):
                cell = rows[i][1 + 2 * j + k]
                ours, published = result.tables[name][which][measure][i, j], pub[measure][i][j]
                assert cell["text"] == [f"{ours:.{digits}f}", f"{published:.{digits}f}"]
                assert f"d{deviation_class(ours, published)}" in cell["class"].split()


def test_shading_uses_several_classes_and_marks_the_best_sizes(page, result):
    classes = [c["class"] for rows in page.tables.values() for row in rows for c in row]
    assert len({c.split()[0] for c in classes if c.startswith("d")}) >= 4
    rows = page.tables["table-2"]
    i = paper.SIZES.index(result.best["I"][0])
    j = paper.SIZES.index(result.best["I"][1])
    assert [("best" in c["class"].split()) for c in rows[2 + i][1:]] == [k // 2 == j for k in range(10)]
    assert sum("best" in c.split() for c in classes) == 2 * 2 * len(paper.SURFACES)


def test_deviation_class_bounds():
    assert [deviation_class(x, 1.0) for x in (1.0, 0.995, 1.015, 0.97, 1.07, 0.8, 1.25, 3.0)] == [
        0, 0, 1, 2, 3, 4, 5, 5]


def test_legend_gives_every_shade_and_what_it_measures(text, page):
    assert page.ids["legend"] == "section"
    legend = text[text.index('id="legend"'):text.index('id="tables"')]
    assert legend.count('class="swatch"') == len(DEVIATION_COLOURS)
    assert all(colour in legend for colour in DEVIATION_COLOURS)
    assert "|ours - published| / published" in legend and "25 % or more" in legend


def test_best_sizes_ours_beside_the_papers(page, result):
    rows = page.text_of("best-sizes")
    assert len(rows) == 1 + len(paper.SURFACES)
    for row, name in zip(rows[1:], paper.SURFACES):
        assert row[:2] == [name, str(result.best[name])]
        assert row[3] == ("yes" if list(result.best[name]) in paper.published()["best"][name] else "no")


def test_table3_six_by_six_ours_published_and_table1(page, result):
    rows = page.tables["table-3"]
    assert [len(r) for r in rows] == [7] * 7
    true = paper.published()["table1_control_points"]
    cell = rows[1 + 3][1 + 3]  # the point the noise moved most in the paper, Table 1 z = 1
    assert cell["text"] == [f"{result.control_points_I[3, 3, 2]:.4f}",
                            f"{paper.published()['table3_control_points'][3][3][2]:.4f}",
                            f"Table 1: {true[3][3][2]:g}"]


def test_every_figure_is_embedded_and_nothing_is_loaded(page, text):
    assert len(page.images) == 3
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.partition(",")[2])[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"fig1", "fig2", "fig3"} <= set(page.ids)
    assert all(link.startswith("#") for link in page.links)
    assert not {"script", "link", "iframe", "object"} & set(page.tags)
    assert "url(" not in text and "@import" not in text


def test_ambiguities_section_has_every_settled_reading(page):
    assert page.ids["settled-ambiguities"] == "section"
    rows = page.text_of("ambiguities")
    assert len(rows) == 1 + len(AMBIGUITIES)
    assert "Degree 3" in rows[1][2] and "(-0.05, 0.05)" in rows[3][2]


def test_text_is_escaped(page, text):
    rms = next(row for row in page.text_of("ambiguities") if row[0] == 'The "RMS" column')
    assert "mean <= sqrt(n) RMS" in rms[2]  # read back as written
    assert "mean &lt;= sqrt(n) RMS" in text and "<=" not in text


# ---------------------------------------------------------------- the command


def test_cli_html_writes_the_page_and_the_figures(tmp_path, capsys):
    out, figures = tmp_path / "report.html", tmp_path / "figures"
    assert main(["reproduce", "iglesias2004", "--html", str(out), "--figures", str(figures)]) == 0
    page = Page(out.read_text(encoding="utf-8"))
    assert len(page.images) == 3 and "table-10" in page.tables
    assert sorted(p.name for p in figures.iterdir()) == ["fig1.png", "fig2.png", "fig3.png"]
    assert f"wrote {out}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures", "report.html"]  # no temporary left


@pytest.mark.parametrize("path, fragment", [
    ("no/such/folder/report.html", "No such file or directory: no/such/folder/report.html"),
    (".", "Is a directory: ."),
])
def test_cli_html_bad_path_is_one_line_before_the_run(path, fragment, capsys, tmp_path, monkeypatch):
    def not_run(seed=0):
        raise AssertionError("the path is checked before the reproduction runs")

    monkeypatch.setattr("funcnets.surface.reproduce.reproduce", not_run)
    argv = ["reproduce", "iglesias2004", "--html", path]
    run_cli_expecting(argv, fragment, 2, capsys, tmp_path, monkeypatch)
    assert not (tmp_path / "no").exists()


def test_the_tables_of_a_pair_grow_to_share_the_page(text):
    # each pair of Tables 2-10 sits in a flex row; without growing, two tables of five N took
    # about 400 px each of a 1400 px page
    import re

    css = text[text.index("<style>"):text.index("</style>")]
    assert re.search(r"\.pair > table\.paper-table \{ flex: 1 1 \d+em; \}", css)
    assert 'class="pair"><table id="table-2" class="paper-table">' in text.replace("\n", "")


def test_fig1_and_fig2_show_at_one_scale_so_their_circles_and_letters_match(text, result):
    """Each picture is shown at its size in print (96 px an inch): Fig. 1 is not shrunk more than Fig. 2.

    Before, both were squeezed into 560 px of height, which drew the taller Fig. 1 at a smaller
    scale than Fig. 2 beside it (its letters some 11 px high).
    """
    import re

    from funcnets.surface.report_html import reproduction_figures

    dpi = {f.name: f.dpi for f in reproduction_figures(result)}
    shown = {}
    for name, src, width in re.findall(r'<figure id="(fig\d)"><img src="([^"]+)" width="(\d+)"', text):
        png = base64.b64decode(src.partition(",")[2])
        pixels = int.from_bytes(png[16:20], "big")
        shown[name] = int(width) / pixels * dpi[name]  # CSS px an inch of the picture
    assert set(shown) == {"fig1", "fig2", "fig3"}
    assert all(abs(scale - 96) < 0.5 for scale in shown.values()), shown
    assert "max-height" not in text[text.index("<style>"):text.index("</style>")]
