"""Spectrum files: JSON (lossless), CSV (index, eigenvalue) and the ShapeDNA/LaPy ``.ev`` text format.

The only reader and writer of spectrum files: :func:`write_spectrum` (and
:func:`spectrum_text`, the same text for standard output), :func:`read_spectrum`,
and :func:`read_if_spectrum` for inputs that may be a spectrum or a shape (a
NURBS patch is a ``.json`` too).  LaPy 1.7 reads the ``.ev`` files written here
(``lapy.io.read_ev``) and they read LaPy's: LaPy's reader converts the values of
``Creator``, ``File`` and ``User`` to integers, so shapedna writes its name and
the source under ``Program`` and ``Source``, which LaPy skips.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpectrumFormatError
from .spectrum import BOUNDARY_CONDITIONS, Spectrum

__all__ = ["SPECTRUM_FORMATS", "file_degree", "read_if_spectrum", "read_spectrum", "spectrum_text", "write_spectrum"]

SPECTRUM_FORMATS = (".json", ".csv", ".ev")


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest repr that round-trips float64 exactly


def write_spectrum(spectrum: Spectrum, path: str | Path, *, eigenvectors: bool = False) -> Path:
    """Write ``spectrum`` to ``path``; the format follows the extension (.json, .csv, .ev).

    A missing folder of ``path`` is created.
    """
    path = Path(path)
    text = spectrum_text(spectrum, path.suffix.lower().lstrip("."), eigenvectors=eigenvectors)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True)
    with path.open("w", newline="") as fh:
        fh.write(text)
    return path


def spectrum_text(spectrum: Spectrum, fmt: str, *, eigenvectors: bool = False) -> str:
    """The text of a spectrum file of format ``fmt`` (``"json"``, ``"csv"`` or ``"ev"``), e.g. for standard output."""
    if f".{fmt}" not in SPECTRUM_FORMATS:
        raise SpectrumFormatError(
            f"cannot write a spectrum as {fmt or 'a file without extension'}; use one of {', '.join(SPECTRUM_FORMATS)}"
        )
    if fmt == "json":
        return json.dumps(spectrum.to_dict(eigenvectors=eigenvectors), indent=1) + "\n"
    if fmt == "csv":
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
        f" Degree: {s.degree}",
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

    A file that states no element degree (or ``"degree": null``) reads as
    degree 1, as before; :func:`file_degree` tells.  A Dirichlet spectrum that
    does not say whether its shape has a boundary has one.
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
    if data.get("degree") is None:
        data.pop("degree", None)
    if isinstance(data.get("boundary"), str):
        data["boundary"] = data["boundary"].lower()
    if "has_boundary" not in data and data.get("boundary") == "dirichlet":
        data["has_boundary"] = True  # Dirichlet conditions need a boundary
    data.setdefault("source", str(path))
    try:
        return Spectrum.from_dict(data)
    except (TypeError, ValueError, KeyError) as err:
        raise SpectrumFormatError(f"{path} is not a readable spectrum: {' '.join(str(err).split())}") from None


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
        return Spectrum(
            eigenvalues=f["eigenvalues"],
            degree=int(f.get("Degree", 1)),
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
        )
    except ValueError as err:
        raise SpectrumFormatError(f"{path}: a header field of the .ev file is not readable ({err})") from None


def file_degree(source: str | Path | object) -> int | None:
    """The element degree a spectrum file states; ``None`` when it states none (or is not a spectrum file).

    A list of eigenvalues without a degree — exact ones, or of unknown origin —
    is not a finite-element spectrum (``shapedna invariants`` then fits no error column).
    """
    path = Path(str(source))
    if read_if_spectrum(path) is None:
        return None
    if path.suffix.lower() == ".ev":
        degree = _ev_fields(path).get("Degree")
        return int(degree) if degree else None
    degree = json.loads(path.read_text()).get("degree")
    return None if degree is None else int(degree)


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
