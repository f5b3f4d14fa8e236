"""Solids: the same FEM on tetrahedra (J is 3×3), against the exact spectrum of the box."""

from math import comb

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.errors import DegenerateMeshError, MeshError
from shapedna.fem.discretize import discretize
from shapedna.geometry.known_spectra import box_eigenvalues
from shapedna.geometry.mesh.tet import TetMesh
from shapedna.geometry.mesh.topology import entity_ids, local_entities
from shapedna.geometry.meshing.polyhedra import box_tet_mesh
from tests.helpers import loglog_slope, rotation


def test_box_mesh_is_valid_and_conforming():
    m = box_tet_mesh(1.0, 2.0, 0.5, n=3)
    assert m.volume == pytest.approx(1.0, rel=1e-13)
    # boundary faces: two triangles per boundary grid square
    nx, ny, nz = 6, 12, 3
    assert len(m.boundary_faces) == 4 * (nx * ny + ny * nz + nx * nz)
    assert m.n_components == 1


@pytest.mark.parametrize("p", [1, 2, 3])
def test_dofs_and_matrix_properties(p):
    m = box_tet_mesh(n=2)
    a, b, dm = discretize(m, p)
    edges = len(entity_ids(local_entities(m.cells, 2).reshape(-1, 2))[0])
    faces = len(entity_ids(local_entities(m.cells, 3).reshape(-1, 3))[0])
    assert dm.n_dofs == m.n_points + (p - 1) * edges + comb(p - 1, 2) * faces + comb(p - 1, 3) * m.n_cells
    assert b.sum() == pytest.approx(1.0, rel=1e-13)
    scale = abs(a).sum(axis=0).max()
    assert np.abs(a @ np.ones(a.shape[0])).max() < 1e-12 * scale
    assert abs(a - a.T).max() < 1e-14 * scale


RES = {1: (4, 8, 16), 2: (4, 8, 16), 3: (4, 6, 9)}


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_unit_cube_rate_is_2p(p, bc):
    exact = box_eigenvalues(1, 1, 1, 7, bc)
    nz = exact > 0
    errs = []
    for n in RES[p]:
        lam = compute_spectrum(f"cube:resolution={n}", k=7, degree=p, bc=bc).eigenvalues
        assert np.all(lam[nz] >= exact[nz] * (1 - 1e-10))
        errs.append(np.sum(np.abs(lam[nz] - exact[nz]) / exact[nz]))
    slope = loglog_slope(1.0 / np.array(RES[p]), np.array(errs))
    assert abs(slope - 2 * p) <= 0.35, (slope, errs)


def test_rigid_motion_and_scaling_of_a_solid():
    m = box_tet_mesh(1.0, 1.5, 0.7, n=3)
    lam = compute_spectrum(m, k=10, degree=2).eigenvalues
    moved = m.transformed(2.0 * rotation(9), offset=[3.0, 1.0, -2.0])
    np.testing.assert_allclose(compute_spectrum(moved, k=10, degree=2).eigenvalues * 4.0, lam, rtol=1e-9, atol=1e-9)


def test_invalid_tet_meshes():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], float)
    with pytest.raises(DegenerateMeshError):
        TetMesh(pts, np.array([[0, 1, 2, 4]]))  # flat
    with pytest.raises(MeshError, match="repeats"):
        TetMesh(pts, np.array([[0, 1, 1, 3]]))
    flipped = TetMesh(pts, np.array([[1, 0, 2, 3]]))
    assert flipped.volume == pytest.approx(1 / 6) and "reoriented" in flipped.notes[0]


# --- mapped solids with exact geometry -------------------------------------------------------------

from functools import cache  # noqa: E402

from shapedna.errors import SelfIntersectionError, SurfaceNotClosedError  # noqa: E402
from shapedna.geometry.catalog import parse_shape_spec, shape_from_spec  # noqa: E402
from shapedna.geometry.known_spectra import ball_eigenvalues, shell_eigenvalues, solid_cylinder_eigenvalues  # noqa: E402
from shapedna.geometry.mesh.curved import CurvedTetMesh, sphere_projection  # noqa: E402
from shapedna.geometry.meshing.polyhedra import icosphere, torus_mesh  # noqa: E402
from shapedna.geometry.parametric.solids import ball_solid, straight_tet_mesh  # noqa: E402


@cache
def _ball(p: int, n: int, bc: str = "dirichlet") -> np.ndarray:
    return compute_spectrum(f"ball:resolution={n}", k=10, degree=p, bc=bc).eigenvalues


def test_ball_map_jacobian_and_boundary():
    solid = ball_solid(resolution=1)
    q = np.random.default_rng(1).uniform(-1, 1, (500, 3))
    srt = np.sort(np.abs(q), axis=1)
    smooth = (srt[:, 2] - srt[:, 1] > 1e-2) & (np.abs(srt[:, 2] - 0.5) > 1e-2)  # away from the pieces' seams
    assert solid.patches[0].surface.check_jacobian(q[smooth], step=1e-5) < 1e-8
    a, b, dm = discretize(solid, 1)
    # P1 mass of the exact map: quadrature only — the 14-point degree-5 rule on 48 curved cells, whose
    # error falls like h^5–h^6 (1.1e-5, 3.8e-7, 4.1e-8 at resolutions 1, 2, 3)
    assert b.sum() == pytest.approx(4 / 3 * np.pi, rel=2e-5)
    assert discretize(solid, 1, quadrature_degree=9)[1].sum() == pytest.approx(4 / 3 * np.pi, rel=1e-7)
    assert dm.n_dofs == 5**3 and len(dm.boundary_dofs) == 5**3 - 3**3  # the grid nodes on the sphere
    assert dm.n_boundary_facets == 6 * 2 * 4**2
    assert np.abs(a @ np.ones(dm.n_dofs)).max() < 1e-12 * abs(a).sum(axis=0).max()


def test_unit_ball_dirichlet_exact_with_multiplicities():
    exact = ball_eigenvalues(10)  # π², then j_1 zeros² ×3, j_2 ×5, (2π)²
    np.testing.assert_allclose(exact[:4], [np.pi**2] + [4.493409457909064**2] * 3, rtol=1e-14)
    lam = _ball(3, 2)  # 15,625 DOFs
    assert np.all(lam >= exact * (1 - 1e-10))  # conforming FEM on the exact domain: upper bounds
    np.testing.assert_allclose(lam, exact, rtol=3e-4)
    assert lam[0] / np.pi**2 - 1 < 3e-6  # measured 2.0e-6; 1e-6 needs resolution 3 (50k DOFs)
    spread = [np.ptp(lam[1:4]) / lam[1], np.ptp(lam[4:9]) / lam[4]]  # the 3- and 5-fold clusters
    assert max(spread) < 3e-4


def test_unit_ball_lambda1_below_1e6():
    """λ1 = π² to better than 1e-6: P3 needs 50,653 DOFs (4.7e-7, too slow for a test); P5 on the
    coarsest grid, 9,261 DOFs, gives 1.5e-7 in a few seconds (P4 there: 2.6e-6, P6: 1.5e-8)."""
    lam = compute_spectrum("ball:resolution=1", k=1, degree=5, bc="dirichlet").eigenvalues
    assert 0 <= lam[0] / np.pi**2 - 1 < 1e-6


@pytest.mark.parametrize(("p", "ns"), [(1, (2, 4)), (2, (1, 2)), (3, (1, 2))])
def test_ball_rate_is_2p(p, ns):
    errs = [_ball(p, n)[0] / np.pi**2 - 1 for n in ns]  # λ1 (higher ones are pre-asymptotic at n = 1)
    slope = loglog_slope(1.0 / np.array(ns), np.array(errs))
    assert abs(slope - 2 * p) <= 0.8, (slope, errs)  # measured 1.8, 3.8, 5.3 (n = 1 is coarse)


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_solid_cylinder_is_disk_times_interval(bc):
    exact = solid_cylinder_eigenvalues(8, radius=1.0, height=2.0, bc=bc)
    nz = exact > 0
    errs = []
    for n in (1, 2):
        lam = compute_spectrum(f"solid-cylinder:resolution={n}", k=8, degree=3, bc=bc).eigenvalues
        assert np.all(lam[nz] >= exact[nz] * (1 - 1e-10))
        errs.append(np.max(np.abs(lam[nz] - exact[nz]) / exact[nz]))
    assert np.log2(errs[0] / errs[1]) > 5.0, errs  # P3: h⁶ (measured 5.4–5.6)
    assert errs[1] < 1e-3


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_spherical_shell_against_cross_product_roots(bc):
    exact = shell_eigenvalues(10, 0.5, 1.0, bc)
    if bc == "dirichlet":  # l = 0: j_0, y_0 cross product vanishes at κ = π/(b − a)
        assert exact[0] == pytest.approx((np.pi / 0.5) ** 2, rel=1e-12)
    nz = exact > 0
    errs = []
    for p in (2, 3):
        spec = compute_spectrum("shell:a=0.5,b=1,resolution=2", k=10, degree=p, bc=bc)
        # the measure carries only the quadrature error (degree 2p + 2 on curved cells: 2e-9 for P2 here)
        assert spec.measure == pytest.approx(4 / 3 * np.pi * (1 - 0.125), rel=1e-8)
        errs.append(np.max(np.abs(spec.eigenvalues[nz] - exact[nz]) / exact[nz]))
    assert errs[1] < errs[0] / 10 and errs[1] < 1e-3, errs


def test_mapped_solid_rigid_motion_and_scaling():
    solid = ball_solid(resolution=1)
    base = compute_spectrum(solid, k=10, degree=2, bc="dirichlet")
    moved = solid.transformed(3.0 * rotation(4), offset=[1.0, -2.0, 0.5])
    assert moved.exact_volume == pytest.approx(27 * 4 / 3 * np.pi)
    spec = compute_spectrum(moved, k=10, degree=2, bc="dirichlet")
    assert spec.measure == pytest.approx(27 * base.measure, rel=1e-12)
    np.testing.assert_allclose(spec.eigenvalues * 9.0, base.eigenvalues, rtol=1e-9)


def test_solid_specs_parse():
    assert parse_shape_spec("solid-cylinder:radius=2,height=3") == ("solid-cylinder", {"radius": 2.0, "height": 3.0})
    assert shape_from_spec("ball", h=0.25).source == "ball:radius=1.0,resolution=2"
    with pytest.raises(ValueError, match="a < b"):
        shape_from_spec("shell:a=2,b=1")


def test_isoparametric_ball_recovers_the_rate():
    exact = np.pi**2
    errs, straight = [], []
    for n in (1, 2):
        mesh = straight_tet_mesh(ball_solid(resolution=n))
        curved = CurvedTetMesh(mesh, sphere_projection(1.0), name="unit sphere")
        errs.append(compute_spectrum(curved, k=1, degree=2, bc="dirichlet").eigenvalues[0] / exact - 1)
        straight.append(compute_spectrum(mesh, k=1, degree=2, bc="dirichlet").eigenvalues[0] / exact - 1)
    assert np.log2(errs[0] / errs[1]) > 3.5, errs  # P2 geometry: h⁴ (measured 3.8)
    assert np.log2(abs(straight[0] / straight[1])) < 2.5  # straight cells: the O(h²) geometric error
    assert errs[1] < abs(straight[1]) / 10


# --- closed surface → solid (TetGen) ---------------------------------------------------------------


def _enclosed_volume(mesh) -> float:
    p = mesh.points[mesh.cells]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6)


def test_tetgen_solid_of_icosphere_and_torus():
    pytest.importorskip("tetgen", reason="the optional mesher TetGen (extra 'solid') is not installed")
    from shapedna.geometry.meshing.tetrahedralize import tetrahedralize

    errs = []
    for level, h in ((2, 0.3), (3, 0.15)):
        surface = icosphere(resolution=level)
        solid = tetrahedralize(surface, h=h)
        assert solid.volume == pytest.approx(_enclosed_volume(surface), rel=1e-10)
        assert np.max(np.abs(solid.points).max()) <= 1 + 1e-12
        errs.append(compute_spectrum(solid, k=1, degree=2, bc="dirichlet").eigenvalues[0] / np.pi**2 - 1)
    assert 0 < errs[1] < errs[0] / 3, errs  # polyhedral ball → ball: O(h²)
    torus = torus_mesh(resolution=12)
    solid = tetrahedralize(torus, h=0.4)
    assert solid.volume == pytest.approx(_enclosed_volume(torus), rel=1e-10)
    assert solid.n_components == 1 and len(solid.boundary_faces) >= torus.n_cells


def test_tetgen_rejects_open_and_self_intersecting_surfaces():
    pytest.importorskip("tetgen", reason="the optional mesher TetGen (extra 'solid') is not installed")
    from shapedna.geometry import TriangleMesh
    from shapedna.geometry.meshing.tetrahedralize import tetrahedralize

    m = icosphere(resolution=2)
    with pytest.raises(SurfaceNotClosedError, match="not closed"):
        tetrahedralize(TriangleMesh(m.points, m.cells[:-2]))
    shifted = m.points + np.array([0.5, 0.1, 0.05])
    two = TriangleMesh(np.vstack([m.points, shifted]), np.vstack([m.cells, m.cells + m.n_points]))
    with pytest.raises(SelfIntersectionError, match="intersects itself"):
        tetrahedralize(two)


def test_cli_spectrum_solid(capsys):
    pytest.importorskip("tetgen", reason="the optional mesher TetGen (extra 'solid') is not installed")
    from shapedna.cli.main import main

    assert main(["spectrum", "icosphere:resolution=2", "--solid", "--h", "0.3", "-k", "4", "--bc", "dirichlet"]) == 0
    out = capsys.readouterr().out
    assert "solid of icosphere" in out
    lam = float(out.strip().splitlines()[-4].split()[1])
    assert abs(lam / np.pi**2 - 1) < 0.1  # the polyhedral ball's λ1 is near π²
    assert main(["spectrum", "disk", "--solid"]) == 1  # an open surface encloses nothing
    assert "not closed" in capsys.readouterr().err


# --- the iterative path for very large problems ----------------------------------------------------


def test_lobpcg_amg_matches_the_factorization():
    pytest.importorskip("pyamg", reason="pyamg (extra 'amg') is not installed")
    from shapedna.solve import smallest_eigenpairs
    from shapedna.solve.backends import estimate_factor_bytes

    a, b, _ = discretize(box_tet_mesh(n=6), 2)  # 2,197 DOFs
    direct = smallest_eigenpairs(a, b, 5, method="block")
    iterative = smallest_eigenpairs(a, b, 5, method="lobpcg")
    assert iterative.info.method == "lobpcg-amg"
    np.testing.assert_allclose(iterative.eigenvalues, direct.eigenvalues, rtol=1e-8, atol=1e-9)
    # the automatic choice: factorize up to ~450k DOFs of a solid, iterate beyond
    assert estimate_factor_bytes(1_000_000, 3) > 24e9 > estimate_factor_bytes(400_000, 3)
    assert estimate_factor_bytes(1_000_000, 2) is None
