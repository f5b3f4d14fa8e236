"""One job's computation, as a worker process (or a Dask worker) runs it: bytes in, a spectrum and a view out.

The worker never receives a path of the server: an upload arrives as its bytes and is written under a
random name in the worker's own private folder, removed when the job ends.  Phases reach the server
through :mod:`shapedna.progress`.  What comes back is plain data (:class:`TaskResult`), so that a
process pipe or a Dask future carries it.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import failure_text

__all__ = ["VIEW_MODES", "Task", "TaskResult", "mesh_from", "run_task", "view_of", "worker_main"]

logger = logging.getLogger(__name__)

#: Eigenfunctions kept for the viewer (the lowest; more are rarely looked at and cost memory).
VIEW_MODES = 12


@dataclass(frozen=True)
class Task:
    """What a worker computes: one upload (``data`` with its ``suffix`` and ``label``) or one ``spec``.

    ``options`` are :func:`shapedna.compute_spectrum`'s keywords (``k``, ``degree``, ``bc``,
    ``estimate_errors``, ``read=ReadOptions``, ``solver=SolverOptions``); ``view`` asks for the mesh and
    the lowest eigenfunctions at its vertices.
    """

    job_id: str
    label: str
    options: dict[str, Any]
    data: bytes | None = None
    suffix: str = ""
    spec: str | None = None
    view: bool = True
    pair: Task | None = None  # verify: the converted model, computed after this one


@dataclass
class TaskResult:
    """A task's outcome: ``spectrum`` (and ``view``) or the one-line ``error`` the CLI would print."""

    job_id: str
    spectrum: Any = None
    view: dict[str, np.ndarray] | None = None
    error: str | None = None
    other: Any = None  # the pair's spectrum (verify)
    mesh: tuple[np.ndarray, np.ndarray] | None = None  # a mesh input's points and cells, for mesh maps
    other_mesh: tuple[np.ndarray, np.ndarray] | None = None


def view_of(spectrum: Any, shape: Any) -> dict[str, np.ndarray]:
    """The viewer's arrays: ``vertices`` (float32), surface ``triangles`` (int32; a solid's boundary), ``values``
    (float32, one row per eigenfunction, the lowest :data:`VIEW_MODES`), ``eigenvalues``."""
    points, cells = shape.stacked_mesh()
    cells = np.asarray(cells)
    if cells.shape[1] == 4:  # a solid: the faces that only one tetrahedron has
        faces = np.concatenate([cells[:, [1, 2, 3]], cells[:, [0, 3, 2]], cells[:, [0, 1, 3]], cells[:, [0, 2, 1]]])
        key = np.sort(faces, axis=1)
        _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
        cells = faces[first[counts == 1]]
    values = spectrum.vertex_values(len(points))[:, :VIEW_MODES].T
    return {
        "vertices": np.asarray(points, dtype=np.float32),
        "triangles": np.asarray(cells, dtype=np.int32),
        "values": np.nan_to_num(values).astype(np.float32),
        "eigenvalues": np.asarray(spectrum.eigenvalues[:VIEW_MODES], dtype=np.float64),
    }


def _mesh_of(shape: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """A triangle or tetrahedral mesh's points and cells (what a mesh map needs); ``None`` for other shapes."""
    from ..geometry import TetMesh, TriangleMesh

    if type(shape) not in (TriangleMesh, TetMesh):
        return None
    return np.asarray(shape.points, dtype=np.float64), np.asarray(shape.cells)


def mesh_from(arrays: tuple[np.ndarray, np.ndarray] | None) -> Any:
    """The mesh of :func:`_mesh_of`'s arrays again (``None`` stays ``None``)."""
    from ..geometry import TetMesh, TriangleMesh

    if arrays is None:
        return None
    points, cells = arrays
    return (TetMesh if cells.shape[1] == 4 else TriangleMesh)(points, cells)


def run_task(task: Task, phase: Callable[[str], None] | None = None) -> TaskResult:
    """Compute ``task`` (and its pair) in this process; every failure is the result's ``error`` (the CLI's line)."""
    result = _run_one(task, phase)
    if task.pair is None or result.error is not None:
        return result
    other = _run_one(task.pair, (lambda p: phase(f"second input: {p}")) if phase else None)
    if other.error is not None:
        return TaskResult(task.job_id, error=f"{task.pair.label}: {other.error}")
    return replace(result, other=other.spectrum, other_mesh=other.mesh)


def _run_one(task: Task, phase: Callable[[str], None] | None) -> TaskResult:
    from ..compute import compute_spectrum
    from ..geometry import load_shape
    from ..geometry.catalog import shape_from_spec
    from ..progress import reporting
    from ..solve.spectrum_io import read_if_spectrum
    from .uploads import check_spec, private_folder, write_private

    folder = None
    path = None
    try:
        with reporting(phase):
            options = dict(task.options)
            read = options.pop("read")
            if task.spec is not None:
                if phase:
                    phase("reading")
                shape = shape_from_spec(check_spec(task.spec), h=read.h, resolution=read.resolution)
            else:
                folder = private_folder()
                path = write_private(folder, task.data or b"", task.suffix)
                stored = read_if_spectrum(str(path))
                if stored is not None:  # a spectrum file: taken as it is (no mesh to view), its own source kept
                    own = stored.source if stored.source not in ("", str(path)) else task.label
                    return TaskResult(task.job_id, spectrum=replace(stored, source=own))
                if phase:
                    phase("reading")
                shape = load_shape(str(path), read)
            spectrum = compute_spectrum(shape, vectors=task.view, read=read, **options)
            view = view_of(spectrum, shape) if task.view else None
            spectrum = replace(spectrum, source=task.spec or task.label, eigenvectors=None, vertex_dofs=None)
            return TaskResult(task.job_id, spectrum=spectrum, view=view, mesh=_mesh_of(shape))
    except (Exception, SystemExit) as err:
        text = failure_text(err)
        if path is not None:  # the client knows its file by its own name, not by the random one
            text = text.replace(str(path), task.label).replace(path.name, task.label)
        return TaskResult(task.job_id, error=text)
    finally:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


def worker_main(conn: Any) -> None:
    """A worker process's loop: receive a :class:`Task`, send ``("phase", job_id, name)`` messages and then
    ``("result", TaskResult)``; ``None`` ends it."""
    logging.basicConfig(level=logging.WARNING)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return

        def phase(name: str, job_id: str = task.job_id) -> None:
            with contextlib.suppress(OSError, ValueError):
                conn.send(("phase", job_id, name))

        result = run_task(task, phase)
        try:
            conn.send(("result", result))
        except (OSError, ValueError):
            return
