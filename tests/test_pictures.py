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


# ---------------------------------------------------------------- legible at the size shown


def _rendered(fig):
    """The renderer of ``fig`` after drawing it with Agg (the figures are made without pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _overlaps(boxes):
    return [(a, b) for k, a in enumerate(boxes) for b in boxes[k + 1:] if a.overlaps(b)]


def test_fig3_tick_labels_do_not_run_together():
    u = np.linspace(0, 1, 10)
    S, T = np.meshgrid(2 * u - 1, 2 * u - 1, indexing="ij")
    grid = np.stack([S, T, np.sin(2 * S) * T], axis=-1)
    surf = fn.surface.fit_surface(grid, params="uniform", size=(5, 5))
    fig = plot_surfaces([surf] * 4, titles=["I", "II", "III", "IV"])
    _rendered(fig)
    # mplot3d reports stale extents for its tick labels, so the check is on what makes them
    # run together: at 10 x 4.6 inches for two panels, more than five labels of "-0.75" per axis
    for ax in fig.axes:
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim()), (ax.zaxis, ax.get_zlim())):
            shown = [v for v in axis.get_majorticklocs() if lo <= v <= hi]
            assert 2 <= len(shown) <= 5
            assert all(t.get_fontsize() <= 8 for t in axis.get_ticklabels())


def test_plot_surface_draws_a_light_subsample_of_a_large_cloud():
    from funcnets.surface.plots import MAX_DRAWN_POINTS

    rng = np.random.default_rng(0)
    xy = rng.random((5000, 2))
    points = np.c_[xy, xy[:, 0] * xy[:, 1]]
    surf = fn.surface.fit_surface(points, params="xy", size=(4, 4))
    ax = plot_surface(surf, points=points, control_net=False, resolution=8).axes[0]
    (cloud,) = ax.collections[1:]  # the shaded surface, then the data
    assert len(cloud.get_offsets()) <= MAX_DRAWN_POINTS and cloud.get_alpha() < 1
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        f"data ({len(cloud.get_offsets())} of 5000 shown)"]


def test_the_numbers_of_a_heat_map_fit_their_cells():
    from funcnets.surface.plots import plot_error_table

    sizes = list(range(4, 13))
    table = 0.0150 + 0.0001 * np.add.outer(np.arange(9), np.arange(9)) ** 1.5  # 0.015 .. 0.0216
    table[8, 8] = np.nan  # a size that could not be fitted: no number
    ax = plot_error_table(table, sizes, sizes, title="cv rms", best=(5, 4)).axes[0]
    renderer = _rendered(ax.figure)
    cell = ax.transData.transform([1, 0])[0] - ax.transData.transform([0, 0])[0]
    boxes = [t.get_window_extent(renderer) for t in ax.texts]
    assert len(boxes) == 80 and max(b.width for b in boxes) < 0.9 * cell and not _overlaps(boxes)
    assert ax.get_title() == r"cv rms ($\times 10^{-2}$)"  # the common power of ten, said once
    texts = [t.get_text() for t in ax.texts]
    assert "1.5" in texts and all(len(t) <= 4 for t in texts)  # 0.015 written 1.5 (units of 1e-2)
    np.testing.assert_allclose([float(t) for t in texts], 100 * table.ravel()[:80], rtol=5e-3)


def test_the_selection_tables_stand_two_a_row_so_a_page_width_keeps_them_readable(grid):
    """A row of four heat maps scaled to a 600 px column wrote their numbers some 3 px high."""
    selection = fn.surface.select_surface(grid, params="uniform", sizes=[4, 5], degrees=3, cv=2)
    fig = plot_selection(selection)
    maps = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>" and ax.texts]
    assert len(maps) == len(selection.tables) >= 3
    columns = {round(ax.get_position().x0, 3) for ax in maps}
    assert len(columns) == 2 and fig.get_size_inches()[0] < 9
    numbers = [t for ax in maps for t in ax.texts]
    assert min(t.get_fontsize() for t in numbers) >= 8


def test_the_gcv_curve_has_a_log_score_axis_only_when_the_scores_span_a_decade():
    from types import SimpleNamespace

    from funcnets.surface.plots import plot_gcv

    weights = np.logspace(-8, -1, 15)
    for scores, scale in ((2.6e-3 + 2e-4 * np.cos(np.log(weights)), "linear"),
                          (1e-3 * (1 + (np.log10(weights) + 4) ** 2), "log")):
        fit = SimpleNamespace(metadata={"gcv_curve": {"weights": list(weights), "scores": list(scores)},
                                        "smoothing": 1e-4, "edf": 12.0})
        ax = plot_gcv(fit).axes[0]
        assert ax.get_yscale() == scale and ax.get_xscale() == "log"
