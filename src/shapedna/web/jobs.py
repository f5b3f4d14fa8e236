"""Jobs: a bounded queue, worker processes that may die, and a record of every job that survives a restart.

A submission becomes a :class:`JobRecord` (persisted in a small SQLite file of the service's state
folder) and waits in a bounded queue (full: :class:`QueueFull`, which the API answers with 429).  Each of
``jobs`` dispatcher threads owns one worker process (``spawn``ed, so that it shares nothing with the
server's threads) and hands it one :class:`~shapedna.web.worker.Task` at a time, relaying its phases.  A
worker that dies — SIGKILL, the out-of-memory killer, a crash in a native library — fails its job with
a clear error and is replaced; a job past its time limit, or cancelled, has its worker killed the same
way.  What happens after the computation (storing, identifying) is the caller's ``finish`` callback,
run in the dispatcher thread, never in the server's event loop.  Jobs that were queued or running when
the service stopped are failed, and say so, when it starts again.
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import queue
import secrets
import signal
import sqlite3
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .worker import Task, TaskResult, worker_main

__all__ = ["JobBoard", "JobRecord", "QueueFull", "WorkerPool"]

logger = logging.getLogger(__name__)

RESTARTED = "the service stopped while this job was {state}; submit it again"
KILLED = (
    "the worker computing this job was killed ({how}; possibly out of memory): try a coarser mesh, a lower degree "
    "or a smaller k"
)


class QueueFull(RuntimeError):
    """The queue of waiting jobs is full (the API's 429)."""


@dataclass
class JobRecord:
    """One job as the API reports it."""

    id: str
    label: str
    state: str = "queued"  # queued, running, done, failed, cancelled
    phase: str = "queued"
    created: float = field(default_factory=time.time)
    finished: float | None = None
    error: str | None = None
    result: dict | None = None

    def public(self) -> dict:
        """The record as JSON-ready data."""
        return asdict(self)


class JobBoard:
    """Every job's record, in memory and in ``path`` (SQLite), safe to use from many threads."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("CREATE TABLE IF NOT EXISTS jobs (id TEXT PRIMARY KEY, created REAL, record TEXT)")
        self._jobs: dict[str, JobRecord] = {}
        for (text,) in self._db.execute("SELECT record FROM jobs ORDER BY created"):
            record = JobRecord(**json.loads(text))
            if record.state in ("queued", "running"):
                record.error = RESTARTED.format(state=record.state)
                record.state, record.phase, record.finished = "failed", "failed", time.time()
                self._write(record)
            self._jobs[record.id] = record

    def _write(self, record: JobRecord) -> None:
        text = json.dumps(record.public())
        self._db.execute("INSERT OR REPLACE INTO jobs VALUES (?, ?, ?)", (record.id, record.created, text))

    def create(self, label: str) -> JobRecord:
        """A new queued job."""
        record = JobRecord(id=secrets.token_urlsafe(12), label=label)
        with self._lock:
            self._jobs[record.id] = record
            self._write(record)
        return record

    def get(self, job_id: str) -> JobRecord | None:
        """The record of ``job_id`` (a copy), or None."""
        with self._lock:
            record = self._jobs.get(job_id)
            return None if record is None else JobRecord(**record.public())

    def update(self, job_id: str, *, persist: bool = True, **changes: Any) -> JobRecord | None:
        """Change ``job_id``'s record; a finished job (done, failed, cancelled) does not change again."""
        with self._lock:
            record = self._jobs.get(job_id)
            if record is None or record.finished is not None:
                return None
            for key, value in changes.items():
                setattr(record, key, value)
            if record.state in ("done", "failed", "cancelled"):
                record.finished = time.time()
            if persist or record.finished is not None:
                self._write(record)
            return JobRecord(**record.public())

    def close(self) -> None:
        """Close the file."""
        with self._lock:
            self._db.close()


class _Worker:
    """One worker process and its end of the pipe."""

    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=worker_main, args=(child,), daemon=True, name="shapedna-web-worker")
        self.process.start()
        child.close()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        self.conn.close()


class WorkerPool:
    """``jobs`` worker processes fed from a queue of at most ``queue_size`` waiting jobs.

    ``finish(record_id, result)`` turns a worker's :class:`TaskResult` into the job's final state
    (store it, identify it); it runs in the dispatcher thread.
    """

    def __init__(
        self,
        board: JobBoard,
        finish: Callable[[str, TaskResult], None],
        *,
        jobs: int = 1,
        queue_size: int = 16,
        time_limit: float = 600.0,
    ) -> None:
        self.board = board
        self.finish = finish
        self.time_limit = float(time_limit)
        self._queue: queue.Queue[Task | None] = queue.Queue(maxsize=max(1, queue_size))
        self._cancelled: set[str] = set()
        self._lock = threading.Lock()
        self._ctx = mp.get_context("spawn")
        self._workers: list[_Worker | None] = [None] * max(1, jobs)
        self._threads = [
            threading.Thread(target=self._dispatch, args=(i,), daemon=True, name=f"shapedna-dispatch-{i}")
            for i in range(max(1, jobs))
        ]
        for t in self._threads:
            t.start()

    def submit(self, task: Task) -> None:
        """Queue ``task``; :class:`QueueFull` when the queue is full."""
        try:
            self._queue.put_nowait(task)
        except queue.Full:
            raise QueueFull(f"{self._queue.maxsize} jobs are waiting; try again in a moment") from None

    def cancel(self, job_id: str) -> bool:
        """Cancel a queued or running job (its worker is killed and replaced); False if it had ended."""
        record = self.board.get(job_id)
        if record is None or record.finished is not None:
            return False
        with self._lock:
            self._cancelled.add(job_id)
        self.board.update(job_id, state="cancelled", phase="cancelled", error="cancelled by the client")
        return True

    def close(self) -> None:
        """Stop the dispatchers and their workers."""
        for _ in self._threads:
            try:
                self._queue.put_nowait(None)
            except queue.Full:
                break
        for i, w in enumerate(self._workers):
            if w is not None:
                w.kill()
                self._workers[i] = None

    def _worker(self, slot: int) -> _Worker:
        w = self._workers[slot]
        if w is None or not w.process.is_alive():
            if w is not None:
                w.kill()
            w = self._workers[slot] = _Worker(self._ctx)
        return w

    def _dispatch(self, slot: int) -> None:
        try:
            self._worker(slot)  # started at once: the first job does not wait for an interpreter to start
        except Exception:
            logger.exception("starting a worker process")
        while True:
            task = self._queue.get()
            if task is None:
                return
            with self._lock:
                if task.job_id in self._cancelled:
                    self._cancelled.discard(task.job_id)
                    continue
            try:
                result = self._run(slot, task)
            except Exception as err:  # the pipe itself broke: the job fails, the service goes on
                logger.exception("job %s", task.job_id)
                result = TaskResult(task.job_id, error=f"the worker failed ({type(err).__name__}); submit it again")
            if result is None:  # cancelled
                continue
            try:
                self.finish(task.job_id, result)
            except Exception:
                logger.exception("finishing job %s", task.job_id)
                self.board.update(task.job_id, state="failed", phase="failed", error="storing the result failed")

    def _run(self, slot: int, task: Task) -> TaskResult | None:
        worker = self._worker(slot)
        self.board.update(task.job_id, state="running", phase="starting")
        worker.conn.send(task)
        start = time.monotonic()
        while True:
            with self._lock:
                cancelled = task.job_id in self._cancelled
                self._cancelled.discard(task.job_id)
            if cancelled:
                worker.kill()
                self._workers[slot] = None
                return None
            if time.monotonic() - start > self.time_limit:
                worker.kill()
                self._workers[slot] = None
                return TaskResult(
                    task.job_id,
                    error=f"the job ran past the service's time limit ({self.time_limit:g} s): try a coarser "
                    "mesh, a lower degree or a smaller k",
                )
            try:
                ready = worker.conn.poll(0.1)
                message = worker.conn.recv() if ready else None
            except (EOFError, OSError):
                message = None
                ready = True
            if message is None and (ready or not worker.process.is_alive()):
                worker.process.join(1)
                code = worker.process.exitcode
                self._workers[slot] = None
                how = f"{signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
                return TaskResult(task.job_id, error=KILLED.format(how=how))
            if message is None:
                continue
            if message[0] == "phase":
                self.board.update(task.job_id, phase=message[2], persist=False)
            elif message[0] == "result":
                return message[1]
