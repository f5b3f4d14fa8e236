"""A 2-D map of a stored collection: classical MDS of the fingerprint distances, or PCA when it is large.

Classical MDS of Euclidean distances between vectors equals PCA of those vectors (both diagonalize the
same centred Gram matrix).  The default distance, log-RMS, is the Euclidean distance of the
log-fingerprints divided by √n, so for a collection whose spectra all have the same length the two
maps coincide (up to the axes' signs, fixed here the same way).  Up to :data:`EXACT_LIMIT` shapes the
map is classical MDS of the pairwise distances, each pair on its own common length (what ``db query``
ranks on); above it, PCA of the log-fingerprints at one common length, linear in the collection's
size.  ``shapedna db mds`` and the web service's map both call :func:`collection_map`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..fingerprint.decision import DEFAULT_NORMALIZATION
from ..fingerprint.mds import classical_mds
from ..solve.spectrum import ProblemKind

if TYPE_CHECKING:
    from .base import BaseStore

__all__ = ["EXACT_LIMIT", "CollectionMap", "collection_map", "pca_map"]

logger = logging.getLogger(__name__)

#: Up to this many shapes the map is classical MDS of the pairwise distances (an m × m matrix).
EXACT_LIMIT = 2000


@dataclass(frozen=True)
class CollectionMap:
    """Coordinates of stored shapes in the plane.

    Attributes
    ----------
    ids : (m,) int array
        Store ids, ascending.
    coords : (m, 2) array
    explained : float
        Fraction of the variance the two axes carry.
    method : str
        ``"classical MDS"`` or ``"PCA"``.
    problem : ProblemKind
        The kind of spectra mapped (other kinds are not comparable and left out).
    length : int or None
        PCA: the common number of values each fingerprint was cut to (shapes with fewer are left out).
    distances : (m, m) array or None
        Classical MDS: the distance matrix it embedded.
    """

    ids: np.ndarray
    coords: np.ndarray
    explained: float
    method: str
    problem: ProblemKind
    length: int | None = None
    distances: np.ndarray | None = None


def _signs(coords: np.ndarray) -> np.ndarray:
    """Each axis turned so that its largest |coordinate| is positive (the convention of ``classical_mds``)."""
    if len(coords) == 0:
        return coords
    pick = np.argmax(np.abs(coords), axis=0)
    flip = np.sign(coords[pick, np.arange(coords.shape[1])])
    return coords * np.where(flip == 0, 1.0, flip)


def pca_map(vectors: np.ndarray, dim: int = 2) -> tuple[np.ndarray, float]:
    """Principal coordinates of the rows of ``vectors`` (centred), and the fraction of variance they carry.

    Equal to :func:`~shapedna.fingerprint.classical_mds` of the rows' Euclidean distances, in
    O(m n²) time and O(m n) memory instead of O(m²).
    """
    x = np.asarray(vectors, dtype=np.float64)
    x = x - x.mean(axis=0)
    w, v = np.linalg.eigh(x.T @ x)
    order = np.argsort(w)[::-1]
    w, v = np.maximum(w[order], 0.0), v[:, order]
    coords = x @ v[:, :dim]
    if coords.shape[1] < dim:
        coords = np.hstack([coords, np.zeros((len(x), dim - coords.shape[1]))])
    total = float(w.sum())
    return _signs(coords), (float(w[:dim].sum()) / total if total > 0 else 1.0)


def collection_map(
    store: BaseStore,
    *,
    problem: ProblemKind | None = None,
    normalization: str = DEFAULT_NORMALIZATION,
    n: int | None = None,
    distance: str = "log-rms",
    reweight: bool = False,
    exact_limit: float = EXACT_LIMIT,
) -> CollectionMap:
    """The map of every comparable stored spectrum of kind ``problem`` (default: the commonest kind).

    ``distance`` is any of :data:`shapedna.fingerprint.DISTANCES`; above ``exact_limit`` shapes and for
    ``"log-rms"`` or ``"euclidean"`` (the distances PCA reproduces) the map is PCA, otherwise classical MDS.

    Raises
    ------
    ValueError
        The store holds no comparable spectrum.
    """
    kinds = [problem] if problem is not None else [ProblemKind(d, b) for d in (2, 3) for b in (False, True)]
    sizes = {kind: store.count_sizes(kind) for kind in kinds}
    problem = max(kinds, key=lambda kind: sum(sizes[kind].values()))  # the commonest kind (first on a tie)
    m = sum(sizes[problem].values())
    if m == 0:
        raise ValueError(f"store {store.location} holds no comparable spectrum to map; add shapes with `db add`")
    if m <= exact_limit or distance not in ("log-rms", "euclidean"):
        ids, d = store.pairwise_distances(
            problem=problem, normalization=normalization, n=n, method=distance, reweight=reweight
        )
        coords, explained = classical_mds(d)
        return CollectionMap(ids, coords, explained, "classical MDS", problem, distances=d)
    # PCA at the longest length that at least 95 % of the shapes have (the others are left out, and said so)
    length = max(c for c in sizes[problem] if sum(v for k, v in sizes[problem].items() if k >= c) >= 0.95 * m)
    if n is not None:
        length = min(length, int(n))
    ids, f = store.fingerprint_matrix(length, normalization=normalization, reweight=reweight, problem=problem)
    left = m - len(ids)
    if left:
        logger.warning("map of %s: %d shapes with fewer than %d values left out", store.location, left, length)
    coords, explained = pca_map(np.log(f) / np.sqrt(length) if distance == "log-rms" else f)
    order = np.argsort(ids)
    return CollectionMap(np.asarray(ids)[order], coords[order], explained, "PCA", problem, length)
