"""Spectrum files: LaPy reads shapedna's .ev and shapedna reads LaPy's, to the last digit; gaps in JSON filled right."""

import dataclasses
import json
import re

import numpy as np
import pytest

from shapedna.errors import SpectrumFormatError
from shapedna.solve import Spectrum
from shapedna.solve.spectrum import not_ascending
from shapedna.solve.spectrum_io import read_if_spectrum, read_spectrum, spectrum_text, write_spectrum


def _spectrum(k: int = 7, n: int = 12, *, vectors: int = 0) -> Spectrum:
    rng = np.random.default_rng(7)
    lam = np.r_[1e-15, np.sort(rng.uniform(0.1, 50.0, k - 1))]  # full-precision values, no short decimals
    vecs = rng.standard_normal((n, vectors)) if vectors else None
    return Spectrum(lam, 2, n, "neumann", np.pi, has_boundary=True, n_components=1, eigenvectors=vecs, source="s")


@pytest.mark.parametrize("vectors", [0, 1, 3])  # one column: LaPy strips the brackets only on separate lines
def test_lapy_reads_the_ev_that_shapedna_writes(tmp_path, vectors):
    lapy_io = pytest.importorskip("lapy.io")
    spectrum = _spectrum(vectors=vectors)
    path = write_spectrum(spectrum, tmp_path / "s.ev", eigenvectors=bool(vectors))
    data = lapy_io.read_ev(str(path))
    assert np.array_equal(data["Eigenvalues"], spectrum.eigenvalues)  # to the last digit
    assert (data["Degree"], data["DoF"], data["Dimension"], data["NumEW"]) == (2, 12, 2, 7)
    assert data["Area"] == np.pi
    if vectors:
        assert np.array_equal(data["Eigenvectors"], spectrum.eigenvectors)
    back = read_spectrum(path)  # and shapedna reads its own file back, provenance included
    assert np.array_equal(back.eigenvalues, spectrum.eigenvalues) and back.has_boundary and back.source == "s"


def test_shapedna_reads_the_ev_that_lapy_writes(tmp_path):
    lapy_io = pytest.importorskip("lapy.io")
    lam = _spectrum().eigenvalues
    path = tmp_path / "lapy.ev"
    header = {"Refine": 0, "Degree": 1, "Dimension": 2, "Elements": 20, "DoF": 12, "NumEW": 7, "Area": 2.5}
    lapy_io.write_ev(str(path), {**header, "Eigenvalues": lam, "TimePre": 0.1, "TimeCalcAB": 0.2, "TimeCalcEW": 0.3})
    spectrum = read_if_spectrum(path)
    assert np.array_equal(spectrum.eigenvalues, lam)
    assert (spectrum.degree, spectrum.n_dofs, spectrum.dim, spectrum.measure) == (1, 12, 2, 2.5)
    assert spectrum.boundary == "neumann" and spectrum.source == str(path)


def test_json_gaps_are_filled_as_documented(tmp_path):
    exact = tmp_path / "exact.json"
    exact.write_text(json.dumps({"eigenvalues": [1.0, 2.0], "boundary": "Dirichlet", "degree": None}))
    spectrum = read_if_spectrum(exact)
    assert spectrum.boundary == "dirichlet" and spectrum.has_boundary  # Dirichlet conditions need a boundary
    assert spectrum.degree is None and spectrum.source == str(exact)
    assert not spectrum.exact and spectrum.element == "unknown degree"  # exact only when it says so
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"eigenvalues": [1.0, "x"], "boundary": "neumann"}))
    with pytest.raises(SpectrumFormatError, match=r"bad\.json"):
        read_if_spectrum(bad)
    assert spectrum_text(spectrum, "csv").splitlines() == ["index,eigenvalue", "0,1.0", "1,2.0"]


def test_exact_spectra_say_so_and_keep_it_through_files_and_stores(tmp_path, capsys):
    """Exact only when the file says so (other tools' files state no degree: their values have no bounds)."""
    from shapedna.store import Store

    unknown, ev = tmp_path / "lapy.ev", tmp_path / "exact.ev"
    unknown.write_text("Area: 12.566370614359172\nEigenvalues:\n{ 0 ; 2 ; 2 ; 2 ; 6 }\n")  # as LaPy writes
    ev.write_text("Exact: yes\nArea: 12.566370614359172\nEigenvalues:\n{ 0 ; 2 ; 2 ; 2 ; 6 }\n")  # the unit sphere
    assert read_spectrum(unknown).degree is None and not read_spectrum(unknown).exact
    spectrum = read_spectrum(ev)
    assert spectrum.degree is None and spectrum.exact
    for suffix in ("ev", "json"):
        write_spectrum(spectrum, tmp_path / f"again.{suffix}")
        assert read_spectrum(tmp_path / f"again.{suffix}").exact
    assert "Degree:" not in (tmp_path / "again.ev").read_text()
    with pytest.raises(ValueError, match="cannot be exact"):
        Spectrum(np.ones(2), 2, 10, "neumann", 1.0, exact=True)
    with Store(tmp_path / "s.sqlite") as store:
        first, created = store.store(spectrum, name="exact")
        again, created_again = store.store(spectrum, name="exact")
        assert created and not created_again and first == again  # "no degree" is one value of the unique key
        assert store.get(first).spectrum.degree is None and store.get(first).spectrum.exact
        bare = Spectrum(np.array([0.0, 2.0, 2.0]), None, 0, "neumann", 1.0, source="u", source_hash="u")
        other, _ = store.store(bare, name="unknown")
        assert not store.get(other).spectrum.exact
        # values of unknown degree and the exact spectrum of one shape are two rows: neither replaces the other
        same_shape = dataclasses.replace(spectrum, eigenvalues=spectrum.eigenvalues * 1.05, exact=False)
        unknown_id, created = store.store(same_shape, name="unknown of the same shape")
        assert created and unknown_id != first and store.get(first).spectrum.exact
        assert store.settings_of((2, False)) == []  # no FEM settings to copy from rows without a degree
    from shapedna.cli.main import main

    assert main(["db", "list", "--db", str(tmp_path / "s.sqlite")]) == 0
    out = capsys.readouterr().out
    assert " exact " in out and "unknown degree" in out  # not "PNone"


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda ev, er: (ev[[0, 1, 3, 2, 4, 5]], er), "not ascending (eigenvalue 2"),
        (lambda ev, er: (np.where(np.arange(6) == 4, np.nan, ev), er), "eigenvalue 4 is nan"),
        (lambda ev, er: (np.where(np.arange(6) == 5, np.inf, ev), er), "eigenvalue 5 is inf"),
        (lambda ev, er: (ev, np.where(np.arange(6) == 1, -1e-3, er)), "error estimate 1 is -0.001"),
    ],
)
def test_a_spectrum_file_that_is_not_ascending_or_finite_is_refused_and_in_code_not_finite(tmp_path, change, says):
    # a fingerprint of unsorted or NaN eigenvalues would be quietly wrong; the files name the problem and themselves
    good = Spectrum(np.array([0.0, 2.0, 2.0, 6.0, 6.0, 12.0]), 1, 100, "neumann", 4 * np.pi, errors=np.full(6, 1e-3))
    ev, er = change(good.eigenvalues.copy(), good.errors.copy())
    if "ascending" in says:  # in code a row of per-index values may come in any order (tests perturb them so)
        assert says in not_ascending(ev)
    else:
        with pytest.raises(ValueError, match=re.escape(says)):
            Spectrum(ev, 1, 100, "neumann", 4 * np.pi, errors=er)
    for suffix in (".json", ".ev"):
        path = tmp_path / f"bad{suffix}"
        write_spectrum(good, path)
        text = path.read_text()
        if suffix == ".json":
            data = json.loads(text)
            data["eigenvalues"], data["errors"] = [float(x) for x in ev], [float(x) for x in er]
            path.write_text(json.dumps(data))
        else:
            evs, ers = "; ".join(repr(float(x)) for x in ev), "; ".join(repr(float(x)) for x in er)
            text = re.sub(r"Eigenvalues:\s*\{[^}]*\}", "Eigenvalues: { " + evs + " }", text)
            path.write_text(re.sub(r"Errors:\s*\{[^}]*\}", "Errors: { " + ers + " }", text))
        with pytest.raises(SpectrumFormatError, match=re.escape(says)) as info:
            read_spectrum(path)
        assert path.name in str(info.value)
    assert not_ascending(good.eigenvalues - np.r_[0, 0, 1e-14, 0, 0, 0]) is None  # a drop at rounding is none
