"""Heat-trace invariants from exact spectra (1000 eigenvalues)."""

import numpy as np
import pytest

from shapedna.fingerprint import heat_trace_invariants, weyl_area
from shapedna.geometry.exact import disk_eigenvalues, flat_torus_eigenvalues, rectangle_eigenvalues, sphere_eigenvalues
from shapedna.solve import Spectrum

K = 1000
CASES = {
    # name: (eigenvalues, boundary, closed, area, boundary length, χ or None, constant term)
    "disk-dirichlet": (disk_eigenvalues(K), "dirichlet", False, np.pi, 2 * np.pi, 1, 1 / 6),
    "disk-neumann": (disk_eigenvalues(K, bc="neumann"), "neumann", False, np.pi, 2 * np.pi, 1, 1 / 6),
    # a polygon: c₀ is the corner term Σ (π² − α²)/(24πα) = 4 · (3π²/4)/(12π²) = 1/4, not χ/6
    "square-dirichlet": (rectangle_eigenvalues(1, 1, K), "dirichlet", False, 1.0, 4.0, None, 0.25),
    "rectangle-neumann": (rectangle_eigenvalues(1, 2, K, "neumann"), "neumann", False, 2.0, 6.0, None, 0.25),
    "sphere": (sphere_eigenvalues(K, radius=1.5), "neumann", True, 4 * np.pi * 1.5**2, None, 2, 1 / 3),
    "flat-torus": (flat_torus_eigenvalues(K, 1.0, 2.0), "neumann", True, 2.0, None, 0, 0.0),
}


@pytest.mark.parametrize("name", CASES)
def test_invariants_from_exact_spectra(name):
    lam, bc, closed, area, length, chi, c0 = CASES[name]
    inv = heat_trace_invariants(lam, boundary=bc, closed=closed)
    assert abs(inv.area.value / area - 1) < 1e-5
    if length is None:
        assert inv.boundary_length is None
    else:
        assert abs(inv.boundary_length.value / length - 1) < 1e-4
    assert inv.constant_term.value == pytest.approx(c0, abs=2e-3)
    if chi is not None:
        assert inv.chi == chi and inv.chi_confident
    # the reported uncertainty covers the actual error
    assert abs(inv.area.value - area) <= inv.area.uncertainty + 1e-12 * area
    # the plain Weyl slope is the rough estimate the paper mentions (boundary terms bias it by a few %)
    assert abs(weyl_area(lam, 0 if bc == "dirichlet" and not closed else 1) / area - 1) < 0.06


def test_spectrum_object_and_json_keys():
    lam = sphere_eigenvalues(K)
    spec = Spectrum(lam, 1, 5000, "neumann", 4 * np.pi, has_boundary=False)
    d = heat_trace_invariants(spec).to_dict()
    assert set(d) >= {"area", "euler_characteristic"} and "boundary_length" not in d
    assert set(d["area"]) == {"value", "uncertainty"}
    with pytest.raises(ValueError, match="too few"):
        heat_trace_invariants(lam[:10], boundary="neumann", closed=True)


def test_exact_ball_spectrum():
    from shapedna.geometry.exact import ball_eigenvalues

    lam = ball_eigenvalues(40)
    assert lam[0] == pytest.approx(np.pi**2, rel=1e-13)  # j_0 = sin x / x: zeros nπ
    assert np.sum(np.isclose(lam, lam[1])) == 3  # l = 1: three copies
    np.testing.assert_allclose(ball_eigenvalues(30, bc="neumann")[1], 2.0815759778181**2, rtol=1e-10)  # j_1'


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_solid_invariants_of_the_ball(bc):
    from shapedna.fingerprint import solid_heat_trace_invariants
    from shapedna.geometry.exact import ball_eigenvalues

    inv = solid_heat_trace_invariants(ball_eigenvalues(K, bc=bc), boundary=bc)
    volume, surface = 4 * np.pi / 3, 4 * np.pi
    # the error bars are honest: they cover the actual error
    assert abs(inv.volume.value - volume) <= inv.volume.uncertainty
    assert abs(inv.surface_area.value - surface) <= inv.surface_area.uncertainty
    if bc == "dirichlet":  # in three dimensions 1000 eigenvalues reach only λ ≈ 590: 0.1 % on the volume
        assert abs(inv.volume.value / volume - 1) < 1e-3
    assert set(inv.to_dict()) == {"volume", "surface_area"}
