"""The mesh checks: what the assembly cannot use is refused up front, with the cells, the file and the remedy."""

import numpy as np
import pytest

from shapedna.errors import DegenerateMeshError, DuplicateCellError, MeshError
from shapedna.geometry import TetMesh, TriangleMesh, remove_degenerate_triangles
from shapedna.geometry.mesh.weld import weld_cells


def test_complex_coordinates_are_refused_not_truncated():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1j, 0]])
    with pytest.raises(MeshError, match="complex"):
        TriangleMesh(pts, [[0, 1, 2]])
    with pytest.raises(MeshError, match="complex"):
        TetMesh(np.vstack([pts, [[0, 0, 1]]]), np.array([[0, 1, 2, 3]]))


def test_sliver_is_refused_by_the_mesh_check_not_the_assembly():
    # a 4 × 4 grid of the unit square and a sliver of height 1e-10 under its bottom edge (2·area/l² = 4e-10)
    x, y = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 5))
    pts = np.column_stack([x.ravel(), y.ravel(), np.zeros(25)])
    v = (np.arange(4)[:, None] * 5 + np.arange(4)).ravel()
    cells = np.vstack([np.column_stack([v, v + 1, v + 6]), np.column_stack([v, v + 6, v + 5])])
    pts = np.vstack([pts, [[0.125, -1e-10, 0]]])
    cells = np.vstack([cells, [[0, 25, 1]]])
    with pytest.raises(DegenerateMeshError, match="drop-degenerate") as info:
        TriangleMesh(pts, cells)
    assert list(info.value.cells) == [32]
    # a well-shaped triangle 1e-13 of the coordinates: its area is rounding noise (ε·1/1e-13 ≈ 2e-3)
    tiny = np.vstack([pts[:25], [[1.0 + 1e-13, 0, 0], [1.0, 1e-13, 0]]])
    with pytest.raises(DegenerateMeshError, match="zero area"):
        TriangleMesh(tiny, np.vstack([cells[:32], [[4, 25, 26]]]))
    # but 1e-9 of the others is a cell of a mesh graded toward a corner, and fine (area good to ~1e-7)
    small = np.vstack([pts[:25], [[1.0 + 1e-9, 0, 0], [1.0, 1e-9, 0]]])
    assert TriangleMesh(small, np.vstack([cells[:32], [[4, 25, 26]]])).n_cells == 33


def test_scale_is_checked_with_the_right_message():
    tri = [[0, 1, 2]]
    for scale in (1e-120, 1e120):
        with pytest.raises(MeshError, match="rescale the coordinates"):
            TriangleMesh(np.eye(3) * scale, tri)
    np.testing.assert_allclose(TriangleMesh(np.eye(3) * 1e20, tri).area, np.sqrt(3) / 2 * 1e40)


def test_repeated_triangle_is_refused_by_validate():
    mesh = TriangleMesh(np.eye(3), [[0, 1, 2], [2, 1, 0]], source="twice.off")
    assert mesh.area == pytest.approx(np.sqrt(3))  # what a spectrum would see: twice the triangle
    with pytest.raises(DuplicateCellError, match=r"twice\.off") as info:
        mesh.validate()
    assert info.value.cells.tolist() == [[1, 0]]
    cube = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    with pytest.raises(DuplicateCellError, match="tetrahedron 1 = tetrahedron 0"):
        TetMesh(cube, [[0, 1, 2, 3], [1, 0, 2, 3]]).validate()


def test_triangle_repeating_a_vertex_is_degenerate_and_can_be_dropped():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    with pytest.raises(DegenerateMeshError, match="1 repeats a vertex"):
        TriangleMesh(pts, [[0, 1, 2], [0, 1, 1]])
    fixed, report = remove_degenerate_triangles(TriangleMesh(pts, [[0, 1, 2], [0, 1, 1]], allow_degenerate=True))
    assert fixed.n_cells == 1 and report.removed_cells.tolist() == [1]


def test_weld_maps_copies_to_the_earliest_vertex_and_keeps_the_points():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1e-14], [1, 1, 0]], float)
    cells = np.array([[0, 1, 2], [3, 4, 2]])
    welded, n, kept = weld_cells(pts, cells)
    assert n == 1 and kept == 0 and welded.tolist() == [[0, 1, 2], [1, 4, 2]]
    far = pts.copy()
    far[3, 2] = 1e-9  # 1e-9 of the diagonal apart: not coincident
    assert weld_cells(far, cells) == (cells, 0, 0)
