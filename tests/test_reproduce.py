"""The reproduction of Iglesias et al. (2004): best sizes, Table 3, tables, JSON, docs."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from funcnets.cli import main
from funcnets.surface import paper
from funcnets.surface.reproduce import format_table3, format_tables, reproduce

DOCS = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def result():
    return reproduce(seed=0)


def test_best_sizes_are_the_papers(result):
    for name in paper.SURFACES:
        assert list(result.best[name]) in paper.published()["best"][name], name


def test_table3_to_the_noise_level(result):
    ours = result.control_points_I
    true = np.array(paper.published()["table1_control_points"])
    published = np.array(paper.published()["table3_control_points"])
    np.testing.assert_allclose(ours[..., :2], true[..., :2], atol=1e-12)  # x, y carry no noise
    d_ours, d_pub = ours[..., 2] - true[..., 2], published[..., 2] - true[..., 2]
    assert np.max(np.abs(d_ours)) < 0.2
    rms_ours, rms_pub = np.sqrt(np.mean(d_ours**2)), np.sqrt(np.mean(d_pub**2))
    assert 0.5 < rms_ours / rms_pub < 2.0


@pytest.mark.parametrize("name", paper.SURFACES)
@pytest.mark.parametrize("which", ["train", "test"])
def test_tables_agree_with_the_published(result, name, which):
    pub = paper.published_table(name, which)
    for measure in ("mean", "rms"):
        dev = np.abs(np.log(result.tables[name][which][measure] / np.array(pub[measure])))
        limit = 0.25 if name == "II" else 0.05  # Surface II is pure noise propagation
        assert np.median(dev) < limit, (name, which, measure)


def test_printed_layout(result):
    text = format_tables(result)
    assert "Table 2. Mean and root mean squared errors of the z-coordinate of the 256 training" in text
    row6 = next(line for line in text.splitlines()[2:8] if line.startswith("6"))
    m, r = result.tables["I"]["train"]["mean"][2, 2], result.tables["I"]["train"]["rms"][2, 2]
    assert f"{m:.4f} ({r:.5f})" in row6
    assert format_table3(result).count("(5, 5,") == 1


def test_cli_json_layout(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["reproduce", "iglesias2004", "--seed", "0", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["paper"] == "iglesias2004" and data["seed"] == 0 and data["sizes"] == [4, 5, 6, 7, 8]
    assert set(data["surfaces"]) == {"I", "II", "III", "IV"}
    one = data["surfaces"]["I"]
    assert one["degree"] == 3 and one["best"] == [6, 6]
    assert np.shape(one["train"]["mean"]) == (5, 5) and np.shape(one["test"]["rms"]) == (5, 5)
    assert np.shape(data["control_points_I"]) == (6, 6, 3)
    assert "Table 10." in capsys.readouterr().out


def test_docs_numbers_are_the_reproduction(result):
    """Every 'ours / published' cell of docs/reproduction.md matches a fresh seed-0 run."""
    text = DOCS.read_text()
    for name in paper.SURFACES:
        for which in ("train", "test"):
            number = paper.published_table(name, which)["table"]
            section = text.split(f"### Table {number}:")[1].split("###")[0]
            for measure, digits in (("mean", 4), ("rms", 5)):
                block = section.split(f"**{measure}**")[1]
                rows = [line for line in block.splitlines() if line.startswith("| **")][:5]
                cells = [re.findall(r"([0-9.]+) / ([0-9.]+)", row) for row in rows]
                ours = np.array([[float(a) for a, _ in row] for row in cells])
                pub = np.array([[float(b) for _, b in row] for row in cells])
                np.testing.assert_allclose(ours, np.round(result.tables[name][which][measure], digits))
                np.testing.assert_allclose(pub, paper.published_table(name, which)[measure], atol=10.0**-digits)
    for name in paper.SURFACES:
        assert f"Best (M, N) of Surface {name}: ours {result.best[name]}" in text
