from math import comb

import numpy as np
import pytest

from shapedna.fem import AffineSimplexMap, build_dofmap, lagrange_element
from shapedna.geometry.meshing.polyhedra import disk_mesh, icosphere, square_mesh


@pytest.mark.parametrize("p", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("mesh", [square_mesh(resolution=4), icosphere(resolution=1), disk_mesh(resolution=3)])
def test_dof_count_and_shared_nodes_agree(p, mesh):
    el = lagrange_element(2, p)
    dm = build_dofmap(mesh.n_points, mesh.cells, el)
    v, e, f = len(mesh.used_vertices), len(mesh.edges), mesh.n_cells
    assert dm.n_dofs == v + (p - 1) * e + comb(p - 1, 2) * f
    assert sorted(np.unique(dm.cell_dofs)) == list(range(dm.n_dofs))
    # every global DOF must be the same physical point seen from every cell that has it
    x, _ = AffineSimplexMap(mesh.points, dm.cells).evaluate(el.nodes)
    coords = np.full((dm.n_dofs, 3), np.nan)
    coords[dm.cell_dofs.ravel()] = x.reshape(-1, 3)
    np.testing.assert_allclose(coords[dm.cell_dofs], x, atol=1e-12)


@pytest.mark.parametrize("p", [1, 2, 3, 4])
def test_boundary_dofs_of_square(p):
    n = 4
    mesh = square_mesh(resolution=n)
    el = lagrange_element(2, p)
    dm = build_dofmap(mesh.n_points, mesh.cells, el)
    assert dm.n_boundary_facets == 4 * n
    assert len(dm.boundary_dofs) == 4 * n * p
    x, _ = AffineSimplexMap(mesh.points, dm.cells).evaluate(el.nodes)
    coords = np.zeros((dm.n_dofs, 3))
    coords[dm.cell_dofs.ravel()] = x.reshape(-1, 3)
    on_edge = np.isclose(coords[:, :2], 0).any(axis=1) | np.isclose(coords[:, :2], 1).any(axis=1)
    assert set(np.flatnonzero(on_edge)) == set(dm.boundary_dofs.tolist())


def test_closed_surface_has_no_boundary_dofs():
    mesh = icosphere(resolution=1)
    dm = build_dofmap(mesh.n_points, mesh.cells, lagrange_element(2, 3))
    assert dm.n_boundary_facets == 0 and len(dm.boundary_dofs) == 0


def test_unused_vertices_get_no_dof():
    mesh = square_mesh(resolution=2)
    pts = np.vstack([mesh.points, [[9.0, 9.0, 9.0]]])
    dm = build_dofmap(len(pts), mesh.cells, lagrange_element(2, 1))
    assert dm.n_dofs == mesh.n_points
    assert dm.vertex_dofs[-1] == -1


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_edges_numbered_by_the_mesh_checks_give_the_same_dof_map(degree):
    """A validated mesh hands its edge numbering to the DOF map (cells in any vertex order): the same map."""
    from shapedna.geometry.mesh import topology

    mesh = disk_mesh(resolution=8)
    rng = np.random.default_rng(degree)
    cells = rng.permuted(mesh.cells, axis=1)  # every triangle's vertices in some order
    edges, tri_edges, _ = topology.edge_face_incidence(cells)
    element = lagrange_element(2, degree)
    plain = build_dofmap(len(mesh.points), cells, element)
    given = build_dofmap(len(mesh.points), cells, element, edges=(edges, tri_edges))
    assert plain.n_boundary_facets > 0
    for field in ("cells", "cell_dofs", "vertex_dofs", "boundary_dofs"):
        np.testing.assert_array_equal(getattr(given, field), getattr(plain, field))
    assert (given.n_dofs, given.n_boundary_facets) == (plain.n_dofs, plain.n_boundary_facets)
