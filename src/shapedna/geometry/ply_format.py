"""A PLY reader for the files meshio refuses: vertices and faces, every other element skipped.

meshio stops at elements it does not know (CGAL's ``colored_tetra.ply`` has an ``edge``
element, on which meshio calls ``sys.exit``).  A valid PLY file is read here instead:
ASCII or binary (either byte order), the ``vertex`` element's ``x, y, z`` and the ``face``
element's index list (``vertex_indices`` or ``vertex_index``), other properties and elements
skipped.  Faces are returned grouped by their number of vertices, as :func:`read_off` does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MeshFormatError

__all__ = ["read_ply"]

_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def _header(data: bytes, path: Path) -> tuple[str, list[tuple[str, int, list[tuple]]], int]:
    """Format, elements ``(name, count, properties)`` and the offset of the body."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshFormatError(f"{path} is not a PLY file (no 'ply' ... 'end_header' header)")
    body = data.index(b"\n", end) + 1
    fmt, elements = "", []
    for raw in data[:end].decode("ascii", errors="replace").splitlines()[1:]:
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            if words[1] == "list" and len(words) == 5:
                elements[-1][2].append(("list", words[4], _type(words[2], path), _type(words[3], path)))
            elif len(words) == 3:
                elements[-1][2].append(("scalar", words[2], _type(words[1], path)))
            else:
                raise MeshFormatError(f"{path}: a PLY property line it cannot parse: {raw.strip()!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshFormatError(f"{path}: unknown PLY format {fmt!r}")
    return fmt, elements, body


def _type(name: str, path: Path) -> str:
    if name not in _TYPES:
        raise MeshFormatError(f"{path}: unknown PLY property type {name!r}")
    return _TYPES[name]


def read_ply(path: str | Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """Points ``(n, 3)`` and faces grouped by size of a PLY file (see the module docstring).

    Raises
    ------
    MeshFormatError
        Not a PLY file, a truncated one, or one without ``x, y, z`` vertices.
    """
    path = Path(path)
    data = path.read_bytes()
    fmt, elements, at = _header(data, path)
    points, faces = None, []
    if fmt == "ascii":
        lines = data[at:].decode("ascii", errors="replace").splitlines()
        row = 0
        for name, count, props in elements:
            chunk = lines[row : row + count]
            if len(chunk) < count:
                raise MeshFormatError(f"{path}: truncated PLY ({name}: {len(chunk)} of {count} lines)")
            row += count
            if name == "vertex":
                points = _ascii_vertices(chunk, props, path)
            elif name == "face":
                faces = _ascii_faces(chunk, props, path)
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        for name, count, props in elements:
            if name == "face":
                faces, at = _binary_faces(data, at, count, props, order, path)
                continue
            if any(p[0] == "list" for p in props):
                if points is not None and faces:
                    break  # a list element after the vertices and faces: nothing more is needed
                raise MeshFormatError(f"{path}: PLY element {name!r} with a list property before the faces")
            dtype = np.dtype([(p[1], order + p[2]) for p in props])
            if at + count * dtype.itemsize > len(data):
                raise MeshFormatError(f"{path}: truncated PLY ({name})")
            table = np.frombuffer(data, dtype=dtype, count=count, offset=at)
            at += count * dtype.itemsize
            if name == "vertex":
                points = _xyz(table, [p[1] for p in props], path)
    if points is None:
        raise MeshFormatError(f"{path}: a PLY file without a vertex element")
    return points, faces


def _xyz(table: np.ndarray, names: list[str], path: Path) -> np.ndarray:
    if not {"x", "y", "z"} <= set(names):
        raise MeshFormatError(f"{path}: PLY vertices without x, y, z")
    return np.column_stack([np.asarray(table[c], dtype=np.float64) for c in ("x", "y", "z")])


def _ascii_vertices(lines: list[str], props: list[tuple], path: Path) -> np.ndarray:
    names = [p[1] for p in props]
    if any(p[0] == "list" for p in props):
        raise MeshFormatError(f"{path}: PLY vertices with a list property")
    try:
        table = np.array([line.split()[: len(names)] for line in lines], dtype=np.float64).reshape(-1, len(names))
    except ValueError:
        raise MeshFormatError(f"{path}: PLY vertex lines that are not numbers") from None
    cols = {n: i for i, n in enumerate(names)}
    if not {"x", "y", "z"} <= set(cols):
        raise MeshFormatError(f"{path}: PLY vertices without x, y, z")
    return table[:, [cols["x"], cols["y"], cols["z"]]]


def _index_property(props: list[tuple], path: Path) -> int:
    for i, p in enumerate(props):
        if p[0] == "list" and p[1] in ("vertex_indices", "vertex_index"):
            return i
    raise MeshFormatError(f"{path}: PLY faces without a vertex_indices list")


def _grouped(rows: list[list[int]]) -> list[np.ndarray]:
    by_size: dict[int, list[list[int]]] = {}
    for r in rows:
        by_size.setdefault(len(r), []).append(r)
    return [np.array(v, dtype=np.intp) for _, v in sorted(by_size.items())]


def _ascii_faces(lines: list[str], props: list[tuple], path: Path) -> list[np.ndarray]:
    which = _index_property(props, path)
    rows = []
    for line in lines:
        tokens = line.split()
        at = 0
        for i, p in enumerate(props):
            if p[0] == "list":
                n = int(float(tokens[at]))
                if i == which:
                    rows.append([int(float(t)) for t in tokens[at + 1 : at + 1 + n]])
                at += 1 + n
            else:
                at += 1
    return _grouped(rows)


def _binary_faces(
    data: bytes, at: int, count: int, props: list[tuple], order: str, path: Path
) -> tuple[list[np.ndarray], int]:
    which = _index_property(props, path)
    if len(props) == 1:  # the usual face element: the list alone; all of one size → one structured read
        _, _, ctype, itype = props[0]
        csize, isize = np.dtype(ctype).itemsize, np.dtype(itype).itemsize
        if at + csize <= len(data):
            first = int(np.frombuffer(data, dtype=order + ctype, count=1, offset=at)[0])
            dtype = np.dtype([("n", order + ctype), ("v", order + itype, (first,))])
            if first > 0 and at + count * dtype.itemsize <= len(data):
                table = np.frombuffer(data, dtype=dtype, count=count, offset=at)
                if np.all(table["n"] == first):
                    return [np.asarray(table["v"], dtype=np.intp)], at + count * dtype.itemsize
    rows = []
    for _ in range(count):  # mixed sizes or more properties: record by record
        for i, p in enumerate(props):
            if p[0] == "list":
                _, _, ctype, itype = p
                csize, isize = np.dtype(ctype).itemsize, np.dtype(itype).itemsize
                if at + csize > len(data):
                    raise MeshFormatError(f"{path}: truncated PLY (faces)")
                n = int(np.frombuffer(data, dtype=order + ctype, count=1, offset=at)[0])
                at += csize
                if at + n * isize > len(data):
                    raise MeshFormatError(f"{path}: truncated PLY (faces)")
                if i == which:
                    rows.append(np.frombuffer(data, dtype=order + itype, count=n, offset=at).astype(int).tolist())
                at += n * isize
            else:
                at += np.dtype(p[2]).itemsize
    return _grouped(rows), at
