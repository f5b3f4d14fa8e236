"""The argument groups every subcommand that computes or fingerprints a spectrum shares, built from the library's
constants (one group: the same spectrum options everywhere)."""

from __future__ import annotations

import argparse

from ..fingerprint import DEFAULT_NORMALIZATION, NORMALIZATIONS
from ..geometry.mesh.weld import WELD_MODES
from ..solve.memory import parse_memory_limit
from ..solve.options import BACKEND_CHOICES, CHECKS, METHODS
from ..solve.spectrum import BOUNDARY_CONDITIONS
from .argument_types import EIGENVALUE_COUNT, ELEMENT_DEGREE, LENGTH, POSITIVE, RESOLUTION, VALUE_COUNT

__all__ = ["add_fingerprint_options", "add_spectrum_options", "set_help"]


def add_fingerprint_options(p: argparse.ArgumentParser, default: str = DEFAULT_NORMALIZATION) -> None:
    """``--normalization`` (default ``default``), ``-n`` and ``--reweight``."""
    p.add_argument("--normalization", choices=NORMALIZATIONS, default=default, help=f"default {default}")
    p.add_argument(
        "-n",
        type=VALUE_COUNT,
        default=None,
        help="number of values after dropping zero modes (default: all that each compared pair has in common)",
    )
    p.add_argument("--reweight", action="store_true", help="divide value i by i")


def add_spectrum_options(sp: argparse.ArgumentParser) -> None:
    """The options of every command that computes spectra: degree, k, boundary condition, mesh size, solver."""
    sp.add_argument("-p", "--degree", type=ELEMENT_DEGREE, default=1, help="Lagrange element degree p, 1–8 (default 1)")
    sp.add_argument("-k", type=EIGENVALUE_COUNT, default=50, help="number of eigenvalues (default 50)")
    sp.add_argument("--bc", choices=BOUNDARY_CONDITIONS, default="neumann", help="boundary condition (default neumann)")
    size = sp.add_mutually_exclusive_group()
    size.add_argument(
        "--h",
        type=LENGTH,
        help="target edge length of built-in shapes, NURBS lattices, CAD models (gmsh) and --solid (TetGen); "
        "default: each shape's own",
    )
    size.add_argument(
        "--resolution", type=RESOLUTION, help="mesh resolution of built-in shapes and height fields (divisions/level)"
    )
    sp.add_argument(
        "--solid",
        action="store_true",
        help="fingerprint the solid enclosed by the closed surface INPUT: a CAD model's volumes meshed by gmsh "
        "(boundary on the exact faces), a mesh's by TetGen (extra 'solid'); target edge --h",
    )
    sp.add_argument(
        "--height-scale",
        type=POSITIVE,
        default=0.1,
        help="for image INPUT: height of the brightest pixel over the unit-width image (default 0.1)",
    )
    sp.add_argument(
        "--repair",
        choices=("drop-degenerate",),
        help="repair on request: drop zero-area triangles (changes the mesh; reported)",
    )
    sp.add_argument(
        "--weld",
        choices=WELD_MODES,
        default="manifold",
        help="coincident vertices of a mesh: manifold (default) welds those whose weld closes a crack and keeps "
        "apart those where the surface touches itself; all welds every one; none keeps them apart (reported)",
    )
    sp.add_argument("--no-weld", dest="weld", action="store_const", const="none", help="the same as --weld none")
    sp.add_argument("--allow-nonmanifold", action="store_true", help="accept edges shared by >2 triangles")
    sp.add_argument(
        "--unit",
        help="CAD INPUT: length unit (mm, cm, m, inch, ...): converts a STEP/IGES file's coordinates to it, "
        "states a BREP file's (recorded in the spectrum's notes)",
    )
    healing = sp.add_mutually_exclusive_group()
    healing.add_argument(
        "--heal",
        type=float,
        metavar="TOLERANCE",
        help="CAD INPUT: heal and sew the B-Rep with this tolerance first (changes the geometry; reported). "
        "Default: faces that are not sewn (IGES has no topology) are sewn at the tolerance the file states, "
        "or 1e-6 of the bounding-box diagonal, and the output says so",
    )
    sp.add_argument(
        "--cad-time-limit",
        type=POSITIVE,
        metavar="SECONDS",
        default=None,
        help="CAD INPUT: seconds OpenCASCADE may take to read, heal and trial-mesh a model in its child process "
        "(default 300); longer is one line, not a hang",
    )
    healing.add_argument(
        "--no-heal",
        dest="heal",
        action="store_const",
        const=False,
        help="CAD INPUT: never sew; refuse a model whose faces are not sewn",
    )
    sp.add_argument(
        "--backend",
        default="auto",
        choices=BACKEND_CHOICES,
        help="sparse factorization (default: fastest installed)",
    )
    sp.add_argument(
        "--check",
        default="auto",
        choices=CHECKS,
        help="completeness check of the eigensolver: auto (default) = none for the block solver (its blocks "
        "hold every multiplicity a mesh symmetry allows), deflation for ARPACK; deflation = a deflated Lanczos "
        "run; inertia = also count eigenvalues by Sylvester's law (slow)",
    )
    sp.add_argument(
        "--method",
        default="auto",
        choices=METHODS,
        help="eigensolver: auto (default: block shift-invert Lanczos, LOBPCG+AMG for solids whose Cholesky factor "
        "would exceed 12 GB), block, ARPACK, or LOBPCG with AMG (extra 'amg')",
    )
    sp.add_argument(
        "--memory-limit",
        type=_memory_size,
        default=None,
        metavar="SIZE",
        help="memory the computation may use, e.g. 8G or 512M ('inf': no check); default: the cgroup limit, "
        "else the available memory. The estimate is checked before assembling",
    )
    sp.add_argument(
        "--estimate-errors",
        action="store_true",
        help="also solve with degree p+1 on the same cells: error estimate λ(P_p) − λ(P_p+1) of every eigenvalue",
    )


def _memory_size(text: str) -> float:
    """``--memory-limit``'s type: bytes from ``8G``-style text, or argparse's usage error."""
    try:
        return parse_memory_limit(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def estimates_by_default(parser: argparse.ArgumentParser, on_help: str, off_help: str) -> None:
    """``--estimate-errors`` on by default, ``--no-estimate-errors`` to switch it off (db add, db query, compare)."""
    set_help(parser, "estimate_errors", on_help)
    parser.add_argument("--no-estimate-errors", dest="estimate_errors", action="store_false", help=off_help)
    parser.set_defaults(estimate_errors=True)


def set_help(parser: argparse.ArgumentParser, dest: str, text: str) -> None:
    """Replace the help of ``parser``'s option ``dest`` (a command whose default differs from the shared one)."""
    for action in parser._actions:
        if action.dest == dest:
            action.help = text
