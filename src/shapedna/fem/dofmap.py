"""Global numbering of the degrees of freedom of a Lagrange space on a simplicial mesh.

DOFs are numbered by entity: first one per used vertex, then ``C(p−1, 1)``
per edge, ``C(p−1, 2)`` per face (tetrahedral meshes), and finally the cell
interiors.  Cells are used with their vertices sorted by global number, which
orients every shared edge and face the same way from both sides.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from ..geometry.mesh.topology import entity_ids, local_entities, present_values, sorted_rows
from .lagrange import LagrangeElement

__all__ = ["DofMap", "build_dofmap", "build_dofmap_by_position", "sorted_cells"]


def sorted_cells(cells: np.ndarray) -> np.ndarray:
    """Cells with their vertex indices sorted ascending (the orientation the DOF map uses)."""
    return sorted_rows(np.asarray(cells))


@dataclass(frozen=True, eq=False)
class DofMap:
    """Cell-to-DOF map of a Lagrange space.

    Attributes
    ----------
    cells : (m, d+1) int array
        Cells with sorted vertices (the geometry must be evaluated on these).
    cell_dofs : (m, n_basis) int array
        Global DOF of each local basis function.
    n_dofs : int
        Number of global DOFs.
    vertex_dofs : (n_points,) int array
        DOF of each mesh vertex, ``-1`` for vertices no cell uses.
    boundary_dofs : (b,) int array
        DOFs on boundary facets (facets belonging to one cell only), sorted.
    n_boundary_facets : int
        Number of boundary facets.
    """

    cells: np.ndarray
    cell_dofs: np.ndarray
    n_dofs: int
    vertex_dofs: np.ndarray
    boundary_dofs: np.ndarray
    n_boundary_facets: int


def build_dofmap(
    n_points: int, cells: np.ndarray, element: LagrangeElement, *, edges: tuple[np.ndarray, np.ndarray] | None = None
) -> DofMap:
    """Number the DOFs of ``element`` on the mesh ``cells``.

    Parameters
    ----------
    n_points : int
        Number of mesh points (some may be unused).
    cells : (m, dim+1) int array
        Simplices; their vertex order does not matter.
    element : LagrangeElement
        The reference element; ``element.dim + 1`` must equal ``cells.shape[1]``.
    edges : ((e, 2), (m, 3)) int arrays, optional
        Triangles only: their edges, numbered already (see :attr:`shapedna.geometry.CellGeometry.edges`).
    """
    dim, p = element.dim, element.degree
    given = cells
    cells = sorted_cells(cells)
    m = len(cells)
    if cells.shape[1] != dim + 1:
        raise ValueError(f"a dim-{dim} element needs cells with {dim + 1} vertices, got {cells.shape[1]}")
    cell_dofs = np.empty((m, element.n_basis), dtype=np.intp)

    used = np.flatnonzero(np.bincount(cells.ravel(), minlength=n_points))  # sorted, without a sort
    vertex_dofs = np.full(n_points, -1, dtype=np.intp)
    vertex_dofs[used] = np.arange(len(used))
    for j, dofs in enumerate(element.entity_dofs[0]):
        cell_dofs[:, dofs[0]] = vertex_dofs[cells[:, j]]
    offset = len(used)

    # facets (entities of dimension dim-1) identify the boundary
    if edges is not None and dim == 2:
        facets, facet_inv = edges[0], _sorted_cell_edges(np.asarray(given), edges[1]).ravel()
    else:
        facet_loc = local_entities(cells, dim)
        facets, facet_inv = entity_ids(facet_loc.reshape(-1, dim))
    facet_count = np.bincount(facet_inv, minlength=len(facets))
    boundary_facets = facets[facet_count == 1]

    boundary: list[np.ndarray] = [vertex_dofs[np.flatnonzero(np.bincount(boundary_facets.ravel(), minlength=n_points))]]
    for edim in range(1, dim):
        per = comb(p - 1, edim)
        if per == 0:  # no DOFs on these entities (edges and faces of P1, faces of P2 solids): nothing to number
            continue
        loc = local_entities(cells, edim + 1)  # (m, n_ent, edim+1)
        n_ent = loc.shape[1]
        if edim == dim - 1:
            ents, inv = facets, facet_inv
        else:
            ents, inv = entity_ids(loc.reshape(-1, edim + 1))
        inv = inv.reshape(m, n_ent)
        if per:
            for j in range(n_ent):
                local = list(element.entity_dofs[edim][j])
                cell_dofs[:, local] = offset + inv[:, j, None] * per + np.arange(per)
            # entities of this dimension lying on the boundary
            if edim == dim - 1:
                on_b = np.flatnonzero(facet_count == 1)
            else:
                sub = local_entities(boundary_facets, edim + 1).reshape(-1, edim + 1)
                on_b = _lookup_rows(ents, sub)
            boundary.append((offset + on_b[:, None] * per + np.arange(per)).ravel())
        offset += len(ents) * per
    per = comb(p - 1, dim)
    if per:
        cell_dofs[:, list(element.entity_dofs[dim][0])] = offset + np.arange(m)[:, None] * per + np.arange(per)
        offset += m * per
    bdofs = present_values(np.concatenate(boundary)) if boundary else np.zeros(0, dtype=np.intp)
    for arr in (cells, cell_dofs, vertex_dofs, bdofs):
        arr.setflags(write=False)
    return DofMap(cells, cell_dofs, int(offset), vertex_dofs, bdofs, len(boundary_facets))


def _lookup_rows(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Indices in ``table`` (sorted unique rows) of the sorted ``rows``."""
    both, inv = entity_ids(np.vstack([table, rows]))
    # table rows are unique and come first, so their ids are a permutation
    pos = np.empty(len(both), dtype=np.intp)
    pos[inv[: len(table)]] = np.arange(len(table))
    return np.unique(pos[inv[len(table) :]])


def _sorted_cell_edges(triangles: np.ndarray, tri_edges: np.ndarray) -> np.ndarray:
    """Edge ids of the local edges ``(0, 1), (0, 2), (1, 2)`` of the *sorted* triangles, from those of the
    triangles as given: local edge ``k`` of a sorted triangle is the one opposite its vertex ``2 − k``, and
    edge ``2 − p`` of a given triangle the one opposite its position ``p``."""
    rows = np.arange(len(triangles))
    top, low = triangles.argmax(axis=1), triangles.argmin(axis=1)
    middle = 3 - top - low
    return np.stack([tri_edges[rows, 2 - top], tri_edges[rows, 2 - middle], tri_edges[rows, 2 - low]], axis=1)


def build_dofmap_by_position(
    node_points: np.ndarray,
    element: LagrangeElement,
    *,
    vertex_ids: np.ndarray | None = None,
    tol: float | None = None,
) -> DofMap:
    """DOF map that glues nodes at the same point of space.

    This is how parametrized surfaces and solids are glued: the two sides of a
    periodic seam, all the nodes of an edge collapsed to a pole, and the
    shared edges (faces) of neighbouring patches map to the same points and
    hence share DOFs — for every degree, with no orientation bookkeeping.
    (Distinct parts that touch would be glued too; parametrizations must not
    self-intersect.)

    Parameters
    ----------
    node_points : (m, n_basis, 3) array
        Position of every local node of every cell (the cell map applied to
        ``element.nodes``).
    element : LagrangeElement
    vertex_ids : (m, dim + 1) int array, optional
        Numbers of the cells' vertices (e.g. parameter vertices of all
        patches, numbered consecutively); ``vertex_dofs`` is then indexed by
        them, otherwise it is empty.
    tol : float, optional
        Gluing distance; default ``1e-9`` times the bounding-box diagonal.

    Returns
    -------
    DofMap
        ``cells`` holds the vertex DOFs of each cell; boundary facets are the
        cell facets (edges of triangles, faces of tetrahedra) whose nodes no
        other cell facet shares, less the collapsed ones.
    """
    from ..geometry.mesh.topology import coincident_labels, entity_ids

    m, nb, _ = node_points.shape
    labels = coincident_labels(node_points.reshape(-1, 3), tol)
    # number the DOFs in entity order (vertex nodes first, then edge nodes, then interiors)
    entity_rank = np.empty(nb, dtype=np.intp)
    for edim, ents in enumerate(element.entity_dofs):
        for dofs in ents:
            entity_rank[list(dofs)] = edim
    order = np.lexsort((np.tile(np.arange(nb), m), np.repeat(np.arange(m), nb), np.tile(entity_rank, m)))
    _, first = np.unique(labels[order], return_index=True)
    numbering = np.empty(labels.max() + 1, dtype=np.intp)
    numbering[labels[order][np.sort(first)]] = np.arange(len(first))
    cell_dofs = numbering[labels].reshape(m, nb)
    n_dofs = len(first)

    # boundary: facets (edges of triangles, faces of tetrahedra; all their nodes) that occur once.
    # Facets whose nodes are not all distinct are collapsed (a pole, an axis) and are not boundary.
    dim = element.dim
    bary = np.column_stack([1.0 - element.nodes.sum(axis=1), element.nodes])  # (nb, dim + 1)
    all_facets = np.vstack(
        [np.sort(cell_dofs[:, np.flatnonzero(np.abs(bary[:, j]) < 1e-12)], axis=1) for j in range(dim + 1)]
    )  # ((dim + 1) m, nodes per facet)
    collapsed = np.any(all_facets[:, 1:] == all_facets[:, :-1], axis=1)
    _, inv = entity_ids(all_facets)
    counts = np.bincount(inv)
    on_boundary = (counts[inv] == 1) & ~collapsed
    bdofs = np.unique(all_facets[on_boundary]) if on_boundary.any() else np.zeros(0, dtype=np.intp)
    vertex_local = [element.entity_dofs[0][i][0] for i in range(dim + 1)]
    cells = np.ascontiguousarray(cell_dofs[:, vertex_local])
    vertex_dofs = np.zeros(0, dtype=np.intp)
    if vertex_ids is not None:
        vertex_dofs = np.full(int(np.max(vertex_ids)) + 1, -1, dtype=np.intp)
        vertex_dofs[np.asarray(vertex_ids).ravel()] = cells.ravel()
    for arr in (cells, cell_dofs, vertex_dofs, bdofs):
        arr.setflags(write=False)
    return DofMap(cells, cell_dofs, n_dofs, vertex_dofs, bdofs, int(on_boundary.sum()))
