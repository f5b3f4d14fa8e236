"""Figures are produced headless, are real images, and show what they claim."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from shapedna import compute_spectrum
from shapedna.cli.main import main
from shapedna.fingerprint import classical_mds
from shapedna.plot import plot_distance_matrix, plot_mds, plot_spectrum


def is_png(path):
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_spectrum_and_matrix_figures(tmp_path):
    spec = compute_spectrum("sphere", k=20, degree=2, resolution=3)
    assert is_png(plot_spectrum([spec], tmp_path / "s.png"))
    svg = plot_spectrum([spec], tmp_path / "s.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "Weyl line" in svg
    d = np.array([[0, 1, 2], [1, 0, 1.5], [2, 1.5, 0]], float)
    assert is_png(plot_distance_matrix(d, ["a", "b", "c"], tmp_path / "d.png"))
    with pytest.raises(ValueError, match=r"\.png"):
        plot_spectrum([spec], tmp_path / "s.txt")


def test_mds_figure_plots_the_returned_coordinates(tmp_path):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(7, 2))
    coords, explained = classical_mds(np.linalg.norm(pts[:, None] - pts[None], axis=2))
    path, drawn = plot_mds(coords, list("abcdefg"), tmp_path / "m.png", explained=explained, groups=list("xxxyyyy"))
    assert is_png(path)
    np.testing.assert_allclose(np.sort(drawn, axis=0), np.sort(coords, axis=0))


def test_cli_mds_and_eigenfunction(tmp_path, capsys):
    out = tmp_path / "mds.png"
    args = ["mds", "sphere", "ellipsoid:a=1,b=1,c=1.3", "torus", "-p", "2", "-k", "15", "--resolution", "4"]
    assert main([*args, "-o", str(out), "--matrix", str(tmp_path / "mat.svg")]) == 0
    assert is_png(out) and (tmp_path / "mat.svg").stat().st_size > 1000
    assert "variance in 2-D" in capsys.readouterr().out
    ef = tmp_path / "ef.png"
    assert main(["plot", "eigenfunction", "torus:R=2,r=0.8", "-k", "5", "--index", "2", "-o", str(ef)]) == 0
    assert is_png(ef)
    assert main(["plot", "spectrum", "square", "disk", "-k", "10", "-o", str(tmp_path / "sp.pdf")]) == 0
    assert (tmp_path / "sp.pdf").read_bytes()[:4] == b"%PDF"


def test_mds_figure_gives_coincident_points_one_label(tmp_path):
    coords = np.array([[0.0, 0.0], [1e-4, 0.0], [1.0, 0.0], [0.0, 1.0]])
    path, drawn = plot_mds(coords, ["S1", "SR", "D1", "I1"], tmp_path / "m.svg")
    svg = path.read_text()
    assert "S1 / SR" in svg and "D1" in svg and "I1" in svg
    assert svg.count("SR") == 1  # not a second label on top of the first
    assert len(drawn) == 4
