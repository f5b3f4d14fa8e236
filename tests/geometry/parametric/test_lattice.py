"""Surface-sensitive triangulation: well-shaped triangles on the surface for any parametrization."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.geometry.parametric.lattice import surface_mesh_quality, triangle_quality
from shapedna.geometry.parametric.nurbs import BSplineSurface


def bunched_square() -> BSplineSurface:
    """The flat unit square as a cubic B-spline whose u-parameter lines bunch up near x = 0."""
    xs, ys = np.array([0, 0.02, 0.05, 0.3, 1.0]), np.linspace(0, 1, 4)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    cp = np.stack([x, y, np.zeros_like(x)], axis=2)
    return BSplineSurface(cp, [0, 0, 0, 0, 0.5, 1, 1, 1, 1], [0, 0, 0, 0, 1, 1, 1, 1], 3, 3, name="bunched")


def test_quality_measures_of_known_triangles():
    equilateral = np.array([[[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]]])
    right = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    ang, ratio = triangle_quality(np.vstack([equilateral, right]))
    np.testing.assert_allclose(ang, [60, 45], atol=1e-9)
    np.testing.assert_allclose(ratio, [1.0, 2 * (np.sqrt(2) - 1)], atol=1e-12)


def test_surface_sensitive_grid_fixes_a_bunching_parametrization():
    patch = bunched_square()
    uniform = patch.to_surface(16)
    sensitive = patch.to_surface(h=1 / 16)
    qu, qs = surface_mesh_quality(uniform), surface_mesh_quality(sensitive)
    assert qu["min_angle_deg"] < 10 and qs["min_angle_deg"] > 25  # 30° triangles close the rows at the sides
    assert qs["mean_radius_ratio"] > 0.95 and qu["mean_radius_ratio"] < 0.8  # near-equilateral vs slivers
    assert qs["max_edge"] / qs["min_edge"] < 2.5 and qu["max_edge"] / qu["min_edge"] > 20
    assert any("min angle" in n for n in sensitive.notes)
    # a comparable number of triangles, ten times smaller error (P2, Dirichlet, exact: the unit square)
    assert abs(sensitive.n_cells - uniform.n_cells) < 0.35 * uniform.n_cells
    exact = rectangle_eigenvalues(1, 1, 6)
    err = [
        np.max(np.abs(compute_spectrum(s, k=6, degree=2, bc="dirichlet").eigenvalues / exact - 1))
        for s in (uniform, sensitive)
    ]
    assert err[1] < err[0] / 5, err


def test_quality_is_reported_in_the_spectrum_notes(tmp_path):
    import json

    path = tmp_path / "bunched.json"
    path.write_text(json.dumps(bunched_square().to_json()))
    spec = compute_spectrum(path, k=4, degree=2, bc="dirichlet")
    assert any("surface-sensitive lattice" in n and "min angle" in n for n in spec.notes)


def test_lattice_closes_periodic_directions_conformingly():
    from shapedna.fem.discretize import discretize
    from shapedna.geometry.parametric.lattice import surface_lattice
    from shapedna.geometry.parametric.surfaces import torus_surface

    smap = torus_surface(R=2.0, r=1.0, resolution=4).patches[0].surface
    surf = surface_lattice(smap, (0, 2 * np.pi), (0, 2 * np.pi), 0.5)
    _, b, dm = discretize(surf, 2)
    assert dm.n_boundary_facets == 0  # both seams glued: no cracks
    assert b.sum() == pytest.approx(4 * np.pi**2 * 2.0, rel=1e-8)


def test_nearly_coincident_knots_do_not_cut_slivers():
    from shapedna.geometry.parametric.nurbs import random_bspline_patch

    patch = random_bspline_patch(3, 5, 5)  # interior knot 0.5 in both directions
    crowded = patch.insert_knot(0.5 + 1e-4, 0).insert_knot(0.5 - 1e-3, 1)  # the same surface
    surface = crowded.to_surface(h=0.15)
    assert surface_mesh_quality(surface)["min_angle_deg"] > 15  # a strip between the twin knots: < 0.1°
    exact = compute_spectrum(patch.to_surface(24), k=10, degree=4, bc="dirichlet").eigenvalues
    lam = compute_spectrum(surface, k=10, degree=3, bc="dirichlet").eigenvalues
    # as accurate as the lattice of the patch without the extra knots
    plain = compute_spectrum(patch.to_surface(h=0.15), k=10, degree=3, bc="dirichlet").eigenvalues
    assert np.max(np.abs(lam / exact - 1)) < 2 * np.max(np.abs(plain / exact - 1))
