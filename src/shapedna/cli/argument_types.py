"""The value checks of the numeric options, as argparse types (a bad value is a usage error naming it)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from ..fem.lagrange import MAX_DEGREE

__all__ = [
    "EIGENFUNCTION_INDEX",
    "EIGENVALUE_COUNT",
    "ELEMENT_DEGREE",
    "LENGTH",
    "NON_NEGATIVE",
    "POSITIVE",
    "RESOLUTION",
    "SHAPE_COUNT",
    "VALUE_COUNT",
    "WORKER_COUNT",
]


def _int_at_least(low: int, what: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is not {what}")
        return value

    parse.__name__ = "int"
    return parse


def _degree(text: str) -> int:
    value = _int_at_least(1, f"an element degree 1–{MAX_DEGREE}")(text)
    if value > MAX_DEGREE:
        raise argparse.ArgumentTypeError(f"{value} is not an element degree 1–{MAX_DEGREE}")
    return value


def _float_above(low: float, *, strict: bool) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (value > low if strict else value >= low) or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"{text} must be a finite number {'>' if strict else '≥'} {low:g}")
        return value

    parse.__name__ = "float"
    return parse


EIGENVALUE_COUNT = _int_at_least(1, "a positive number of eigenvalues")
ELEMENT_DEGREE = _degree
WORKER_COUNT = _int_at_least(1, "a positive number of worker processes")
SHAPE_COUNT = _int_at_least(1, "a positive number of stored shapes")
VALUE_COUNT = _int_at_least(1, "a positive number of values")
RESOLUTION = _int_at_least(1, "a positive resolution")
EIGENFUNCTION_INDEX = _int_at_least(0, "an eigenfunction index (0 = the lowest)")
LENGTH = _float_above(0.0, strict=True)
POSITIVE = _float_above(0.0, strict=True)
NON_NEGATIVE = _float_above(0.0, strict=False)
