"""Eigenvalues converge to the exact spectra at the rate the theory predicts."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry.known_spectra import rectangle_eigenvalues, sphere_eigenvalues
from tests.helpers import loglog_slope

# divisions per side: coarse enough to stay far above round-off, fine enough to be asymptotic
DIVISIONS = {1: (8, 16, 32), 2: (8, 16, 32), 3: (6, 12, 24)}


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_unit_square_rate_is_2p(p, bc):
    exact = rectangle_eigenvalues(1.0, 1.0, 10, bc)
    nonzero = exact > 0
    errs = []
    for n in DIVISIONS[p]:
        lam = compute_spectrum("square", k=10, degree=p, bc=bc, resolution=n).eigenvalues
        # conforming FEM approximates eigenvalues from above
        assert np.all(lam[nonzero] >= exact[nonzero] * (1 - 1e-10))
        errs.append(np.sum(np.abs(lam[nonzero] - exact[nonzero]) / exact[nonzero]))
    slope = loglog_slope(1.0 / np.array(DIVISIONS[p]), np.array(errs))
    assert abs(slope - 2 * p) <= 0.25, (slope, errs)


def test_rectangle_p3_is_accurate():
    lam = compute_spectrum("rectangle:a=1,b=2", k=12, degree=3, bc="dirichlet", resolution=16).eigenvalues
    exact = rectangle_eigenvalues(1.0, 2.0, 12, "dirichlet")
    assert np.max(np.abs(lam / exact - 1)) < 1e-6


def test_icosphere_p1_approaches_l_l_plus_1_with_multiplicities():
    k = 49  # l = 0..6
    exact = sphere_eigenvalues(k)
    errs = []
    for level in (3, 4, 5):
        lam = compute_spectrum("icosphere", k=k, degree=1, resolution=level).eigenvalues
        # group by the nearest l(l+1): the group sizes must be 2l+1
        ls = np.rint((-1 + np.sqrt(1 + 4 * np.maximum(lam, 0))) / 2).astype(int)
        counts = np.bincount(ls, minlength=7)
        assert counts.tolist() == [2 * ll + 1 for ll in range(7)]
        errs.append(np.max(np.abs(lam[1:] - exact[1:]) / exact[1:]))
    # the polyhedron converges to the sphere: O(h²), i.e. a factor ~4 per level
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(ratios > 3.5), errs
