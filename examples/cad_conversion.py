"""Did a conversion preserve the part?  A CAD model against its STL tessellations, at several mesh sizes.

The part's spectrum is computed on its exact B-Rep faces (P2, with error estimates, the part
meshed finer than its default); each STL
(written by gmsh at mesh size ``h``) is a polyhedron whose spectrum (P2 on its flat triangles,
with error estimates) differs from the part's by the tessellation's chordal error, which the
budget does not cover.  :func:`shapedna.fingerprint.budget.verify`
calls the STL "preserved" while that difference is within both spectra's numerical error
budget: the coarsest preserved ``h`` is how coarse a tessellation may be before it counts as a change.

Usage: ``python examples/cad_conversion.py [PART.step|.brep] [--quick] [--out DIR]``.  Without a
part, OpenCASCADE's ``screw.step`` from ``$SHAPEDNA_DATA/cad`` (default ``../shared/data/cad``)
is used; ``--quick`` makes a filleted box with gmsh instead and uses fewer eigenvalues.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from shapedna import compute_spectrum, load_shape
from shapedna.fingerprint.budget import verify
from shapedna.geometry.cad import gmsh_session, read_cad
from shapedna.geometry.cad.session import import_model

DATA = Path(os.environ.get("SHAPEDNA_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")) / "cad"


#: τ of the check: an STL tessellation preserves the part when its eigenvalues agree to 0.2 % (RMS), proven by
#: the error bounds of both spectra (``verify``'s rule; its default 0.1 % is more than coarse STLs resolve).
TOLERANCE = 2e-3


def filleted_box(path: Path, radius: float = 0.2) -> Path:
    """A unit cube with one edge filleted, written to ``path`` (STEP)."""
    with gmsh_session() as gmsh:
        box = gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
        gmsh.model.occ.synchronize()
        gmsh.model.occ.fillet([box], [1], [radius])
        gmsh.model.occ.synchronize()
        gmsh.write(str(path))
    return path


def tessellate(part: Path, stl: Path, h: float) -> Path:
    """The part's STL, meshed by gmsh with largest triangle size ``h``."""
    with gmsh_session() as gmsh:
        import_model(gmsh, part, target_unit="MM")  # a unit of its own: OpenCASCADE keeps the last one set
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(stl))
    return stl


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", nargs="?", help="STEP/IGES/BREP file (default: screw.step of the sample data)")
    ap.add_argument("--quick", action="store_true", help="a filleted box, 12 eigenvalues")
    ap.add_argument("--out", default=None, help="folder for the STL files (default: a temporary one)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        out.mkdir(parents=True, exist_ok=True)
        if args.quick:
            part, k, degree, sizes = filleted_box(out / "filleted_box.step"), 12, 2, (0.4, 0.2, 0.1, 0.05)
        else:
            part, k, degree = Path(args.part) if args.part else DATA / "screw.step", 30, 2
            sizes = None
        if sizes is None:  # the part meshed at half its default size; STLs at fractions of the default
            h0 = read_cad(part).cad.h
            original = compute_spectrum(read_cad(part, h=h0 / 2), k=k, degree=degree, estimate_errors=True)
            sizes = tuple(h0 * f for f in (1.0, 0.5, 0.25, 0.125))
        else:  # the small part meshed finer than its default: P2 bounds its 11 values to well within τ
            original = compute_spectrum(read_cad(part, h=0.1), k=k, degree=degree, estimate_errors=True)
        print(f"# {part.name}: P{degree} on the exact faces, {original.n_dofs} DOFs, area {original.measure:.8g}")
        print(f"{'h':>8} {'triangles':>10} {'area':>14} {'max rel. diff':>14} {'budget':>10}  verdict")
        rows = []
        for h in sizes:
            stl = tessellate(part, out / f"{part.stem}_h{h:.3g}.stl", h)
            mesh = load_shape(stl)
            converted = compute_spectrum(mesh, k=k, degree=degree, estimate_errors=True)
            result = verify(original, converted, tolerance=TOLERANCE)
            n_tri = len(mesh.stacked_mesh()[1])
            worst = float(result.relative_difference.max())
            budget = float(result.relative_budget[result.relative_difference.argmax()])
            rows.append({"h": h, "triangles": n_tri, "max_diff": worst, "verdict": result.verdict})
            print(f"{h:>8.3g} {n_tri:>10} {converted.measure:>14.8g} {worst:>14.2e} {budget:>10.2e}  {result.verdict}")
        preserved = [r["h"] for r in rows if r["verdict"] == "preserved"]
        coarsest = max(preserved) if preserved else None
        print(f"coarsest preserved tessellation: h = {coarsest}" if coarsest else "no tessellation preserved")
        return {"original": original, "rows": rows, "coarsest": coarsest}


if __name__ == "__main__":
    main()
