"""The README's Python example runs and its quick-start commands match CI."""

import re

from tests.conftest import ROOT
from tests.helpers import drawn_colours


def test_python_example_runs():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.DOTALL)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if "pytest" in line)
    assert command.strip() in readme


def test_the_quick_start_demo_runs_and_gets_every_verdict_right(tmp_path, monkeypatch, capsys):
    import shlex
    import sqlite3

    from shapedna.cli.main import main

    readme = (ROOT / "README.md").read_text()
    line = next(x for x in readme.splitlines() if ".venv/bin/shapedna " in x and x.startswith("python3"))
    argv = shlex.split(line.split(".venv/bin/shapedna ", 1)[1])
    assert argv[0] == "demo"
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "-k", "12"]) == 0  # fewer eigenvalues than the README's run, same verdicts
    out = capsys.readouterr().out
    assert "all verdicts as expected" in out and "copy of random-bspline-patch-2" in out
    db, png = tmp_path / argv[argv.index("--db") + 1], tmp_path / argv[argv.index("--plot") + 1]
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM spectra WHERE errors IS NOT NULL").fetchone()[0] == 17
    assert sum(v for c, v in drawn_colours(png).items() if c != "grey") > 50  # the MDS map's markers are drawn
    assert main([*argv, "-k", "12"]) == 0  # again: everything is already stored
    assert capsys.readouterr().out.count("already stored") == 17
