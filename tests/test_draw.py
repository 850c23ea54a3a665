"""Pictures of networks: layout in the paper's style and files written atomically."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import funcnets as fn  # noqa: E402
from funcnets.draw import _layout, label  # noqa: E402


def test_inputs_left_outputs_right_neurons_between():
    net = fn.models.tensor_product_surface(5, 5)
    pos, _, _ = _layout(net)
    inputs = [pos[n][0] for n in net.inputs]
    outputs = [pos[n][0] for n in net.output_names]
    neurons = [pos[n][0] for n in net.neurons]
    assert max(inputs) < min(neurons) and max(neurons) < min(outputs)
    # no two nodes on the same spot: legible with 38 neurons
    assert len(set(pos.values())) == len(pos)


def test_draw_writes_png_with_labels(tmp_path):
    path = tmp_path / "fig1.png"
    fig = fn.draw(fn.models.tensor_product_surface(5, 5), path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"$s$", "$t$", "$P$", r"$\alpha_{0}$", "$f^{*}_{5}$", r"$\times$", "$+$"} <= texts
    plt.close(fig)


def test_weights_are_written_on_links():
    fig = fn.draw(fn.models.separable(1, 1))
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"$c_{0,0}$", "$c_{1,1}$"} <= texts
    plt.close(fig)


@pytest.mark.parametrize("name,expected", [
    ("alpha_10", r"$\alpha_{10}$"), ("f*_3", "$f^{*}_{3}$"), ("k^-1", "$k^{-1}$"), ("x", "$x$"),
    ("speed", r"$\mathrm{speed}$"), ("P_2_7", "$P_{2,7}$"),
])
def test_labels(name, expected):
    assert label(name) == expected


def test_draw_refuses_other_objects():
    with pytest.raises(fn.ParameterError, match="Network"):
        fn.draw(42)
