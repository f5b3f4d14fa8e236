"""Shapes of many components: every zero mode and every multiplicity, whatever the block size."""

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry import load_shape


def _sphere():
    m = load_shape("icosphere", resolution=3).as_triangle_mesh()
    return np.asarray(m.points), np.asarray(m.cells)


def _copies(scales):
    """One icosphere per scale, side by side (translated so that they do not touch)."""
    p, c = _sphere()
    points = np.vstack([s * p + [3.0 * i, 0.0, 0.0] for i, s in enumerate(scales)])
    cells = np.vstack([c + i * len(p) for i in range(len(scales))])
    return points, cells


@pytest.fixture(scope="module")
def one():
    return compute_spectrum(_sphere(), k=100).eigenvalues


@pytest.mark.parametrize("n", [9, 26])
@pytest.mark.parametrize("check", ["auto", "none"])
def test_components_of_different_sizes_give_every_zero_and_the_union_of_their_spectra(one, n, check):
    scales = 1.0 + 0.05 * np.arange(n)
    for k in (n - 3, n + 12):  # below and above the number of components (zero modes)
        s = compute_spectrum(_copies(scales), k=k, check=check)
        want = np.sort(np.concatenate([one[:k] / sc**2 for sc in scales]))[:k]
        assert s.n_components == n
        np.testing.assert_allclose(s.eigenvalues, want, rtol=1e-9, atol=1e-9)
        assert np.count_nonzero(np.abs(s.eigenvalues) < 1e-8) == min(n, k)


def test_twelve_identical_spheres_give_every_eigenvalue_twelve_times(one):
    s = compute_spectrum(_copies([1.0] * 12), k=100)
    np.testing.assert_allclose(s.eigenvalues, np.sort(np.repeat(one, 12))[:100], rtol=1e-9, atol=1e-9)
    # λ = l(l+1)-like clusters of the icosphere: 12 × 3 values near 2, 12 × 5 near 6
    assert np.count_nonzero(np.abs(s.eigenvalues - one[1]) < 0.05 * one[1]) == 36


def test_eigenvectors_of_a_component_live_on_it():
    points, cells = _copies([1.0, 1.3])
    s = compute_spectrum((points, cells), k=6, vectors=True)
    u = s.vertex_values()
    half = len(points) // 2
    for j in range(6):
        on_first, on_second = np.abs(u[:half, j]).max(), np.abs(u[half:, j]).max()
        assert min(on_first, on_second) == 0.0 and max(on_first, on_second) > 0
