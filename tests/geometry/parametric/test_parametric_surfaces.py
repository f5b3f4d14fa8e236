"""Parametrized surfaces: integrals on the true surface, glued parameter domains, exact spectra."""

from math import comb, pi

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.fem.discretize import discretize
from shapedna.geometry import load_shape
from shapedna.geometry.known_spectra import disk_eigenvalues, sphere_eigenvalues
from shapedna.geometry.parametric.surfaces import (
    cylinder_surface,
    disk_surface,
    ellipsoid_surface,
    sphere_surface,
    torus_surface,
)
from tests.helpers import loglog_slope, rotation

SURFACES = {
    "sphere": lambda: sphere_surface(radius=1.3, resolution=3),
    "sphere-slerp": lambda: sphere_surface(radius=1.3, map="slerp", resolution=3),
    "sphere-latlon": lambda: sphere_surface(radius=1.3, map="latlon", resolution=5),
    "ellipsoid": lambda: ellipsoid_surface(1.0, 2.0, 0.5, resolution=3),
    "ellipsoid-slerp": lambda: ellipsoid_surface(1.0, 2.0, 0.5, map="slerp", resolution=3),
    "ellipsoid-latlon": lambda: ellipsoid_surface(1.0, 2.0, 0.5, map="latlon", resolution=5),
    "torus": lambda: torus_surface(R=2.0, r=0.6, resolution=6),
    "cylinder": lambda: cylinder_surface(radius=0.8, height=2.5, resolution=8),
    "disk": lambda: disk_surface(radius=1.5, resolution=4),
}


@pytest.mark.parametrize("name", SURFACES)
def test_analytic_jacobians_match_finite_differences(name):
    surf = SURFACES[name]()
    rng = np.random.default_rng(0)
    for patch in surf.patches:
        lo, hi = patch.uv.min(axis=0), patch.uv.max(axis=0)
        uv = lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(20, 2)) * np.array([1.0, 1.0])
        if name in ("sphere", "ellipsoid", "sphere-slerp", "ellipsoid-slerp"):  # stay inside the face triangle
            uv = uv * 0.45
        assert patch.surface.check_jacobian(uv) < 1e-8


@pytest.mark.parametrize("p", [1, 2, 3])
@pytest.mark.parametrize("name", ["sphere", "sphere-slerp", "sphere-latlon", "torus", "cylinder", "disk"])
def test_mass_matrix_integrates_the_exact_area(name, p):
    surf = SURFACES[name]()
    # with enough quadrature the area is exact to round-off (no geometric discretization error) ...
    _, b_exact, _ = discretize(surf, p, quadrature_degree=16)
    assert b_exact.sum() == pytest.approx(surf.exact_area, rel=1e-13)
    # ... and the default degree 2p + 4 leaves a quadrature error of order h^(2p+5), far below the
    # O(h^2p) eigenvalue error of these coarse meshes (h ≈ 0.4): 1e-9 bounds it with a margin
    a, b, _dm = discretize(surf, p)
    assert b.sum() == pytest.approx(surf.exact_area, rel=1e-8)
    scale = abs(a).sum(axis=0).max()
    assert np.abs(a @ np.ones(a.shape[0])).max() < 1e-10 * scale
    assert abs(a - a.T).max() < 1e-13 * scale


@pytest.mark.parametrize("p", [1, 2, 3])
def test_glued_sphere_and_torus_have_the_dofs_of_closed_surfaces(p):
    # cube-free check of the gluing: DOFs = V + (p−1)E + C(p−1,2)F with V − E + F = χ
    n = 3
    f = 20 * n * n
    _, _, dm = discretize(sphere_surface(resolution=n), p)
    assert dm.n_dofs == (f // 2 + 2) + (p - 1) * (3 * f // 2) + comb(p - 1, 2) * f
    assert dm.n_boundary_facets == 0
    _, _, dm = discretize(sphere_surface(map="slerp", resolution=n), p)
    assert dm.n_dofs == (f // 2 + 2) + (p - 1) * (3 * f // 2) + comb(p - 1, 2) * f
    # latitude-longitude grid: the θ = 0, π rows collapse to the poles, the cells there keep their interiors
    rows, cols = 4, 6
    _, _, dm = discretize(sphere_surface(map="latlon", aspect=1.5, resolution=rows), p)
    v, e, f = (rows - 1) * cols + 2, (rows - 1) * cols + 2 * rows * cols, 2 * rows * cols
    assert dm.n_dofs == v + (p - 1) * e + comb(p - 1, 2) * f
    assert dm.n_boundary_facets == 0
    torus = torus_surface(R=2.0, r=1.0, resolution=4)
    _, _, dm = discretize(torus, p)
    f = torus.n_cells
    assert dm.n_dofs == f // 2 + (p - 1) * (3 * f // 2) + comb(p - 1, 2) * f
    assert dm.n_boundary_facets == 0


RES = {1: (6, 12, 24), 2: (3, 6, 12), 3: (2, 4, 8)}


@pytest.mark.parametrize("p", [1, 2, 3])
def test_exact_sphere_converges_at_rate_2p(p):
    exact = sphere_eigenvalues(16)
    errs = []
    for n in RES[p]:
        lam = compute_spectrum("sphere", k=16, degree=p, resolution=n).eigenvalues
        assert np.all(lam[1:] >= exact[1:] * (1 - 1e-10))  # conforming FEM on the exact surface: from above
        errs.append(np.max(np.abs(lam[1:] - exact[1:]) / exact[1:]))
    slope = loglog_slope(1.0 / np.array(RES[p]), np.array(errs))
    assert abs(slope - 2 * p) <= 0.25, (slope, errs)


def test_exact_sphere_multiplicities_and_accuracy():
    lam = compute_spectrum("sphere", k=36, degree=3, resolution=6).eigenvalues
    exact = sphere_eigenvalues(36)
    np.testing.assert_allclose(lam[1:], exact[1:], rtol=2e-5)
    assert abs(lam[0]) < 1e-9


def test_sphere_map_specs_parse_and_keep_the_default_hash():
    from shapedna.errors import ShapeSpecError
    from shapedna.geometry.catalog import parse_shape_spec

    assert parse_shape_spec("sphere:map=slerp,resolution=8") == ("sphere", {"map": "slerp", "resolution": 8})
    assert parse_shape_spec("sphere:map = latlon ,aspect=0.8") == ("sphere", {"map": "latlon", "aspect": 0.8})
    s = load_shape("sphere:map=latlon,aspect=0.8,resolution=27")
    assert s.source == "sphere:radius=1.0,map=latlon,aspect=0.8,resolution=27"
    assert load_shape(s.source).content_hash() == s.content_hash()  # the source rebuilds the shape
    assert load_shape("sphere:map=slerp", h=0.3).source == "sphere:radius=1.0,map=slerp,resolution=4"
    # the default map is the original one: same source, same content hash as before maps were named
    default = load_shape("sphere:resolution=8")
    assert default.source == "sphere:radius=1.0,resolution=8"
    assert default.content_hash() == load_shape("sphere:map=gnomonic,resolution=8").content_hash()
    assert default.content_hash().startswith("ce3ffe1052ab0c47")
    assert load_shape("sphere:map=slerp,resolution=8").content_hash() != default.content_hash()
    with pytest.raises(ShapeSpecError, match="unknown sphere map 'cube'"):
        load_shape("sphere:map=cube")
    with pytest.raises(ShapeSpecError, match="aspect sets the columns of map=latlon only"):
        load_shape("sphere:aspect=1")
    with pytest.raises(ShapeSpecError, match="is not a number"):
        load_shape("sphere:radius=slerp")


def test_the_three_maps_of_an_ellipsoid_agree():
    """One ellipsoid, three parametrizations: P3 eigenvalues 1..7 agree to their discretization error.

    Measured: gnomonic and slerp (resolution 4, 1,442 DOFs) within 1.1e-5 of each other, latlon (10 rows,
    1,742 DOFs) within 7.2e-5 of gnomonic.
    """
    lam = {
        m: compute_spectrum(f"ellipsoid:a=1,b=2,c=0.5,map={m}", k=8, degree=3, resolution=r).eigenvalues[1:]
        for m, r in (("gnomonic", 4), ("slerp", 4), ("latlon", 10))
    }
    np.testing.assert_allclose(lam["slerp"], lam["gnomonic"], rtol=3e-5)
    np.testing.assert_allclose(lam["latlon"], lam["gnomonic"], rtol=2e-4)


def _p3_cluster_errors(spec: str, resolution: int) -> tuple[int, np.ndarray]:
    """DOFs and the relative errors of eigenvalues 1..120 (l = 1..10) of the unit sphere, P3."""
    spec_ = compute_spectrum(spec, k=122, degree=3, resolution=resolution)
    exact = sphere_eigenvalues(122)[1:121]
    err = spec_.eigenvalues[1:121] / exact - 1
    assert np.all(err > -1e-10)  # conforming FEM on the exact surface: upper bounds
    return spec_.n_dofs, err


def test_sphere_lambda101_at_the_papers_node_count():
    """λ101 = 110 with ~5,400 nodes: the paper's P3 gives 3.3e-5 (5,447 nodes), the issue asks ≤ 3e-6.

    With the same 5,762 nodes our P3 reaches 6.2e-5 (on 20 projected icosahedron faces; a cube sphere
    is worse: 1.5e-4 at 5,402), P4 5.5e-6, P6 7.4e-8, P8 1.1e-9: at a fixed node count the error falls
    exponentially with the degree on exact geometry, so the bar is met by raising p, not by more nodes.
    Other P3 maps measured for issue 15 (error · DOFs³: 1.2e7 here, 5.3e6 for the seed): the equi-angular
    cubed sphere 1.5e-4 at 5,402 and 2.1e-5 at 10,586 (2.4e7: right triangles), the icosahedral vertices
    relaxed by Lloyd steps on the sphere (face-to-corner area ratio 1.73 → 1.45) 5.75e-5 at 5,762 (1.1e7),
    latitude rows with ~sin θ cells per row 9.0e-5 at 5,564 (1.55e7; pole cells, cluster error up to 6.7e-4).
    ``map=slerp`` (spherical barycentric faces, area ratio 1.18) on the same triangles: λ100 5.46e-5 and
    the worst of l = 1..10 6.48e-5 against 6.22e-5 and 6.92e-5 (1.04e7 and 1.24e7 against 1.19e7, 1.32e7).
    """
    assert sphere_eigenvalues(122)[101] == 110
    dofs, gnomonic = _p3_cluster_errors("sphere", 8)  # gnomonic[i] is the error of eigenvalues[i + 1]
    assert dofs == 5762 and gnomonic[100] < 1e-4
    spec = compute_spectrum("sphere", k=122, degree=6, resolution=4)
    assert spec.n_dofs == 5762 and abs(spec.eigenvalues[101] / 110 - 1) < 3e-6
    dofs, slerp = _p3_cluster_errors("sphere:map=slerp", 8)
    assert dofs == 5762
    # the l = 10 cluster (eigenvalues 100..120): both its lowest member and its worst one are better
    assert slerp[99] < gnomonic[99] and slerp.max() < gnomonic.max()  # measured 12 % and 6 % better


def test_latlon_sphere_meets_the_seeds_lambda101_with_its_lowest_modes_only():
    """The seed's P3 bars, 3.3e-5 at ≤ 5,447 and 3.6e-6 at ≤ 11,522 DOFs, met by a latitude-longitude grid.

    Rows 27 and 40 with ``aspect=0.8`` (22 and 32 columns; 5,282 and 11,426 DOFs): λ100 = 110 to 1.66e-5
    and 1.59e-6, λ101 to 2.90e-5 and 2.90e-6 (the default quadrature; degree 16 and 22: 2.92e-5, 2.92e-6).
    The grid resolves the modes of small |m| about the axis best — the zonal Y₁₀⁰ gives the cluster's
    lowest value — while its other members are off by up to 4.0e-3 and 4.8e-4: the gnomonic icosahedral
    map's λ100 is its cluster's worst within 10 %, the lat-lon grid's λ100 is its best by a factor 240 and 300.
    """
    for rows, n_dofs, bar in ((27, 5282, 3.3e-5), (40, 11426, 3.6e-6)):
        dofs, err = _p3_cluster_errors("sphere:map=latlon,aspect=0.8", rows)
        assert dofs == n_dofs
        assert err[99] < bar and err[100] < bar  # eigenvalues[100] and [101], the first two of l = 10
        assert err[99:120].max() > 10 * bar  # not the cluster: its worst member misses the bar tenfold


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_cylinder_matches_its_exact_spectrum(bc):
    radius, height = 1.0, pi  # height/(2π radius) = 1/2: the axial divisions halve exactly with h
    m, n = np.meshgrid(np.arange(0, 12), np.arange(1 if bc == "dirichlet" else 0, 12))
    vals = (m / radius) ** 2 + (n * pi / height) ** 2
    exact = np.sort(np.concatenate([vals[m == 0], np.repeat(vals[m > 0], 2)]))[:20]
    spec = f"cylinder:radius={radius},height={height!r}"
    nz = exact > 0
    errs = []
    for n in (12, 24, 48):
        lam = compute_spectrum(spec, k=20, degree=3, bc=bc, resolution=n).eigenvalues
        errs.append(np.max(np.abs(lam[nz] - exact[nz]) / exact[nz]))
    slope = loglog_slope(1.0 / np.array([12, 24, 48]), np.array(errs))
    assert abs(slope - 6) <= 0.25, (slope, errs)
    # the low end is exact to the accuracy the h⁶ rate predicts
    np.testing.assert_allclose(lam[:10][nz[:10]], exact[:10][nz[:10]], rtol=1e-7)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_polar_disk_dirichlet_converges_at_rate_2p(p):
    exact = disk_eigenvalues(10)
    res = {1: (8, 16, 32), 2: (4, 8, 16), 3: (4, 8, 16)}[p]
    errs = []
    for n in res:
        lam = compute_spectrum("disk", k=10, degree=p, bc="dirichlet", resolution=n).eigenvalues
        errs.append(np.max(np.abs(lam - exact) / exact))
    slope = loglog_slope(1.0 / np.array(res), np.array(errs))
    assert abs(slope - 2 * p) <= 0.25, (slope, errs)


def test_polar_disk_p3_lambda99():
    lam = compute_spectrum("disk", k=99, degree=3, bc="dirichlet", resolution=24).eigenvalues
    assert abs(lam[98] / disk_eigenvalues(99)[98] - 1) < 5e-6


def test_torus_p3_self_convergence_and_double_eigenvalues():
    specs = [compute_spectrum("torus:R=2,r=1", k=20, degree=3, resolution=n).eigenvalues for n in (6, 12, 24)]
    d1 = np.max(np.abs(specs[0] - specs[2])[1:] / specs[2][1:])
    d2 = np.max(np.abs(specs[1] - specs[2])[1:] / specs[2][1:])
    # e_n ≈ C h⁶: (e_6 − e_24) / (e_12 − e_24) = (4⁶ − 1) / (2⁶ − 1) = 65 in the asymptotic regime
    assert d1 / d2 > 40
    lam = specs[2]
    # rotational symmetry about the axis: every mode with angular number m ≠ 0 comes in a pair
    gaps = np.diff(lam[1:]) / lam[2:]
    pairs = np.sum(gaps < 1e-9)
    assert pairs >= 8


def test_rigid_motion_and_scaling_of_a_parametric_surface():
    surf = ellipsoid_surface(1.0, 1.5, 0.7, resolution=4)
    lam = compute_spectrum(surf, k=15, degree=2).eigenvalues
    moved = surf.transformed(2.5 * rotation(5), offset=[1.0, -2.0, 3.0])
    lam2 = compute_spectrum(moved, k=15, degree=2).eigenvalues
    np.testing.assert_allclose(lam2 * 2.5**2, lam, rtol=1e-9, atol=1e-9 * lam[-1])


def test_one_hash_one_shape_for_moved_and_unnamed_maps(tmp_path):
    """Moved copies and maps of one (default) name were one hash: the store kept one row for two shapes."""
    from shapedna.geometry.parametric.maps import SurfaceMap
    from shapedna.geometry.parametric.surfaces import ParametricSurface
    from shapedna.store import Store

    surf = ellipsoid_surface(1.0, 1.0, 1.0, resolution=3)
    stretched = surf.transformed(np.diag([1.0, 1.0, 1.3]))
    assert stretched.content_hash() not in (surf.content_hash(), surf.transformed(np.eye(3)).content_hash())
    assert stretched.content_hash() == surf.transformed(np.diag([1.0, 1.0, 1.3])).content_hash()  # deterministic
    patch = surf.patches[0]
    a, b = (
        ParametricSurface([type(patch)(patch.uv, patch.cells, SurfaceMap(lambda uv, c=c: patch.surface.point(uv) * c))])
        for c in (1.0, 1.1)
    )  # both named "map"
    assert a.content_hash() != b.content_hash()
    move = np.diag([1.0, 2.0, 1.0])  # two unnamed maps moved alike stay two shapes (review: one hash)
    assert a.transformed(move).content_hash() != b.transformed(move).content_hash()
    with Store(tmp_path / "s.sqlite") as db:
        first = db.add(compute_spectrum(surf.transformed(np.eye(3)), k=6, degree=1))
        second = db.add(compute_spectrum(stretched, k=6, degree=1, estimate_errors=True))
        assert first != second and db.get(first).spectrum.errors is None  # not merged into the first row


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_hemisphere_spectrum_and_multiplicities(bc):
    from shapedna.geometry.known_spectra import hemisphere_eigenvalues

    exact = hemisphere_eigenvalues(16, bc=bc)
    errs = []
    for n in (6, 12, 24):
        lam = compute_spectrum("hemisphere", k=16, degree=2, bc=bc, resolution=n).eigenvalues
        nz = exact > 0
        errs.append(np.max(np.abs(lam[nz] / exact[nz] - 1)))
    slope = loglog_slope(1.0 / np.array([6, 12, 24]), np.array(errs))
    assert abs(slope - 4) <= 0.25, (slope, errs)
    ls = np.rint((-1 + np.sqrt(1 + 4 * np.maximum(lam, 0))) / 2).astype(int)
    counts = np.bincount(ls)
    expected = [ll if bc == "dirichlet" else ll + 1 for ll in range(len(counts))]
    assert counts[:-1].tolist() == expected[:-1]  # the last group may be cut by k


@pytest.mark.parametrize(("bc", "p"), [("dirichlet", 2), ("neumann", 3)])
def test_annulus_against_bessel_cross_products(bc, p):
    from shapedna.geometry.known_spectra import annulus_eigenvalues

    exact = annulus_eigenvalues(10, 0.5, 1.0, bc)
    nz = exact > 0
    errs = []
    for n in (6, 12, 24):
        lam = compute_spectrum("annulus:a=0.5,b=1", k=10, degree=p, bc=bc, resolution=n).eigenvalues
        errs.append(np.max(np.abs(lam[nz] / exact[nz] - 1)))
    slope = loglog_slope(1.0 / np.array([6, 12, 24]), np.array(errs))
    assert abs(slope - 2 * p) <= 0.3, (slope, errs)


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_exact_disk_list_obeys_weyl_with_its_boundary_term(bc):
    # N(λ) = λ A/4π ∓ L √λ/4π + O(λ^(1/3)): for the unit disk λ/4 ∓ √λ/2
    lam = disk_eigenvalues(1000, bc=bc)
    sign = -1 if bc == "dirichlet" else 1
    for j in (250, 500, 999):
        mid = 0.5 * (lam[j] + lam[j + 1]) if j + 1 < len(lam) else lam[j]
        assert abs((j + 1) - (mid / 4 + sign * np.sqrt(mid) / 2)) < 3 * mid ** (1 / 3)


def _flat(dx: float):
    from shapedna.geometry import SurfaceMap

    jac = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    return SurfaceMap(
        lambda q: np.column_stack([q[:, 0] + dx, q[:, 1], 0 * q[:, 0]]),
        lambda q: np.broadcast_to(jac, (len(q), 3, 2)).copy(),
        name=f"flat+{dx}",
    )


def test_patches_meeting_without_shared_vertices_are_an_error_not_a_slit():
    from shapedna.errors import NonConformingError
    from shapedna.geometry import ParametricSurface
    from shapedna.geometry.meshing.grids import grid_triangulation
    from shapedna.geometry.parametric.conformity import find_cracks
    from shapedna.geometry.parametric.maps import ParametricPatch

    def two_squares(n1: int, n2: int) -> ParametricSurface:
        patches = []
        for n, dx in ((n1, 0.0), (n2, 1.0)):
            uv, cells = grid_triangulation(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
            patches.append(ParametricPatch(uv, cells, _flat(dx)))
        return ParametricSurface(tuple(patches), source="two unit squares")

    glued = compute_spectrum(two_squares(6, 6), k=4, degree=2, bc="dirichlet")
    assert abs(glued.eigenvalues[0] / (np.pi**2 * 1.25) - 1) < 1e-3  # the 2×1 rectangle: π²(1 + 1/4)
    cracked = two_squares(6, 7)  # 6 and 7 divisions on the shared edge x = 1: only its end points meet
    cracks = find_cracks(cracked.patches)
    # the 6 + 7 edges along x = 1, except the two pairs at the ends that share a corner vertex
    assert len(cracks) == 6 + 7 - 2 and np.allclose(cracks[:, 0], 1.0)
    with pytest.raises(NonConformingError, match="crack"):
        compute_spectrum(cracked, k=4, degree=2, bc="dirichlet")
    for name in ("sphere", "torus", "cylinder", "disk", "annulus", "cap"):  # glued seams and poles: no cracks
        assert len(find_cracks(load_shape(name).patches)) == 0


@pytest.mark.parametrize("p", [1, 2, 3])
def test_ogrid_disk_converges_at_rate_2p_without_a_singular_centre(p):
    exact = disk_eigenvalues(10, bc="dirichlet")
    sizes, errs = (4, 8, 16) if p < 3 else (3, 6, 12), []
    for n in sizes:
        lam = compute_spectrum("disk-ogrid", k=10, degree=p, bc="dirichlet", resolution=n).eigenvalues
        errs.append(np.sum(np.abs(lam / exact - 1)))
    slope = loglog_slope(1.0 / np.array(sizes), errs)
    assert abs(slope - 2 * p) <= 0.35, (slope, errs)


def test_two_parametrizations_of_the_disk_and_the_cap_agree():
    from shapedna.geometry.known_spectra import hemisphere_eigenvalues

    polar = compute_spectrum("disk", k=30, degree=3, bc="neumann", resolution=16).eigenvalues
    ogrid = compute_spectrum("disk-ogrid", k=30, degree=3, bc="neumann", resolution=12).eigenvalues
    exact = disk_eigenvalues(30, bc="neumann")
    # P3 at ~4,800 and ~6,000 DOFs: both within 3e-5 of the Bessel values up to λ29
    assert np.max(np.abs(ogrid[1:] / exact[1:] - 1)) < 3e-5 and np.max(np.abs(polar[1:] / exact[1:] - 1)) < 3e-5
    cap = compute_spectrum("cap-ogrid:radius=2", k=16, degree=3, bc="dirichlet", resolution=12)
    assert cap.measure == pytest.approx(8 * pi, rel=1e-12)  # hemisphere of radius 2: the exact area
    np.testing.assert_allclose(cap.eigenvalues, hemisphere_eigenvalues(16, bc="dirichlet") / 4, rtol=1e-5)
