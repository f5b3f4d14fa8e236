"""A distance matrix written where the user asked: a heat map, CSV with labels, ``.npy``, or CSV on stdout."""

from __future__ import annotations

import csv
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

__all__ = ["write_matrix"]


def write_matrix(d: np.ndarray, labels: Sequence[str], target: str) -> Path | None:
    """Write a distance matrix: heat map (figure ending), CSV with the labels (``pandas.read_csv(f, index_col=0)``),
    ``.npy`` (the bare array, in the order of ``labels``), or CSV on standard output for ``-`` (returns ``None``).
    """
    if target == "-":
        _matrix_csv(d, labels, sys.stdout)
        return None
    path = Path(target)
    if path.suffix.lower() == ".npy":
        np.save(path, np.asarray(d, dtype=np.float64))
    elif path.suffix.lower() == ".csv":
        with path.open("w", newline="") as fh:
            _matrix_csv(d, labels, fh)
    else:
        from ..plot import plot_distance_matrix

        return plot_distance_matrix(d, labels, path)
    return path


def _matrix_csv(d: np.ndarray, labels: Sequence[str], fh: TextIO) -> None:
    w = csv.writer(fh, lineterminator="\n")
    w.writerow(["name", *labels])
    for label, row in zip(labels, d, strict=True):
        w.writerow([label, *(float(x) for x in row)])
