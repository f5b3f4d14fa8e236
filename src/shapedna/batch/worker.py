"""The one worker function of every batch: a spectrum, or its failure as one line.

``db add --jobs`` runs it in local worker processes and ``--scheduler`` on Dask workers,
which unpickle it by its module path (``shapedna.batch.worker.compute_one``): both give the
same spectra, bit for bit, for the same keyword arguments.
"""

from __future__ import annotations

from typing import Any

from ..errors import failure_text
from ..solve import Spectrum

__all__ = ["compute_one"]


def compute_one(source: str, **options: Any) -> tuple[str, Spectrum | None, str | None]:
    """``(source, spectrum, None)`` or ``(source, None, error)``: a spectrum file read, anything else computed.

    Parameters
    ----------
    source : str
        A path or a shape spec.
    **options
        Keyword arguments of :func:`shapedna.compute_spectrum` (``k``, ``degree``, ``bc``,
        ``estimate_errors``, ``read=ReadOptions(...)``, ``solver=SolverOptions(...)`` or their
        flat keywords).

    Every failure is an error line — a third-party ``sys.exit``, ``MemoryError`` and
    unexpected exceptions included (:func:`shapedna.errors.failure_text`) —, never the end
    of the batch; ``KeyboardInterrupt`` still stops it.
    """
    from ..compute import compute_spectrum
    from ..solve.spectrum_io import read_if_spectrum

    try:
        spectrum = read_if_spectrum(source)
        return source, spectrum if spectrum is not None else compute_spectrum(source, **options), None
    except (Exception, SystemExit) as err:
        return source, None, failure_text(err)


def _compute_job(job: tuple[str, dict[str, Any]]) -> tuple[str, Spectrum | None, str | None]:
    """:func:`compute_one` of a ``(source, keyword arguments)`` pair (what a process pool or Dask task calls)."""
    source, options = job
    return compute_one(source, **options)
