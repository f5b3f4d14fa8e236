"""Welding closes cracks and never breaks a valid surface, whatever order the vertices come in."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry import load_shape
from shapedna.geometry.mesh.weld import weld_cells
from tests.conftest import SHARED_DATA


def _icosphere(resolution=2):
    m = load_shape("icosphere", resolution=resolution).as_triangle_mesh()
    return np.asarray(m.points), np.asarray(m.cells)


def _reflected_across_an_edge():
    """Two convex icospheres touching along one edge (a supporting plane through it): 2 coincident vertex pairs."""
    p, c = _icosphere()
    a, b = c[0, 0], c[0, 1]
    faces = np.flatnonzero(np.isin(c, [a, b]).sum(axis=1) == 2)  # the two triangles on edge (a, b)
    normals = [np.cross(p[c[f, 1]] - p[c[f, 0]], p[c[f, 2]] - p[c[f, 0]]) for f in faces]
    normal = sum(n / np.linalg.norm(n) for n in normals)
    normal /= np.linalg.norm(normal)
    # reflect across the plane through the edge with that normal: the edge's vertices stay where they are
    q = p - 2.0 * ((p - p[a]) @ normal)[:, None] * normal
    return np.vstack([p, q]), np.vstack([c, c[:, ::-1] + len(p)])


def _touching_at_a_vertex():
    p, c = _icosphere()
    top = int(np.argmax(p[:, 2]))
    q = p.copy()
    q[:, 2] = 2 * p[top, 2] - p[:, 2]  # the mirror image above the top vertex: they touch there only
    return np.vstack([p, q]), np.vstack([c, c[:, ::-1] + len(p)])


def _soup(points, cells):
    """Every triangle with its own three vertices (as STL stores them)."""
    return points[cells.ravel()], np.arange(3 * len(cells)).reshape(-1, 3)


def _shuffled(points, cells, seed):
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(points))
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    return points[perm], inverse[cells][rng.permutation(len(cells))]


def _eigenvalues(points, cells, weld=True, k=12):
    return compute_spectrum((points, cells), k=k, weld=weld).eigenvalues


@pytest.mark.parametrize("make", [_reflected_across_an_edge, _touching_at_a_vertex])
def test_a_surface_touching_itself_keeps_its_sheets_apart_in_any_order(make):
    points, cells = make()
    apart = _eigenvalues(points, cells, weld=False)
    assert np.count_nonzero(np.abs(apart) < 1e-8) == 2  # two spheres: two zero modes
    for seed in range(4):
        p, c = _shuffled(points, cells, seed)
        _, n_welded, kept = weld_cells(p, c)
        assert n_welded == 0 and kept >= 1
        spectrum = compute_spectrum((p, c), k=12)
        np.testing.assert_allclose(spectrum.eigenvalues, apart, rtol=1e-9, atol=1e-9)
        assert any("kept" in note and "apart" in note for note in spectrum.notes)
    # weld="all" (the old rule) joins the sheets: a non-manifold edge or a bow-tie
    p, c = make()
    _, n_welded, kept = weld_cells(p, c, mode="all")
    assert n_welded >= 1 and kept == 0


def test_a_triangle_soup_is_welded_into_its_surface_and_touching_sheets_stay_apart():
    points, cells = _icosphere()
    whole = _eigenvalues(points, cells, weld=False)
    for seed in range(3):
        p, c = _shuffled(*_soup(points, cells), seed)
        np.testing.assert_allclose(_eigenvalues(p, c), whole, rtol=1e-9, atol=1e-9)
    # two spheres touching along an edge, as a soup: each sphere's cracks closed, the touching edge kept apart
    two, two_cells = _reflected_across_an_edge()
    apart = _eigenvalues(two, two_cells, weld=False)
    for seed in range(3):
        p, c = _shuffled(*_soup(two, two_cells), seed)
        _, n_welded, kept = weld_cells(p, c)
        assert n_welded > 0 and kept > 0
        np.testing.assert_allclose(_eigenvalues(p, c), apart, rtol=1e-9, atol=1e-9)


@pytest.mark.skipif(not (SHARED_DATA / "meshes").is_dir(), reason="../shared/data is not there")
@pytest.mark.parametrize("name", ["cow.off", "elephant-with-holes.off"])
def test_valid_real_surfaces_are_read_as_they_are(name):
    """Welding their coincident vertices made bow-ties (λ off by up to 2.7 % and 17 %): now none is made."""
    path = SHARED_DATA / "meshes" / name
    default = compute_spectrum(path, k=10)
    as_read = compute_spectrum(path, k=10, weld=False)
    np.testing.assert_allclose(default.eigenvalues, as_read.eigenvalues, rtol=1e-10, atol=1e-10)
    assert not load_shape(path).nonmanifold_vertices.size
    assert any("non-manifold" in note for note in default.notes)
    assert "weld=manifold" in default.recipe
    everything = compute_spectrum(path, k=10, weld="all")  # the old rule, still there on request
    assert load_shape(path, weld="all").nonmanifold_vertices.size > 0
    assert not np.allclose(everything.eigenvalues, as_read.eigenvalues, rtol=1e-3)


def test_an_stl_file_of_sheets_touching_at_a_vertex_reads_as_the_sheets_apart(tmp_path):
    """meshio merges an STL's repeated vertices before the weld rule decides: the bow-tie it makes is taken
    apart again (two spheres touching at a point are two surfaces: two zero modes, each sphere's spectrum)."""
    meshio = pytest.importorskip("meshio")
    points, cells = _touching_at_a_vertex()
    path = tmp_path / "two.stl"
    meshio.write(path, meshio.Mesh(points, [("triangle", cells)]), binary=True)
    apart = _eigenvalues(points, cells, weld=False)
    shape = load_shape(path)
    assert shape.n_components == 2 and len(shape.nonmanifold_vertices) == 0
    # float32 coordinates in STL: agreement to single precision
    np.testing.assert_allclose(compute_spectrum(path, k=12).eigenvalues, apart, rtol=1e-5, atol=1e-6)
    joined = load_shape(path, weld="all")  # the merged file as meshio gives it: one bow-tie
    assert joined.n_components == 1 and len(joined.nonmanifold_vertices) == 1
