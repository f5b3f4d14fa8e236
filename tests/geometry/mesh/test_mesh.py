import numpy as np
import pytest

from shapedna.errors import DegenerateMeshError, EmptyMeshError, MeshError, NonManifoldError
from shapedna.geometry import TriangleMesh, remove_degenerate_triangles
from shapedna.geometry.meshing.polyhedra import disk_mesh, icosphere, square_mesh, torus_mesh

TRI = np.array([[0, 1, 2], [0, 2, 3]])
PTS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)


def test_valid_mesh_is_immutable():
    m = TriangleMesh(PTS, TRI)
    assert m.n_points == 4 and m.n_cells == 2
    with pytest.raises(ValueError):
        m.points[0, 0] = 5.0
    with pytest.raises(AttributeError):
        m.points = PTS
    assert m.area == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("points", "cells", "error", "words"),
    [
        (np.zeros((0, 3)), np.zeros((0, 3), int), EmptyMeshError, "empty"),
        (PTS, np.zeros((0, 3), int), EmptyMeshError, "empty"),
        (PTS[:, :1], TRI, MeshError, "shape"),
        (PTS, TRI[:, :2], MeshError, "shape"),
        (np.where(np.arange(12).reshape(4, 3) == 4, np.nan, PTS), TRI, MeshError, "non-finite"),
        (PTS, np.array([[0, 1, 4]]), MeshError, "indices"),
        (PTS, np.array([[0, 1, -1]]), MeshError, "indices"),
        (PTS, np.array([[0, 1, 1]]), MeshError, "repeat"),
        (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float), np.array([[0, 1, 2]]), DegenerateMeshError, "zero area"),
    ],
)
def test_invalid_input_raises_typed_error(points, cells, error, words):
    with pytest.raises(error, match=words):
        TriangleMesh(points, cells)


def test_degenerate_error_names_cells_and_repair_reports():
    pts = np.vstack([PTS, [[2, 0, 0], [3, 0, 0]]])
    cells = np.vstack([TRI, [[1, 4, 5]]])
    with pytest.raises(DegenerateMeshError) as info:
        TriangleMesh(pts, cells)
    assert list(info.value.cells) == [2]
    assert "drop-degenerate" in str(info.value)
    mesh = TriangleMesh(pts, cells, allow_degenerate=True)
    fixed, report = remove_degenerate_triangles(mesh)
    assert fixed.n_cells == 2 and list(report.removed_cells) == [2]
    assert any("removed 1" in n for n in fixed.notes)


@pytest.mark.parametrize(
    ("mesh", "chi", "closed"),
    [
        (icosphere(resolution=2), 2, True),
        (torus_mesh(resolution=8), 0, True),
        (square_mesh(resolution=5), 1, False),
        (disk_mesh(resolution=4), 1, False),
    ],
)
def test_topology_of_builtin_shapes(mesh, chi, closed):
    assert mesh.euler_characteristic == chi
    assert mesh.is_closed == closed
    assert mesh.is_manifold and mesh.is_orientable and mesh.is_consistently_oriented
    assert mesh.n_components == 1


def test_boundary_edges_of_square():
    m = square_mesh(resolution=5)
    assert len(m.boundary_edges) == 20
    assert m.boundary_edges.shape == (20, 2)


def test_components_of_disjoint_union():
    a = icosphere(resolution=1)
    pts = np.vstack([a.points, a.points + 5])
    cells = np.vstack([a.cells, a.cells + a.n_points])
    m = TriangleMesh(pts, cells)
    assert m.n_components == 2
    assert set(np.unique(m.component_labels)) == {0, 1}
    assert m.euler_characteristic == 4


def test_nonmanifold_edge_and_bowtie_vertex():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    fin = TriangleMesh(pts, np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]]))
    assert not fin.is_manifold
    assert fin.nonmanifold_edges.tolist() == [[0, 1]]
    with pytest.raises(NonManifoldError, match="more than two triangles"):
        fin.check_manifold_edges()
    bow = TriangleMesh(
        np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]], float), np.array([[0, 1, 2], [0, 3, 4]])
    )
    assert bow.nonmanifold_vertices.tolist() == [0]
    assert not bow.is_manifold


def test_mobius_strip_is_not_orientable():
    n = 12
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = []
    for s in (-0.3, 0.3):
        pts.append(
            np.column_stack(
                [(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) * np.sin(t), s * np.sin(t / 2)]
            )
        )
    pts = np.vstack(pts)
    cells = []
    for i in range(n):
        j = (i + 1) % n
        a, b = i, n + i
        if j == 0:  # the half twist swaps the two rims
            c, d = n + j, j
        else:
            c, d = j, n + j
        cells += [[a, c, b], [b, c, d]]
    m = TriangleMesh(pts, np.array(cells))
    assert m.is_manifold
    assert not m.is_orientable
    assert m.euler_characteristic == 0


def test_flipped_triangle_is_orientable_but_inconsistent():
    m = icosphere(resolution=1)
    cells = m.cells.copy()
    cells[3] = cells[3, ::-1]
    flipped = TriangleMesh(m.points, cells)
    assert flipped.is_orientable and not flipped.is_consistently_oriented


def test_close_pairs_by_sorting_equal_the_k_d_tree_pairs():
    # every pair within tol, each once, across cube boundaries of the shifted grids, and none farther
    from scipy.spatial import cKDTree

    from shapedna.geometry.mesh.topology import close_pairs

    rng = np.random.default_rng(3)
    for n, tol in ((500, 0.05), (5000, 0.02)):
        p = rng.uniform(size=(n, 3))
        p[: n // 5] = p[n // 5 : 2 * (n // 5)] + rng.uniform(-1, 1, (n // 5, 3)) * tol * 0.7
        expected = np.unique(np.sort(cKDTree(p).query_pairs(r=tol, output_type="ndarray"), axis=1), axis=0)
        got = close_pairs(p, tol)
        assert len(expected) > n // 10
        np.testing.assert_array_equal(got, expected)


def test_coincident_labels_with_many_equal_points_equal_the_pairwise_components():
    """Equal points are grouped before the pair search: the labels are those of all pairs within tol,
    numbered in the order of each group's first point, with near (not equal) copies chained in too."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components as scipy_components
    from scipy.spatial import cKDTree

    from shapedna.geometry.mesh.topology import coincident_labels

    rng = np.random.default_rng(5)
    base = rng.uniform(size=(300, 3))
    pts = base[rng.integers(0, 300, 6000)]  # every point ~20 times, as the nodes of a tet mesh's cells
    pts[::7] += rng.uniform(-1, 1, (len(pts[::7]), 3)) * 3e-10  # some copies off by rounding-sized amounts
    pts[-1] = [2.0, 2.0, 2.0]  # and a point alone
    tol = 1e-9 * float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    pairs = cKDTree(pts).query_pairs(r=tol, output_type="ndarray")
    n = len(pts)
    expected = scipy_components(sp.coo_array((np.ones(len(pairs)), pairs.T), shape=(n, n)), directed=False)[1]
    got = coincident_labels(pts)
    np.testing.assert_array_equal(got, expected)
    assert got.max() + 1 == len(np.unique(got)) <= 301


def test_own_connected_components_agree_with_scipy():
    """Small graphs get their components without scipy.sparse.csgraph: the same count and labels."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components as scipy_components

    from shapedna.geometry.mesh.topology import connected_components

    rng = np.random.default_rng(1)
    graphs = []
    for _ in range(60):
        n, m = int(rng.integers(1, 300)), int(rng.integers(0, 400))
        graphs.append((n, rng.integers(0, n, m), rng.integers(0, n, m)))
    order = rng.permutation(20000)  # a shuffled path: the longest chain of hooks
    graphs.append((20000, order[:-1], order[1:]))
    for n, u, v in graphs:
        g = sp.coo_array((np.ones(len(u), dtype=np.int8), (u, v)), shape=(n, n))
        ours, theirs = connected_components(g), scipy_components(g, directed=False)
        assert ours[0] == theirs[0] and np.array_equal(ours[1], theirs[1])


def test_fans_of_a_large_bow_tie_mesh_are_counted_without_scipy_and_as_scipy_does(monkeypatch):
    """Two 41k-vertex spheres sharing one vertex (245k corners, above the general own-components size):
    that vertex has two fans, every other one; the own search and scipy's agree on every vertex."""
    from shapedna.geometry.mesh import topology

    s = icosphere(resolution=6)
    n = s.n_points
    top = int(np.argmax(s.points[:, 2]))
    bottom = int(np.argmin(s.points[:, 2]))
    second = s.cells + n
    second[second == bottom + n] = top  # the second sphere's bottom is the first one's top
    cells = np.vstack([s.cells, second])
    assert 3 * len(cells) > topology.OWN_COMPONENTS_UPTO
    own = topology.count_vertex_fans(2 * n, cells)
    monkeypatch.setattr(topology, "FAN_COMPONENTS_UPTO", 0)
    theirs = topology.count_vertex_fans(2 * n, cells)
    np.testing.assert_array_equal(own, theirs)
    assert own[top] == 2 and own[bottom + n] == 0
    assert np.all(np.delete(own, [top, bottom + n]) == 1)


@pytest.mark.parametrize("width", [1, 2, 3, 4, 5])
def test_sorted_rows_and_entity_ids_equal_numpys_sort_and_unique(width):
    from shapedna.geometry.mesh.topology import entity_ids, sorted_rows

    rows = np.random.default_rng(width).integers(0, 30, (5000, width))  # many repeated rows
    np.testing.assert_array_equal(sorted_rows(rows), np.sort(rows, axis=1))
    unique, inverse = entity_ids(rows)
    ref_unique, ref_inverse = np.unique(np.sort(rows, axis=1), axis=0, return_inverse=True)
    np.testing.assert_array_equal(unique, ref_unique)
    np.testing.assert_array_equal(inverse, ref_inverse.ravel())


def test_present_values_and_close_pairs_are_numpys_unique_by_counting_and_by_keys():
    from shapedna.geometry.mesh.topology import close_pairs, present_values

    rng = np.random.default_rng(3)
    for values in (rng.integers(0, 50, 200), rng.integers(0, 5, (7, 3)), np.zeros(0, dtype=np.intp), np.array([9])):
        got = present_values(values)
        np.testing.assert_array_equal(got, np.unique(values))
        assert got.dtype == np.intp
    # three points at one place, two at another, one alone: the pairs within each group, each once, in order
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0], [5, 5, 5.0]])
    np.testing.assert_array_equal(close_pairs(pts, 1e-9), [[0, 2], [0, 4], [1, 3], [2, 4]])
