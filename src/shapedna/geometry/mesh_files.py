"""Mesh files: reading surface and volume meshes, writing OFF.

OFF (including comments, ``COFF``/``NOFF``/``CNOFF`` headers, colours and
polygonal faces) is read by shapedna itself; OBJ, PLY, STL, VTK, VTU and the
other formats meshio knows go through meshio (extra ``io``).  Quads and
polygons are triangulated — quads along their shorter diagonal, larger
polygons by ear clipping in their best-fit plane — and the mesh's ``notes``
say so.
"""

from __future__ import annotations

import logging
import re
import warnings
from pathlib import Path

import numpy as np

from .._optional import require
from ..errors import MeshError, MeshFormatError
from .mesh.tet import TetMesh
from .mesh.triangle import TriangleMesh

__all__ = ["MESHIO_SURFACE_TYPES", "read_mesh", "read_off", "triangulate_faces", "write_off"]

logger = logging.getLogger(__name__)

MESHIO_SURFACE_TYPES = ("triangle", "quad", "polygon")
_COMMENT = re.compile(r"#[^\n]*")


def read_mesh(path: str | Path, *, allow_degenerate: bool = False) -> TriangleMesh | TetMesh:
    """Read a mesh file: a :class:`TriangleMesh` for surfaces, a :class:`TetMesh` for volume meshes.

    Parameters
    ----------
    path : str or Path
        ``.off`` is read natively; other extensions via meshio.
    allow_degenerate : bool
        Passed to :class:`TriangleMesh`.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    MeshFormatError
        The file is not a readable surface mesh.
    MeshError
        The mesh it holds is invalid.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if path.suffix.lower() == ".off":
        points, faces = read_off(path)
    else:
        points, faces, tets = _read_meshio(path)
        if not faces:
            return TetMesh(points, tets, source=str(path))
    tris, notes = triangulate_faces(points, faces)
    for note in notes:
        logger.info("%s: %s", path.name, note)
    return TriangleMesh(points, tris, source=str(path), notes=tuple(notes), allow_degenerate=allow_degenerate)


def write_off(mesh: TriangleMesh, path: str | Path) -> Path:
    """Write ``mesh`` as an OFF file with coordinates that round-trip exactly (17 significant digits)."""
    path = Path(path)
    with path.open("w") as fh:
        fh.write(f"OFF\n{mesh.n_points} {mesh.n_cells} 0\n")
        np.savetxt(fh, mesh.points, fmt="%.17g")
        np.savetxt(fh, np.column_stack([np.full(mesh.n_cells, 3), mesh.cells]), fmt="%d")
    return path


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
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise MeshFormatError(f"cannot read {path}: {err}") from err
    if "#" in text:
        text = _COMMENT.sub("", text)
    fast = _read_plain_triangle_off(text)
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


def _read_plain_triangle_off(text: str) -> tuple[np.ndarray, list[np.ndarray]] | None:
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
    if len(data) != 3 * nv + 4 * nf:
        return None
    try:
        points = np.array(data[: 3 * nv], dtype=np.float64).reshape(nv, 3)
        faces = np.array(data[3 * nv :], dtype=np.intp).reshape(nf, 4)
    except ValueError:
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


def _read_meshio(path: Path) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None]:
    """Points, surface faces grouped by size, and tetrahedra (or None) of a file meshio reads."""
    meshio = require("meshio", extra="io", purpose=f"reading {path.suffix or 'this'} files")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            m = meshio.read(path)
    except Exception as err:  # meshio raises many types; turn them into one
        raise MeshFormatError(f"cannot read {path}: {type(err).__name__}: {err}") from err
    points = np.asarray(m.points, dtype=np.float64)
    tets = [np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type == "tetra"]
    if any(c.type.startswith("tetra") and c.type != "tetra" for c in m.cells):
        raise MeshFormatError(f"{path} holds higher-order tetrahedra; only linear 'tetra' cells are read")
    if tets:  # a volume mesh: boundary triangles stored alongside are not the shape
        return points, [], np.vstack(tets)
    faces = [np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type in MESHIO_SURFACE_TYPES]
    faces += [
        np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type.startswith("polygon") and c.type != "polygon"
    ]
    if not faces:
        kinds = ", ".join(sorted({c.type for c in m.cells})) or "none"
        raise MeshFormatError(f"{path} holds neither surface triangles nor tetrahedra (cell types: {kinds})")
    return points, faces, None


def triangulate_faces(points: np.ndarray, faces: list[np.ndarray]) -> tuple[np.ndarray, list[str]]:
    """Triangles from faces grouped by size, and notes on what was triangulated.

    Quads are split along the shorter diagonal; faces with more vertices by ear
    clipping in the plane of the face (Newell normal), which handles
    non-convex polygons.
    """
    tris: list[np.ndarray] = []
    notes: list[str] = []
    for group in faces:
        if group.size == 0:
            continue
        k = group.shape[1]
        if group.min() < 0 or group.max() >= len(points):
            raise MeshError(
                f"face vertex indices must lie in [0, {len(points) - 1}], found {group.min()}..{group.max()}"
            )
        if k == 3:
            tris.append(group)
        elif k == 4:
            p = points[group]
            d02 = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
            d13 = np.linalg.norm(p[:, 3] - p[:, 1], axis=1)
            use02 = d02 <= d13
            a = np.where(use02[:, None], group[:, [0, 1, 2]], group[:, [0, 1, 3]])
            b = np.where(use02[:, None], group[:, [0, 2, 3]], group[:, [1, 2, 3]])
            tris += [a, b]
            notes.append(f"triangulated {len(group)} quads along their shorter diagonal")
        else:
            out = [_ear_clip(points, f) for f in group]
            tris.append(np.vstack(out))
            notes.append(f"triangulated {len(group)} {k}-gons by ear clipping")
    if not tris:
        return np.zeros((0, 3), dtype=np.intp), notes
    return np.vstack(tris), notes


def _ear_clip(points: np.ndarray, face: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of one polygonal face, in the plane of its Newell normal."""
    from .meshing.polygon import ear_clip

    p3 = points[face]
    normal = np.sum(np.cross(p3, np.roll(p3, -1, axis=0)), axis=0)  # Newell
    axis = int(np.argmax(np.abs(normal)))
    p = p3[:, [i for i in range(3) if i != axis]]
    signed_area = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    if signed_area < 0:  # make the projected polygon counter-clockwise
        p = p[:, ::-1]
    try:
        tris = ear_clip(p)
    except MeshError:
        raise MeshError(f"polygon face {face.tolist()} is not simple; cannot triangulate it") from None
    return face[np.array(tris, dtype=np.intp)]
