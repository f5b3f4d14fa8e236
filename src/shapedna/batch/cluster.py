"""Spectra computed on a Dask cluster (extra ``cluster``), stored by the one process that holds the store.

Every task runs :func:`~shapedna.batch.worker.compute_one`, the worker function of ``--jobs`` too.

One task per shape.  A task carries the input as given — a built-in shape spec,
or the absolute path of a file, which every worker must be able to read (a file
system mounted at the same path everywhere: checked on every worker before any
work is sent) — and the compute options; never a store URL or credential.
Workers run one task at a time with one BLAS thread (``nthreads=1``: gmsh and
BLAS are not thread-safe together), so the spectra are bit-identical to those of
``db add --jobs``; the workers' shapedna, NumPy, SciPy and Python must match the
client's (checked with ``Client.get_versions(check=True)`` first).

Results are collected as they complete and written by the caller — the client
is the single writer, so the workers need no access to the store; one commit
per result (about 10 ms into PostgreSQL with its WAL flush) keeps up with
hundreds of workers at seconds per shape (see ``benchmarks/cluster.py``).  A
worker that dies under a task (killed, out of memory, past the time limit) has
its task rescheduled on another by the scheduler; a task that kills
``distributed.scheduler.allowed-failures`` workers comes back as failed.  The
scheduler or the connection to it going away ends the run with a
:class:`~shapedna.errors.ClusterError`; what was stored stays stored, and a
rerun resumes.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import dataclasses
import logging
import os
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .._optional import require
from .._options import grouped
from ..errors import ClusterError
from ..geometry.read_options import READ_OPTION_NAMES, ReadOptions
from ..solve import Spectrum
from .plan import plan_additions
from .worker import _compute_job

__all__ = ["WORKER_DIED", "add_shapes", "cluster_client", "compute_on_cluster", "compute_spectra"]

logger = logging.getLogger(__name__)

#: Packages whose versions must be the same on the client and every worker.
_SAME_VERSIONS = ("shapedna", "numpy", "scipy", "python")
#: What is recorded for an input whose task killed its workers (or ran past the time limit) too often.
WORKER_DIED = (
    "the Dask workers computing it died every time it was tried (killed, out of memory, or past the per-task time "
    "limit); try it alone with --jobs 1, or with a coarser mesh"
)
_BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_LIMITS: list = []


def _distributed() -> Any:
    return require("distributed", extra="cluster", purpose="computing on a Dask cluster (--scheduler)")


@contextlib.contextmanager
def cluster_client(scheduler: str, *, n_workers: int | None = None, security: Any = None) -> Iterator[Any]:
    """A ``distributed.Client`` for ``scheduler``: ``"local"`` (a ``LocalCluster`` of one-thread worker processes,
    ``n_workers`` of them, default one per core, closed on exit), or an address ``tcp://HOST:8786`` /
    ``tls://HOST:8786`` (with ``security``, a ``distributed.Security``; for ``tls://`` without it, Dask's
    configuration ``distributed.comm.tls.*`` is used)."""
    distributed = _distributed()
    if scheduler == "local":
        import dask

        workers = n_workers or os.cpu_count() or 1
        env = dict.fromkeys(_BLAS_VARIABLES, "1")
        # the scheduler of a local cluster runs in this process, and Dask's loggers have their own INFO level:
        # their start-up chatter (33 lines) only with -vv
        quiet = logger.getEffectiveLevel() > logging.DEBUG
        dask_loggers = [logging.getLogger(name) for name in ("distributed", "bokeh", "tornado")]
        levels = [lg.level for lg in dask_loggers]
        if quiet:
            for lg in dask_loggers:
                lg.setLevel(logging.WARNING)
        try:
            with dask.config.set({"distributed.scheduler.allowed-failures": 2}):
                cluster = distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    env=env,
                    scheduler_kwargs={"dashboard": False},
                    dashboard_address=":0",
                    silence_logs=logging.WARNING if quiet else False,
                )
            try:
                with distributed.Client(cluster) as client:
                    yield client
            finally:
                cluster.close()
        finally:
            for lg, level in zip(dask_loggers, levels, strict=True):
                lg.setLevel(level)
        return
    try:
        client = distributed.Client(scheduler, timeout=30, security=security)
    except (OSError, TimeoutError) as err:
        raise ClusterError(
            f"cannot reach the Dask scheduler {scheduler}: {' '.join(str(err).split())}; start it (dask scheduler) "
            "or check the address"
        ) from None
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()


def _one_blas_thread() -> None:
    """On a worker: one BLAS thread from now on (environment for later libraries, threadpoolctl for loaded ones)."""
    if _LIMITS:
        return
    for var in _BLAS_VARIABLES:
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        _LIMITS.append(None)
        return
    _LIMITS.append(threadpool_limits(1))


def _versions() -> dict[str, str]:
    import platform

    import numpy
    import scipy

    from .. import __version__

    return {
        "shapedna": __version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }


def _unreadable(paths: Sequence[tuple[str, int]]) -> list[str]:
    """On a worker: the paths it cannot read as the client sees them (missing, unreadable, other size)."""
    bad = []
    for path, size in paths:
        try:
            if os.stat(path).st_size != size or not os.access(path, os.R_OK):
                bad.append(path)
        except OSError:
            bad.append(path)
    return bad


def _check_workers(client: Any, files: Sequence[tuple[str, int]]) -> None:
    """Refuse, in one line, a cluster whose workers differ from the client or cannot read the inputs."""
    _distributed()  # the extra is installed (a clear message otherwise)
    try:
        client.wait_for_workers(1, timeout=60)
    except (TimeoutError, OSError) as err:
        raise ClusterError(f"no Dask worker joined the scheduler within 60 s ({err}); start workers") from None
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            client.get_versions(check=True, packages=["shapedna", "scipy"])
        except ValueError as err:
            raise ClusterError(
                f"the Dask workers run other versions of Dask's packages than this client: {' '.join(str(err).split())}"
            ) from None
    mine = _versions()
    for worker, theirs in client.run(_versions).items():
        differ = [f"{p} {theirs.get(p)} (here {mine[p]})" for p in _SAME_VERSIONS if theirs.get(p) != mine[p]]
        if differ:
            raise ClusterError(
                f"Dask worker {worker} runs {', '.join(differ)}: install the same versions on every worker, so that "
                "spectra do not depend on where they were computed"
            )
    threads = {w: info.get("nthreads", 1) for w, info in client.scheduler_info()["workers"].items()}
    many = {w: n for w, n in threads.items() if n != 1}
    if many:
        worker, n = next(iter(many.items()))
        raise ClusterError(
            f"Dask worker {worker} runs {n} threads: start every worker with --nthreads 1 (one task per process; "
            "gmsh and BLAS are not thread-safe together)"
        )
    client.run(_one_blas_thread)
    if files:
        for worker, bad in client.run(_unreadable, list(files)).items():
            if bad:
                raise ClusterError(
                    f"Dask worker {worker} cannot read {len(bad)} of the {len(files)} input files (e.g. {bad[0]}): "
                    "put them on a file system that every worker mounts at the same path"
                )


def _overrun(source: str, limit: float) -> None:
    """Watchdog of a task past its time limit: end this worker process (the nanny starts a new one)."""
    logger.error("shapedna task %s ran past its time limit of %g s: ending this worker", source, limit)
    os._exit(70)


def _run_task(given: str, path: str, options: dict[str, Any], limit: float | None) -> tuple:
    """On a worker: ``compute_one(path, **options)`` under one BLAS thread and the time limit, named by ``given``."""
    _one_blas_thread()
    timer = None
    if limit:
        timer = threading.Timer(limit, _overrun, args=(given, limit))
        timer.daemon = True
        timer.start()
    try:
        _, spectrum, error = _compute_job((path, options))
    finally:
        if timer is not None:
            timer.cancel()
    if spectrum is not None and path != given and spectrum.source == path:
        spectrum = dataclasses.replace(spectrum, source=given)  # stored as given, as --jobs stores it
    return given, spectrum, error


def compute_on_cluster(
    client: Any,
    sources: Sequence[str],
    options: dict[str, Any],
    *,
    time_limit: float | None = None,
) -> Iterator[tuple[str, Spectrum | None, str | None]]:
    """``(source, spectrum, error)`` of every source, computed as ``compute_one(source, **options)`` on the cluster.

    The results come as they complete.  Raises
    :class:`~shapedna.errors.ClusterError` when the cluster cannot do the work
    (other versions, several threads per worker, unreadable inputs) or goes away.
    """
    distributed = _distributed()
    paths = {s: str(Path(s).resolve()) if Path(s).is_file() else s for s in sources}
    files = sorted({(p, os.stat(p).st_size) for s, p in paths.items() if p != s or Path(s).is_file()})
    _check_workers(client, files)
    lost = (OSError, TimeoutError, distributed.comm.CommClosedError)
    # a cancelled task (the cluster went away): Dask's FutureCancelledError derives from concurrent.futures'
    cancelled = (concurrent.futures.CancelledError, asyncio.CancelledError)
    sizes = dict(files)
    order = sorted(range(len(sources)), key=lambda i: -sizes.get(paths[sources[i]], 0))  # largest files first
    pending = {}
    try:
        for i in order:
            source = sources[i]
            future = client.submit(
                _run_task, source, paths[source], options, time_limit, pure=False, key=f"shapedna-spectrum-{i}"
            )
            pending[future] = source
        # with_results: the results are fetched in the client's event loop as they complete, not one round trip
        # after another from here
        for future, outcome in distributed.as_completed(list(pending), with_results=True, raise_errors=False):
            source = pending.pop(future)
            if future.status == "error" and isinstance(outcome, tuple) and len(outcome) == 3:
                outcome = outcome[1]  # raise_errors=False gives a failed future's (type, exception, traceback)
            if future.status == "error" or isinstance(outcome, BaseException):
                if isinstance(outcome, distributed.KilledWorker):
                    outcome = (source, None, WORKER_DIED)
                elif isinstance(outcome, (*cancelled, *lost)):
                    raise _gone(client, len(pending), outcome) from None
                else:  # the task's own errors are results; this one is the cluster's
                    text = " ".join(str(outcome).split())
                    outcome = (source, None, f"the Dask task failed: {type(outcome).__name__}: {text}")
            future.release()
            yield outcome
    except lost as err:
        raise _gone(client, len(pending), err) from None
    finally:
        for future in pending:
            with contextlib.suppress(Exception):
                future.cancel()


def _gone(client: Any, left: int, err: BaseException) -> ClusterError:
    address = getattr(getattr(client, "scheduler", None), "address", None) or "the Dask scheduler"
    return ClusterError(
        f"lost the Dask scheduler {address} with {left} shapes not yet computed ({type(err).__name__}); what was "
        "stored stays stored: run the same command again to resume"
    )


def compute_spectra(
    sources: Sequence[str], *, client: Any, time_limit: float | None = None, **compute_options: Any
) -> Iterator[tuple[str, Spectrum | None, str | None]]:
    """``(source, spectrum, error)`` of every source, computed on the cluster of ``client`` as they complete.

    ``compute_options`` are those of :func:`shapedna.compute_spectrum` (``k``,
    ``degree``, ``bc``, ``read=`` or the flat reading keywords, …); a source that is a spectrum
    file is read instead.
    """
    yield from compute_on_cluster(client, sources, _grouped(compute_options), time_limit=time_limit)


def add_shapes(
    store: Any,
    sources: Sequence[str],
    *,
    client: Any,
    tags: tuple[str, ...] = (),
    time_limit: float | None = None,
    **compute_options: Any,
) -> tuple[list[int], list[tuple[str, str]]]:
    """Compute the spectra of ``sources`` on a Dask cluster and store them in ``store``; ``(ids, failures)``.

    What is already stored is planned out as ``db add`` does (:func:`~shapedna.batch.plan_additions`);
    failures are recorded in the store and returned as ``(source, error)``.
    """
    options = _grouped({"estimate_errors": True, **compute_options})  # as db add: estimates unless told not to
    todo, stale = plan_additions(store, sources, options)
    ids, failures = [], []
    for source, spectrum, error in compute_on_cluster(client, todo, options, time_limit=time_limit):
        if spectrum is None:
            store.record_failure(source, error or "unknown error")
            failures.append((source, error or "unknown error"))
        else:
            ids.append(store.store(spectrum, name=source, tags=tags, replaces=stale.get(source, []))[0])
    store.pack()  # the new rows into the query snapshot, as db add does
    return ids, failures


def _grouped(options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with the flat reading keywords gathered into ``read=ReadOptions(...)`` (for the planner)."""
    flat = {key: options[key] for key in READ_OPTION_NAMES if key in options}
    rest = {key: value for key, value in options.items() if key not in flat}
    rest["read"] = grouped(ReadOptions, rest.get("read"), flat, name="read")  # the rule of compute_spectrum
    return rest
