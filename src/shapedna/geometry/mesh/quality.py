"""What makes a straight simplicial mesh unusable for finite elements, found before assembly.

Each check works on plain arrays and answers with the offending cells, so that
:class:`~shapedna.geometry.TriangleMesh` and :class:`~shapedna.geometry.TetMesh`
refuse them with a message that names the file and the remedy, rather than the
assembly failing later with "singular map" or the spectrum being quietly wrong.

- **Coordinates**: complex numbers (numpy would drop the imaginary part) and
  sizes outside :data:`SIZE_RANGE` (squared and cubed lengths of the metric
  would overflow or underflow float64).
- **Zero area**: :func:`degenerate_triangles` — the shape test ``2·area /
  longest_edge² < tolerance`` and the size test of the assembly (area at the
  rounding level of the coordinates), both computed without overflow.
- **Repeated cells**: :func:`duplicate_cells`, the same vertices listed twice
  (which doubles their area or volume).
"""

from __future__ import annotations

import numpy as np

from ...errors import MeshError
from .topology import entity_ids, sorted_rows

__all__ = [
    "RELATIVE_SIZE_TOLERANCE",
    "SIZE_RANGE",
    "check_coordinates",
    "check_size",
    "degenerate_triangles",
    "duplicate_cells",
    "relative_size_too_small",
    "triangle_shape_ratio",
]

#: The bounding-box diagonal of a mesh must lie in this range: the finite-element metric
#: squares (triangles) or cubes (tetrahedra) lengths, so sizes beyond ~1e±50 leave float64
#: (1e-80 already gives wrong eigenvalues, 1e80 "zero area"); every physical size in SI
#: units lies well inside.
SIZE_RANGE = (1e-30, 1e30)

#: A cell whose measure (``d!`` times) is below this fraction of ``X |J|^(d-1)`` is numerically zero,
#: ``X`` the largest coordinate magnitude and ``|J|`` the cell's Jacobian norm: the measure's rounding
#: error is about ``ε X |J|^(d-1)``, so below ~1e-12 it has no correct digits.  The same test as the
#: assembly's.  It is relative to the coordinates, not to the other cells, so that meshes graded
#: geometrically toward corners (cells 1e-10 the size of the rest, well shaped) are accepted.
RELATIVE_SIZE_TOLERANCE = 1e-12


def _where(source: str) -> str:
    return f" of {source}" if source else ""


def check_coordinates(points: object, *, source: str = "") -> None:
    """Raise :class:`MeshError` if ``points`` holds complex numbers (numpy would silently drop their imaginary part)."""
    if np.iscomplexobj(points):
        raise MeshError(
            f"the vertex coordinates{_where(source)} are complex numbers; a mesh needs real coordinates "
            "(pass the real part explicitly, e.g. points.real, if the imaginary part is rounding noise)"
        )


def check_size(points: np.ndarray, *, source: str = "") -> None:
    """Raise :class:`MeshError` if the bounding-box diagonal of ``points`` lies outside :data:`SIZE_RANGE`.

    Zero extent (all points equal) is left to the degeneracy checks.
    """
    if len(points) == 0:
        return
    lo, hi = SIZE_RANGE
    # scaled by the largest coordinate difference first, so that the norm itself cannot overflow
    extent = points.max(axis=0) - points.min(axis=0)
    top = float(np.max(extent))
    if top == 0.0 or not np.isfinite(top):
        return
    diag = top * float(np.linalg.norm(extent / top))
    if lo <= diag <= hi:
        return
    raise MeshError(
        f"the mesh{_where(source)} measures {diag:.3g} across (bounding-box diagonal); float64 finite elements "
        f"need sizes between {lo:g} and {hi:g} (the metric squares and cubes lengths): rescale the coordinates "
        f"(e.g. multiply them by {10.0 ** -round(np.log10(diag)):g}); eigenvalues scale like 1/size²"
    )


def triangle_shape_ratio(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``2·area / longest_edge²`` of each triangle (about the sine of its smallest angle; 0 if all corners coincide).

    Edge vectors are divided by a power of two per triangle before squaring, which is
    exact, so the ratios are those of the plain formula wherever that does not overflow.
    """
    return _shape_ratio_and_measure(points, cells)[0]


def _shape_ratio_and_measure(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p0, p1, p2 = (points[cells[:, i]] for i in range(3))
    e0, e1, e2 = p1 - p0, p2 - p1, p0 - p2
    big = np.maximum(np.maximum(np.abs(e0).max(axis=1), np.abs(e1).max(axis=1)), np.abs(e2).max(axis=1))
    # a power of two at least as large as every edge component: dividing by it is exact
    scale = np.where(big > 0, np.ldexp(1.0, np.frexp(np.where(big > 0, big, 1.0))[1]), 1.0)
    e0, e1, e2 = e0 / scale[:, None], e1 / scale[:, None], e2 / scale[:, None]
    lmax2 = np.maximum(np.maximum((e0 * e0).sum(axis=1), (e1 * e1).sum(axis=1)), (e2 * e2).sum(axis=1))
    twice_area = np.linalg.norm(np.cross(e0, -e2), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(lmax2 > 0, twice_area / lmax2, 0.0)
    return ratio, twice_area * scale**2


def degenerate_triangles(points: np.ndarray, cells: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of triangles of (numerically) zero area, sorted.

    A triangle is degenerate when it repeats a vertex, when :func:`triangle_shape_ratio`
    is below ``tolerance``, or when :func:`relative_size_too_small` says the assembly
    would find its map singular.
    """
    ratio, twice_area = _shape_ratio_and_measure(points, cells)
    bad = ~(ratio >= tolerance)
    bad |= (cells[:, 0] == cells[:, 1]) | (cells[:, 1] == cells[:, 2]) | (cells[:, 0] == cells[:, 2])
    bad |= relative_size_too_small(points, cells, twice_area)
    return np.flatnonzero(bad)


def relative_size_too_small(points: np.ndarray, cells: np.ndarray, measure_scaled: np.ndarray) -> np.ndarray:
    """Cells whose ``measure_scaled`` (``d!`` times the measure) is at the rounding level of the coordinates.

    That is below :data:`RELATIVE_SIZE_TOLERANCE` times ``X |J|^(d-1)``, ``X`` the largest
    coordinate magnitude of the cells' vertices and ``J`` the Jacobian of the map from the
    reference simplex with the cell's vertices in ascending order (as the assembly builds it).
    """
    if len(cells) == 0:
        return np.zeros(0, dtype=bool)
    srt = sorted_rows(cells)
    jac = points[srt[:, 1:]] - points[srt[:, :1]]  # (m, d, 3)
    d = cells.shape[1] - 1
    used = np.zeros(len(points), dtype=bool)
    used[cells.ravel()] = True  # the vertices of the cells, without sorting them
    size = float(np.max(np.abs(points[used]))) or 1.0
    with np.errstate(over="ignore"):
        reference = size * np.linalg.norm(jac.reshape(len(cells), -1), axis=1) ** (d - 1)
    return ~(measure_scaled > RELATIVE_SIZE_TOLERANCE * reference)


def duplicate_cells(cells: np.ndarray) -> np.ndarray:
    """Cells that repeat an earlier cell's vertex set: ``(n, 2)`` rows ``(cell, first cell with the same vertices)``."""
    if len(cells) < 2:
        return np.zeros((0, 2), dtype=np.intp)
    _unique, inverse = entity_ids(cells)
    first = np.full(inverse.max() + 1, len(cells), dtype=np.intp)
    np.minimum.at(first, inverse, np.arange(len(cells)))
    dup = np.flatnonzero(first[inverse] != np.arange(len(cells)))
    return np.column_stack([dup, first[inverse[dup]]]).astype(np.intp)
