"""``shapedna`` command line: the parser skeleton and ``main(argv) -> int``.

Each group of subcommands lives in its own module — :mod:`.spectrum`
(spectrum, fingerprint, invariants), :mod:`.compare` (compare, mds, identify,
verify), :mod:`.db`, :mod:`.demo`, :mod:`.plot` — which registers its parsers
and holds one function per subcommand: parse, call the library, print, return
the exit code.  Here the errors become one-line messages and exit codes.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import ShapeDNAError
from .compare import add_compare_parser, add_identify_parser, add_mds_parser, add_verify_parser
from .db import add_db_parser
from .demo import add_demo_parser
from .plot import add_plot_parser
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
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with all subcommands."""
    parser = argparse.ArgumentParser(
        prog="shapedna",
        description="Shape-DNA: Laplace–Beltrami spectra of surfaces by finite elements of degree 1–8.",
    )
    parser.add_argument("--version", action="version", version=f"shapedna {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add_parser in _SUBCOMMANDS:
        add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 error, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    except (ShapeDNAError, ValueError, OSError, ImportError) as err:
        msg = " ".join(str(err).split())
        print(f"shapedna: error: {msg}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("shapedna: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
