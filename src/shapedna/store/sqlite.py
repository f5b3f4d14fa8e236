"""A SQLite store of spectra (one file, created on first use).

Each shape keeps its source (name, path or spec, content hash,
representation, parameters), its spectrum (float64 eigenvalues stored as
little-endian bytes — bit-identical round trip —, degree, DOFs, boundary
condition, measure, solver details, timings) and free tags.  Normalized
fingerprints are derived at query time, so one stored spectrum serves every
normalization and n.  Writes are transactions; the database runs in WAL mode
with a busy timeout so that several processes can add at once; a unique key
(content hash, degree, boundary, number of eigenvalues) prevents duplicate work.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sqlite3
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..solve import SolverInfo, Spectrum
from ..solve.spectrum import problem_kind

__all__ = ["SCHEMA_VERSION", "Store", "StoredShape"]

SCHEMA_VERSION = 3

logger = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS spectra (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    source TEXT NOT NULL,
    content_hash TEXT NOT NULL,
    degree INTEGER NOT NULL,
    boundary TEXT NOT NULL,
    k INTEGER NOT NULL,
    dim INTEGER NOT NULL,
    n_dofs INTEGER NOT NULL,
    measure REAL NOT NULL,
    n_components INTEGER NOT NULL,
    has_boundary INTEGER NOT NULL,
    eigenvalues BLOB NOT NULL,
    solver TEXT NOT NULL,
    timings TEXT NOT NULL,
    notes TEXT NOT NULL,
    tags TEXT NOT NULL,
    version TEXT NOT NULL,
    created REAL NOT NULL,
    errors BLOB,
    UNIQUE (content_hash, degree, boundary, k)
);
CREATE TABLE IF NOT EXISTS failures (
    id INTEGER PRIMARY KEY, source TEXT NOT NULL, error TEXT NOT NULL, created REAL NOT NULL
);
"""


@dataclass(frozen=True)
class StoredShape:
    """A row of the store: its id, name, tags and spectrum."""

    id: int
    name: str
    tags: tuple[str, ...]
    spectrum: Spectrum


class Store:
    """A spectrum store in the SQLite file ``path`` (created if missing).

    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, path: str | Path, *, timeout: float = 60.0) -> None:
        self.path = Path(path)
        self._cache: tuple[int, list] | None = None  # (generation, per-k matrices) for queries
        self._db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        with self._transaction():
            for statement in filter(str.strip, _SCHEMA.split(";")):
                self._db.execute(statement)
            row = self._db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                self._db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            elif int(row[0]) in (1, 2):  # 2 added the error estimates, 3 the write counter ('generation')
                if int(row[0]) == 1:
                    self._db.execute("ALTER TABLE spectra ADD COLUMN errors BLOB")
                self._db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
            elif int(row[0]) != SCHEMA_VERSION:
                raise ValueError(
                    f"{self.path} has store schema {row[0]}, this shapedna reads {SCHEMA_VERSION}; "
                    "export it with the matching version"
                )

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    @contextlib.contextmanager
    def _transaction(self):
        """``BEGIN IMMEDIATE`` … ``COMMIT`` (``ROLLBACK`` on error): writers queue instead of failing."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    # -- writing -------------------------------------------------------------
    def add(self, spectrum: Spectrum, *, name: str | None = None, tags: tuple[str, ...] = ()) -> int:
        """Store ``spectrum``; returns its id (the existing one if the same computation is stored).

        Error estimates of a spectrum already stored without them are added to it.
        """
        with self._transaction():
            return self._insert(spectrum, name, tags)

    def add_many(self, spectra: Iterable[Spectrum], *, tags: tuple[str, ...] = ()) -> list[int]:
        """Store many spectra in one transaction (named by their source); returns their ids."""
        with self._transaction():
            return [self._insert(s, None, tags) for s in spectra]

    def _insert(self, spectrum: Spectrum, name: str | None, tags: tuple[str, ...]) -> int:
        key = (spectrum.source_hash or spectrum.source, spectrum.degree, spectrum.boundary, len(spectrum))
        errors = None if spectrum.errors is None else np.ascontiguousarray(spectrum.errors, dtype="<f8").tobytes()
        existing = self.find(*key)
        if existing is not None:
            if errors is not None:
                self._db.execute("UPDATE spectra SET errors = ? WHERE id = ? AND errors IS NULL", (errors, existing))
            return existing
        lam = np.ascontiguousarray(spectrum.eigenvalues, dtype="<f8")
        solver = json.dumps(spectrum.to_dict()["solver"])
        cur = self._db.execute(
            "INSERT INTO spectra (name, source, content_hash, degree, boundary, k, dim, n_dofs, measure,"
            " n_components, has_boundary, eigenvalues, solver, timings, notes, tags, version, created, errors)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                name or spectrum.source,
                spectrum.source,
                key[0],
                spectrum.degree,
                spectrum.boundary,
                len(spectrum),
                spectrum.dim,
                spectrum.n_dofs,
                float(spectrum.measure),
                spectrum.n_components,
                int(spectrum.has_boundary),
                lam.tobytes(),
                solver,
                json.dumps(spectrum.timings),
                json.dumps(list(spectrum.notes)),
                json.dumps(list(tags)),
                spectrum.version,
                time.time(),
                errors,
            ),
        )
        self._bump_generation()
        return int(cur.lastrowid)

    def _bump_generation(self) -> None:
        """Count a change of ``spectra``, inside its write transaction: every connection's query cache is stale."""
        self._db.execute(
            "INSERT INTO meta VALUES ('generation', '1') "
            "ON CONFLICT(key) DO UPDATE SET value = CAST(value AS INTEGER) + 1"
        )

    def record_failure(self, source: str, error: str) -> None:
        """Remember that ``source`` could not be computed, and why."""
        with self._transaction():
            self._db.execute(
                "INSERT INTO failures (source, error, created) VALUES (?, ?, ?)", (source, error, time.time())
            )

    def remove(self, shape_id: int) -> bool:
        """Delete a stored spectrum; returns whether it existed."""
        with self._transaction():
            gone = self._db.execute("DELETE FROM spectra WHERE id = ?", (shape_id,)).rowcount > 0
            if gone:
                self._bump_generation()
            return gone

    # -- reading -------------------------------------------------------------
    def find(self, content_hash: str, degree: int, boundary: str, k: int) -> int | None:
        """Id of the stored computation with this key, if any."""
        row = self._db.execute(
            "SELECT id FROM spectra WHERE content_hash = ? AND degree = ? AND boundary = ? AND k = ?",
            (content_hash, degree, boundary, k),
        ).fetchone()
        return None if row is None else int(row[0])

    def has_source(self, source: str, degree: int, boundary: str, k: int, *, with_errors: bool = False) -> bool:
        """Whether ``source`` (a stored source or name) is stored with these settings (and error estimates).

        ``shapedna db add`` resumes with it: what is stored is not computed again.
        """
        row = self._db.execute(
            "SELECT 1 FROM spectra WHERE (source = ? OR name = ?) AND degree = ? AND boundary = ? AND k = ?"
            + (" AND errors IS NOT NULL" if with_errors else "")
            + " LIMIT 1",
            (source, source, degree, boundary, k),
        ).fetchone()
        return row is not None

    def export(self, path: str | Path) -> Path:
        """Write every stored spectrum to ``.json`` (full records) or ``.csv`` (one row per shape)."""
        path = Path(path)
        rows = self.all()
        if path.suffix.lower() == ".json":
            path.write_text(
                json.dumps(
                    [{"id": r.id, "name": r.name, "tags": list(r.tags), **r.spectrum.to_dict()} for r in rows], indent=1
                )
            )
        elif path.suffix.lower() == ".csv":
            import csv

            with path.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["id", "name", "source", "degree", "boundary", "dim", "n_dofs", "measure", "eigenvalues"])
                for r in rows:
                    s = r.spectrum
                    w.writerow(
                        [
                            r.id,
                            r.name,
                            s.source,
                            s.degree,
                            s.boundary,
                            s.dim,
                            s.n_dofs,
                            repr(s.measure),
                            " ".join(repr(float(x)) for x in s.eigenvalues),
                        ]
                    )
        else:
            raise ValueError(f"export to .json or .csv, not {path.suffix or 'a file without extension'}")
        return path

    def __len__(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM spectra").fetchone()[0])

    def get(self, shape_id: int) -> StoredShape:
        """The stored shape with this id (``KeyError`` if absent)."""
        row = self._db.execute(f"SELECT {_COLUMNS} FROM spectra WHERE id = ?", (shape_id,)).fetchone()
        if row is None:
            raise KeyError(f"no stored shape with id {shape_id}")
        return _row(row)

    def all(self) -> list[StoredShape]:
        """Every stored shape, by id."""
        return [_row(r) for r in self._db.execute(f"SELECT {_COLUMNS} FROM spectra ORDER BY id")]

    def failures(self) -> list[tuple[str, str]]:
        """``(source, error)`` of every recorded failure."""
        return [(s, e) for s, e in self._db.execute("SELECT source, error FROM failures ORDER BY id")]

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
        row = self._db.execute("SELECT value FROM meta WHERE key = 'generation'").fetchone()
        return 0 if row is None else int(row[0])

    def _packed(self) -> list[tuple[np.ndarray, ...]]:
        """Per k: ids, zero-mode counts, Dirichlet flags, dims, measures and the eigenvalue matrix of all spectra.

        Read from the rows once and kept in memory until a write — from this
        or any other connection — bumps the ``generation`` counter in ``meta``.
        """
        generation = self._generation()
        if self._cache is None or self._cache[0] != generation:
            self._cache = (generation, self._pack_from_rows())
        return self._cache[1]

    def _pack_from_rows(self) -> list[tuple[np.ndarray, ...]]:
        data = self._db.execute(
            "SELECT id, k, eigenvalues, boundary, has_boundary, n_components, dim, measure FROM spectra"
        ).fetchall()
        if not data:
            return []
        ids, ks, blobs, boundary, has_boundary, n_components, dims, measures = zip(*data, strict=True)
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


def _of_problem(dims: np.ndarray, dirichlet: np.ndarray, problem: tuple[int, bool] | None) -> np.ndarray:
    """Mask of the spectra of kind ``problem`` (all if None), see :attr:`Spectrum.problem`."""
    if problem is None:
        return np.ones(len(dims), dtype=bool)
    return (dims == problem[0]) & (dirichlet == problem[1])


_COLUMNS = (
    "id, name, source, content_hash, degree, boundary, dim, n_dofs, measure, n_components, has_boundary, "
    "eigenvalues, solver, timings, notes, tags, version, errors"
)


def _row(r: tuple) -> StoredShape:
    solver = json.loads(r[12])
    spectrum = Spectrum(
        eigenvalues=np.frombuffer(r[11], dtype="<f8").astype(np.float64),
        degree=r[4],
        n_dofs=r[7],
        boundary=r[5],
        measure=r[8],
        dim=r[6],
        has_boundary=bool(r[10]),
        n_components=r[9],
        solver=SolverInfo(**solver) if solver else None,
        source=r[2],
        source_hash=r[3],
        notes=tuple(json.loads(r[14])),
        timings=json.loads(r[13]),
        version=r[16],
        errors=None if r[17] is None else np.frombuffer(r[17], dtype="<f8").astype(np.float64),
    )
    return StoredShape(int(r[0]), r[1], tuple(json.loads(r[15])), spectrum)
