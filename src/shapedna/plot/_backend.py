"""Matplotlib without a display (Agg), and figure files by extension."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

from .._optional import require

__all__ = ["FORMATS", "check_figure_path", "pyplot", "save"]

#: Figure file formats, by extension.
FORMATS = (".png", ".svg", ".pdf")


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (extra ``plot``)."""
    mpl = require("matplotlib", extra="plot", purpose="plotting")
    mpl.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def check_figure_path(path: str | Path) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it names a figure format; call it before computing what to draw.

    Raises
    ------
    ValueError
        If the extension is not one of :data:`FORMATS`.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"figure file must end in one of {', '.join(FORMATS)}, got {path.name!r}")
    return path


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (format by extension, 150 dpi, tight box) and close it."""
    path = check_figure_path(path)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    pyplot().close(fig)
    return path
