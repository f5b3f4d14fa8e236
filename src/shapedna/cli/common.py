"""What the subcommands share: the spectrum and fingerprint options, reading or computing a spectrum, exit codes."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..compute import compute_spectrum
from ..fingerprint import NORMALIZATIONS
from ..solve import Spectrum
from ..solve.memory import parse_memory_limit
from ..solve.spectrum_io import read_if_spectrum

__all__ = [
    "NEGATIVE_VERDICT",
    "add_fingerprint_options",
    "add_spectrum_options",
    "existing_store",
    "spectrum_of",
]

#: Exit status of identify/verify when the verdict is negative (1 is an error, 2 a usage error).
NEGATIVE_VERDICT = 3


def add_fingerprint_options(p: argparse.ArgumentParser, default: str = "slope") -> None:
    """``--normalization`` (default ``default``), ``-n`` and ``--reweight``."""
    p.add_argument("--normalization", choices=NORMALIZATIONS, default=default, help=f"default {default}")
    p.add_argument("-n", type=int, default=None, help="number of values after dropping zero modes (default: all)")
    p.add_argument("--reweight", action="store_true", help="divide value i by i")


def add_spectrum_options(sp: argparse.ArgumentParser) -> None:
    """The options of every command that computes spectra: degree, k, boundary condition, mesh size, solver."""
    sp.add_argument("-p", "--degree", type=int, default=1, help="Lagrange element degree p, 1–8 (default 1)")
    sp.add_argument("-k", type=int, default=50, help="number of eigenvalues (default 50)")
    sp.add_argument(
        "--bc", choices=("neumann", "dirichlet"), default="neumann", help="boundary condition (default neumann)"
    )
    size = sp.add_mutually_exclusive_group()
    size.add_argument("--h", type=float, help="target edge length of built-in shapes")
    size.add_argument("--resolution", type=int, help="mesh resolution of built-in shapes (divisions/level)")
    sp.add_argument(
        "--height-scale",
        type=float,
        default=0.1,
        help="for image INPUT: height of the brightest pixel over the unit-width image (default 0.1)",
    )
    sp.add_argument(
        "--repair",
        choices=("drop-degenerate",),
        help="repair on request: drop zero-area triangles (changes the mesh; reported)",
    )
    sp.add_argument("--allow-nonmanifold", action="store_true", help="accept edges shared by >2 triangles")
    sp.add_argument(
        "--backend",
        default="auto",
        choices=("auto", "cholespy", "cholmod", "superlu"),
        help="sparse factorization (default: fastest installed)",
    )
    sp.add_argument(
        "--check",
        default="auto",
        choices=("auto", "deflation", "inertia", "none"),
        help="completeness check of the eigensolver: auto (default) = none for the block solver (its blocks "
        "hold every multiplicity a mesh symmetry allows), deflation for ARPACK; deflation = a deflated Lanczos "
        "run; inertia = also count eigenvalues by Sylvester's law (slow)",
    )
    sp.add_argument(
        "--method",
        default="auto",
        choices=("auto", "block", "arpack", "lobpcg"),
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


def spectrum_of(source: str | object, args: argparse.Namespace, *, vectors: bool = False) -> Spectrum:
    """A spectrum JSON file is read; anything else (a path, a spec or a loaded shape) is computed with ``args``."""
    spectrum = read_if_spectrum(source)
    if spectrum is not None:
        return spectrum
    return compute_spectrum(
        source,
        k=args.k,
        degree=args.degree,
        bc=args.bc,
        vectors=vectors,
        h=args.h,
        resolution=args.resolution,
        repair=args.repair,
        allow_nonmanifold=args.allow_nonmanifold,
        backend=args.backend,
        check=args.check,
        method=args.method,
        height_scale=args.height_scale,
        estimate_errors=getattr(args, "estimate_errors", False),
        solid=getattr(args, "solid", False),
        memory_limit=getattr(args, "memory_limit", None),
    )


def _memory_size(text: str) -> float:
    """``--memory-limit``'s type: bytes from ``8G``-style text, or argparse's usage error."""
    try:
        return parse_memory_limit(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def existing_store(path: str) -> str:
    """``path`` if the store file exists (commands that only read do not create one)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"store not found: {path}")
    return path
