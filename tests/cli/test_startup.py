"""The command line's start-up: only the named command's modules, NumPy's unused subpackages deferred."""

import subprocess
import sys

from shapedna.cli.main import _SUBCOMMANDS, build_parser

_PROBE = r"""
import atexit, importlib.util, sys
def report():
    lazy = importlib.util._LazyModule
    names = ("numpy.f2py", "numpy.testing", "numpy.polynomial", "numpy.ma")
    print("EXECUTED", *[n for n in names if not isinstance(sys.modules.get(n), lazy)])
    ours = ("shapedna.cli.", "shapedna.store", "shapedna.web")
    print("IMPORTED", *sorted(m for m in sys.modules if m.startswith(ours)))
atexit.register(report)
sys.argv = ["shapedna", *sys.argv[1:]]
from shapedna.cli.entry import main
sys.exit(main())
"""


def _subcommands(parser) -> set[str]:
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return set(sub.choices)


def test_a_named_command_builds_only_its_parser_and_anything_else_all_of_them():
    assert _subcommands(build_parser(["-vv", "spectrum", "x.off"])) == {"spectrum"}
    assert _subcommands(build_parser(["db", "list"])) == {"db"}
    for argv in ([], ["--help"], ["nonsense"], ["--version"], ["-x", "spectrum"], None):
        assert _subcommands(build_parser(argv)) == set(_SUBCOMMANDS)


def test_shapedna_spectrum_imports_neither_the_store_nor_numpys_test_tools_f2py_or_masked_arrays(tmp_path):
    out = tmp_path / "s.json"
    run = subprocess.run(
        [sys.executable, "-c", _PROBE, "spectrum", "sphere", "--resolution", "16", "-k", "6", "-o", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    lines = dict(line.split(" ", 1) if " " in line else (line, "") for line in run.stdout.splitlines())
    assert lines["EXECUTED"] == ""  # SciPy's import walked past them, and a sparse solve never needs them
    imported = set(lines["IMPORTED"].split())
    assert "shapedna.cli.spectrum" in imported
    assert not imported & {"shapedna.cli.db", "shapedna.cli.serve", "shapedna.cli.mds", "shapedna.store.sqlite"}
    assert out.exists()


def test_a_deferred_numpy_subpackage_loads_on_first_use():
    code = (
        "from shapedna.cli.entry import defer_numpy_extras; defer_numpy_extras(); import numpy as np; "
        "np.testing.assert_allclose(np.polynomial.Polynomial([1, 2])(3.0), 7.0); print('ok')"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "ok"


def test_the_commands_that_run_threads_import_numpy_whole():
    # Python 3.11's LazyLoader has no lock: the web server's and a batch's processes load NumPy whole
    code = (
        "import importlib.util, sys; from shapedna.cli.entry import start_process; start_process(sys.argv[1:]); "
        "import numpy; print(isinstance(sys.modules.get('numpy.testing'), importlib.util._LazyModule))"
    )
    for argv, lazy in ((["-v", "serve"], "False"), (["db", "add"], "False"), (["spectrum", "x.off"], "True")):
        run = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
        assert run.stdout.strip() == lazy, argv
