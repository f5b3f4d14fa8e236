"""Spectrum files: JSON (lossless), CSV (index, eigenvalue) and the ShapeDNA/LaPy ``.ev`` text format.

The only reader and writer of spectrum files: :func:`write_spectrum`,
:func:`read_spectrum`, and :func:`read_if_spectrum` for inputs that may be a
spectrum or a shape (a NURBS patch is a ``.json`` too).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from ..errors import SpectrumFormatError
from .spectrum import BOUNDARY_CONDITIONS, Spectrum

__all__ = ["SPECTRUM_FORMATS", "read_if_spectrum", "read_spectrum", "write_spectrum"]

SPECTRUM_FORMATS = (".json", ".csv", ".ev")


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest repr that round-trips float64 exactly


def write_spectrum(spectrum: Spectrum, path: str | Path, *, eigenvectors: bool = False) -> Path:
    """Write ``spectrum`` to ``path``; the format follows the extension (.json, .csv, .ev)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in SPECTRUM_FORMATS:
        raise SpectrumFormatError(
            f"cannot write spectrum as {ext or 'a file without extension'}; use one of {', '.join(SPECTRUM_FORMATS)}"
        )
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
