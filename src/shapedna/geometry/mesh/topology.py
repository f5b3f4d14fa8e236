"""Combinatorial topology of simplicial meshes, vectorized with numpy/scipy.

All functions take a cell array of shape ``(m, k)`` with vertex indices and
work without Python loops over cells.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import scipy.sparse as sp

#: Graphs up to this many nodes get their components here (a few ms): importing ``scipy.sparse.csgraph``
#: (it pulls in ``scipy.sparse.linalg``) takes ~0.12 s, more than a small mesh's whole spectrum.
OWN_COMPONENTS_UPTO = 200_000
#: Corners (3 per triangle) up to which the fans around vertices get their components here.
FAN_COMPONENTS_UPTO = 1_000_000
#: Rounds of hooking after which the own search gives the graph to scipy.
MOST_ROUNDS = 64


def present_values(values: np.ndarray) -> np.ndarray:
    """The distinct values of a non-negative integer array, ascending: ``np.unique`` by counting.

    NumPy's ``unique`` of a plain array imports ``numpy.ma`` on its first call (13–21 ms, a twentieth
    of a small mesh's whole command line) to ask whether the array is masked; the counts need
    no sort either.  For label and index arrays, whose largest value is of the order of their size.
    """
    values = np.asarray(values).ravel()
    if values.size == 0:
        return np.zeros(0, dtype=np.intp)
    return np.flatnonzero(np.bincount(values))


def connected_components(
    graph: sp.coo_array, directed: bool = False, *, own_upto: int = OWN_COMPONENTS_UPTO
) -> tuple[int, np.ndarray]:
    """Connected components of an undirected graph: their number and each node's label.

    Labels number the components in the order of their smallest node (as scipy's
    ``connected_components`` does).  Small graphs: min-label hooking with pointer
    jumping, vectorized (converges in ~log n rounds); large ones, or ``directed``:
    scipy's, imported on first use.  ``own_upto``: graphs known to have small components (triangle fans)
    converge in a few rounds and are worth doing here at larger sizes.
    """
    n = graph.shape[0]
    if not directed and n <= own_upto:
        coo = sp.coo_array(graph)
        found = _min_label_components(n, coo.row.astype(np.intp), coo.col.astype(np.intp))
        if found is not None:
            return found
    from scipy.sparse.csgraph import connected_components as cc

    return cc(graph, directed=directed)


def _min_label_components(n: int, u: np.ndarray, v: np.ndarray) -> tuple[int, np.ndarray] | None:
    """Every node hooks its root under the smallest root among its edges, then roots are shortcut."""
    label = np.arange(n)
    for _ in range(MOST_ROUNDS):
        lu, lv = label[u], label[v]
        low = np.minimum(lu, lv)
        new = label.copy()
        np.minimum.at(new, lu, low)
        np.minimum.at(new, lv, low)
        while True:  # pointer jumping: every node to its root
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            roots, labels = np.unique(label, return_inverse=True)
            return len(roots), labels.astype(np.int32)
        label = new
    return None


#: From this many points on, coincident points are found with scipy's k-d tree (0.5 s against 0.28 s
#: at 200k points with 20k close pairs), below it by sorting (no 0.15 s import of ``scipy.spatial``).
KDTREE_FROM = 100_000


def coincident_labels(points: np.ndarray, tol: float | None = None) -> np.ndarray:
    """Label of each point such that points closer than ``tol`` (chained) share one label.

    ``tol`` defaults to ``1e-9`` times the bounding-box diagonal.  This is how
    parametrized patches are glued: seams, poles and shared patch edges map
    to the same points of space.  Labels number the groups in the order of their
    first point (a point alone keeps a label of its own).
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int32)
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0
    tol = 1e-9 * diag if tol is None else float(tol)
    if n > KDTREE_FROM:  # where scipy.spatial's import no longer matters and its tree is faster
        from scipy.spatial import cKDTree

        reps, inverse = np.arange(n), np.arange(n)  # the tree takes equal points in its stride
        pairs = cKDTree(pts).query_pairs(r=tol, output_type="ndarray")
    else:
        # equal points first (their distance is 0): the nodes of a mesh's cells repeat each vertex in
        # every cell around it (~20 times in a tetrahedral mesh), and all pairs of a run of s equal points
        # are s(s − 1)/2 candidates (P1 on a 4,913-vertex ball: 10 s in the candidates' sort, 0.1 s now)
        reps, inverse = _equal_rows(pts)
        pairs = close_pairs(pts[reps], tol)
    m = len(reps)
    if len(pairs) == 0:
        return inverse.astype(np.int32)
    graph = sp.coo_array((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    return connected_components(graph, directed=False)[1][inverse].astype(np.int32)


def _equal_rows(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Groups of equal rows: each group's first index (ascending) and each row's group number.

    Groups are numbered in the order of their first row, so labels of the groups' components
    number them in the order of their first point too.
    """
    n = len(pts)
    order = np.lexsort(pts.T[::-1])
    srt = pts[order]
    starts = np.flatnonzero(np.r_[True, np.any(srt[1:] != srt[:-1], axis=1)])
    first = np.minimum.reduceat(order, starts)  # the smallest index of each group
    rank = np.empty(len(starts), dtype=np.intp)
    rank[np.argsort(first, kind="stable")] = np.arange(len(starts))
    inverse = np.empty(n, dtype=np.intp)
    inverse[order] = np.repeat(rank, np.diff(np.r_[starts, n]))
    return np.sort(first), inverse


def close_pairs(points: np.ndarray, tol: float) -> np.ndarray:
    """All pairs ``i < j`` of points at most ``tol`` apart (Euclidean), ``(p, 2)``; no k-d tree needed.

    Two points within ``tol`` lie in one cube of side ``2 tol`` of at least one of the
    eight grids shifted by 0 or ``tol`` along each axis; the points of each grid are
    sorted by a hash of their cube, runs of equal hashes are the candidates (a hash
    collision only adds a candidate), and the distance decides.  Scales like a sort,
    and avoids importing ``scipy.spatial`` (0.15 s of start-up) for the common case of
    meshes without coincident points.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n < 2 or not tol > 0:
        return np.zeros((0, 2), dtype=np.intp)
    rel = (pts - pts.min(axis=0)) / tol  # ≥ 0, and bounded: the caller's tol is relative to the size
    found = []
    for shift in np.ndindex(2, 2, 2):
        cube = np.floor((rel + np.asarray(shift)) / 2.0).astype(np.int64)
        key = (cube[:, 0] * 73856093) ^ (cube[:, 1] * 19349663) ^ (cube[:, 2] * 83492791)  # wraps: a hash
        order = np.argsort(key, kind="stable")
        ks = key[order]
        starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
        sizes = np.diff(np.r_[starts, n])
        for size in present_values(sizes[sizes > 1]):
            runs = order[starts[sizes == size][:, None] + np.arange(size)]  # (r, size)
            a, b = np.triu_indices(int(size), 1)
            found.append(np.stack([runs[:, a].ravel(), runs[:, b].ravel()], axis=1))
    if not found:
        return np.zeros((0, 2), dtype=np.intp)
    cand = np.sort(np.concatenate(found), axis=1)
    m = int(cand.max()) + 1  # the distinct pairs, lexicographically: one int64 key each, sorted
    key = np.sort(cand[:, 0].astype(np.int64) * m + cand[:, 1])
    key = key[np.r_[True, key[1:] != key[:-1]]]
    cand = np.stack([key // m, key % m], axis=1).astype(np.intp)
    near = np.einsum("ij,ij->i", pts[cand[:, 0]] - pts[cand[:, 1]], pts[cand[:, 0]] - pts[cand[:, 1]]) <= tol * tol
    return cand[near]


__all__ = [
    "close_pairs",
    "coincident_labels",
    "corner_fans",
    "count_vertex_fans",
    "edge_face_incidence",
    "entity_ids",
    "is_consistently_oriented",
    "is_orientable",
    "local_entities",
    "present_values",
    "unique_edges",
    "vertex_components",
]


def local_entities(cells: np.ndarray, size: int) -> np.ndarray:
    """Sub-entities with ``size`` vertices of every cell, in the cell's local order.

    Parameters
    ----------
    cells : (m, k) int array
    size : int
        Number of vertices of the entity (2 for edges, 3 for faces).

    Returns
    -------
    (m, C(k, size), size) int array
        Vertex indices of each local entity; the local entities are the
        ``size``-subsets of ``range(k)`` in lexicographic order.
    """
    combos = np.array(list(combinations(range(cells.shape[1]), size)), dtype=np.intp)
    return cells[:, combos]


#: Compare-exchange steps that sort rows of 2, 3 or 4 entries (sorting networks): ``np.sort(axis=1)``
#: sorts each short row on its own, 3–7× slower on a mesh's edges and faces.
_NETWORKS = {2: ((0, 1),), 3: ((0, 1), (1, 2), (0, 1)), 4: ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2))}


def sorted_rows(rows: np.ndarray) -> np.ndarray:
    """``np.sort(rows, axis=1)`` (a new array), by a sorting network for rows of 2–4 entries."""
    rows = np.asarray(rows)
    steps = _NETWORKS.get(rows.shape[1]) if rows.ndim == 2 else None
    if steps is None:
        return np.sort(rows, axis=1)
    cols = [rows[:, i] for i in range(rows.shape[1])]
    for i, j in steps:
        cols[i], cols[j] = np.minimum(cols[i], cols[j]), np.maximum(cols[i], cols[j])
    out = np.empty(rows.shape, dtype=rows.dtype)
    for i, col in enumerate(cols):
        out[:, i] = col
    return out


def entity_ids(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Number the distinct vertex tuples in ``rows``.

    Each row is sorted first, so ``(a, b)`` and ``(b, a)`` are the same entity.

    Parameters
    ----------
    rows : (n, s) int array

    Returns
    -------
    unique : (u, s) int array
        The distinct sorted rows, in lexicographic order.
    inverse : (n,) int array
        ``unique[inverse] == sort(rows, axis=1)``.
    """
    srt = sorted_rows(rows).astype(np.int64, copy=False)
    if srt.size == 0:
        return srt.reshape(0, rows.shape[1]), np.zeros(0, dtype=np.intp)
    base = int(srt.max()) + 1
    if base ** srt.shape[1] < 2**62:
        key = np.zeros(srt.shape[0], dtype=np.int64)
        for j in range(srt.shape[1]):
            key = key * base + srt[:, j]
        # equal keys are equal rows, so the unstable (faster) sort gives the same numbering as a stable one
        order = np.argsort(key)
        ordered = key[order]
        first = np.empty(len(key), dtype=bool)
        first[0] = True
        np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
        inverse = np.empty(len(key), dtype=np.intp)
        inverse[order] = np.cumsum(first) - 1
        return srt[order[first]], inverse
    unique, inverse = np.unique(srt, axis=0, return_inverse=True)
    return unique, inverse.ravel()


def unique_edges(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a simplicial mesh.

    Returns
    -------
    edges : (e, 2) int array
        Sorted vertex pairs.
    cell_edges : (m, C(k, 2)) int array
        Edge index of each local edge of each cell.
    """
    loc = local_entities(cells, 2)
    edges, inv = entity_ids(loc.reshape(-1, 2))
    return edges, inv.reshape(loc.shape[:2])


def split_triangles(cells: np.ndarray, tri_edges: np.ndarray, n_points: int) -> np.ndarray:
    """Every triangle split into four at new vertices ``n_points + edge`` on its edges (orientation kept).

    ``tri_edges`` is the edge index of the local edges (0,1), (0,2), (1,2) of each triangle.
    """
    e = tri_edges + n_points
    a, b, c = cells[:, 0], cells[:, 1], cells[:, 2]
    ab, ac, bc = e[:, 0], e[:, 1], e[:, 2]
    return np.vstack([np.column_stack(t) for t in ((a, ab, ac), (ab, b, bc), (ac, bc, c), (ab, bc, ac))])


def midpoint_subdivided(points: np.ndarray, cells: np.ndarray, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and triangles after ``levels`` splits of every triangle into four at its edge midpoints."""
    for _ in range(levels):
        edges, tri_edges, _ = edge_face_incidence(cells)
        cells = split_triangles(cells, tri_edges, len(points))
        points = np.vstack([points, points[edges].mean(axis=1)])
    return points, cells


def boundary_facets(cells: np.ndarray) -> np.ndarray:
    """Facets (edges of triangles, faces of tetrahedra) that belong to one cell only, as sorted vertex rows."""
    k = cells.shape[1]
    facets = local_entities(cells, k - 1).reshape(-1, k - 1)
    uniq, inv = entity_ids(facets)
    return uniq[np.bincount(inv, minlength=len(uniq)) == 1]


def edge_face_incidence(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges of a triangle mesh with the number of triangles at each edge.

    Returns
    -------
    edges : (e, 2) int array
    tri_edges : (m, 3) int array
        Edge index of the local edges ``(0,1), (0,2), (1,2)``.
    counts : (e,) int array
        Number of triangles containing each edge.
    """
    edges, tri_edges = unique_edges(triangles)
    counts = np.bincount(tri_edges.ravel(), minlength=len(edges))
    return edges, tri_edges, counts


def vertex_components(n_points: int, cells: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the vertices used by ``cells``.

    Returns
    -------
    n_components : int
        Number of components among the *used* vertices.
    labels : (n_points,) int array
        Component label of each vertex, ``-1`` for vertices no cell uses.
    """
    k = cells.shape[1]
    rows = np.repeat(cells[:, 0], k - 1)
    cols = cells[:, 1:].ravel()
    graph = sp.coo_array((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n_points, n_points))
    _, labels = connected_components(graph, directed=False)
    used = np.zeros(n_points, dtype=bool)
    used[cells.ravel()] = True
    labels = labels.astype(np.intp)
    relabel = np.full(labels.max() + 1 if n_points else 0, -1, dtype=np.intp)
    ulab = present_values(labels[used])
    relabel[ulab] = np.arange(len(ulab))
    out = np.where(used, relabel[labels], -1)
    return len(ulab), out


def _manifold_edge_pairs(
    triangles: np.ndarray, edge_data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For every edge shared by exactly two triangles: the two triangles and the edge.

    Returns ``(f, g, a, b)``: triangle indices and the edge's vertices.
    ``edge_data`` is :func:`edge_face_incidence`'s result, if already known.
    """
    edges, tri_edges, counts = edge_data if edge_data is not None else edge_face_incidence(triangles)
    flat = tri_edges.ravel()
    order = np.argsort(flat, kind="stable")
    sorted_edges = flat[order]
    tri_of = order // 3
    two = np.flatnonzero(counts == 2)
    start = np.searchsorted(sorted_edges, two)
    f, g = tri_of[start], tri_of[start + 1]
    return f, g, edges[two, 0], edges[two, 1]


def _edge_direction(triangles: np.ndarray, faces: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """+1 where triangle ``faces`` traverses edge ``(a, b)`` as a→b, −1 for b→a."""
    tri = triangles[faces]
    nxt = np.roll(tri, -1, axis=1)
    forward = np.any((tri == a[:, None]) & (nxt == b[:, None]), axis=1)
    return np.where(forward, 1, -1)


def _orientation_signs(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f, g, a, b = _manifold_edge_pairs(triangles)
    # consistent neighbours traverse their shared edge in opposite directions
    consistent = _edge_direction(triangles, f, a, b) != _edge_direction(triangles, g, a, b)
    return f, g, consistent


def is_consistently_oriented(triangles: np.ndarray) -> bool:
    """Whether every interior manifold edge is traversed in opposite directions by its two triangles."""
    _, _, consistent = _orientation_signs(triangles)
    return bool(np.all(consistent))


def is_orientable(triangles: np.ndarray) -> bool:
    """Whether the triangles can be oriented consistently (by flipping some of them).

    Uses the orientation double cover: node ``f`` and ``f + m`` stand for
    triangle ``f`` kept and flipped; the surface is orientable iff no triangle
    is connected to its own flip.  Non-manifold edges are ignored.
    """
    m = len(triangles)
    f, g, consistent = _orientation_signs(triangles)
    r = np.concatenate([f, f + m])
    c = np.concatenate([np.where(consistent, g, g + m), np.where(consistent, g + m, g)])
    graph = sp.coo_array((np.ones(len(r), dtype=np.int8), (r, c)), shape=(2 * m, 2 * m))
    _, labels = connected_components(graph, directed=False)
    return bool(np.all(labels[:m] != labels[m:]))


def count_vertex_fans(
    n_points: int, triangles: np.ndarray, edge_data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Number of edge-connected triangle fans around each vertex.

    A vertex of a manifold surface has exactly one fan; a vertex where two
    sheets touch ("bow-tie") has more.  Unused vertices get 0.
    """
    n_labels, labels = corner_fans(triangles, edge_data)
    # every fan (label) lies at one vertex: count the labels per vertex, no sorting needed
    vertex_of_fan = np.empty(n_labels, dtype=np.intp)
    vertex_of_fan[labels] = triangles.ravel()
    return np.bincount(vertex_of_fan, minlength=n_points)


def corner_fans(
    triangles: np.ndarray, edge_data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
) -> tuple[int, np.ndarray]:
    """The fan of every corner: corners ``3f + j`` at one vertex linked through edges of exactly two triangles.

    Returns the number of fans and the fan label of each corner (``(3m,)``).
    """
    m = len(triangles)
    f, g, a, b = _manifold_edge_pairs(triangles, edge_data)
    tf, tg = triangles[f], triangles[g]
    jfa = (tf == a[:, None]).argmax(axis=1)
    jfb = (tf == b[:, None]).argmax(axis=1)
    jga = (tg == a[:, None]).argmax(axis=1)
    jgb = (tg == b[:, None]).argmax(axis=1)
    r = np.concatenate([3 * f + jfa, 3 * f + jfb])
    c = np.concatenate([3 * g + jga, 3 * g + jgb])
    graph = sp.coo_array((np.ones(len(r), dtype=np.int8), (r, c)), shape=(3 * m, 3 * m))
    # fans have a few corners each: the own search converges in ~3 rounds (bunny00, 37.7k vertices, 226k corners:
    # 0.09 s against 0.19 s for importing scipy.sparse.csgraph; at 983k corners 0.40 s against 0.29 s + import)
    n_labels, labels = connected_components(graph, directed=False, own_upto=FAN_COMPONENTS_UPTO)
    return n_labels, labels
