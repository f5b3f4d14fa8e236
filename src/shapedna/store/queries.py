"""The query side of a store: the in-memory query matrix, its packed snapshot, nearest-neighbour queries.

:class:`QueryMixin` is part of :class:`~shapedna.store.base.BaseStore`: it reads
every stored spectrum once into a :class:`~shapedna.store.matrix.SpectraMatrix`
(from the packed snapshot of :mod:`.snapshot` plus the rows added after it),
keeps it until the store's ``generation`` counter moves, and answers
fingerprint matrices and top-k queries from it.  It uses only the backend's
statement methods (``_sql``, ``_rows``, ``_transaction``, ``_read_snapshot``,
``_lock_for_packing``) and ``get_many``.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..solve import Spectrum
from .matrix import SpectraMatrix
from .rows import StoredShape, plain_row

__all__ = ["MATRIX_COLUMNS", "QueryMixin"]

logger = logging.getLogger(__name__)

#: What the query matrix is read from, in :func:`~shapedna.store.rows.pack_rows`' order.
MATRIX_COLUMNS = "id, k, eigenvalues, boundary, has_boundary, n_components, dim, measure"


class QueryMixin:
    """Query matrix, snapshot and queries of a :class:`~shapedna.store.base.BaseStore` (see the module docstring)."""

    location: str
    readonly: bool
    _has_packed: bool
    _damaged_snapshot: bool
    _cache: tuple[Any, SpectraMatrix] | None

    def _packed_chunks(self) -> list[tuple]:
        """Inside :meth:`_read_snapshot`: the rows of ``packed`` (:data:`~.snapshot.PACKED_COLUMNS`), by first id."""
        from .snapshot import PACKED_COLUMNS

        return self._rows(f"SELECT {', '.join(PACKED_COLUMNS)} FROM packed ORDER BY first_id")

    # -- the query snapshot (see :mod:`.snapshot`) ----------------------------
    def _unpack(self) -> None:
        """Inside a write transaction that changed or deleted rows: empty the snapshot (the next pack rebuilds it)."""
        if self._has_packed:
            self._sql("DELETE FROM packed", doing="writing")
            self._sql("DELETE FROM meta WHERE key = 'packed_upto'", doing="writing")

    def _packed_upto(self) -> int | None:
        """The last id folded into the snapshot (0: none); ``None`` if the mark is damaged."""
        rows = self._rows("SELECT value FROM meta WHERE key = 'packed_upto'")
        try:
            return int(rows[0][0]) if rows else 0
        except (TypeError, ValueError):
            return None

    def pack(self, *, minimum: int = 4096) -> int:
        """Fold the rows added since the last pack into the query snapshot, if there are at least ``minimum``.

        Returns how many rows were folded in.  ``db add`` calls it at the end of a
        batch; until then a new row is read one by one (cheap for a few thousand).
        """
        if self.readonly or not self._has_packed:
            return 0
        from .snapshot import PACKED_COLUMNS, encode_chunks

        def enough() -> bool:
            upto = self._packed_upto()
            return int(self._rows("SELECT COUNT(*) FROM spectra WHERE id > ?", (upto,))[0][0]) >= max(minimum, 1)

        if self._damaged_snapshot or self._packed_upto() is None:  # damaged: rebuilt from the rows
            with self._transaction():
                self._unpack()
            self._damaged_snapshot = False
        if not enough():  # counted without the lock, which would make every writer wait
            return 0
        with self._transaction():
            self._lock_for_packing()
            if not enough():  # counted again under the lock
                return 0
            upto = self._packed_upto()
            rows = [
                plain_row(r)
                for r in self._rows(f"SELECT {MATRIX_COLUMNS} FROM spectra WHERE id > ? ORDER BY id", (upto,))
            ]
            marks = ", ".join("?" for _ in PACKED_COLUMNS)
            for chunk in encode_chunks(rows, self.location):
                self._sql(f"INSERT INTO packed ({', '.join(PACKED_COLUMNS)}) VALUES ({marks})", chunk, doing="writing")
            self._sql(
                "INSERT INTO meta (key, value) VALUES ('packed_upto', ?) ON CONFLICT (key) DO UPDATE SET value = ?",
                (str(rows[-1][0]), str(rows[-1][0])),
                doing="writing",
            )
        logger.info("store %s: %d rows folded into the query snapshot", self.location, len(rows))
        return len(rows)

    def _matrix_groups(self) -> list[tuple[np.ndarray, ...]]:
        """The query matrix's groups: the snapshot's chunks and the rows added after it, read consistently."""
        from .rows import pack_rows
        from .snapshot import decode_chunk

        if not self._has_packed:
            return pack_rows(self._rows(f"SELECT {MATRIX_COLUMNS} FROM spectra ORDER BY id"), self.location)
        with self._read_snapshot():
            upto = self._packed_upto()
            groups = [decode_chunk(plain_row(c)) for c in self._packed_chunks()] if upto is not None else [None]
            if any(g is None for g in groups):  # a damaged snapshot: the rows themselves
                logger.warning(
                    "store %s: the query snapshot is damaged; reading the rows (the next `db add` rebuilds it)",
                    self.location,
                )
                self._damaged_snapshot = True
                upto, groups = 0, []
            tail = self._rows(f"SELECT {MATRIX_COLUMNS} FROM spectra WHERE id > ? ORDER BY id", (upto,))
        return [*groups, *pack_rows([plain_row(r) for r in tail], self.location)]  # groups of equal k may repeat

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
        from ..fingerprint import fingerprint

        matrix = self._matrix()
        if normalization != "spectral-area":
            return matrix.fingerprints(n, normalization=normalization, reweight=reweight, problem=problem)
        ids, _ = matrix.fingerprints(n, normalization="none", reweight=False, problem=problem)
        spectra = (s.spectrum for s in self.get_many([int(i) for i in ids]))  # a heat-trace fit per spectrum
        vals = [fingerprint(x, normalization=normalization, n=n, reweight=reweight).values for x in spectra]
        return ids, np.array(vals).reshape(len(ids), n)

    def _generation(self) -> Any:
        """The store's write counter (``meta``), read at the start of every query."""
        rows = self._rows("SELECT value FROM meta WHERE key = 'generation'")
        return int(rows[0][0]) if rows else 0

    def _matrix(self) -> SpectraMatrix:
        """Every stored spectrum as per-k matrices, read once and kept until a write (from any process) bumps
        the ``generation`` counter in ``meta``."""
        generation = self._generation()
        if self._cache is None or self._cache[0] != generation:
            self._cache = None  # free the old matrices before reading the new ones
            matrix = SpectraMatrix(self._matrix_groups())
            self._cache = (generation, matrix)
            logger.info("store %s: %d spectra read into the query matrix", self.location, matrix.n_rows)
        return self._cache[1]

    def min_nonzero_count(self, problem: tuple[int, bool] | None = None) -> int:
        """The fewest non-zero eigenvalues a stored spectrum (of kind ``problem``) has; 0 if there is none."""
        return self._matrix().min_nonzero_count(problem)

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
        """The ``top`` stored shapes nearest to ``spectrum``, nearest first (ties by id).

        Only spectra of the same problem are ranked (dimension; Dirichlet with
        a boundary or not).  They and the query are fingerprinted alike (``n``
        values; default: as many as the query and the shortest of them have).
        Euclidean distances (every normalization but ``"spectral-area"``) take the
        fast path of :meth:`SpectraMatrix.nearest`: fingerprints prepared once per
        setting, one vectorized scan, the candidates recomputed in float64; other
        distances are computed for every row.  Only the ``top`` hits are read back
        as :class:`StoredShape`.
        """
        from ..fingerprint import distance_matrix, fingerprint

        matrix = self._matrix()
        if matrix.n_rows == 0:
            return []
        n = n or min(spectrum.n_nonzero, matrix.min_nonzero_count(spectrum.problem))
        if n < 1:  # nothing of the same problem stored
            return []
        q = fingerprint(spectrum, normalization=normalization, n=n, reweight=reweight).values
        if method == "euclidean" and normalization != "spectral-area":
            ids, d = matrix.nearest(q, top, normalization=normalization, reweight=reweight, problem=spectrum.problem)
        else:
            ids, mat = self.fingerprint_matrix(
                n, normalization=normalization, reweight=reweight, problem=spectrum.problem
            )
            if len(ids) == 0:
                return []
            dist = distance_matrix(q[None], mat, method=method)[0]
            best = np.lexsort((ids, dist))[:top]
            ids, d = ids[best], dist[best]
        return [(float(x), row) for x, row in zip(d, self.get_many([int(i) for i in ids]), strict=True)]
