"""A SQLite store of spectra (one file, created on first use).

Each shape keeps its source (name, path or spec, content hash,
representation, parameters), its spectrum (float64 eigenvalues stored as
little-endian bytes — bit-identical round trip —, degree, DOFs, boundary
condition, measure, solver details, timings), the recipe its input was read
with, and free tags.  Normalized fingerprints are derived at query time, so one
stored spectrum serves every normalization and n.  Writes are transactions; the
database runs in WAL mode with a busy timeout so that several processes can add
at once; a unique key (content hash, degree, boundary, number of eigenvalues)
prevents duplicate work.  The file format and its migrations are in
:mod:`.schema`, the decoding of rows in :mod:`.rows`, the exports in :mod:`.export`.
Every SQLite failure surfaces as one :class:`~shapedna.errors.StoreError` naming the file.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from ..errors import NotInStoreError
from ..solve import Spectrum
from ..solve.spectrum import problem_kind
from .export import export_format, write_export
from .rows import StoredShape, decode_row, pack_rows, select_list
from .schema import SCHEMA_VERSION, connect, spectra_columns, store_error

__all__ = ["SCHEMA_VERSION", "Store", "StoredShape"]

logger = logging.getLogger(__name__)

#: The columns written for a spectrum (all but ``id``).
_WRITTEN = (
    "name, source, content_hash, degree, boundary, k, dim, n_dofs, measure, n_components, has_boundary, "
    "eigenvalues, solver, timings, notes, tags, version, created, errors, recipe"
)


class Store:
    """A spectrum store in the SQLite file ``path`` (created if missing, unless ``readonly``).

    Parameters
    ----------
    path : str or Path
    timeout : float
        Seconds to wait for another process's write.
    readonly : bool
        Open without writing anything (``mode=ro``): no schema, no migration —
        an older store is read as it is —, and every write raises
        :class:`~shapedna.errors.StoreError`.

    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, path: str | Path, *, timeout: float = 60.0, readonly: bool = False) -> None:
        self.path = Path(path)
        self.readonly = readonly
        self._cache: tuple[int, list] | None = None  # (generation, per-k matrices) for queries
        self._db, self.schema_version = connect(self.path, readonly=readonly, timeout=timeout)
        try:
            columns = spectra_columns(self._db)
        except sqlite3.Error as err:
            self._db.close()
            raise store_error(self.path, err, "reading its tables") from None
        self._select = select_list(columns)
        self._recipe = "recipe" if "recipe" in columns else "''"

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    def _sql(self, sql: str, params: Sequence = (), *, doing: str = "reading it") -> sqlite3.Cursor:
        """Execute one statement; SQLite's errors become a :class:`StoreError` naming the store."""
        try:
            return self._db.execute(sql, params)
        except sqlite3.Error as err:
            raise store_error(self.path, err, doing) from None

    def _rows(self, sql: str, params: Sequence = ()) -> list[tuple]:
        """All rows of a query (fetched inside the error translation)."""
        try:
            return self._db.execute(sql, params).fetchall()
        except sqlite3.Error as err:
            raise store_error(self.path, err, "reading it") from None

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """``BEGIN IMMEDIATE`` … ``COMMIT`` (``ROLLBACK`` on error): writers queue instead of failing."""
        self._sql("BEGIN IMMEDIATE", doing="writing to it")
        try:
            yield
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                self._db.execute("ROLLBACK")
            raise
        self._sql("COMMIT", doing="writing to it")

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
        with self._transaction():
            return self._insert(spectrum, name, tags, replaces)

    def add_many(self, spectra: Iterable[Spectrum], *, tags: tuple[str, ...] = ()) -> list[int]:
        """Store many spectra in one transaction (named by their source); returns their ids."""
        with self._transaction():
            return [self._insert(s, None, tags, ()) for s in spectra]

    def _insert(self, spectrum: Spectrum, name: str | None, tags: tuple[str, ...], replaces: Sequence[int]) -> int:
        key = (spectrum.source_hash or spectrum.source, spectrum.degree, spectrum.boundary, len(spectrum))
        values = _values(spectrum, name, tags, key[0])
        existing, changed = self.find(*key), True
        if existing is not None:  # errors and recipe are not in the query cache: no generation bump for them
            self._complete(existing, values["errors"], spectrum.recipe)
            stale, changed = [i for i in replaces if i != existing], False
        elif replaces:
            existing, stale = replaces[0], list(replaces[1:])
            old_tags = self._rows("SELECT tags FROM spectra WHERE id = ?", (existing,))
            if old_tags:
                values["tags"] = json.dumps(list(dict.fromkeys([*json.loads(old_tags[0][0]), *tags])))
            assignments = ", ".join(f"{col} = :{col}" for col in values)
            self._sql(f"UPDATE spectra SET {assignments} WHERE id = :id", {**values, "id": existing}, doing="writing")
            logger.info("store %s: row #%d replaced by a spectrum of %s", self.path, existing, spectrum.source)
        else:
            placeholders = ", ".join(f":{col}" for col in values)
            cur = self._sql(f"INSERT INTO spectra ({_WRITTEN}) VALUES ({placeholders})", values, doing="writing")
            existing = int(cur.lastrowid)
            stale = []
        for sid in stale:
            self._sql("DELETE FROM spectra WHERE id = ?", (sid,), doing="writing")
        if changed or stale:
            self._bump_generation()
        return existing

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
            "INSERT INTO meta VALUES ('generation', '1') "
            "ON CONFLICT(key) DO UPDATE SET value = CAST(value AS INTEGER) + 1",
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
            gone = self._sql("DELETE FROM spectra WHERE id = ?", (shape_id,), doing="writing").rowcount > 0
            if gone:
                self._bump_generation()
            return gone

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

    def settings_of(self, problem: tuple[int, bool]) -> list[tuple[int, int, int]]:
        """``(degree, k, count)`` of the stored spectra of kind ``problem`` (``Spectrum.problem``), commonest first."""
        counts: dict[tuple[int, int], int] = {}
        for degree, k, dim, boundary, has_boundary, n_components in self._rows(
            "SELECT degree, k, dim, boundary, has_boundary, n_components FROM spectra"
        ):
            dirichlet, _ = problem_kind(boundary, bool(has_boundary), n_components)
            if (dim, bool(dirichlet)) == tuple(problem):
                counts[degree, k] = counts.get((degree, k), 0) + 1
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
        rows = self._rows(f"SELECT {self._select} FROM spectra WHERE id = ?", (shape_id,))
        if not rows:
            raise NotInStoreError(f"no stored shape with id {shape_id} in {self.path} (see `shapedna db list`)")
        return decode_row(rows[0], self.path)

    def all(self) -> list[StoredShape]:
        """Every stored shape, by id."""
        return [decode_row(r, self.path) for r in self._rows(f"SELECT {self._select} FROM spectra ORDER BY id")]

    def failures(self) -> list[tuple[str, str]]:
        """``(source, error)`` of every recorded failure."""
        return [(s, e) for s, e in self._rows("SELECT source, error FROM failures ORDER BY id")]

    def fingerprint_matrix(
        self,
        n: int,
        *,
        normalization: str = "slope",
        reweight: bool = False,
        problem: tuple[int, bool] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids and fingerprints ``(m, n)`` of every stored spectrum with at least ``n`` non-zero eigenvalues.

        Read straight from the eigenvalue blobs and normalized in one
        vectorized step (:func:`shapedna.fingerprint.normalized_rows`), the
        same arithmetic as :func:`shapedna.fingerprint.fingerprint`.
        ``"spectral-area"`` goes through the heat trace of each spectrum (slow
        for large stores).  With ``problem`` (see :attr:`Spectrum.problem`),
        only spectra of that kind.
        """
        from ..fingerprint import fingerprint, normalized_rows

        ids_out, mats = [], []
        for ids, zeros, dirichlet, dims, measures, lam in self._packed():
            ok = _of_problem(dims, dirichlet, problem) & (zeros + n <= lam.shape[1])
            if not ok.any():
                continue
            if normalization == "spectral-area":  # a heat-trace fit per spectrum
                spectra = (self.get(int(i)).spectrum for i in ids[ok])
                vals = np.array(
                    [fingerprint(x, normalization=normalization, n=n, reweight=reweight).values for x in spectra]
                )
            else:
                vals, _ = normalized_rows(
                    lam[ok],
                    zeros[ok],
                    n,
                    normalization=normalization,
                    reweight=reweight,
                    measure=measures[ok],
                    dim=dims[ok],
                )
            ids_out.append(ids[ok])
            mats.append(vals)
        if not mats:
            return np.zeros(0, dtype=np.int64), np.zeros((0, n))
        ids_all, mat = np.concatenate(ids_out), np.vstack(mats)
        order = np.argsort(ids_all, kind="stable")
        return ids_all[order], mat[order]

    def _generation(self) -> int:
        rows = self._rows("SELECT value FROM meta WHERE key = 'generation'")
        return int(rows[0][0]) if rows else 0

    def _packed(self) -> list[tuple[np.ndarray, ...]]:
        """Per k: ids, zero-mode counts, Dirichlet flags, dims, measures and the eigenvalue matrix of all spectra.

        Read from the rows once and kept in memory until a write — from this
        or any other connection — bumps the ``generation`` counter in ``meta``.
        """
        generation = self._generation()
        if self._cache is None or self._cache[0] != generation:
            data = self._rows(
                "SELECT id, k, eigenvalues, boundary, has_boundary, n_components, dim, measure FROM spectra ORDER BY id"
            )
            self._cache = (generation, pack_rows(data, self.path))
        return self._cache[1]

    def min_nonzero_count(self, problem: tuple[int, bool] | None = None) -> int:
        """The fewest non-zero eigenvalues a stored spectrum (of kind ``problem``) has; 0 if there is none."""
        counts = [
            (lam.shape[1] - zeros)[_of_problem(dims, dirichlet, problem)]
            for _, zeros, dirichlet, dims, _, lam in self._packed()
        ]
        counts = [c for c in counts if len(c)]
        return int(min(c.min() for c in counts)) if counts else 0

    def query(
        self,
        spectrum: Spectrum,
        *,
        top: int = 5,
        normalization: str = "slope",
        n: int | None = None,
        method: str = "euclidean",
        reweight: bool = False,
    ) -> list[tuple[float, StoredShape]]:
        """The ``top`` stored shapes nearest to ``spectrum``, nearest first.

        Only spectra of the same problem are ranked (dimension; Dirichlet with
        a boundary or not).  They and the query are fingerprinted alike (``n``
        values; default: as many as the query and the shortest of them have)
        and the distances computed in one vectorized step; only the ``top``
        hits are read back as :class:`StoredShape`.
        """
        from ..fingerprint import distance_matrix, fingerprint

        if len(self) == 0:
            return []
        n = n or min(spectrum.n_nonzero, self.min_nonzero_count(spectrum.problem))
        if n < 1:  # nothing of the same problem stored
            return []
        q = fingerprint(spectrum, normalization=normalization, n=n, reweight=reweight).values
        ids, mat = self.fingerprint_matrix(n, normalization=normalization, reweight=reweight, problem=spectrum.problem)
        if len(ids) == 0:
            return []
        d = distance_matrix(q[None], mat, method=method)[0]
        top = min(top, len(d))
        part = np.argpartition(d, top - 1)[:top] if top < len(d) else np.arange(len(d))
        best = part[np.lexsort((ids[part], d[part]))]
        return [(float(d[i]), self.get(int(ids[i]))) for i in best]


def _values(spectrum: Spectrum, name: str | None, tags: tuple[str, ...], content_hash: str) -> dict:
    """The columns written for ``spectrum`` (see :data:`_WRITTEN`)."""
    errors = None if spectrum.errors is None else np.ascontiguousarray(spectrum.errors, dtype="<f8").tobytes()
    return {
        "name": name or spectrum.source,
        "source": spectrum.source,
        "content_hash": content_hash,
        "degree": spectrum.degree,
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
    }


def _of_problem(dims: np.ndarray, dirichlet: np.ndarray, problem: tuple[int, bool] | None) -> np.ndarray:
    """Mask of the spectra of kind ``problem`` (all if None), see :attr:`Spectrum.problem`."""
    if problem is None:
        return np.ones(len(dims), dtype=bool)
    return (dims == problem[0]) & (dirichlet == problem[1])
