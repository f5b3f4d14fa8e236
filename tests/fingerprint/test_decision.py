"""The same-shape rule on constructed cases of known error: exact spectra plus perturbations of known size.

Every case is built from the exact sphere spectrum ``l(l+1)`` so that the true
distance of the two exact spectra, the error estimates and the true errors are
all known; the rule must say "same" inside its bound, "different" beyond it and
"undetermined" when the bounds straddle it — at 0.99 and 1.01 of each edge.
"""

import dataclasses
import json
import math

import numpy as np
import pytest

from shapedna.fingerprint import SAME_SHAPE_TOLERANCE, compare_spectra, decide, verify
from shapedna.fingerprint.decision import SAFETY, log_bounds
from shapedna.geometry.known_spectra import sphere_eigenvalues
from shapedna.solve import Spectrum
from shapedna.store import Store, identify

TAU = SAME_SHAPE_TOLERANCE
K = 21  # 0, then 20 non-zero eigenvalues of the unit sphere
EXACT = sphere_eigenvalues(K)
# a fixed pattern of signs for the perturbations (its RMS over the 19 free values of "first" is 1)
SIGNS = np.r_[0.0, 0.0, np.where(np.arange(K - 2) % 3 == 0, 1.0, -1.0)]


def _spectrum(lam, errors=None, *, degree=1, source="s", source_hash="", exact=False):
    return Spectrum(
        eigenvalues=np.asarray(lam, float),
        degree=degree,
        n_dofs=1000,
        boundary="neumann",
        measure=4 * np.pi,
        errors=None if errors is None else np.asarray(errors, float),
        source=source,
        source_hash=source_hash or source,
        exact=exact,
    )


def _moved(distance: float) -> np.ndarray:
    """The exact spectrum with its "first"-normalized log-values moved to log-RMS distance ``distance``."""
    shift = SIGNS * distance / np.sqrt(np.mean(SIGNS[1:] ** 2))  # RMS over the 20 values (the first is 0)
    return EXACT * np.exp(shift)


def _exact(lam):
    return _spectrum(lam, degree=None, exact=True)


@pytest.mark.parametrize(("factor", "verdict"), [(0.99, "same"), (1.01, "different"), (1.99, "different")])
def test_exact_spectra_decide_at_the_tolerance_itself(factor, verdict):
    d = decide(_exact(EXACT), _exact(_moved(factor * TAU)))
    assert d.distance == pytest.approx(factor * TAU, rel=1e-9)
    assert d.low == pytest.approx(d.high, rel=1e-6) and d.verdict == verdict


def _with_errors(exact: np.ndarray, estimate: np.ndarray, true_factor: float) -> Spectrum:
    """A computed spectrum above ``exact`` by ``true_factor`` × its estimates (conforming FEM: λ_h ≥ Λ)."""
    return _spectrum(exact + true_factor * estimate, estimate)


@pytest.mark.parametrize("true_factor", [1.0, 1.5, 0.995 * SAFETY])
def test_the_verdicts_hold_whenever_the_true_error_is_within_the_safety_factor(true_factor):
    """Estimates of relative size w; the claim: E ≤ κe ⇒ the exact eigenvalue is in [λ − κe, λ − e]."""
    w = 1e-3  # relative size of every estimate: bounds of width (κ − 1)w on each eigenvalue
    estimate = w * EXACT
    bounds = log_bounds(_with_errors(EXACT, estimate, true_factor), K - 1)
    truth = np.log(EXACT[1:] / EXACT[1])
    assert np.all(bounds.lo <= truth + 1e-15) and np.all(truth <= bounds.hi + 1e-15)
    stored = _with_errors(EXACT, estimate, 1.0)
    # a copy: the same exact spectrum, whatever its true error within the factor
    assert decide(_with_errors(EXACT, estimate, true_factor), stored).verdict == "same"
    # another shape at twice the tolerance: different, whatever its true error within the factor
    other = _moved(2 * TAU)
    assert decide(_with_errors(other, w * other, true_factor), stored).verdict == "different"


def test_a_budget_wider_than_the_tolerance_is_undetermined_and_says_what_would_decide():
    wide = 0.02  # relative estimates of 2 %: bounds far wider than τ
    suspect = _with_errors(EXACT, wide * EXACT, 1.0)
    d = decide(suspect, _exact(EXACT))
    assert d.verdict == "undetermined" and d.low < TAU < d.high
    factor = d.resolution["budget_factor"]
    assert 0 < factor < 1 and d.resolution["toward"] == "same"
    # with the estimates shrunk by that factor the same pair is decided (the prediction holds the centres fixed)
    assert decide(_with_errors(EXACT, 0.99 * factor * wide * EXACT, 1.0), _exact(EXACT)).verdict == "same"
    assert decide(_with_errors(EXACT, 3 * factor * wide * EXACT, 1.0), _exact(EXACT)).verdict == "undetermined"
    assert d.resolution["degree"] == 2  # P1 at 2 %: P2 predicted at 0.04 %
    assert d.resolution["mesh_size_factor"] == pytest.approx(factor**0.5)


def test_a_large_error_never_makes_a_copy():
    """The false-copy mode of the old threshold: a coarse suspect near, but not at, a stored shape."""
    near = _moved(3 * TAU)
    for wide in (0.05, 0.2, 0.9):
        d = decide(_with_errors(near, wide * near, 1.0), _exact(EXACT))
        assert d.verdict != "same" and d.high > TAU


def test_a_row_without_estimates_is_neither_the_same_nor_different():
    stored = _spectrum(EXACT)  # a FEM spectrum (degree 1) without estimates
    suspect = _with_errors(EXACT, 1e-6 * EXACT, 1.0)
    same = decide(suspect, stored)
    assert same.verdict == "undetermined" and same.high == np.inf and "no error estimates" in same.reason
    far = decide(_with_errors(_moved(5 * TAU), 1e-6 * EXACT, 1.0), stored)
    assert far.verdict == "undetermined" and far.low == 0 and "neither 'same' nor 'different'" in far.reason


def test_the_same_mesh_stored_coarse_without_estimates_is_not_proven_different():
    """One polyhedral sphere at P1 (no estimates) and at P3 (with): 6 % apart as computed, the same surface.

    A rule that gave the P1 row the P3 spectrum's narrow widths called it "different" — a false "no copy";
    with its own estimates the P1 row's bounds reach the P3 ones.
    """
    from shapedna import compute_spectrum

    shape = "icosphere:resolution=2"
    suspect = compute_spectrum(shape, k=20, degree=3, estimate_errors=True)
    bare = decide(suspect, compute_spectrum(shape, k=20, degree=1))
    assert bare.distance > 5 * TAU and bare.verdict == "undetermined"
    estimated = decide(suspect, compute_spectrum(shape, k=20, degree=1, estimate_errors=True))
    assert estimated.low <= TAU and estimated.verdict != "different"


def test_store_identification_one_shape_one_vote_and_its_exit_codes(tmp_path, capsys):
    from shapedna.cli.main import main

    others = [_moved(f * TAU) for f in (4, 9, 15)]
    path = tmp_path / "s.sqlite"
    with Store(path) as db:
        db.add(_spectrum(EXACT, 1e-5 * EXACT, source="x"), name="x")
        # the same shape again at fewer eigenvalues: one shape, one vote (not "ambiguous" between its rows)
        db.add(_spectrum(EXACT[:12], 1e-5 * EXACT[:12], source="x"), name="x-short")
        for i, lam in enumerate(others):
            db.add(_spectrum(lam, 1e-5 * lam, source=f"o{i}"), name=f"o{i}")
        copy = identify(_spectrum(EXACT * 2.5, 1e-5 * EXACT * 2.5, source="suspect"), db)
        assert copy.verdict == "copy" and copy.match.name in ("x", "x-short")
        assert set(copy.match.same_shape_rows) == {1, 2} and copy.runner_up.name == "o0"
        assert copy.runner_up.decision == "different"
        far = identify(_spectrum(_moved(30 * TAU), 1e-5 * EXACT, source="far"), db)
        assert far.verdict == "no copy" and all(c.decision == "different" for c in far.candidates)
        unsure = identify(_spectrum(EXACT, 0.03 * EXACT, source="coarse"), db)
        assert unsure.verdict == "undetermined" and unsure.match is None and unsure.resolution["degree"] >= 2
    for lam, errors, status, word in (
        (EXACT * 2.5, 1e-5, 0, "verdict: copy of #"),
        (_moved(30 * TAU), 1e-5, 3, "verdict: no copy"),
        (EXACT, 0.03, 4, "verdict: undetermined"),
    ):
        spec, lam = tmp_path / "q.json", np.sort(lam)  # a spectrum file lists its eigenvalues ascending
        spec.write_text(json.dumps(_spectrum(lam, errors * lam, source="q").to_dict()))
        assert main(["identify", str(spec), "--db", str(path)]) == status
        out = capsys.readouterr().out
        assert word in out and "worst λ" in out
        assert main(["identify", str(spec), "--db", str(path), "--json"]) == status
        data = json.loads(capsys.readouterr().out)
        assert {"verdict", "match", "runner_up", "candidates", "n", "notes", "decision", "tolerance"} <= set(data)
        worst = data["decision"]["worst"]
        assert len(worst["eigenvalues"]) == 2 and len(worst["errors"]) == 2 and worst["index"] >= 1


def test_a_row_that_cannot_be_compared_is_skipped_with_a_warning_and_the_rest_answer(tmp_path, caplog):
    with Store(tmp_path / "s.sqlite") as db:
        db.add(_spectrum(EXACT, 1e-5 * EXACT, source="x"), name="x")
        db.add(_spectrum(_moved(9 * TAU), 1e-5 * EXACT, source="o"), name="o")
        # two components, but only one zero computed: its "zero modes" are 0 and 2
        bad = _spectrum(EXACT, 1e-5 * EXACT, source="bones")
        db.add(Spectrum(**{**bad.__dict__, "n_components": 2}), name="bones")
        with caplog.at_level("WARNING"):
            result = identify(_spectrum(EXACT, 1e-5 * EXACT, source="q"), db)
        assert result.verdict == "copy" and result.match.name == "x"
        assert "#3" in caplog.text and "cannot be compared" in caplog.text
        assert [row.name for _, row in db.query(_spectrum(EXACT, source="q"))] == ["x", "o"]


def test_verify_says_when_the_difference_is_one_uniform_scale():
    a = _spectrum(EXACT, 1e-6 * EXACT)
    bigger = _spectrum(EXACT / 2.5**2, 1e-6 * EXACT / 2.5**2)  # ×2.5 in length
    result = verify(a, bigger)
    assert result.verdict == "changed" and result.uniform_scale == pytest.approx(2.5, rel=1e-9)
    assert "uniform scale ×2.5" in " ".join(result.notes)
    assert verify(a, bigger, normalization="first").verdict == "preserved"


def test_compare_gives_the_rules_verdict_and_no_verdict_without_bounds():
    a = _spectrum(EXACT, 1e-6 * EXACT)
    b = _spectrum(_moved(0.5 * TAU), 1e-6 * EXACT)
    c = compare_spectra(a, b)
    assert c.rule is not None and c.rule.verdict == "same" and c.verdict == "same shape" and c.same
    assert c.to_dict()["rule"]["verdict"] == "same" and c.reason == c.rule.reason
    far = compare_spectra(a, _spectrum(_moved(3 * TAU), 1e-6 * EXACT))
    assert far.verdict == "different shapes" and not far.same
    bare = compare_spectra(_spectrum(EXACT), b)  # a computed spectrum (P1) without estimates
    assert bare.rule is None and bare.verdict == "undetermined" and bare.mean_relative_difference < 0.01
    assert "A has no error estimates" in bare.reason
    with pytest.raises(ValueError, match="tolerance"):
        compare_spectra(a, b, tolerance=-1)


def test_a_mesh_map_decides_what_the_spectral_bounds_leave_open():
    """A RatioBound is a proof on the exact eigenvalues: intersected with the spectral interval."""
    from shapedna.fingerprint import RatioBound

    wide = 0.05  # coarse meshes: undetermined by their spectra alone
    suspect = _with_errors(EXACT * 4.0, wide * EXACT * 4.0, 1.0)  # the stored shape at half the size
    stored = _with_errors(EXACT, wide * EXACT, 1.0)
    assert decide(suspect, stored).verdict == "undetermined"
    exact_copy = RatioBound(4.0 * (1 - 1e-9), 4.0 * (1 + 1e-9), "a map")
    d = decide(suspect, stored, ratio=exact_copy)
    assert d.verdict == "same" and d.high < 1e-8 and d.mesh_map == "a map" and "a map" in d.reason
    # a stored row without estimates: same by the proof, which does not rest on its spectrum
    assert decide(suspect, _spectrum(EXACT), ratio=exact_copy).verdict == "same"
    # under "none" the size counts: the same proof says different
    assert decide(suspect, stored, ratio=exact_copy, normalization="none").verdict == "different"
    # a map of a distorted copy allows |δ_i| ≤ log(c_hi/c_lo): at 2τ it leaves the pair open, never "same"
    loose = RatioBound(4.0, 4.0 * np.exp(2 * TAU))
    assert decide(suspect, stored, ratio=loose).verdict == "undetermined"
    # at 0.5τ every δ_i is within τ/2 for "first": same
    assert decide(suspect, stored, ratio=RatioBound(4.0, 4.0 * np.exp(0.5 * TAU))).verdict == "same"


def test_spectral_bounds_that_contradict_a_mesh_map_leave_the_pair_undetermined_with_a_note(caplog):
    """A map and estimates that do not meet are not about the same spectra: nothing is proven, either way."""
    from shapedna.fingerprint import RatioBound

    far = _with_errors(_moved(5 * TAU), 1e-6 * EXACT, 1.0)  # tight estimates, 5τ away
    stored = _with_errors(EXACT, 1e-6 * EXACT, 1.0)
    assert decide(far, stored).verdict == "different"
    with caplog.at_level("WARNING"):
        d = decide(far, stored, ratio=RatioBound(1 - 1e-9, 1 + 1e-9, "the map"))
    assert d.verdict == "undetermined" and d.high == np.inf and "contradict the map" in d.reason
    assert d.to_dict()["notes"] and "contradict" in caplog.text


def test_db_query_ranks_a_finer_copy_s_original_first_by_the_corrected_values():
    """Errors that grow with the index bend the computed fingerprint: a coarse original looks farther from its
    fine copy than an exact decoy at 0.01; on λ − e (both with estimates) the original is at 0 and first."""
    w = np.r_[0.0, np.arange(1, K) / (K - 1)]
    original = _spectrum(EXACT * (1 + 0.03 * w), 0.03 * w * EXACT, source="original")
    suspect = _spectrum(EXACT * (1 + 0.003 * w), 0.003 * w * EXACT, source="suspect")
    decoy = _exact(EXACT * (1 + 0.003 * w) * np.exp(SIGNS * 0.01))
    with Store(":memory:") as db:
        db.add(original, name="original")
        db.add(dataclasses.replace(decoy, source="decoy", source_hash="decoy"), name="decoy")
        plain = dataclasses.replace(suspect, errors=None)
        assert [r.name for _, r in db.query(plain, top=2)] == ["decoy", "original"]  # by the computed values
        (d, first), *_ = db.query(suspect, top=1)
        assert first.name == "original" and d < 1e-12


def test_no_copy_covers_the_stored_shapes_beyond_the_nearest(tmp_path):
    """Twelve narrow-bounded shapes 1.2–1.75 τ away are nearer than the original, stored coarse (errors of 4 %).

    Examining the nearest until one is proven different stopped before the original: "no copy" of a
    copy.  Every row not examined must now be excluded by ``T − ρ_a − ρ_b > τ`` or be decided.
    """
    suspect = _with_errors(EXACT, 1e-6 * EXACT, 1.0)
    coarse = 0.04 * EXACT  # the original's P1 error: its computed values 4 % high (spread unevenly)
    original = _spectrum(EXACT + coarse * (1 + 0.5 * SIGNS), coarse, source="original")
    with Store(tmp_path / "s.sqlite") as db:
        for j in range(12):
            db.add(_spectrum(_moved((1.2 + 0.05 * j) * TAU), 1e-6 * EXACT, source=f"decoy{j}"), name=f"decoy{j}")
        far_id = db.add(_spectrum(_moved(40 * TAU), 1e-6 * EXACT, source="far"), name="far")  # excluded at once
        original_id = db.add(original, name="original")
        assert decide(suspect, original).verdict == "undetermined"  # the original: wide bounds about 0
        assert decide(suspect, original).distance > decide(suspect, db.get(12).spectrum).distance  # ranked last
        result = identify(suspect, db, top=10)
        assert result.verdict == "undetermined" and [c.id for c in result.undecided] == [original_id]
        assert far_id not in [c.id for c in result.candidates]  # excluded by its reach, never decided
        assert any("could not be excluded" in note for note in result.notes)
        db.remove(original_id)
        assert identify(suspect, db, top=10).verdict == "no copy"  # now every stored shape is excluded or decided


def test_the_smaller_kappa_of_smooth_geometry_needs_a_recorded_fact_not_a_file_name():
    """An uploaded mesh spectrum relabelled ``x.json`` got κ = 1.75 at P2 (smooth) instead of 5 (review)."""
    from shapedna.fingerprint.reliability import safety_factor, smooth_geometry

    def of(source, polyhedral):
        return dataclasses.replace(_spectrum(EXACT, degree=2), source=source, polyhedral=polyhedral)

    assert not smooth_geometry(of("x.json", True))  # a mesh's spectrum, whatever its file is called
    assert not smooth_geometry(of("x.json", None))  # a file that does not say
    assert smooth_geometry(of("sphere:resolution=8", False)) and smooth_geometry(of("box:a=1", False))
    for source in ("part.step", "patch.json", "random-bspline-3"):  # exact faces, but corners at any angle
        assert not smooth_geometry(of(source, False))
    assert safety_factor(2, smooth_geometry(of("x.json", True))) == 7.0


def test_kappa_above_p2_is_measured_and_unmeasured_degrees_bound_nothing():
    """P2's κ = 5 was used at every degree above: CGAL's pipe.off has E/e ≥ 125.7 at P3 and ≥ 452 at P4."""
    from shapedna.fingerprint.bounds import has_error_bounds
    from shapedna.fingerprint.reliability import safety_factor

    assert [safety_factor(p) for p in (1, 2, 3, 4)] == [2.8, 7.0, 190.0, 680.0]
    assert safety_factor(5) == np.inf and safety_factor(5, smooth=True) == safety_factor(2, smooth=True) == 1.75
    mesh_p5 = dataclasses.replace(_spectrum(EXACT, 1e-9 * EXACT, degree=5), polyhedral=True)
    assert not has_error_bounds(mesh_p5)
    d = decide(mesh_p5, mesh_p5)
    assert d.verdict == "undetermined" and "no safety factor of its estimates was measured" in d.reason
    assert d.to_dict()["safety_factors"] == [None, None] and d.largest_safety is None
    p2 = decide(_with_errors(EXACT, 1e-6 * EXACT, 1.0), _spectrum(EXACT, degree=None, exact=True))
    assert p2.safety == (2.8, 1.0) and p2.largest_safety == 2.8  # the P1 default of _spectrum; exact: 1
    smooth_p5 = dataclasses.replace(mesh_p5, polyhedral=False, source="sphere:resolution=8")
    assert has_error_bounds(smooth_p5) and decide(smooth_p5, smooth_p5).verdict == "same"


def test_estimates_whose_finer_values_lie_above_are_dropped_not_clipped(caplog):
    """λ(P_{p+1}) above λ(P_p) beyond the solver's accuracy is a missed eigenvalue: no estimates, said so."""
    from shapedna.compute import error_estimates

    coarse = np.array([0.0, 2.0, 2.0, 6.0])
    errors, note = error_estimates(coarse, np.array([4e-14, 1.99, 1.999999, 5.9]), 1)
    np.testing.assert_allclose(errors, [0.0, 0.01, 1e-6, 0.1], atol=1e-15)  # zero modes' noise clipped
    assert note.startswith("error estimate: λ(P1) − λ(P2)")
    errors, note = error_estimates(coarse, np.array([0.0, 1.99, 2.5, 5.9]), 2)  # a value missed at P2
    assert errors is None and "λ_2(P3) = 2.5 is above λ_2(P2) = 2" in note and "dropped" in caplog.text


def test_error_reach_is_the_largest_log_gap_between_a_value_and_its_lower_bound_row_by_row():
    from shapedna.fingerprint.bounds import ROUNDOFF, error_reach

    lam, e = EXACT, 1e-3 * EXACT * (1 + SIGNS)
    one = error_reach(lam, e, 1, 2.8)
    assert one == pytest.approx(np.max(np.log(lam[1:] / (lam[1:] - 2.8 * e[1:]))) + 3 * ROUNDOFF, rel=1e-12)
    rows = error_reach(
        np.vstack([lam, lam, lam]), np.vstack([e, e, 400 * e]), np.array([1, 1, 1]), np.array([2.8, np.inf, 2.8])
    )
    assert rows[0] == one and np.isinf(rows[1]) and np.isinf(rows[2])  # κ unmeasured; κe ≥ λ somewhere
    assert error_reach(lam, None, 1, 2.8) == np.inf and error_reach(lam, 0 * e, 1, 1.0) == 3 * ROUNDOFF


def test_a_p5_mesh_spectrum_is_unbounded_for_its_degree_and_no_advice_goes_above_p4():
    from shapedna.fingerprint import compare_spectra
    from shapedna.fingerprint.bounds import error_reach

    p5 = _spectrum(EXACT * 1.001, 1e-3 * EXACT, degree=5)
    reason = compare_spectra(p5, _spectrum(EXACT, 1e-3 * EXACT, degree=2)).reason
    assert "no safety factor" in reason and "no error estimates" not in reason  # it has estimates
    wide = decide(_spectrum(EXACT, 0.03 * EXACT, degree=4), _spectrum(EXACT * 1.01, 0.03 * EXACT, degree=4))
    assert wide.verdict == "undetermined" and wide.resolution["degree"] is None  # P5 would bound nothing
    assert error_reach(np.zeros(0), np.zeros(0), 0, 2.8) == math.inf  # no values: no reach
