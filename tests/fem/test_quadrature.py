from math import factorial

import numpy as np
import pytest

from shapedna.fem.quadrature import simplex_quadrature


def exact_monomial(exps: tuple[int, ...]) -> float:
    """∫ over the reference simplex of prod x_i^a_i = prod a_i! / (d + sum a_i)!."""
    return float(np.prod([factorial(a) for a in exps]) / factorial(len(exps) + sum(exps)))


def monomials(dim: int, degree: int):
    return [e for e in np.ndindex(*([degree + 1] * dim)) if sum(e) == degree]


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("degree", range(0, 13))
def test_exact_up_to_degree(dim, degree):
    rule = simplex_quadrature(dim, degree)
    assert np.all(rule.weights > 0)
    assert np.all(rule.points >= 0) and np.all(rule.points.sum(axis=1) <= 1)
    for d in range(degree + 1):
        for e in monomials(dim, d):
            approx = rule.weights @ np.prod(rule.points ** np.array(e), axis=1)
            assert approx == pytest.approx(exact_monomial(e), rel=1e-13, abs=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("degree", [1, 3, 5, 7])
def test_not_exact_beyond_its_degree(dim, degree):
    # odd degrees are tight for Gauss rules: some monomial of degree+1 is integrated wrongly
    rule = simplex_quadrature(dim, degree)
    errs = [
        abs(rule.weights @ np.prod(rule.points ** np.array(e), axis=1) - exact_monomial(e))
        for e in monomials(dim, degree + 1)
    ]
    assert max(errs) > 1e-6 * exact_monomial(monomials(dim, degree + 1)[0])


@pytest.mark.parametrize("degree", [4, 5, 6, 7, 8, 9, 10])
def test_symmetric_tetrahedron_rules(degree):
    # fewer points than the collapsed rule, and the same rule whichever vertex is called which
    rule = simplex_quadrature(3, degree)
    assert rule.n_points < ((degree + 2) // 2) ** 3
    bary = np.column_stack([1 - rule.points.sum(axis=1), rule.points])
    assert bary.min() > 0
    key = np.round(np.column_stack([bary, rule.weights]), 12)
    for perm in ([1, 0, 2, 3], [3, 1, 2, 0], [0, 2, 3, 1]):
        permuted = np.column_stack([bary[:, perm], rule.weights])
        assert sorted(map(tuple, np.round(permuted, 12))) == sorted(map(tuple, key))
