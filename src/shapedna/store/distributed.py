"""Deprecated: :func:`add_shapes` moved to :mod:`shapedna.batch` (this re-export goes in the next release)."""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["add_shapes"]


def add_shapes(*args: Any, **kwargs: Any) -> tuple[list[int], list[tuple[str, str]]]:
    """Deprecated alias of :func:`shapedna.batch.add_shapes`."""
    warnings.warn(
        "shapedna.store.distributed.add_shapes moved to shapedna.batch.add_shapes; the old import goes in the "
        "next release",
        DeprecationWarning,
        stacklevel=2,
    )
    from ..batch import add_shapes as moved

    return moved(*args, **kwargs)
