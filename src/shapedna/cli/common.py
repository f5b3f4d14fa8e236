"""What the subcommands share: the spectrum and fingerprint options, reading or computing a spectrum, opening a
store, the one-line error texts and exit codes."""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from ..compute import compute_spectrum
from ..errors import StoreError
from ..fingerprint import DEFAULT_NORMALIZATION, NORMALIZATIONS
from ..geometry import Shape, load_shape
from ..geometry.mesh.weld import WELD_MODES
from ..solve import Spectrum
from ..solve.memory import parse_memory_limit
from ..solve.options import BACKEND_CHOICES, CHECKS, METHODS
from ..solve.spectrum import BOUNDARY_CONDITIONS
from ..solve.spectrum_io import read_if_spectrum
from .options import read_options, solver_options

if TYPE_CHECKING:
    from ..store import BaseStore

__all__ = [
    "NEGATIVE_VERDICT",
    "UNDETERMINED_VERDICT",
    "add_fingerprint_options",
    "add_spectrum_options",
    "open_store",
    "set_help",
    "shape_of",
    "spectrum_of",
    "write_matrix",
]

#: Exit status of identify/verify/compare when the verdict is negative (1 is an error, 2 a usage error).
NEGATIVE_VERDICT = 3
#: Exit status of identify/verify when the error bounds are too wide to decide.
UNDETERMINED_VERDICT = 4


def add_fingerprint_options(p: argparse.ArgumentParser, default: str = DEFAULT_NORMALIZATION) -> None:
    """``--normalization`` (default ``default``), ``-n`` and ``--reweight``."""
    p.add_argument("--normalization", choices=NORMALIZATIONS, default=default, help=f"default {default}")
    p.add_argument(
        "-n",
        type=int,
        default=None,
        help="number of values after dropping zero modes (default: all that each compared pair has in common)",
    )
    p.add_argument("--reweight", action="store_true", help="divide value i by i")


def add_spectrum_options(sp: argparse.ArgumentParser) -> None:
    """The options of every command that computes spectra: degree, k, boundary condition, mesh size, solver."""
    sp.add_argument("-p", "--degree", type=int, default=1, help="Lagrange element degree p, 1–8 (default 1)")
    sp.add_argument("-k", type=int, default=50, help="number of eigenvalues (default 50)")
    sp.add_argument("--bc", choices=BOUNDARY_CONDITIONS, default="neumann", help="boundary condition (default neumann)")
    size = sp.add_mutually_exclusive_group()
    size.add_argument(
        "--h",
        type=float,
        help="target edge length of built-in shapes, NURBS lattices, CAD models (gmsh) and --solid (TetGen); "
        "default: each shape's own",
    )
    size.add_argument(
        "--resolution", type=int, help="mesh resolution of built-in shapes and height fields (divisions/level)"
    )
    sp.add_argument(
        "--solid",
        action="store_true",
        help="fingerprint the solid enclosed by the closed surface INPUT: a CAD model's volumes meshed by gmsh "
        "(boundary on the exact faces), a mesh's by TetGen (extra 'solid'); target edge --h",
    )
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
        type=float,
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


def _cad_time_limit(args: argparse.Namespace) -> None:
    """``--cad-time-limit``: the CAD probe's time limit for this process."""
    limit_cad_time(getattr(args, "cad_time_limit", None))


def limit_cad_time(limit: float | None) -> None:
    """The CAD probe's time limit for this process (``--cad-time-limit``; ``None``: the default)."""
    if limit is not None:
        if not limit > 0:
            raise ValueError(f"--cad-time-limit must be positive, got {limit}")
        from ..geometry.cad import session

        session.PROBE_TIME_LIMIT = float(limit)


def spectrum_of(source: str | object, args: argparse.Namespace, *, vectors: bool = False) -> Spectrum:
    """A spectrum JSON file is read; anything else (a path, a spec or a loaded shape) is computed with ``args``."""
    _cad_time_limit(args)
    spectrum = read_if_spectrum(source)
    if spectrum is not None:
        return spectrum
    return compute_spectrum(
        source,
        k=args.k,
        degree=args.degree,
        bc=args.bc,
        vectors=vectors,
        estimate_errors=getattr(args, "estimate_errors", False),
        read=read_options(args),
        solver=solver_options(args),
    )


def _memory_size(text: str) -> float:
    """``--memory-limit``'s type: bytes from ``8G``-style text, or argparse's usage error."""
    try:
        return parse_memory_limit(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def open_store(path: str, *, readonly: bool) -> BaseStore:
    """The store ``path`` (a SQLite file or a ``postgresql://`` URL); for reading, a file must exist (none is
    created) and every store is opened read-only, without writing."""
    from ..store import open_store as open_any  # lazy: only the store commands open one
    from ..store.urls import is_postgres_url

    if readonly and not is_postgres_url(path) and not Path(path).is_file():
        what = "is a folder, not a store" if Path(path).is_dir() else "does not exist"
        raise StoreError(f"store {path} {what}: give --db a store file, or create one with `shapedna db add ... --db`")
    return open_any(path, readonly=readonly)


def set_help(parser: argparse.ArgumentParser, dest: str, text: str) -> None:
    """Replace the help of ``parser``'s option ``dest`` (a command whose default differs from the shared one)."""
    for action in parser._actions:
        if action.dest == dest:
            action.help = text


def write_matrix(d: np.ndarray, labels: Sequence[str], target: str) -> Path | None:
    """Write a distance matrix: heat map (figure ending), CSV with the labels (``pandas.read_csv(f, index_col=0)``),
    ``.npy`` (the bare array, in the order of ``labels``), or CSV on standard output for ``-`` (returns ``None``).
    """
    if target == "-":
        _matrix_csv(d, labels, sys.stdout)
        return None
    path = Path(target)
    if path.suffix.lower() == ".npy":
        np.save(path, np.asarray(d, dtype=np.float64))
    elif path.suffix.lower() == ".csv":
        with path.open("w", newline="") as fh:
            _matrix_csv(d, labels, fh)
    else:
        from ..plot import plot_distance_matrix

        return plot_distance_matrix(d, labels, path)
    return path


def shape_of(source: str, args: argparse.Namespace) -> Shape:
    """The shape that :func:`spectrum_of` computes on for ``args`` (the enclosed solid with ``--solid``), loaded once.

    For commands that need the mesh as well as the spectrum (eigenfunction figures and files): pass the shape
    to :func:`spectrum_of`, so that its vertices are those that ``Spectrum.vertex_dofs`` numbers.
    """
    if read_if_spectrum(source) is not None:
        raise ValueError(f"{source} is a spectrum file; eigenfunctions need the shape it was computed on")
    return load_shape(source, read_options(args))


def _matrix_csv(d: np.ndarray, labels: Sequence[str], fh: TextIO) -> None:
    w = csv.writer(fh, lineterminator="\n")
    w.writerow(["name", *labels])
    for label, row in zip(labels, d, strict=True):
        w.writerow([label, *(float(x) for x in row)])
