"""Readable labels: short names for sources, and point labels placed so that no two overlap.

:func:`place_labels` is a greedy placement on rings of candidate positions
around each point (most crowded points first): a label goes to the nearest
candidate whose box stays inside the axes and overlaps no other label, no
marker and no leader line of a label placed before it.  A label that finds no
such place is replaced by a number (placed the same way), for a key beside the
plot.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

__all__ = ["display_name", "place_labels", "short_names"]

#: Distances (points) of the candidate positions from the marker's edge; leader lines from the third on.
RINGS = (2.0, 6.0, 12.0, 20.0, 30.0, 42.0, 56.0, 72.0)
#: Further rings tried for numbers.
NUMBER_RINGS = (92.0, 120.0, 155.0, 200.0)
_LEADER_FROM = 2  # ring index from which a leader line joins label and point
# directions, preferred first: right, upper right, up, upper left, left, lower left, down, lower right, in between
_ANGLES = np.deg2rad([0, 45, 90, 135, 180, 225, 270, 315, 22.5, 67.5, 112.5, 157.5, 202.5, 247.5, 292.5, 337.5])
_PATH = re.compile(r"(?:(?<![^\s=,:])[A-Za-z]:)?(?:[^\s:=,/\\]*[/\\])+")


def display_name(source: str) -> str:
    """``source`` without the folders of any path in it.

    ``/data/meshes/cylinder.off`` becomes ``cylinder.off`` and
    ``polygon:/tmp/L.txt`` becomes ``polygon:L.txt``; shape specs such as
    ``torus:R=2,r=1`` are unchanged.
    """
    return _PATH.sub("", str(source))


def short_names(sources: Sequence[str]) -> list[str]:
    """:func:`display_name` of each source, or the whole source where two different sources would look alike."""
    short = [display_name(s) for s in sources]
    owners: dict[str, set[str]] = {}
    for s, name in zip(sources, short, strict=True):
        owners.setdefault(name, set()).add(str(s))
    return [name if len(owners[name]) == 1 else str(s) for s, name in zip(sources, short, strict=True)]


class _Layout:
    """Boxes ``(x0, y0, x1, y1)`` in display pixels taken so far, and the leader segments."""

    def __init__(self, frame: np.ndarray, markers: np.ndarray, marker_r: float, pt: float) -> None:
        self.frame, self.markers, self.marker_r, self.pt = frame, markers, marker_r, pt
        self.boxes: list[np.ndarray] = []
        self.segments: list[tuple[np.ndarray, np.ndarray]] = []

    def candidates(self, p: np.ndarray, size: np.ndarray, rings: Sequence[float], away: np.ndarray | None = None):
        """``(ring index, box)`` around the point ``p`` for a text of ``size`` (w, h), nearest first.

        Within a ring, directions closest to ``away`` (out of a cluster) come first.
        """
        w, h = size
        for ring, r in enumerate(rings):
            angles = _ANGLES[:8] if ring < 2 else _ANGLES
            if away is not None:
                angles = angles[np.argsort(-(np.cos(angles) * away[0] + np.sin(angles) * away[1]), kind="stable")]
            for a in angles:
                c, s = np.cos(a), np.sin(a)
                ox, oy = p + (self.marker_r + r * self.pt) * np.array([c, s])
                x0 = ox if c > 0.38 else ox - w if c < -0.38 else ox - w / 2
                y0 = oy if s > 0.38 else oy - h if s < -0.38 else oy - h / 2
                yield ring, np.array([x0, y0, x0 + w, y0 + h])

    def fits(self, box: np.ndarray, leader: tuple[np.ndarray, np.ndarray] | None, level: int) -> bool:
        """Whether ``box`` (and its leader) stays in the frame and clear of what is taken.

        ``level`` 0 keeps clear of labels, leader lines and markers; 1 of labels and leader lines; 2 of labels.
        """
        f = self.frame
        if box[0] < f[0] + 1 or box[1] < f[1] + 1 or box[2] > f[2] - 1 or box[3] > f[3] - 1:
            return False
        pad = 1.5
        grown = box + np.array([-pad, -pad, pad, pad])
        if any(_overlap(grown, b) for b in self.boxes):
            return False
        if level == 0 and len(self.markers) and np.any(_overlaps(grown, self.markers)):
            return False
        if level <= 1 and any(_crosses(a, b, grown) for a, b in self.segments):
            return False
        if leader is None or level == 2:
            return True
        if any(_crosses(*leader, b) for b in self.boxes):
            return False
        others = self.markers[np.any(np.abs(self.markers[:, :2] + self.marker_r - leader[0]) > 1e-6, axis=1)]
        return level == 1 or not any(_crosses(*leader, b) for b in others)

    def away(self, p: np.ndarray) -> np.ndarray | None:
        """Unit direction from the markers within 50 points of ``p`` towards ``p`` (``None``: no neighbours)."""
        centres = self.markers[:, :2] + self.marker_r
        d = np.linalg.norm(centres - p, axis=1)
        near = (d < 50 * self.pt) & (d > 1e-6)
        if not near.any():
            return None
        v = p - centres[near].mean(axis=0)
        n = float(np.linalg.norm(v))
        return v / n if n > 1e-6 else None

    def find(
        self, p: np.ndarray, size: np.ndarray, rings: Sequence[float], level: int = 0
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None] | None:
        """The nearest free box (see :meth:`fits`) for a text of ``size`` at ``p``, with its leader (``None``: none)."""
        for ring, box in self.candidates(p, size, rings, self.away(p)):
            leader = (p, _nearest(box, p)) if ring >= _LEADER_FROM else None
            if self.fits(box, leader, level):
                return box, leader
        return None

    def take(self, box: np.ndarray, leader: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.boxes.append(box)
        if leader is not None:
            self.segments.append(leader)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])


def _overlaps(a: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    return (a[0] < boxes[:, 2]) & (boxes[:, 0] < a[2]) & (a[1] < boxes[:, 3]) & (boxes[:, 1] < a[3])


def _nearest(box: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The point of ``box`` nearest to ``p``."""
    return np.array([np.clip(p[0], box[0], box[2]), np.clip(p[1], box[1], box[3])])


def _crosses(a: np.ndarray, b: np.ndarray, box: np.ndarray) -> bool:
    """Whether the segment ``a``–``b`` passes through the inside of ``box`` (Liang–Barsky clipping)."""
    d = b - a
    lo, hi = 0.0, 1.0
    for q, dq, low, high in ((a[0], d[0], box[0], box[2]), (a[1], d[1], box[1], box[3])):
        if abs(dq) < 1e-12:
            if not low < q < high:
                return False
            continue
        t0, t1 = sorted(((low - q) / dq, (high - q) / dq))
        lo, hi = max(lo, t0), min(hi, t1)
    return hi - lo > 1e-9


def _text_size(ax, text: str, fontsize: float, renderer, weight: str = "normal") -> np.ndarray:
    t = ax.text(0, 0, text, fontsize=fontsize, fontweight=weight)
    bb = t.get_window_extent(renderer)
    t.remove()
    return np.array([bb.width, bb.height])


def place_labels(
    ax, xy: np.ndarray, labels: Sequence[str], *, fontsize: float = 8.0, marker_size: float = 6.0
) -> list[tuple[int, str]]:
    """Annotate each point ``xy[i]`` (data coordinates) with ``labels[i]`` (empty: none) where it overlaps nothing.

    Call it when everything else is drawn: the axes limits are fixed here.

    Parameters
    ----------
    ax : matplotlib Axes
    xy : (n, 2) array
        The points, in data coordinates.
    labels : sequence of str
        One label per point.
    fontsize : float
        Label size in points.
    marker_size : float
        Diameter of the markers in points (labels keep clear of them).

    Returns
    -------
    list of (int, str)
        ``(number, label)`` of the points that are marked by a number instead of their label, for a key.
    """
    fig = ax.figure
    fig.canvas.draw()  # the final limits (equal aspect) and the axes' place in the figure
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    renderer = fig.canvas.get_renderer()
    pt = fig.dpi / 72.0
    px = ax.transData.transform(np.asarray(xy, dtype=float).reshape(-1, 2))
    r = 0.5 * marker_size * pt
    layout = _Layout(np.array(ax.bbox.extents), np.column_stack([px - r, px + r]), r, pt)
    crowd = (np.linalg.norm(px[:, None] - px[None], axis=2) < 50 * pt).sum(axis=1)
    order = [i for i in np.argsort(-crowd, kind="stable") if labels[i]]
    failed = []
    for i in order:
        spot = layout.find(px[i], _text_size(ax, labels[i], fontsize, renderer), RINGS)
        if spot is None:
            failed.append(i)
            continue
        layout.take(*spot)
        _annotate(ax, xy[i], px[i], labels[i], spot, fontsize, pt)
    key = []
    for number, i in enumerate(sorted(failed), 1):
        text = str(number)
        size = _text_size(ax, text, fontsize, renderer, "bold")
        rings = RINGS + NUMBER_RINGS
        spot = (
            layout.find(px[i], size, rings) or layout.find(px[i], size, rings, 1) or layout.find(px[i], size, rings, 2)
        )
        if spot is None:  # nowhere free: beside the marker all the same
            spot = (next(layout.candidates(px[i], size, RINGS))[1], None)
        layout.take(*spot)
        _annotate(ax, xy[i], px[i], text, spot, fontsize, pt, weight="bold")
        key.append((number, labels[i]))
    return key


def _annotate(ax, point, p: np.ndarray, text: str, spot, fontsize: float, pt: float, weight: str = "normal") -> None:
    """The text with its box's lower left corner at the box of ``spot``, and its leader line if it has one."""
    box, leader = spot
    offset = (box[:2] - p) / pt
    props = None
    if leader is not None:
        w, h = box[2] - box[0], box[3] - box[1]
        rel = ((leader[1][0] - box[0]) / w, (leader[1][1] - box[1]) / h)
        props = {"arrowstyle": "-", "color": "0.45", "lw": 0.6, "shrinkA": 0, "shrinkB": 2.5, "relpos": rel}
    ax.annotate(
        text,
        tuple(point),
        xytext=tuple(offset),
        textcoords="offset points",
        ha="left",
        va="bottom",
        fontsize=fontsize,
        fontweight=weight,
        arrowprops=props,
        annotation_clip=False,
    )
