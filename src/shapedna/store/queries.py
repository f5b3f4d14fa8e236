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
from ..solve.spectrum import ProblemKind
from .matrix import SpectraMatrix
from .rows import StoredShape, plain, plain_row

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
        problem: ProblemKind | None = None,
        count: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids and fingerprints ``(m, n)`` of every comparable stored spectrum with at least ``n`` non-zero eigenvalues
        (exactly ``count``, when given).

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
            return matrix.fingerprints(n, normalization=normalization, reweight=reweight, problem=problem, count=count)
        ids, _ = matrix.fingerprints(n, normalization="none", reweight=False, problem=problem, count=count)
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

    def min_nonzero_count(self, problem: ProblemKind | None = None) -> int:
        """The fewest non-zero eigenvalues a stored spectrum (of kind ``problem``) has; 0 if there is none."""
        return self._matrix().min_nonzero_count(problem)

    def count_sizes(self, problem: ProblemKind) -> dict[int, int]:
        """How many comparable stored spectra of kind ``problem`` have each number of non-zero eigenvalues."""
        return {
            int(c): len(self.fingerprint_matrix(1, normalization="none", problem=problem, count=int(c))[0])
            for c in self._matrix().nonzero_counts(problem)
        }

    def uncomparable(self, problem: ProblemKind | None = None) -> list[int]:
        """Ids of the stored spectra (of kind ``problem``) that queries skip: missed zero modes, non-finite values."""
        return [int(i) for i in self._matrix().uncomparable(problem)]

    def _warn_uncomparable(self, problem: ProblemKind | None) -> None:
        bad = self.uncomparable(problem)
        if bad:
            shown = ", ".join(f"#{i}" for i in bad[:10]) + (f" and {len(bad) - 10} more" if len(bad) > 10 else "")
            logger.warning(
                "store %s: skipped %d stored spectra that cannot be compared (%s): their zero modes are not zero "
                "or their values not finite (recompute them, or `shapedna db remove` them)",
                self.location,
                len(bad),
                shown,
            )

    def query(
        self,
        spectrum: Spectrum,
        *,
        top: int = 5,
        normalization: str = "first",
        n: int | None = None,
        method: str = "log-rms",
        reweight: bool = False,
    ) -> list[tuple[float, StoredShape]]:
        """The ``top`` stored shapes nearest to ``spectrum``, nearest first (ties by id).

        Only spectra of the same problem are ranked (dimension; Dirichlet with
        a boundary or not).  Each pair is compared on its own common length
        (:func:`shapedna.fingerprint.compared_length`: ``n`` capped by what both
        have), so a short stored spectrum shortens only its own comparison; the
        default distance ``"log-rms"`` (RMS of the log-differences, comparable
        across lengths) makes those comparisons rankable together.  Stored
        spectra that cannot be compared (zero modes that are not zero,
        non-finite values) are skipped with a warning naming them.

        When the query spectrum has error estimates (``e_i = λ_i(P_p) − λ_i(P_{p+1})``), the
        nearest :data:`_RERANKED` by log-RMS are ranked again on the P_{p+1} values ``λ − e``
        of both sides (rows stored without estimates keep their distance): closer to the
        exact spectra, so a midpoint-subdivided copy (smaller error than its coarse original)
        ranks its original first; the distances returned are those.

        Euclidean and log-RMS distances (every normalization but
        ``"spectral-area"``) take the fast path of :meth:`SpectraMatrix.nearest`:
        fingerprints prepared once per setting, one vectorized scan, the
        candidates recomputed in float64; other distances are computed for every
        row.  Only the ``top`` hits are read back as :class:`StoredShape`.
        """
        from ..fingerprint import compared_length, distance_matrix, fingerprint

        matrix = self._matrix()
        if matrix.n_rows == 0 or spectrum.n_nonzero < 1:
            return []
        self._warn_uncomparable(spectrum.problem)
        own = compared_length(spectrum.n_nonzero, n=n)
        counts = matrix.nonzero_counts(spectrum.problem)
        # one comparison length per class of stored rows: those with at least `own` values, and each shorter count
        classes = [(own, None)] if np.any(counts >= own) else []
        classes += [(int(c), int(c)) for c in counts if c < own]
        log = method == "log-rms"
        rerank = log and spectrum.errors is not None and normalization != "spectral-area" and not reweight
        want = max(top, _RERANKED) if rerank else top
        found_ids, found_d = [], []
        for length, count in classes:
            q = fingerprint(spectrum, normalization=normalization, n=length, reweight=reweight).values
            fast = method in ("euclidean", "log-rms") and normalization != "spectral-area"
            if fast:
                ids, d = matrix.nearest(
                    np.log(q) if log else q,
                    want,
                    normalization=normalization,
                    reweight=reweight,
                    problem=spectrum.problem,
                    count=count,
                    log=log,
                )
                if log:
                    d = d / np.sqrt(length)
            else:
                ids, mat = self.fingerprint_matrix(
                    length, normalization=normalization, reweight=reweight, problem=spectrum.problem, count=count
                )
                if len(ids) == 0:
                    continue
                d = distance_matrix(q[None], mat, method=method)[0]
            found_ids.append(ids)
            found_d.append(d)
        if not found_ids:
            return []
        ids, d = np.concatenate(found_ids), np.concatenate(found_d)
        best = np.lexsort((ids, d))[:want]
        ids, d = ids[best], d[best]
        hits = [(float(x), row) for x, row in zip(d, self.get_many([int(i) for i in ids]), strict=True)]
        if rerank:  # the nearest again, by the better estimates of the exact values where both sides have them
            better = _corrected(spectrum)
            hits = sorted(
                ((_estimated_distance(better, row.spectrum, normalization, n, x), row) for x, row in hits),
                key=lambda h: (h[0], h[1].id),
            )[:top]
        return hits

    def unexcluded(
        self, spectrum: Spectrum, *, normalization: str = "first", n: int | None = None, tolerance: float
    ) -> np.ndarray:
        """Ids of the stored spectra of ``spectrum``'s kind that their error bounds cannot prove farther than τ.

        A stored shape is *excluded* when ``T − ρ_a − ρ_b > τ``: its computed distance ``T``
        (the RMS log-difference on the pair's common length, as :meth:`query` ranks) less both
        spectra's error reach (:func:`~shapedna.fingerprint.bounds.error_reach`, with the κ of each
        degree on geometry that is not smooth, the larger) — then the rule's ``T_low > τ``: it is proven
        different without being decided.
        A row without error estimates (or of unknown degree) is never excluded.  This is what lets
        ``identify`` say "no copy" about the rows it did not examine; it reads every row's estimates.
        """
        from ..fingerprint import compared_length, fingerprint
        from ..fingerprint.bounds import error_reach, has_error_bounds
        from ..fingerprint.reliability import safety_factor, smooth_geometry

        matrix = self._matrix()
        if matrix.n_rows == 0 or spectrum.n_nonzero < 1:
            return np.zeros(0, dtype=np.int64)
        own_errors = np.zeros(len(spectrum)) if spectrum.exact else spectrum.errors
        own_reach = error_reach(
            spectrum.eigenvalues,
            own_errors if has_error_bounds(spectrum) else None,
            spectrum.n_zero_modes,
            safety_factor(spectrum.degree, smooth_geometry(spectrum)),
        )
        own = compared_length(spectrum.n_nonzero, n=n)
        counts = matrix.nonzero_counts(spectrum.problem)
        classes = [(own, None)] if np.any(counts >= own) else []
        classes += [(int(c), int(c)) for c in counts if c < own]
        found_ids, found_d = [], []
        for length, count in classes:
            q = np.log(fingerprint(spectrum, normalization=normalization, n=length).values)
            ids, mat = self.fingerprint_matrix(
                length, normalization=normalization, problem=spectrum.problem, count=count
            )
            if len(ids):
                found_ids.append(ids)
                found_d.append(np.sqrt(np.mean(np.square(np.log(mat) - q), axis=1)))
        if not found_ids:
            return np.zeros(0, dtype=np.int64)
        ids, d = np.concatenate(found_ids), np.concatenate(found_d)
        reach = np.full(len(ids), np.inf)
        at = {int(i): j for j, i in enumerate(ids)}
        estimates = {  # the eigenvalues and zero modes are the query matrix's: only the estimates are read
            int(i): (int(degree), plain(blob))
            for i, degree, blob in self._rows("SELECT id, degree, errors FROM spectra WHERE errors IS NOT NULL")
        }
        for g_ids, zeros, _, _, _, lam in matrix.groups:
            k = lam.shape[1]
            rows = [j for j, i in enumerate(g_ids) if int(i) in at and _usable(estimates.get(int(i)), k)]
            if not rows:
                continue
            found = [estimates[int(g_ids[j])] for j in rows]
            e = np.frombuffer(b"".join(blob for _, blob in found), dtype="<f8").reshape(len(rows), k)
            kappa = np.array([safety_factor(degree) for degree, _ in found])  # κ of non-smooth geometry
            reach[[at[int(g_ids[j])] for j in rows]] = error_reach(lam[rows], e, zeros[rows], kappa)
        margin = 1e-9 * np.maximum(d, 1.0)  # the distance's rounding against the rule's own
        return np.sort(ids[~(d - own_reach - reach - margin > tolerance)])

    def pairwise_distances(
        self,
        *,
        problem: ProblemKind,
        normalization: str = "first",
        n: int | None = None,
        method: str = "log-rms",
        reweight: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids (ascending) and the distance matrix of every comparable stored spectrum of kind ``problem``.

        Each pair is compared on its own common length
        (:func:`shapedna.fingerprint.compared_length`), never on the store-wide
        shortest: the rows are taken by classes of equal non-zero count, and each
        pair of classes on the shorter one's length.
        """
        from ..fingerprint import compared_length, distance_matrix

        matrix = self._matrix()
        self._warn_uncomparable(problem)
        counts = [int(c) for c in matrix.nonzero_counts(problem)]
        members = {}
        for c in counts:
            ids, _ = self.fingerprint_matrix(1, normalization="none", problem=problem, count=c)
            members[c] = ids
        ids = np.sort(np.concatenate(list(members.values()))) if members else np.zeros(0, dtype=np.int64)
        at = {int(i): j for j, i in enumerate(ids)}
        d = np.zeros((len(ids), len(ids)))
        for a, ca in enumerate(counts):
            for cb in counts[a:]:
                length = compared_length(ca, cb, n=n)
                fa = self.fingerprint_matrix(
                    length, normalization=normalization, reweight=reweight, problem=problem, count=ca
                )[1]
                fb = self.fingerprint_matrix(
                    length, normalization=normalization, reweight=reweight, problem=problem, count=cb
                )[1]
                block = distance_matrix(fa, fb, method=method)
                ia = [at[int(i)] for i in members[ca]]
                ib = [at[int(i)] for i in members[cb]]
                d[np.ix_(ia, ib)] = block
                d[np.ix_(ib, ia)] = block.T
        np.fill_diagonal(d, 0.0)
        return ids, d


def _usable(estimate: tuple[int, Any] | None, k: int) -> bool:
    """A stored row's ``(degree, errors blob)`` that bounds something: a FEM degree and ``k`` float64 values."""
    return estimate is not None and estimate[0] > 0 and isinstance(estimate[1], bytes) and len(estimate[1]) == 8 * k


#: How many of the nearest by computed values :meth:`query` ranks again by the error-corrected values.
_RERANKED = 20


def _corrected(spectrum: Spectrum) -> Spectrum:
    """``spectrum`` with its P_{p+1} values ``λ − e`` (where they stay positive) in place of ``λ``."""
    import dataclasses

    lam, e = spectrum.eigenvalues, spectrum.errors
    return dataclasses.replace(spectrum, eigenvalues=np.where(lam > e, lam - e, lam))


def _estimated_distance(a: Spectrum, b: Spectrum, normalization: str, n: int | None, computed: float) -> float:
    """Log-RMS distance of ``a`` (already :func:`_corrected`) and ``b``'s ``λ − e``; ``computed`` if ``b`` has none."""
    from ..fingerprint import compared_length, fingerprint

    if b.errors is None:
        return computed
    length = compared_length(a.n_nonzero, b.n_nonzero, n=n)
    if length < 1:
        return computed
    try:
        fa, fb = (fingerprint(x, normalization=normalization, n=length).values for x in (a, _corrected(b)))
    except ValueError:  # a row whose corrected values cannot be normalized: its computed distance stands
        return computed
    return float(np.sqrt(np.mean(np.square(np.log(fa) - np.log(fb)))))
