"""Cell-for-cell mesh maps: found through every disguise that keeps the cells, and the eigenvalue bound they prove."""

from __future__ import annotations

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry import TriangleMesh
from shapedna.geometry.mesh.correspondence import find_map
from shapedna.geometry.meshing.polyhedra import icosphere, torus_mesh
from tests.helpers import rotation


def _disguised(mesh: TriangleMesh, matrix: np.ndarray, seed: int, *, levels: int = 0) -> TriangleMesh:
    """``mesh`` (subdivided), mapped by ``matrix``, moved, with vertices and triangles renumbered."""
    m = mesh.subdivided(levels) if levels else mesh
    rng = np.random.default_rng(seed)
    perm = rng.permutation(m.n_points)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    points = (np.asarray(m.points) @ matrix.T + rng.normal(size=3) * 5)[perm]
    return TriangleMesh(points, inverse[np.asarray(m.cells)][rng.permutation(m.n_cells)])


def _bumpy() -> TriangleMesh:
    """A torus with bumps: moments with distinct axes."""
    t = torus_mesh(resolution=14)
    p = np.asarray(t.points)
    return TriangleMesh(p * (1 + 0.1 * np.sin(3 * p[:, :1]) + 0.05 * p[:, 1:2] ** 2), t.cells)


@pytest.mark.parametrize("levels", [0, 1, 2])
@pytest.mark.parametrize("mirror", [False, True])
def test_a_similar_copy_is_mapped_and_its_ratio_is_the_scale_exactly(levels, mirror):
    base = _bumpy()
    matrix = 2.5 * rotation(levels) @ np.diag([-1.0 if mirror else 1.0, 1, 1])
    found = find_map(base, _disguised(base, matrix, seed=levels, levels=levels))
    assert found is not None and found.levels == levels and found.mirrored == mirror
    # Λ_i scales by 1/2.5² exactly; the bound is that to the rounding margin
    assert found.ratio_low <= 2.5**-2 <= found.ratio_high
    assert found.ratio_high / found.ratio_low - 1 < 1e-8 and found.max_stretch - 1 < 1e-8


def test_symmetric_vertex_sets_are_mapped_through_the_triangle_pairings():
    sphere = icosphere(resolution=2)  # isotropic moments: the principal axes fix nothing
    for seed in range(3):
        found = find_map(sphere, _disguised(sphere, 0.7 * rotation(seed + 5), seed, levels=1))
        assert found is not None and found.levels == 1 and found.spread < 1e-8


def test_the_bound_holds_for_every_eigenvalue_of_a_stretched_copy():
    """A stretch is no similarity: the map's [C_low, C_high] must contain λ_i(b)/λ_i(a) for every i.

    (A small one: the map is found by aligning with a similarity, so a copy must be close to one.)

    φ is affine on each triangle, so it maps the P1 space of one mesh onto the other's and the
    discrete eigenvalues obey the min–max bound as the exact ones do: a wrong C (a factor
    det J missing, σ_1 and σ_d swapped) fails here.
    """
    base = _bumpy()
    stretch = np.diag([1.03, 1.0, 0.98])
    found = find_map(base, _disguised(base, stretch, seed=3))
    assert found is not None and found.levels == 0
    la = compute_spectrum(base, k=20).eigenvalues[1:]
    lb = compute_spectrum(TriangleMesh(np.asarray(base.points) @ stretch.T, base.cells), k=20).eigenvalues[1:]
    ratio = lb / la
    assert np.all(ratio >= found.ratio_low * (1 - 1e-9)) and np.all(ratio <= found.ratio_high * (1 + 1e-9))
    # and the bound is not vacuous: within the global stretch's extremes (σ ∈ [0.98, 1.03])
    assert found.ratio_low >= (0.98 / 1.03) / 1.03**2 and found.ratio_high <= (1.03 / 0.98) / 0.98**2
    assert found.max_stretch > 1.01  # a real distortion, not a similarity


def test_a_mesh_with_other_cells_has_no_map_even_with_the_same_points():
    base = _bumpy()
    cells = np.asarray(base.cells).copy()
    # flip one interior edge: same vertices, same counts, other triangles
    edges = np.sort(np.vstack([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 0]]]), axis=1)
    pair = np.flatnonzero((edges == edges[0]).all(axis=1))
    t0, t1 = pair % len(cells)
    a, b = edges[0]
    c = next(v for v in cells[t0] if v not in (a, b))
    d = next(v for v in cells[t1] if v not in (a, b))
    cells[t0], cells[t1] = [a, d, c], [b, c, d]
    other = TriangleMesh(base.points, cells)
    assert find_map(base, _disguised(other, rotation(1), seed=1)) is None
    assert find_map(base, icosphere(resolution=2)) is None  # other counts: nothing to match
