"""Implicit surfaces: the genus-2 ``double-torus``, meshed from its zero set and curved onto it exactly."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.errors import ShapeSpecError
from shapedna.geometry import shape_from_spec
from shapedna.geometry.implicit import SmoothMin, TorusDistance, double_torus_surface, projection
from shapedna.geometry.implicit.marching import marching_tetrahedra
from shapedna.geometry.mesh.quality import triangle_shape_ratio


def _fd_check(fn, x, step=1e-5):
    """Largest error of the analytic gradient and Hessian against central differences."""
    _, g, h = fn.derivatives(x, hessian=True)
    err_g = err_h = 0.0
    for k in range(3):
        e = np.zeros(3)
        e[k] = step
        (fp, gp), (fm, gm) = fn.derivatives(x + e), fn.derivatives(x - e)
        err_g = max(err_g, np.abs((fp - fm) / (2 * step) - g[:, k]).max())
        err_h = max(err_h, np.abs((gp - gm) / (2 * step) - h[:, :, k]).max())
    return err_g, err_h


def test_signed_distance_and_smooth_min_derivatives():
    torus = TorusDistance(1.0, 0.5, (0.3, 0.0, 0.0))
    x = np.random.default_rng(0).normal(size=(200, 3)) + np.array([0.3, 0, 0])
    far = np.hypot(x[:, 0] - 0.3, x[:, 1]) > 0.2  # off the axis
    x = x[far & (np.abs(torus.value(x)) < 2)]
    # an exact signed distance: |∇D| = 1, and D(p + s n) = D(p) + s along the normal
    _, g = torus.derivatives(x)
    assert np.allclose(np.linalg.norm(g, axis=1), 1, atol=1e-14)
    union = SmoothMin(torus, TorusDistance(1.0, 0.5, (-2.2, 0.0, 0.0)), 0.4)
    for fn in (torus, union):
        err_g, err_h = _fd_check(fn, x)
        # central differences with step 1e-5: O(1e-10) truncation, O(1e-16/1e-5) rounding
        assert err_g < 1e-8 and err_h < 1e-7
    # the smooth min is min(f, g) − k log(1 + e^(−|f − g|/k)): between k e^(−Δ/k)/(1 + …) and k e^(−Δ/k) below it
    f, g, k = torus.value(x), union.g.value(x), 0.4
    gap = np.minimum(f, g) - union.value(x)
    delta = np.abs(f - g)
    assert np.all(gap >= 0) and np.all(gap <= k * np.exp(-delta / k) * (1 + 1e-12) + 1e-15)
    assert np.allclose(gap, k * np.log1p(np.exp(-delta / k)), rtol=1e-10, atol=1e-15)
    assert delta.min() < 0.2 and delta.max() > 2  # the points reach both the crease and the far side


def test_double_torus_mesh_is_genus_two_on_the_surface_and_well_shaped():
    s = double_torus_surface(resolution=12)
    assert s.euler_characteristic == -2 and s.n_components == 1 and not s.has_boundary
    assert np.abs(s.function.value(s.points)).max() < 1e-12
    q = triangle_shape_ratio(s.points, s.triangles)
    # 2·area/longest² (0.87 equilateral): relaxed, no angle below ~15°; marching tetrahedra alone leaves slivers
    assert q.min() > 0.25 and np.median(q) > 0.6
    raw_points, raw_triangles = marching_tetrahedra(s.function, -np.array([3.2, 2.0, 1.4]), [3.2, 2.0, 1.4], 0.2)
    assert triangle_shape_ratio(raw_points, raw_triangles).min() < 0.05
    assert shape_from_spec("double-torus:resolution=12").content_hash() == s.content_hash()  # deterministic
    assert shape_from_spec("double-torus:resolution=12,blend=0.3").content_hash() != s.content_hash()


def test_projection_jacobian_and_cells_on_the_surface():
    s = double_torus_surface(resolution=10)
    cell_map = s.cell_geometry().cell_map
    ref = np.array([[0.2, 0.3], [0.6, 0.1], [1 / 3, 1 / 3]])
    x, jac = cell_map.evaluate(ref)
    assert np.abs(s.function.value(x.reshape(-1, 3))).max() < 1e-13  # every quadrature point on the surface
    step = 1e-5
    for a in range(2):
        e = np.zeros(2)
        e[a] = step
        fd = (cell_map.evaluate(ref + e)[0] - cell_map.evaluate(ref - e)[0]) / (2 * step)
        assert np.abs(fd - jac[..., a]).max() < 1e-8 * np.abs(jac).max()
    # a point already on the surface projects to itself with ∂P/∂y the tangential projector
    p, dp = projection(s.function, s.points[:50])
    n = s.function.derivatives(s.points[:50])[1]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert np.abs(p - s.points[:50]).max() < 1e-14
    assert np.allclose(dp, np.eye(3) - n[:, :, None] * n[:, None, :], atol=1e-12)


def test_exact_geometry_area_independent_of_mesh_and_degree():
    """The cells tile the true surface: the area from the mass matrix does not depend on the mesh.

    A flat mesh misses it by O(h²) (2.7e-3 here); what is left is quadrature error, which
    falls like h^(q+1) (4.5e-6 at quadrature degree 4 on the coarse mesh, 1.2e-10 at degree 10).
    """
    coarse = compute_spectrum("double-torus:resolution=10", k=4, degree=1, quadrature_degree=10)
    fine = compute_spectrum("double-torus:resolution=16", k=4, degree=3)
    flat = compute_spectrum(double_torus_surface(resolution=16).as_triangle_mesh(), k=4, degree=1)
    assert abs(coarse.measure / fine.measure - 1) < 1e-9
    assert abs(flat.measure / fine.measure - 1) > 1e-3


def test_double_torus_eigenvalues_converge_at_the_p2_rate():
    """P2 on exact geometry: eigenvalue errors fall like h⁴ (a P4 spectrum on the finest mesh is the reference)."""
    ref = compute_spectrum("double-torus:resolution=16", k=8, degree=4).eigenvalues[1:]
    errors, sizes = [], []
    for res in (8, 16):
        spec = compute_spectrum(f"double-torus:resolution={res}", k=8, degree=2)
        errors.append(np.abs(spec.eigenvalues[1:] / ref - 1).max())
        sizes.append(np.sqrt(spec.measure / spec.n_dofs))
    rate = np.log(errors[0] / errors[1]) / np.log(sizes[0] / sizes[1])
    assert 3.4 < rate < 5.0, (errors, rate)


@pytest.mark.parametrize(
    "spec, problem",
    [
        ("double-torus:resolution=2", "cannot resolve it"),
        ("double-torus:resolution=6", "cannot resolve it"),
        ("double-torus:d=0.01", "χ = 2, not one and −2"),
        ("double-torus:resolution=5000", "grid points"),
        ("double-torus:d=3", "must overlap"),
        ("double-torus:r=1.2", "R > r > 0"),
        ("double-torus:blend=0", "blend > 0"),
        ("double-torus:R=inf", "finite"),
        ("double-torus:blend=1e-300", "between 1e-3 r and R"),
        ("double-torus:r=1e-9,R=2e-9,d=2.5e-9", "between 1e-3 r and R"),
    ],
)
def test_bad_double_torus_parameters_are_refused(spec, problem):
    with pytest.raises(ShapeSpecError, match=problem):
        shape_from_spec(spec)


def test_a_refused_built_in_is_not_called_unknown():
    from shapedna.geometry.io import load_shape

    with pytest.raises(ShapeSpecError) as bad:
        load_shape("double-torus:d=3")
    assert "must overlap" in str(bad.value) and "neither" not in str(bad.value)
    with pytest.raises(ShapeSpecError, match="neither a mesh file nor a built-in shape"):
        load_shape("double-tours")
