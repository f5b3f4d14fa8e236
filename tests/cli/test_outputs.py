"""What the commands write and read: standard output, missing folders, tidy tables, matrices, .ev inputs, verdicts."""

import csv
import io
import json

import numpy as np
import pytest

from shapedna.cli.main import main
from shapedna.geometry.known_spectra import disk_eigenvalues
from shapedna.solve import Spectrum
from shapedna.solve.spectrum_io import read_spectrum, write_spectrum


def _made_up(i: int, k: int = 12) -> Spectrum:
    lam = np.r_[0.0, np.cumsum(1.0 + 0.5 * np.sin((i + 1) * np.arange(1, k)) ** 2)]
    return Spectrum(lam, 1, 50, "neumann", 2.0 + i, source=f"made-up-{i}", source_hash=f"h{i}", errors=1e-3 * lam)


@pytest.fixture
def spectrum_folder(tmp_path):
    folder = tmp_path / "spectra"
    for i in range(4):
        write_spectrum(_made_up(i), folder / f"s{i}.{'ev' if i % 2 else 'json'}")
    return folder


def test_minus_writes_the_file_to_standard_output_and_the_table_to_stderr(tmp_path, capsys):
    path = write_spectrum(_made_up(1), tmp_path / "s.json")
    for fmt in ("json", "csv", "ev"):
        assert main(["spectrum", str(path), "-o", "-", "--format", fmt]) == 0
        out, err = capsys.readouterr()
        assert "eigenvalue" in err and "# made-up-1: P1, 50 DOFs" in err
        back = tmp_path / f"back.{fmt}"
        back.write_text(out)
        if fmt == "csv":
            values = [float(r["eigenvalue"]) for r in csv.DictReader(io.StringIO(out))]
        else:
            values = read_spectrum(back).eigenvalues
        assert np.array_equal(values, _made_up(1).eigenvalues)


def test_the_text_output_counts_components_and_missing_output_folders_are_created(tmp_path, capsys):
    two_squares = "OFF\n8 4 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 0\n4 0 0\n4 1 0\n3 1 0\n"
    two_squares += "3 0 1 2\n3 0 2 3\n3 4 5 6\n3 4 6 7\n"
    mesh = tmp_path / "two.off"
    mesh.write_text(two_squares)
    out = tmp_path / "new" / "folder" / "two.json"
    assert main(["spectrum", str(mesh), "-k", "3", "-o", str(out)]) == 0
    assert "area 2, 2 components" in capsys.readouterr().out and out.is_file()


def test_db_export_is_tidy_csv_wide_or_long(tmp_path, spectrum_folder, capsys):
    db = str(tmp_path / "s.sqlite")
    assert main(["db", "add", str(spectrum_folder), "--db", db]) == 0  # a folder of .json and .ev spectra
    assert "4 stored, 0 failed" in capsys.readouterr().out
    wide = tmp_path / "out" / "wide.csv"
    assert main(["db", "export", str(wide), "--db", db]) == 0
    rows = list(csv.DictReader(wide.open()))
    assert len(rows) == 4 and rows[0]["name"].endswith("s0.json") and rows[0]["k"] == "12"
    assert np.array_equal([float(rows[2][f"lambda_{i}"]) for i in range(12)], _made_up(2).eigenvalues)
    assert float(rows[3]["error_5"]) == _made_up(3).errors[5]
    assert main(["db", "export", str(tmp_path / "all.long.csv"), "--db", db]) == 0
    capsys.readouterr()
    assert main(["db", "export", "-", "--format", "csv", "--long", "--db", db]) == 0
    text = capsys.readouterr().out
    long = list(csv.DictReader(io.StringIO(text)))
    assert len(long) == 4 * 12 and {"index", "eigenvalue", "error"} <= set(long[0])
    assert (tmp_path / "all.long.csv").read_text() == text
    assert float(long[12 + 7]["eigenvalue"]) == _made_up(1).eigenvalues[7]


def test_mds_takes_a_folder_and_writes_the_matrix_as_csv_and_npy(tmp_path, spectrum_folder, capsys):
    from shapedna.fingerprint import distance_matrix, fingerprint

    csv_path, npy = tmp_path / "m" / "d.csv", tmp_path / "d.npy"
    base = ["mds", str(spectrum_folder), "-o", str(tmp_path / "map.png")]
    assert main([*base, "--matrix", str(csv_path)]) == 0
    assert main([*base, "--matrix", str(npy)]) == 0
    d = np.load(npy)
    # the defaults: "first" normalization, the log-RMS distance, every pair on its common length (here all 11)
    fps = np.array([fingerprint(_made_up(i), normalization="first", n=11).values for i in range(4)])
    want = np.sqrt(((np.log(fps)[:, None, :] - np.log(fps)[None, :, :]) ** 2).mean(axis=2))
    np.testing.assert_allclose(d, want, rtol=1e-12, atol=1e-15)
    assert np.allclose(want, distance_matrix(fps, method="log-rms"), rtol=1e-12, atol=1e-15)
    rows = list(csv.reader(csv_path.open()))
    assert rows[0] == ["name", "s0", "s1", "s2", "s3"] and np.array_equal(np.array(rows[1:])[:, 1:].astype(float), d)
    capsys.readouterr()
    assert main([*base, "--matrix", "-"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("name,s0,s1,s2,s3\n") and "4 fingerprints" in err


def test_ev_files_stand_in_for_shapes_and_compare_says_different_with_exit_3(spectrum_folder, capsys):
    one_ev, one_json, other = (str(spectrum_folder / n) for n in ("s1.ev", "s0.json", "s3.ev"))
    assert main(["fingerprint", one_ev, "-n", "5"]) == 0 and json.loads(capsys.readouterr().out)["n"] == 5
    assert main(["compare", one_ev, one_ev]) == 0
    assert main(["compare", one_json, other]) == 3 and "different shapes" in capsys.readouterr().out


def test_invariants_take_a_file_without_degree_as_exact(tmp_path):
    path = tmp_path / "disk.json"
    out = tmp_path / "inv.json"
    for degree in ({}, {"degree": None}):  # no degree, or null: exact eigenvalues (P1 was assumed: chi = -21)
        path.write_text(json.dumps({"eigenvalues": disk_eigenvalues(1000).tolist(), "boundary": "dirichlet", **degree}))
        assert main(["invariants", str(path), "-o", str(out)]) == 0
        data = json.loads(out.read_text())
        assert data["chi_rounded"] == 1 and data["chi_confident"] and data["fem_degree"] is None
        assert data["boundary_length"]["value"] == pytest.approx(2 * np.pi, rel=1e-3)  # Dirichlet: a boundary
        assert data["area"]["value"] == pytest.approx(np.pi, rel=1e-4)


def test_identify_computes_the_suspect_like_the_stored_spectra(tmp_path, capsys):
    db = str(tmp_path / "p2.sqlite")
    shapes = ["sphere", "torus", "ellipsoid:a=1,b=1,c=1.3"]
    assert main(["db", "add", *shapes, "--db", db, "-p", "2", "-k", "12", "--resolution", "6"]) == 0  # with estimates
    capsys.readouterr()
    assert main(["identify", "torus", "--resolution", "6", "--db", db]) == 0  # no --degree, no -k: the store's P2, k 12
    out = capsys.readouterr().out
    assert "# torus: P2" in out and "P2 and k = 12 as 3 of the 3 stored spectra" in out and "copy of #2 torus" in out


def test_solids_say_volume_and_db_list_says_which_kind(tmp_path, capsys):
    db = str(tmp_path / "kinds.sqlite")
    assert main(["spectrum", "ball", "--resolution", "2", "-k", "3"]) == 0
    out = capsys.readouterr().out
    assert "volume 4.1" in out and "area" not in out.splitlines()[0]
    add = ["db", "add", "ball", "sphere", "--db", db, "-k", "4", "--resolution", "2", "--no-estimate-errors"]
    assert main(add) == 0
    capsys.readouterr()
    assert main(["db", "list", "--db", db]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert " solid " in lines[0] and " surface " in lines[1]
