"""Isoparametric solids: a tetrahedral mesh whose boundary is pulled onto a known curved surface.

A straight-sided mesh of a curved body (a ball from TetGen, say) has an
``O(h²)`` geometric error that caps the eigenvalue error at ``O(h²)`` for
every element degree.  :class:`CurvedTetMesh` pairs the mesh with a
*projection* onto the true boundary surface; discretized with degree-p
elements, every node on a boundary face (vertices, edge and face nodes) is
moved onto the surface by the projection and the cells become degree-p
curved tetrahedra ``x(ξ) = Σ Nᵢ(ξ) Xᵢ`` — isoparametric elements.  Nodes off
the boundary stay where the straight cell puts them.

This is plain nodal projection: the boundary is interpolated to degree p,
so the curved body misses the true one by ``O(h^(p+1))``.  Measured on the
unit ball (see ``tests/test_solids.py``) the eigenvalue rate is the full
``h^(2p)`` for p = 1, 2 (3.8 for P2) but only ~4 for P3: the leading
interpolation error of the boundary has zero mean over each face only for
even p, so for odd p the volume error, ``O(h^(p+1))``, limits the
eigenvalues.  Extending the boundary displacement harmonically into the
body (tried: one Laplace solve per coordinate) does not change that — it
is the boundary, not the interior.  For the built-in ball, cylinder and
shell use the exact maps (:mod:`shapedna.geometry.parametric.solids`) instead.

Projections are functions ``(N, 3) → (N, 3)`` returning the closest point
(or any point on the surface close to it): :func:`sphere_projection` and
:func:`implicit_projection` (Newton steps onto the zero set of a function
with known gradient) are provided.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..shape import CellGeometry, Shape
from .tet import TetMesh

__all__ = ["CurvedTetMesh", "implicit_projection", "sphere_projection"]

Projection = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class CurvedTetMesh(Shape):
    """A tetrahedral mesh and a projection of boundary nodes onto the true (curved) boundary.

    Attributes
    ----------
    mesh : TetMesh
        Straight-sided mesh; its boundary vertices should lie on (or near) the surface.
    project : callable
        ``(N, 3) → (N, 3)``: the point of the true boundary for each node.
    name : str
        Names the projection in provenance and the content hash.
    """

    dim: ClassVar[int] = 3

    mesh: TetMesh
    project: Projection
    name: str = "projection"
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def source(self) -> str:
        """Provenance: the mesh's source and the projection's name."""
        return f"{self.mesh.source} (curved: {self.name})"

    @property
    def n_components(self) -> int:
        """Connected components of the mesh."""
        return self.mesh.n_components

    @property
    def has_boundary(self) -> bool:
        """Whether the mesh has boundary faces."""
        return self.mesh.has_boundary

    def content_hash(self) -> str:
        """SHA-256 of the mesh's hash and the projection's name."""
        return hashlib.sha256((self.mesh.content_hash() + self.name).encode()).hexdigest()

    def cell_geometry(self) -> CellGeometry:
        """The straight tetrahedra, glued by vertex numbers, with boundary nodes projected onto the surface."""
        return CellGeometry(
            self.mesh.cells, self.mesh.n_points, points=self.mesh.points, boundary_projection=self.project
        )

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The straight mesh's points and tetrahedra."""
        return self.mesh.points, self.mesh.cells

    def transformed(self, matrix: np.ndarray | None = None, offset: Sequence[float] | None = None) -> CurvedTetMesh:
        """Mesh and surface moved by ``x ↦ M x + t`` (M invertible)."""
        m = np.eye(3) if matrix is None else np.asarray(matrix, dtype=np.float64)
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        minv = np.linalg.inv(m)
        proj = self.project

        def moved(x: np.ndarray) -> np.ndarray:
            return proj((x - t) @ minv.T) @ m.T + t

        digest = hashlib.sha256(np.r_[m.ravel(), t].astype("<f8").tobytes()).hexdigest()[:12]
        return CurvedTetMesh(self.mesh.transformed(m, t), moved, name=f"{self.name}∘affine[{digest}]", notes=self.notes)


def sphere_projection(radius: float = 1.0, center: Sequence[float] = (0.0, 0.0, 0.0)) -> Projection:
    """Closest point on the sphere of ``radius`` about ``center``."""
    c = np.asarray(center, dtype=np.float64)

    def project(x: np.ndarray) -> np.ndarray:
        d = np.asarray(x, dtype=np.float64) - c
        return c + radius * d / np.linalg.norm(d, axis=1, keepdims=True)

    return project


def implicit_projection(
    f: Callable[[np.ndarray], np.ndarray],
    grad: Callable[[np.ndarray], np.ndarray],
    *,
    iterations: int = 8,
    tol: float = 1e-14,
) -> Projection:
    """Projection onto the surface ``f(x) = 0`` by Newton steps ``x ← x − f ∇f/|∇f|²``.

    For a point near the surface this converges quadratically to a point of
    the surface along (approximately) the normal: the closest point up to
    ``O(distance²)`` times the curvature, which is all that nodal
    isoparametric geometry needs.

    Parameters
    ----------
    f : callable ``(N, 3) → (N,)``
    grad : callable ``(N, 3) → (N, 3)``
    iterations : int
        Newton steps (at most).
    tol : float
        Stop when ``max |f|`` is below this.
    """

    def project(x: np.ndarray) -> np.ndarray:
        y = np.array(x, dtype=np.float64)
        for _ in range(iterations):
            val = np.asarray(f(y), dtype=np.float64)
            if np.max(np.abs(val), initial=0.0) < tol:
                break
            g = np.asarray(grad(y), dtype=np.float64)
            y -= (val / np.einsum("ij,ij->i", g, g))[:, None] * g
        return y

    return project
