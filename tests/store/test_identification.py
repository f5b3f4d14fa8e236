"""Error estimates, verification of conversions and identification of copies."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from shapedna import compute_spectrum
from shapedna.fingerprint import fingerprint_budget, verify
from shapedna.geometry import load_shape
from shapedna.geometry.known_spectra import sphere_eigenvalues
from shapedna.store import Store, identify

ROTATION = Rotation.from_euler("xyz", [0.3, 1.1, -0.4]).as_matrix()


def test_error_estimate_is_the_error_of_p1_on_the_exact_sphere():
    # λ(P1) − λ(P2) on the same cells: P2's own error is O(h⁴), so the estimate is the true error to O(h²).
    spec = compute_spectrum("sphere", k=16, degree=1, resolution=8, estimate_errors=True)
    true = spec.eigenvalues[1:] - sphere_eigenvalues(16)[1:]
    est = spec.errors[1:]
    assert np.all(true > 0) and np.all(est > 0)  # conforming elements on exact geometry: upper bounds
    assert np.max(np.abs(est / true - 1)) < 0.05
    assert spec.errors[0] < 1e-10  # the zero mode is exact for both degrees


def test_errors_survive_json_and_the_store(tmp_path):
    from shapedna.solve import Spectrum

    spec = compute_spectrum("torus", k=8, degree=1, resolution=6, estimate_errors=True)
    assert np.array_equal(Spectrum.from_dict(json.loads(json.dumps(spec.to_dict()))).errors, spec.errors)
    plain = compute_spectrum("torus", k=8, degree=1, resolution=6)
    with Store(tmp_path / "s.sqlite") as db:
        sid = db.add(plain)
        assert db.get(sid).spectrum.errors is None
        assert db.add(spec) == sid  # same computation: the estimates are added to the stored row
        assert np.array_equal(db.get(sid).spectrum.errors, spec.errors)


def test_budget_bounds_the_true_fingerprint_error():
    spec = compute_spectrum("sphere", k=16, degree=1, resolution=6, estimate_errors=True)
    values, budget = fingerprint_budget(spec, normalization="first")
    exact = sphere_eigenvalues(16)[1:] / 2.0
    assert np.all(np.abs(values - exact) <= budget)


def test_verify_accepts_a_remeshed_moved_copy_and_rejects_a_1_percent_change():
    original = compute_spectrum("sphere", k=16, degree=2, resolution=5, estimate_errors=True)
    moved = load_shape("sphere", resolution=7).transformed(ROTATION, [3.0, -1.0, 2.0])
    copy = compute_spectrum(moved, k=16, degree=2, estimate_errors=True)
    assert verify(original, copy).preserved
    stretched = compute_spectrum("ellipsoid:a=1,b=1,c=1.01", k=16, degree=2, resolution=7, estimate_errors=True)
    result = verify(original, stretched)
    assert not result.preserved and len(result.failing) > 0
    # a change of size is a change with the default normalization, not with "first"
    bigger = compute_spectrum("sphere:radius=1.001", k=16, degree=2, resolution=7, estimate_errors=True)
    assert not verify(original, bigger).preserved
    assert verify(original, bigger, normalization="first").preserved
    # stretching by 1 % moves λ1 by 1.2 %: a tolerance of 2 % accepts it, 0.5 % does not
    assert verify(original, stretched, tolerance=0.02).preserved
    assert not verify(original, stretched, tolerance=0.005).preserved


def test_verify_needs_error_estimates():
    spec = compute_spectrum("sphere", k=6, degree=1, resolution=3)
    with pytest.raises(ValueError, match="estimate_errors"):
        verify(spec, spec)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    path = tmp_path_factory.mktemp("id") / "store.sqlite"
    with Store(path) as db:
        for spec in ("sphere", "ellipsoid:a=1,b=1,c=1.1", "torus:R=2,r=1", "torus:R=2,r=0.9", "cylinder"):
            db.add(compute_spectrum(spec, k=20, degree=2, estimate_errors=True), name=spec)
    return path


def test_identify_finds_a_moved_scaled_remeshed_copy(store):
    moved = load_shape("torus:R=2,r=1", resolution=9).transformed(2.7 * ROTATION, [0.0, 1.0, 0.0])
    suspect = compute_spectrum(moved, k=20, degree=2, estimate_errors=True)
    with Store(store) as db:
        result = identify(suspect, db)
    assert result.verdict == "copy" and result.match.name == "torus:R=2,r=1"
    assert result.runner_up.distance > result.runner_up.threshold  # the evidence: the runner-up is outside


def test_identify_across_representations_mesh_against_exact_surface(store):
    mesh = load_shape("icosphere", resolution=4).transformed(0.4 * ROTATION, [1.0, 2.0, 3.0])
    suspect = compute_spectrum(mesh, k=20, degree=1, estimate_errors=True)
    with Store(store) as db:
        result = identify(suspect, db)
    assert result.verdict == "copy" and result.match.name == "sphere"


def test_identify_rejects_a_different_shape_and_a_coarse_suspect_is_undetermined(store):
    with Store(store) as db:
        other = compute_spectrum("ellipsoid:a=1,b=1,c=1.05", k=20, degree=2, estimate_errors=True)
        assert identify(other, db).verdict == "no copy"
        coarse = compute_spectrum("icosphere", k=20, degree=1, resolution=3, estimate_errors=True)
        result = identify(coarse, db)  # its P1 error (4 %) exceeds τ: never a copy, whatever is near
        assert result.verdict == "undetermined" and result.match is None
        assert result.decision.low <= result.tolerance < result.decision.high
        assert result.resolution["degree"] >= 2 and 0 < result.resolution["budget_factor"] < 1


def test_cli_identify_and_verify(store, capsys):
    from shapedna.cli.arguments import NEGATIVE_VERDICT
    from shapedna.cli.main import main

    argv = ["identify", "ellipsoid:a=1.1,b=1,c=1", "-p", "3", "-k", "20", "--resolution", "4", "--db", str(store)]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "copy" and out["match"]["name"] == "ellipsoid:a=1,b=1,c=1.1"
    assert out["runner_up"]["distance"] > out["match"]["threshold"]
    assert main(["identify", "torus:R=2,r=0.95", "-p", "2", "-k", "20", "--db", str(store)]) == NEGATIVE_VERDICT
    assert "verdict: no copy" in capsys.readouterr().out
    verify_argv = ["verify", "sphere", "ellipsoid:a=1,b=1,c=1.01", "-p", "2", "-k", "12", "--resolution", "5"]
    assert main(verify_argv) == NEGATIVE_VERDICT
    assert "verdict: changed" in capsys.readouterr().out
    assert main([*verify_argv, "--tolerance", "0.02", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == "preserved"


def test_identify_a_nurbs_patch_converted_to_a_triangle_mesh():
    """The copyright case: a stored B-spline patch, the suspect an STL-like mesh of it, scaled ×2."""
    from shapedna.geometry import TriangleMesh
    from shapedna.geometry.meshing.grids import grid_triangulation
    from shapedna.geometry.parametric.nurbs import random_bspline_patch

    with Store(":memory:") as db:
        for seed in range(6):
            spec = compute_spectrum(random_bspline_patch(seed).to_surface(), k=20, degree=2, estimate_errors=True)
            db.add(spec, name=f"patch {seed}")
        patch = random_bspline_patch(3)
        (u0, u1), (v0, v1) = patch.domain
        verdicts = []
        for n in (24, 48):
            uv, cells = grid_triangulation(np.linspace(u0, u1, n + 1), np.linspace(v0, v1, n + 1))
            mesh = TriangleMesh(2.0 * patch.evaluate(uv)[0], cells, source="patch 3 as a mesh")
            verdicts.append(identify(compute_spectrum(mesh, k=20, degree=1, estimate_errors=True), db))
    coarse, fine = verdicts
    assert coarse.verdict == "undetermined"  # 24 × 24 with P1: its error is larger than τ
    assert fine.verdict == "copy" and fine.match.name == "patch 3"


def test_compare_says_same_shape_only_when_the_error_bounds_prove_it():
    from shapedna.fingerprint import compare_spectra

    a, big, other = (
        compute_spectrum(s, k=12, degree=2, resolution=3, estimate_errors=True)
        for s in ("sphere", "sphere:radius=3", "ellipsoid:a=1,b=1,c=1.2")
    )
    same = compare_spectra(a, big)
    assert same.same and same.verdict == "same shape" and same.n == 11 and same.mean_relative_difference < 1e-8
    assert same.rule.high <= same.tolerance == 0.01
    differ = compare_spectra(a, other, n=5, normalization="first")
    assert not differ.same and differ.verdict == "different shapes" and differ.n == 5
    assert differ.rule.low > 0.01
    assert compare_spectra(a, other, tolerance=1.0).same  # τ is the rule's: ≤ 100 % apart, proven
    few = compare_spectra(a, other, n=5, tolerance=1.0)  # but never "same" on fewer than MIN_VALUES values
    assert few.verdict == "undetermined" and "informative values" in few.reason
    bare = compute_spectrum("sphere:radius=3", k=12, degree=2, resolution=3)  # no error estimates
    unproven = compare_spectra(a, bare)
    assert unproven.distances["log-rms"] < 1e-8 and unproven.verdict == "undetermined" and unproven.rule is None
    assert unproven.reason.startswith("B has no error estimates")
    assert compare_spectra(a, big, reweight=True).verdict == "undetermined"  # the rule bounds plain values only
    keys = ["n", "normalization", "distances", "mean_relative_difference", "tolerance", "verdict", "reason"]
    assert list(differ.to_dict())[: len(keys)] == keys  # the order of `shapedna compare --json` (new ones after)


@pytest.mark.parametrize(
    ("source", "polyhedral"),
    [
        ("icosphere:radius=1.0,resolution=4", True),
        ("torus-mesh", True),
        ("/data/Bunny.OFF", True),
        ("part.stl", True),
        ("sphere:radius=1.0,resolution=4", False),
        ("patch.json", False),
        ("model.3dm", False),
    ],
)
def test_polyhedral_sources_are_told_by_their_name(source, polyhedral):
    from shapedna.fingerprint.budget import is_polyhedral_source

    assert is_polyhedral_source(source) is polyhedral


def test_identify_refine_recomputes_both_at_the_degree_that_decides(tmp_path, capsys):
    """A P1 store too coarse to prove a copy: undetermined (exit 4); --refine recomputes at P2 and decides."""
    from shapedna.cli.main import main

    db = str(tmp_path / "p1.sqlite")
    shapes = ["torus:R=2,r=1", "torus:R=2,r=0.7", "sphere"]
    assert main(["db", "add", *shapes, "--db", db, "-p", "1", "-k", "12", "--resolution", "12"]) == 0
    capsys.readouterr()
    argv = ["identify", "torus:R=2,r=1", "--resolution", "12", "--db", db]
    assert main(argv) == 4
    out = capsys.readouterr().out
    degree = int(out.split("# to decide:")[1].split("degree ")[1].split()[0])
    assert "verdict: undetermined" in out and degree >= 2
    assert main([*argv, "--refine"]) == 0
    out = capsys.readouterr().out
    assert f"--refine: the suspect and 1 stored shape(s) recomputed at P{degree}" in out and "copy of #1" in out


def test_identify_refine_subdivides_a_coarse_mesh_when_a_degree_up_is_not_enough(tmp_path, capsys):
    """42 vertices at P1, k = 12: P2 on the same cells is still undetermined; P2 subdivided once decides."""
    from shapedna.cli.main import main

    db = str(tmp_path / "coarse.sqlite")
    assert main(["db", "add", "icosphere:resolution=1", "torus-mesh", "--db", db, "-p", "1", "-k", "12"]) == 0
    capsys.readouterr()
    assert main(["identify", "icosphere:resolution=1", "--db", db, "--refine", "--no-map"]) == 0
    out = capsys.readouterr().out
    assert "recomputed at P2 (162 DOFs" in out  # 42 + 120 edges: the same cells
    assert "recomputed at P2 on meshes subdivided ×1 (642 DOFs" in out  # 162 + 480 edges
    assert "verdict: copy of #1 icosphere:resolution=1" in out


def test_refinement_steps_stay_within_the_dof_limit():
    from shapedna.fingerprint import refinement_steps

    # meshes: P2 at most (κ 7 there, 190 at P3), then subdivided; P2 spectra straight to subdivision
    assert refinement_steps(2, 10_000, subdividable=True) == [(2, 1), (2, 2)]
    assert refinement_steps(2, 10_000) == [(3, 0)]  # no subdivision of a smooth or CAD shape
    assert refinement_steps(1, 10_000, predicted=3, subdividable=True) == [(2, 0), (2, 1)]  # ×4, ×16 (×64 > 500k)
    # 40k P2 DOFs: subdivided once 160k, twice 640k > 500k
    assert refinement_steps(2, 40_000, subdividable=True) == [(2, 1)]
    assert refinement_steps(1, 10_000, dim=3) == [(2, 0)]
    # not above P4 but on smooth geometry: above it no κ was measured, so a P5 step could decide nothing
    assert refinement_steps(4, 1_000) == [] and refinement_steps(3, 1_000, predicted=5) == [(4, 0)]
    assert refinement_steps(3, 1_000, predicted=5, smooth=True) == [(5, 0)]


def test_the_polyhedral_note_is_told_by_the_shape_not_by_its_source_string():
    """In-memory meshes were missed (their source names no mesh file); exact flat polytopes get no note."""
    from shapedna import compute_spectrum, load_shape
    from shapedna.fingerprint.budget import polyhedral_note

    ico = load_shape("icosphere:resolution=2")
    arrays = compute_spectrum((np.asarray(ico.points), np.asarray(ico.cells)), k=4, degree=2)
    assert arrays.polyhedral is True and arrays.source == "(vertices, faces) arrays"
    assert polyhedral_note(arrays, "the suspect")  # the guess from the source string said no
    square = compute_spectrum("square", k=4, degree=2, resolution=4)
    assert square.polyhedral is False and not polyhedral_note(square, "the suspect")
    disk = compute_spectrum("disk", k=4, degree=2, resolution=4)
    assert disk.polyhedral is False and not polyhedral_note(disk, "the suspect")
    from shapedna.solve import Spectrum

    old = Spectrum.from_dict({**arrays.to_dict(), "polyhedral": None, "source": "part.stl"})
    assert old.polyhedral is None and polyhedral_note(old, "x")  # an older file: told from its source


def _write_off(path, points, cells) -> str:
    import meshio

    meshio.write(str(path), meshio.Mesh(np.asarray(points), [("triangle", np.asarray(cells))]))
    return str(path)


def test_identify_and_verify_prove_a_disguised_copy_by_its_mesh_map(tmp_path, capsys):
    """A coarse P1 mesh: its spectral bounds leave a moved, mirrored, renumbered, subdivided copy undetermined
    (exit 4); the map between the meshes proves the copy (exit 0) without a finer spectrum."""
    from shapedna.cli.main import main
    from shapedna.geometry.meshing.polyhedra import torus_mesh

    t = torus_mesh(resolution=10)
    p = np.asarray(t.points)
    original = _write_off(tmp_path / "bumpy.off", p * (1 + 0.1 * np.sin(3 * p[:, :1])), t.cells)
    sub = load_shape(original).subdivided(1)
    rng = np.random.default_rng(4)
    perm = rng.permutation(sub.n_points)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    matrix = 1.7 * Rotation.random(random_state=4).as_matrix() @ np.diag([-1.0, 1, 1])
    points = (np.asarray(sub.points) @ matrix.T + 3.0)[perm]
    copy = _write_off(tmp_path / "copy.off", points, inverse[np.asarray(sub.cells)][rng.permutation(sub.n_cells)])
    db = str(tmp_path / "s.sqlite")
    assert main(["db", "add", original, "torus-mesh", "--db", db, "-p", "1", "-k", "12"]) == 0
    capsys.readouterr()
    assert main(["identify", copy, "--db", db, "--no-map"]) == 4
    assert "verdict: undetermined" in capsys.readouterr().out
    assert main(["identify", copy, "--db", db]) == 0
    out = capsys.readouterr().out
    assert "mesh map: #1" in out and "midpoint-subdivided ×1" in out and "mirrored" in out
    assert f"verdict: copy of #1 {original}" in out
    assert main(["identify", copy, "--db", db, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["match"]["mesh_map"].startswith("a cell-for-cell map") and data["decision"]["mesh_map"]
    # the stored file replaced by another shape with the same cells: its map would prove nothing about the
    # stored spectrum, so there is none (the content hash differs from the row's)
    stretched = load_shape(original)
    _write_off(tmp_path / "bumpy.off", np.asarray(stretched.points) @ np.diag([1.06, 1, 0.95]), stretched.cells)
    assert main(["identify", copy, "--db", db]) == 4
    assert "no longer holds the shape that was stored" in capsys.readouterr().out
    assert main(["identify", copy, "--db", db, "--refine"]) == 4  # nor is it recomputed from the new file
    assert "--refine: #1" in (out := capsys.readouterr().out) and "no longer holds the shape that was stored" in out
    _write_off(tmp_path / "bumpy.off", stretched.points, stretched.cells)
    # verify: the same shape at another size, proven by the map (under "none" a change; "first" preserved)
    assert main(["verify", original, copy, "-k", "12"]) == 3
    assert "uniform scale" in capsys.readouterr().out
    assert main(["verify", original, copy, "-k", "12", "--normalization", "first"]) == 0
    assert "cell-for-cell map" in capsys.readouterr().out
