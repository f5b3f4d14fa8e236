"""The query snapshot: the columns the query matrix needs, packed into a few large rows (table ``packed``).

Reading a million spectra row by row costs seconds in any database driver (a
Python object per value); the same data in chunks of up to 65,536 rows — ids,
flags, dimensions, measures and the eigenvalue matrix of one k as a blob each —
reads in a fraction of that.  The chunks hold exactly the rows with
``id ≤ meta.packed_upto``; rows added later are read one by one until a writer
folds them in (:meth:`~shapedna.store.base.BaseStore.pack`, at the end of a
``db add``).  Any other change of the stored spectra (a removal, a row replaced in
place) empties the snapshot in the same transaction, so it can never disagree
with the rows; the next pack rebuilds it.
"""

from __future__ import annotations

import numpy as np

from ..solve.spectrum import problem_kind
from .rows import eigenvalue_array

__all__ = ["CHUNK_ROWS", "PACKED_COLUMNS", "decode_chunk", "encode_chunks"]

#: Rows per chunk at most.
CHUNK_ROWS = 65536
#: The columns of ``packed`` that a chunk fills, in :func:`encode_chunks`' order.
PACKED_COLUMNS = ("k", "n", "first_id", "last_id", "ids", "flags", "n_components", "dims", "measures", "eigenvalues")


def encode_chunks(rows: list[tuple], location: str) -> list[tuple]:
    """Chunks (values of :data:`PACKED_COLUMNS`) of rows ``(id, k, eigenvalues, boundary, has_boundary,
    n_components, dim, measure)`` given in id order; a damaged row is a :class:`StoreError` naming it."""
    by_k: dict[int, list[tuple]] = {}
    for r in rows:
        eigenvalue_array(r[2], int(r[1]), int(r[0]), location)  # checks the blob's size
        by_k.setdefault(int(r[1]), []).append(r)
    chunks = []
    for k, group in sorted(by_k.items()):
        for at in range(0, len(group), CHUNK_ROWS):
            part = group[at : at + CHUNK_ROWS]
            ids = np.array([r[0] for r in part], dtype="<i8")
            flags = np.array([(r[3] == "dirichlet") | (2 * bool(r[4])) for r in part], dtype="u1")
            chunks.append(
                (
                    k,
                    len(part),
                    int(ids[0]),
                    int(ids[-1]),
                    ids.tobytes(),
                    flags.tobytes(),
                    np.array([r[5] for r in part], dtype="<i4").tobytes(),
                    np.array([r[6] for r in part], dtype="<i4").tobytes(),
                    np.array([r[7] for r in part], dtype="<f8").tobytes(),
                    b"".join(r[2] for r in part),
                )
            )
    return chunks


def _finite_and_ascending(lam: np.ndarray, rows: int = 8192) -> bool:
    """Every eigenvalue finite and every row ascending (to 1e-9 of its largest), a block of rows at a time.

    Blocks keep the temporaries in the cache instead of one (n, k) float array of the whole chunk.
    """
    for lo in range(0, len(lam), rows):
        part = lam[lo : lo + rows]
        if not np.isfinite(part).all():
            return False
        if not np.all(np.diff(part, axis=1) >= -1e-9 * np.abs(part).max(axis=1, keepdims=True)):
            return False
    return True


def decode_chunk(chunk: tuple) -> tuple[np.ndarray, ...] | None:
    """The query-matrix group ``(ids, zeros, dirichlet, dims, measures, eigenvalues)`` of one chunk;
    ``None`` if it is damaged (then the rows are read instead).

    Damaged: a blob that is not bytes or not of the size the row count says, ids that are not the
    increasing run from ``first_id`` to ``last_id``, dimensions other than 2 and 3, measures that are
    not positive, eigenvalues that are not finite or not ascending (every stored spectrum is sorted).
    """
    k, n, first_id, last_id, ids, flags, n_components, dims, measures, eigenvalues = chunk
    blobs = (ids, flags, n_components, dims, measures, eigenvalues)
    if not all(isinstance(b, bytes) for b in blobs) or not all(isinstance(x, int) for x in (k, n, first_id, last_id)):
        return None
    if tuple(len(b) for b in blobs) != (8 * n, n, 4 * n, 4 * n, 8 * n, 8 * n * k) or n < 1 or k < 1:
        return None
    id_values = np.frombuffer(ids, dtype="<i8").astype(np.int64)
    dim_values = np.frombuffer(dims, dtype="<i4").astype(np.int64)
    measure_values = np.frombuffer(measures, dtype="<f8").astype(np.float64)
    lam = np.frombuffer(eigenvalues, dtype="<f8").reshape(n, k)
    if not (
        id_values[0] == first_id
        and id_values[-1] == last_id
        and np.all(np.diff(id_values) > 0)
        and np.all((dim_values == 2) | (dim_values == 3))
        and np.all(measure_values > 0)
        and _finite_and_ascending(lam)
    ):
        return None
    flag = np.frombuffer(flags, dtype="u1")
    boundary = np.where(flag & 1, "dirichlet", "neumann")
    dirichlet, zeros = problem_kind(boundary, (flag & 2) > 0, np.frombuffer(n_components, dtype="<i4"))
    return (
        id_values,
        np.asarray(zeros, dtype=np.int64),
        np.asarray(dirichlet, dtype=bool),
        dim_values,
        measure_values,
        lam,
    )
