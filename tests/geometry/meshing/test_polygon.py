"""Polygonal drums, meshed with grading toward re-entrant corners."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.cli.main import main
from shapedna.errors import ShapeSpecError
from shapedna.geometry.known_spectra import L_SHAPE, rectangle_eigenvalues
from shapedna.geometry.meshing.polygon import interior_angles, polygon_mesh

# Dirichlet eigenvalues of this L-shaped drum (Fox–Henrici–Moler; Trefethen & Betcke 2006); λ3 = 2π² exactly
L_EIGS = np.array([9.6397238440219, 15.197251926454, 2 * np.pi**2, 29.521481114])


def test_l_shape_topology_and_area():
    mesh = polygon_mesh(L_SHAPE, resolution=6)
    assert mesh.area == pytest.approx(3.0, rel=1e-14)
    assert mesh.euler_characteristic == 1 and mesh.is_manifold and mesh.n_components == 1
    np.testing.assert_allclose(np.sort(interior_angles(L_SHAPE)), [np.pi / 2] * 5 + [1.5 * np.pi])


def test_grading_restores_accuracy_at_the_reentrant_corner():
    # uniform: λ1 converges only like h^(4/3) (eigenfunction ~ r^(2/3)); graded (default): far below
    err = {}
    for layers in (0, None):
        lam = compute_spectrum(polygon_mesh(L_SHAPE, resolution=8, corner_layers=layers), k=4, degree=3, bc="dirichlet")
        err[layers] = np.abs(lam.eigenvalues / L_EIGS - 1)
    assert err[0][0] > 1e-4 and np.all(err[None] < 1e-5) and err[0][0] / err[None][0] > 100  # P3: h^6 left


def test_convex_polygon_is_not_graded_and_matches_a_rectangle():
    rect = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float)
    # two coarse triangles, each cut into 32² (h = 1/16 along the long side): P3 error ≈ 1e-8 (h⁶ from 5e-7 at 16)
    lam = compute_spectrum(polygon_mesh(rect, resolution=32), k=5, degree=3, bc="dirichlet").eigenvalues
    np.testing.assert_allclose(lam, rectangle_eigenvalues(2, 1, 5), rtol=5e-8)


def test_clockwise_input_and_bad_polygons():
    a = polygon_mesh(L_SHAPE[::-1], resolution=4)
    assert a.area == pytest.approx(3.0)
    with pytest.raises(ShapeSpecError, match="cross"):
        polygon_mesh(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float))
    with pytest.raises(ShapeSpecError, match="at least 3"):
        polygon_mesh(np.array([[0, 0], [1, 1]], float))


def test_cli_polygon_file(tmp_path, capsys):
    path = tmp_path / "L.txt"
    path.write_text("# an L-shaped drum\n" + "\n".join(f"{x} {y}" for x, y in L_SHAPE) + "\n")
    assert main(["spectrum", f"polygon:{path}", "-p", "3", "-k", "3", "--bc", "dirichlet", "--resolution", "16"]) == 0
    out = capsys.readouterr().out
    assert "9.6397" in out


@pytest.mark.filterwarnings("error")  # said in the message, not as a warning as well
@pytest.mark.parametrize(
    "content, spec_tail, problem",
    [
        ("", "", "no vertices"),
        ("# an outline to come\n\n", "", "no vertices"),
        ("0 0\n1 0\n\xff\xfe 1\n", "", "two numbers 'x y'"),
        ("0 0\n1 0\n1 1\n0 1\n", ",Resolution=3", "unknown parameter 'Resolution'"),
        ("0 0\n1 0\n1 1\n0 1\n", ",corner_layers=1.5", "is not an integer"),
        ("0 0\n1 0\n1 1\n0 1\n", ",h=1e-9", "give a larger h"),
        (
            "\n".join(f"{np.cos(t)} {np.sin(t)}" for t in np.linspace(0, 6.28, 1500, endpoint=False)),
            "",
            "1500 vertices",
        ),
    ],
)
def test_bad_polygon_files_and_parameters_are_one_line(tmp_path, content, spec_tail, problem):
    """Refused up front, before any large array or an hour of ear clipping."""
    from shapedna.errors import MeshFormatError
    from shapedna.geometry import shape_from_spec

    path = tmp_path / "drum.txt"
    path.write_bytes(content.encode("latin-1") if "\xff" in content else content.encode())
    with pytest.raises((ShapeSpecError, MeshFormatError), match=problem):
        shape_from_spec(f"polygon:{path}{spec_tail}")
