"""Mesh size parameters of built-in shapes: ``resolution`` (divisions) or ``h`` (target edge length)."""

from __future__ import annotations

import math

from ...errors import ShapeSpecError

__all__ = ["divisions"]


def divisions(length: float, h: float | None, resolution: int | None, default: int, what: str = "shape") -> int:
    """Number of divisions of ``length``: ``resolution`` if given, else ``ceil(length / h)``, else ``default``."""
    if resolution is not None:
        if int(resolution) < 1:
            raise ShapeSpecError(f"{what}: resolution must be a positive integer, got {resolution}")
        return int(resolution)
    if h is not None:
        if not h > 0:
            raise ShapeSpecError(f"{what}: target edge length h must be positive, got {h}")
        return max(1, math.ceil(length / h))
    return default
