"""What a client may send: files checked by suffix and content, shape specs through the spec parser only.

Nothing a client sends is ever used as a path: an upload is written under a random name in a private
folder (:func:`private_folder`), its own name kept only as a label (:func:`upload_label`), and a shape
spec must name a built-in shape (``polygon:FILE``, which opens a file, is refused).
"""

from __future__ import annotations

import os
import re
import secrets
import tempfile
from pathlib import Path

from ..errors import ShapeSpecError, UnsupportedFormatError
from ..geometry.io import SHAPE_FILE_SUFFIXES
from ..geometry.parametric.heightfield import IMAGE_SUFFIXES

__all__ = [
    "MAX_RESOLUTION",
    "UPLOAD_SUFFIXES",
    "UploadError",
    "check_resolution",
    "check_spec",
    "check_upload",
    "private_folder",
    "upload_label",
    "write_private",
]

#: Suffixes the service accepts: every file ``shapedna spectrum`` reads (meshes, NURBS, CAD, images) and
#: spectrum files (``.json`` is a spectrum file or a NURBS patch, told apart by its content as the CLI does).
UPLOAD_SUFFIXES = tuple(sorted({*SHAPE_FILE_SUFFIXES, *IMAGE_SUFFIXES, ".ev"}))

_TEXT_SUFFIXES = {".off", ".obj", ".json", ".ev", ".mesh", ".step", ".stp", ".iges", ".igs", ".brep", ".brp"}
_MAGIC = {
    ".ply": (b"ply",),
    ".png": (b"\x89PNG\r\n\x1a\n",),
    ".jpg": (b"\xff\xd8\xff",),
    ".jpeg": (b"\xff\xd8\xff",),
    ".gif": (b"GIF87a", b"GIF89a"),
    ".bmp": (b"BM",),
    ".tif": (b"II*\x00", b"MM\x00*"),
    ".tiff": (b"II*\x00", b"MM\x00*"),
    ".pgm": (b"P2", b"P5"),
    ".step": (b"ISO-10303-21",),
    ".stp": (b"ISO-10303-21",),
    ".vtk": (b"# vtk DataFile",),
    ".msh": (b"$MeshFormat",),
    ".3dm": (b"3D Geometry File Format",),
}


class UploadError(UnsupportedFormatError):
    """An upload the service refuses before any reader sees it (its suffix or its content)."""


def upload_label(filename: str | None) -> str:
    """A client's file name reduced to a label: its last component, printable characters only (never a path)."""
    name = (filename or "").replace("\\", "/").rsplit("/", 1)[-1]
    name = re.sub(r"[^\w.+-]", "_", name).lstrip(".")
    return name[:120] or "upload"


def check_upload(filename: str | None, head: bytes, size: int) -> str:
    """The upload's suffix (lower case) if its name and first bytes agree with a format the service reads.

    Raises
    ------
    UploadError
        No or an unknown suffix, an empty file, or content that cannot be that format (a binary file
        named ``.off``, a PNG that does not start as one, an STL of the wrong size …).
    """
    label = upload_label(filename)
    suffix = Path(label).suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        raise UploadError(
            f"{label}: not a file the service reads (suffix {suffix or 'none'}); "
            f"send one of {', '.join(UPLOAD_SUFFIXES)}"
        )
    if size == 0:
        raise UploadError(f"{label} is empty")
    if suffix in _MAGIC and not any(head.startswith(m) or head.lstrip().startswith(m) for m in _MAGIC[suffix]):
        raise UploadError(f"{label}: its content does not start as a {suffix} file does; send the file itself")
    if suffix in _TEXT_SUFFIXES and b"\x00" in head:
        raise UploadError(f"{label}: a {suffix} file is text, but this one holds binary data")
    if suffix == ".stl" and not head.lstrip().lower().startswith(b"solid"):
        if size < 84 or (size - 84) % 50 != 0 or int.from_bytes(head[80:84], "little") * 50 + 84 != size:
            raise UploadError(
                f"{label}: neither a text STL ('solid' …) nor a binary STL (its triangle count does not match "
                "its size): the file is truncated or of another kind"
            )
    if suffix == ".json" and head.lstrip()[:1] not in (b"{", b"["):
        raise UploadError(f"{label}: a .json upload must be a spectrum file or a NURBS patch (a JSON object)")
    return suffix


def check_spec(spec: str) -> str:
    """``spec`` if it names a built-in shape (``sphere``, ``torus:R=2,r=0.5`` …), checked by the spec parser.

    Raises
    ------
    ShapeSpecError
        Anything else — a path, ``polygon:FILE`` (it reads a file), an unknown shape or parameter.
    """
    from ..geometry.catalog import parse_shape_spec

    text = spec.strip()
    if not text or len(text) > 400:
        raise ShapeSpecError("a shape spec is a built-in shape's name with parameters, e.g. 'torus:R=2,r=0.5'")
    if text.lower().startswith("polygon:"):
        raise ShapeSpecError("polygon:FILE reads a file on the server; upload the shape instead")
    _, params = parse_shape_spec(text)  # raises ShapeSpecError for anything but a built-in shape
    check_resolution(params.get("resolution"))
    return text


#: The finest resolution a client may ask for (the sphere at 400 has 3.2M triangles): beyond it the mesh alone
#: would take the worker's memory before the memory estimate could refuse the job.
MAX_RESOLUTION = 400


def check_resolution(resolution: object) -> None:
    """Refuse a resolution above :data:`MAX_RESOLUTION` (ShapeSpecError)."""
    if resolution is not None and float(resolution) > MAX_RESOLUTION:  # type: ignore[arg-type]
        raise ShapeSpecError(f"resolution {resolution} is finer than the service allows ({MAX_RESOLUTION})")


def private_folder(parent: str | Path | None = None) -> Path:
    """A new folder only this user can enter (mode 700), under ``parent`` or the system's temporary folder."""
    return Path(tempfile.mkdtemp(prefix="shapedna-web-", dir=parent))


def write_private(folder: Path, data: bytes, suffix: str) -> Path:
    """Write ``data`` to ``folder`` under a random name with ``suffix`` (created exclusively, mode 600)."""
    path = folder / f"{secrets.token_hex(16)}{suffix}"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(data)
    return path
