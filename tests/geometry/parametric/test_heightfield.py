"""Height fields and images: z = s·f(x, y) with an exact-derivative bicubic interpolant."""

from math import pi

import numpy as np
import pytest

from shapedna import MeshError, compute_spectrum
from shapedna.cli.main import main
from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.geometry.parametric.heightfield import height_field_surface, read_image


def test_tilted_plane_is_isometric_to_a_stretched_rectangle():
    alpha = 0.75
    x = np.linspace(0, 1, 9)
    z = np.tile(alpha * x, (9, 1))  # rows are y, columns x: z = αx
    exact = rectangle_eigenvalues(np.hypot(1.0, alpha), 1.0, 6)
    errs = []
    for n in (8, 16):
        lam = compute_spectrum(height_field_surface(z, scale=1.0, resolution=n), k=6, degree=3, bc="dirichlet")
        errs.append(np.max(np.abs(lam.eigenvalues / exact - 1)))
    assert errs[0] / errs[1] > 50 and errs[1] < 1e-6, errs  # P3: h⁶, i.e. 64 per halving
    surf = height_field_surface(z, scale=1.0, resolution=8)
    assert compute_spectrum(surf, k=2, degree=1).measure == pytest.approx(np.hypot(1, alpha), rel=1e-12)


def test_smooth_height_field_converges_with_the_sampling():
    def spec(n):
        x = np.linspace(0, 1, n)
        z = 0.3 * np.outer(np.sin(pi * x), np.sin(pi * x))
        return compute_spectrum(height_field_surface(z, scale=1.0, resolution=24), k=8, degree=3, bc="dirichlet")

    ref = spec(129).eigenvalues
    errs = [np.max(np.abs(spec(n).eigenvalues / ref - 1)) for n in (9, 17, 33)]
    # the interpolant converges like h⁴ (cubic splines): errors fall by ≈ 16 per halving
    assert errs[0] / errs[1] > 8 and errs[1] / errs[2] > 8, errs


def test_bad_height_fields_are_rejected():
    with pytest.raises(MeshError, match="at least 4"):
        height_field_surface(np.zeros((3, 10)))
    z = np.zeros((5, 5))
    z[2, 2] = np.nan
    with pytest.raises(MeshError, match="NaN"):
        height_field_surface(z)


def test_colour_image_luminance_and_cli(tmp_path, capsys):
    pil = pytest.importorskip("PIL.Image")
    ny, nx = 12, 16
    rgb = np.zeros((ny, nx, 3), dtype=np.uint8)
    rgb[..., 0] = np.linspace(0, 255, nx).astype(np.uint8)[None, :]  # red ramp left → right
    rgb[..., 2] = 255
    path = tmp_path / "ramp.png"
    pil.fromarray(rgb).save(path)
    gray = read_image(path)
    assert gray.shape == (ny, nx)
    np.testing.assert_allclose(gray[0], (0.299 * rgb[0, :, 0] + 0.114 * 255) / 255, atol=1e-12)
    out = tmp_path / "ramp.json"
    assert main(["spectrum", str(path), "-k", "5", "--bc", "dirichlet", "-o", str(out)]) == 0
    assert "height field" in capsys.readouterr().out
