"""A cell-for-cell map between two meshes of one polyhedron, and the bound it proves on their spectra.

A copier who moves, rotates, mirrors, scales or renumbers a mesh, splits its
triangles at their edge midpoints or jitters its vertices leaves a mesh whose
cells are the original's, one for one.  :func:`find_map` looks for that
correspondence — a bijection of the vertices under which the cells of one mesh
are exactly the cells of the other (midpoint-subdivided up to
:data:`MAX_LEVELS` times) — and :class:`MeshMap` says what it proves.

The bound
---------
The correspondence defines a homeomorphism ``φ: M_a → M_b``, affine on each
cell, with Jacobian ``J`` (between the cells' own planes or spaces) of singular
values ``σ_1 ≥ … ≥ σ_d``.  For ``u ∈ H¹(M_b)`` and ``v = u∘φ``, on every cell::

    ∫ |∇u|² dV_b  ∈  [det J / σ_1²,  det J / σ_d²] · ∫ |∇v|² dV_a,
    ∫ u² dV_b  =  det J · ∫ v² dV_a.

``φ`` maps ``H¹(M_a)`` onto ``H¹(M_b)`` (and ``H¹₀`` onto ``H¹₀``: boundary onto
boundary) and ``k``-dimensional subspaces onto ``k``-dimensional ones, so the
min–max principle gives, for *every* ``i`` and both Neumann and Dirichlet problems::

    C_low · Λ_i(M_a) ≤ Λ_i(M_b) ≤ C_high · Λ_i(M_a),
    C_high = max(det J / σ_d²) / min(det J),   C_low = min(det J / σ_1²) / max(det J),

for the exact eigenvalues of the two polyhedral surfaces (or solids): no
discretization, no saturation assumption.  A rigid motion, a mirror image or a
renumbering gives ``C_low = C_high = 1``; a uniform scale ``s`` gives
``C_low = C_high = s⁻²``, which every scale-free normalization removes; vertex
noise gives a bound as wide as the worst cell's distortion.  Midpoint
subdivision keeps the polyhedron, so a map from the subdivided original is a map
from the original.

How the map is found
--------------------
The vertex sets correspond one to one, so their centroids and second moments
do too: the principal axes align the two up to the signs of the axes (all
eight are tried, mirror images included), the best by the nearest-neighbour
residual of a sample is polished by a few steps of iterative closest points.
When the moments do not fix the axes (a sphere, a cube), the outermost
triangles of one mesh are paired with the triangles of the other of the same
shape and distance from the centroid, in every vertex order, and each pairing
proposes an alignment.  Each
alignment's nearest-neighbour assignment is then *verified*: a bijection under which
the cell sets are equal.  Only a verified correspondence is a map; the
alignment is a search heuristic, the check is exact, so a map is never wrong,
only sometimes not found (shapes whose second moments are nearly isotropic, or
noise comparable with the edge lengths).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .tet import TetMesh
from .topology import edge_face_incidence, midpoint_subdivided
from .triangle import TriangleMesh

__all__ = ["MAX_LEVELS", "MeshMap", "find_map"]

logger = logging.getLogger(__name__)

#: Midpoint subdivisions of the first mesh :func:`find_map` tries (a copy subdivided up to twice).
MAX_LEVELS = 2
#: Relative margin for the rounding of the coordinates in the computed distortion.
_ROUNDING = 1e-9
_SAMPLE = 2000
_ICP_STEPS = 8
_REFERENCES = 3
_PAIRINGS = 24
_KEPT = 64
_CANDIDATES = 5000


@dataclass(frozen=True)
class MeshMap:
    """A verified cell-for-cell map from mesh ``a`` (subdivided ``levels`` times) onto mesh ``b``.

    Attributes
    ----------
    levels : int
        Midpoint subdivisions of ``a`` whose cells are ``b``'s.
    mirrored : bool
        The best similarity aligning them reverses orientation (a mirror image).
    scale : float
        Its scale factor (``b`` about ``scale`` times as large as ``a``).
    ratio_low, ratio_high : float
        ``C_low ≤ Λ_i(b) / Λ_i(a) ≤ C_high`` for every exact eigenvalue (module docstring).
    max_stretch : float
        The largest ``σ_1/σ_d`` of a cell: 1 for a similarity.
    n_cells : int
    """

    levels: int
    mirrored: bool
    scale: float
    ratio_low: float
    ratio_high: float
    max_stretch: float
    n_cells: int

    @property
    def spread(self) -> float:
        """``log(C_high/C_low)``: the widest change of a scale-free log-fingerprint value the map allows."""
        return float(np.log(self.ratio_high / self.ratio_low))

    def describe(self) -> str:
        """One line: what the map is and what it proves."""
        how = "" if self.levels == 0 else f", the first midpoint-subdivided ×{self.levels}"
        mirror = ", mirrored" if self.mirrored else ""
        return (
            f"a cell-for-cell map between the meshes ({self.n_cells} cells{how}; scale {self.scale:.6g}{mirror}, "
            f"largest cell distortion σ₁/σ_d = {self.max_stretch:.6g}) proves every exact eigenvalue ratio "
            f"in [{self.ratio_low:.9g}, {self.ratio_high:.9g}]"
        )


def _compact(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points the cells use, renumbered in order."""
    used, inverse = np.unique(cells, return_inverse=True)
    return np.asarray(points, dtype=np.float64)[used], inverse.reshape(cells.shape)


def _subdivided_counts(cells: np.ndarray, n_points: int, max_levels: int) -> list[tuple[int, int]]:
    """Points and triangles after 0, 1, … ``max_levels`` midpoint subdivisions (V' = V + E, E' = 2E + 3F, F' = 4F)."""
    v, e, f = n_points, len(edge_face_incidence(cells)[0]), len(cells)
    counts = [(v, f)]
    for _ in range(max_levels):
        v, e, f = v + e, 2 * e + 3 * f, 4 * f
        counts.append((v, f))
    return counts


def _frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centroid, principal axes (columns, descending moments) and RMS radius of a point set."""
    centre = points.mean(axis=0)
    x = points - centre
    moments, axes = np.linalg.eigh(x.T @ x / len(x))
    return centre, axes[:, ::-1], float(np.sqrt(max(moments.sum(), 0.0)))


def _procrustes(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """The orthogonal matrix ``R`` and scale ``s`` minimizing ``|s R x − y|`` over centred pairs (mirrors allowed)."""
    u, sv, vt = np.linalg.svd(y.T @ x)
    rot = u @ vt
    return rot, float(sv.sum() / max(np.einsum("ij,ij->", x, x), 1e-300))


def _cell_keys(cells: np.ndarray, n: int) -> np.ndarray:
    """Each cell as one sortable integer key of its sorted vertex numbers."""
    s = np.sort(cells, axis=1).astype(np.int64)
    if n ** s.shape[1] < 2**62:
        key = s[:, 0]
        for j in range(1, s.shape[1]):
            key = key * n + s[:, j]
        return np.sort(key)
    return np.sort(np.ascontiguousarray(s).view([("", np.int64)] * s.shape[1]).ravel())


def _rounding_margin(pa: np.ndarray, ca: np.ndarray, sa: np.ndarray, sig: np.ndarray, levels: int) -> float:
    """Relative error of the computed singular values, bounded generously from floating-point error models.

    Two sources, each amplified by the condition ``σ_1/σ_d`` of the cell's map ``J`` (``sig``):
    solving with the triangular factor ``R_a`` of the cell's edge matrix perturbs ``J`` by about
    ``eps · cond(R_a)`` (``sa``: its singular values; a sliver's condition is its inverse shape
    ratio), and the midpoints of a subdivision are rounded coordinates, which moves the cell's
    edges by ``eps · |x|`` against its smallest singular value (far from the origin that dominates).
    """
    eps = np.finfo(np.float64).eps
    small = np.maximum(sa[:, -1], 1e-300)
    margin = 64.0 * eps * sa[:, 0] / small
    if levels:
        margin = margin + 16.0 * levels * eps * np.abs(pa[ca]).max(axis=(1, 2)) / small
    return float(np.max(margin * sig[:, 0] / sig[:, -1]))


def _distortion(
    pa: np.ndarray, ca: np.ndarray, pb: np.ndarray, cb: np.ndarray, levels: int = 0
) -> tuple[float, float, float]:
    """``C_low``, ``C_high`` and the largest ``σ_1/σ_d`` of the affine cell maps ``a → b`` (same numbering).

    Each cell's map is ``J = R_b R_a⁻¹`` in orthonormal frames of the cells (``E = Q R``, the QR
    factorizations of the edge matrices; not the Gram matrices, whose condition is squared), and
    its singular values come from an SVD.  ``C_low`` and ``C_high`` are widened by the rounding
    (:func:`_rounding_margin`): each is a product of four singular values, so by four margins,
    plus :data:`_ROUNDING`.
    """
    ea = np.swapaxes(pa[ca[:, 1:]] - pa[ca[:, :1]], 1, 2)  # (m, 3, d): edge vectors as columns
    eb = np.swapaxes(pb[cb[:, 1:]] - pb[cb[:, :1]], 1, 2)
    ra, rb = np.linalg.qr(ea)[1], np.linalg.qr(eb)[1]  # (m, d, d)
    if np.any(np.abs(np.diagonal(ra, axis1=1, axis2=2)) == 0):
        raise np.linalg.LinAlgError("a cell without area")
    jac = np.swapaxes(np.linalg.solve(np.swapaxes(ra, 1, 2), np.swapaxes(rb, 1, 2)), 1, 2)  # R_b R_a⁻¹
    sig = np.maximum(np.linalg.svd(jac, compute_uv=False), 1e-300)  # descending
    det = np.prod(sig, axis=1)
    grad_high = det / sig[:, -1] ** 2  # det J / σ_d²
    grad_low = det / sig[:, 0] ** 2  # det J / σ_1²
    sa = np.linalg.svd(ra, compute_uv=False)
    widen = _ROUNDING + 4.0 * _rounding_margin(pa, ca, sa, sig, levels)
    c_high = float(grad_high.max() / det.min()) * (1 + widen)
    c_low = float(grad_low.min() / det.max()) * max(1 - widen, 0.0)
    stretch = float(np.max(sig[:, 0] / sig[:, -1]))
    return c_low, c_high, stretch


def _residual(tree, x: np.ndarray, bound: float) -> float:
    """Median distance of ``x`` to the tree's points, capped at ``bound`` (far points are slow to look up)."""
    dist, _ = tree.query(x, distance_upper_bound=bound)
    return float(np.median(np.minimum(dist, bound)))


def _polished(xa: np.ndarray, pb: np.ndarray, cb: np.ndarray, tree, rot: np.ndarray, scale: float, sample, reach):
    """Iterative closest points from the similarity ``(rot, scale)``: the aligned points, ``scale``, mirrored.

    ``None`` when the polished sample is not within ``reach`` of ``b``'s points (no correspondence).
    """
    for _ in range(_ICP_STEPS):
        dist, idx = tree.query(scale * xa[sample] @ rot.T + cb, distance_upper_bound=4 * reach)
        close = np.isfinite(dist)
        if close.sum() < 4:
            return None
        rot, scale = _procrustes(xa[sample[close]], pb[idx[close]] - cb)
    dist, _ = tree.query(scale * xa[sample] @ rot.T + cb, distance_upper_bound=reach)
    if not np.all(np.isfinite(dist)):
        return None
    return scale * xa @ rot.T + cb, scale, bool(np.linalg.det(rot) < 0)


def _alignments(pa: np.ndarray, ca: np.ndarray, pb: np.ndarray, cb: np.ndarray, tree, sample: np.ndarray):
    """Candidate alignments of ``pa`` with ``pb`` (aligned points, scale, mirrored), most likely first.

    First the principal axes (eight sign choices, the best polished by ICP); for shapes whose
    moments do not fix the axes (a sphere, a cube), those of :func:`_triangle_alignments`.
    """

    cen_a, axes_a, ra = _frame(pa)
    cen_b, axes_b, rb = _frame(pb)
    scale = rb / ra if ra > 0 else 1.0
    xa = pa - cen_a
    ends = pb[cb[:, :2]]
    reach = 0.25 * float(np.median(np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)))  # a fit must be this close
    best = None
    for signs in np.array(np.meshgrid([1, -1], [1, -1], [1, -1])).T.reshape(-1, 3):
        rot = axes_b @ np.diag(signs) @ axes_a.T
        score = _residual(tree, scale * xa[sample] @ rot.T + cen_b, 4 * reach)
        if best is None or score < best[0]:
            best = (score, rot)
    yield _polished(xa, pb, cen_b, tree, best[1], scale, sample, reach)
    yield from _triangle_alignments(pa, ca, pb, cb, (cen_a, ra), (cen_b, rb), tree, sample, reach)


def _outer(points: np.ndarray, cells: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """Each cell's summed vertex distance from the centroid, over the RMS radius."""
    return np.linalg.norm(points[cells[:, :3]] - centre, axis=2).sum(axis=1) / radius


def _triangle_shapes(points: np.ndarray, cells: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """Each triangle's sorted edge lengths and sorted vertex radii over the RMS radius: a similarity-free key."""
    p = points[cells[:, :3]]
    edges = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2) / radius
    radii = np.linalg.norm(p - centre, axis=2) / radius
    return np.hstack([np.sort(edges, axis=1), np.sort(radii, axis=1)])


def _triangle_alignments(pa, ca, pb, cb, frame_a, frame_b, tree, sample, reach):
    """Similarities that map a reference triangle of ``a`` onto a triangle of ``b`` of the same shape and place.

    For meshes whose moments leave the axes free: the outermost triangles of ``a`` are
    paired with the triangles of ``b`` whose key (:func:`_triangle_shapes`) is nearest, in
    every vertex order; each pairing (with the centroids) fixes a similarity, scored by the
    nearest-neighbour residual of a sample; the distinct ones that fit about as well as the
    best are polished, best first (the symmetries of a symmetric vertex set all fit; only one
    may carry the cells).
    """
    from itertools import permutations

    from scipy.spatial import cKDTree

    (cen_a, ra), (cen_b, rb) = frame_a, frame_b
    refs = np.argsort(-_outer(pa, ca, cen_a, ra))[:_REFERENCES]
    keys_a = _triangle_shapes(pa, ca[refs], cen_a, ra)
    # the images of the outermost triangles are among the outermost: a few thousand candidates
    candidates = np.argsort(-_outer(pb, cb, cen_b, rb))[: max(_CANDIDATES, 3 * _REFERENCES * _PAIRINGS)]
    keys_b = _triangle_shapes(pb, cb[candidates], cen_b, rb)
    xa = pa - cen_a
    score_sample = sample[:500]
    found = []
    near = cKDTree(keys_b)
    for ref, key in zip(refs, keys_a, strict=True):
        _, hits = near.query(key, k=min(_PAIRINGS, len(keys_b)))
        for hit in candidates[np.atleast_1d(hits)]:
            for order in permutations(range(3)):
                x, y = xa[ca[ref, :3]], pb[cb[hit, list(order)]] - cen_b
                rot, sc = _procrustes(x, y)
                found.append((_residual(tree, sc * xa[score_sample] @ rot.T + cen_b, 4 * reach), rot, sc))
    found.sort(key=lambda t: t[0])
    kept: list[np.ndarray] = []
    for score, rot, sc in found:  # distinct alignments, best first (a symmetric point set has several)
        if len(kept) >= _KEPT or score > min(10 * found[0][0] + 1e-6 * rb, 0.5 * reach):
            break
        if any(np.abs(rot - r).max() < 1e-6 for r in kept):
            continue
        kept.append(rot)
        yield _polished(xa, pb, cen_b, tree, rot, sc, sample, reach)


def _neighbours(cells: np.ndarray, n: int):
    """Vertex adjacency (CSR) of a cell list."""
    import scipy.sparse as sp

    d = cells.shape[1]
    rows = np.concatenate([cells[:, i] for i in range(d) for j in range(d) if i != j])
    cols = np.concatenate([cells[:, j] for i in range(d) for j in range(d) if i != j])
    adj = sp.csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    adj.sum_duplicates()
    return adj


def _assign(x: np.ndarray, ca: np.ndarray, pb: np.ndarray, cb: np.ndarray, tree) -> np.ndarray | None:
    """Nearest vertices of ``b`` for the aligned points ``x`` of ``a``; coincident ones told apart by their neighbours.

    Meshes may keep coincident vertices apart (a surface that touches itself, a crack): the
    nearest point does not say which of them a vertex is, its neighbours do.  ``None`` when
    too many are ambiguous to resolve.
    """
    kk = min(6, len(pb))  # up to six coincident copies told apart
    dist, near = tree.query(x, k=kk)
    dist, near = dist.reshape(len(x), kk), near.reshape(len(x), kk)
    tied = dist[:, 1:] <= dist[:, :1] + 1e-9 * max(float(np.ptp(pb, axis=0).max()), 1e-300) if kk > 1 else None
    idx = near[:, 0].copy()
    if tied is None or not tied.any():
        return idx
    ambiguous = np.flatnonzero(tied.any(axis=1))
    if len(ambiguous) > max(0.1 * len(x), 100):
        return None
    adj_a, adj_b = _neighbours(ca, len(x)), _neighbours(cb, len(pb))
    for _ in range(3):  # neighbours that were ambiguous themselves settle in later passes
        for v in ambiguous:  # few: the coincident vertices of a crack or a self-contact
            options = near[v, : 1 + int(tied[v].sum())]
            mapped = set(idx[adj_a.indices[adj_a.indptr[v] : adj_a.indptr[v + 1]]].tolist())
            overlap = [len(mapped.intersection(adj_b.indices[adj_b.indptr[w] : adj_b.indptr[w + 1]])) for w in options]
            idx[v] = options[int(np.argmax(overlap))]
    return idx


def find_map(a: TriangleMesh | TetMesh, b: TriangleMesh | TetMesh, *, max_levels: int = MAX_LEVELS) -> MeshMap | None:
    """A verified cell-for-cell map from ``a`` (or its midpoint subdivision) onto ``b``, or ``None``.

    Parameters
    ----------
    a, b : TriangleMesh or TetMesh
        Of the same kind (triangle meshes are subdivided, tetrahedral ones only matched as they are).
    max_levels : int
        Midpoint subdivisions of ``a`` tried.

    Returns
    -------
    MeshMap or None
        ``None`` when no correspondence was found (see the module docstring: that proves nothing).
    """
    from scipy.spatial import cKDTree

    if type(a) is not type(b) or not isinstance(a, TriangleMesh | TetMesh):
        return None
    pa, ca = _compact(a.points, a.cells)
    pb, cb = _compact(b.points, b.cells)
    if isinstance(a, TriangleMesh):
        counts = _subdivided_counts(ca, len(pa), max_levels) if len(ca) < len(cb) else [(len(pa), len(ca))]
    else:
        counts = [(len(pa), len(ca))]
    if (len(pb), len(cb)) not in counts:
        return None
    levels = counts.index((len(pb), len(cb)))
    pa, ca = midpoint_subdivided(pa, ca, levels)
    tree = cKDTree(pb)
    rng = np.random.default_rng(0)
    sample = rng.choice(len(pa), size=min(_SAMPLE, len(pa)), replace=False)
    keys_b = _cell_keys(cb, len(pb))
    for aligned in _alignments(pa, ca, pb, cb, tree, sample):
        if aligned is None:
            continue
        x, scale, mirrored = aligned
        idx = _assign(x, ca, pb, cb, tree)
        if idx is None or len(np.unique(idx)) != len(pb):
            continue
        if not np.array_equal(_cell_keys(idx[ca], len(pb)), keys_b):
            continue
        try:
            c_low, c_high, stretch = _distortion(pa, ca, pb, idx[ca], levels)
        except np.linalg.LinAlgError:  # a cell without area: no bound from this map
            logger.info("a cell of %s or %s has no area: no map", a.source, b.source)
            return None
        if not (np.isfinite(c_low) and np.isfinite(c_high) and c_low > 0):
            return None
        return MeshMap(levels, mirrored, scale, c_low, c_high, stretch, len(cb))
    logger.info("no cell-for-cell map found from %s onto %s", a.source, b.source)
    return None
