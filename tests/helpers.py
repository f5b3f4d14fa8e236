"""Small helpers shared by tests."""

from __future__ import annotations

import numpy as np


def rotation(seed: int = 0) -> np.ndarray:
    """A random proper rotation matrix."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def loglog_slope(h: np.ndarray, err: np.ndarray) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def drawn_colours(path, *, saturation: float = 0.35) -> dict[str, int]:
    """Pixels of a PNG figure by dominant colour: ``{"red", "green", "blue", "grey"}`` counts.

    Saturated pixels (max − min channel above ``saturation``) are named by their largest channel;
    the others are grey (background, axes, text).  A blank or all-grey figure has no coloured pixels.
    """
    import matplotlib.image

    rgb = matplotlib.image.imread(str(path))[..., :3].reshape(-1, 3)
    spread = rgb.max(axis=1) - rgb.min(axis=1)
    dominant = np.argmax(rgb, axis=1)
    coloured = spread > saturation
    out = {name: int(np.count_nonzero(coloured & (dominant == i))) for i, name in enumerate(("red", "green", "blue"))}
    out["grey"] = int(np.count_nonzero(~coloured))
    return out
