"""Height fields and grayscale images as surfaces ``z = s · f(x, y)``.

The samples are interpolated by a bicubic spline (SciPy's
``RectBivariateSpline`` with no smoothing), which passes through every sample
and has exact derivatives, so the surface — and with it the fingerprint — is
well defined and the FEM converges on it like on any smooth surface.

Colour images are reduced to their luminance ``Y = 0.299 R + 0.587 G + 0.114 B``
(ITU-R BT.601), scaled to ``[0, 1]``; an alpha channel is ignored.  (The
paper's alternative, an image as a 5-D manifold ``(x, y, R, G, B)``, needs a
surface in R⁵ and is not provided.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..._optional import require
from ...errors import MeshError, MeshFormatError
from ..meshing.grids import grid_triangulation
from .maps import SurfaceMap
from .shape import ParametricSurface

__all__ = ["IMAGE_SUFFIXES", "height_field_surface", "read_height_field", "read_image"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif", ".pgm")


def height_field_surface(
    values: np.ndarray,
    *,
    width: float = 1.0,
    scale: float = 0.1,
    resolution: int | None = None,
    name: str = "heightfield",
) -> ParametricSurface:
    """The surface ``(x, y, scale · f(x, y))`` over ``[0, width] × [0, width·(ny−1)/(nx−1)]``.

    Parameters
    ----------
    values : (ny, nx) array
        Samples ``f`` on a regular grid (row ``j`` is ``y_j``, column ``i`` is ``x_i``), at least 4 × 4.
    width : float
        Length of the x side.
    scale : float
        Height scale ``s``.
    resolution : int, optional
        Grid divisions of the longer side of the parameter rectangle (default:
        one per sample interval, at most 128).
    """
    from scipy.interpolate import RectBivariateSpline

    z = np.asarray(values, dtype=np.float64)
    if z.ndim != 2 or min(z.shape) < 4:
        raise MeshError(f"a height field needs a 2-D array of at least 4 × 4 samples, got shape {z.shape}")
    if not np.all(np.isfinite(z)):
        raise MeshError(f"height field {name} contains NaN or infinite samples; fill or crop them first")
    ny, nx = z.shape
    length = width * (ny - 1) / (nx - 1)
    x, y = np.linspace(0, width, nx), np.linspace(0, length, ny)
    spline = RectBivariateSpline(x, y, z.T, kx=3, ky=3, s=0)

    def point(q: np.ndarray) -> np.ndarray:
        return np.column_stack([q[:, 0], q[:, 1], scale * spline.ev(q[:, 0], q[:, 1])])

    def jacobian(q: np.ndarray) -> np.ndarray:
        one, zero = np.ones(len(q)), np.zeros(len(q))
        fu = scale * spline.ev(q[:, 0], q[:, 1], dx=1)
        fv = scale * spline.ev(q[:, 0], q[:, 1], dy=1)
        return np.stack([np.column_stack([one, zero, fu]), np.column_stack([zero, one, fv])], axis=2)

    n = resolution or min(max(nx, ny) - 1, 128)
    longer = max(width, length)
    nu, nv = max(1, round(n * width / longer)), max(1, round(n * length / longer))
    uv, cells = grid_triangulation(np.linspace(0, width, nu + 1), np.linspace(0, length, nv + 1))
    return ParametricSurface.single(
        uv,
        cells,
        SurfaceMap(point, jacobian, name=f"{name}:scale={scale}"),
        source=f"{name}:scale={scale},resolution={n}",
    )


def read_height_field(path: str | Path, *, scale: float = 0.1, resolution: int | None = None) -> ParametricSurface:
    """An image file as the height field ``z = scale · luminance`` over ``[0, 1] × [0, aspect]``."""
    path = Path(path)
    surface = height_field_surface(read_image(path), scale=scale, resolution=resolution, name=path.name)
    return ParametricSurface(surface.patches, source=str(path), notes=("image as height field, BT.601 luminance",))


def read_image(path: str | Path) -> np.ndarray:
    """A grayscale image as a float array in ``[0, 1]`` (colour → BT.601 luminance; needs the ``image`` extra)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"image file not found: {path}")
    pil = require("PIL.Image", extra="image", purpose="reading images")
    try:
        with pil.open(path) as img:
            mode = img.mode
            arr = np.asarray(img.convert("RGB") if mode not in ("L", "I", "I;16", "F") else img, dtype=np.float64)
    except (OSError, ValueError) as err:
        raise MeshFormatError(f"cannot read image {path}: {err}") from err
    if arr.ndim == 3:
        arr = arr[..., :3] @ np.array([0.299, 0.587, 0.114])
    top = {"I;16": 65535.0, "I": float(arr.max()) or 1.0, "F": float(arr.max()) or 1.0}.get(mode, 255.0)
    return arr[::-1] / top  # row 0 of an image is its top; y grows upwards here
