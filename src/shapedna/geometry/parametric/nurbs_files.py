"""Files of NURBS patches: shapedna's JSON, geomdl's JSON export and Rhino ``.3dm``.

shapedna's JSON holds one patch (see :mod:`shapedna.geometry.parametric.nurbs`)::

    {"degree": [pu, pv], "knots": [[...], [...]], "control_points": [[[x, y, z], ...], ...], "weights": ...}

The JSON that geomdl's ``exchange.export_json`` writes (``{"shape": {"type":
"surface", "data": [...]}}``, control points flattened u-major) is read as
well, all its surfaces, and so are Rhino ``.3dm`` files (NURBS surfaces and
the faces of B-reps, untrimmed) through rhino3dm (extra ``rhino``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import MeshFormatError, NurbsError
from .nurbs import BSplineSurface
from .shape import ParametricSurface

__all__ = ["read_nurbs_json", "read_nurbs_patches", "read_nurbs_surface"]


def _from_geomdl(d: dict, name: str) -> BSplineSurface:
    nu, nv = int(d["size_u"]), int(d["size_v"])
    pts = np.asarray(d["control_points"]["points"], dtype=float)
    if pts.shape[0] != nu * nv or pts.shape[1] != 3:
        raise NurbsError(f"{name}: geomdl surface has {pts.shape} control points for size {nu} × {nv} (need 3-D)")
    w = d["control_points"].get("weights")
    weights = None if w is None else np.asarray(w, dtype=float).reshape(nu, nv)
    return BSplineSurface(
        pts.reshape(nu, nv, 3), d["knotvector_u"], d["knotvector_v"], d["degree_u"], d["degree_v"], weights, name=name
    )


def read_nurbs_patches(path: str | Path) -> list[BSplineSurface]:
    """All patches of a file: shapedna JSON (one patch), geomdl JSON (all surfaces) or Rhino .3dm."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"NURBS file not found: {path}")
    if path.suffix.lower() == ".3dm":
        return _read_3dm(path)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise MeshFormatError(f"{path} is not a NURBS patch JSON ({type(err).__name__}: {err})") from err
    if isinstance(data, dict) and isinstance(data.get("shape"), dict):
        shape = data["shape"]
        if shape.get("type") != "surface":
            raise MeshFormatError(f"{path}: geomdl shape of type {shape.get('type')!r}; only surfaces are supported")
        try:
            return [_from_geomdl(d, f"{path.stem}/{i}") for i, d in enumerate(shape["data"])]
        except (KeyError, TypeError, ValueError) as err:
            if isinstance(err, NurbsError):
                raise
            raise MeshFormatError(f"{path}: malformed geomdl surface ({type(err).__name__}: {err})") from err
    return [read_nurbs_json(path)]


def read_nurbs_surface(path: str | Path, *, h: float | None = None, resolution: int | None = None) -> ParametricSurface:
    """The surface of all patches in a NURBS file (see :func:`read_nurbs_patches`), on surface lattices.

    Without ``h`` and ``resolution`` the lattice's edge length is a twelfth of
    the longest patch side; the lattices' quality is in the notes.
    """
    patches = read_nurbs_patches(path)
    if h is None and resolution is None:
        h = max(max(p.side_lengths()) for p in patches) / 12
    parts = [p.to_surface(resolution, h=h) for p in patches]
    notes = tuple(n for part in parts for n in part.notes)
    return ParametricSurface(tuple(q for part in parts for q in part.patches), source=str(path), notes=notes)


def _read_3dm(path: Path) -> list[BSplineSurface]:
    from ..._optional import require

    rhino3dm = require("rhino3dm", extra="rhino", purpose="reading Rhino .3dm files")
    model = rhino3dm.File3dm.Read(str(path))
    if model is None:
        raise MeshFormatError(f"rhino3dm cannot read {path}")
    patches: list[BSplineSurface] = []
    for obj in model.Objects:
        geo = obj.Geometry
        surfaces = []
        if isinstance(geo, rhino3dm.Brep):
            surfaces = [geo.Faces[i].UnderlyingSurface() for i in range(len(geo.Faces))]
        elif isinstance(geo, rhino3dm.Surface):
            surfaces = [geo]
        for srf in surfaces:
            ns = srf.ToNurbsSurface()
            if ns is None:
                continue
            nu, nv = ns.Points.CountU, ns.Points.CountV
            pu, pv = ns.Degree(0), ns.Degree(1)
            cp = np.empty((nu, nv, 3))
            w = np.ones((nu, nv))
            for i in range(nu):
                for j in range(nv):
                    q = ns.Points.GetControlPoint(i, j)  # Point4d, homogeneous (x·w, y·w, z·w, w)
                    w[i, j] = q.W
                    cp[i, j] = (q.X / q.W, q.Y / q.W, q.Z / q.W)
            # openNURBS omits the two superfluous end knots
            ku = [ns.KnotsU[i] for i in range(len(ns.KnotsU))]
            kv = [ns.KnotsV[i] for i in range(len(ns.KnotsV))]
            ku, kv = [ku[0], *ku, ku[-1]], [kv[0], *kv, kv[-1]]
            patches.append(
                BSplineSurface(
                    cp, ku, kv, pu, pv, None if ns.IsRational is False else w, name=f"{path.stem}/{len(patches)}"
                )
            )
    if not patches:
        raise MeshFormatError(f"{path} holds no NURBS surfaces")
    return patches


def read_nurbs_json(path: str | Path) -> BSplineSurface:
    """Read a patch in the JSON format of the module docstring."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        (pu, pv), (ku, kv) = data["degree"], data["knots"]
        return BSplineSurface(
            np.asarray(data["control_points"], dtype=float), ku, kv, pu, pv, data.get("weights"), name=path.stem
        )
    except FileNotFoundError:
        raise
    except (KeyError, TypeError, ValueError, json.JSONDecodeError) as err:
        if isinstance(err, NurbsError):
            raise NurbsError(f"{path}: {err}") from None
        raise MeshFormatError(f"{path} is not a NURBS patch JSON ({type(err).__name__}: {err})") from err
