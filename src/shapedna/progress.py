"""The phase of a computation, as it happens: a hook for whoever runs one (a web job, a progress bar).

:func:`compute_spectrum` and the eigensolver call :func:`report` at the start of each phase; a caller
that wants to know installs a callback for the computations it starts with :func:`reporting`.  The
callback lives in a context variable, so that threads and tasks each see their own, and a
computation nobody watches pays one lookup per phase.

Phases, in order (those that do not apply are skipped): ``"reading"``, ``"assembling"``,
``"factorizing"``, ``"eigensolve"``, then ``"error estimate"`` followed by the phases of the
degree p + 1 computation, reported as ``"error estimate: assembling"`` and so on.
"""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["PHASES", "prefixed", "report", "reporting"]

#: The phases a computation reports, in order.
PHASES = ("reading", "assembling", "factorizing", "eigensolve", "error estimate")

_CALLBACK: contextvars.ContextVar[Callable[[str], None] | None] = contextvars.ContextVar(
    "shapedna_progress", default=None
)


def report(phase: str) -> None:
    """Tell the callback of the current context (if any) that ``phase`` starts."""
    callback = _CALLBACK.get()
    if callback is not None:
        callback(phase)


@contextmanager
def reporting(callback: Callable[[str], None] | None) -> Iterator[None]:
    """Computations started inside the block report their phases to ``callback`` (``None``: to nobody)."""
    token = _CALLBACK.set(callback)
    try:
        yield
    finally:
        _CALLBACK.reset(token)


@contextmanager
def prefixed(prefix: str) -> Iterator[None]:
    """Inside the block, phases reach the current callback as ``"{prefix}: {phase}"`` (a nested computation)."""
    outer = _CALLBACK.get()
    if outer is None:
        yield
        return
    with reporting(lambda phase: outer(f"{prefix}: {phase}")):
        yield
