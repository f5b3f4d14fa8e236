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
import logging
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import ShapeDNAError, failure_text
from .arguments import EXIT_STATUS, check_arguments, leaf_parser, prepare, tighten
from .compare import add_compare_parser, add_identify_parser, add_verify_parser
from .db import add_db_parser
from .demo import add_demo_parser
from .mds import add_mds_parser
from .plot import add_plot_parser
from .serve import add_serve_parser
from .spectrum import add_fingerprint_parser, add_invariants_parser, add_spectrum_parser

__all__ = ["build_parser", "main"]

#: The subcommands in the order ``shapedna --help`` lists them.
_SUBCOMMANDS = (
    add_spectrum_parser,
    add_fingerprint_parser,
    add_compare_parser,
    add_invariants_parser,
    add_mds_parser,
    add_db_parser,
    add_identify_parser,
    add_verify_parser,
    add_demo_parser,
    add_plot_parser,
    add_serve_parser,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with all subcommands."""
    parser = argparse.ArgumentParser(
        prog="shapedna",
        description="Shape-DNA: Laplace–Beltrami spectra of surfaces by finite elements of degree 1–8.",
        epilog=EXIT_STATUS,
    )
    parser.add_argument("--version", action="version", version=f"shapedna {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add_parser in _SUBCOMMANDS:
        add_parser(sub)
    tighten(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 error, 2 usage, 3 negative verdict)."""
    parser = build_parser()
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
