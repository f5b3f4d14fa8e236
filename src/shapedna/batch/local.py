"""Spectra computed in local worker processes (``db add --jobs``) that fail alone and die with their parent.

Every failure of an input — a shapedna error, a third-party ``sys.exit``,
``MemoryError``, an unexpected exception, even a worker killed under it — is a
one-line error for that input, and the batch goes on.  Workers end when the
``db add`` process ends, however it ends (``kill -9`` included).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Iterator, Sequence

from ..solve import Spectrum
from .worker import _compute_job

__all__ = ["WORKER_START_METHOD", "computed"]

#: What ``db add`` records when a worker process dies under an input (killed for memory, a crash).
_WORKER_DIED = (
    "the worker process computing it died (killed by the system, e.g. for want of memory, or crashed); "
    "try it alone with --jobs 1, or with a coarser mesh"
)


def computed(sources: Sequence[str], options: dict, *, jobs: int) -> Iterator[tuple[str, Spectrum | None, str | None]]:
    """``(source, spectrum, error)`` of every source as it is computed: in order with one job, else as finished.

    ``options`` are the keyword arguments of :func:`~shapedna.batch.worker.compute_one`.
    """
    if jobs <= 1:
        yield from (_compute_job((source, options)) for source in sources)
        return
    yield from _in_workers(sources, options, jobs)


#: How the --jobs workers start: fresh interpreters, not forks.  A fork inherits this process's BLAS thread
#: pools (a supernodal CHOLMOD solve done earlier in the process leaves OpenBLAS's threads running) in a state
#: whose locks may never be released: the forked workers hung on their first solve.
WORKER_START_METHOD = "spawn"


def _in_workers(sources: Sequence[str], options: dict, jobs: int) -> Iterator[tuple[str, Spectrum | None, str | None]]:
    """Compute in ``jobs`` worker processes; a worker that dies fails only its own input.

    After a worker died, the inputs left are computed one process each, so that
    the input that kills its worker is known (and recorded as failed).
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context(WORKER_START_METHOD)

    # largest files first: a big input started last would leave the other workers idle at the end
    left, alone = sorted(enumerate(sources), key=lambda item: -_file_size(item[1])), False
    while left:
        batch, done = (left[:1] if alone else left), set()
        try:
            with ProcessPoolExecutor(
                max_workers=1 if alone else jobs,
                mp_context=context,
                initializer=_init_worker,
                initargs=(os.getpid(),),
            ) as pool:
                futures = {pool.submit(_compute_job, (source, options)): i for i, source in batch}
                for future in as_completed(futures):
                    result = future.result()
                    done.add(futures[future])
                    yield result
        except BrokenProcessPool:
            if alone:
                done.add(batch[0][0])
                yield batch[0][1], None, _WORKER_DIED
            alone = True
        left = [(i, source) for i, source in left if i not in done]


def _file_size(source: str) -> int:
    """Bytes of the file ``source`` names, 0 for a shape spec or a missing file (the order of work only)."""
    try:
        return os.stat(source).st_size
    except (OSError, ValueError):
        return 0


def _init_worker(parent: int) -> None:
    """Worker initializer: end with the ``db add`` process, whatever ends it; one BLAS thread."""
    _die_with_parent(parent)
    _single_blas_thread()


def _die_with_parent(parent: int) -> None:
    """Make the kernel kill this worker when its parent dies (Linux: ``PR_SET_PDEATHSIG``; elsewhere a watcher).

    ``kill -9`` of the parent gives it no chance to stop its workers, which would
    otherwise compute on, orphaned.
    """
    armed = False
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            armed = ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="watch-parent").start()


def _watch_parent(parent: int) -> None:
    """End this process once its parent is gone (it is re-parented)."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


_WORKER_LIMITS: list = []


def _single_blas_thread() -> None:
    """Worker initializer: one BLAS thread per process (N workers on N cores, no oversubscription).

    Environment variables cover BLAS libraries loaded later; threadpoolctl those
    already loaded, including SciPy's own OpenBLAS, imported first.
    """
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import scipy.linalg  # noqa: F401  (load SciPy's LAPACK/BLAS now, so that the limit reaches it)
    from threadpoolctl import threadpool_limits

    _WORKER_LIMITS.append(threadpool_limits(1))
