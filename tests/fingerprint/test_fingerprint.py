"""Fingerprints: zero modes, scale invariance of every normalization, distances, MDS."""

import json

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.fingerprint import (
    DISTANCES,
    NORMALIZATIONS,
    Fingerprint,
    classical_mds,
    distance,
    distance_matrix,
    fingerprint,
)
from shapedna.geometry.meshing.polyhedra import torus_mesh
from shapedna.solve import Spectrum


@pytest.fixture(scope="module")
def pair():
    mesh = torus_mesh(R=2.0, r=0.7, resolution=10)
    return compute_spectrum(mesh, k=30, degree=2), compute_spectrum(mesh.scaled(3.7), k=30, degree=2)


@pytest.mark.parametrize("normalization", [n for n in NORMALIZATIONS if n not in ("none", "spectral-area")])
@pytest.mark.parametrize("reweight", [False, True])
def test_scale_invariance(pair, normalization, reweight):
    a, b = (fingerprint(s, normalization=normalization, n=20, reweight=reweight) for s in pair)
    np.testing.assert_allclose(a.values, b.values, rtol=1e-9)
    assert a.zeros_dropped == 1 and len(a) == 20


def test_none_is_not_scale_invariant(pair):
    a, b = (fingerprint(s, normalization="none", n=20) for s in pair)
    np.testing.assert_allclose(b.values * 3.7**2, a.values, rtol=1e-9)


def test_normalizations_do_what_they_say(pair):
    s = pair[0]
    lam = s.eigenvalues[1:21]
    np.testing.assert_allclose(fingerprint(s, normalization="first", n=20).values, lam / lam[0])
    np.testing.assert_allclose(fingerprint(s, normalization="area", n=20).values, lam * s.measure)
    i = np.arange(1, 21)
    c = (i @ lam) / (i @ i)
    np.testing.assert_allclose(fingerprint(s, normalization="slope", n=20).values, lam / c)
    np.testing.assert_allclose(fingerprint(s, normalization="first", n=20, reweight=True).values, lam / lam[0] / i)


def test_zero_modes_by_component_count_and_boundary():
    three = Spectrum(np.array([0.0, 1e-15, -1e-15, 2.0, 3.0]), 1, 100, "neumann", 1.0, n_components=3)
    assert fingerprint(three, normalization="none").values.tolist() == [2.0, 3.0]
    dirichlet = Spectrum(np.array([1.0, 2.0]), 1, 100, "dirichlet", 1.0, has_boundary=True)
    assert fingerprint(dirichlet, normalization="none").zeros_dropped == 0
    wrong = Spectrum(np.array([0.0, 0.5, 2.0]), 1, 100, "neumann", 1.0, n_components=2)
    with pytest.raises(ValueError, match="zero eigenvalue"):
        fingerprint(wrong)
    with pytest.raises(ValueError, match="cannot keep"):
        fingerprint(three, n=5)


def test_one_rule_for_zero_modes_and_problem_kinds_on_spectra_and_columns():
    from shapedna.solve.spectrum import problem_kind

    cases = [  # boundary, has_boundary, components -> dirichlet kind, zero modes
        ("neumann", True, 2, False, 2),
        ("neumann", False, 1, False, 1),
        ("dirichlet", False, 3, False, 3),  # a closed surface: both conditions are the same problem
        ("dirichlet", True, 2, True, 0),
    ]
    for bc, has_boundary, comps, dirichlet, zeros in cases:
        s = Spectrum(np.arange(5.0), 1, 10, bc, 1.0, dim=3, has_boundary=has_boundary, n_components=comps)
        assert (s.problem, s.n_zero_modes, s.n_nonzero) == ((3, dirichlet), zeros, 5 - zeros)
    bcs, flags, comps, dirichlet, zeros = (np.array(c) for c in zip(*cases, strict=True))
    got_dirichlet, got_zeros = problem_kind(bcs, flags, comps)  # the store's columns, all at once
    assert got_dirichlet.tolist() == dirichlet.tolist() and got_zeros.tolist() == zeros.tolist()


def test_json_round_trip_is_exact(pair):
    fp = fingerprint(pair[0], n=25)
    back = Fingerprint.from_dict(json.loads(json.dumps(fp.to_dict())))
    assert np.array_equal(back.values, fp.values) and back.normalization == fp.normalization
    assert back.source_hash == pair[0].source_hash


def test_distances_against_direct_formulas():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(1, 10, (5, 12)), axis=1)
    a, b = x[0], x[1]
    assert distance(a, b) == pytest.approx(np.sqrt(np.mean(np.log(a / b) ** 2)))  # the default: log-RMS
    assert distance(a, b, method="euclidean") == pytest.approx(np.linalg.norm(a - b))
    assert distance(a, b, method="p-norm", p=1) == pytest.approx(np.abs(a - b).sum())
    assert distance(a, b, method="p-norm", p=3) == pytest.approx((np.abs(a - b) ** 3).sum() ** (1 / 3))
    hd = max(max(min(abs(u - v) for v in b) for u in a), max(min(abs(u - v) for u in a) for v in b))
    assert distance(a, b, method="hausdorff") == pytest.approx(hd)
    assert distance(a, b, method="correlation") == pytest.approx(1 - np.corrcoef(a, b)[0, 1])
    assert distance(a, b, method="wesd") == pytest.approx(np.sqrt(np.sum((np.abs(a - b) / (a * b)) ** 2)))
    for method in DISTANCES:
        d = distance_matrix(x, method=method)
        np.testing.assert_allclose(d, d.T, atol=1e-12)
        np.testing.assert_allclose(np.diag(d), 0, atol=1e-7)
        assert d[0, 1] == pytest.approx(distance(a, b, method=method))


def test_wesd_converges_with_n_while_euclidean_grows():
    n = np.arange(1, 2001, dtype=float)
    a, b = n * 1.00, n * 1.01  # Weyl-like growth, 1 % apart
    w = [distance(a[:k], b[:k], method="wesd") for k in (250, 500, 1000, 2000)]
    e = [distance(a[:k], b[:k], method="euclidean") for k in (250, 500, 1000, 2000)]
    r = [distance(a[:k], b[:k]) for k in (250, 500, 1000, 2000)]  # log-RMS: log(1.01) whatever the length
    assert abs(w[-1] - w[-2]) < 0.01 * w[-1] and e[-1] > 2.5 * e[-2]
    np.testing.assert_allclose(r, np.log(1.01), rtol=1e-12)


def test_mds_recovers_a_euclidean_configuration():
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(12, 2)) * [3.0, 1.0]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    coords, explained = classical_mds(d)
    assert explained == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.linalg.norm(coords[:, None] - coords[None], axis=2), d, atol=1e-10)
    pts3 = np.column_stack([pts, rng.normal(size=12) * 0.5])
    _, explained3 = classical_mds(np.linalg.norm(pts3[:, None] - pts3[None], axis=2))
    assert 0.5 < explained3 < 1.0


def test_spectral_area_normalization_is_scale_invariant_and_close_to_true_area():
    from shapedna.geometry.known_spectra import sphere_eigenvalues

    lam = sphere_eigenvalues(800)
    a = Spectrum(lam, 1, 10**5, "neumann", 4 * np.pi)
    b = Spectrum(lam / 3.7**2, 1, 10**5, "neumann", 4 * np.pi * 3.7**2)
    fa, fb = (fingerprint(s, normalization="spectral-area", n=50) for s in (a, b))
    np.testing.assert_allclose(fa.values, fb.values, rtol=1e-6)  # the fit is scale-equivariant up to its accuracy
    np.testing.assert_allclose(fa.values, fingerprint(a, normalization="area", n=50).values, rtol=1e-4)
