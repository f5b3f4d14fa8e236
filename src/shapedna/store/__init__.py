"""The fingerprint store: spectra in a SQLite file or a PostgreSQL database, fingerprints derived at query time,
identification of copies."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .._lazy import lazy_getattr

if TYPE_CHECKING:
    from .base import BaseStore
    from .identify import Candidate, Identification, identify
    from .sqlite import SCHEMA_VERSION, Store, StoredShape

#: Names imported on first use (PEP 562): ``shapedna.store.export`` alone — all the command
#: line's argument parser needs — does not load SQLite, the query matrix and identification.
_LAZY = {
    "BaseStore": "base",
    "Candidate": "identify",
    "Identification": "identify",
    "identify": "identify",
    "SCHEMA_VERSION": "sqlite",
    "Store": "sqlite",
    "StoredShape": "sqlite",
}


__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = [
    "SCHEMA_VERSION",
    "BaseStore",
    "Candidate",
    "Identification",
    "Store",
    "StoredShape",
    "copy_store",
    "identify",
    "open_store",
]


def open_store(location: str | Path, *, readonly: bool = False) -> BaseStore:
    """The store at ``location``: a ``postgresql://…`` URL (extra ``postgres``) or a SQLite file path.

    ``readonly`` opens it without writing anything (see :class:`Store`).
    """
    from .postgres import PostgresStore, is_postgres_url
    from .sqlite import Store

    if is_postgres_url(location):
        return PostgresStore(str(location), readonly=readonly)
    return Store(location, readonly=readonly)


def copy_store(source: BaseStore, target: BaseStore, *, batch: int = 2000) -> tuple[int, int]:
    """Copy every row of ``source`` into ``target`` (any backends), exactly as stored; ``(copied, already there)``.

    Eigenvalues and error estimates are copied byte for byte, with every other
    column (names, tags, recipes, creation times); rows whose computation
    ``target`` already holds are left as they are; the failures it lacks are copied too.
    Ids are the target's own.
    """
    copied = seen = 0
    for rows in source.raw_rows(batch=batch):
        added = target.add_raw(rows)
        copied, seen = copied + added, seen + len(rows)
    there = set(target.raw_failures())
    failures = [f for f in source.raw_failures() if f not in there]
    if failures:
        target.add_raw([], failures)
    target.pack()
    return copied, seen - copied
