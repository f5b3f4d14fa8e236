"""The command line, called as main([...])."""

import json

import numpy as np
import pytest

from shapedna.cli.main import main
from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.solve.spectrum_io import read_spectrum


def test_spectrum_json_has_the_documented_fields(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert (
        main(["spectrum", "rectangle:a=1,b=2", "--bc", "dirichlet", "-p", "3", "-k", "8", "--h", "0.1", "-o", str(out)])
        == 0
    )
    data = json.loads(out.read_text())
    for key in ("eigenvalues", "degree", "n_dofs", "boundary", "dim", "measure"):
        assert key in data
    assert data["degree"] == 3 and data["boundary"] == "dirichlet" and data["dim"] == 2
    assert data["measure"] == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(data["eigenvalues"], rectangle_eigenvalues(1, 2, 8), rtol=1e-5)
    table = capsys.readouterr().out
    assert "eigenvalue" in table and "wrote" in table


@pytest.mark.parametrize("ext", [".ev", ".json", ".csv"])
def test_output_formats(tmp_path, ext):
    out = tmp_path / f"s{ext}"
    assert main(["spectrum", "icosphere", "--resolution", "3", "-k", "10", "-o", str(out)]) == 0
    if ext == ".csv":
        rows = out.read_text().splitlines()
        assert rows[0] == "index,eigenvalue" and len(rows) == 11
        vals = np.array([float(r.split(",")[1]) for r in rows[1:]])
    else:
        spec = read_spectrum(out)
        vals = spec.eigenvalues
        assert spec.degree == 1 and spec.dim == 2
    assert vals[1] == pytest.approx(2.0, rel=0.02)


def test_json_round_trip_is_exact(tmp_path):
    from shapedna import compute_spectrum

    out = tmp_path / "t.json"
    assert main(["spectrum", "torus:R=2,r=1", "--resolution", "8", "-k", "12", "-o", str(out)]) == 0
    back = read_spectrum(out)
    computed = compute_spectrum("torus:R=2,r=1", resolution=8, k=12)
    assert np.array_equal(back.eigenvalues, computed.eigenvalues)  # bit for bit
    assert back.measure == computed.measure and back.source_hash == computed.source_hash
    assert (back.degree, back.n_dofs, back.boundary, back.n_components) == (
        computed.degree,
        computed.n_dofs,
        computed.boundary,
        computed.n_components,
    )


def test_a_json_input_is_a_spectrum_only_with_eigenvalues(tmp_path):
    from shapedna.geometry.parametric.nurbs import random_bspline_patch
    from shapedna.solve import Spectrum
    from shapedna.solve.spectrum_io import read_if_spectrum, write_spectrum

    spectrum = write_spectrum(Spectrum(np.array([0.0, 2.0]), 1, 10, "neumann", 1.0), tmp_path / "s.json")
    assert np.array_equal(read_if_spectrum(spectrum).eigenvalues, [0.0, 2.0])
    patch = tmp_path / "patch.json"
    patch.write_text(json.dumps(random_bspline_patch(1).to_json()))
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    for shape in (patch, broken, tmp_path / "missing.json", "sphere:radius=2"):
        assert read_if_spectrum(shape) is None


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["spectrum", "no_such_file.off"], "not found"),
        (["spectrum", "blob"], "built-in shapes are"),
        (["spectrum", "torus:R=1,r=2"], "R > r"),
        (["spectrum", "sphere:radius=two"], "not a number"),
        (["spectrum", "square:side=2"], "no parameter"),
        (["spectrum", "square", "--resolution", "2", "-k", "50"], "at most"),
    ],
)
def test_errors_are_one_line_and_exit_1(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("shapedna: error:") and words in err
    assert "\n" not in err and "Traceback" not in err


def test_help_lists_shapes_and_options(capsys):
    with pytest.raises(SystemExit) as info:
        main(["spectrum", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for word in ("--degree", "--bc", "--output", "--h", "--resolution", "sphere", "torus", "rectangle", "disk"):
        assert word in text


def test_fingerprint_from_a_spectrum_json_and_from_a_shape(tmp_path):
    spec = tmp_path / "t.json"
    assert main(["spectrum", "torus:R=2,r=1", "--resolution", "8", "-k", "12", "-o", str(spec)]) == 0
    out1, out2 = tmp_path / "f1.json", tmp_path / "f2.json"
    assert main(["fingerprint", str(spec), "-n", "8", "--normalization", "first", "-o", str(out1)]) == 0
    assert (
        main(
            [
                "fingerprint",
                "torus:R=2,r=1",
                "--resolution",
                "8",
                "-k",
                "12",
                "-n",
                "8",
                "--normalization",
                "first",
                "-o",
                str(out2),
            ]
        )
        == 0
    )
    f1, f2 = json.loads(out1.read_text()), json.loads(out2.read_text())
    assert f1["n"] == 8 and f1["zeros_dropped"] == 1 and f1["values"][0] == 1.0
    np.testing.assert_allclose(f1["values"], f2["values"], rtol=1e-12)


def test_compare_gives_distances_and_the_rules_verdict(capsys):
    same = ["compare", "sphere:radius=1", "sphere:radius=3", "-p", "2", "-k", "20", "--resolution", "4", "--json"]
    assert main(same) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["verdict"] == "same shape" and res["mean_relative_difference"] < 1e-8
    assert res["rule"]["verdict"] == "same" and res["rule"]["distance_high"] <= res["tolerance"] == 0.01
    assert set(res["distances"]) == {"log-rms", "euclidean", "p-norm", "hausdorff", "correlation", "wesd"}
    # a 2 % stretch of one axis: mean relative difference 0.0095 (what the old 1 % threshold called "same
    # shape"), RMS 0.0114 — proven apart by more than τ by the error bounds of both
    diff = ["compare", "sphere", "ellipsoid:a=1,b=1,c=1.02", "-p", "2", "-k", "20", "--resolution", "4"]
    assert main([*diff, "--json"]) == 3  # a negative verdict, like identify's and verify's
    res = json.loads(capsys.readouterr().out)
    assert res["mean_relative_difference"] < 0.01 < res["rule"]["distance_low"]
    assert res["verdict"] == "different shapes"
    assert main([*diff, "--tolerance", "0.05"]) == 0  # ≤ 5 % apart at every end of the bounds
    assert "verdict: same shape" in capsys.readouterr().out
    assert main([*diff, "--no-estimate-errors"]) == 4  # no bounds, no verdict
    assert "verdict: undetermined — A and B have no error estimates" in capsys.readouterr().out
    # a sphere and a torus share a double first eigenvalue: "same" on 2 values would be a false verdict
    assert main(["compare", "sphere", "torus", "-k", "3"]) == 4
    assert "informative values (the same shape needs at least 10)" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:
        main([*diff, "--threshold", "0.1"])
    assert stop.value.code == 2 and "--tolerance" in capsys.readouterr().err


def test_another_tools_spectrum_file_gets_no_verdict(tmp_path, capsys):
    """A file without a degree (LaPy's write_ev given none) is FEM values of unknown accuracy: no bounds.

    It used to be taken as exact eigenvalues: P1 values of a 162-vertex icosphere were then proven
    "different shapes" (0.0592–0.0593 > τ) from the same mesh computed at P3.
    """
    from shapedna import compute_spectrum
    from shapedna.solve import Spectrum
    from shapedna.solve.spectrum_io import write_spectrum

    p1 = compute_spectrum("icosphere:resolution=2", k=20, degree=1)
    bare = Spectrum(p1.eigenvalues, None, p1.n_dofs, "neumann", p1.measure, source="lapy")  # as LaPy's .ev reads
    path = write_spectrum(bare, tmp_path / "lapy.ev")
    assert main(["compare", str(path), "icosphere:resolution=2", "-p", "3", "-k", "20", "--json"]) == 4
    res = json.loads(capsys.readouterr().out)
    assert res["distances"]["log-rms"] > 0.05 and res["verdict"] == "undetermined"
    assert "states neither an element degree" in res["reason"]
    assert main(["verify", str(path), "icosphere:resolution=2", "-k", "20"]) == 1  # refused: nothing bounds it
    assert "states neither an element degree" in capsys.readouterr().err


def test_invariants_from_a_spectrum_json(tmp_path, capsys):
    from shapedna.geometry.known_spectra import disk_eigenvalues
    from shapedna.solve import Spectrum
    from shapedna.solve.spectrum_io import write_spectrum

    spec = Spectrum(disk_eigenvalues(1000), 3, 50000, "dirichlet", np.pi, has_boundary=True, source="exact disk")
    path = write_spectrum(spec, tmp_path / "disk.json")
    out = tmp_path / "inv.json"
    assert main(["invariants", str(path), "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data) >= {"area", "boundary_length", "euler_characteristic"}
    # labelled P3, so the P3 error column is fitted too (it costs a little accuracy on exact eigenvalues)
    assert data["area"]["value"] == pytest.approx(np.pi, rel=5e-5)
    assert data["boundary_length"]["value"] == pytest.approx(2 * np.pi, rel=1e-3)
    assert data["chi_rounded"] == 1
    assert "boundary length" in capsys.readouterr().out


def test_compare_keeps_every_dirichlet_eigenvalue(capsys):
    """Dirichlet spectra have no zero mode: all k values are compared (one per component is dropped otherwise)."""
    argv = ["compare", "disk", "square", "-k", "10", "--resolution", "6", "-p", "2", "--json"]
    assert main([*argv, "--bc", "dirichlet"]) == 3  # different shapes
    assert json.loads(capsys.readouterr().out)["n"] == 10
    assert main(argv) == 3
    assert json.loads(capsys.readouterr().out)["n"] == 9


def test_version_answers_without_importing_numpy():
    import subprocess
    import sys

    code = (
        "import sys; sys.argv = ['shapedna', '--version']; from shapedna.cli.entry import main; "
        "assert main() == 0; print('numpy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    from shapedna import __version__

    assert out == ["shapedna", __version__, "False"]


@pytest.mark.parametrize(
    "argv",
    [
        ["spectrum", "x.off"],
        ["invariants", "x.off"],
        ["db", "add", "x.off"],
        ["db", "query", "x.off"],
        ["identify", "x.off"],
        ["compare", "a.off", "b.off"],
        ["verify", "a.off", "b.off"],
        ["mds", "a.off", "b.off", "-o", "m.png"],
    ],
)
def test_every_command_that_computes_a_spectrum_takes_the_same_spectrum_options(argv):
    """One argument group: --solid, --unit, --heal, --weld, --memory-limit … on every such command."""
    from shapedna.cli.main import build_parser
    from shapedna.cli.options import read_options, solver_options

    more = ["--solid", "--h", "0.3", "--unit", "mm", "--heal", "1e-4", "--weld", "all", "--memory-limit", "2G"]
    args = build_parser().parse_args([*argv, *more, "--backend", "superlu", "--method", "block"])
    assert read_options(args).recipe() == "read-v4;weld=all;heal=0.0001;h=0.3;unit=mm;solid"
    assert (solver_options(args).backend, solver_options(args).memory_limit) == ("superlu", 2 * 1024**3)


def test_db_add_and_identify_take_solid(tmp_path, capsys):
    """--solid on db add and identify: the stored row is the enclosed solid (its volume the polyhedron's)."""
    from shapedna import load_shape
    from shapedna.store import Store

    db = str(tmp_path / "s.sqlite")
    common = ["--solid", "--h", "0.5", "-k", "6", "--no-estimate-errors"]
    assert main(["db", "add", "icosphere:resolution=2", "--db", db, *common]) == 0
    with Store(db) as store:
        (row,) = store.all()
    ico = load_shape("icosphere:resolution=2")
    p = np.asarray(ico.points)[np.asarray(ico.cells)]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert row.spectrum.dim == 3 and row.spectrum.measure == pytest.approx(volume, rel=1e-12)
    capsys.readouterr()
    # a stored row without error estimates can be proven different, never the same: undetermined (4)
    assert main(["identify", "icosphere:resolution=2", "--db", db, *common[:-1]]) == 4
    assert "verdict: undetermined" in capsys.readouterr().out


def test_every_option_of_every_command_has_a_help_line():
    import argparse

    from shapedna.cli.main import build_parser

    def leaves(parser, path=()):
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        if sub is None:
            yield " ".join(path), parser
            return
        for name, child in sub.choices.items():
            yield from leaves(child, (*path, name))

    bare = [
        (command, action.option_strings[0])
        for command, leaf in leaves(build_parser())
        for action in leaf._actions
        if action.option_strings and not action.help and not isinstance(action, argparse._HelpAction)
    ]
    assert bare == []


@pytest.mark.parametrize("command", [["db", "add", "part.step"], ["spectrum", "part.step"]])
def test_a_cad_time_limit_that_is_not_positive_is_a_usage_error(command, capsys):
    with pytest.raises(SystemExit) as stop:
        main([*command, "--cad-time-limit", "-1"])
    assert stop.value.code == 2 and "--cad-time-limit" in capsys.readouterr().err
