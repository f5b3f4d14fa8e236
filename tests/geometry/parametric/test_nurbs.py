"""B-spline and NURBS patches: exact evaluation and derivatives, shape-preserving edits, spectra."""

import json
from math import comb, pi

import numpy as np
import pytest

from shapedna import MeshFormatError, compute_spectrum
from shapedna.errors import NurbsError
from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.geometry.parametric.nurbs import BSplineSurface, bspline_basis, random_bspline_patch
from shapedna.geometry.parametric.nurbs_files import read_nurbs_json
from tests.helpers import rotation

UV = np.random.default_rng(11).uniform(0.02, 0.98, (40, 2))


def quarter_cylinder(radius=1.0, height=2.0) -> BSplineSurface:
    """Exact quarter of a cylinder: a rational quadratic arc swept along z."""
    w = np.sqrt(0.5)
    cp = np.array(
        [
            [[radius, 0, 0], [radius, 0, height]],
            [[radius, radius, 0], [radius, radius, height]],
            [[0, radius, 0], [0, radius, height]],
        ]
    )
    return BSplineSurface(
        cp, [0, 0, 0, 1, 1, 1], [0, 0, 1, 1], 2, 1, np.array([[1, 1], [w, w], [1, 1]]), name="quarter"
    )


@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_basis_partition_of_unity_and_bernstein(degree):
    t = np.linspace(0, 1, 17)
    knots = np.concatenate([np.zeros(degree + 1), np.ones(degree + 1)])
    b, d = bspline_basis(knots, degree, t)
    bern = np.array([[comb(degree, i) * x**i * (1 - x) ** (degree - i) for i in range(degree + 1)] for x in t])
    np.testing.assert_allclose(b, bern, atol=1e-14)
    knots = np.concatenate([np.zeros(degree), np.linspace(0, 1, 5), np.ones(degree)])
    b, d = bspline_basis(knots, degree, t)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(d.sum(axis=1), 0.0, atol=1e-11)


@pytest.mark.parametrize("seed", range(5))
def test_random_patches_have_exact_jacobians_and_are_regular(seed):
    patch = random_bspline_patch(seed)
    assert 3 <= patch.control_points.shape[0] <= 6 and 3 <= patch.control_points.shape[1] <= 6
    assert patch.surface_map().check_jacobian(UV, step=1e-5) < 1e-8
    g = np.linspace(0, 1, 21)
    _, jac = patch.evaluate(np.column_stack([np.repeat(g, 21), np.tile(g, 21)]))
    assert np.min(np.linalg.svd(jac, compute_uv=False)[:, 1]) > 0.1


def test_nurbs_circle_is_exact_and_isometric_to_the_plane():
    patch = quarter_cylinder(radius=1.0, height=2.0)
    x, _ = patch.evaluate(UV)
    np.testing.assert_allclose(np.hypot(x[:, 0], x[:, 1]), 1.0, atol=1e-15)
    assert patch.surface_map().check_jacobian(UV, step=1e-5) < 1e-8
    # a quarter cylinder is isometric to the rectangle (π/2) × 2: the same Dirichlet spectrum, at rate h⁶
    exact = rectangle_eigenvalues(pi / 2, 2.0, 6)
    errs = [
        np.max(np.abs(compute_spectrum(patch.to_surface(n), k=6, degree=3, bc="dirichlet").eigenvalues / exact - 1))
        for n in (8, 16, 32)
    ]
    assert errs[0] / errs[1] > 40 and errs[1] / errs[2] > 50, errs
    assert errs[2] < 1e-7


def test_knot_insertion_and_degree_elevation_keep_the_map_and_the_spectrum():
    patch = random_bspline_patch(7, 5, 4)
    edited = patch.elevate_degree(0).elevate_degree(1).insert_knot(0.37, 0).insert_knot(0.61, 1)
    assert edited.degree_u == patch.degree_u + 1 and edited.control_points.shape[0] > patch.control_points.shape[0]
    for a, b in zip(patch.evaluate(UV), edited.evaluate(UV), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-13)
    lam = compute_spectrum(patch.to_surface(8), k=10, degree=2).eigenvalues
    lam2 = compute_spectrum(edited.to_surface(8), k=10, degree=2).eigenvalues
    np.testing.assert_allclose(lam2, lam, rtol=1e-10, atol=1e-10 * lam[-1])
    rational = quarter_cylinder().elevate_degree(0).insert_knot(0.3, 0)
    np.testing.assert_allclose(rational.evaluate(UV)[0], quarter_cylinder().evaluate(UV)[0], atol=1e-14)


def test_rigid_motion_and_scaling_of_the_control_net():
    patch = random_bspline_patch(3, 4, 4)
    lam = compute_spectrum(patch.to_surface(8), k=10, degree=2, bc="dirichlet").eigenvalues
    moved = patch.transformed(3.7 * rotation(2), offset=[4.0, 5.0, -6.0])
    lam2 = compute_spectrum(moved.to_surface(8), k=10, degree=2, bc="dirichlet").eigenvalues
    np.testing.assert_allclose(lam2 * 3.7**2, lam, rtol=1e-9)


def test_json_round_trip_and_errors(tmp_path):
    patch = quarter_cylinder()
    path = tmp_path / "q.json"
    path.write_text(json.dumps(patch.to_json()))
    again = read_nurbs_json(path)
    np.testing.assert_allclose(again.evaluate(UV)[0], patch.evaluate(UV)[0], atol=0)
    lam = compute_spectrum(path, k=4, degree=2, bc="dirichlet", resolution=8).eigenvalues
    assert lam[0] == pytest.approx(rectangle_eigenvalues(pi / 2, 2.0, 1)[0], rel=1e-3)
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {"degree": [2, 1], "knots": [[0, 1], [0, 0, 1, 1]], "control_points": patch.to_json()["control_points"]}
        )
    )
    with pytest.raises(NurbsError, match="knots"):
        read_nurbs_json(bad)
    bad.write_text("{not json")
    with pytest.raises(MeshFormatError):
        read_nurbs_json(bad)


def test_geomdl_json_with_two_patches_sharing_an_edge_is_glued(tmp_path):
    def flat(x0):  # bilinear patch [x0, x0 + 1] × [0, 1], control points flattened u-major (geomdl)
        pts = [[x0 + i, j, 0.0] for i in (0, 1) for j in (0, 1)]
        return {
            "degree_u": 1,
            "degree_v": 1,
            "knotvector_u": [0, 0, 1, 1],
            "knotvector_v": [0, 0, 1, 1],
            "size_u": 2,
            "size_v": 2,
            "control_points": {"points": pts},
        }

    path = tmp_path / "two.json"
    path.write_text(json.dumps({"shape": {"type": "surface", "count": 2, "data": [flat(0.0), flat(1.0)]}}))
    spec = compute_spectrum(path, k=5, degree=3, bc="dirichlet", h=1 / 12)
    assert spec.measure == pytest.approx(2.0, rel=1e-12)
    # glued along x = 1: the Dirichlet spectrum of the 2 × 1 rectangle (not of two unit squares)
    np.testing.assert_allclose(spec.eigenvalues, rectangle_eigenvalues(2.0, 1.0, 5), rtol=1e-6)


def test_rhino_3dm_nurbs_sphere_has_the_sphere_spectrum(tmp_path):
    rhino3dm = pytest.importorskip("rhino3dm")
    from shapedna.geometry.known_spectra import sphere_eigenvalues
    from shapedna.geometry.parametric.nurbs_files import read_nurbs_patches

    ns = rhino3dm.NurbsSurface.CreateFromSphere(rhino3dm.Sphere(rhino3dm.Point3d(1, 2, 3), 2.0))
    model = rhino3dm.File3dm()
    model.Objects.AddSurface(ns)
    path = tmp_path / "sphere.3dm"
    model.Write(str(path), 7)
    (patch,) = read_nurbs_patches(path)
    uv = np.column_stack([np.linspace(0.1, 6.0, 7), np.linspace(-1.4, 1.4, 7)])
    ours = patch.evaluate(uv)[0]
    theirs = np.array([[p.X, p.Y, p.Z] for p in (ns.PointAt(u, v) for u, v in uv)])
    np.testing.assert_allclose(ours, theirs, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ours - [1, 2, 3], axis=1), 2.0, atol=1e-12)
    # a rational sphere with a seam and two poles, glued by position: the spectrum of the round sphere
    spec = compute_spectrum(path, k=9, degree=3, h=0.25)
    assert spec.measure == pytest.approx(16 * pi, rel=1e-12)  # no triangle straddles a knot line: exact area
    np.testing.assert_allclose(spec.eigenvalues[1:], sphere_eigenvalues(9, radius=2.0)[1:], rtol=1e-5)


def test_surface_map_shares_one_evaluation_but_never_serves_stale_values():
    patch = random_bspline_patch(5)
    smap = patch.surface_map()
    uv = UV.copy()
    x, jac = smap.evaluate(uv)
    ref_x, ref_jac = patch.evaluate(uv)
    np.testing.assert_array_equal(x, ref_x)
    np.testing.assert_array_equal(jac, ref_jac)
    uv[:, 0] = 1.0 - uv[:, 0]  # the same array, changed in place: must be evaluated afresh
    x2, jac2 = smap.evaluate(uv)
    ref_x2, ref_jac2 = patch.evaluate(uv)
    np.testing.assert_array_equal(x2, ref_x2)
    np.testing.assert_array_equal(jac2, ref_jac2)
    assert not np.allclose(x2, x)
