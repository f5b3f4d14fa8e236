"""Every regression shape's eigenvalues as pinned before a restructuring (``shapes.py``).

Bit for bit on the machine that pinned them (the digest); elsewhere (another BLAS, another
thread count) within 1e-10 of λ_k, the eigensolver's own accuracy — a change of the
discretization moves them by far more (a wrong quadrature by 1e-6, a wrong degree by 1e-3).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from .shapes import PINNED, SHAPES, compute, digest


@pytest.mark.parametrize("name", list(SHAPES))
def test_regression_eigenvalues(name, record_property):
    pinned = json.loads(PINNED.read_text())[name]
    want = np.array([float.fromhex(x) for x in pinned["eigenvalues"]])
    got = compute(name)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * abs(want[-1]))
    record_property("bit_for_bit", digest(got) == pinned["sha256"])
