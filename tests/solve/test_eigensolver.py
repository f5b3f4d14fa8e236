"""The eigensolver: agreement with LAPACK, determinism, completeness on multiple eigenvalues."""

import numpy as np
import pytest
import scipy.linalg as sla

from shapedna import EigenNoConvergence, TriangleMesh, compute_spectrum, smallest_eigenpairs
from shapedna.fem.discretize import discretize
from shapedna.geometry.known_spectra import sphere_eigenvalues
from shapedna.geometry.meshing.polyhedra import icosphere, square_mesh, torus_mesh
from shapedna.solve import available_backends, count_eigenvalues_below
from shapedna.solve.completeness import deflation_check


@pytest.fixture(scope="module")
def torus_problem():
    a, b, _ = discretize(torus_mesh(resolution=14), 2)
    return a, b


@pytest.fixture(scope="module")
def torus_dense(torus_problem):
    a, b = torus_problem
    return sla.eigh(a.toarray(), b.toarray(), eigvals_only=True)


@pytest.mark.parametrize("method", ["block", "arpack"])
@pytest.mark.parametrize("backend", available_backends())
def test_sparse_matches_dense(torus_problem, torus_dense, backend, method):
    a, b = torus_problem
    assert a.shape[0] > 1000  # really the sparse path
    res = smallest_eigenpairs(a, b, 40, vectors=True, backend=backend, method=method)
    assert res.info.method == {"block": "block-lanczos", "arpack": "arpack"}[method]
    assert res.info.backend == backend
    np.testing.assert_allclose(res.eigenvalues, torus_dense[:40], rtol=1e-10, atol=1e-10)
    u = res.eigenvectors
    np.testing.assert_allclose(u.T @ (b @ u), np.eye(40), atol=1e-9)  # B-orthonormal
    np.testing.assert_allclose(u.T @ (a @ u), np.diag(res.eigenvalues), atol=1e-8)
    # ‖(A − λB)x‖ = ‖(A − σB) r‖ / ν with ‖r‖_B ≤ tol·ν: the backward error is below tol (default 1e-6),
    # while the eigenvalues themselves are accurate to the square of it (checked above against LAPACK)
    assert res.info.max_residual < 1e-6


def test_deterministic(torus_problem):
    a, b = torus_problem
    r1 = smallest_eigenpairs(a, b, 20, vectors=True)
    r2 = smallest_eigenpairs(a, b, 20, vectors=True)
    assert np.array_equal(r1.eigenvalues, r2.eigenvalues)
    assert np.array_equal(r1.eigenvectors, r2.eigenvectors)


def test_deflation_recovers_an_eigenpair_that_lanczos_dropped(torus_problem, torus_dense):
    a, b = torus_problem
    res = smallest_eigenpairs(a, b, 30, vectors=True, check="none", margin=0)
    # knock out one copy of a double eigenvalue in the middle, as ARPACK sometimes does
    drop = 11
    assert abs(torus_dense[drop] - torus_dense[drop + 1]) < 1e-8 * torus_dense[drop]  # a double eigenvalue
    keep = np.delete(np.arange(30), drop)
    lam, vec = res.eigenvalues[keep], res.eigenvectors[:, keep]
    from shapedna.solve.backends import factorize

    sigma = -1e-3
    fac = factorize(a - sigma * b)
    lam2, _, added = deflation_check(b, sigma, fac.solve, lam, vec, 29, tol=1e-10, seed=0, max_rounds=10)
    assert added == 1
    np.testing.assert_allclose(lam2[:30], torus_dense[:30], rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize(
    ("level", "degree", "seed", "method"),
    [
        (4, 1, 0, "block"),
        (4, 1, 1, "block"),
        (5, 1, 2, "block"),
        (3, 2, 3, "block"),
        (4, 1, 4, "arpack"),
        (4, 1, 5, "arpack"),
        (3, 2, 6, "arpack"),
    ],
)
def test_sphere_k100_has_every_copy_of_every_eigenvalue(level, degree, seed, method):
    # 100 = 1 + 3 + ... + 19: the last cluster, λ ≈ 90, has 19 copies
    spec = compute_spectrum("icosphere", k=100, degree=degree, resolution=level, seed=seed, method=method)
    lam = spec.eigenvalues
    ls = np.rint((-1 + np.sqrt(1 + 4 * np.maximum(lam, 0))) / 2).astype(int)
    assert np.bincount(ls, minlength=10).tolist() == [2 * ll + 1 for ll in range(10)]
    np.testing.assert_allclose(lam, sphere_eigenvalues(100), rtol=0.05, atol=1e-8)


def test_check_completes_clusters_larger_than_the_block():
    # icosahedral symmetry leaves exact multiplicities up to 5 on the icosphere; a block of 2
    # cannot hold them, and the deflation check must add what the main run misses
    spec = compute_spectrum("icosphere", k=49, resolution=4, check="deflation")
    a, b, _ = discretize(icosphere(resolution=4), 1)
    res = smallest_eigenpairs(a, b, 49, block=2, margin=4, check="deflation")
    np.testing.assert_allclose(res.eigenvalues, spec.eigenvalues, rtol=1e-9, atol=1e-9)


def test_inertia_check_counts_exactly(torus_problem, torus_dense):
    a, b = torus_problem
    res = smallest_eigenpairs(a, b, 25, check="inertia")
    assert res.info.inertia_count is not None
    assert res.info.inertia_count == np.count_nonzero(torus_dense < res.info.inertia_point)
    # Sylvester count at arbitrary points agrees with LAPACK
    for mu in (0.5, 3.3, 17.0):
        assert count_eigenvalues_below(a, b, mu) == np.count_nonzero(torus_dense < mu)


def test_non_convergence_is_a_typed_error_with_partial_results():
    a, b, _ = discretize(icosphere(resolution=4), 1)
    with pytest.raises(EigenNoConvergence) as info:
        smallest_eigenpairs(a, b, 60, maxiter=1, tol=1e-15)
    assert isinstance(info.value, RuntimeError)
    partial = np.asarray(info.value.eigenvalues)
    converged = smallest_eigenpairs(a, b, 60).eigenvalues
    assert 0 < len(partial) < 60  # what had converged, and only that: the lowest of the true ones
    np.testing.assert_allclose(partial, converged[: len(partial)], rtol=0, atol=1e-9 * converged[-1])


def test_too_many_eigenvalues_is_a_clear_error():
    a, b, _ = discretize(square_mesh(resolution=2), 1)
    with pytest.raises(ValueError, match="at most 9"):
        smallest_eigenpairs(a, b, 20)


def test_multiplicity_larger_than_the_block_is_completed():
    # ten identical, disjoint tori: every eigenvalue has multiplicity ≥ 10 > the block size 8
    one = torus_mesh(R=2.0, r=0.8, resolution=8)
    pts = np.vstack([one.points + np.array([10.0 * i, 0, 0]) for i in range(10)])
    cells = np.vstack([one.cells + i * one.n_points for i in range(10)])
    a, b, _ = discretize(TriangleMesh(pts, cells), 1)
    single = smallest_eigenpairs(*discretize(one, 1)[:2], 4).eigenvalues
    res = smallest_eigenpairs(a, b, 40)
    assert res.info.check == "deflation"  # clusters as large as the block trigger the check
    np.testing.assert_allclose(res.eigenvalues, np.repeat(single, 10), rtol=1e-9, atol=1e-9)


def test_the_options_object_and_the_keywords_give_the_same_bits(torus_problem):
    from shapedna.solve import EigenOptions

    a, b = torus_problem
    flat = smallest_eigenpairs(a, b, 12, tol=1e-8, seed=3, block=6)
    grouped = smallest_eigenpairs(a, b, 12, EigenOptions(tol=1e-8, seed=3, block=6))
    assert flat.eigenvalues.tobytes() == grouped.eigenvalues.tobytes()
    with pytest.raises(TypeError, match="give tol or options=, not both"):
        smallest_eigenpairs(a, b, 12, EigenOptions(), tol=1e-8)


@pytest.mark.parametrize(
    ("resolution", "basis"),
    [(30, None), (60, None), (60, 100)],  # 1.8k DOFs (costly Rayleigh–Ritz steps), 7.2k, 7.2k with restarts
)
def test_the_rayleigh_ritz_schedule_stops_at_most_one_block_late(resolution, basis, monkeypatch):
    """Rayleigh–Ritz steps only where the worst residual may have reached the tolerance (counted again
    from a restarted basis): against a test at every block step the same eigenvalues (both converged to
    tol) and at most one block of solves more."""
    from shapedna.solve import eigen, lanczos

    if basis is not None:  # a basis of 100 vectors: thick restarts before 50 pairs converge
        real = eigen.block_params
        monkeypatch.setattr(eigen, "block_params", lambda nev, n, block: (real(nev, n, block)[0], basis))
    a, b, _ = discretize(torus_mesh(resolution=resolution), 1)
    scheduled = smallest_eigenpairs(a, b, 50, check="none")
    monkeypatch.setattr(lanczos, "_first_ritz", lambda nev, n, bs: nev)
    monkeypatch.setattr(lanczos, "_steps_to_next_ritz", lambda *args: -(10**9))  # due at every block, always
    every = smallest_eigenpairs(a, b, 50, check="none")
    bs = 8
    assert every.info.n_solves <= scheduled.info.n_solves <= every.info.n_solves + bs
    # residuals below tol = 1e-6 put both within ~tol² · ν/gap of the exact eigenvalues
    np.testing.assert_allclose(scheduled.eigenvalues, every.eigenvalues, rtol=0, atol=1e-10 * every.eigenvalues[-1])
