"""Exit codes and one-line refusals: usage errors (2) before any work, refused input (1), documented in --help."""

import argparse

import pytest

from shapedna.cli.main import build_parser, main


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["spectrum", "sphere", "-k", "0"], "argument -k: 0 is not a positive number"),
        (["spectrum", "sphere", "-k", "-3"], "argument -k: -3 is not a positive number"),
        (["spectrum", "sphere", "--degree", "0"], "not an element degree 1–8"),
        (["compare", "sphere", "torus", "-p", "9"], "not an element degree 1–8"),
        (["db", "add", "sphere", "--jobs", "0"], "--jobs: 0"),
        (["identify", "sphere", "-p", "8"], "--degree must be below 8"),
        (["spectrum", "sphere", "--h", "-0.1"], "--h: -0.1 must be a finite number > 0"),
        (["spectrum", "sphere", "-o", "x.foo"], "'x.foo' must end in one of .json, .csv, .ev"),
        (["spectrum", "sphere", "-o", "x.json", "--format", "csv"], "contradicts"),
        (["plot", "spectrum", "sphere", "-o", "x.txt"], "'x.txt' must end in one of .png"),
        (["plot", "eigenfunction", "torus", "-o", "-"], "standard output ('-') takes only"),
        (["mds", "sphere", "torus", "disk", "-o", "m.png", "--matrix", "m.txt"], ".csv, .npy"),
        (["db", "mds", "-o", "m.csv"], "'m.csv' must end in one of .png"),
        (["db", "export", "all.txt"], ".json, .csv, .long.csv"),
    ],
)
def test_usage_errors_exit_2_with_the_usage_line_before_any_work(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: shapedna") and words in err.splitlines()[-1]
    assert list(tmp_path.iterdir()) == []  # nothing computed, nothing written (no store created)


def test_every_help_documents_the_exit_codes_and_the_real_defaults(capsys):
    parser = build_parser()
    assert "3 negative verdict" in " ".join(parser.format_help().split())
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    leaves = []
    for name, p in sub.choices.items():
        inner = next((a for a in p._actions if isinstance(a, argparse._SubParsersAction)), None)
        leaves += [(f"{name} {n}", q) for n, q in inner.choices.items()] if inner else [(name, p)]
    assert len(leaves) >= 16
    for name, p in leaves:
        assert "exit status: 0" in p.format_help(), name
    helps = {name: " ".join(p.format_help().split()) for name, p in leaves}
    assert "3 different shapes" in helps["compare"] and "3 no copy, 4 undetermined" in helps["identify"]
    assert "3 changed, 4 undetermined" in helps["verify"] and "failures table" in helps["db add"]
    assert "(default 3)" in helps["invariants"] and "(default 300)" in helps["invariants"]  # not 1 and 50
    assert "(default 30)" in helps["verify"] and "stored spectra of the suspect's kind" in helps["identify"]


def _fails_with(exc: BaseException):
    def compute(*args, **kwargs):
        raise exc

    return compute


@pytest.mark.parametrize(
    ("exc", "words"),
    [
        (SystemExit(1), "sys.exit(1)"),
        (MemoryError(), "out of memory"),
        (IndexError("list index out of range"), "unexpected IndexError: list index out of range"),
    ],
)
def test_third_party_exits_and_unexpected_errors_are_one_line_naming_the_input(exc, words, capsys, monkeypatch):
    monkeypatch.setattr("shapedna.cli.spectrum.compute_spectrum", _fails_with(exc))
    assert main(["spectrum", "bad.ply"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("shapedna: error: bad.ply: ") and words in err
    assert "\n" not in err and "Traceback" not in err


def test_an_output_that_cannot_be_written_is_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    import shapedna.cli.spectrum as spectrum_cli

    def never(*args, **kwargs):
        raise AssertionError("the spectrum was computed before the output was checked")

    monkeypatch.setattr(spectrum_cli, "compute_spectrum", never)
    a_file = tmp_path / "a-file"
    a_file.write_text("")
    for target, why in ((a_file / "x.json", "a part of its folder is a file"), ("/proc/x.json", "cannot write")):
        assert main(["spectrum", "sphere", "-k", "3", "-o", str(target)]) == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith("shapedna: error: cannot write") and why in err and "\n" not in err, err
