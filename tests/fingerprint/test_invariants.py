"""Heat-trace invariants from exact spectra (1000 eigenvalues) and from shapedna's own P3 spectra."""

from pathlib import Path

import numpy as np
import pytest

from shapedna.compute import compute_spectrum
from shapedna.fingerprint import heat_trace_invariants, weyl_area
from shapedna.geometry import load_shape
from shapedna.geometry.known_spectra import (
    annulus_eigenvalues,
    disk_eigenvalues,
    flat_torus_eigenvalues,
    hemisphere_eigenvalues,
    rectangle_eigenvalues,
    sphere_eigenvalues,
)
from shapedna.solve import Spectrum

K = 1000
DATA = Path(__file__).parent / "data"
# 1000 exact annulus eigenvalues take a minute to bracket (known_spectra.annulus_eigenvalues); stored once,
# the lowest 20 checked against the function below
ANNULI = np.load(DATA / "annulus_eigenvalues_1000.npz")


def _annulus(a: float, bc: str) -> tuple:
    return (ANNULI[f"a{a}_{bc}"], bc, False, np.pi * (1 - a * a), 2 * np.pi * (1 + a), 0, 0.0)


CASES = {
    # name: (eigenvalues, boundary, closed, area, boundary length, χ or None, constant term)
    "disk-dirichlet": (disk_eigenvalues(K), "dirichlet", False, np.pi, 2 * np.pi, 1, 1 / 6),
    "disk-neumann": (disk_eigenvalues(K, bc="neumann"), "neumann", False, np.pi, 2 * np.pi, 1, 1 / 6),
    **{f"annulus-{a}-{bc}": _annulus(a, bc) for a in (0.3, 0.5, 0.7) for bc in ("dirichlet", "neumann")},
    "hemisphere-dirichlet": (hemisphere_eigenvalues(K), "dirichlet", False, 2 * np.pi, 2 * np.pi, 1, 1 / 6),
    "hemisphere-neumann": (hemisphere_eigenvalues(K, bc="neumann"), "neumann", False, 2 * np.pi, 2 * np.pi, 1, 1 / 6),
    # a polygon: c₀ is the corner term Σ (π² − α²)/(24πα) = 4 · (3π²/4)/(12π²) = 1/4, not χ/6
    "square-dirichlet": (rectangle_eigenvalues(1, 1, K), "dirichlet", False, 1.0, 4.0, None, 0.25),
    "rectangle-neumann": (rectangle_eigenvalues(1, 2, K, "neumann"), "neumann", False, 2.0, 6.0, None, 0.25),
    "sphere": (sphere_eigenvalues(K, radius=1.5), "neumann", True, 4 * np.pi * 1.5**2, None, 2, 1 / 3),
    "flat-torus": (flat_torus_eigenvalues(K, 1.0, 2.0), "neumann", True, 2.0, None, 0, 0.0),
}
# the bars: area within 1e-5 and boundary length within 1e-4 (relative), for every case
AREA_BAR, LENGTH_BAR = 1e-5, 1e-4


def test_stored_annulus_eigenvalues_are_the_exact_ones():
    for a in (0.3, 0.5, 0.7):
        for bc in ("dirichlet", "neumann"):
            np.testing.assert_allclose(ANNULI[f"a{a}_{bc}"][:20], annulus_eigenvalues(20, a, 1.0, bc), rtol=1e-12)


@pytest.mark.parametrize("name", CASES)
def test_invariants_from_exact_spectra(name):
    lam, bc, closed, area, length, chi, c0 = CASES[name]
    inv = heat_trace_invariants(lam, boundary=bc, closed=closed)
    # the reported error bars are honest: they cover the actual error, for every invariant
    assert abs(inv.area.value - area) <= inv.area.uncertainty
    assert abs(inv.constant_term.value - c0) <= inv.constant_term.uncertainty
    if length is None:
        assert inv.boundary_length is None
    else:
        assert abs(inv.boundary_length.value - length) <= inv.boundary_length.uncertainty
    # and tight: χ right and confident on every smooth domain and closed surface
    if chi is not None:
        assert inv.chi == chi and inv.chi_confident
    else:
        assert inv.constant_term.value == pytest.approx(c0, abs=3e-3)
    # the bars
    assert abs(inv.area.value / area - 1) < AREA_BAR
    if length is not None:
        assert abs(inv.boundary_length.value / length - 1) < LENGTH_BAR
    # the plain Weyl slope is the rough estimate the paper mentions: the boundary term biases it by about
    # L / √(4πA·k), 7.5 % for the annulus a = 0.7 (L = 3.4π, A = 0.51π, k = 1000)
    assert abs(weyl_area(lam, 0 if bc == "dirichlet" and not closed else 1) / area - 1) < 0.12


def test_spectrum_object_and_json_keys():
    lam = sphere_eigenvalues(K)
    spec = Spectrum(lam, 1, 5000, "neumann", 4 * np.pi, has_boundary=False)
    d = heat_trace_invariants(spec).to_dict()
    assert set(d) >= {"area", "euler_characteristic"} and "boundary_length" not in d
    assert set(d["area"]) == {"value", "uncertainty"}
    with pytest.raises(ValueError, match="too few"):
        heat_trace_invariants(lam[:10], boundary="neumann", closed=True)


def test_exact_ball_spectrum():
    from shapedna.geometry.known_spectra import ball_eigenvalues

    lam = ball_eigenvalues(40)
    assert lam[0] == pytest.approx(np.pi**2, rel=1e-13)  # j_0 = sin x / x: zeros nπ
    assert np.sum(np.isclose(lam, lam[1])) == 3  # l = 1: three copies
    np.testing.assert_allclose(ball_eigenvalues(30, bc="neumann")[1], 2.0815759778181**2, rtol=1e-10)  # j_1'


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_solid_invariants_of_the_ball(bc):
    from shapedna.fingerprint import solid_heat_trace_invariants
    from shapedna.geometry.known_spectra import ball_eigenvalues

    inv = solid_heat_trace_invariants(ball_eigenvalues(K, bc=bc), boundary=bc)
    volume, surface = 4 * np.pi / 3, 4 * np.pi
    # the error bars are honest: they cover the actual error
    assert abs(inv.volume.value - volume) <= inv.volume.uncertainty
    assert abs(inv.surface_area.value - surface) <= inv.surface_area.uncertainty
    if bc == "dirichlet":  # in three dimensions 1000 eigenvalues reach only λ ≈ 590: 0.1 % on the volume
        assert abs(inv.volume.value / volume - 1) < 1e-3
    assert set(inv.to_dict()) == {"volume", "surface_area"}


# shapedna's own P3 spectra (exact geometry), about 20-30 DOFs per eigenvalue:
# name: (shape, resolution, k, boundary condition, area, boundary length, χ)
FEM_CASES = {
    "sphere": ("sphere", 8, 200, "neumann", 4 * np.pi, None, 2),
    "torus": ("torus:R=2,r=1", 20, 300, "neumann", 8 * np.pi**2, None, 0),
    "disk-dirichlet": ("disk", 14, 300, "dirichlet", np.pi, 2 * np.pi, 1),
    # genus 2, smooth (area: the mass matrix's, exact to quadrature error); 22 DOFs per eigenvalue
    "double-torus": ("double-torus", 16, 500, "neumann", None, None, -2),
}


@pytest.mark.parametrize("name", FEM_CASES)
def test_invariants_from_p3_spectra(name):
    shape, res, k, bc, area, length, chi = FEM_CASES[name]
    spec = compute_spectrum(shape, k=k, degree=3, bc=bc, resolution=res)
    area = spec.measure if area is None else area
    inv = heat_trace_invariants(spec)
    assert inv.fem_degree == 3
    # the bar: area within 1e-3, χ right and confidently so, error bars that cover the error
    assert abs(inv.area.value / area - 1) < 1e-3
    assert abs(inv.area.value - area) <= inv.area.uncertainty
    assert inv.chi == chi and inv.chi_confident
    assert abs(inv.euler_characteristic.value - chi) <= inv.euler_characteristic.uncertainty
    if length is not None:
        assert abs(inv.boundary_length.value / length - 1) < 1e-2
        assert abs(inv.boundary_length.value - length) <= inv.boundary_length.uncertainty


def test_genus_two_surface_from_p3_spectrum(shared_meshes):
    """The shared double torus (χ = −2), Loop-subdivided once: area 127.6, so 500 eigenvalues reach only λ ≈ 49."""
    from shapedna.geometry.mesh.subdivision import cone_constant_term, loop_subdivision

    mesh = loop_subdivision(load_shape(shared_meshes / "double-torus-example.off"))
    assert mesh.euler_characteristic == -2
    c0_mesh = cone_constant_term(mesh)  # the polyhedron's own constant term: −0.3230, i.e. 6c₀ = −1.938
    assert 6 * c0_mesh == pytest.approx(-2, abs=0.1)
    spec = compute_spectrum(mesh, k=500, degree=3)
    inv = heat_trace_invariants(spec)
    assert abs(inv.area.value / spec.measure - 1) < 1e-3
    assert abs(inv.area.value - spec.measure) <= inv.area.uncertainty
    assert inv.chi == -2  # rounded right; at this k the interval is still wider than ±0.5 (not confident)
    assert abs(inv.euler_characteristic.value - 6 * c0_mesh) <= inv.euler_characteristic.uncertainty
    assert abs(inv.euler_characteristic.value + 2) <= inv.euler_characteristic.uncertainty
    # 500 eigenvalues of an area-128 surface stop at λ ≈ 49, short of its asymptotic regime: the bound says so
    assert not inv.chi_confident and inv.euler_characteristic.uncertainty > 0.25


def test_too_coarse_fem_spectrum_is_flagged():
    """300 eigenvalues from 1025 P2 DOFs: the upper ones are far too high, and the estimate must say so."""
    spec = compute_spectrum("disk", k=300, degree=2, bc="dirichlet", resolution=8)
    inv = heat_trace_invariants(spec)
    assert not inv.chi_confident and inv.euler_characteristic.uncertainty > 0.5


def test_cone_constant_term_and_subdivision():
    from shapedna.geometry.mesh.subdivision import cone_constant_term, loop_subdivision, midpoint_subdivision
    from shapedna.geometry.meshing.polyhedra import icosphere, square_mesh

    ico = icosphere(resolution=0)  # 12 cones of angle 5π/3: 12 · (4 − 25/9)/40 = 11/30, i.e. 6c₀ = 2.2, not χ = 2
    assert cone_constant_term(ico) == pytest.approx(11 / 30, rel=1e-12)
    fine = midpoint_subdivision(ico, 2)  # same polyhedron: same area, same cones, flat new vertices
    assert fine.area == pytest.approx(ico.area, rel=1e-12)
    assert cone_constant_term(fine) == pytest.approx(11 / 30, rel=1e-10)
    smooth = loop_subdivision(ico, 3)  # the defects spread out: the cone sum tends to χ/6
    assert smooth.euler_characteristic == 2 and abs(6 * cone_constant_term(smooth) - 2) < 0.01
    # the square's four right-angle corners: 4 · (π² − π²/4)/(24π · π/2) = 1/4 (the corner term, not χ/6)
    assert cone_constant_term(square_mesh(resolution=4)) == pytest.approx(0.25, rel=1e-12)


def test_shortest_periodic_orbit_from_the_spectrum():
    """The bouncing ball between an annulus's circles, ℓ = 2(b − a), read off its own spectrum (a lower estimate)."""
    from shapedna.fingerprint.heat_trace_fit import last_gap, shortest_orbit

    for a in (0.3, 0.7):
        lam = ANNULI[f"a{a}_dirichlet"]
        count, cut = last_gap(lam)
        ell = shortest_orbit(lam, count, cut, 3.0)
        assert 0.8 * 2 * (1 - a) < ell <= 2 * (1 - a)
    lam = CASES["hemisphere-dirichlet"][0]  # great circles, ℓ = 2π: none shorter
    count, cut = last_gap(lam)
    assert shortest_orbit(lam, count, cut, 5.0) == np.inf


def test_a_built_in_shape_is_refined_from_its_spec_not_from_its_pinned_source():
    """`invariants sphere` without --h: rebuilt from "sphere" at a smaller h (its source pins a resolution)."""
    from shapedna import load_shape
    from shapedna.fem.discretize import DOFS_PER_EIGENVALUE, lagrange_dof_count, refine_for_eigenvalues

    shape = load_shape("sphere")
    refined, how = refine_for_eigenvalues(shape, 300, 1, spec="sphere")
    assert lagrange_dof_count(refined.cell_geometry().cells, 1) >= DOFS_PER_EIGENVALUE * 300 and how.startswith("h =")
    assert refine_for_eigenvalues(shape, 300, 1) == (shape, None)  # without the spec: not rebuilt, and said so
