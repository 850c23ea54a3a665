"""Pictures: one saver (funcnets._figures.save_figure) for every picture funcnets writes.

Oracles: the files' magic bytes, the folder's listing (nothing half written is
left behind) and the CLI's exit status and stderr.
"""

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import funcnets as fn  # noqa: E402
from funcnets._figures import picture_format, save_figure, supported_formats  # noqa: E402
from funcnets.cli import main  # noqa: E402
from funcnets.surface.plots import plot_selection, plot_surface, plot_surfaces  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
MAGIC = {"png": PNG, "pdf": b"%PDF", "svg": b"<?xml"}


@pytest.fixture(scope="module")
def grid():
    u = np.linspace(0, 1, 12)
    S, T = np.meshgrid(u, u, indexing="ij")
    return np.stack([S, T, np.sin(S + T)], axis=-1)


@pytest.fixture(scope="module")
def surface(grid):
    return fn.surface.fit_surface(grid, params="uniform", size=(4, 4))


@pytest.fixture(scope="module")
def savers(grid, surface):
    """Every public function that saves a picture, as ``save(path)``."""
    selection = fn.surface.select_surface(grid, params="uniform", sizes=[4, 5], degrees=3, cv=2)
    return {
        "draw": lambda path: fn.draw(fn.models.associative(), path),
        "plot_surface": lambda path: plot_surface(surface, points=grid, path=path, resolution=8),
        "plot_surfaces": lambda path: plot_surfaces([surface, surface], path=path),
        "plot_selection": lambda path: plot_selection(selection, path),
    }


SAVERS = ["draw", "plot_surface", "plot_surfaces", "plot_selection"]


# ---------------------------------------------------------------- the format


@pytest.mark.parametrize("name, fmt", [("a.png", "png"), ("a.PNG", "png"), ("a.svg", "svg"),
                                       ("dir.v2/a.pdf", "pdf"), ("a", "png"), ("dir.v2/a", "png")])
def test_the_format_is_the_suffix_and_png_without_one(name, fmt):
    assert picture_format(name) == fmt


@pytest.mark.parametrize("name", ["surf.bmpx", "surf.json", "surf.txt", "a.b.c"])
def test_an_unsupported_suffix_is_a_parameter_error_naming_the_formats(name):
    with pytest.raises(fn.ParameterError) as info:
        picture_format(name)
    message = str(info.value)
    assert message.startswith("Cannot write a picture in the format ")
    assert all(f in message for f in ("png", "svg", "pdf"))
    assert "\n" not in message


def test_the_supported_formats_are_those_matplotlib_writes():
    assert {"png", "svg", "pdf", "eps"} <= set(supported_formats())
    assert "bmpx" not in supported_formats()


# ---------------------------------------------------------------- every saver


@pytest.mark.parametrize("saver", SAVERS)
@pytest.mark.parametrize("name, fmt", [("pic.png", "png"), ("pic", "png"), ("pic.SVG", "svg"),
                                       ("pic.pdf", "pdf")])
def test_every_saver_writes_the_format_of_the_suffix(savers, saver, name, fmt, tmp_path):
    savers[saver](tmp_path / name)
    assert (tmp_path / name).read_bytes().startswith(MAGIC[fmt])
    assert os.listdir(tmp_path) == [name]


@pytest.mark.parametrize("saver", SAVERS)
def test_every_saver_refuses_an_unsupported_suffix_and_writes_nothing(savers, saver, tmp_path):
    with pytest.raises(fn.ParameterError, match=r"Cannot write a picture in the format 'bmpx' "
                                                r"\(surf\.bmpx\)\. Use one of: .*png"):
        savers[saver](tmp_path / "surf.bmpx")
    assert os.listdir(tmp_path) == []


def test_a_failing_save_keeps_the_previous_picture(tmp_path, monkeypatch):
    path = tmp_path / "pic.png"
    fig = Figure()
    fig.subplots().plot([0, 1], [1, 0])
    save_figure(fig, path, dpi=50)
    previous = path.read_bytes()

    def broken(self, handle, **kwargs):
        handle.write(PNG + b"half a picture")
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        save_figure(fig, path, dpi=50)
    assert path.read_bytes() == previous
    assert os.listdir(tmp_path) == ["pic.png"]


# ---------------------------------------------------------------- the CLI


@pytest.fixture
def points_csv(tmp_path, grid):
    path = tmp_path / "pts.csv"
    np.savetxt(path, grid.reshape(-1, 3), delimiter=",", header="x,y,z", comments="")
    return path


@pytest.mark.parametrize("plot", ["surf.bmpx", "surf.json"])
def test_cli_unsupported_picture_suffix_is_one_line_and_status_2(points_csv, plot, tmp_path, capsys,
                                                                 monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["fit-surface", str(points_csv), "--size", "6x6", "--plot", plot]) == 2
    captured = capsys.readouterr()
    suffix = plot.rsplit(".", 1)[1]
    assert captured.err == (
        f"funcnets: error: Cannot write a picture in the format {suffix!r} ({plot}). Use one of: "
        f"{', '.join(supported_formats())} (as the file name's suffix; a name without a suffix "
        "is written as PNG).\n"
    )
    assert "Traceback" not in captured.out + captured.err
    assert sorted(os.listdir(tmp_path)) == ["pts.csv"]


def test_cli_picture_without_suffix_is_png(points_csv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["fit-surface", str(points_csv), "--size", "6x6", "--plot", "surf"]) == 0
    assert "wrote surf" in capsys.readouterr().out
    assert (tmp_path / "surf").read_bytes().startswith(PNG)
    assert sorted(os.listdir(tmp_path)) == ["pts.csv", "surf"]


def test_cli_draw_svg(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["draw", "associative", "-o", "net.svg"]) == 0
    assert (tmp_path / "net.svg").read_bytes().startswith(MAGIC["svg"])


# ---------------------------------------------------------------- import cost


def test_import_funcnets_does_not_import_matplotlib():
    code = ("import sys, funcnets; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
