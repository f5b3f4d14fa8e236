"""MDS labels never overlap (measured on the drawn figure's text extents); names lose their folders."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from shapedna.plot import display_name, mds_figure, short_names

#: The README demo's MDS map (17 shapes, P2, k = 30, slope normalization): eight labels overlapped here.
DEMO = {
    "sphere": (9.8327, -2.1857),
    "ellipsoid:a=1,b=1,c=1.3": (3.9629, -0.6913),
    "ellipsoid:a=1,b=0.8,c=1.2": (2.6419, 0.1508),
    "torus:R=2,r=1": (0.3421, -0.5410),
    "torus:R=2,r=0.6": (2.9911, 8.1241),
    "cylinder:radius=1,height=2": (-0.2289, -0.8113),
    "cylinder:radius=1,height=3": (-2.1452, -0.4888),
    "hemisphere": (-5.1780, 2.7914),
    "cap:radius=1,angle=1": (-0.7487, -1.0002),
    "disk": (-0.0801, -0.6885),
    "annulus:a=0.5,b=1": (-0.2502, 2.3501),
    "square": (-3.8330, -1.3905),
    "rectangle:a=1,b=2": (-1.2684, 0.0578),
    "random-bspline-patch-1": (-2.2633, -1.0095),
    "random-bspline-patch-2": (-0.5826, -1.5155),
    "random-bspline-patch-3": (-0.7961, -2.0346),
    "random-bspline-patch-4": (-2.3964, -1.1171),
}


def drawn_texts(fig):
    """The texts of the figure's axes with their boxes in display pixels (text only, without leader lines)."""
    from matplotlib.text import Text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    return ax, [(t.get_text(), Text.get_window_extent(t, renderer)) for t in ax.texts]


def overlapping_pairs(boxes):
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[:i] if ba.overlaps(bb)]


def check_map(coords, labels, **kw):
    """Draw the map; every label is shown once (on the plot or in the key) and no two text boxes overlap."""
    import matplotlib.pyplot as plt

    fig = mds_figure(np.asarray(coords), labels, **kw)
    ax, texts = drawn_texts(fig)
    assert overlapping_pairs(texts) == []
    shown = "\n".join(t for t, _ in texts)
    for label in labels:
        assert label in shown
    inside = ax.bbox
    on_plot = [(t, b) for t, b in texts if inside.contains(b.x0, b.y0)]
    for _, b in on_plot:  # the labels stay inside the axes (off the tick labels and the title)
        assert inside.x0 <= b.x0 and b.x1 <= inside.x1 and inside.y0 <= b.y0 and b.y1 <= inside.y1
    plt.close(fig)
    return texts


def test_demo_map_labels_do_not_overlap():
    groups = ["B-spline patch" if x.startswith("random") else x.split(":")[0] for x in DEMO]
    texts = check_map(list(DEMO.values()), list(DEMO), explained=0.483, groups=groups)
    assert sum(t in DEMO for t, _ in texts) >= 14  # most labels sit beside their points, not in a key


def test_a_crowded_cluster_gets_numbers_and_a_key():
    grid = 0.2 * np.stack(np.meshgrid(np.arange(5), np.arange(5)), axis=-1).reshape(-1, 2)[:24]  # 2 % apart
    coords = np.vstack([grid, [[5.0, 5.0], [-5.0, 4.0]]])
    labels = [f"shape-with-a-long-name-{i}" for i in range(len(coords))]
    texts = check_map(coords, labels)
    key = [t for t, _ in texts if "\n" in t or t.startswith("1  ")]
    assert key and "shape-with-a-long-name-" in key[0]
    assert "shape-with-a-long-name-24" in [t for t, _ in texts]  # the isolated points keep their labels


def test_names_lose_their_folders_but_stay_distinct():
    assert display_name("/work/shared/data/meshes/cylinder.off") == "cylinder.off"
    assert display_name("polygon:/tmp/golden/L.txt") == "polygon:L.txt"
    assert display_name("ellipsoid:a=1,b=1,c=1.3") == "ellipsoid:a=1,b=1,c=1.3"
    assert display_name(r"C:\data\bunny.off") == "bunny.off"
    assert short_names(["/a/x.off", "/b/x.off", "/c/y.off"]) == ["/a/x.off", "/b/x.off", "y.off"]
