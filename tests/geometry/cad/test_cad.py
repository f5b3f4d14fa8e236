"""CAD models through gmsh: exact B-Rep faces at rate h^(2p), solids, units, errors, verify.

Every part is made here with gmsh's OpenCASCADE API and written to STEP (or BREP) in a
temporary folder; meshes are kept small (the whole module runs in well under a minute).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("gmsh")

from shapedna import compute_spectrum, load_shape
from shapedna.errors import CadFileError, CadLibraryError, CadTopologyError, MissingDependencyError
from shapedna.fingerprint.budget import verify
from shapedna.geometry.cad import CadSolid, CadSurface, gmsh_session, read_cad, read_cad_solid, unit_of_notes
from shapedna.geometry.known_spectra import (
    annulus_eigenvalues,
    box_eigenvalues,
    disk_eigenvalues,
    hemisphere_eigenvalues,
    solid_cylinder_eigenvalues,
    sphere_eigenvalues,
)


def write_part(path, build, *suffixes):
    """Build a part with gmsh's OCC API (``build(occ)``) and write it to ``path`` with each suffix."""
    with gmsh_session() as gmsh:
        build(gmsh.model.occ)
        gmsh.model.occ.synchronize()
        out = []
        for suffix in suffixes or (".step",):
            target = path.with_suffix(suffix)
            gmsh.write(str(target))
            out.append(target)
    return out[0] if len(out) == 1 else out


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    d = tmp_path_factory.mktemp("cad")
    return {
        "sphere": write_part(d / "sphere", lambda o: o.addSphere(0, 0, 0, 1)),
        "disk": write_part(d / "disk", lambda o: o.addDisk(0, 0, 0, 1, 1)),
        "annulus": write_part(
            d / "annulus", lambda o: o.cut([(2, o.addDisk(0, 0, 0, 1, 1))], [(2, o.addDisk(0, 0, 0, 0.5, 0.5))])
        ),
        "torus": write_part(d / "torus", lambda o: o.addTorus(0, 0, 0, 2, 1)),
        "box": write_part(d / "box", lambda o: o.addBox(0, 0, 0, 1, 0.8, 0.6)),
        "cylinder": write_part(d / "cylinder", lambda o: o.addCylinder(0, 0, 0, 0, 0, 2, 1)),
    }


def rate(errors, hs):
    return float(np.polyfit(np.log(hs), np.log(errors), 1)[0])


def convergence(path, exact, hs, *, first=0, **kw):
    """Largest relative eigenvalue errors and mesh sizes (√(area / triangles): gmsh keeps a floor on h)."""
    errs, sizes = [], []
    for h in hs:
        shape = read_cad(path, h=h)
        lam = compute_spectrum(shape, k=len(exact), **kw).eigenvalues
        errs.append(np.max(np.abs(lam[first:] - exact[first:]) / exact[first:]))
        sizes.append(math.sqrt(shape.area / len(shape.stacked_mesh()[1])))
    return errs, sizes


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_trimmed_disk_dirichlet_converges_at_rate_2p(parts, degree):
    """A planar face trimmed by a circle: the trim is exact, so the Dirichlet eigenvalues converge like h^(2p)."""
    errs, hs = convergence(
        parts["disk"], disk_eigenvalues(6, bc="dirichlet"), [0.3, 0.15], degree=degree, bc="dirichlet"
    )
    assert rate(errs, hs) > 2 * degree - 0.5, errs


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_annulus_face_with_two_trim_circles_converges_at_rate_2p(parts, degree):
    exact = annulus_eigenvalues(4, a=0.5, b=1.0, bc="dirichlet")
    errs, hs = convergence(parts["annulus"], exact, [0.3, 0.15], degree=degree, bc="dirichlet")
    assert rate(errs, hs) > 2 * degree - 0.5, errs


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_sphere_from_step_converges_at_rate_2p(parts, degree):
    """One face with a seam and two poles (degenerate edges)."""
    errs, hs = convergence(parts["sphere"], sphere_eigenvalues(9), [0.4, 0.2], first=1, degree=degree)
    assert rate(errs, hs) > 2 * degree - 0.5, errs


@pytest.mark.parametrize("degree", [2, 3])
def test_hemispherical_cap_face_dirichlet_converges_at_rate_2p(tmp_path, degree):
    """One spherical face: a pole and the equator as its trim (a B-Rep edge, the boundary)."""

    def cap(o):
        import gmsh

        v = o.addSphere(0, 0, 0, 1, angle1=0)
        o.synchronize()
        faces = gmsh.model.getBoundary([(3, v)], oriented=False)
        o.remove([(3, v)])
        o.remove([(2, t) for _, t in faces if gmsh.model.getType(2, t) == "Plane"])

    path = write_part(tmp_path / "cap", cap)
    errs, hs = convergence(path, hemisphere_eigenvalues(6, bc="dirichlet"), [0.4, 0.2], degree=degree, bc="dirichlet")
    assert rate(errs, hs) > 2 * degree - 0.5, errs


def test_sphere_area_and_spectrum_at_high_degree(parts):
    shape = read_cad(parts["sphere"], h=0.3)
    spectrum = compute_spectrum(shape, k=16, degree=5)
    assert abs(spectrum.measure - 4 * math.pi) < 1e-8
    assert abs(shape.area - 4 * math.pi) < 1e-8
    exact = sphere_eigenvalues(16)
    assert np.max(np.abs(spectrum.eigenvalues - exact)[1:] / exact[1:]) < 1e-7
    assert spectrum.n_zero_modes == 1 and not shape.has_boundary and shape.n_components == 1


def test_torus_face_matches_the_built_in_exact_torus(parts):
    cad = compute_spectrum(parts["torus"], k=12, degree=4, h=0.5)
    builtin = compute_spectrum("torus", k=12, degree=4)
    assert abs(cad.measure - 8 * math.pi**2) < 1e-8
    np.testing.assert_allclose(cad.eigenvalues[1:], builtin.eigenvalues[1:], rtol=1e-6)


def test_area_of_a_multi_face_part_equals_the_cad_area(parts):
    shape = load_shape(parts["cylinder"], h=0.5)
    assert isinstance(shape, CadSurface) and shape.n_faces == 3
    spectrum = compute_spectrum(shape, k=4, degree=2)
    assert abs(spectrum.measure - 6 * math.pi) < 1e-8
    assert abs(shape.area - 6 * math.pi) < 1e-8


def test_invariant_under_moves_and_scaling_in_cad(tmp_path):
    """Moved, rotated and twice as large in CAD: the same normalized spectrum to 1e-8 (P5).

    gmsh meshes the moved part a little differently, so this holds at the discretization error
    of P5 (1e-12 here).  The scaled part is built scaled: OpenCASCADE's ``dilate`` turns the
    faces into approximating B-splines (a 1e-5 change of the spectrum).
    """

    def moved(o):
        t = o.addCylinder(0, 0, 0, 0, 0, 1.5, 0.6)
        o.translate([(3, t)], 1.0, -2.0, 0.5)
        o.rotate([(3, t)], 0, 0, 0, 1, 1, 0, 0.7)

    builds = {
        "plain": lambda o: o.addCylinder(0, 0, 0, 0, 0, 1.5, 0.6),
        "moved": moved,
        "scaled": lambda o: o.addCylinder(0, 0, 0, 0, 0, 3.0, 1.2),
    }
    spectra = {name: compute_spectrum(write_part(tmp_path / name, b), k=8, degree=5) for name, b in builds.items()}
    ref = spectra["plain"].eigenvalues[1:] * spectra["plain"].measure
    for name in ("moved", "scaled"):
        np.testing.assert_allclose(spectra[name].eigenvalues[1:] * spectra[name].measure, ref, rtol=1e-8)


def test_step_and_brep_give_the_same_spectrum(tmp_path):
    step, brep = write_part(tmp_path / "part", lambda o: o.addTorus(0, 0, 0, 1, 0.4), ".step", ".brep")
    a = compute_spectrum(step, k=6, degree=4)
    b = compute_spectrum(brep, k=6, degree=4)
    # the same geometry, but gmsh meshes the two imports differently (282 and 288 triangles at h = 0.4):
    # equal to the P4 discretization error
    np.testing.assert_allclose(a.eigenvalues[1:], b.eigenvalues[1:], rtol=1e-6)
    assert unit_of_notes(a.notes) == "mm" and unit_of_notes(b.notes) is None


def test_box_solid_dirichlet_and_neumann(parts):
    """Straight faces: the quadratic cells are exact, P3 on 400 tetrahedra gives 3 digits."""
    shape = load_shape(parts["box"], h=0.2).own_solid()
    assert isinstance(shape, CadSolid)
    for bc in ("dirichlet", "neumann"):
        spectrum = compute_spectrum(shape, k=5, degree=3, bc=bc)
        exact = box_eigenvalues(1, 0.8, 0.6, 5, bc=bc)
        off = 1 if bc == "neumann" else 0
        assert abs(spectrum.measure - 0.48) < 1e-12
        np.testing.assert_allclose(spectrum.eigenvalues[off:], exact[off:], rtol=5e-3)


def test_capped_cylinder_solid_from_step_with_curved_boundary(parts):
    spectrum = compute_spectrum(parts["cylinder"], k=4, degree=3, bc="dirichlet", solid=True, h=0.4)
    exact = solid_cylinder_eigenvalues(4, radius=1.0, height=2.0)
    assert spectrum.dim == 3 and abs(spectrum.measure - 2 * math.pi) < 2e-4 * 2 * math.pi
    np.testing.assert_allclose(spectrum.eigenvalues, exact, rtol=5e-3)


def test_ball_from_step_converges_faster_than_straight_cells(parts):
    from shapedna.geometry.known_spectra import ball_eigenvalues

    exact = ball_eigenvalues(1, bc="dirichlet")
    errs, sizes = [], []
    for h in (0.5, 0.25):
        shape = read_cad(parts["sphere"], h=h).own_solid()
        errs.append(abs(compute_spectrum(shape, k=1, degree=2, bc="dirichlet").eigenvalues[0] - exact[0]))
        sizes.append((shape.volume / len(shape.cells)) ** (1 / 3))
    assert rate(errs, sizes) > 3.5, (errs, sizes)


def test_units_recorded_converted_and_stated(parts):
    mm = load_shape(parts["box"])
    assert unit_of_notes(mm.notes) == "mm"
    m = load_shape(parts["box"], unit="m")
    assert unit_of_notes(m.notes) == "m" and "converted from mm" in " ".join(m.notes)
    np.testing.assert_allclose(np.ptp(m.stacked_mesh()[0], axis=0), [1e-3, 0.8e-3, 0.6e-3], rtol=1e-6)


def test_verify_refuses_different_units_unless_told(parts):
    a = compute_spectrum(parts["box"], k=4, degree=2, estimate_errors=True)
    b = compute_spectrum(parts["box"], k=4, degree=2, estimate_errors=True, unit="cm")
    with pytest.raises(ValueError, match="different length units"):
        verify(a, b)
    assert not verify(a, b, ignore_units=True).preserved  # 10× smaller: a change


def test_verify_remeshed_part_preserved_and_fillet_change_detected(tmp_path):
    """The part meshed again is "preserved", its fillet radius +5 % "changed" (STL tessellations: test_examples)."""

    def filleted(radius):
        def build(o):
            box = o.addBox(0, 0, 0, 1, 1, 1)
            o.synchronize()
            o.fillet([box], [1], [radius])

        return build

    part = write_part(tmp_path / "part", filleted(0.2))
    other = write_part(tmp_path / "other", filleted(0.21))
    orig = compute_spectrum(part, k=11, degree=2, estimate_errors=True, h=0.5)
    same = compute_spectrum(part, k=11, degree=2, estimate_errors=True, h=0.4)
    changed = compute_spectrum(other, k=5, degree=2, estimate_errors=True, h=0.5)
    assert verify(orig, same).preserved
    assert not verify(orig, changed).preserved


def test_faces_meeting_without_shared_edges_are_sewn_or_with_no_heal_an_error(tmp_path):
    path = write_part(tmp_path / "loose", lambda o: (o.addRectangle(0, 0, 0, 1, 1), o.addRectangle(1, 0, 0, 1, 1)))
    with pytest.raises(CadTopologyError, match="without sharing"):
        load_shape(path, heal=False)
    sewn = load_shape(path)  # one 2 × 1 rectangle: its Neumann λ1 = (π/2)² (P2 on exact faces, h = 0.2)
    assert sewn.n_components == 1 and abs(sewn.area - 2.0) < 1e-12
    lam = compute_spectrum(sewn, k=2, degree=2).eigenvalues[1]
    assert lam == pytest.approx((np.pi / 2) ** 2, rel=1e-4)


def test_touching_bodies_stay_separate(tmp_path):
    path = write_part(tmp_path / "two", lambda o: (o.addBox(0, 0, 0, 1, 1, 1), o.addBox(1, 0, 0, 1, 1, 1)))
    shape = load_shape(path)
    assert shape.n_components == 2 and not shape.has_boundary


def test_open_face_has_a_boundary(parts):
    shape = load_shape(parts["disk"])
    assert shape.has_boundary and shape.n_components == 1


@pytest.mark.parametrize("content", ["", "ISO-10303-21;\nnot a model\n"])
def test_empty_or_unreadable_file_is_a_one_line_error(tmp_path, content):
    path = tmp_path / "bad.step"
    path.write_text(content)
    with pytest.raises(CadFileError) as info:
        load_shape(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_gmsh_and_missing_system_libraries(monkeypatch):
    import importlib

    from shapedna.geometry.cad import session

    real = importlib.import_module

    def fail(exc):
        def imp(name, *a, **kw):
            if name == "gmsh":
                raise exc
            return real(name, *a, **kw)

        return imp

    monkeypatch.setattr(session.importlib, "import_module", fail(ImportError("no gmsh")))
    with pytest.raises(MissingDependencyError, match=r"shapedna\[cad\]"):
        session.gmsh_module()
    monkeypatch.setattr(session.importlib, "import_module", fail(OSError("libGLU.so.1: cannot open")))
    with pytest.raises(CadLibraryError, match="libglu1-mesa"):
        session.gmsh_module()


def test_gmsh_is_never_left_initialized(parts):
    import gmsh

    compute_spectrum(parts["disk"], k=2)
    assert not gmsh.isInitialized()


def test_step_sphere_equals_the_built_in_exact_sphere(parts):
    """Both at P8, where each is within 1e-9 of the exact spectrum: equal to 1e-8."""
    cad = compute_spectrum(parts["sphere"], k=9, degree=8, h=0.5)
    builtin = compute_spectrum("sphere", k=9, degree=8)
    np.testing.assert_allclose(cad.eigenvalues[1:], builtin.eigenvalues[1:], rtol=1e-8)


def test_cli_spectrum_with_unit_verify_and_db_add(parts, tmp_path, capsys):
    from shapedna.cli.main import main

    assert main(["spectrum", str(parts["box"]), "-k", "3", "--unit", "m"]) == 0
    out = capsys.readouterr().out
    assert "length unit: m (converted from mm" in out and "6 B-Rep faces" in out
    assert main(["verify", str(parts["disk"]), str(parts["disk"]), "-k", "11", "-p", "3"]) == 0
    assert "verdict: preserved" in capsys.readouterr().out
    folder = tmp_path / "parts"
    folder.mkdir()
    (folder / "disk.step").write_bytes(parts["disk"].read_bytes())
    assert main(["db", "add", str(folder), "--db", str(tmp_path / "s.sqlite"), "-k", "3"]) == 0
    bad = tmp_path / "bad.step"
    bad.write_text("ISO-10303-21;\n")
    assert main(["spectrum", str(bad), "-k", "3"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("shapedna: error:") and "bad.step" in err[0]


def test_heal_is_only_on_request_and_reported(parts):
    plain = load_shape(parts["box"])
    healed = load_shape(parts["box"], heal=1e-6)
    assert not any("healing" in n for n in plain.notes)
    assert any("tolerance 1e-06" in n for n in healed.notes)
    assert abs(healed.area - plain.area) < 1e-12


def test_iges_faces_are_sewn_by_default_and_refused_with_no_heal(tmp_path):
    """IGES carries faces without shared edges: sewn at the file's tolerance; --no-heal refuses, naming --heal."""
    path = write_part(tmp_path / "box", lambda o: o.addBox(0, 0, 0, 1, 2, 3), ".iges")
    with pytest.raises(CadTopologyError, match="--heal"):
        load_shape(path, heal=False)
    sewn = load_shape(path)
    assert any("were not sewn: sewn with tolerance 1e-07 (the tolerance the file states" in n for n in sewn.notes)
    assert not sewn.has_boundary and abs(sewn.area - 22.0) < 1e-9
    healed = load_shape(path, heal=1e-6)
    assert unit_of_notes(healed.notes) == "mm" and any("sewing with tolerance 1e-06" in n for n in healed.notes)
    assert not healed.has_boundary and healed.n_components == 1 and abs(healed.area - 22.0) < 1e-9
    assert abs(compute_spectrum(healed.own_solid(), k=2, degree=1).measure - 6.0) < 1e-9


def test_volume_with_free_edges_is_an_error_and_heals_on_request(tmp_path):
    """A solid built from six separate faces (no shared edges): free edges, until sewn."""

    def loose(o):
        box = o.addBox(0, 0, 0, 1, 1, 1)
        o.synchronize()
        import gmsh

        faces = [t for _, t in gmsh.model.getBoundary([(3, box)], oriented=False)]
        copies = [c for f in faces for c in o.copy([(2, f)])]  # each face alone: its own edges
        o.remove([(3, box)], recursive=True)
        o.addVolume([o.addSurfaceLoop([t for _, t in copies], sewing=False)])

    path = write_part(tmp_path / "loose", loose, ".brep")
    with pytest.raises(CadTopologyError, match="24 free B-Rep edges") as info:
        load_shape(path, heal=False)
    assert "--heal" in str(info.value) and "\n" not in str(info.value)
    sewn = load_shape(path)  # a BREP states no tolerance: 1e-6 of the diagonal, said so
    assert any("10⁻⁶ of the bounding-box diagonal" in n for n in sewn.notes) and not sewn.has_boundary
    healed = load_shape(path, heal=1e-7)
    assert not healed.has_boundary and abs(healed.area - 6.0) < 1e-12


def test_refinements_mesh_the_part_again_finer(parts):
    shape = read_cad(parts["disk"], h=0.4)
    finer, how = next(shape.refinements(0.5))
    assert isinstance(finer, CadSurface) and how == "h = 0.2"
    assert len(finer.stacked_mesh()[1]) > 3 * len(shape.stacked_mesh()[1])


def test_threads_take_turns_with_gmsh(parts):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        spectra = list(pool.map(lambda _: compute_spectrum(parts["disk"], k=3, degree=2).eigenvalues, range(2)))
    np.testing.assert_array_equal(spectra[0], spectra[1])


def test_db_add_query_and_identify_take_cad_files(parts, tmp_path, capsys):
    # a small parts library; the box moved and rotated in CAD is identified as the stored box
    from shapedna.cli.main import main

    db = str(tmp_path / "parts.sqlite")
    library = [str(parts[name]) for name in ("box", "cylinder", "sphere", "torus")]
    assert main(["db", "add", *library, "--db", db, "-k", "12", "-p", "2", "--estimate-errors"]) == 0
    moved = write_part(
        tmp_path / "moved_box",
        lambda o: (
            o.addBox(0, 0, 0, 1, 0.8, 0.6),
            o.rotate([(3, 1)], 0, 0, 0, 1, 1, 0, 0.7),
            o.translate([(3, 1)], 3, -1, 2),
        ),
    )
    capsys.readouterr()
    assert main(["db", "query", str(moved), "--db", db, "-k", "12", "-p", "2", "--top", "2"]) == 0
    first = capsys.readouterr().out.strip().splitlines()
    assert any("box" in line for line in first[:3]), first
    assert main(["identify", str(moved), "--db", db, "-k", "12", "-p", "2", "--json"]) == 0
    verdict = json.loads(capsys.readouterr().out)
    assert verdict["verdict"] == "copy" and verdict["match"]["source"].endswith("box.step"), verdict
    # moved in CAD and meshed again: the distance is discretization noise, far inside the threshold
    assert verdict["match"]["distance"] < 0.1 * verdict["match"]["threshold"]


def test_a_file_reads_the_same_whatever_was_read_before(tmp_path):
    """OpenCASCADE keeps the last target unit for the whole process: every STEP/IGES read sets its own,
    so a part reads, and evaluates, the same after reads in other units (it once came out 1000× smaller)."""
    box = write_part(tmp_path / "box", lambda o: o.addBox(0, 0, 0, 1, 2, 3), ".iges", ".step")
    ball = write_part(tmp_path / "ball", lambda o: o.addSphere(0, 0, 0, 1), ".step")
    ball.write_text(ball.read_text().replace(".MILLI.", ".DECI."))  # a unit prefix shapedna does not know
    first = load_shape(box[0], heal=1e-6)
    sphere = load_shape(ball)
    assert unit_of_notes(sphere.notes) is None  # "unknown": OpenCASCADE reads it, as millimetres
    area = compute_spectrum(sphere, k=2, degree=1).measure
    load_shape(box[1], unit="m")  # converts mm → m: sets OpenCASCADE's unit to metres
    assert compute_spectrum(sphere, k=2, degree=1).measure == pytest.approx(area, rel=1e-12)  # re-imported alike
    assert compute_spectrum(load_shape(ball), k=2, degree=1).measure == pytest.approx(area, rel=1e-9)
    again = load_shape(box[0], heal=1e-6)
    assert again.content_hash() == first.content_hash() and np.ptp(again.points, axis=0) == pytest.approx([1, 2, 3])


def test_a_free_face_beside_a_solid_is_kept(tmp_path):
    """Every face of the file is read, not only the highest-dimensional shapes (a free face was dropped)."""

    def parts(o):
        o.addBox(0, 0, 0, 1, 1, 1)
        o.addRectangle(3, 0, 0, 1, 1)

    s = load_shape(write_part(tmp_path / "mix", parts))
    assert abs(s.area - 7.0) < 1e-12 and s.n_components == 2


def test_healing_that_breaks_a_curved_part_is_one_typed_line(tmp_path):
    """Sewing the sphere's single face leaves gmsh unable to mesh it: a CadTopologyError naming the file,
    not gmsh's bare Exception."""
    path = write_part(tmp_path / "ball", lambda o: o.addSphere(0, 0, 0, 1))
    with pytest.raises(CadTopologyError, match=r"ball\.step"):
        load_shape(path, heal=1e-6)


def test_a_truncated_step_file_is_an_error_not_a_crash(tmp_path):
    """screw.step with 9 lines cut from its middle segfaults inside OpenCASCADE's reader (plain gmsh too)."""
    from tests.conftest import SHARED_DATA

    source = SHARED_DATA / "cad" / "screw.step"
    if not source.is_file():
        pytest.skip(f"shared CAD data not found at {source}")
    lines = source.read_text().splitlines(keepends=True)
    half = len(lines) // 2
    path = tmp_path / "cut.step"
    path.write_text("".join(lines[:half] + lines[half + 9 :]))
    with pytest.raises(CadFileError) as info:
        load_shape(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    assert "crashed" in message or "cannot read" in message  # a later OpenCASCADE may refuse it instead


@pytest.mark.parametrize(
    ("sig", "words"), [("SIGSEGV", "the file is damaged or truncated"), ("SIGKILL", "possibly out of memory")]
)
def test_a_reader_killed_by_a_signal_is_reported(tmp_path, monkeypatch, sig, words):
    from shapedna.geometry.cad import session

    monkeypatch.setattr(session, "_PROBE", f"import os, signal\nos.kill(os.getpid(), signal.{sig})\n")
    with pytest.raises(CadFileError, match=f"crashed reading it \\({sig}; {words}\\)"):
        session.probe_readable(tmp_path / "any.step")
    monkeypatch.setattr(session, "_PROBE", "raise SystemExit(3)\n")  # an error exit is left to the real import
    session.probe_readable(tmp_path / "any.step")
    # a crash after the import, where OpenCASCADE builds the model or gmsh meshes it, is named as such
    crash = "import os, signal, sys\nprint('reading'); print('{}', flush=True)\nos.kill(os.getpid(), signal.SIGSEGV)\n"
    for phase in ("synchronizing", "meshing"):
        monkeypatch.setattr(session, "_PROBE", crash.format(phase))
        with pytest.raises(CadFileError, match=f"crashed {phase} it"):
            session.probe_readable(tmp_path / "any.step")


def test_a_probe_that_never_ends_is_stopped_with_one_line(tmp_path, monkeypatch):
    from shapedna.geometry.cad import session

    monkeypatch.setattr(session, "_PROBE", "import sys, time\nprint('meshing', flush=True)\ntime.sleep(60)\n")
    monkeypatch.setattr(session, "PROBE_TIME_LIMIT", 1.0)
    with pytest.raises(CadFileError, match="took longer than 1 s meshing it"):
        session.probe_readable(tmp_path / "any.step")


def test_the_time_limit_of_a_read_reaches_the_probe_and_ends_with_it(tmp_path, monkeypatch):
    from shapedna.geometry import load_shape
    from shapedna.geometry.cad import session
    from shapedna.geometry.read_options import ReadOptions

    monkeypatch.setattr(session, "_PROBE", "import sys, time\nprint('reading', flush=True)\ntime.sleep(60)\n")
    part = tmp_path / "part.step"
    part.write_text("ISO-10303-21;\n")
    with pytest.raises(CadFileError, match=r"took longer than 1\.5 s reading it"):
        load_shape(part, ReadOptions(cad_time_limit=1.5))
    assert session._time_limit() == session.PROBE_TIME_LIMIT == 300.0


def test_a_file_that_passed_the_probe_is_not_probed_again_until_it_changes(parts, monkeypatch):
    import os

    from shapedna.geometry.cad import session

    calls = []
    real = session._run_probe
    monkeypatch.setattr(session, "_run_probe", lambda *a, **kw: calls.append(a) or real(*a, **kw))
    monkeypatch.setattr(session, "_PROBED", set())
    path = parts["disk"]
    session.probe_readable(path)
    session.probe_readable(path)
    assert len(calls) == 1
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))  # the file changed: probed again
    session.probe_readable(path)
    assert len(calls) == 2
    session.probe_readable(path, heal=1e-6)  # healing is part of the probe: another key
    assert len(calls) == 3


def test_an_unsewn_iges_box_is_sewn_at_the_files_tolerance_and_equals_the_step_box(tmp_path):
    """IGES carries no topology: the box's six faces come back unsewn; they are sewn at the file's 1e-7 mm."""
    from shapedna.geometry.cad.units import file_tolerance

    step, iges = write_part(tmp_path / "box", lambda o: o.addBox(0, 0, 0, 1, 0.8, 0.6), ".step", ".iges")
    assert file_tolerance(iges) == pytest.approx(1e-7)
    with pytest.raises(CadTopologyError, match="faces meet without sharing"):
        load_shape(iges, heal=False)
    sewn = compute_spectrum(iges, k=12, degree=2, estimate_errors=True, h=0.1)
    assert any("were not sewn: sewn with tolerance 1e-07" in n for n in sewn.notes)
    native = compute_spectrum(step, k=12, degree=2, estimate_errors=True, h=0.1)
    assert verify(native, sewn).preserved  # the same box to 0.1 %, within the error bounds of both
    assert compute_spectrum(step, k=3, heal=False).recipe.endswith(";no-heal")


def test_a_solid_that_gmsh_cannot_mesh_at_the_default_size_is_meshed_at_another(tmp_path):
    """Ball.brep (../shared/data): "a segment and a facet intersect" at the default h; h/2 meshes it."""
    from tests.conftest import SHARED_DATA

    path = SHARED_DATA / "cad" / "Ball.brep"
    if not path.is_file():
        pytest.skip(f"shared CAD data not found at {path}")
    solid = load_shape(path).own_solid()
    note = next(n for n in solid.notes if "could not mesh the volumes at the default size" in n)
    default = float(note.split("default size h = ")[1].split()[0])
    assert "meshed at h = " in note and solid.volume > 0
    with pytest.raises(CadTopologyError, match="try another mesh size"):  # the user's own size is kept
        read_cad_solid(path, h=default)


def test_a_bare_gmsh_exception_anywhere_in_a_read_is_one_typed_line(parts, monkeypatch):
    """A damaged IGES made gmsh raise "Could not fix wire in surface 9" out of a mesh call (a bare Exception)."""
    from shapedna.geometry.cad import reader

    def broken(gmsh, dim, path):
        raise Exception("Could not fix wire in surface 9")  # gmsh's own type and words

    monkeypatch.setattr(reader, "_generate", broken)
    with pytest.raises(CadFileError, match=r"gmsh failed on this model \(Could not fix wire in surface 9\)") as info:
        read_cad(parts["disk"])
    assert str(parts["disk"]) in str(info.value) and "\n" not in str(info.value)


def test_the_probe_reports_its_steps_and_a_long_one(tmp_path, monkeypatch, caplog):
    """Healing bottle.brep with 0.001 ran past 600 s silently: each step is logged, a long one again."""
    import logging

    from shapedna.geometry.cad import session

    script = "import sys, time\nfor s in ('reading', 'healing'):\n    print(s, flush=True)\ntime.sleep(1.5)\n"
    monkeypatch.setattr(session, "_PROBE", script)
    monkeypatch.setattr(session, "PROBE_PROGRESS_AFTER", 0.5)
    with caplog.at_level(logging.INFO, logger="shapedna.geometry.cad.session"):
        session.probe_readable(tmp_path / "slow.brep", heal=1e-3)
    said = caplog.text
    assert "reading (OpenCASCADE" in said and "healing (OpenCASCADE" in said and "still healing after" in said


def _shared_cad(name: str):
    from tests.conftest import SHARED_DATA

    path = SHARED_DATA / "cad" / name
    if not path.is_file():
        pytest.skip(f"shared CAD data not found at {path}")
    return path


def test_bottle_as_a_solid_at_the_default_size_and_the_coarse_screw_says_so():
    bottle = load_shape(_shared_cad("bottle.brep")).own_solid()
    assert any("could not mesh the volumes at the default size" in n for n in bottle.notes) and bottle.volume > 0
    screw = compute_spectrum(_shared_cad("screw.step"), k=50)  # P1 on the default mesh: too few DOFs for 50
    assert any("degrees of freedom for k = 50 (fewer than 10 per eigenvalue)" in n for n in screw.notes)


def test_a_brep_with_garbled_digits_is_one_line_not_a_crash(tmp_path):
    """Ball.brep with the digits of every other line scrambled crashes OpenCASCADE (SIGSEGV) when read."""
    rng = np.random.default_rng(0)
    lines = _shared_cad("Ball.brep").read_bytes().split(b"\n")
    for j in range(1, len(lines), 2):
        line = bytearray(lines[j])
        for i in range(len(line)):
            if rng.random() < 0.5 and chr(line[i]).isdigit():
                line[i] = ord(str(rng.integers(10)))
        lines[j] = bytes(line)
    path = tmp_path / "garbled.brep"
    path.write_bytes(b"\n".join(lines))
    with pytest.raises((CadFileError, CadTopologyError)) as info:
        compute_spectrum(path, k=3)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
