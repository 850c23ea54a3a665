"""Pictures of networks: layout in the paper's style and files written atomically."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import funcnets as fn  # noqa: E402
from funcnets.draw import MAX_MEMBERS, _display_graph, _layout, label  # noqa: E402


def test_inputs_left_outputs_right_neurons_between():
    net = fn.models.tensor_product_surface(5, 5)
    pos, _, _ = _layout(_display_graph(net, MAX_MEMBERS))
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


def test_large_families_are_drawn_as_one_node_each_and_small_ones_expanded():
    fig1 = fn.models.tensor_product_surface(79, 79)
    g = _display_graph(fig1, MAX_MEMBERS)
    texts = {g.nodes[n]["text"] for n in g.nodes}
    assert {r"$\alpha_{0..79}$", "$f^{*}_{0..79}$", r"$\beta_{0..79}$", "$f_{0..79}$"} <= texts
    assert len(g) == 2 + 4 + 2 + 2 + 1  # inputs, four families, two product groups, two sums, output
    fig2 = fn.simplify(fig1).network
    g2 = _display_graph(fig2, MAX_MEMBERS)
    assert len(g2) == 2 + 2 + 1 + 1 and r"$\Sigma P_{ij}$" in {g2.nodes[n]["text"] for n in g2.nodes}
    assert len(_display_graph(fig1, None)) == len(fig1._graph)  # None expands every member
    small = fn.models.tensor_product_surface(3, 3)
    assert len(_display_graph(small, MAX_MEMBERS)) == len(small._graph)


def test_a_large_surface_network_draws_quickly_enough_to_read(tmp_path):
    fig = fn.draw(fn.simplify(fn.models.tensor_product_surface(79, 79)), tmp_path / "fig2.svg")
    assert (tmp_path / "fig2.svg").stat().st_size > 0
    plt.close(fig)


def test_a_small_tensor_neuron_is_drawn_as_the_papers_fig2():
    fig2 = fn.simplify(fn.models.tensor_product_surface(2, 2)).network
    g = _display_graph(fig2, MAX_MEMBERS)
    texts = [g.nodes[n]["text"] for n in g.nodes]
    assert texts.count(r"$\times$") == 9 and texts.count("$+$") == 1
    weights = {w for _, _, w in g.edges(data="weight") if w}
    assert weights == {f"P_{i}_{j}" for i in range(3) for j in range(3)}


def test_fig2_groups_the_families_as_the_paper_does():
    # the f family above the f* family, the products in row-major order between them and the sum
    fig2 = fn.simplify(fn.models.tensor_product_surface(2, 3)).network
    g = _display_graph(fig2, MAX_MEMBERS)
    pos, _, _ = _layout(g)
    ranked = [n for n in g.nodes if "rank" in g.nodes[n]]
    members = sorted((n for n in ranked if isinstance(g.nodes[n]["rank"], tuple) and not isinstance(n, tuple)),
                     key=lambda n: -pos[n][1])
    assert [g.nodes[n]["rank"] for n in members] == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (1, 3)]
    products = sorted((n for n in ranked if isinstance(n, tuple)), key=lambda n: -pos[n][1])
    assert [n[1:] for n in products] == [(i, j) for i in range(3) for j in range(4)]


def test_no_edge_of_the_associativity_drawing_passes_through_another_node():
    from funcnets.draw import _bend, _bezier, _control, _radius

    g = _display_graph(fn.models.associative(), MAX_MEMBERS)
    pos, _, _ = _layout(g)
    t = np.linspace(0, 1, 200)
    for u, v in g.edges:
        curve = _bezier(pos[u], _control(pos[u], pos[v], _bend(g, pos, u, v)), pos[v], t)
        for node in g.nodes:
            if node not in (u, v) and g.nodes[node]["kind"] == "neuron":
                assert np.linalg.norm(curve - np.array(pos[node]), axis=1).min() > _radius(g, node)
    straight = [(u, v) for u, v in g.edges if _bend(g, pos, u, v) == 0.0]
    assert len(straight) == len(g.edges) - 2  # only x -> F(x, .) and w -> F(., w) skip a layer


def test_fig2_is_titled_as_the_simplified_network_and_its_weights_read_level():
    net = fn.models.tensor_product_surface(2, 2)
    assert fn.draw(net).axes[0].get_title() == "tensor_product_surface(2, 2)"
    fig2 = fn.draw(fn.simplify(net))
    assert fig2.axes[0].get_title() == "tensor_product_surface(2, 2), simplified"
    weights = [t for t in fig2.axes[0].texts if t.get_text().startswith("$P_")]
    assert len(weights) == 9
    assert all(t.get_rotation() == 0 and t.get_fontsize() >= 9 and t.get_bbox_patch() for t in weights)
    plt.close("all")


def test_each_weight_of_fig2_is_written_next_to_the_product_it_weighs():
    """A reader takes a weight for the product nearest to it: that must be the link's own tail."""
    net = fn.simplify(fn.models.tensor_product_surface(2, 2))
    ax = fn.draw(net).axes[0]
    g = _display_graph(net.network, MAX_MEMBERS)
    pos, _, _ = _layout(g)
    tails = {w: u for u, _, w in g.edges(data="weight") if w}
    for text in ax.texts:
        if not text.get_text().startswith("$P_"):
            continue
        name = next(w for w in tails if label(w) == text.get_text())
        xy = np.array(text.get_position())
        nearest = min((n for n in g.nodes if g.nodes[n]["kind"] == "neuron"),
                      key=lambda n: np.linalg.norm(np.array(pos[n]) - xy))
        assert nearest == tails[name], f"{name} is written next to {nearest}, not {tails[name]}"
    plt.close("all")


def test_every_new_drawing_has_one_scale_and_no_blank_margin():
    """Inches per layout unit are the same in Fig. 1 and Fig. 2, and the axes fill the figure's height."""
    scales = []
    for obj in (fn.models.tensor_product_surface(2, 2), fn.simplify(fn.models.tensor_product_surface(2, 2)),
                fn.models.associative()):
        fig = fn.draw(obj)
        ax = fig.axes[0]
        box = ax.get_position()
        width_in, height_in = fig.get_size_inches()
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        scales.append((box.width * width_in / (x1 - x0), box.height * height_in / (y1 - y0)))
        assert height_in - box.height * height_in < 0.5  # only the title's room above the network
    assert np.allclose(scales, scales[0][0], rtol=1e-6), scales
    plt.close("all")
