"""Welding coincident vertices: the reading of a mesh file that its author meant.

Mesh files often repeat a vertex: STL has no shared vertices at all (meshio merges
the exact copies), exports of patched models keep a seam's vertices twice, a
shuffled file keeps a stray copy.  Left apart, the copies cut the surface along
them, and the spectrum is the cut surface's: a zero eigenvalue for every piece
cut loose, lower eigenvalues for a slit (``oblong-shuffled.off`` of CGAL's data,
2 copies: λ1 −38 %).  So reading welds vertices whose coordinates agree to within
:data:`WELD_TOLERANCE` of the bounding-box diagonal, says so (a note in the
mesh's ``notes`` and a logged warning), and keeps the cut when asked
(``weld=False``, CLI ``--no-weld``).

Welding renumbers the cells only: the points stay as read (a welded-away copy is
an unused vertex, which carries no degree of freedom), so vertex ``i`` of the
file is vertex ``i`` of the mesh.
"""

from __future__ import annotations

import logging

import numpy as np

from .topology import coincident_labels

__all__ = ["WELD_NOTE_PREFIX", "WELD_TOLERANCE", "weld_cells", "welded_cells"]

logger = logging.getLogger(__name__)

#: Vertices closer than this times the bounding-box diagonal of the used vertices are one vertex.
WELD_TOLERANCE = 1e-12

#: How the note on a welded mesh begins (the non-manifold error looks for it to say so).
WELD_NOTE_PREFIX = "welded "


def weld_cells(points: np.ndarray, cells: np.ndarray, *, tolerance: float = WELD_TOLERANCE) -> tuple[np.ndarray, int]:
    """``cells`` with every vertex replaced by the lowest-numbered vertex at the same place.

    Parameters
    ----------
    points : (n, 3) float array
    cells : (m, k) int array
        Vertex indices, all in ``range(n)``.
    tolerance : float
        Relative to the bounding-box diagonal of the vertices the cells use.

    Returns
    -------
    cells : (m, k) int array
        The welded cells (``cells`` itself when nothing was welded).
    n_welded : int
        Number of used vertices replaced by a coincident one.

    Notes
    -----
    Non-finite coordinates and meshes of zero extent are left alone: the mesh
    checks refuse them with their own message.
    """
    used = np.flatnonzero(np.bincount(cells.ravel(), minlength=len(points)))
    if len(used) < 2:
        return cells, 0
    pts = points[used]
    with np.errstate(invalid="ignore", over="ignore"):
        pts = pts - pts.min(axis=0)
        diag = float(np.linalg.norm(pts.max(axis=0)))
    if not np.isfinite(diag) or diag == 0.0 or not _may_coincide(pts, tolerance * diag):
        return cells, 0
    labels = coincident_labels(pts, tol=tolerance * diag)
    if labels.max() + 1 == len(used):
        return cells, 0
    _, first = np.unique(labels, return_index=True)  # ``used`` is sorted: the first of a group is its lowest vertex
    target = used[first[labels]]
    mapping = np.arange(len(points), dtype=np.intp)
    mapping[used] = target
    return mapping[cells], int(np.count_nonzero(target != used))


def _may_coincide(pts: np.ndarray, tol: float) -> bool:
    """False if no two points are within ``tol``: a sort along one generic direction proves it for most meshes.

    Projections onto a unit vector are never farther apart than the points, so a pair
    within ``tol`` leaves two neighbours of the sorted projections within ``tol``.  The
    direction has irrational ratios, so the vertices of grids and CAD models (equal
    coordinates along the axes) do not tie along it.  This spares the k-d tree (and
    its import) for the meshes that have nothing to weld.
    """
    direction = np.sqrt(np.arange(1.0, pts.shape[1] + 1.0))
    proj = np.sort(pts @ (direction / np.linalg.norm(direction)))
    return bool(np.any(np.diff(proj) <= 2.0 * tol))


def welded_cells(points: np.ndarray, cells: np.ndarray, *, source: str = "") -> tuple[np.ndarray, tuple[str, ...]]:
    """:func:`weld_cells` with its report: the cells and the notes (a logged warning too) if anything was welded."""
    new, n_welded = weld_cells(points, cells)
    if not n_welded:
        return cells, ()
    what = "1 coincident vertex" if n_welded == 1 else f"{n_welded} coincident vertices"
    note = (
        f"{WELD_NOTE_PREFIX}{what} (each within {WELD_TOLERANCE:g} of the bounding-box diagonal of an earlier "
        "vertex); weld=False (command line: --no-weld) keeps them apart"
    )
    logger.warning("%s: %s", source or "mesh", note)
    return new, (note,)
