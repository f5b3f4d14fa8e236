"""Built-in implicit surfaces: meshing a zero set at a target edge length, and the genus-2 ``double-torus``."""

from __future__ import annotations

import math

import numpy as np

from ...errors import ShapeSpecError
from ..meshing.sizing import divisions
from .functions import ImplicitFunction, SmoothMin, TorusDistance
from .marching import marching_tetrahedra
from .relax import relax_mesh
from .surface import ImplicitSurface

__all__ = ["double_torus_surface", "implicit_mesh"]


#: Fewest edges around a tube of the double torus.
MIN_RESOLUTION = 8
#: Most grid points of the marching tetrahedra (about 1 GB of temporaries; a mesh of ~1.3M vertices).
MAX_GRID_POINTS = 10_000_000


def implicit_mesh(
    function: ImplicitFunction, lo: np.ndarray, hi: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """A relaxed mesh of ``{F = 0}`` inside the box ``[lo, hi]`` with edges of about ``h``.

    Marching tetrahedra on a grid of spacing ``2h`` (its relaxed edges come out
    half the spacing), offset by an irrational fraction so that grid points do
    not fall on symmetry planes, then :func:`~.relax.relax_mesh`.

    Raises
    ------
    ShapeSpecError
        The grid would have more than :data:`MAX_GRID_POINTS` points.
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    grid = float(np.prod(np.ceil((hi - lo) / (2 * h)) + 1))
    if grid > MAX_GRID_POINTS:
        raise ShapeSpecError(
            f"an implicit surface meshed with h = {h:.3g} needs {grid:.2g} grid points for marching tetrahedra, "
            f"more than {MAX_GRID_POINTS:.0e}; give a larger h (smaller resolution)"
        )
    shift = (math.sqrt(2) - 1) * 0.1 * h
    points, triangles = marching_tetrahedra(function, lo + shift, hi + shift, 2 * h)
    return relax_mesh(function, points, triangles)


def double_torus_surface(
    R: float = 1.0,
    r: float = 0.5,
    d: float = 1.25,
    blend: float = 0.4,
    *,
    h: float | None = None,
    resolution: int | None = None,
) -> ImplicitSurface:
    """A smooth genus-2 surface: two tori of revolution (R, r) centred at ``x = ±d``, joined smoothly.

    The zero set of :class:`~.functions.SmoothMin` of the two tori's signed
    distances with radius ``blend``: the crease where they meet is rounded, and
    χ = −2.  The defaults keep every radius of curvature near 0.5 or more (the
    tube and hole radii, the blend) for an area of about 38, so that 500
    eigenvalues reach the heat trace's asymptotic regime.  ``resolution`` is the
    number of edges around a tube (default 16; ``h``: the edge length).

    Raises
    ------
    ShapeSpecError
        Parameters that make no genus-2 surface, or a mesh too coarse to resolve it.
    """
    if not (all(map(math.isfinite, (R, r, d, blend))) and R > r > 0 and d > 0 and blend > 0):
        raise ShapeSpecError(
            f"a double torus needs finite R > r > 0, d > 0 and blend > 0; got R={R}, r={r}, d={d}, blend={blend}"
        )
    if not 1e-3 * r <= blend < R:
        raise ShapeSpecError(
            f"a double torus needs a blend radius between 1e-3 r and R (a sharper crease is no smooth surface, "
            f"a wider one fills the holes); got blend={blend} with r={r}, R={R}"
        )
    if not d < R + r:
        raise ShapeSpecError(
            f"the two tori must overlap (d < R + r) to make one genus-2 surface; got d={d}, R + r={R + r}"
        )
    n = divisions(2 * math.pi * r, h, resolution, 16, "double torus")
    if n < MIN_RESOLUTION:
        raise ShapeSpecError(
            f"double torus: {n} edges around a tube cannot resolve it; give resolution ≥ {MIN_RESOLUTION} "
            f"(or h ≤ {2 * math.pi * r / MIN_RESOLUTION:.3g})"
        )
    function = SmoothMin(TorusDistance(R, r, (-d, 0.0, 0.0)), TorusDistance(R, r, (d, 0.0, 0.0)), blend)
    margin = r + blend
    hi = np.array([d + R + r + margin, R + r + margin, r + margin])
    points, triangles = implicit_mesh(function, -hi, hi, 2 * math.pi * r / n)
    source = f"double-torus:R={R},r={r},d={d},blend={blend},resolution={n}"
    surface = ImplicitSurface(function, points, triangles, source=source)
    if surface.n_components != 1 or surface.euler_characteristic != -2:
        raise ShapeSpecError(
            f"{source}: the mesh has {surface.n_components} components and χ = {surface.euler_characteristic}, "
            "not one and −2: either the parameters make no genus-2 surface (a blend that closes the holes, a tube "
            "as wide as its hole, tori that do not overlap or that coincide) or the mesh is too coarse for them; "
            "change the parameters or give a larger resolution (smaller h)"
        )
    surface.validate()
    return surface
