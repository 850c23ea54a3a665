"""The notebook tutorial (examples/tutorial.ipynb) runs, and shows each object's rich display.

The notebook is committed without outputs (small diffs); nbclient runs it in a
fresh kernel, once per session.
"""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (the 'test' extra has it)")
nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (the 'test' extra has it)")

NOTEBOOK = Path(__file__).resolve().parent.parent / "examples" / "tutorial.ipynb"
#: stderr a cell may write until it is fixed where it comes from: tqdm.auto, imported by
#: funcnets/_progress.py at import time, warns in a kernel without ipywidgets.


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path_factory.mktemp("nb"))}})
    client.execute()
    return nb


def _cell(nb, source):
    """The one code cell whose last line is ``source``."""
    cells = [c for c in nb.cells if c.cell_type == "code" and c.source.strip().splitlines()[-1] == source]
    assert len(cells) == 1, f"{len(cells)} code cells end with {source!r}"
    return cells[0]


def _displayed(cell):
    """The MIME types of the cell's displayed result."""
    results = [o for o in cell.outputs if o.output_type in ("execute_result", "display_data")]
    assert len(results) == 1, f"{cell.source!r} displays {len(results)} results"
    return set(results[0].data)


def test_the_committed_notebook_has_no_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "the tutorial has no code cell"
    assert all(not c.outputs and c.execution_count is None for c in code), \
        "examples/tutorial.ipynb is committed with outputs: clear them (Kernel > Restart & Clear Output)"


def test_a_network_shows_its_drawing_and_equations(executed):
    for source in ("net", "result.network"):
        shown = _displayed(_cell(executed, source))
        assert {"image/svg+xml", "text/latex", "text/markdown"} <= shown, source


def test_a_simplification_shows_its_derivation(executed):
    cell = _cell(executed, "result")
    assert {"text/markdown", "text/latex"} <= _displayed(cell)
    markdown = next(o for o in cell.outputs if o.output_type == "execute_result").data["text/markdown"]
    assert "associativity" in markdown and "General solution" in markdown
    assert r"(so $f^{-1}$ exists)" in markdown and r"with $a \neq 0$" in markdown  # conditions as math
    assert r"Gauge: $x_{0}$ chosen from the data, $a = 1$." in markdown


def test_a_drawing_is_a_picture(executed):
    cell = _cell(executed, "fn.draw(result)")
    assert "image/png" in _displayed(cell)


def test_a_fitted_network_shows_its_summary(executed):
    assert "text/html" in _displayed(_cell(executed, "fitted"))
    printed = _cell(executed, "print(fitted.summary())").outputs[0].text
    assert "Learned functions" in printed and "Polynomial(degree=3" in printed


def test_no_cell_writes_to_stderr(executed):
    for cell in executed.cells:
        for out in getattr(cell, "outputs", []):
            if out.output_type == "stream" and out.name == "stderr":
                assert not out.text.strip(), f"{cell.source!r} wrote {out.text!r}"
