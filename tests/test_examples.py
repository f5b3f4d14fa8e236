"""The examples under examples/ run in their quick modes and show what the paper claims."""

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def examples():
    sys.path.insert(0, str(EXAMPLES))
    try:
        yield lambda name: importlib.import_module(name)
    finally:
        sys.path.remove(str(EXAMPLES))


def is_png(path: Path) -> bool:
    return path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_database_copies_are_identified_among_different_patches(examples, tmp_path, capsys):
    db = examples("bspline_database")
    out = db.main(["--patches", "8", "--workers", "1", "--out", str(tmp_path)])
    paper = out["results"][0]
    assert paper.setting.normalization == "first" and paper.setting.n == 11
    # every disguised copy (knots inserted, rotated, scaled, another mesh) is nearest to its own patch
    assert all(r.identified == 8 for r in out["results"])
    # the paper's bound on the copies' distances, and every copy closer than any pair of different patches
    assert paper.own.max() < 0.02
    assert paper.pairs.min() > 3 * paper.own.max()
    assert is_png(tmp_path / "bspline_database.png")
    assert "identified" in capsys.readouterr().out


def test_b1_prime_is_b1_and_b2_is_far(examples, tmp_path):
    ex = examples("patch_b1_b2")
    out = ex.main(["--quick", "--out", str(tmp_path)])
    d = out["tables"]["λ/slope, Euclidean (paper)"]
    names = out["names"]
    b1, b1p, b2 = names.index("B1"), names.index("B1'"), names.index("B2")
    # B1' is B1 moved, scaled by 1.7 and degree-raised: equal areas after scaling, near-equal fingerprints
    assert out["spectra"]["B1'"].measure == pytest.approx(1.7**2 * out["spectra"]["B1"].measure, rel=1e-6)
    assert d[b1, b1p] < 0.05 * d[b1, b2]
    assert d[b1p, b2] > 20 * d[b1, b1p]
    assert is_png(tmp_path / "patch_b1_b2.png")


def test_isovol_polygons_share_invariants_but_not_spectra(examples, tmp_path):
    ex = examples("isovol_polygons")
    for s in (ex.S1, ex.S2, 1.3):
        inv = ex.invariants(ex.bay_polygon(s))
        assert inv["area"] == pytest.approx(11.0, abs=1e-12)
        assert inv["perimeter"] == pytest.approx(18.0, abs=1e-12)
        assert inv["angle sum / π"] == pytest.approx(6.0, abs=1e-12)
        assert inv["circumradius"] == pytest.approx(math.sqrt(10), abs=1e-12)
    out = ex.main(["--quick", "--out", str(tmp_path)])
    i1, i2, fine = out["I1"].eigenvalues, out["I2"].eigenvalues, out["fine"].eigenvalues
    # the spectra differ far beyond the discretization error (estimated by the mesh of half the size)
    assert np.min(np.abs(i1[:5] - i2[:5])) > 20 * np.max(np.abs(i1[:5] - fine[:5]))
    # the mirror image is isometric: the same spectrum up to round-off
    assert out["d_mirror"] < 1e-8 * out["d12"]
    # the deformation starts at I1's spectrum and ends at I2's, with no jumps on the way
    assert out["lipschitz"] < 1.9
    np.testing.assert_allclose(out["ev"][0], i1[:10], rtol=1e-9)
    np.testing.assert_allclose(out["ev"][-1], i2[:10], rtol=1e-9)
    assert is_png(tmp_path / "isovol_polygons.png")


def test_mds_puts_identical_shapes_on_one_spot(examples, tmp_path):
    ex = examples("mds_collection")
    out = ex.main(["--quick", "--out", str(tmp_path)])
    names, d = out["names"], out["d"]

    def dist(a, b):
        return d[names.index(a), names.index(b)]

    median = np.median(d[~np.eye(len(d), dtype=bool)])
    for a, b in (("S1", "SR"), ("D1", "D2"), ("D1", "D3"), ("B1", "B1'")):
        assert dist(a, b) < 0.1 * median, (a, b)
    # similar shapes group: each hood is the other's nearest neighbour, B2's nearest is a B1
    for a, near in (("H1", {"H2"}), ("H2", {"H1"}), ("B2", {"B1", "B1'"})):
        nearest = min((n for n in names if n != a), key=lambda n: dist(a, n))
        assert nearest in near, (a, nearest)
    assert is_png(tmp_path / "mds_collection.png")


def test_cad_conversion_finds_the_coarsest_preserving_tessellation(examples):
    pytest.importorskip("gmsh")
    out = examples("cad_conversion").main(["--quick"])
    verdicts = {r["h"]: r["verdict"] for r in out["rows"]}
    # the fine STLs are proven the part to 0.2 %; h = 0.2 is proven changed; h = 0.4 is too coarse to prove either
    assert verdicts[0.05] == verdicts[0.1] == "preserved" and verdicts[0.2] == "changed"
    assert verdicts[0.4] == "undetermined" and out["coarsest"] == 0.1
    # a unit cube with one edge filleted, r = 0.2: 6 − 2r + πr/2 − 2(1 − π/4)r², to the exact faces' 1e-8
    r = 0.2
    assert abs(out["original"].measure - (6 - 2 * r + math.pi * r / 2 - 2 * (1 - math.pi / 4) * r * r)) < 1e-8
