"""Every command's arguments, checked before any work is done.

:func:`tighten` runs once on the finished parser: the numeric options get types
that refuse impossible values (``-k 0``, ``--degree 9``, ``--jobs 0``) as
argparse usage errors, the help shows each command's real defaults, and every
command's help ends with its exit codes.  :func:`check_arguments` runs after
parsing: combinations of options and the output files (their format, and ``-``
for standard output) are usage errors too.  :func:`prepare` then creates the
missing folders of output files — the one rule for them — and expands folders
and glob patterns among several inputs.
"""

from __future__ import annotations

import argparse
import glob
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

from ..fem.lagrange import MAX_DEGREE
from ..geometry.io import SHAPE_FILE_SUFFIXES
from ..solve.spectrum_io import EIGENFUNCTION_FORMATS, SPECTRUM_FORMATS
from ..store.export import EXPORT_FORMATS

__all__ = [
    "EXIT_STATUS",
    "INPUT_SUFFIXES",
    "NEGATIVE_VERDICT",
    "UNDETERMINED_VERDICT",
    "check_arguments",
    "exit_status",
    "expand_inputs",
    "leaf_parser",
    "prepare",
    "tighten",
]

#: The exit codes, for the top-level help.
#: Exit status of identify/verify/compare when the verdict is negative (1 is an error, 2 a usage error).
NEGATIVE_VERDICT = 3
#: Exit status of identify/verify when the error bounds are too wide to decide.
UNDETERMINED_VERDICT = 4
EXIT_STATUS = (
    "exit status: 0 success; 1 refused input or failed computation (one line 'shapedna: error: ...' on stderr); "
    "2 usage error (with the usage line); 3 negative verdict (identify: no copy; verify: changed; "
    "compare: different shapes); 4 undetermined (identify, verify: the error bounds are too wide to decide). "
    "A batch (db add) records each failure, goes on, and exits 1 if any failed."
)
#: Files a folder among several inputs offers: shapes and spectrum files.
INPUT_SUFFIXES = tuple(dict.fromkeys((*SHAPE_FILE_SUFFIXES, ".ev")))
#: Matrix files of ``--matrix`` besides the heat-map figures.
MATRIX_FORMATS = (".csv", ".npy")

_USAGE_AND_ERROR = "1 refused input or failed computation, 2 usage error"
_WIDE = "4 undetermined (the error bounds are too wide)"
_COMMAND_STATUS = {
    "compare": f"exit status: 0 same shape, 3 different shapes, {_WIDE[:-1]}, or a spectrum has none), "
    f"{_USAGE_AND_ERROR}",
    "identify": f"exit status: 0 copy, 3 no copy, {_WIDE}, {_USAGE_AND_ERROR}",
    "verify": f"exit status: 0 preserved, 3 changed, {_WIDE}, {_USAGE_AND_ERROR}",
    "db add": "exit status: 0 every input stored or already there; 1 an input failed (each failure is recorded in "
    "the store's failures table and the others are stored) or the store refused; 2 usage error",
    "db remove": "exit status: 0 every id removed; 1 an id is not in the store, or the store refused; 2 usage error",
    "demo": "exit status: 0 every verdict as expected; 1 an unexpected verdict or an error; 2 usage error",
}


def exit_status(command: str) -> str:
    """The exit-code line of ``command`` (``"db add"``, ``"spectrum"``, …) for its help."""
    return _COMMAND_STATUS.get(command, f"exit status: 0 success, {_USAGE_AND_ERROR}")


def _subcommands(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)


def _leaves(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    """``(command path, parser)`` of every command that runs (``"db add"``, …)."""
    sub = _subcommands(parser)
    if sub is None:
        yield " ".join(path), parser
        return
    for name, child in sub.choices.items():
        yield from _leaves(child, (*path, name))


def tighten(parser: argparse.ArgumentParser) -> None:
    """Real defaults in the help and exit codes under every command's help (value checks are the options' types)."""
    parser.epilog = EXIT_STATUS
    for command, leaf in _leaves(parser):
        for action in leaf._actions:
            if action.dest in ("k", "degree") and action.help and action.default is not None:
                action.help = re.sub(r"\(default [^)%]*\)", "(default %(default)s)", action.help)
        status = exit_status(command)
        raw = leaf.formatter_class is not argparse.HelpFormatter
        leaf.epilog = f"{leaf.epilog}\n\n{status}" if leaf.epilog and raw else f"{leaf.epilog or ''} {status}".strip()


def leaf_parser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[str, argparse.ArgumentParser]:
    """The command path and the parser of the command that ``args`` runs."""
    path: list[str] = []
    while (sub := _subcommands(parser)) is not None:
        name = getattr(args, sub.dest)
        path.append(name)
        parser = sub.choices[name]
    return " ".join(path), parser


def _figures() -> tuple[str, ...]:
    from ..plot._backend import FORMATS  # no matplotlib import: only the suffixes

    return tuple(FORMATS)


def _outputs(command: str) -> dict[str, tuple[tuple[str, ...], bool]]:
    """Output options of ``command``: dest → (accepted endings, empty: any; whether ``-`` is standard output)."""
    figures = _figures()
    matrix = (tuple(figures) + MATRIX_FORMATS, True)
    return {
        "spectrum": {"output": (SPECTRUM_FORMATS + EIGENFUNCTION_FORMATS, True)},
        "fingerprint": {"output": ((".json",), True)},
        "invariants": {"output": ((".json",), True)},
        "mds": {"output": (figures, False), "matrix": matrix},
        "db mds": {"output": (figures, False), "matrix": matrix},
        "db export": {"file": (EXPORT_FORMATS, True), "output": (EXPORT_FORMATS, True)},
        "db add": {"db": ((), False)},
        "demo": {"db": ((), False), "plot": (figures, False)},
        "plot spectrum": {"output": (figures, False)},
        "plot eigenfunction": {"output": (figures, False)},
    }.get(command, {})


def _output_problem(value: str, endings: Sequence[str], stdout: bool) -> str | None:
    """What is wrong with the output file ``value`` (``None``: nothing)."""
    if value == "-":
        return None if stdout else "standard output ('-') takes only JSON, CSV or .ev text; give a file name"
    path = Path(value)
    if path.is_dir():
        return f"{value!r} is a folder; give a file name"
    if endings and not any(path.name.lower().endswith(e) for e in endings):
        also = " (or '-' for standard output)" if stdout else ""
        return f"{value!r} must end in one of {', '.join(endings)}{also}"
    return None


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Usage errors that no single option shows (exit 2 with the command's usage line), found before any work."""
    command, leaf = leaf_parser(parser, args)
    if (getattr(args, "estimate_errors", False) or command == "demo") and (args.degree or 1) >= MAX_DEGREE:
        leaf.error(f"error estimates solve with degree p + 1, so --degree must be below {MAX_DEGREE}")
    for action in leaf._actions:
        rule = _outputs(command).get(action.dest)
        value = getattr(args, action.dest, None)
        if rule is None or value is None:
            continue
        problem = _output_problem(value, *rule)
        if problem:
            leaf.error(f"argument {'/'.join(action.option_strings) or action.dest.upper()}: {problem}")
    fmt = getattr(args, "format", None)
    output = getattr(args, "output", None) or getattr(args, "file", None)
    if fmt and output and output != "-" and not output.lower().endswith(f".{fmt}"):
        leaf.error(f"--format {fmt} contradicts the file name {output!r}; a file's format follows its ending")


def prepare(args: argparse.Namespace, command: str) -> None:
    """Create the missing folders of output files and expand folders and globs among several inputs."""
    from ..store.urls import is_postgres_url

    for dest in _outputs(command):
        value = getattr(args, dest, None)
        if value and value != "-" and not is_postgres_url(value):
            _check_writable(Path(value))
    if isinstance(getattr(args, "inputs", None), list):
        args.inputs = expand_inputs(args.inputs)


def _check_writable(path: Path) -> None:
    """Create the missing folders of an output file and make sure it can be written, before any work.

    Raises
    ------
    OSError
        One line naming the file and why: a parent that is a file, a folder that cannot be written.
    """
    import tempfile

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists():
            with path.open("ab"):
                pass
        else:
            with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".shapedna-write-test-"):
                pass
    except OSError as err:
        why = err.strerror or type(err).__name__
        if isinstance(err, NotADirectoryError | FileExistsError):
            why = "a part of its folder is a file"
        raise OSError(f"cannot write {path}: {why.lower()}; choose another output path") from None


def expand_inputs(items: Sequence[str]) -> list[str]:
    """Files, folders (their shape and spectrum files, sorted) and glob patterns; anything else is a shape spec."""
    out: list[str] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            found = sorted(str(p) for p in path.iterdir() if p.is_file() and p.suffix.lower() in INPUT_SUFFIXES)
            if not found:
                kinds = " ".join(INPUT_SUFFIXES)
                raise FileNotFoundError(f"folder {item} holds no shape or spectrum files ({kinds}); give other inputs")
            out += found
        elif any(c in item for c in "*?[") and not path.exists():
            out += sorted(glob.glob(item)) or [item]
        else:
            out.append(item)
    return out
