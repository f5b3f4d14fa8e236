"""A kind of shape defined here, outside the library, is discretized and solved with no change to src/."""

import hashlib

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.geometry import CellGeometry, Shape
from shapedna.geometry.known_spectra import flat_torus_eigenvalues


class _FlatCells:
    """Straight cells given by their own vertex coordinates (each cell in its own chart)."""

    is_affine = True
    space_dim = 3

    def __init__(self, corners: np.ndarray) -> None:  # (m, 3, 3): the vertices of each cell
        self.origin = corners[:, 0]
        self.jac = np.ascontiguousarray((corners[:, 1:] - corners[:, :1]).transpose(0, 2, 1))  # (m, 3, 2)
        self.n_cells, self.ref_dim = len(corners), 2

    def evaluate(self, ref):
        x = self.origin[:, None, :] + np.einsum("msd,qd->mqs", self.jac, ref)
        return x, np.broadcast_to(self.jac[:, None], (self.n_cells, len(ref), 3, 2))


class FlatTorus(Shape):
    """The flat torus R²/(aZ × bZ): no embedding in R³ can give it, but its cells and their gluing can.

    Vertex ids wrap around (topological gluing); each cell is evaluated in its own unwrapped chart.
    """

    dim = 2

    def __init__(self, a: float, b: float, n: int) -> None:
        self.a, self.b, self.n = a, b, n
        self.source, self.notes = f"flat-torus:a={a},b={b},n={n}", ()
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        i, j = i.ravel(), j.ravel()
        quads = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
        tris = [(quads[0], quads[1], quads[3]), (quads[0], quads[3], quads[2])]
        cells, corners = [], []
        for tri in tris:
            ids = np.column_stack([(u % n) * n + (v % n) for u, v in tri])
            xy = np.stack([np.column_stack([u * a / n, v * b / n, 0 * u]) for u, v in tri], axis=1)
            order = np.argsort(ids, axis=1)  # ascending vertex ids orient the DOFs; the chart follows
            cells.append(np.take_along_axis(ids, order, axis=1))
            corners.append(np.take_along_axis(xy, order[:, :, None], axis=1))
        self.cells, self.corners = np.vstack(cells), np.vstack(corners)

    @property
    def n_components(self) -> int:
        return 1

    @property
    def has_boundary(self) -> bool:
        return False

    def content_hash(self) -> str:
        return hashlib.sha256(self.source.encode()).hexdigest()

    def cell_geometry(self) -> CellGeometry:
        return CellGeometry(self.cells, self.n * self.n, cell_map=_FlatCells(self.corners))

    def stacked_mesh(self):
        return self.corners.reshape(-1, 3), np.arange(3 * len(self.cells)).reshape(-1, 3)


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_a_shape_kind_defined_outside_the_library_converges_to_its_exact_spectrum(degree):
    a, b = 1.0, 1.5
    exact = flat_torus_eigenvalues(12, a, b)
    errors = []
    for n in (6, 12):
        spec = compute_spectrum(FlatTorus(a, b, n), k=12, degree=degree)
        assert spec.dim == 2 and spec.n_components == 1 and not spec.has_boundary
        assert spec.measure == pytest.approx(a * b, rel=1e-12)  # 1ᵀB1: the torus's area
        assert abs(spec.eigenvalues[0]) < 1e-8 * exact[1]
        errors.append(np.abs(spec.eigenvalues[1:] / exact[1:] - 1).max())
    rate = np.log2(errors[0] / errors[1])
    assert rate > 2 * degree - 0.4, f"P{degree}: eigenvalue error rate {rate:.2f}, expected 2p = {2 * degree}"
    assert spec.source == "flat-torus:a=1.0,b=1.5,n=12" and len(spec.source_hash) == 64


def test_curved_cells_glued_by_numbers_must_be_sorted():
    torus = FlatTorus(1.0, 1.0, 4)
    torus.cells = torus.cells[:, ::-1].copy()  # descending: the charts no longer match the DOF orientation
    with pytest.raises(ValueError, match="ascending order"):
        compute_spectrum(torus, k=3, degree=2)
