"""Solids: the same FEM on tetrahedra (J is 3×3), against the exact spectrum of the box."""

from math import comb

import numpy as np
import pytest

from helpers import loglog_slope, rotation
from shapedna import compute_spectrum
from shapedna.errors import DegenerateMeshError, MeshError
from shapedna.geometry.exact import box_eigenvalues
from shapedna.geometry.tetmesh import TetMesh, box_tet_mesh
from shapedna.geometry.topology import entity_ids, local_entities
from shapedna.pipeline import discretize


def test_box_mesh_is_valid_and_conforming():
    m = box_tet_mesh(1.0, 2.0, 0.5, n=3)
    assert m.volume == pytest.approx(1.0, rel=1e-13)
    # boundary faces: two triangles per boundary grid square
    nx, ny, nz = 6, 12, 3
    assert len(m.boundary_faces) == 4 * (nx * ny + ny * nz + nx * nz)
    assert m.n_components == 1


@pytest.mark.parametrize("p", [1, 2, 3])
def test_dofs_and_matrix_properties(p):
    m = box_tet_mesh(n=2)
    a, b, dm = discretize(m, p)
    edges = len(entity_ids(local_entities(m.cells, 2).reshape(-1, 2))[0])
    faces = len(entity_ids(local_entities(m.cells, 3).reshape(-1, 3))[0])
    assert dm.n_dofs == m.n_points + (p - 1) * edges + comb(p - 1, 2) * faces + comb(p - 1, 3) * m.n_cells
    assert b.sum() == pytest.approx(1.0, rel=1e-13)
    scale = abs(a).sum(axis=0).max()
    assert np.abs(a @ np.ones(a.shape[0])).max() < 1e-12 * scale
    assert abs(a - a.T).max() < 1e-14 * scale


RES = {1: (4, 8, 16), 2: (4, 8, 16), 3: (4, 6, 9)}


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_unit_cube_rate_is_2p(p, bc):
    exact = box_eigenvalues(1, 1, 1, 7, bc)
    nz = exact > 0
    errs = []
    for n in RES[p]:
        lam = compute_spectrum(f"cube:resolution={n}", k=7, degree=p, bc=bc).eigenvalues
        assert np.all(lam[nz] >= exact[nz] * (1 - 1e-10))
        errs.append(np.sum(np.abs(lam[nz] - exact[nz]) / exact[nz]))
    slope = loglog_slope(1.0 / np.array(RES[p]), np.array(errs))
    assert abs(slope - 2 * p) <= 0.35, (slope, errs)


def test_rigid_motion_and_scaling_of_a_solid():
    m = box_tet_mesh(1.0, 1.5, 0.7, n=3)
    lam = compute_spectrum(m, k=10, degree=2).eigenvalues
    moved = m.transformed(2.0 * rotation(9), offset=[3.0, 1.0, -2.0])
    np.testing.assert_allclose(compute_spectrum(moved, k=10, degree=2).eigenvalues * 4.0, lam, rtol=1e-9, atol=1e-9)


def test_invalid_tet_meshes():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], float)
    with pytest.raises(DegenerateMeshError):
        TetMesh(pts, np.array([[0, 1, 2, 4]]))  # flat
    with pytest.raises(MeshError, match="repeats"):
        TetMesh(pts, np.array([[0, 1, 1, 3]]))
    flipped = TetMesh(pts, np.array([[1, 0, 2, 3]]))
    assert flipped.volume == pytest.approx(1 / 6) and "reoriented" in flipped.notes[0]
