"""The OFF format, read by shapedna itself: plain ``OFF``, comments, ``COFF``/``NOFF``/``CNOFF``/``STOFF``
headers, colours and polygonal faces.

Three parsers, fastest first: one vertex or triangle per line (numpy's C line reader), a plain
triangle file in any layout (the text's tokens), and the general one (every variant and every error
message).  Each of the first two hands the file on unless it proves its layout.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from ..errors import MeshFormatError, UnsupportedFormatError

__all__ = ["POINT_CLOUD_REMEDY", "read_line_triangle_off", "read_off", "read_plain_triangle_off"]

_COMMENT = re.compile(r"#[^\n]*")
#: numpy 2's loadtxt refuses a non-integer in an integer column (numpy 1 truncated it, with a warning).
_LOADTXT_STRICT = int(np.__version__.split(".")[0]) >= 2
_DATA = re.compile(r"\S")
#: A line holding nothing but whitespace (after the comments are stripped).
_BLANK_LINE = re.compile(r"\n[ \t\r\f\v]*\n")

#: What to do with a point cloud (points without faces).
POINT_CLOUD_REMEDY = (
    "a spectrum needs a surface or a solid: reconstruct a mesh from the points first (e.g. screened Poisson "
    "or ball pivoting in MeshLab, Open3D or CGAL) and give that mesh"
)


def read_off(path: str | Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """Parse an OFF file.

    Returns
    -------
    points : (n, 3) float array
    faces : list of (f_k, k) int arrays
        Faces grouped by number of vertices.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")  # -sig: a byte-order mark is not data
    except OSError as err:
        raise MeshFormatError(f"cannot read {path}: {err}") from err
    if "#" in text:
        text = _COMMENT.sub("", text)
    fast = read_line_triangle_off(text)
    if fast is None:
        fast = read_plain_triangle_off(text)
    if fast is not None:
        return fast
    lines = [ln for ln in (s.strip() for s in text.splitlines()) if ln]
    if not lines:
        raise MeshFormatError(f"{path} is empty")
    head = lines[0].split()
    keyword = head[0].upper()
    if not keyword.endswith("OFF"):
        raise MeshFormatError(f"{path} does not start with an OFF header (found {head[0]!r})")
    prefix = keyword[:-3]
    if not set(prefix) <= set("STCN") or "4" in prefix:
        raise MeshFormatError(f"{path}: OFF variant {head[0]!r} is not supported (only 3-D OFF, COFF, NOFF, STOFF)")
    counts = head[1:]
    rest = lines[1:]
    if not counts:
        if not rest:
            raise MeshFormatError(f"{path}: missing vertex/face counts after the OFF header")
        counts, rest = rest[0].split(), rest[1:]
    try:
        nv, nf = int(counts[0]), int(counts[1])
    except (ValueError, IndexError):
        raise MeshFormatError(
            f"{path}: bad counts line {' '.join(counts)!r}; expected 'n_vertices n_faces n_edges'"
        ) from None
    if nv < 0 or nf < 0:
        raise MeshFormatError(f"{path}: negative counts ({nv} vertices, {nf} faces) in the OFF header; fix the header")
    if nf == 0 and nv > 0:
        raise UnsupportedFormatError(f"{path} holds {nv} vertices and no faces: a point cloud; {POINT_CLOUD_REMEDY}")
    if len(rest) < nv + nf:
        raise MeshFormatError(
            f"{path} is truncated: header promises {nv} vertices and {nf} faces, file has {len(rest)} data lines"
        )
    try:
        points = _parse_rows(rest[:nv], float)[:, :3]
    except (ValueError, IndexError):
        raise MeshFormatError(f"{path}: a vertex line does not hold three numbers") from None
    if points.shape[1] != 3:
        raise MeshFormatError(f"{path}: vertices need 3 coordinates, found {points.shape[1]}")
    faces = _parse_faces(rest[nv : nv + nf], path)
    return points, faces


_LEADING_BLANK = re.compile(r"(?:[ \t]*\r?\n)*")
_OFF_HEAD = re.compile(r"\s*OFF\s+(\d+)\s+(\d+)\s+\d+[ \t]*\r?\n")


def read_line_triangle_off(text: str) -> tuple[np.ndarray, list[np.ndarray]] | None:
    """Fastest path: plain ``OFF``, one vertex of three coordinates per line, one triangle per line.

    numpy's C line parser (``loadtxt``) takes 1.8 s for a million vertices and two million
    triangles, against 3.2 s for splitting the text into tokens.  Returns ``None`` (try the
    token path) unless the lines prove that layout and nothing but whitespace follows.
    """
    head = _OFF_HEAD.match(text)
    if head is None:
        return None
    nv, nf = int(head.group(1)), int(head.group(2))
    # fewer lines than rows: not this layout (and loadtxt would warn that a block holds no data);
    # numpy < 2 reads "1.5" as the integer 1 with only a DeprecationWarning: the token path then
    if not _LOADTXT_STRICT or nv <= 0 or nf <= 0 or text.count("\n", head.end()) + 1 < nv + nf:
        return None
    start = _LEADING_BLANK.match(text, head.end()).end()  # blank lines between the header and the data
    stream = io.StringIO(text)
    stream.seek(start)
    try:  # no warning filters: they are process-wide, and files are read in threads (Dask workers)
        # loadtxt warns on blank lines within max_rows (comments stripped leave them): the token path takes those
        blank = _BLANK_LINE.search(text, start - 1)
        if _DATA.search(text, start) is None or (blank is not None and _DATA.search(text, blank.end())):
            return None
        points = np.loadtxt(stream, dtype=np.float64, max_rows=nv, ndmin=2, comments=None)
        if _DATA.search(text, stream.tell()) is None:  # no face rows at all
            return None
        faces = np.loadtxt(stream, dtype=np.intp, max_rows=nf, ndmin=2, comments=None)
    except (ValueError, OverflowError):
        return None
    if points.shape != (nv, 3) or faces.shape != (nf, 4) or not np.all(faces[:, 0] == 3) or stream.read().strip():
        return None
    return points, [faces[:, 1:]]


def read_plain_triangle_off(text: str) -> tuple[np.ndarray, list[np.ndarray]] | None:
    """Fast path for the common case: plain ``OFF``, three coordinates per vertex, only triangles.

    Returns ``None`` (use the general parser) unless the token count proves that layout.
    """
    tokens = text.split()
    if len(tokens) < 4 or tokens[0].upper() != "OFF":
        return None
    try:
        nv, nf = int(tokens[1]), int(tokens[2])
    except ValueError:
        return None
    data = tokens[4:]
    if nv < 0 or nf <= 0 or len(data) != 3 * nv + 4 * nf:
        return None
    try:
        points = np.array(data[: 3 * nv], dtype=np.float64).reshape(nv, 3)
        faces = np.array(data[3 * nv :], dtype=np.intp).reshape(nf, 4)
    except (ValueError, OverflowError):  # OverflowError: an index beyond int64; the general parser says so
        return None
    if not np.all(faces[:, 0] == 3):
        return None
    return points, [faces[:, 1:]]


def _parse_rows(lines: list[str], dtype: type) -> np.ndarray:
    """Rows of numbers; fast path when all rows have the same length, else the common prefix."""
    if not lines:
        return np.zeros((0, 3), dtype=dtype)
    toks = [ln.split() for ln in lines]
    width = min(len(t) for t in toks)
    if all(len(t) == width for t in toks):
        return np.array(" ".join(lines).split(), dtype=dtype).reshape(len(lines), width)
    return np.array([t[:width] for t in toks], dtype=dtype)


def _parse_faces(lines: list[str], path: Path) -> list[np.ndarray]:
    toks = [ln.split() for ln in lines]
    groups: dict[int, list[list[str]]] = {}
    for t in toks:
        try:
            k = int(t[0])
        except ValueError:
            raise MeshFormatError(f"{path}: face line {' '.join(t)!r} does not start with a vertex count") from None
        if k < 3:
            raise MeshFormatError(f"{path}: face line {' '.join(t)!r} has fewer than 3 vertices")
        if len(t) < k + 1:
            raise MeshFormatError(f"{path}: face line {' '.join(t)!r} lists fewer than {k} vertices")
        groups.setdefault(k, []).append(t[1 : k + 1])
    try:
        return [np.array(g, dtype=np.intp) for _, g in sorted(groups.items())]
    except ValueError:
        raise MeshFormatError(f"{path}: a face line holds something that is not a vertex index") from None
    except OverflowError:
        raise MeshFormatError(
            f"{path}: a face line holds a vertex index beyond {np.iinfo(np.intp).max} (the file has far fewer "
            "vertices); fix the face list"
        ) from None
