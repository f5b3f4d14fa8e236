"""Eigenfunctions drawn on their shape: surfaces, or the boundary of a solid, in painter's order.

Each view is an orthographic projection drawn as one 2-D artist whose
triangles are sorted far to near (painter's algorithm), so that the
front of a closed surface hides its back.  Colours are interpolated between the
vertices (Gouraud) and each triangle is shaded by a head light, on both sides
(no orientation needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..geometry.mesh.topology import (
    coincident_labels,
    edge_face_incidence,
    entity_ids,
    is_consistently_oriented,
    local_entities,
    vertex_components,
)
from ._backend import pyplot, save

__all__ = ["VIEWS", "eigenfunction_figure", "plot_eigenfunction", "surface_triangles", "view_basis"]

#: The default views, ``(elevation, azimuth)`` in degrees (matplotlib's convention).
VIEWS = ((20.0, -60.0), (20.0, 60.0), (80.0, 0.0))
_RASTER_ABOVE = 20000  # triangles: more are rasterized in vector formats (PDF/SVG stay small)


def surface_triangles(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, bool]:
    """The triangles to draw — a surface's own, or the boundary faces of a solid — and whether they are closed.

    Tetrahedra and triangles are glued by the position of their vertices (the
    patches and blocks of parametrized shapes are numbered separately), so
    faces shared by two blocks are inside; cells collapsed onto a pole or an
    axis are dropped.  A solid's boundary faces are turned to face outwards;
    so are the triangles of a closed surface whose orientation is consistent.
    Closed means that the back of each triangle is hidden from every view.

    Parameters
    ----------
    points : (n, 3) array
    cells : (m, 3) or (m, 4) int array

    Returns
    -------
    triangles : (b, 3) int array
        Vertex indices into ``points``; facing outwards when ``closed``.
    closed : bool
    """
    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] not in (3, 4):
        raise ValueError(f"cells must be triangles (m, 3) or tetrahedra (m, 4), got shape {cells.shape}")
    labels = coincident_labels(points)
    if cells.shape[1] == 3:
        glued = labels[cells]
        proper = np.all(np.sort(glued, axis=1)[:, 1:] != np.sort(glued, axis=1)[:, :-1], axis=1)
        return _outward_if_closed(points, cells[proper], glued[proper])
    faces = local_entities(cells, 3)  # (m, 4, 3); face j leaves out vertex 3 - j
    opposite = cells[:, ::-1]
    faces, opposite = faces.reshape(-1, 3), opposite.reshape(-1)
    glued = np.sort(labels[faces], axis=1)
    proper = np.all(glued[:, 1:] != glued[:, :-1], axis=1)
    _, inv = entity_ids(glued)
    keep = proper & (np.bincount(inv)[inv] == 1)
    faces, opposite = faces[keep], opposite[keep]
    p = points[faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    inward = np.einsum("ij,ij->i", normal, points[opposite] - p[:, 0]) > 0
    faces[inward] = faces[inward][:, ::-1]
    return faces, True


def _outward_if_closed(points: np.ndarray, tris: np.ndarray, glued: np.ndarray) -> tuple[np.ndarray, bool]:
    """Closed, consistently oriented triangles (``glued``: by position) turned outwards per component."""
    if not len(tris):
        return tris, False
    _, _, counts = edge_face_incidence(glued)
    if np.any(counts != 2) or not is_consistently_oriented(glued):
        return tris, False
    _, component = vertex_components(int(glued.max()) + 1, glued)
    p = points[tris]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))  # 6 × signed volume of each cone
    sign = np.bincount(component[glued[:, 0]], weights=volume)
    flip = sign[component[glued[:, 0]]] < 0
    tris = tris.copy()
    tris[flip] = tris[flip][:, ::-1]
    return tris, True


def view_basis(elev: float, azim: float) -> np.ndarray:
    """Rows: the screen's right and up directions and the direction towards the viewer, for a view (degrees)."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    toward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    return np.vstack([right, np.cross(toward, right), toward])


def _gouraud_artist(verts: np.ndarray, colors: np.ndarray):
    """An artist drawing triangles ``(m, 3, 2)`` in the given order with per-corner colours ``(m, 3, 4)``."""
    from matplotlib.artist import Artist, allow_rasterization

    class GouraudTriangles(Artist):
        @allow_rasterization
        def draw(self, renderer) -> None:
            if not self.get_visible():
                return
            gc = renderer.new_gc()
            self._set_gc_clip(gc)
            renderer.draw_gouraud_triangles(gc, verts, colors, self.axes.transData.frozen())
            gc.restore()
            self.stale = False

    return GouraudTriangles()


def _draw_view(
    ax, tri: np.ndarray, rgba: np.ndarray, basis: np.ndarray, *, closed: bool, half: float, rasterized: bool | None
) -> None:
    """One view: triangles ``(m, 3, 3)`` with corner colours ``(m, 3, 4)``, projected, far to near, lit per face.

    On a closed surface (outward triangles) the triangles facing away are hidden and not drawn.
    """
    proj = tri @ basis.T  # (m, 3, 3): screen x, screen y, depth (larger is nearer)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-300
    front = normal @ basis[2] > 0 if closed else np.ones(len(tri), dtype=bool)
    order = np.flatnonzero(front)[np.argsort(proj[front, :, 2].mean(axis=1), kind="stable")]
    light = basis[2] + 0.45 * basis[1] - 0.3 * basis[0]
    shade = 0.42 + 0.58 * np.abs(normal @ (light / np.linalg.norm(light)))
    lit = rgba.copy()
    lit[..., :3] *= shade[:, None, None]
    artist = _gouraud_artist(np.ascontiguousarray(proj[order, :, :2]), np.ascontiguousarray(lit[order]))
    artist.set_rasterized(len(tri) > _RASTER_ABOVE if rasterized is None else rasterized)
    ax.add_artist(artist)
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.set_axis_off()


def eigenfunction_figure(
    points: np.ndarray,
    cells: np.ndarray,
    values: np.ndarray,
    *,
    title: str = "",
    views: Sequence[tuple[float, float]] = VIEWS,
    rasterized: bool | None = None,
):
    """A scalar field given at the vertices, drawn on the surface (or a solid's boundary) from several views.

    Parameters
    ----------
    points : (n, 3) array
    cells : (m, 3) or (m, 4) int array
        Triangles of a surface or tetrahedra of a solid (its boundary is drawn).
    values : (n,) array
        The field at the points; colours are symmetric about 0 (diverging map).
    title : str
    views : sequence of (elevation, azimuth)
        In degrees, matplotlib's convention.
    rasterized : bool, optional
        Draw the surface as an image inside vector files (PDF, SVG); default: above
        20,000 triangles.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    points, values = np.asarray(points, dtype=float), np.asarray(values, dtype=float)
    if values.shape != (len(points),):
        raise ValueError(f"{values.shape[0]} values for {len(points)} points")
    tris, closed = surface_triangles(points, cells)
    lim = float(np.nanmax(np.abs(values))) or 1.0
    cmap, norm = plt.get_cmap("coolwarm"), plt.Normalize(-lim, lim)
    rgba = cmap(norm(np.nan_to_num(values)))[tris]  # (m, 3, 4): colour at each corner
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    half = 1.02 * float(np.linalg.norm(points - center, axis=1).max()) or 1.0
    tri = points[tris] - center
    fig, axes = plt.subplots(1, len(views), figsize=(3.8 * len(views) + 1.2, 4.2), squeeze=False)
    for ax, (elev, azim) in zip(axes[0], views, strict=True):
        _draw_view(ax, tri, rgba, view_basis(elev, azim), closed=closed, half=half, rasterized=rasterized)
        ax.set_title(f"elev {elev:g}°, azim {azim:g}°", fontsize=8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=norm)
    fig.colorbar(sm, ax=list(axes[0]), shrink=0.7, label="eigenfunction value")
    fig.suptitle(title or "eigenfunction")
    return fig


def plot_eigenfunction(
    points: np.ndarray,
    cells: np.ndarray,
    values: np.ndarray,
    path: str | Path,
    *,
    title: str = "",
    views: Sequence[tuple[float, float]] = VIEWS,
) -> Path:
    """:func:`eigenfunction_figure` written to ``path`` (.png, .svg or .pdf).

    In SVG the surface is an image (SVG has no smooth-shaded triangles: each would take kilobytes).
    """
    rasterized = True if Path(path).suffix.lower() == ".svg" else None
    return save(eigenfunction_figure(points, cells, values, title=title, views=views, rasterized=rasterized), path)
