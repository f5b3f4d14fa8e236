"""Jobs on a Dask cluster (``shapedna serve --scheduler ADDR``): the same interface as the local worker pool.

A task travels with its upload's bytes (a Dask worker never sees a path of the server) and runs
:func:`~shapedna.web.worker.run_task` there; its phases come back as Dask events on the topic
:data:`TOPIC` (``Worker.log_event`` → ``Client.subscribe_topic``).  A worker lost while computing is
retried by Dask up to its ``allowed-failures``, then the job fails with a clear error.  A Dask task
cannot be killed: cancelling (or passing the time limit) releases its future and fails or cancels the
job at once; the worker finishes the computation and its result is dropped.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from .jobs import KILLED, JobBoard, QueueFull
from .worker import Task, TaskResult, run_task

__all__ = ["TOPIC", "ClusterPool"]

logger = logging.getLogger(__name__)

#: The Dask event topic of the jobs' phases.
TOPIC = "shapedna-web-progress"


def _on_worker(task: Task) -> TaskResult:
    """Run ``task`` on a Dask worker, reporting its phases as events."""
    from distributed import get_worker

    worker = get_worker()

    def phase(name: str) -> None:
        worker.log_event(TOPIC, {"job": task.job_id, "phase": name})

    return run_task(task, phase)


class ClusterPool:
    """Tasks on the Dask cluster at ``scheduler``; at most ``queue_size`` waiting beyond the cluster's threads."""

    def __init__(
        self,
        board: JobBoard,
        finish: Callable[[str, TaskResult], None],
        *,
        scheduler: str,
        queue_size: int = 16,
        time_limit: float = 600.0,
    ) -> None:
        from ..batch.cluster import cluster_client

        self.board, self.finish, self.time_limit = board, finish, float(time_limit)
        self._context = cluster_client(scheduler)
        self.client = self._context.__enter__()
        self._threads = sum(self.client.nthreads().values()) or 1
        self._limit = self._threads + max(1, queue_size)
        self._futures: dict[str, tuple[Any, float]] = {}
        self._lock = threading.Lock()
        self.client.subscribe_topic(TOPIC, self._phase)
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watchdog, daemon=True, name="shapedna-cluster-watch")
        self._watch.start()

    def _phase(self, event: tuple[float, dict]) -> None:
        msg = event[1]
        if isinstance(msg, dict) and msg.get("job") in self._futures:
            self.board.update(msg["job"], state="running", phase=str(msg.get("phase")), persist=False)

    def submit(self, task: Task) -> None:
        """Send ``task`` to the cluster; :class:`QueueFull` when too many are in flight."""
        with self._lock:
            if len(self._futures) >= self._limit:
                raise QueueFull(f"{len(self._futures)} jobs are on the cluster or waiting; try again in a moment")
            future = self.client.submit(_on_worker, task, key=f"shapedna-web-{task.job_id}", pure=False)
            self._futures[task.job_id] = (future, time.monotonic())
        future.add_done_callback(lambda f, job_id=task.job_id: self._done(job_id, f))

    def _done(self, job_id: str, future: Any) -> None:
        with self._lock:
            if self._futures.pop(job_id, None) is None:  # cancelled or timed out: already recorded
                return
        try:
            result = future.result()
        except Exception as err:  # KilledWorker, a lost scheduler, a cancelled future
            name = type(err).__name__
            how = "Dask's KilledWorker: every worker that tried it died" if name == "KilledWorker" else name
            result = TaskResult(job_id, error=KILLED.format(how=how))
        try:
            self.finish(job_id, result)
        except Exception:
            logger.exception("finishing job %s", job_id)
            self.board.update(job_id, state="failed", phase="failed", error="storing the result failed")

    def cancel(self, job_id: str) -> bool:
        """Release the job's future and cancel the job; False if it had ended."""
        with self._lock:
            entry = self._futures.pop(job_id, None)
        if entry is None:
            return False
        entry[0].cancel()
        self.board.update(job_id, state="cancelled", phase="cancelled", error="cancelled by the client")
        return True

    def _watchdog(self) -> None:
        while not self._stop.wait(0.5):
            now = time.monotonic()
            with self._lock:
                late = [j for j, (_, started) in self._futures.items() if now - started > self.time_limit]
                entries = [self._futures.pop(j) for j in late]
            for job_id, (future, _) in zip(late, entries, strict=True):
                future.cancel()
                self.board.update(
                    job_id,
                    state="failed",
                    phase="failed",
                    error=f"the job ran past the service's time limit ({self.time_limit:g} s): try a coarser mesh, "
                    "a lower degree or a smaller k",
                )

    def close(self) -> None:
        """Release every future and close the client."""
        self._stop.set()
        with self._lock:
            futures = [f for f, _ in self._futures.values()]
            self._futures.clear()
        for f in futures:
            f.cancel()
        self._context.__exit__(None, None, None)
