"""The dense path on badly conditioned input, and the verification every solver result passes."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as ssl

from shapedna import EigenNoConvergence, TriangleMesh, compute_spectrum, smallest_eigenpairs
from shapedna.fem.discretize import discretize
from shapedna.geometry.meshing.polyhedra import torus_mesh
from shapedna.solve.backends import factorize
from shapedna.solve.pairs import backward_errors, verify_pairs

NEUMANN_SQUARE = np.pi**2 * np.array([0, 1, 1, 2, 4, 4])  # (m² + n²) π² on the unit square


def square_with_sliver(n: int = 20, height: float = 5e-9) -> TriangleMesh:
    """An n×n grid of the unit square plus one boundary triangle of the given height below its first edge."""
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    v = (j * (n + 1) + i).ravel()  # lower left corner of each grid cell
    grid = np.vstack([np.column_stack([v, v + 1, v + n + 2]), np.column_stack([v, v + n + 2, v + n + 1])])
    sliver = [[1, 0, len(points)]]  # the edge (0,0)–(1/n,0), traversed against its grid triangle
    points = np.vstack([points, [[0.5 / n, -height, 0.0]]])
    return TriangleMesh(points, np.vstack([grid, sliver]))


@pytest.mark.parametrize("height", [5e-9, 5e-10])
def test_a_boundary_sliver_does_not_spoil_the_small_spectrum(height):
    mesh = square_with_sliver(height=height)
    spec = compute_spectrum(mesh, k=6)
    assert spec.solver.method == "dense"
    lam = spec.eigenvalues
    # the sliver adds an area of ~1e-9; P1 on the 20×20 grid is within 0.7 % of the exact values
    np.testing.assert_allclose(lam[1:], NEUMANN_SQUARE[1:], rtol=0.01)
    assert abs(lam[0]) < 1e-6 * lam[1]
    # and it is the spectrum of shapedna's own matrices, as ARPACK's shift-invert mode finds it
    a, b, _ = discretize(mesh, 1)
    ref = np.sort(ssl.eigsh(a, 6, b, sigma=-1.0, tol=1e-12)[0])
    np.testing.assert_allclose(lam, ref, rtol=1e-6, atol=1e-6 * ref[1])


def test_verification_rejects_what_the_normwise_backward_error_accepts():
    # LAPACK on A u = λ B u directly (the old dense path): λ0 ≈ 5.6 instead of 0 on this mesh
    a, b, _ = discretize(square_with_sliver(height=5e-9), 1)
    lam, vec = sla.eigh(a.toarray(), b.toarray(), driver="gvd")
    lam, vec = lam[:6], vec[:, :6]
    assert lam[0] > 1.0  # wrong
    assert backward_errors(a, b, lam, vec).max() < 1e-6  # ... and invisible to ‖Au − λBu‖ / ‖A‖
    solve = factorize(a + 1.0 * b).solve
    with pytest.raises(EigenNoConvergence, match="fail the residual check") as info:
        verify_pairs(a, b, solve, lam, vec, tol=1e-6, method="test")
    assert isinstance(info.value, RuntimeError)
    assert len(info.value.eigenvalues) < 6  # what passes, if anything


def test_one_wrong_eigenvalue_among_many_is_caught():
    # more pairs than PROBES: the residuals are first probed together, then measured one by one
    a, b, _ = discretize(torus_mesh(resolution=12), 1)
    res = smallest_eigenpairs(a, b, 30, vectors=True)
    lam, vec = res.eigenvalues.copy(), res.eigenvectors
    solve = factorize(a + b).solve
    verify_pairs(a, b, solve, lam, vec, tol=1e-6, method="test")  # the right result passes
    lam[17] *= 1 + 1e-3
    with pytest.raises(EigenNoConvergence, match="1 of 30 eigenpairs fail") as info:
        verify_pairs(a, b, solve, lam, vec, tol=1e-6, method="test")
    assert len(info.value.eigenvalues) == 29


def test_verification_rejects_a_duplicated_eigenvector():
    a, b, _ = discretize(torus_mesh(resolution=6), 1)
    res = smallest_eigenpairs(a, b, 3, vectors=True)
    lam, vec = res.eigenvalues[[1, 1]], res.eigenvectors[:, [1, 1]]  # a fake double eigenvalue
    with pytest.raises(EigenNoConvergence, match="not B-orthonormal"):
        verify_pairs(a, b, factorize(a + b).solve, lam, vec, tol=1e-6, method="test")


def test_dense_path_is_accurate_to_round_off():
    # reference: Rayleigh quotients in extended precision (their error is quadratic in the vectors')
    a, b, _ = discretize(torus_mesh(resolution=7), 2)
    assert a.shape[0] <= 600
    res = smallest_eigenpairs(a, b, 30, vectors=True)
    assert res.info.method == "dense" and res.info.sigma < 0
    u = res.eigenvectors.astype(np.longdouble)
    ref = np.einsum("ij,ij->j", u, a.astype(np.longdouble) @ u) / np.einsum("ij,ij->j", u, b.astype(np.longdouble) @ u)
    assert np.abs(res.eigenvalues - ref).max() < 1e-14 * res.eigenvalues[-1]
    np.testing.assert_allclose(res.eigenvectors.T @ (b @ res.eigenvectors), np.eye(30), atol=1e-12)
