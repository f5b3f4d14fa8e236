"""Geometric grading toward singular corners: exponential convergence in the layers, any degree.

References: the L-shape's λ1 (Trefethen & Betcke 2006, many more digits than used here) and
Driscoll's 12-digit table for the Gordon–Webb–Wolpert drums (SIAM Review 39, 1997; legs 2 there,
legs 1 here: 4 times his values).  The slit square has no published values; its λ2 = 5π²/4 and
λ4 = 2π² are exact (eigenfunctions of the square that vanish on the slit).
"""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.errors import ShapeSpecError
from shapedna.geometry.known_spectra import GWW_DRUMS, L_SHAPE, L_SHAPE_LAMBDA1, SLIT_SQUARE, gww_eigenvalues
from shapedna.geometry.meshing.polygon import interior_angles, layers_at_corners, polygon_mesh

GWW1, GWW2 = GWW_DRUMS
L_LAMBDA1 = L_SHAPE_LAMBDA1
SLIT = SLIT_SQUARE


def lambda1_error(**mesh):
    lam = compute_spectrum(polygon_mesh(L_SHAPE, **mesh), k=1, degree=8, bc="dirichlet").eigenvalues[0]
    return abs(lam / L_LAMBDA1 - 1)


def test_layers_follow_the_corner_exponent():
    deg = np.radians([45, 90, 135, 180 + 1e-8, 270, 360])
    # α = π/ω: 4 and 2 are integers (smooth), 4/3, 2/3 and 1/2 are not; ω = π + 1e-8 is barely singular
    layers = layers_at_corners(deg, ratio=0.5)
    assert layers[0] == layers[1] == 0 and layers[3] <= 1
    assert list(layers[[2, 4, 5]]) == [12, 23, 32]  # s² σ^(2αL) ≤ 1e-10 with s = 1/3, 1/3, 1/2


def test_l_shape_lambda1_to_1e9_and_exponential_in_the_layers():
    err = {n: lambda1_error(resolution=4, corner_layers=n) for n in (4, 8, 12)}
    # the innermost cell leaves ~ (σ^L)^(2α): each 4 layers of σ = 1/2 gain 2^(16/3) ≈ 40 at α = 2/3
    for a, b in ((4, 8), (8, 12)):
        assert 25 < err[a] / err[b] < 65
    assert err[12] < 2e-8
    assert lambda1_error(resolution=4) < 1e-10  # the default layers (23): 20,657 P8 DOFs, 1.7e-11
    assert lambda1_error(resolution=4, corner_layers=0) > 1e-4


def test_gww_drums_first_25_to_1e9_and_equal():
    lam = [compute_spectrum(polygon_mesh(d, h=0.45), k=25, degree=8, bc="dirichlet") for d in (GWW1, GWW2)]
    assert all(s.n_dofs < 100_000 for s in lam)
    for s in lam:
        np.testing.assert_allclose(
            s.eigenvalues, gww_eigenvalues(), rtol=1e-9
        )  # measured 2.4e-11 and 2.3e-11 (39,473 and 30,369 DOFs)
        assert s.eigenvalues[8] == pytest.approx(5 * np.pi**2, rel=1e-10)  # exact
    np.testing.assert_allclose(lam[0].eigenvalues, lam[1].eigenvalues, rtol=1e-9)


def test_slit_is_kept_open_and_two_levels_agree():
    assert interior_angles(SLIT)[-1] == 2 * np.pi
    mesh = polygon_mesh(SLIT, h=0.5)
    assert mesh.area == pytest.approx(4.0, rel=1e-13) and mesh.euler_characteristic == 1
    lengths = np.linalg.norm(np.diff(mesh.points[mesh.boundary_edges], axis=1)[:, 0], axis=1)
    assert lengths.sum() == pytest.approx(10.0, rel=1e-13)  # the square's 8 and both sides of the slit
    # two levels that differ in everything: degree, mesh, corner ratio and layers (25 eigenvalues in the benchmark)
    a = compute_spectrum(polygon_mesh(SLIT, h=0.34, corner_ratio=0.4), k=10, degree=7, bc="dirichlet").eigenvalues
    b = compute_spectrum(polygon_mesh(SLIT, h=0.25), k=10, degree=8, bc="dirichlet").eigenvalues
    np.testing.assert_allclose(a, b, rtol=1e-9)
    np.testing.assert_allclose(b[[1, 3]], [5 * np.pi**2 / 4, 2 * np.pi**2], rtol=1e-10)


def test_neumann_converges_with_the_grading_too():
    def lam(m, layers=None):
        mesh = polygon_mesh(L_SHAPE, resolution=m, corner_layers=layers)
        return compute_spectrum(mesh, k=4, degree=8, bc="neumann").eigenvalues[1:]

    fine = lam(6)
    assert np.max(np.abs(lam(4) / fine - 1)) < 1e-9  # measured 1.2e-11
    assert np.max(np.abs(lam(8, 0) / fine - 1)) > 1e-5  # uniform: the r^(2/3) rate


def test_bad_polygons_and_grading_options():
    needle = np.array([[0, 0], [1, 0], [1, 1], [2, 1], [1, 1], [0, 1]], float)  # a spike outside the square
    with pytest.raises(ShapeSpecError, match="needle"):
        polygon_mesh(needle)
    with pytest.raises(ShapeSpecError, match="corner_ratio"):
        polygon_mesh(L_SHAPE, corner_ratio=1.0)
    with pytest.raises(ShapeSpecError, match="corner_layers"):
        polygon_mesh(L_SHAPE, corner_layers=-1)
    with pytest.raises(ShapeSpecError, match="below 1e-10"):
        polygon_mesh(L_SHAPE, corner_layers=60)
    square = polygon_mesh(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), resolution=4)
    assert square.n_cells == 2 * 16 and "layers" not in square.source  # no singular corner, no grading


def test_polygon_spec_takes_the_grading(tmp_path):
    from shapedna.geometry import load_shape

    path = tmp_path / "L, shaped.txt"  # a comma in the file name
    path.write_text("\n".join(f"{x} {y}" for x, y in L_SHAPE) + "\n")
    default = load_shape(f"polygon:{path}", resolution=4)
    assert default.source.endswith("resolution=4,corner_ratio=0.5,layers=23")
    mesh = load_shape(f"polygon:{path},corner_ratio=0.4, corner_layers=6,resolution=4")
    assert mesh.source.endswith("resolution=4,corner_ratio=0.4,layers=6")
    assert "layers" not in load_shape(f"polygon:{path},corner_layers=0").source
    with pytest.raises(ShapeSpecError, match="not an integer"):
        load_shape(f"polygon:{path},corner_layers=many")
    with pytest.raises(ShapeSpecError, match="not a number"):
        load_shape(f"polygon:{path},corner_ratio=half")


def test_congruent_polygons_get_congruent_meshes():
    # cut edges make cocircular points; the tie-break is intrinsic, so a reflected and rotated drum
    # (listed from another vertex) has the same spectrum to round-off, not just to the discretization error
    moved = (GWW1 * [-1, 1]) @ np.array([[0.6, 0.8], [-0.8, 0.6]]) + [5.0, -2.0]
    lam = [
        compute_spectrum(polygon_mesh(d, h=0.5), k=5, degree=3, bc="dirichlet").eigenvalues
        for d in (GWW1, np.roll(moved, 3, axis=0))
    ]
    np.testing.assert_allclose(lam[0], lam[1], rtol=1e-11)
