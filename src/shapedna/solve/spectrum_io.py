"""Spectrum files: JSON (lossless), CSV (index, eigenvalue) and the ShapeDNA/LaPy ``.ev`` text format.

The only reader and writer of spectrum files: :func:`write_spectrum` (and
:func:`spectrum_text`, the same text for standard output), :func:`read_spectrum`,
and :func:`read_if_spectrum` for inputs that may be a spectrum or a shape (a
NURBS patch is a ``.json`` too).  LaPy 1.7 reads the ``.ev`` files written here
(``lapy.io.read_ev``) and they read LaPy's: LaPy's reader converts the values of
``Creator``, ``File`` and ``User`` to integers, so shapedna writes its name and
the source under ``Program`` and ``Source``, which LaPy skips.  Eigenfunctions go
out with the mesh, as point data, by :func:`write_eigenfunctions` (VTU, VTK, PLY
through meshio, extra ``io``).
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._optional import require
from ..errors import SpectrumFormatError
from ..geometry import Shape
from .spectrum import BOUNDARY_CONDITIONS, Spectrum, not_ascending

__all__ = [
    "EIGENFUNCTION_FORMATS",
    "SPECTRUM_FORMATS",
    "check_eigenfunction_path",
    "read_if_spectrum",
    "read_spectrum",
    "spectrum_text",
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
    A missing folder of ``path`` is created.
    """
    path = Path(path)
    if eigenvectors and path.suffix.lower() == ".csv":
        raise SpectrumFormatError(CSV_HAS_NO_VECTORS.format(path=path.name))
    text = spectrum_text(spectrum, path.suffix.lower().lstrip("."), eigenvectors=eigenvectors)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True)
    with path.open("w", newline="") as fh:
        fh.write(text)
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


def spectrum_text(spectrum: Spectrum, fmt: str, *, eigenvectors: bool = False) -> str:
    """The text of a spectrum file of format ``fmt`` (``"json"``, ``"csv"`` or ``"ev"``), e.g. for standard output."""
    if f".{fmt}" not in SPECTRUM_FORMATS:
        raise SpectrumFormatError(
            f"cannot write a spectrum as {fmt or 'a file without extension'}; use one of {', '.join(SPECTRUM_FORMATS)}"
        )
    if fmt == "json":
        return json.dumps(spectrum.to_dict(eigenvectors=eigenvectors), indent=1) + "\n"
    if fmt == "csv":
        if eigenvectors:
            raise SpectrumFormatError(CSV_HAS_NO_VECTORS.format(path="standard output"))
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(["index", "eigenvalue"])
        for i, lam in enumerate(spectrum.eigenvalues):
            w.writerow([i, _fmt(lam)])
        return out.getvalue()
    return _ev_text(spectrum, eigenvectors=eigenvectors)


def _ev_text(s: Spectrum, *, eigenvectors: bool) -> str:
    t = s.timings
    lines = [
        f" Program: shapedna {s.version}",
        f" Source: {s.source}",
        " Refine: 0",
        *([f" Degree: {s.degree}"] if s.degree is not None else []),
        *([" Exact: yes"] if s.exact else []),
        f" Dimension: {s.dim}",
        f" DoF: {s.n_dofs}",
        f" NumEW: {len(s)}",
        f" Boundary: {s.boundary}",
        f" Has boundary: {'yes' if s.has_boundary else 'no'}",
        f" Components: {s.n_components}",
        *([f" Recipe: {s.recipe}"] if s.recipe else []),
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
    if s.errors is not None:  # shapedna's own block (LaPy skips it): the estimated error of each eigenvalue
        lines += ["Errors:", "{ " + " ; ".join(_fmt(x) for x in s.errors) + " }", ""]
    if eigenvectors and s.eigenvectors is not None:
        ev = s.eigenvectors
        lines += ["Eigenvectors:", f"sizes: {ev.shape[0]} {ev.shape[1]}", ""]
        cols = ["(" + ",".join(_fmt(x) for x in ev[:, j]) + ")" for j in range(ev.shape[1])]
        lines.append("{\n" + " ;\n".join(cols) + " }")  # '{' alone: LaPy strips the brackets only then
    return "\n".join(lines) + "\n"


def read_spectrum(path: str | Path) -> Spectrum:
    """Read a spectrum file: shapedna's JSON, or a ``.ev`` file from shapedna, LaPy or ShapeDNA.

    A file that states no element degree (or ``"degree": null``) holds values of unknown
    discretization — another tool's FEM eigenvalues, say (LaPy's ``write_ev`` writes a degree
    only when it is given one) — which carry no error bounds, so the same-shape rule never
    gives them a verdict.  Exact eigenvalues say so: ``"exact": true`` (JSON) or
    ``Exact: yes`` (.ev), as shapedna writes them.  A Dirichlet spectrum that does not say
    whether its shape has a boundary has one.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"spectrum file not found: {path}")
    ext = path.suffix.lower()
    if ext == ".json":
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise SpectrumFormatError(f"{path} is not a shapedna spectrum JSON: {err}") from None
        return _from_json(data, path)
    if ext == ".ev":
        return _from_ev(_ev_fields(path), path)
    raise SpectrumFormatError(f"cannot read spectra from {ext or 'files without extension'}; use .json or .ev")


def _from_json(data: Any, path: Path) -> Spectrum:
    """:meth:`Spectrum.from_dict` of a file's data, with its gaps filled and its errors naming the file."""
    if not isinstance(data, dict):
        raise SpectrumFormatError(f"{path} is not a shapedna spectrum JSON (no object with 'eigenvalues')")
    data = dict(data)
    if isinstance(data.get("boundary"), str):
        data["boundary"] = data["boundary"].lower()
    if "has_boundary" not in data and data.get("boundary") == "dirichlet":
        data["has_boundary"] = True  # Dirichlet conditions need a boundary
    data.setdefault("source", str(path))
    try:
        spectrum = Spectrum.from_dict(data)
    except (TypeError, ValueError, KeyError) as err:
        raise SpectrumFormatError(f"{path} is not a readable spectrum: {' '.join(str(err).split())}") from None
    return _ascending(spectrum, path)


def _ev_fields(path: Path) -> dict[str, Any]:
    """The header fields (``Key: value``) and the eigenvalues of a ``.ev`` file."""
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise SpectrumFormatError(f"{path} is not a text file, so not a .ev spectrum") from None
    m = re.search(r"Eigenvalues:\s*\{([^}]*)\}", text)
    if not m:
        raise SpectrumFormatError(f"{path} has no 'Eigenvalues: {{ ... }}' block, so it is not a .ev spectrum")
    try:
        values = np.array([float(x) for x in m.group(1).split(";") if x.strip()])
    except ValueError as err:
        raise SpectrumFormatError(f"{path}: an eigenvalue is not a number ({err})") from None
    header = text[: m.start()]
    fields = {k.strip(): v.strip() for k, v in re.findall(r"^\s*([A-Za-z][\w() ]*?)\s*:[ \t]*(.*)$", header, re.M)}
    fields["eigenvalues"] = values
    errors = re.search(r"^Errors:\s*\{([^}]*)\}", text, re.M)
    if errors:
        fields["errors"] = np.array([float(x) for x in errors.group(1).split(";") if x.strip()])
    return fields


def _from_ev(f: dict[str, Any], path: Path) -> Spectrum:
    """The :class:`Spectrum` of parsed ``.ev`` fields (LaPy's and ShapeDNA's keys, and shapedna's own)."""
    try:
        dim = int(f.get("Dimension", 2))
        bc = f.get("Boundary", "neumann").lower()
        bc = bc if bc in BOUNDARY_CONDITIONS else "neumann"
        if "Has boundary" in f:
            has_boundary = f["Has boundary"].lower() in ("yes", "true", "1")
        else:
            has_boundary = bc == "dirichlet" or float(f.get("BLength", 0) or 0) > 0
        fields = dict(
            eigenvalues=f["eigenvalues"],
            degree=int(f["Degree"]) if f.get("Degree") else None,
            n_dofs=int(f.get("DoF", 0)),
            boundary=bc,
            measure=float(f.get("Area" if dim == 2 else "Volume", "nan")),
            dim=dim,
            has_boundary=has_boundary,
            n_components=int(f.get("Components", 1)),
            source=f.get("Source") or f.get("File") or str(path),
            version=f.get("Program", "").removeprefix("shapedna ").strip(),
            recipe=f.get("Recipe", ""),
            errors=f.get("errors"),
            exact=f.get("Exact", "").lower() in ("yes", "true", "1"),
        )
    except ValueError as err:
        raise SpectrumFormatError(f"{path}: a header field of the .ev file is not readable ({err})") from None
    try:
        spectrum = Spectrum(**fields)
    except ValueError as err:
        raise SpectrumFormatError(f"{path}: {err}") from None
    return _ascending(spectrum, path)


def _ascending(spectrum: Spectrum, path: Path) -> Spectrum:
    """``spectrum``, read from ``path``, if its eigenvalues are ascending; SpectrumFormatError naming both if not."""
    why = not_ascending(spectrum.eigenvalues)
    if why:
        raise SpectrumFormatError(f"{path} is not a readable spectrum: {why}")
    return spectrum


def read_if_spectrum(source: str | Path | object) -> Spectrum | None:
    """The spectrum in ``source`` if it is a spectrum file, else ``None`` (it is a shape).

    A ``.ev`` file is a spectrum; a ``.json`` file is one when it holds an object
    with an ``"eigenvalues"`` key (read as :func:`read_spectrum` does; its errors
    are a :class:`~shapedna.errors.SpectrumFormatError` naming the file).  Any other
    input — a mesh file, a NURBS JSON, a shape spec, a loaded shape object, a file
    that is not JSON — is not.
    """
    path = Path(str(source))
    ext = path.suffix.lower()
    if ext not in (".json", ".ev") or not path.is_file():
        return None
    if ext == ".ev":
        return read_spectrum(path)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    return _from_json(data, path) if isinstance(data, dict) and "eigenvalues" in data else None
