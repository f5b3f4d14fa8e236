"""A small confusion check on real meshes of ``../shared/data``: no false copy, every disguised copy found.

The full benchmark is ``benchmarks/identification.py`` (seeded splits, P1 and P2, CGAL's collection);
this is its smallest case, at P2 with k = 12 on meshes of at most 6.5k vertices.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from shapedna import compute_spectrum
from shapedna.geometry import TriangleMesh, load_shape
from shapedna.store import Store, identify
from tests.conftest import SHARED_DATA

MESHES = SHARED_DATA / "meshes"
STORED = ("fandisk.off", "sphere966.off", "cube-meshed.off", "knot1.off")
# hand.off and femur.off are non-members on purpose: their own P2 bounds are too wide to prove a copy of them
# (hand: sharp vertices; femur: at most 0.0106 apart, with κ = 7 at P2 — over τ by 6 %)
OTHERS = ("cylinder.off", "elephant-with-holes.off", "cow.off", "hand.off", "femur.off")
K = 12  # 11 non-zero eigenvalues, 10 informative after the "first" normalization: the rule's minimum


def _mesh(name: str) -> tuple[np.ndarray, np.ndarray]:
    m = load_shape(MESHES / name).as_triangle_mesh()
    return np.asarray(m.points), np.asarray(m.cells)


def _disguised(points, faces, seed, *, subdivide=False, noise=False):
    """Rotated, scaled, moved and renumbered; optionally midpoint-subdivided or with normal noise of 1e-3 edges."""
    rng = np.random.default_rng(seed)
    if subdivide:
        edges = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        ab, bc, ca = (len(points) + inverse.reshape(3, -1)).astype(faces.dtype)
        points = np.vstack([points, points[unique].mean(axis=1)])
        a, b, c = faces.T
        faces = np.vstack([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    if noise:
        n = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 0]])
        normals = np.zeros_like(points)
        for j in range(3):
            np.add.at(normals, faces[:, j], n)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)  # unused vertices: 0
        edge = np.linalg.norm(points[faces[:, 0]] - points[faces[:, 1]], axis=1).mean()
        points = points + rng.normal(0.0, 1e-3 * edge, (len(points), 1)) * normals
    rotation = Rotation.random(random_state=seed).as_matrix()
    points = rng.uniform(0.3, 3.0) * points @ rotation.T + rng.normal(size=3) * 5
    perm = rng.permutation(len(points))
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    return TriangleMesh(points[perm], inverse[faces][rng.permutation(len(faces))], source="disguised copy")


def _spectrum(shape):
    return compute_spectrum(shape, k=K, degree=2, estimate_errors=True)


@pytest.mark.skipif(not MESHES.is_dir(), reason="../shared/data is not there")
def test_real_meshes_no_false_copy_and_every_disguised_copy_found():
    with Store(":memory:") as db:
        for name in STORED:
            db.add(_spectrum(MESHES / name), name=name)
        copies = [(name, _disguised(*_mesh(name), seed)) for seed, name in enumerate(STORED)]
        copies.append(("cube-meshed.off", _disguised(*_mesh("cube-meshed.off"), 7, subdivide=True)))
        copies.append(("knot1.off", _disguised(*_mesh("knot1.off"), 8, noise=True)))
        for name, mesh in copies:
            result = identify(_spectrum(mesh), db)
            assert result.verdict == "copy" and result.match.name == name, (name, result.verdict, result.candidates)
            assert result.decision.high <= result.tolerance and result.runner_up.decision == "different"
        for name in OTHERS:
            result = identify(_spectrum(MESHES / name), db)
            assert result.verdict == "no copy", (name, result.verdict, result.candidates[0])
            assert result.decision.low > result.tolerance
