"""``shapedna`` command line: the parser skeleton and ``main(argv) -> int``.

Each group of subcommands lives in its own module — :mod:`.spectrum`
(spectrum, fingerprint, invariants), :mod:`.compare` (compare, identify, verify),
:mod:`.mds`, :mod:`.db`, :mod:`.demo`, :mod:`.plot` — which registers its parsers
and holds one function per subcommand: parse, call the library, print, return
the exit code.  Here the arguments are checked before any work
(:mod:`.arguments`) and every error becomes one line ``shapedna: error: …`` and
an exit code: 0 success, 1 refused input or failed computation, 2 usage error
(argparse's, with the usage line), 3 a negative verdict.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import ShapeDNAError, failure_text
from .arguments import EXIT_STATUS, check_arguments, leaf_parser, prepare, tighten
from .entry import command_word

__all__ = ["build_parser", "main"]

#: Each subcommand, in the order ``shapedna --help`` lists them: the module of this package that
#: registers it and the function that does.  A command line that names its command imports only that
#: module and builds only its parser (``shapedna spectrum`` needs neither the store's nor the web
#: service's modules: ~20 ms of a 0.4 s process on a small mesh).
_SUBCOMMANDS = {
    "spectrum": ("spectrum", "add_spectrum_parser"),
    "fingerprint": ("spectrum", "add_fingerprint_parser"),
    "compare": ("compare", "add_compare_parser"),
    "invariants": ("spectrum", "add_invariants_parser"),
    "mds": ("mds", "add_mds_parser"),
    "db": ("db", "add_db_parser"),
    "identify": ("compare", "add_identify_parser"),
    "verify": ("compare", "add_verify_parser"),
    "demo": ("demo", "add_demo_parser"),
    "plot": ("plot", "add_plot_parser"),
    "serve": ("serve", "add_serve_parser"),
}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: with only the subcommand ``argv`` names, or (no such name) with all of them."""
    parser = argparse.ArgumentParser(
        prog="shapedna",
        description="Shape-DNA: Laplace–Beltrami spectra of surfaces by finite elements of degree 1–8.",
        epilog=EXIT_STATUS,
    )
    parser.add_argument("--version", action="version", version=f"shapedna {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    named = None if argv is None else command_word(list(argv))
    named = named if named in _SUBCOMMANDS else None
    for command, (module, function) in _SUBCOMMANDS.items():
        if named in (None, command):
            getattr(importlib.import_module(f".{module}", __package__), function)(sub)
    tighten(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 error, 2 usage, 3 negative verdict)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    check_arguments(parser, args)  # usage errors exit here with status 2, before any work
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        prepare(args, leaf_parser(parser, args)[0])
        return int(args.func(args))
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("shapedna: interrupted", file=sys.stderr)
        return 130
    except (Exception, SystemExit) as err:  # SystemExit: a third-party library's sys.exit inside a command
        logging.getLogger(__name__).debug("the error in full", exc_info=True)
        named = isinstance(err, ShapeDNAError | ValueError | OSError | ImportError)  # their messages name the file
        print(f"shapedna: error: {'' if named else _inputs(args)}{failure_text(err)}", file=sys.stderr)
        return 1


def _inputs(args: argparse.Namespace) -> str:
    """``"INPUT: "`` for an error that may not name the input (a third-party exit, memory, an unexpected error)."""
    names = [getattr(args, a) for a in ("input", "a", "b", "original", "converted") if getattr(args, a, None)]
    return f"{', '.join(map(str, names))}: " if names else ""


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
