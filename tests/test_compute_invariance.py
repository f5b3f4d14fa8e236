"""The spectrum does not depend on position, orientation, numbering; it scales as 1/s²."""

import numpy as np
import pytest

from shapedna import TriangleMesh, compute_spectrum
from shapedna.geometry.meshing.polyhedra import torus_mesh
from tests.helpers import rotation

MESH = torus_mesh(R=2.0, r=0.7, resolution=10)
K = 25


@pytest.fixture(scope="module", params=[1, 2])
def reference(request):
    p = request.param
    return p, compute_spectrum(MESH, k=K, degree=p).eigenvalues


def _close(a, b):
    scale = b[-1]
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale)


def test_rigid_motion(reference):
    p, lam = reference
    moved = MESH.transformed(rotation(3), offset=[10.0, -4.0, 7.5])
    _close(compute_spectrum(moved, k=K, degree=p).eigenvalues, lam)


def test_reflection(reference):
    p, lam = reference
    _close(compute_spectrum(MESH.transformed(np.diag([1.0, -1.0, 1.0])), k=K, degree=p).eigenvalues, lam)


def test_renumbering_vertices_and_cells(reference):
    p, lam = reference
    rng = np.random.default_rng(7)
    perm = rng.permutation(MESH.n_points)
    inv = np.argsort(perm)
    cells = inv[MESH.cells][rng.permutation(MESH.n_cells)]
    cells = np.roll(cells, 1, axis=1)  # also rotate the vertex order inside each triangle
    shuffled = TriangleMesh(MESH.points[perm], cells)
    _close(compute_spectrum(shuffled, k=K, degree=p).eigenvalues, lam)


@pytest.mark.parametrize("s", [3.7, 1e-3, 250.0])
def test_scaling(reference, s):
    p, lam = reference
    scaled = compute_spectrum(MESH.scaled(s), k=K, degree=p).eigenvalues
    _close(scaled * s**2, lam)


@pytest.mark.parametrize("s", [1e-9, 1e9])
def test_block_lanczos_is_scale_free(s):
    """The iterative solver too: B's entries scale like s², and no threshold may depend on that
    (its re-orthogonalization test once compared B-inner products with Euclidean norms and lost
    orthogonality below s ≈ 1e-7)."""
    from shapedna.geometry.meshing.polyhedra import icosphere

    mesh = icosphere(resolution=3)  # 642 vertices: block Lanczos, not the dense path
    unit = compute_spectrum(mesh, k=12).eigenvalues
    _close(compute_spectrum(mesh.scaled(s), k=12).eigenvalues * s**2, unit)
