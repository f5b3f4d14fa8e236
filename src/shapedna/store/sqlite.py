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
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..solve import Spectrum

__all__ = ["SCHEMA_VERSION", "Store", "StoredShape"]

SCHEMA_VERSION = 1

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
        self._db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        with self._transaction():
            for statement in filter(str.strip, _SCHEMA.split(";")):
                self._db.execute(statement)
            row = self._db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                self._db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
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
        """Store ``spectrum``; returns its id (the existing one if the same computation is stored)."""
        key = (spectrum.source_hash or spectrum.source, spectrum.degree, spectrum.boundary, len(spectrum))
        existing = self.find(*key)
        if existing is not None:
            return existing
        lam = np.ascontiguousarray(spectrum.eigenvalues, dtype="<f8")
        solver = json.dumps(spectrum.to_dict()["solver"])
        with self._transaction():
            cur = self._db.execute(
                "INSERT OR IGNORE INTO spectra (name, source, content_hash, degree, boundary, k, dim, n_dofs, measure,"
                " n_components, has_boundary, eigenvalues, solver, timings, notes, tags, version, created)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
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
                ),
            )
        return int(cur.lastrowid) if cur.rowcount else int(self.find(*key))

    def record_failure(self, source: str, error: str) -> None:
        """Remember that ``source`` could not be computed, and why."""
        with self._transaction():
            self._db.execute(
                "INSERT INTO failures (source, error, created) VALUES (?, ?, ?)", (source, error, time.time())
            )

    def remove(self, shape_id: int) -> bool:
        """Delete a stored spectrum; returns whether it existed."""
        with self._transaction():
            return self._db.execute("DELETE FROM spectra WHERE id = ?", (shape_id,)).rowcount > 0

    # -- reading -------------------------------------------------------------
    def find(self, content_hash: str, degree: int, boundary: str, k: int) -> int | None:
        """Id of the stored computation with this key, if any."""
        row = self._db.execute(
            "SELECT id FROM spectra WHERE content_hash = ? AND degree = ? AND boundary = ? AND k = ?",
            (content_hash, degree, boundary, k),
        ).fetchone()
        return None if row is None else int(row[0])

    def has_source(self, source: str, degree: int, boundary: str, k: int) -> bool:
        """Whether a spectrum of ``source`` with these settings is stored (to resume without recomputing)."""
        row = self._db.execute(
            "SELECT 1 FROM spectra WHERE source = ? AND degree = ? AND boundary = ? AND k = ? LIMIT 1",
            (source, degree, boundary, k),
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

    def query(
        self,
        spectrum: Spectrum,
        *,
        top: int = 5,
        normalization: str = "slope",
        n: int | None = None,
        method: str = "euclidean",
    ) -> list[tuple[float, StoredShape]]:
        """The ``top`` stored shapes nearest to ``spectrum`` (fingerprints made alike, one vectorized distance)."""
        from ..fingerprint import distance_matrix, fingerprint

        rows = self.all()
        if not rows:
            return []
        n = n or min(
            [len(spectrum) - spectrum.n_components] + [len(r.spectrum) - r.spectrum.n_components for r in rows]
        )
        q = fingerprint(spectrum, normalization=normalization, n=n).values
        mat = np.array([fingerprint(r.spectrum, normalization=normalization, n=n).values for r in rows])
        d = distance_matrix(q[None], mat, method=method)[0]
        order = np.argsort(d, kind="stable")[:top]
        return [(float(d[i]), rows[i]) for i in order]


_COLUMNS = (
    "id, name, source, content_hash, degree, boundary, dim, n_dofs, measure, n_components, has_boundary, "
    "eigenvalues, solver, timings, notes, tags, version"
)


def _row(r: tuple) -> StoredShape:
    from ..solve.eigen import SolverInfo

    solver = json.loads(r[12])
    spec = Spectrum(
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
    )
    return StoredShape(int(r[0]), r[1], tuple(json.loads(r[15])), spec)
