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

The rule (``weld="manifold"``, the default)
-------------------------------------------
A weld is made only where it closes a crack.  Coincident vertices form groups (by
position alone); all groups are welded, and then every group whose merged vertex
ends on an edge of more than two triangles, on a collapsed triangle, or at a
vertex where several fans of triangles meet (a bow-tie) is taken apart again —
repeated until no weld leaves such a vertex (taking a group apart can leave its
neighbour on a seam pinched).  What is not welded is reported with its count.
A valid surface as read — closed or bounded, without non-manifold edges or
bow-ties — therefore stays valid: a surface that touches itself at a point or
along a curve keeps its sheets apart, while the two sides of a crack, whose
welds give edges of two triangles, are joined.  The decision uses positions and
the cells' topology only, so any numbering of the vertices and cells gives the
same mesh up to that numbering.  ``weld="all"`` welds every group (the rule
before 0.2: a surface touching itself is then refused as non-manifold or gets
bow-ties), ``weld=False``/``"none"`` keeps the file's cut.

STL files repeat every vertex and meshio merges the exact copies before this rule
can decide, so with ``"manifold"`` the bow-ties of a merged STL are taken apart
afterwards (:func:`split_bowties`), as the rule would have: sheets that touch at a
point are separate surfaces for the Laplace–Beltrami operator (a point carries no
H¹ coupling), and finite elements that keep them joined converge to that only
logarithmically — CGAL's ``pig.stl``, 17 sheets at 421 points, had error
estimates of 3 % at P3, against 0.004 % taken apart.
"""

from __future__ import annotations

import logging

import numpy as np

from .topology import coincident_labels, sorted_rows

__all__ = [
    "WELD_MODES",
    "WELD_NOTE_PREFIX",
    "WELD_TOLERANCE",
    "split_bowties",
    "weld_cells",
    "weld_mode",
    "welded_cells",
]

#: What ``weld`` may say: close cracks only (default), weld every coincident group, or none.
WELD_MODES = ("manifold", "all", "none")

logger = logging.getLogger(__name__)

#: Vertices closer than this times the bounding-box diagonal of the used vertices are one vertex.
WELD_TOLERANCE = 1e-12

#: How the note on a welded mesh begins (the non-manifold error looks for it to say so).
WELD_NOTE_PREFIX = "welded "


def weld_mode(weld: bool | str) -> str:
    """``"manifold"``, ``"all"`` or ``"none"`` from the ``weld`` argument (``True`` is ``"manifold"``)."""
    if weld is True:
        return "manifold"
    if weld is False or weld is None:
        return "none"
    if isinstance(weld, str) and weld in WELD_MODES:
        return weld
    raise ValueError(f"weld must be True, False or one of {', '.join(WELD_MODES)}; got {weld!r}")


def weld_cells(
    points: np.ndarray, cells: np.ndarray, *, tolerance: float = WELD_TOLERANCE, mode: str = "manifold"
) -> tuple[np.ndarray, int, int]:
    """``cells`` with coincident vertices replaced by the lowest-numbered vertex at the same place.

    Parameters
    ----------
    points : (n, 3) float array
    cells : (m, k) int array
        Vertex indices, all in ``range(n)``.
    tolerance : float
        Relative to the bounding-box diagonal of the vertices the cells use.
    mode : {"manifold", "all"}
        Weld only what keeps the mesh manifold (see the module docstring), or every group.

    Returns
    -------
    cells : (m, k) int array
        The welded cells (``cells`` itself when nothing was welded).
    n_welded : int
        Number of used vertices replaced by a coincident one.
    n_kept_apart : int
        Coincident vertices left apart because their weld would have made the mesh non-manifold.

    Notes
    -----
    Non-finite coordinates and meshes of zero extent are left alone: the mesh
    checks refuse them with their own message.
    """
    used = np.flatnonzero(np.bincount(cells.ravel(), minlength=len(points)))
    if len(used) < 2:
        return cells, 0, 0
    pts = points[used]
    with np.errstate(invalid="ignore", over="ignore"):
        pts = pts - pts.min(axis=0)
        diag = float(np.linalg.norm(pts.max(axis=0)))
    if not np.isfinite(diag) or diag == 0.0 or not _may_coincide(pts, tolerance * diag):
        return cells, 0, 0
    labels = coincident_labels(pts, tol=tolerance * diag)
    if labels.max() + 1 == len(used):
        return cells, 0, 0
    _, first = np.unique(labels, return_index=True)  # ``used`` is sorted: the first of a group is its lowest vertex
    target = used[first[labels]]  # the representative of every used vertex
    active = target != used
    moved = int(np.count_nonzero(active))
    mapping = np.arange(len(points), dtype=np.intp)
    if mode == "all":
        mapping[used] = target
        return mapping[cells], moved, 0
    rep = np.arange(len(points), dtype=np.intp)  # the vertex each vertex is welded to
    rep[used] = target
    while True:
        new = rep[cells]
        merged = np.zeros(len(points), dtype=bool)
        merged[rep[used[rep[used] != used]]] = True  # representatives of groups of two or more
        # what is decided at a merged vertex — its fans, its edges' cells, its collapsed cells — involves the
        # cells at it only: the rest of the mesh (all of it but a seam, usually) is not looked at again
        near = np.flatnonzero(merged[new].any(axis=1))
        bad = np.flatnonzero(_nonmanifold_vertices(len(points), new[near]) & merged)
        if not len(bad):
            break
        _split(rep, cells[near], new[near], bad)
    n_welded = int(np.count_nonzero(rep[used] != used))
    if n_welded == 0:
        return cells, 0, moved
    return new, n_welded, moved - n_welded


def _split(rep: np.ndarray, cells: np.ndarray, new: np.ndarray, bad: np.ndarray) -> None:
    """Take the groups welded at the vertices ``bad`` apart, in place, into the sheets that meet there.

    The copies of one group whose triangles lie in one fan around the welded vertex
    (triangles linked through edges of exactly two triangles) stay welded: they are
    one sheet, closed across a crack.  Copies in different fans are different sheets
    touching there and are kept apart; a copy on a collapsed triangle or a group that
    is one fan yet non-manifold (an edge of more than two triangles) is taken apart.
    """
    from .topology import corner_fans

    if new.shape[1] != 3:  # tetrahedra: no fans, the groups are taken apart
        members = np.flatnonzero(np.isin(rep, bad))
        rep[members] = members
        return
    collapsed = (np.diff(sorted_rows(new), axis=1) == 0).any(axis=1)
    keep = np.flatnonzero(~collapsed)
    _, fans = corner_fans(new[keep])
    at = new[keep].ravel()  # welded vertex of each corner of the kept triangles
    was = cells[keep].ravel()  # the vertex as read
    lonely = set(cells[collapsed].ravel().tolist())
    by_corner = np.argsort(at, kind="stable")
    corner_starts = np.searchsorted(at[by_corner], np.r_[bad, bad + 1])
    by_rep = np.argsort(rep, kind="stable")
    rep_starts = np.searchsorted(rep[by_rep], np.r_[bad, bad + 1])
    nb = len(bad)
    groups = [by_rep[rep_starts[i] : rep_starts[nb + i]] for i in range(nb)]  # before any is changed
    for i in range(nb):
        members = groups[i]
        corners = by_corner[corner_starts[i] : corner_starts[nb + i]]
        # copies and fans: one sheet is a connected set of both (a copy in two fans joins them)
        labels = {int(u): {int(u)} for u in members}
        owner: dict[int, int] = {}
        for c in corners:
            u, fan = int(was[c]), int(fans[c])
            if fan in owner and owner[fan] != u and labels[owner[fan]] is not labels[u]:
                joined = labels[owner[fan]] | labels[u]
                for w in joined:
                    labels[w] = joined
            owner.setdefault(fan, u)
        sheets = {id(x): x for x in labels.values()}.values()
        if len(sheets) == 1:  # one fan, still non-manifold: take the group apart
            rep[members] = members
            continue
        for sheet in sheets:
            ids = np.array(sorted(sheet))
            rep[ids] = ids[0]
        for u in members:
            if int(u) in lonely:
                rep[u] = u


def split_bowties(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Every vertex where several fans of triangles meet (a bow-tie) taken apart into one vertex per fan.

    What the ``manifold`` rule does to the groups it welded, for meshes whose vertices were
    merged before it could decide (meshio merges an STL file's repeated vertices).  The
    first fan keeps the vertex; the others get copies appended to ``points``.  Meshes with
    collapsed triangles are returned unchanged (their error is reported later).

    Returns
    -------
    points, cells, n_split
        ``n_split`` bow-tie vertices were taken apart (0: the arrays as given).
    """
    from .topology import corner_fans

    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] != 3 or (np.diff(sorted_rows(cells), axis=1) == 0).any():
        return points, cells, 0
    n_fans, fans = corner_fans(cells)
    vertex_of_fan = np.empty(n_fans, dtype=np.intp)
    vertex_of_fan[fans] = cells.ravel()
    counts = np.bincount(vertex_of_fan, minlength=len(points))
    if counts.max(initial=0) <= 1:
        return points, cells, 0
    order = np.argsort(vertex_of_fan, kind="stable")
    at = vertex_of_fan[order]
    first = np.r_[True, at[1:] != at[:-1]]
    new_id = np.empty(n_fans, dtype=np.intp)
    new_id[order[first]] = at[first]
    extra = order[~first]
    new_id[extra] = len(points) + np.arange(len(extra))
    points = np.vstack([points, np.asarray(points)[vertex_of_fan[extra]]])
    return points, new_id[fans].reshape(cells.shape), int(np.count_nonzero(counts > 1))


def _nonmanifold_vertices(n_points: int, cells: np.ndarray) -> np.ndarray:
    """Mask of the vertices on a collapsed cell, on a facet of more than two cells, or (triangles) at a bow-tie."""
    from .topology import count_vertex_fans, edge_face_incidence, entity_ids, local_entities

    bad = np.zeros(n_points, dtype=bool)
    k = cells.shape[1]
    s = sorted_rows(cells)
    collapsed = (np.diff(s, axis=1) == 0).any(axis=1)
    bad[cells[collapsed].ravel()] = True
    good = cells[~collapsed]
    if k == 3:
        edge_data = edge_face_incidence(good)
        edges, _, counts = edge_data
        bad[edges[counts > 2].ravel()] = True
        bad |= count_vertex_fans(n_points, good, edge_data) > 1
    else:
        facets = local_entities(good, k - 1).reshape(-1, k - 1)
        uniq, inv = entity_ids(facets)
        bad[uniq[np.bincount(inv, minlength=len(uniq)) > 2].ravel()] = True
    return bad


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


def welded_cells(
    points: np.ndarray, cells: np.ndarray, *, source: str = "", mode: str = "manifold"
) -> tuple[np.ndarray, tuple[str, ...]]:
    """:func:`weld_cells` with its report: the cells and the notes (a logged warning too) if anything was welded
    or kept apart."""
    new, n_welded, kept = weld_cells(points, cells, mode=mode)
    notes = []
    if n_welded:
        what = "1 coincident vertex" if n_welded == 1 else f"{n_welded} coincident vertices"
        notes.append(
            f"{WELD_NOTE_PREFIX}{what} (each within {WELD_TOLERANCE:g} of the bounding-box diagonal of an earlier "
            "vertex); weld=False (command line: --no-weld) keeps them apart"
        )
    if kept:
        what = "1 coincident vertex" if kept == 1 else f"{kept} coincident vertices"
        notes.append(
            f"kept {what} apart: welding them would make the surface non-manifold (an edge of more than two "
            "triangles or a bow-tie: the surface touches itself there); weld='all' (--weld all) welds them anyway"
        )
    for note in notes:
        logger.warning("%s: %s", source or "mesh", note)
    return (new if n_welded else cells), tuple(notes)
