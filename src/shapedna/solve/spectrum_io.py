"""Spectrum files: JSON (lossless), CSV (index, eigenvalue) and the ShapeDNA/LaPy ``.ev`` text format.

The only reader and writer of spectrum files: :func:`write_spectrum`,
:func:`read_spectrum`, and :func:`read_if_spectrum` for inputs that may be a
spectrum or a shape (a NURBS patch is a ``.json`` too).  Eigenfunctions go out
with the mesh, as point data, by :func:`write_eigenfunctions` (VTU, VTK, PLY
through meshio, extra ``io``).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from .._optional import require
from ..errors import SpectrumFormatError
from ..geometry import Shape
from .spectrum import BOUNDARY_CONDITIONS, Spectrum

__all__ = [
    "EIGENFUNCTION_FORMATS",
    "SPECTRUM_FORMATS",
    "check_eigenfunction_path",
    "read_if_spectrum",
    "read_spectrum",
    "write_eigenfunctions",
    "write_spectrum",
]

SPECTRUM_FORMATS = (".json", ".csv", ".ev")
#: Mesh files that :func:`write_eigenfunctions` writes (with the eigenfunctions as point data).
EIGENFUNCTION_FORMATS = (".vtu", ".vtk", ".ply")


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest repr that round-trips float64 exactly


def write_spectrum(spectrum: Spectrum, path: str | Path, *, eigenvectors: bool = False) -> Path:
    """Write ``spectrum`` to ``path``; the format follows the extension (.json, .csv, .ev).

    With ``eigenvectors``, JSON holds them with the vertex map ``vertex_dofs`` and ``.ev`` holds them
    as LaPy does; CSV holds eigenvalues only and refuses them (see :func:`write_eigenfunctions`).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in SPECTRUM_FORMATS:
        raise SpectrumFormatError(
            f"cannot write spectrum as {ext or 'a file without extension'}; use one of {', '.join(SPECTRUM_FORMATS)}"
        )
    if eigenvectors and ext == ".csv":
        raise SpectrumFormatError(CSV_HAS_NO_VECTORS.format(path=path.name))
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True)
    if ext == ".json":
        path.write_text(json.dumps(spectrum.to_dict(eigenvectors=eigenvectors), indent=1) + "\n")
    elif ext == ".csv":
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["index", "eigenvalue"])
            for i, lam in enumerate(spectrum.eigenvalues):
                w.writerow([i, _fmt(lam)])
    else:
        path.write_text(_ev_text(spectrum, eigenvectors=eigenvectors))
    return path


#: Why ``.csv`` and eigenvectors do not go together, and what to use instead.
CSV_HAS_NO_VECTORS = (
    "{path}: CSV holds eigenvalues only; write eigenfunctions to .json or .ev, "
    "or with the mesh to .vtu, .vtk or .ply (point data for ParaView)"
)


def write_eigenfunctions(spectrum: Spectrum, shape: Shape, path: str | Path) -> Path:
    """Write ``shape``'s mesh with the eigenfunctions of ``spectrum`` as point data (VTU, VTK or PLY, by extension).

    The mesh is ``shape.stacked_mesh()``, whose vertices :attr:`Spectrum.vertex_dofs` numbers; the point data
    ``eigenfunction_0``, ``eigenfunction_1``, … are :meth:`Spectrum.vertex_values` (values at the vertices, for
    every degree; NaN at vertices no cell uses).  The eigenvalues are the field data ``eigenvalues`` (VTU, VTK;
    what ParaView shows as field data) or a header comment (PLY, which has no field data and holds surfaces only).
    Written through meshio (extra ``io``).

    Raises
    ------
    SpectrumFormatError
        For another extension, or a solid written to PLY.
    ValueError
        If the spectrum has no eigenvectors, or was computed on another shape.
    """
    path = check_eigenfunction_path(path, dim=shape.dim)
    ext = path.suffix.lower()
    if spectrum.source_hash and spectrum.source_hash != shape.content_hash():
        raise ValueError(f"{path.name}: the spectrum was computed on another shape than {shape.source or 'this one'}")
    points, cells = shape.stacked_mesh()
    kind = {3: "triangle", 4: "tetra"}[cells.shape[1]]
    full = spectrum.vertex_values(len(points))
    meshio = require("meshio", extra="io", purpose="writing eigenfunctions to a mesh file")
    mesh = meshio.Mesh(
        np.asarray(points, dtype=np.float64),
        [(kind, np.asarray(cells, dtype=np.int32 if ext == ".ply" else np.int64))],
        point_data={f"eigenfunction_{j}": full[:, j] for j in range(full.shape[1])},
    )
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True)
    _write_with_eigenvalues(meshio, path, mesh, np.asarray(spectrum.eigenvalues, dtype=np.float64))
    return path


def check_eigenfunction_path(path: str | Path, *, dim: int) -> Path:
    """``path`` if :func:`write_eigenfunctions` can write a shape of dimension ``dim`` there (check before computing).

    Raises
    ------
    SpectrumFormatError
        For an extension not in :data:`EIGENFUNCTION_FORMATS`, or a solid (``dim`` 3) to PLY.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in EIGENFUNCTION_FORMATS:
        raise SpectrumFormatError(
            f"cannot write eigenfunctions as {ext or 'a file without extension'}; "
            f"use one of {', '.join(EIGENFUNCTION_FORMATS)}"
        )
    if ext == ".ply" and dim == 3:
        raise SpectrumFormatError(f"{path.name}: PLY holds surfaces, not solids; write the solid to .vtu or .vtk")
    return path


def _write_with_eigenvalues(meshio, path: Path, mesh, eigenvalues: np.ndarray) -> None:
    """``meshio.write`` plus the eigenvalues, which meshio 5 does not write as field data itself.

    VTU: a ``<FieldData>`` element first in the grid.  Legacy VTK: a ``FIELD`` block between the cells and the
    point data (where VTK's reader and meshio's take it as field data), found by writing the mesh once without
    its point data.  PLY: a ``comment eigenvalues: …`` header line.
    """
    ext = path.suffix.lower()
    if ext == ".vtk":
        meshio.write(path, meshio.Mesh(mesh.points, mesh.cells))
        head = path.read_bytes()
    meshio.write(path, mesh)
    data = path.read_bytes()
    if ext == ".vtu":
        field = (
            f'<FieldData><DataArray type="Float64" Name="eigenvalues" NumberOfTuples="{len(eigenvalues)}" '
            f'format="ascii">{" ".join(_fmt(x) for x in eigenvalues)}</DataArray></FieldData>'
        )
        m = re.search(rb"<UnstructuredGrid[^>]*>", data)
        data = data[: m.end()] + field.encode() + data[m.end() :]
    elif ext == ".vtk":
        if not data.startswith(head):
            raise SpectrumFormatError(f"{path.name}: unexpected VTK layout from meshio {meshio.__version__}")
        block = f"FIELD FieldData 1\neigenvalues 1 {len(eigenvalues)} double\n".encode()
        binary = b"\nBINARY\n" in head[:200]
        block += eigenvalues.astype(">f8").tobytes() if binary else " ".join(_fmt(x) for x in eigenvalues).encode()
        data = head + block + b"\n" + data[len(head) :]
    else:
        first = data.index(b"\n", data.index(b"format")) + 1
        data = (
            data[:first]
            + ("comment eigenvalues: " + " ".join(_fmt(x) for x in eigenvalues) + "\n").encode()
            + data[first:]
        )
    path.write_bytes(data)


def _ev_text(s: Spectrum, *, eigenvectors: bool) -> str:
    t = s.timings
    lines = [
        f" Creator: shapedna {s.version}",
        f" File: {s.source}",
        " Refine: 0",
        f" Degree: {s.degree}",
        f" Dimension: {s.dim}",
        f" DoF: {s.n_dofs}",
        f" NumEW: {len(s)}",
        f" Boundary: {s.boundary}",
        "",
        f" {'Area' if s.dim == 2 else 'Volume'}: {_fmt(s.measure)}",
        "",
        f" Time(Pre) : {t.get('load', 0.0):.4f}",
        f" Time(calcAB) : {t.get('assemble', 0.0):.4f}",
        f" Time(calcEW) : {t.get('factorize', 0.0) + t.get('lanczos', 0.0) + t.get('check', 0.0):.4f}",
        "",
        "Eigenvalues:",
        "{ " + " ; ".join(_fmt(x) for x in s.eigenvalues) + " }",
        "",
    ]
    if eigenvectors and s.eigenvectors is not None:
        ev = s.eigenvectors
        lines += ["Eigenvectors:", f"sizes: {ev.shape[0]} {ev.shape[1]}", ""]
        cols = ["(" + ",".join(_fmt(x) for x in ev[:, j]) + ")" for j in range(ev.shape[1])]
        lines.append("{ " + " ;\n".join(cols) + " }")
    return "\n".join(lines) + "\n"


def read_spectrum(path: str | Path) -> Spectrum:
    """Read a spectrum written by :func:`write_spectrum` (.json or .ev; .ev may come from LaPy/ShapeDNA)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"spectrum file not found: {path}")
    ext = path.suffix.lower()
    text = path.read_text()
    if ext == ".json":
        try:
            return Spectrum.from_dict(json.loads(text))
        except (json.JSONDecodeError, TypeError, ValueError) as err:
            raise SpectrumFormatError(f"{path} is not a shapedna spectrum JSON: {err}") from err
    if ext == ".ev":
        m = re.search(r"Eigenvalues:\s*\{([^}]*)\}", text)
        if not m:
            raise SpectrumFormatError(f"{path} has no 'Eigenvalues: {{ ... }}' block")
        vals = np.array([float(x) for x in m.group(1).split(";") if x.strip()])

        def field(name: str, default: str) -> str:
            f = re.search(rf"^\s*{name}\s*:\s*(\S+)", text, re.MULTILINE)
            return f.group(1) if f else default

        dim = int(field("Dimension", "2"))
        measure = float(field("Area" if dim == 2 else "Volume", "nan"))
        bc = field("Boundary", "neumann").lower()
        return Spectrum(
            eigenvalues=vals,
            degree=int(field("Degree", "1")),
            n_dofs=int(field("DoF", "0")),
            boundary=bc if bc in BOUNDARY_CONDITIONS else "neumann",
            measure=measure,
            dim=dim,
            source=field("File", str(path)),
        )
    raise SpectrumFormatError(f"cannot read spectra from {ext or 'files without extension'}; use .json or .ev")


def read_if_spectrum(source: str | Path | object) -> Spectrum | None:
    """The spectrum in ``source`` if it is a spectrum JSON file, else ``None`` (it is a shape).

    A ``.json`` file holding an object with an ``"eigenvalues"`` key is a
    spectrum (read with :meth:`Spectrum.from_dict`, whose errors propagate);
    any other input — a mesh file, a NURBS JSON, a shape spec, a loaded shape
    object, a file that is not JSON — is not.
    """
    path = Path(str(source))
    if path.suffix.lower() != ".json" or not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError:
        return None
    return Spectrum.from_dict(data) if isinstance(data, dict) and "eigenvalues" in data else None
