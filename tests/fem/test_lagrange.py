from math import comb

import numpy as np
import pytest

from shapedna.fem.lagrange import lagrange_element
from shapedna.fem.quadrature import simplex_quadrature

CASES = [(2, p) for p in range(1, 7)] + [(3, p) for p in range(1, 5)]


@pytest.mark.parametrize(("dim", "p"), CASES)
def test_nodality_and_partition_of_unity(dim, p):
    el = lagrange_element(dim, p)
    assert el.n_basis == comb(p + dim, dim)
    vals, grads = el.tabulate(el.nodes)
    np.testing.assert_allclose(vals, np.eye(el.n_basis), atol=1e-9)
    pts = simplex_quadrature(dim, 6).points
    vals, grads = el.tabulate(pts)
    np.testing.assert_allclose(vals.sum(axis=1), 1.0, atol=1e-10)
    np.testing.assert_allclose(grads.sum(axis=1), 0.0, atol=1e-8)


@pytest.mark.parametrize(("dim", "p"), CASES)
def test_gradients_match_finite_differences(dim, p):
    el = lagrange_element(dim, p)
    x = simplex_quadrature(dim, 3).points * 0.9 + 0.02
    _, grads = el.tabulate(x)
    eps = 1e-6
    for a in range(dim):
        dx = np.zeros(dim)
        dx[a] = eps
        fd = (el.tabulate(x + dx)[0] - el.tabulate(x - dx)[0]) / (2 * eps)
        np.testing.assert_allclose(grads[:, :, a], fd, atol=1e-6 * max(1, p**2))


@pytest.mark.parametrize(("dim", "p"), CASES)
def test_reproduces_polynomials_of_its_degree(dim, p):
    el = lagrange_element(dim, p)
    rng = np.random.default_rng(p)
    coef = rng.normal(size=dim)

    def f(x):
        return (x @ coef + 0.3) ** p

    pts = rng.uniform(0, 0.5, size=(20, dim))
    interp = el.tabulate(pts)[0] @ f(el.nodes)
    np.testing.assert_allclose(interp, f(pts), atol=1e-9)


@pytest.mark.parametrize(("dim", "p"), CASES)
def test_entity_dofs_counts_and_placement(dim, p):
    el = lagrange_element(dim, p)
    verts = np.vstack([np.zeros(dim), np.eye(dim)])
    for edim, per_entity in enumerate(el.entity_dofs):
        assert len(per_entity) == comb(dim + 1, edim + 1)  # vertices, edges, faces, cell
        for dofs in per_entity:
            assert len(dofs) == comb(p - 1, edim)
    # edge (0, 1) nodes run from vertex 0 towards vertex 1
    edge = el.nodes[list(el.entity_dofs[1][0])]
    if p > 1:
        d = np.linalg.norm(edge - verts[0], axis=1)
        assert np.all(np.diff(d) > 0)
