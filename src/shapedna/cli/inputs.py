"""What a subcommand reads: a spectrum (read from a spectrum file or computed), the shape it is computed on, a store."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..compute import compute_spectrum
from ..errors import StoreError
from ..geometry import Shape, load_shape
from ..solve import Spectrum
from ..solve.spectrum_io import read_if_spectrum
from .options import read_options, solver_options

if TYPE_CHECKING:
    from ..store import BaseStore

__all__ = ["open_store", "shape_of", "spectrum_of"]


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
        estimate_errors=getattr(args, "estimate_errors", False),
        read=read_options(args),
        solver=solver_options(args),
    )


def shape_of(source: str, args: argparse.Namespace) -> Shape:
    """The shape that :func:`spectrum_of` computes on for ``args`` (the enclosed solid with ``--solid``), loaded once.

    For commands that need the mesh as well as the spectrum (eigenfunction figures and files): pass the shape
    to :func:`spectrum_of`, so that its vertices are those that ``Spectrum.vertex_dofs`` numbers.
    """
    if read_if_spectrum(source) is not None:
        raise ValueError(f"{source} is a spectrum file; eigenfunctions need the shape it was computed on")
    return load_shape(source, read_options(args))


def open_store(path: str, *, readonly: bool) -> BaseStore:
    """The store ``path`` (a SQLite file or a ``postgresql://`` URL); for reading, a file must exist (none is
    created) and every store is opened read-only, without writing."""
    from ..store import open_store as open_any  # lazy: only the store commands open one
    from ..store.urls import is_postgres_url

    if readonly and not is_postgres_url(path) and not Path(path).is_file():
        what = "is a folder, not a store" if Path(path).is_dir() else "does not exist"
        raise StoreError(f"store {path} {what}: give --db a store file, or create one with `shapedna db add ... --db`")
    return open_any(path, readonly=readonly)
