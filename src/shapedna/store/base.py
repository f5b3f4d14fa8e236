"""What every store backend shares: the semantics of adding, finding, listing and querying spectra.

A backend (:class:`~shapedna.store.sqlite.Store` for a SQLite file,
:class:`~shapedna.store.postgres.PostgresStore` for a PostgreSQL database)
supplies a connection — statement execution with its errors turned into one-line
:class:`~shapedna.errors.StoreError`, transactions, the schema — and this class
the rest, written once in SQL that both understand (``?`` and ``:name``
parameters; user data is always a parameter, never part of the text).

De-duplication holds under concurrent writers on any number of machines: the
table's unique key (content hash, degree, boundary, k) decides, through
``INSERT … ON CONFLICT DO NOTHING``, never a check-then-insert.  Every change of
the stored spectra bumps the ``generation`` counter in ``meta`` in the same
transaction; a connection keeps its in-memory query matrix
(:class:`~shapedna.store.matrix.SpectraMatrix`) until the counter moves — the
query side (matrix, packed snapshot, queries) is :mod:`shapedna.store.queries`.
"""

from __future__ import annotations

import contextlib
import json
import logging
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import NotInStoreError
from ..solve import Spectrum
from ..solve.spectrum import ProblemKind, problem_kind
from .export import export_format, write_export
from .matrix import SpectraMatrix
from .queries import QueryMixin
from .rows import EXACT_DEGREE, MISSING, StoredShape, decode_row, plain, plain_row, select_list, stored_degree
from .rows import shape_id as shape_id_of

__all__ = ["WRITTEN", "BaseStore"]

logger = logging.getLogger(__name__)

#: The columns written for a spectrum (all but ``id``), in this order.
WRITTEN = (
    "name",
    "source",
    "content_hash",
    "degree",
    "boundary",
    "k",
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
    "created",
    "errors",
    "recipe",
    "facts",
)
_KEY = "content_hash, degree, boundary, k"


class BaseStore(QueryMixin):
    """The backend-independent part of a store; see :mod:`shapedna.store.base`.

    Subclasses set ``location`` (the store's name in messages: a path, or a URL
    without its password), ``readonly`` and ``schema_version``, call
    :meth:`_init_columns` once connected, and implement :meth:`_sql`,
    :meth:`_rows`, :meth:`_transaction`, :meth:`_columns`, :meth:`close`.
    """

    location: str
    readonly: bool
    schema_version: int

    def _init_columns(self) -> None:
        self._has_packed = "packed" in self._tables()  # schema 5 (an older store opened read-only lacks it)
        self._damaged_snapshot = False  # a query found the snapshot damaged: the next pack rebuilds it
        columns = self._columns()
        self._select = select_list(columns, self.location)
        self._recipe = "recipe" if "recipe" in columns else "''"
        self._cache: tuple[Any, SpectraMatrix] | None = None  # (generation, matrices) for queries

    # -- the backend's part ----------------------------------------------------
    def _sql(self, sql: str, params: Sequence | dict = (), *, doing: str = "reading it") -> Any:
        """Execute one statement (returns a cursor); the backend's errors become a :class:`StoreError`."""
        raise NotImplementedError

    def _rows(self, sql: str, params: Sequence | dict = ()) -> list[tuple]:
        """All rows of a query (fetched inside the error translation)."""
        raise NotImplementedError

    def _transaction(self) -> contextlib.AbstractContextManager[None]:
        """A write transaction (rolled back on error); writers queue instead of failing."""
        raise NotImplementedError

    def _columns(self) -> set[str]:
        """Names of the columns of the ``spectra`` table."""
        raise NotImplementedError

    def _tables(self) -> set[str]:
        """Names of the store's tables."""
        raise NotImplementedError

    def _read_snapshot(self) -> contextlib.AbstractContextManager[None]:
        """A read transaction in which every statement sees the same state of the store."""
        raise NotImplementedError

    def close(self) -> None:
        """Close the connection."""
        raise NotImplementedError

    def _lock_for_packing(self) -> None:
        """Inside a write transaction: make sure no row below the snapshot's end can still be committed by another
        writer (SQLite: writers are serialized already)."""

    def __enter__(self) -> BaseStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.location!r})"

    # -- writing -------------------------------------------------------------
    def add(
        self,
        spectrum: Spectrum,
        *,
        name: str | None = None,
        tags: tuple[str, ...] = (),
        replaces: Sequence[int] = (),
    ) -> int:
        """Store ``spectrum``; returns its id (the existing one if the same computation is stored).

        The same computation (content hash, degree, boundary, k) is stored once:
        error estimates it lacked are added to it, and a recipe to a row stored
        without one.  ``replaces`` names rows that ``spectrum`` supersedes (say,
        computed before the input was read as it is now, see :meth:`stored_for`):
        the first is overwritten in place — it keeps its id and tags —, the others
        are deleted.
        """
        return self.store(spectrum, name=name, tags=tags, replaces=replaces)[0]

    def store(
        self,
        spectrum: Spectrum,
        *,
        name: str | None = None,
        tags: tuple[str, ...] = (),
        replaces: Sequence[int] = (),
    ) -> tuple[int, bool]:
        """:meth:`add`, and whether this call wrote the row (``False``: the same computation was there, perhaps
        stored by another writer a moment ago)."""
        with self._transaction():
            return self._insert(spectrum, name, tags, replaces)

    def add_many(self, spectra: Iterable[Spectrum], *, tags: tuple[str, ...] = ()) -> list[int]:
        """Store many spectra in one transaction (named by their source); returns their ids.

        The new rows are folded into the query snapshot (:meth:`pack`) when there are enough of them.
        """
        with self._transaction():
            ids = [self._insert(s, None, tags, (), bump=False)[0] for s in spectra]
            self._bump_generation()  # once for the whole transaction
        self.pack()
        return ids

    def _insert(
        self, spectrum: Spectrum, name: str | None, tags: tuple[str, ...], replaces: Sequence[int], *, bump: bool = True
    ) -> tuple[int, bool]:
        values = _values(spectrum, name, tags)
        key = (values["content_hash"], values["degree"], spectrum.boundary, len(spectrum))
        stale: list[int] = []
        if replaces and self.find(*key) is None:
            existing, stale = replaces[0], list(replaces[1:])
            old_tags = self._rows("SELECT tags FROM spectra WHERE id = ?", (existing,))
            if old_tags:
                values["tags"] = json.dumps(list(dict.fromkeys([*json.loads(old_tags[0][0]), *tags])))
            assignments = ", ".join(f"{col} = :{col}" for col in values)
            self._sql(f"UPDATE spectra SET {assignments} WHERE id = :id", {**values, "id": existing}, doing="writing")
            logger.info("store %s: row #%d replaced by a spectrum of %s", self.location, existing, spectrum.source)
            changed = True
        else:
            new = self._insert_values(values)
            changed = new is not None
            if new is None:  # the same computation is stored (perhaps by another writer a moment ago)
                existing = self.find(*key)
                if existing is None:  # pragma: no cover - the unique key said it was there
                    raise NotInStoreError(f"store {self.location}: a conflicting row vanished; run again")
                # errors and recipe are not in the query cache: no generation bump for them
                self._complete(existing, values["errors"], spectrum.recipe)
                stale = [i for i in replaces if i != existing]
            else:
                existing = new
        for sid in stale:
            self._sql("DELETE FROM spectra WHERE id = ?", (sid,), doing="writing")
        if replaces or stale:
            self._unpack()
        if bump and (changed or stale):
            self._bump_generation()
        return existing, changed

    def _insert_values(self, values: dict) -> int | None:
        """Insert one row of :data:`WRITTEN` columns; its id, or ``None`` if its key is already stored."""
        placeholders = ", ".join(f":{col}" for col in WRITTEN)
        rows = self._sql(
            f"INSERT INTO spectra ({', '.join(WRITTEN)}) VALUES ({placeholders}) "
            f"ON CONFLICT ({_KEY}) DO NOTHING RETURNING id",
            values,
            doing="writing",
        ).fetchall()
        return int(rows[0][0]) if rows else None

    def _complete(self, row_id: int, errors: bytes | None, recipe: str) -> None:
        """Add the error estimates and the recipe that the stored row ``row_id`` lacks."""
        if errors is not None:
            self._sql(
                "UPDATE spectra SET errors = ? WHERE id = ? AND errors IS NULL", (errors, row_id), doing="writing"
            )
        if recipe:
            self._sql("UPDATE spectra SET recipe = ? WHERE id = ? AND recipe = ''", (recipe, row_id), doing="writing")

    def _bump_generation(self) -> None:
        """Count a change of ``spectra``, inside its write transaction: every connection's query cache is stale."""
        self._sql(
            "INSERT INTO meta (key, value) VALUES ('generation', '1') ON CONFLICT (key) "
            "DO UPDATE SET value = CAST(CAST(meta.value AS INTEGER) + 1 AS TEXT)",
            doing="writing",
        )

    def record_failure(self, source: str, error: str) -> None:
        """Remember that ``source`` could not be computed, and why."""
        with self._transaction():
            self._sql(
                "INSERT INTO failures (source, error, created) VALUES (?, ?, ?)",
                (source, error, time.time()),
                doing="writing",
            )

    def remove(self, shape_id: int) -> bool:
        """Delete a stored spectrum; returns whether it existed."""
        with self._transaction():
            gone = self._sql("DELETE FROM spectra WHERE id = ?", (shape_id_of(shape_id),), doing="writing").rowcount > 0
            if gone:
                self._unpack()
                self._bump_generation()
            return gone

    # -- copying -------------------------------------------------------------
    def raw_rows(self, *, batch: int = 2000) -> Iterator[list[dict]]:
        """Every stored row as the :data:`WRITTEN` columns, exactly as stored (eigenvalue bytes included), by id."""
        columns = [c if c in self._columns() else MISSING[c] for c in WRITTEN]  # an older store lacks errors, recipe
        last = 0
        while True:
            rows = self._rows(
                f"SELECT id, {', '.join(columns)} FROM spectra WHERE id > ? ORDER BY id LIMIT ?", (last, batch)
            )
            if not rows:
                return
            last = int(rows[-1][0])
            yield [dict(zip(WRITTEN, (plain(v) for v in r[1:]), strict=True)) for r in rows]

    def add_raw(self, rows: Sequence[dict], failures: Sequence[tuple[str, str, float]] = ()) -> int:
        """Insert rows given as :data:`WRITTEN` columns (from :meth:`raw_rows`) in one transaction; returns how many.

        Rows whose key is already stored are left as they are.
        """
        with self._transaction():
            added = sum(self._insert_values(dict(r)) is not None for r in rows)
            for source, error, created in failures:
                self._sql(
                    "INSERT INTO failures (source, error, created) VALUES (?, ?, ?)",
                    (source, error, created),
                    doing="writing",
                )
            if added:
                self._bump_generation()
        return added

    def raw_failures(self) -> list[tuple[str, str, float]]:
        """``(source, error, created)`` of every recorded failure, by id."""
        return [(s, e, float(c)) for s, e, c in self._rows("SELECT source, error, created FROM failures ORDER BY id")]

    # -- reading -------------------------------------------------------------
    def find(self, content_hash: str, degree: int, boundary: str, k: int) -> int | None:
        """Id of the stored computation with this key, if any."""
        rows = self._rows(
            "SELECT id FROM spectra WHERE content_hash = ? AND degree = ? AND boundary = ? AND k = ?",
            (content_hash, degree, boundary, k),
        )
        return int(rows[0][0]) if rows else None

    def stored_for(
        self, source: str, degree: int, boundary: str, k: int, *, with_errors: bool = False
    ) -> list[tuple[int, str, str]]:
        """``(id, content_hash, recipe)`` of the rows of ``source`` (a stored source or name) with these settings.

        An empty recipe marks a row computed before recipes were recorded.
        """
        rows = self._rows(
            f"SELECT id, content_hash, {self._recipe} FROM spectra WHERE (source = ? OR name = ?) AND degree = ?"
            " AND boundary = ? AND k = ?" + (" AND errors IS NOT NULL" if with_errors else "") + " ORDER BY id",
            (source, source, degree, boundary, k),
        )
        return [(int(i), h, r) for i, h, r in rows]

    def has_source(
        self, source: str, degree: int, boundary: str, k: int, *, with_errors: bool = False, recipe: str | None = None
    ) -> bool:
        """Whether ``source`` (a stored source or name) is stored with these settings (and error estimates).

        With ``recipe``, only a row read by that recipe counts (``""``: rows
        computed before recipes were recorded).  ``shapedna db add`` and
        ``shapedna demo`` resume with it: what is stored is not computed again.
        """
        rows = self.stored_for(source, degree, boundary, k, with_errors=with_errors)
        return any(recipe is None or r == recipe for _, _, r in rows)

    def settings_of(self, problem: ProblemKind) -> list[tuple[int, int, int]]:
        """``(degree, k, count)`` of the stored spectra of kind ``problem`` (``Spectrum.problem``), commonest first."""
        counts: dict[tuple[int, int], int] = {}
        for degree, k, dim, boundary, has_boundary, n_components, count in self._rows(
            "SELECT degree, k, dim, boundary, has_boundary, n_components, COUNT(*) FROM spectra "
            "GROUP BY degree, k, dim, boundary, has_boundary, n_components"
        ):
            dirichlet, _ = problem_kind(boundary, bool(has_boundary), n_components)
            if (dim, bool(dirichlet)) == tuple(problem) and degree > EXACT_DEGREE:  # FEM settings only
                counts[degree, k] = counts.get((degree, k), 0) + int(count)
        ranked = sorted(counts.items(), key=lambda item: (-item[1], -item[0][0], -item[0][1]))
        return [(degree, k, n) for (degree, k), n in ranked]

    def export(self, path: str | Path, *, long: bool = False) -> Path:
        """Write every stored spectrum to ``.json`` (full records) or tidy ``.csv`` (see :mod:`.export`).

        A missing folder of ``path`` is created.
        """
        path = Path(path)
        fmt, long = export_format(path, long=long)
        rows = self.all()
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as fh:
            write_export(rows, fh, fmt=fmt, long=long)
        return path

    def __len__(self) -> int:
        return int(self._rows("SELECT COUNT(*) FROM spectra")[0][0])

    def get(self, shape_id: int) -> StoredShape:
        """The stored shape with this id (:class:`~shapedna.errors.NotInStoreError`, a ``KeyError``, if absent)."""
        rows = self._rows(f"SELECT {self._select} FROM spectra WHERE id = ?", (shape_id_of(shape_id),))
        if not rows:
            raise NotInStoreError(f"no stored shape with id {shape_id} in {self.location} (see `shapedna db list`)")
        return decode_row(plain_row(rows[0]), self.location)

    def get_many(self, shape_ids: Sequence[int]) -> list[StoredShape]:
        """The stored shapes with these ids, in this order (:class:`NotInStoreError` for a missing one)."""
        found: dict[int, tuple] = {}
        for at in range(0, len(shape_ids), 500):  # a bounded number of parameters per statement
            chunk = [shape_id_of(i) for i in shape_ids[at : at + 500]]
            marks = ", ".join("?" for _ in chunk)
            for r in self._rows(f"SELECT {self._select} FROM spectra WHERE id IN ({marks})", chunk):
                found[int(r[0])] = r
        missing = [i for i in shape_ids if int(i) not in found]
        if missing:
            raise NotInStoreError(f"no stored shape with id {missing[0]} in {self.location} (see `shapedna db list`)")
        return [decode_row(plain_row(found[int(i)]), self.location) for i in shape_ids]

    def all(self) -> list[StoredShape]:
        """Every stored shape, by id."""
        return [
            decode_row(plain_row(r), self.location)
            for r in self._rows(f"SELECT {self._select} FROM spectra ORDER BY id")
        ]

    def page(self, offset: int, limit: int) -> list[StoredShape]:
        """``limit`` stored shapes by id after the first ``offset`` (one page of a listing; read alone)."""
        rows = self._rows(f"SELECT {self._select} FROM spectra ORDER BY id LIMIT ? OFFSET ?", (int(limit), int(offset)))
        return [decode_row(plain_row(r), self.location) for r in rows]

    def failures(self) -> list[tuple[str, str]]:
        """``(source, error)`` of every recorded failure."""
        return [(s, e) for s, e in self._rows("SELECT source, error FROM failures ORDER BY id")]


def _values(spectrum: Spectrum, name: str | None, tags: tuple[str, ...]) -> dict:
    """The :data:`WRITTEN` columns of ``spectrum``."""
    errors = None if spectrum.errors is None else np.ascontiguousarray(spectrum.errors, dtype="<f8").tobytes()
    return {
        "name": name or spectrum.source,
        "source": spectrum.source,
        "content_hash": spectrum.source_hash or spectrum.source,
        "degree": stored_degree(spectrum.degree, spectrum.exact),
        "boundary": spectrum.boundary,
        "k": len(spectrum),
        "dim": spectrum.dim,
        "n_dofs": spectrum.n_dofs,
        "measure": float(spectrum.measure),
        "n_components": spectrum.n_components,
        "has_boundary": int(spectrum.has_boundary),
        "eigenvalues": np.ascontiguousarray(spectrum.eigenvalues, dtype="<f8").tobytes(),
        "solver": json.dumps(spectrum.to_dict()["solver"]),
        "timings": json.dumps(spectrum.timings),
        "notes": json.dumps(list(spectrum.notes)),
        "tags": json.dumps(list(tags)),
        "version": spectrum.version,
        "created": time.time(),
        "errors": errors,
        "recipe": spectrum.recipe,
        "facts": json.dumps(
            {f: getattr(spectrum, f) for f in ("polyhedral", "corner_term") if getattr(spectrum, f) is not None}
            | ({"exact": True} if spectrum.exact else {})
        ),
    }
