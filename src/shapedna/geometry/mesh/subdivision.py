"""Uniform refinement of closed or open triangle meshes: midpoint (same surface) and Loop (smoothing).

``midpoint_subdivision`` splits every triangle into four at its edge midpoints:
the polyhedral surface, its area and its cone angles are unchanged, only the
mesh gets finer (more degrees of freedom for the same geometry).
``loop_subdivision`` moves the points by Loop's weights (Loop 1987), so the
surface converges to a smooth limit surface and the cone-angle defects
spread out: after a few steps a coarse control mesh of genus g becomes a
smooth-looking surface of the same genus.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...errors import MeshError
from .cones import cone_angle_sums
from .topology import edge_face_incidence, split_triangles
from .triangle import TriangleMesh

__all__ = ["cone_angles", "cone_constant_term", "loop_subdivision", "midpoint_subdivision"]


def midpoint_subdivision(mesh: TriangleMesh, levels: int = 1) -> TriangleMesh:
    """Each triangle split into four at its edge midpoints, ``levels`` times (see :meth:`TriangleMesh.subdivided`)."""
    return mesh.subdivided(levels)


def loop_subdivision(mesh: TriangleMesh, levels: int = 1) -> TriangleMesh:
    """Loop subdivision of a closed manifold triangle mesh, ``levels`` times.

    Raises
    ------
    MeshError
        If the mesh has boundary or non-manifold edges (only the closed rules are implemented).
    """
    points, cells = np.asarray(mesh.points, dtype=np.float64), mesh.cells
    for _ in range(levels):
        edges, tri_edges, counts = edge_face_incidence(cells)
        if np.any(counts != 2):
            raise MeshError(
                f"Loop subdivision needs a closed manifold mesh; {int(np.sum(counts != 2))} edges have "
                "one or more than two triangles (use midpoint_subdivision instead)"
            )
        n = len(points)
        # the vertex opposite each local edge (0,1), (0,2), (1,2) is local vertex 2, 1, 0
        opposite = cells[:, [2, 1, 0]].reshape(-1)
        opp_sum = np.zeros((len(edges), 3))
        np.add.at(opp_sum, tri_edges.ravel(), points[opposite])
        edge_points = 0.375 * points[edges].sum(axis=1) + 0.125 * opp_sum
        adj = sp.coo_array((np.ones(2 * len(edges)), (edges.ravel(), edges[:, ::-1].ravel())), shape=(n, n)).tocsr()
        valence = np.asarray(adj.sum(axis=1)).ravel()
        beta = (0.625 - (0.375 + 0.25 * np.cos(2 * np.pi / valence)) ** 2) / valence
        new_vertices = (1 - valence * beta)[:, None] * points + beta[:, None] * (adj @ points)
        cells = split_triangles(cells, tri_edges, n)
        points = np.vstack([new_vertices, edge_points])
    return TriangleMesh(points, cells, source=f"{mesh.source} (Loop subdivision ×{levels})")


def cone_angles(mesh: TriangleMesh) -> np.ndarray:
    """Total angle of the triangles at each vertex (2π at flat interior points, π at straight boundary points)."""
    return cone_angle_sums(mesh.points, mesh.cells, mesh.n_points)


def cone_constant_term(mesh: TriangleMesh) -> float:
    """The constant term c₀ of the heat trace of the polyhedral surface itself.

    A polyhedral surface is flat away from its vertices; an interior vertex of
    total angle α is a cone contributing ``(4π² − α²)/(24πα)`` and a boundary
    vertex a corner contributing ``(π² − α²)/(24πα)``.  For meshes of a smooth
    surface the defects are small and the sum tends to ``χ/6`` (Gauss–Bonnet:
    the first-order part of each term is the defect over 12π); for a coarse
    polyhedron it can differ from ``χ/6`` by much more than rounding tolerates
    (a cube: 7/18 instead of 1/3).
    """
    return mesh.discrete_constant_term()
