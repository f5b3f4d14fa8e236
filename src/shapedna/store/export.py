"""The store as files: JSON (full records) and tidy CSV that ``pandas.read_csv`` reads directly.

- wide CSV (``.csv``): one row per stored spectrum, one column per eigenvalue
  (``lambda_0``, ``lambda_1``, …; empty cells past a spectrum's k) and, when any
  spectrum has error estimates, one per estimate (``error_0``, …);
- long CSV (``.long.csv``, or ``long=True``): one row per eigenvalue
  (``id``, …, ``index``, ``eigenvalue``, ``error``).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ..errors import SpectrumFormatError
from .rows import StoredShape

__all__ = ["EXPORT_FORMATS", "export_format", "write_export"]

#: File endings ``db export`` writes (``.long.csv`` is the long CSV).
EXPORT_FORMATS = (".json", ".csv", ".long.csv")

_WIDE = ("id", "name", "source", "content_hash", "degree", "boundary", "dim", "n_dofs", "measure")
_MORE = ("n_components", "has_boundary", "n_zero_modes", "recipe", "version", "tags", "k")
_LONG = ("id", "name", "source", "degree", "boundary", "dim", "recipe", "index", "eigenvalue", "error")


def export_format(path: str | Path, *, long: bool = False) -> tuple[str, bool]:
    """``(format, long)`` for an export file: ``"json"`` or ``"csv"`` by its ending (``.long.csv``: long)."""
    name = Path(path).name.lower()
    if name.endswith(".json"):
        if long:
            raise SpectrumFormatError("--long is a CSV layout; export to a .csv file")
        return "json", False
    if name.endswith(".csv"):
        return "csv", long or name.endswith(".long.csv")
    raise SpectrumFormatError(f"export to one of {', '.join(EXPORT_FORMATS)}, not {Path(path).name!r}")


def write_export(rows: Sequence[StoredShape], fh: TextIO, *, fmt: str, long: bool = False) -> None:
    """Write ``rows`` to the open text file ``fh`` as ``fmt`` (``"json"`` or ``"csv"``; ``long`` CSV)."""
    if fmt == "json":
        records = [{"id": r.id, "name": r.name, "tags": list(r.tags), **r.spectrum.to_dict()} for r in rows]
        fh.write(json.dumps(records, indent=1))
        return
    writer = csv.writer(fh, lineterminator="\n")
    if long:
        writer.writerow(_LONG)
        for r in rows:
            s = r.spectrum
            errors = [""] * len(s) if s.errors is None else [float(e) for e in s.errors]
            head = [r.id, r.name, s.source, s.degree, s.boundary, s.dim, s.recipe]
            for i, (lam, err) in enumerate(zip(s.eigenvalues, errors, strict=True)):
                writer.writerow([*head, i, float(lam), err])
        return
    k_max = max((len(r.spectrum) for r in rows), default=0)
    with_errors = any(r.spectrum.errors is not None for r in rows)
    header = [*_WIDE, *_MORE, *(f"lambda_{i}" for i in range(k_max))]
    writer.writerow(header + ([f"error_{i}" for i in range(k_max)] if with_errors else []))
    for r in rows:
        s = r.spectrum
        pad = [""] * (k_max - len(s))
        cells = [r.id, r.name, s.source, s.source_hash, s.degree, s.boundary, s.dim, s.n_dofs, float(s.measure)]
        cells += [s.n_components, int(s.has_boundary), s.n_zero_modes, s.recipe, s.version, ",".join(r.tags), len(s)]
        cells += [float(x) for x in s.eigenvalues] + pad
        if with_errors:
            cells += ([float(x) for x in s.errors] if s.errors is not None else [""] * len(s)) + pad
        writer.writerow(cells)
