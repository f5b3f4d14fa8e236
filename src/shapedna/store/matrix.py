"""The query fast path of every store backend: the stored spectra as in-memory matrices, scanned in one step.

A store loads its rows once per connection into a :class:`SpectraMatrix` (per
k: ids, zero-mode counts, Dirichlet flags, dims, measures and the float64
eigenvalue matrix; see :func:`shapedna.store.rows.pack_rows`) and keeps it until
another writer changes the store.  Fingerprints are derived from it, and for the
Euclidean distance each fingerprint setting (n, normalization, reweighting,
problem kind) is prepared once and kept: the fingerprints centred on their mean
and rounded to float32, with their squared norms in float64.  A query is then one
float32 matrix–vector product over all rows; a rigorous bound on its rounding
error selects every row that can be among the ``top`` nearest, and their
distances are recomputed in float64 from the exact eigenvalues.  The result is
the one a float64 brute-force scan gives (same ids, distances to rounding), at
half the memory traffic, whatever the backend (SQLite, PostgreSQL).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..solve.spectrum import ProblemKind

__all__ = ["SpectraMatrix"]

#: Prepared fingerprint settings kept per matrix (each costs 4 bytes × rows × n).
_KEPT_SETTINGS = 3
#: Unit roundoff of float32.
_U32 = 2.0**-24


@dataclass(frozen=True)
class _Prepared:
    """One fingerprint setting, ready to scan: ``ids``, where each row comes from, centred float32 values."""

    ids: np.ndarray  # (m,) int64
    group: np.ndarray  # (m,) index of the k group of each row
    row: np.ndarray  # (m,) row inside its group
    mean: np.ndarray  # (n,) float64
    centred: np.ndarray  # (m, n) float32, C-contiguous
    norms2: np.ndarray  # (m,) float64: squared norms of the centred float64 rows
    norms: np.ndarray  # (m,) their square roots
    norms2_eps: np.ndarray  # (m,) 1e-12 norms2 (the float64 rounding term of the bound)
    wild: np.ndarray  # (m,) rows with values float32 cannot scan (non-finite, or above 1e12): always candidates


class SpectraMatrix:
    """Every stored spectrum of one store snapshot, grouped by k (see :func:`~shapedna.store.rows.pack_rows`).

    Parameters
    ----------
    groups : list of tuples
        Per k: ``(ids, zeros, dirichlet, dims, measures, eigenvalues)``.
    """

    def __init__(self, groups: list[tuple[np.ndarray, ...]]) -> None:
        self.groups = groups
        self._prepared: OrderedDict[tuple, _Prepared] = OrderedDict()
        self._masks: dict[tuple, np.ndarray] = {}

    @property
    def n_rows(self) -> int:
        """Number of stored spectra."""
        return sum(len(g[0]) for g in self.groups)

    @property
    def nbytes(self) -> int:
        """Bytes held: the eigenvalue matrices and every prepared fingerprint setting."""
        raw = sum(sum(a.nbytes for a in g) for g in self.groups)
        return raw + sum(p.centred.nbytes + 3 * p.norms2.nbytes + 3 * p.ids.nbytes for p in self._prepared.values())

    def min_nonzero_count(self, problem: ProblemKind | None) -> int:
        """The fewest non-zero eigenvalues a spectrum (of kind ``problem``) has; 0 if there is none."""
        counts = [
            (lam.shape[1] - zeros)[_of_problem(dims, dirichlet, problem)]
            for _, zeros, dirichlet, dims, _, lam in self.groups
        ]
        counts = [c for c in counts if len(c)]
        return int(min(c.min() for c in counts)) if counts else 0

    def _comparable(self, g: int) -> np.ndarray:
        """Mask of the rows of group ``g`` that can be fingerprinted: zero modes zero, the rest positive and finite.

        A row whose stored spectrum missed zero modes (a multi-component mesh solved
        without them) or holds non-finite values is left out of every query, and
        named by :meth:`uncomparable`.
        """
        from ..fingerprint.normalize import ZERO_TOLERANCE

        key = ("comparable", g)
        if key not in self._masks:
            _, zeros, _, _, _, lam = self.groups[g]
            k = lam.shape[1]
            ok = np.zeros(len(zeros), dtype=bool)
            with np.errstate(invalid="ignore", over="ignore"):
                finite = np.isfinite(lam.sum(axis=1))
                present = np.flatnonzero(np.bincount(zeros, minlength=1))
                for z in present:  # usually one value: slices, no gather
                    if z >= k:
                        continue
                    rows = slice(None) if len(present) == 1 else np.flatnonzero(zeros == z)
                    part = lam[rows]
                    first = part[:, z]  # ascending rows: the first kept value positive means all are
                    good = finite[rows] & (first > 0)
                    if z:
                        good &= np.abs(part[:, :z]).max(axis=1) <= ZERO_TOLERANCE * first
                    ok[rows] = good
            self._masks[key] = ok
        return self._masks[key]

    def uncomparable(self, problem: ProblemKind | None) -> np.ndarray:
        """Ids of the stored spectra of kind ``problem`` that no query can use (see :meth:`_comparable`)."""
        key = ("uncomparable", problem)
        if key not in self._masks:
            bad = [g[0][_of_problem(g[3], g[2], problem) & ~self._comparable(i)] for i, g in enumerate(self.groups)]
            self._masks[key] = np.sort(np.concatenate(bad)) if bad else np.zeros(0, dtype=np.int64)
        return self._masks[key]

    def nonzero_counts(self, problem: ProblemKind | None) -> np.ndarray:
        """The distinct non-zero eigenvalue counts of the comparable spectra of kind ``problem``, ascending."""
        key = ("counts", problem)
        if key not in self._masks:
            counts = [
                lam.shape[1]
                - np.flatnonzero(np.bincount(zeros[_of_problem(dims, dirichlet, problem) & self._comparable(g)]))
                for g, (_, zeros, dirichlet, dims, _, lam) in enumerate(self.groups)
            ]
            self._masks[key] = np.unique(np.concatenate(counts)) if counts else np.zeros(0, dtype=np.int64)
        return self._masks[key]

    def _selected(self, n: int, problem: ProblemKind | None, count: int | None = None) -> list[tuple[int, np.ndarray]]:
        """``(group index, row indices)`` of the comparable spectra of kind ``problem`` with at least ``n``
        non-zero values (exactly ``count``, when given)."""
        out = []
        for g, (_, zeros, dirichlet, dims, _, lam) in enumerate(self.groups):
            has = lam.shape[1] - zeros
            enough = (has == count) if count is not None else (has >= n)
            rows = np.flatnonzero(_of_problem(dims, dirichlet, problem) & enough & self._comparable(g))
            if len(rows):
                out.append((g, rows))
        return out

    def _normalized(
        self, g: int, rows: np.ndarray, n: int, normalization: str, reweight: bool, log: bool = False
    ) -> np.ndarray:
        """The float64 fingerprints of rows ``rows`` of group ``g`` (:func:`shapedna.fingerprint.normalized_rows`),
        or their logarithms."""
        from ..fingerprint import normalized_rows

        _, zeros, _, dims, measures, lam = self.groups[g]
        if len(rows) and rows[-1] - rows[0] + 1 == len(rows):  # consecutive rows (the usual case): views, no gather
            rows = slice(int(rows[0]), int(rows[-1]) + 1)
        values, _ = normalized_rows(
            lam[rows],
            zeros[rows],
            n,
            normalization=normalization,
            reweight=reweight,
            measure=measures[rows],
            dim=dims[rows],
        )
        return np.log(values, out=values) if log else values  # in place: values is a fresh array

    def fingerprints(
        self,
        n: int,
        *,
        normalization: str,
        reweight: bool,
        problem: ProblemKind | None,
        count: int | None = None,
        log: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids (ascending) and float64 fingerprints ``(m, n)`` of the spectra of kind ``problem`` with ≥ n values.

        Every normalization but ``"spectral-area"`` (which needs each whole spectrum: the store does it).
        """
        ids, mats = [], []
        for g, rows in self._selected(n, problem, count):
            ids.append(self.groups[g][0][rows])
            mats.append(self._normalized(g, rows, n, normalization, reweight, log))
        if not mats:
            return np.zeros(0, dtype=np.int64), np.zeros((0, n))
        ids_all, mat = np.concatenate(ids), np.vstack(mats)
        order = np.argsort(ids_all, kind="stable")
        return ids_all[order], mat[order]

    def _prepare(
        self,
        n: int,
        normalization: str,
        reweight: bool,
        problem: ProblemKind | None,
        count: int | None = None,
        log: bool = False,
    ) -> _Prepared:
        """The scan structure of one setting, built once and kept (the least recently used are dropped)."""
        key = (n, normalization, reweight, problem, count, log)
        if key in self._prepared:
            self._prepared.move_to_end(key)
            return self._prepared[key]
        selected = self._selected(n, problem, count)
        m = sum(len(rows) for _, rows in selected)
        group = np.concatenate(
            [np.full(len(rows), g, dtype=np.int32) for g, rows in selected] or [np.zeros(0, np.int32)]
        )
        row = np.concatenate([rows for _, rows in selected] or [np.zeros(0, np.intp)])
        ids = np.concatenate([self.groups[g][0][rows] for g, rows in selected] or [np.zeros(0, np.int64)])
        centred = np.empty((m, n), dtype=np.float32)
        norms2 = np.empty(m)
        wild = np.zeros(m, dtype=bool)
        # the centre: the mean of a sample of the rows (any centre is exact — the error bound uses the
        # centred norms —; one near the data keeps those norms, and so the candidates, small)
        mean = np.zeros(n)
        sample = [(g, rows[:: max(1, m // 4096)]) for g, rows in selected]
        values = [self._normalized(g, r, n, normalization, reweight, log) for g, r in sample if len(r)]
        if values:
            tame = np.vstack(values)
            tame = tame[~_wild(np.einsum("ij,ij->i", tame, tame))]
            if len(tame):
                mean = tame.mean(axis=0)
        at = 0
        for g, rows in selected:
            for lo in range(0, len(rows), 16384):
                part = rows[lo : lo + 16384]
                block = self._normalized(g, part, n, normalization, reweight, log)
                block -= mean
                sq = np.einsum("ij,ij->i", block, block)
                bad = _wild(sq)
                if bad.any():
                    block[bad], sq[bad] = 0.0, 0.0  # outside float32's range: always recomputed in float64
                wild[at : at + len(part)] = bad
                centred[at : at + len(part)] = block
                norms2[at : at + len(part)] = sq
                at += len(part)
        prepared = _Prepared(
            ids, group, row, mean, centred, norms2, np.sqrt(norms2), 1e-12 * norms2, np.flatnonzero(wild)
        )
        self._prepared[key] = prepared
        while len(self._prepared) > _KEPT_SETTINGS:
            self._prepared.popitem(last=False)
        return prepared

    def nearest(
        self,
        query: np.ndarray,
        top: int,
        *,
        normalization: str,
        reweight: bool,
        problem: ProblemKind | None,
        count: int | None = None,
        log: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids and Euclidean distances of the ``top`` spectra nearest to the fingerprint ``query``, nearest first.

        With ``count``, only the spectra with exactly that many non-zero values; with
        ``log``, the rows' fingerprints are the logarithms (``query`` must be too).

        Ties are broken by id.  The float32 scan only selects candidates: any row
        whose distance could, within the scan's rounding error, be among the ``top``
        smallest is recomputed in float64, so the ranking is that of an exact scan.
        """
        q = np.asarray(query, dtype=np.float64)
        n = len(q)
        p = self._prepare(n, normalization, reweight, problem, count, log)
        m = len(p.ids)
        if m == 0 or top < 1:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        qc = q - p.mean
        with np.errstate(over="ignore"):
            q_wild = bool(_wild(np.array([qc @ qc]))[0])
        if q_wild:  # a query float32 cannot scan: every row in float64
            candidates = np.arange(m)
        else:
            qn2 = float(qc @ qc)
            d2 = np.multiply(p.centred @ qc.astype(np.float32), -2.0, dtype=np.float64)
            d2 += p.norms2
            d2 += qn2
            # |computed dot − exact dot| ≤ (n + 4) u32 ‖c‖‖q‖ (inputs rounded to float32, any summation order);
            # the float64 terms add at most 1e-12 (‖c‖² + ‖q‖²) ≤ 1e-12 (‖c‖ + ‖q‖)²
            bound = np.multiply(p.norms, 2.0 * (n + 4) * _U32 * np.sqrt(qn2) + 2e-12 * np.sqrt(qn2))
            bound += p.norms2_eps
            bound += 1e-12 * qn2
            d2[p.wild], bound[p.wild] = 0.0, np.inf
            if top < m:
                high = d2 + bound
                high.partition(top - 1)
                upper = high[top - 1]  # the top-th true squared distance is at most this
                del high
                np.subtract(d2, bound, out=bound)  # the lowest each squared distance can be
                candidates = np.flatnonzero(bound <= upper)
            else:
                candidates = np.arange(m)
        exact = self._exact(p, candidates, q, n, normalization, reweight, log)
        order = np.lexsort((p.ids[candidates], exact))[:top]
        return p.ids[candidates[order]], exact[order]

    def _exact(
        self,
        p: _Prepared,
        candidates: np.ndarray,
        q: np.ndarray,
        n: int,
        normalization: str,
        reweight: bool,
        log: bool = False,
    ) -> np.ndarray:
        """Float64 Euclidean distances of the rows ``candidates`` to ``q``, from the exact eigenvalues."""
        out = np.empty(len(candidates))
        groups = p.group[candidates]
        for g in np.unique(groups):
            at = np.flatnonzero(groups == g)
            values = self._normalized(int(g), p.row[candidates[at]], n, normalization, reweight, log)
            with np.errstate(over="ignore", invalid="ignore"):  # a wild row's distance may be inf
                out[at] = np.sqrt(((values - q) ** 2).sum(axis=1))
        return out


def _wild(norms2: np.ndarray) -> np.ndarray:
    """Rows (given by their squared norms) that a float32 scan cannot hold: a non-finite value, or a norm beyond
    1e12 (products beyond float32's range)."""
    with np.errstate(invalid="ignore"):
        return ~(norms2 <= 1e24)


def _of_problem(dims: np.ndarray, dirichlet: np.ndarray, problem: ProblemKind | None) -> np.ndarray:
    """Mask of the spectra of kind ``problem`` (all if None), see :attr:`Spectrum.problem`."""
    if problem is None:
        return np.ones(len(dims), dtype=bool)
    return (dims == problem[0]) & (dirichlet == problem[1])
