"""The regression shapes: one of each kind of input, with the settings their eigenvalues are pinned at.

``python -m tests.regression.shapes`` writes ``eigenvalues.json`` (run it only when a change of the
eigenvalues is intended, and say so in the CHANGELOG); ``test_regression.py`` checks them.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
SHARED = HERE.parents[2] / "shared" / "data"
PINNED = HERE / "eigenvalues.json"
#: One backend for all: the pinned bits are those of this factorization (the default may be another).
BACKEND = "superlu"


def _nurbs():
    from shapedna.geometry.parametric.nurbs import random_bspline_patch

    patch = random_bspline_patch(7)
    return patch.to_surface(h=max(patch.side_lengths()) / 6)


#: name → (input, keyword arguments of compute_spectrum); inputs are callables, specs or shared files.
SHAPES = {
    "built-in sphere P2": ("sphere", {"k": 12, "degree": 2, "resolution": 6}),
    "built-in torus P3": ("torus:R=2,r=0.7", {"k": 12, "degree": 3, "resolution": 6}),
    "mesh fandisk.off P1": (SHARED / "meshes" / "fandisk.off", {"k": 12, "degree": 1}),
    "NURBS patch P2": (_nurbs, {"k": 10, "degree": 2}),
    "CAD face1.brep P2": (SHARED / "cad" / "face1.brep", {"k": 10, "degree": 2}),
    "solid ball P2": ("ball", {"k": 10, "degree": 2, "resolution": 3}),
    "Dirichlet disk P2": ("disk", {"k": 10, "degree": 2, "resolution": 6, "bc": "dirichlet"}),
}


def compute(name: str) -> np.ndarray:
    """The eigenvalues of one regression shape."""
    from shapedna import compute_spectrum

    source, kw = SHAPES[name]
    source = source() if callable(source) else str(source) if isinstance(source, Path) else source
    return np.asarray(compute_spectrum(source, backend=BACKEND, **kw).eigenvalues, dtype=np.float64)


def digest(values: np.ndarray) -> str:
    """SHA-256 of the float64 bytes: equal digests are equal bits."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()


def main() -> None:
    out = {}
    for name in SHAPES:
        lam = compute(name)
        out[name] = {"sha256": digest(lam), "eigenvalues": [float.hex(float(x)) for x in lam]}
        print(f"{name}: {digest(lam)[:16]}")
    PINNED.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
