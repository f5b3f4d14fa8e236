"""Eigenfunction figures: the front of a surface hides its back; a solid shows its boundary, coloured."""

import io

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from shapedna.cli.main import main
from shapedna.geometry import load_shape
from shapedna.plot import eigenfunction_figure
from shapedna.plot.eigenfunction import surface_triangles
from tests.helpers import drawn_colours


def centre_colour(points, cells, values, view, dx=0.0):
    """RGB at the centre of the single view (moved by ``dx`` of its width), rendered as PNG."""
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    fig = eigenfunction_figure(points, cells, values, views=[view])
    fig.canvas.draw()
    ax = fig.axes[0]
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    image = mpimg.imread(io.BytesIO(buf.getvalue()))
    x0, y0, x1, y1 = ax.bbox.extents
    return image[image.shape[0] - int((y0 + y1) / 2), int((x0 + x1) / 2 + dx * (x1 - x0)), :3]


@pytest.mark.parametrize("shuffle", [False, True])
def test_the_near_side_of_a_sphere_hides_the_far_side(shuffle):
    mesh = load_shape("icosphere", resolution=3)
    pts, tris = mesh.stacked_mesh()
    assert surface_triangles(pts, tris)[1]  # closed and consistent: the far side is culled
    if shuffle:  # inconsistent orientation: no culling, the painter's order alone must hide the far side
        flip = np.random.default_rng(0).random(len(tris)) < 0.5
        tris = np.where(flip[:, None], tris[:, ::-1], tris)
        assert not surface_triangles(pts, tris)[1]
    z = pts[:, 2]  # red on top (z > 0), blue below
    top, bottom = centre_colour(pts, tris, z, (90, 0)), centre_colour(pts, tris, z, (-90, 0))
    assert top[0] > top[2] + 0.3 and bottom[2] > bottom[0] + 0.3


def test_a_solid_is_drawn_by_its_boundary():
    ball = load_shape("ball", resolution=1)  # 7 blocks, numbered separately: their shared faces are inside
    pts, tets = ball.stacked_mesh()
    tris, closed = surface_triangles(pts, tets)
    p = pts[tris]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1).sum()
    volume = np.einsum("ij,ij->", p[:, 0], cross) / 6  # outward faces: the enclosed volume, positive
    assert closed and area == pytest.approx(4 * np.pi, rel=0.05) and volume == pytest.approx(4 * np.pi / 3, rel=0.1)
    cube = load_shape("cube", resolution=3)
    assert len(surface_triangles(*cube.stacked_mesh())[0]) == 6 * 2 * 3**2
    x = cube.points[:, 0] - 0.5  # seen from -y, the face y = 0: blue on the left, red on the right
    left, right = (centre_colour(cube.points, cube.cells, x, (0, -90), dx) for dx in (-0.15, 0.15))
    assert left[2] > left[0] + 0.2 and right[0] > right[2] + 0.2


def test_cli_eigenfunction_of_a_solid_and_spectrum_labels(tmp_path, capsys):
    ef = tmp_path / "ef.png"
    assert main(["plot", "eigenfunction", "cube", "--resolution", "3", "-k", "3", "--index", "1", "-o", str(ef)]) == 0
    colours = drawn_colours(ef)  # λ1 of the cube changes sign: both ends of the diverging colour map are drawn
    assert colours["red"] > 100 and colours["blue"] > 100
    svg = tmp_path / "s.svg"
    args = ["plot", "spectrum", "square", "disk", "-k", "6", "--labels", "unit square,unit disk"]
    assert main([*args, "-o", str(svg)]) == 0
    text = svg.read_text()
    assert "unit square" in text and "unit disk" in text
    capsys.readouterr()
    assert main([*args[:-1], "a,b,c", "-o", str(svg)]) == 1
    assert "3 spectra for 2 inputs" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:  # refused before computing, as a usage error
        main(["plot", "eigenfunction", "sphere", "-o", str(tmp_path / "x.txt")])
    assert usage.value.code == 2 and "must end in one of .png" in capsys.readouterr().err
