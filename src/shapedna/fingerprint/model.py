"""The :class:`Fingerprint` result object."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["Fingerprint"]


@dataclass(frozen=True, eq=False)
class Fingerprint:
    """A normalized, truncated spectrum with the recipe and the provenance of the spectrum.

    Attributes
    ----------
    values : (n,) array
        The fingerprint.
    normalization : str
        How the eigenvalues were made scale-free (see :mod:`shapedna.fingerprint.normalize`).
    n : int
        Number of values.
    reweight : bool
        Whether value i was divided by i.
    zeros_dropped : int
        Zero eigenvalues removed before truncation (one per component for
        Neumann and closed surfaces).
    scale : float
        The factor the eigenvalues were multiplied by.
    degree, n_dofs, boundary, dim, source, source_hash, version
        Provenance of the spectrum.
    """

    values: np.ndarray
    normalization: str
    n: int
    reweight: bool
    zeros_dropped: int
    scale: float
    degree: int = 1
    n_dofs: int = 0
    boundary: str = "neumann"
    dim: int = 2
    source: str = ""
    source_hash: str = ""
    version: str = ""

    def __post_init__(self) -> None:
        vals = np.array(self.values, dtype=np.float64, copy=True)
        vals.setflags(write=False)
        object.__setattr__(self, "values", vals)

    def __len__(self) -> int:
        return len(self.values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data; floats are kept at full precision (``repr`` round trip)."""
        d = asdict(self)
        d["values"] = self.values.tolist()
        d["kind"] = "shapedna-fingerprint"
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Fingerprint:
        """Inverse of :meth:`to_dict`."""
        fields = {k: v for k, v in data.items() if k != "kind"}
        missing = {"values", "normalization", "n", "reweight", "zeros_dropped", "scale"} - set(fields)
        if missing:
            raise ValueError(f"fingerprint data lacks {', '.join(sorted(missing))}")
        return cls(**fields)
