"""The service behind the HTTP routes: jobs in, results out, the store and the viewer's files beside it.

Kept apart from the routes (:mod:`shapedna.web.app`) so that it reads as what it does.  The store keeps
spectra only; the viewer's meshes and eigenfunctions live in the service's state folder
(:attr:`ServiceConfig.state_dir`, by default ``STORE.web/`` beside a SQLite store): ``views/shape-ID.npz``
for every shape the service stored (kept), ``views/job-ID.npz`` for uploads that were not stored
(removed :attr:`ServiceConfig.view_ttl` seconds after their job).  Job records are ``jobs.sqlite`` there.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..errors import StoreError
from ..geometry.read_options import ReadOptions
from ..solve.options import SolverOptions
from ..store.urls import is_postgres_url
from .jobs import JobBoard, JobRecord, WorkerPool
from .uploads import check_resolution, check_spec, check_upload, upload_label
from .worker import Task, TaskResult, mesh_from

__all__ = ["Forbidden", "Service", "ServiceConfig", "plain"]

logger = logging.getLogger(__name__)

MiB = 1 << 20
T = TypeVar("T")


class Forbidden(PermissionError):
    """A request to store without the token (the API's 403)."""


@dataclass(frozen=True)
class ServiceConfig:
    """How ``shapedna serve`` runs (its flags)."""

    db: str
    state_dir: Path | None = None
    token_file: Path | None = None
    jobs: int = 1
    queue_size: int = 16
    max_upload: int = 64 * MiB
    time_limit: float = 600.0
    view_ttl: float = 3600.0
    max_k: int = 500
    scheduler: str | None = None

    def state(self) -> Path:
        """The state folder (created): given, or ``STORE.web`` beside a SQLite store, or a cache folder for a URL."""
        if self.state_dir is not None:
            path = Path(self.state_dir)
        elif is_postgres_url(self.db):
            digest = hashlib.sha256(self.db.encode()).hexdigest()[:16]
            path = Path.home() / ".cache" / "shapedna" / f"web-{digest}"
        else:
            path = Path(f"{self.db}.web")
        (path / "views").mkdir(parents=True, exist_ok=True, mode=0o700)
        return path


def plain(obj: Any) -> Any:
    """``obj`` as JSON-ready data: numpy scalars and arrays as Python numbers and lists, NaN and ±inf as None."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, np.generic):
        return plain(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _options(form: dict[str, str], max_k: int) -> dict[str, Any]:
    """:func:`compute_spectrum`'s keywords from a submission's fields (checked; a bad one is a ValueError)."""

    def number(key: str, kind: type, default: Any = None) -> Any:
        text = form.get(key)
        if text in (None, ""):
            return default
        try:
            return kind(text)
        except ValueError:
            raise ValueError(f"{key} must be {'an integer' if kind is int else 'a number'}, got {text!r}") from None

    k, degree = number("k", int, 20), number("degree", int, 1)
    if not 1 <= k <= max_k:
        raise ValueError(f"k must be between 1 and {max_k}, got {k}")
    bc = form.get("bc") or "neumann"
    if bc not in ("neumann", "dirichlet"):
        raise ValueError(f"bc must be neumann or dirichlet, got {bc!r}")
    heal = number("heal", float)
    read = ReadOptions(
        h=number("h", float),
        resolution=number("resolution", int),
        weld=form.get("weld") or "manifold",
        solid=form.get("solid") in ("1", "true", "on"),
        unit=form.get("unit") or None,
        heal=heal,
    )
    if read.h is not None and not read.h > 0:
        raise ValueError(f"h must be positive, got {read.h}")
    check_resolution(read.resolution)
    return {
        "k": k,
        "degree": degree,
        "bc": bc,
        "estimate_errors": form.get("estimate_errors", "true") not in ("0", "false", "off"),
        "read": read,
        "solver": SolverOptions(),
    }


class Service:
    """The store, the jobs and the viewer's files of one ``shapedna serve``."""

    def __init__(self, config: ServiceConfig) -> None:
        from ..store import open_store

        self.config = config
        self.state = config.state()
        self.token = None
        if config.token_file is not None:
            self.token = Path(config.token_file).read_text().strip()
            if len(self.token) < 16:
                raise ValueError(f"the token in {config.token_file} is too short: use at least 16 random characters")
        writable = self.token is not None
        if not writable and not is_postgres_url(config.db) and not Path(config.db).is_file():
            raise StoreError(
                f"store {config.db} does not exist; create it with `shapedna db add ... --db {config.db}`, or give "
                "--token-file to let the service store what it is sent"
            )
        # one thread owns the store's connection (SQLite's objects stay in their thread) and its query cache
        self._store_thread = ThreadPoolExecutor(1, thread_name_prefix="shapedna-store")
        self.store = self._store_thread.submit(open_store, config.db, readonly=not writable).result()
        self._map_lock = threading.Lock()
        self._map_cache: tuple[Any, dict] | None = None
        self.board = JobBoard(self.state / "jobs.sqlite")
        if config.scheduler:  # the Dask cluster computes; the tasks carry the uploads' bytes
            from .cluster_pool import ClusterPool

            self.pool: WorkerPool | ClusterPool = ClusterPool(
                self.board, self._finish, scheduler=config.scheduler, queue_size=config.queue_size,
                time_limit=config.time_limit,
            )  # fmt: skip
        else:
            self.pool = WorkerPool(
                self.board, self._finish, jobs=config.jobs, queue_size=config.queue_size, time_limit=config.time_limit
            )
        # what to do with a job's result, by job id: (mode, store it?, the stored name)
        self._after: dict[str, tuple[str, bool, str | None]] = {}

    def on_store(self, fn: Callable[[Any], T]) -> T:
        """``fn(store)`` in the thread that owns the store (one at a time)."""
        return self._store_thread.submit(fn, self.store).result()

    def close(self) -> None:
        """Stop the workers; close the store and the job records."""
        self.pool.close()
        self.board.close()
        self.on_store(lambda store: store.close())
        self._store_thread.shutdown()

    # -- submissions ------------------------------------------------------------------------------------------

    def check_token(self, given: str | None) -> None:
        """Raise :class:`Forbidden` unless ``given`` is the service's token (compared in constant time)."""
        if self.token is None:
            raise Forbidden("this service is read-only (started without --token-file): it stores nothing")
        if not given or not hmac.compare_digest(given.encode(), self.token.encode()):
            raise Forbidden("storing needs the service's token (header 'Authorization: Bearer TOKEN')")

    def submit(
        self,
        form: dict[str, str],
        files: list[tuple[str | None, bytes]],
        *,
        token: str | None = None,
    ) -> JobRecord:
        """Queue a computation of one upload or spec (or, for ``verify``, two uploads); returns its record."""
        store_it = form.get("store") in ("1", "true", "on")
        if store_it:
            self.check_token(token)
        options = _options(form, self.config.max_k)
        tasks = []
        for name, data in files:
            suffix = check_upload(name, data[:512], len(data))
            tasks.append(dict(label=upload_label(name), data=data, suffix=suffix))
        spec = form.get("spec")
        if spec:
            spec = check_spec(spec)
            tasks.append(dict(label=spec, spec=spec))
        mode = form.get("mode") or "identify"
        if mode not in ("identify", "verify", "compare"):
            raise ValueError(f"mode must be identify, verify or compare, got {mode!r}")
        verify = mode != "identify"
        if len(tasks) != (2 if verify else 1):
            raise ValueError(f"send two inputs to {mode}" if verify else "send one file or one shape spec")
        self._expire_views()
        record = self.board.create(" vs ".join(t["label"] for t in tasks))
        main = Task(job_id=record.id, options=options, view=not verify, **tasks[0])
        if verify:
            main = replace(main, pair=Task(job_id=record.id, options=options, view=False, **tasks[1]))
        self._after[record.id] = (mode, store_it, form.get("name") or None)
        try:
            self.pool.submit(main)
        except Exception:
            self.board.update(record.id, state="failed", phase="failed", error="the queue is full")
            self._after.pop(record.id, None)
            raise
        return record

    def _finish(self, job_id: str, result: TaskResult) -> None:
        """A worker's result → the job's final record (stored and identified when asked); dispatcher thread."""
        mode, store_it, name = self._after.pop(job_id, ("identify", False, None))
        if result.error is not None:
            self.board.update(job_id, state="failed", phase="failed", error=result.error)
            return
        spectrum = result.spectrum
        out: dict[str, Any] = {"spectrum": spectrum.to_dict(), "view": result.view is not None}
        if result.other is not None:  # verify (the CLI's defaults: no normalization) or compare
            from ..fingerprint import RatioBound, compare_spectra, verify

            out["other"] = result.other.to_dict()
            meshes = mesh_from(result.mesh), mesh_from(result.other_mesh)
            ratio = RatioBound.between(*meshes) if None not in meshes else None  # as the CLI: a mesh map
            if mode == "verify":
                out["verification"] = verify(spectrum, result.other, ratio=ratio).to_dict()
            else:
                out["comparison"] = compare_spectra(spectrum, result.other, ratio=ratio).to_dict()
        else:
            self.board.update(job_id, phase="identifying", persist=False)
            out["identification"] = self._identify(spectrum, result.mesh)
        if store_it:
            self.board.update(job_id, phase="storing", persist=False)
            shape_id, written = self.on_store(lambda store: store.store(spectrum, name=name))
            out["shape_id"], out["stored"] = shape_id, written
            if result.view is not None and (written or not self._view_path(f"shape-{shape_id}").exists()):
                self._save_view(f"shape-{shape_id}", result.view)
        if result.view is not None:
            self._save_view(f"job-{job_id}", result.view)
        self.board.update(job_id, state="done", phase="done", result=plain(out))

    def _identify(self, spectrum: Any, mesh: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
        """The CLI's ``identify``: the rule, and mesh maps of a mesh suspect (its points and cells, ``mesh``)
        when the spectra leave it undetermined."""
        from ..store import identify
        from ..store.mesh_maps import mesh_ratios

        def run(store: Any) -> dict:
            result = identify(spectrum, store)
            notes: list[str] = []
            if result.verdict == "undetermined" and mesh is not None:
                ratios, notes = mesh_ratios(mesh_from(mesh), store, result.undecided)
                if ratios:
                    result = identify(spectrum, store, ratios=ratios)
            out = result.to_dict()
            out["notes"] = notes + out["notes"]
            return out

        try:
            return plain(self.on_store(run))
        except ValueError as err:  # no error estimates, or nothing of its kind stored
            return {"verdict": None, "candidates": [], "notes": [str(err)]}

    # -- the viewer's files -------------------------------------------------------------------------------------

    def _view_path(self, key: str) -> Path:
        return self.state / "views" / f"{key}.npz"

    def _save_view(self, key: str, view: dict[str, np.ndarray]) -> None:
        path = self._view_path(key)
        tmp = path.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, **view)
        tmp.replace(path)

    def view(self, key: str) -> dict[str, np.ndarray] | None:
        """The viewer's arrays of ``shape-ID`` or ``job-ID``, or None if none are kept."""
        path = self._view_path(key)
        if not path.is_file():
            return None
        with np.load(path) as data:
            return {name: data[name] for name in data.files}

    def _expire_views(self) -> None:
        cutoff = time.time() - self.config.view_ttl
        for path in (self.state / "views").glob("job-*.npz"):
            try:
                if path.stat().st_mtime < cutoff:
                    path.unlink()
            except OSError:
                pass

    # -- reading the store --------------------------------------------------------------------------------------

    def shapes(self, offset: int, limit: int) -> dict:
        """A page of stored shapes (id, name, source, element, k)."""
        total, page = self.on_store(lambda store: (len(store), store.page(offset, limit)))
        return {"total": total, "offset": offset, "shapes": [self._summary(r) for r in page]}

    @staticmethod
    def _summary(row: Any) -> dict:
        s = row.spectrum
        return plain(
            {"id": row.id, "name": row.name, "source": s.source, "element": s.element, "k": len(s.eigenvalues)}
        )

    def shape(self, shape_id: int) -> dict:
        """One stored shape's record and spectrum (KeyError if there is none)."""
        row = self.on_store(lambda store: store.get(shape_id))
        has_view = self._view_path(f"shape-{shape_id}").is_file()
        return plain(
            {**self._summary(row), "spectrum": row.spectrum.to_dict(), "tags": list(row.tags), "view": has_view}
        )

    def nearest(self, shape_id: int, n: int) -> dict:
        """The ``n`` stored shapes nearest to stored shape ``shape_id`` (itself excluded), with their distances."""
        hits = self.on_store(lambda store: store.query(store.get(shape_id).spectrum, top=n + 1))
        found = [{"distance": d, **self._summary(r)} for d, r in hits if r.id != shape_id][:n]
        return plain({"id": shape_id, "normalization": "first", "distance": "log-rms", "nearest": found})

    def collection_map(self) -> dict:
        """The collection's map (:func:`shapedna.store.collection_map.collection_map`), cached until a write."""
        from ..store.collection_map import collection_map

        def compute(store: Any) -> tuple[Any, Any, dict]:
            generation = store._generation()
            if self._map_cache is not None and self._map_cache[0] == generation:
                return generation, None, {}
            found = collection_map(store)
            rows = store.get_many([int(i) for i in found.ids])
            return generation, found, {r.id: r.name or r.spectrum.source for r in rows}

        with self._map_lock:
            try:
                generation, found, names = self.on_store(compute)
            except ValueError as err:
                return {"ids": [], "x": [], "y": [], "names": [], "method": None, "notes": [str(err)], "cached": False}
            if found is None:
                return {**self._map_cache[1], "cached": True}
            out = plain(
                {
                    "ids": found.ids,
                    "x": found.coords[:, 0],
                    "y": found.coords[:, 1],
                    "names": [names[int(i)] for i in found.ids],
                    "method": found.method,
                    "explained": found.explained,
                    "problem": {"dim": found.problem.dim, "dirichlet": found.problem.dirichlet},
                    "notes": [],
                }
            )
            self._map_cache = (generation, out)
        return {**out, "cached": False}
