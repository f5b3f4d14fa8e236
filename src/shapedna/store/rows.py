"""Stored rows → :class:`StoredShape` and the per-k eigenvalue matrices of the query cache, checked as they are read.

A row that cannot be decoded (a damaged eigenvalue blob, unreadable JSON
columns) is a :class:`~shapedna.errors.StoreError` naming the row's id and the
store, and saying how to remove it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StoreError
from ..solve import SolverInfo, Spectrum
from ..solve.spectrum import problem_kind

#: The ``degree`` column of a spectrum of exact eigenvalues (``Spectrum.exact``; the ``facts`` column marks it
#: ``"exact": true`` too): one value, so that the unique key (content hash, degree, boundary, k) holds one exact
#: spectrum per shape and k.
EXACT_DEGREE = 0
#: The ``degree`` column of values of unknown discretization (no degree, not exact): a key of their own, so
#: that they never take the place of an exact spectrum of the same shape.  (Stores written before it had
#: them at 0, without the ``exact`` mark: read as unknown too.)
UNKNOWN_DEGREE = -1


def stored_degree(degree: int | None, exact: bool = False) -> int:
    """The ``degree`` column of ``Spectrum.degree`` (and ``Spectrum.exact``)."""
    if degree is not None:
        return int(degree)
    return EXACT_DEGREE if exact else UNKNOWN_DEGREE


__all__ = [
    "COLUMNS",
    "MISSING",
    "StoredShape",
    "decode_row",
    "eigenvalue_array",
    "pack_rows",
    "plain",
    "plain_row",
    "select_list",
    "shape_id",
]


def shape_id(value: Any) -> int:
    """``value`` as a stored shape's id: an integer (Python's or NumPy's), never a bool, list, string or float.

    Raises
    ------
    TypeError
        Anything else, named, with the remedy (SQLite would bind a string or a float, and fail on a list
        with a binding error that names no id).
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        hint = "; call it once per id" if isinstance(value, list | tuple | set | np.ndarray) else ""
        raise TypeError(f"a stored shape's id is an integer (see `shapedna db list`), not {value!r}{hint}")
    return int(value)


#: The columns a :class:`StoredShape` is decoded from, in this order.
COLUMNS = (
    "id",
    "name",
    "source",
    "content_hash",
    "degree",
    "boundary",
    "dim",
    "n_dofs",
    "measure",
    "n_components",
    "has_boundary",
    "eigenvalues",
    "solver",
    "timings",
    "notes",
    "tags",
    "version",
    "errors",
    "recipe",
    "k",
    "facts",
)
#: What a column missing from an older store (opened read-only, so not migrated) reads as.
MISSING = {"errors": "NULL", "recipe": "''", "facts": "'{}'"}


@dataclass(frozen=True)
class StoredShape:
    """A row of the store: its id, name, tags and spectrum."""

    id: int
    name: str
    tags: tuple[str, ...]
    spectrum: Spectrum


def select_list(available: set[str], location: object = "the store") -> str:
    """The SELECT list of :data:`COLUMNS` for a ``spectra`` table with the columns ``available``.

    Raises
    ------
    StoreError
        The table lacks a column that no older schema lacked (a foreign table of the right name).
    """
    missing = [c for c in COLUMNS if c not in available and c not in MISSING]
    if missing:
        raise StoreError(
            f"{location} is not a shapedna store: its spectra table has no column {', '.join(missing)} "
            "(another program's table of the same name?); use another --db"
        )
    return ", ".join(c if c in available else f"{MISSING[c]} AS {c}" for c in COLUMNS)


def _damaged(path: Path, row_id: int, what: str) -> StoreError:
    return StoreError(
        f"store {path}: row #{row_id} is damaged ({what}); remove it with `shapedna db remove {row_id} --db {path}`"
    )


def eigenvalue_array(blob: bytes, k: int, row_id: int, path: Path, *, what: str = "eigenvalue") -> np.ndarray:
    """The ``k`` float64 values of a stored blob, checked (:class:`StoreError` naming the row otherwise)."""
    if not isinstance(blob, bytes) or len(blob) != 8 * k:
        size = f"{len(blob)} bytes" if isinstance(blob, bytes) else f"a {type(blob).__name__}"
        raise _damaged(path, row_id, f"its {what} blob holds {size}, not {8 * k} for k = {k}")
    return np.frombuffer(blob, dtype="<f8").astype(np.float64)


def decode_row(r: tuple, path: Path) -> StoredShape:
    """The :class:`StoredShape` of a row selected with :func:`select_list`."""
    row_id, k = int(r[0]), int(r[19])
    try:
        solver, timings, notes, tags, facts = (json.loads(r[i]) for i in (12, 13, 14, 15, 20))
        spectrum = Spectrum(
            eigenvalues=eigenvalue_array(r[11], k, row_id, path),
            degree=None if r[4] <= EXACT_DEGREE else r[4],
            n_dofs=r[7],
            boundary=r[5],
            measure=r[8],
            dim=r[6],
            has_boundary=bool(r[10]),
            n_components=r[9],
            solver=SolverInfo(**solver) if solver else None,
            source=r[2],
            source_hash=r[3],
            notes=tuple(notes),
            timings=timings,
            version=r[16],
            errors=None if r[17] is None else eigenvalue_array(r[17], k, row_id, path, what="error estimate"),
            recipe=r[18],
            polyhedral=facts.get("polyhedral"),
            corner_term=facts.get("corner_term"),
            exact=facts.get("exact") is True,  # rows of older stores without the mark: unknown, no bounds
        )
    except (json.JSONDecodeError, TypeError, ValueError) as err:
        raise _damaged(path, row_id, " ".join(str(err).split())) from None
    return StoredShape(row_id, r[1], tuple(tags), spectrum)


def pack_rows(data: list[tuple], path: Path) -> list[tuple[np.ndarray, ...]]:
    """Per k: ids, zero-mode counts, Dirichlet flags, dims, measures and the eigenvalue matrix of the rows.

    ``data`` holds ``(id, k, eigenvalues, boundary, has_boundary, n_components, dim, measure)``
    in id order; the groups come in increasing k.
    """
    if not data:
        return []
    ids, ks, blobs, boundary, has_boundary, n_components, dims, measures = zip(*data, strict=True)
    for row_id, k, blob in zip(ids, ks, blobs, strict=True):
        if not isinstance(blob, bytes) or len(blob) != 8 * k:
            eigenvalue_array(blob, k, row_id, path)  # raises, naming the row
    dirichlet, zeros = problem_kind(np.asarray(boundary), np.asarray(has_boundary), np.asarray(n_components))
    ks = np.asarray(ks)
    order = np.argsort(ks, kind="stable")  # rows come in id order; group equal k
    if np.any(np.diff(ks) < 0):
        blobs = [blobs[i] for i in order]
    ks = ks[order]
    columns = [
        np.asarray(ids, dtype=np.int64)[order],
        np.asarray(zeros, dtype=np.int64)[order],
        np.asarray(dirichlet, dtype=bool)[order],
        np.asarray(dims, dtype=np.int64)[order],
        np.asarray(measures, dtype=np.float64)[order],
    ]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    groups = []
    for lo, hi in zip(starts, np.r_[starts[1:], len(ks)], strict=True):
        lam = np.frombuffer(b"".join(blobs[lo:hi]), dtype="<f8").reshape(hi - lo, int(ks[lo]))
        groups.append((*(c[lo:hi] for c in columns), lam))
    return groups


def plain(value: Any) -> Any:
    """A column value as SQLite gives it (PostgreSQL's ``bytea`` comes back as ``memoryview`` in some modes)."""
    return bytes(value) if isinstance(value, memoryview | bytearray) else value


def plain_row(row: tuple) -> tuple:
    """A row with every value :func:`plain`."""
    return tuple(plain(v) for v in row)
