"""The collection's map: classical MDS of the stored distances, and PCA (the same map) for large collections."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from shapedna.fingerprint import classical_mds, distance_matrix
from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.solve import Spectrum
from shapedna.store import open_store
from shapedna.store.collection_map import collection_map, pca_map


def rectangles(db, sides, k):
    for i, b in enumerate(sides):
        lam = rectangle_eigenvalues(1.0, b, k, bc="neumann")
        db.add(Spectrum(lam, 1, 10 * k, "neumann", b, source=f"rect-{b}", source_hash=f"h{i}-{k}"))


def test_pca_of_the_log_fingerprints_is_classical_mds_of_log_rms_distances(tmp_path):
    with open_store(tmp_path / "s.sqlite") as db:
        rectangles(db, [1.0, 1.3, 1.7, 2.2, 3.0, 4.1], k=15)
        exact, pca = collection_map(db), collection_map(db, exact_limit=0)
    assert (exact.method, pca.method, pca.length) == ("classical MDS", "PCA", 14)
    np.testing.assert_array_equal(exact.ids, pca.ids)
    np.testing.assert_allclose(pca.coords, exact.coords, rtol=0, atol=1e-12 * np.abs(exact.coords).max())
    assert exact.explained == pytest.approx(pca.explained, rel=1e-12)


def test_pca_leaves_out_the_few_short_spectra_and_says_so(tmp_path, caplog):
    with open_store(tmp_path / "s.sqlite") as db:
        rectangles(db, np.linspace(1.0, 3.0, 40), k=15)
        rectangles(db, [1.5], k=8)  # one short spectrum among 41: below the 95 % length
        with caplog.at_level(logging.WARNING):
            found = collection_map(db, exact_limit=10)
        _, f = db.fingerprint_matrix(14, normalization="first")
    assert found.method == "PCA" and found.length == 14 and len(found.ids) == 40
    assert "1 shapes with fewer than 14 values left out" in caplog.text
    d = distance_matrix(np.log(f), np.log(f)) / np.sqrt(14)  # log-RMS distances at that length
    coords, _ = classical_mds(d)
    np.testing.assert_allclose(found.coords, coords, atol=1e-9 * np.abs(coords).max())


def test_pca_map_equals_classical_mds_for_any_vectors():
    x = np.random.default_rng(0).standard_normal((30, 5)) * [5, 3, 1, 0.5, 0.1]
    coords, explained = pca_map(x)
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
    ref, ref_explained = classical_mds(d)
    np.testing.assert_allclose(coords, ref, atol=1e-10)
    assert explained == pytest.approx(ref_explained, rel=1e-10)


def test_an_empty_store_has_no_map(tmp_path):
    with open_store(tmp_path / "s.sqlite") as db, pytest.raises(ValueError, match="no comparable spectrum"):
        collection_map(db)
