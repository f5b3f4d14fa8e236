"""gmsh, imported lazily and used one session at a time.

gmsh keeps one global model per process and is not thread-safe.  Every use
goes through :func:`gmsh_session`, which holds a process-wide lock, initializes
gmsh without reading configuration files and with its terminal output off,
and always finalizes it — gmsh is never left initialized.  Inside one process
two sessions never overlap; threads wait for each other.

OpenCASCADE can crash the process on a damaged file (a STEP file with lines cut from its middle
segfaults inside its reader, in plain gmsh too): :func:`import_model` first reads the file in a
child process, and a child killed by a signal becomes a :class:`~shapedna.errors.CadFileError`
here (about 0.3 s per file; a file read again unchanged is not probed again).

A missing ``gmsh`` package is a :class:`~shapedna.errors.MissingDependencyError`
naming the extra ``cad``; a ``gmsh`` that is installed but cannot load its
shared library (no libGLU or X libraries: ``OSError`` on import) is a
:class:`~shapedna.errors.CadLibraryError` naming the Debian packages to install.
"""

from __future__ import annotations

import contextlib
import contextvars
import importlib
import logging
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

from ...errors import CadFileError, CadLibraryError, MissingDependencyError

__all__ = ["DEBIAN_PACKAGES", "gmsh_module", "gmsh_session", "import_model", "probe_readable", "probe_time_limit"]

logger = logging.getLogger(__name__)

#: What the gmsh wheel needs from the system on Debian/Ubuntu.
DEBIAN_PACKAGES = "libglu1-mesa libxcursor1 libxft2 libxinerama1 libxrender1 libxext6 libx11-6 libgl1"

_LOCK = threading.RLock()


def gmsh_module() -> ModuleType:
    """The ``gmsh`` module, or a typed error saying what to install."""
    try:
        return importlib.import_module("gmsh")
    except ImportError as err:
        raise MissingDependencyError(
            "reading CAD models (STEP, IGES, BREP) needs the optional package 'gmsh', which is not installed; "
            "install it with: pip install 'shapedna[cad]'"
        ) from err
    except OSError as err:  # the wheel's libgmsh cannot load its system libraries
        raise CadLibraryError(
            f"gmsh is installed but cannot load its system libraries ({err}); on Debian/Ubuntu install them "
            f"with: apt-get install {DEBIAN_PACKAGES}"
        ) from err


@contextmanager
def gmsh_session() -> Iterator[ModuleType]:
    """An initialized gmsh with an empty model, finalized on exit (one session per process at a time)."""
    gmsh = gmsh_module()
    with _LOCK:
        if gmsh.isInitialized():  # someone else's session in this process: do not touch it
            raise RuntimeError("gmsh is already initialized in this process; shapedna needs its own gmsh session")
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.Verbosity", 0)
            gmsh.model.add("shapedna")
            yield gmsh
        finally:
            gmsh.finalize()


def _import_shapes(gmsh: ModuleType, path: Path, target_unit: str) -> list:
    gmsh.option.setString("Geometry.OCCTargetUnit", target_unit)
    with _quiet_stdout():  # OpenCASCADE's readers write to the process's stdout
        # every shape, not only the highest-dimensional ones: a free face beside a solid is part of the surface
        return gmsh.model.occ.importShapes(str(path), highestDimOnly=False)


def import_model(gmsh: ModuleType, path: Path, *, target_unit: str = "", heal: float | None = None) -> list[str]:
    """Import the CAD file ``path`` into the current model; return notes on what was done.

    ``target_unit`` (OpenCASCADE's name, ``"MM"``, ``"M"``, ``"INCH"``, …) converts STEP and IGES
    coordinates to that unit.  ``heal`` is a tolerance: sew faces and fix small gaps up to it
    (OpenCASCADE's shape healing, which changes the geometry), only when given.
    """
    notes: list[str] = []
    probe_readable(path, heal=heal)
    try:
        entities = _import_shapes(gmsh, path, target_unit)
    except Exception as err:  # gmsh raises a bare Exception with its last error message
        if not (target_unit and "target unit" in _last_message(err)):
            raise CadFileError(f"{path}: OpenCASCADE cannot read it ({_last_message(err)})") from None
        # OpenCASCADE's IGES reader takes a target unit only once its controller is set up, which a
        # first import does: import once without, then again with the unit (never a unit left over from
        # an earlier read, which OpenCASCADE would otherwise keep for the whole process)
        with contextlib.suppress(Exception):
            _import_shapes(gmsh, path, "")
        gmsh.clear()
        try:
            entities = _import_shapes(gmsh, path, target_unit)
        except Exception as err2:
            raise CadFileError(f"{path}: OpenCASCADE cannot read it ({_last_message(err2)})") from None
    if heal is not None:
        before = sum(1 for dim, _ in entities if dim == 2)
        gmsh.model.occ.healShapes(  # all entities: faces given alone are not sewn
            [], tolerance=heal, fixDegenerated=True, fixSmallEdges=True, fixSmallFaces=True, sewFaces=True
        )
        gmsh.model.occ.synchronize()
        after = len(gmsh.model.getEntities(2))
        notes.append(
            f"shape healing and sewing with tolerance {heal:g} (OpenCASCADE; changes the geometry): "
            f"{before} faces read, {after} faces, {len(gmsh.model.getEntities(3))} solids after"
        )
    gmsh.model.occ.synchronize()
    if not gmsh.model.getEntities(2):
        raise CadFileError(f"{path}: the file holds no faces (empty, or not a CAD model)")
    return notes


#: The child of :func:`probe_readable`: every step that can crash on a damaged file — import, synchronize, a
#: coarse mesh of the faces — each announced on stdout first; errors are the parent's to report.
_PROBE = """
import os, sys
import gmsh
def step(name):
    sys.stdout.write(name + "\\n")
    sys.stdout.flush()
gmsh.initialize(readConfigFiles=False, interruptible=False)
gmsh.option.setNumber("General.Terminal", 0)
try:
    step("reading")
    gmsh.model.occ.importShapes(sys.argv[1], highestDimOnly=False)
    step("synchronizing")
    gmsh.model.occ.synchronize()
    if len(sys.argv) > 2 and sys.argv[2]:
        step("healing")
        gmsh.model.occ.healShapes(
            [], tolerance=float(sys.argv[2]), fixDegenerated=True, fixSmallEdges=True, fixSmallFaces=True,
            sewFaces=True
        )
        gmsh.model.occ.synchronize()
    if gmsh.model.getEntities(2):
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(-1, -1)
        diagonal = ((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2) ** 0.5
        gmsh.option.setNumber("Mesh.MeshSizeMax", max(diagonal / 8, 1e-300))
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        step("meshing")
        gmsh.model.mesh.generate(2)
except Exception:
    pass
step("done")
os._exit(0)
"""
#: Seconds the probe may take before the file counts as one OpenCASCADE cannot read, unless a read
#: asks for another limit (``ReadOptions.cad_time_limit``, CLI ``--cad-time-limit``).
PROBE_TIME_LIMIT = 300.0

#: The limit of the read in progress in this thread or task (``None``: :data:`PROBE_TIME_LIMIT`).
_TIME_LIMIT: contextvars.ContextVar[float | None] = contextvars.ContextVar("cad_probe_time_limit", default=None)


@contextmanager
def probe_time_limit(seconds: float | None) -> Iterator[None]:
    """Probes started inside the block may take ``seconds`` (``None``: the default); not positive: ValueError."""
    if seconds is not None and not float(seconds) > 0:
        raise ValueError(f"the CAD time limit must be positive seconds, got {seconds!r}")
    token = _TIME_LIMIT.set(None if seconds is None else float(seconds))
    try:
        yield
    finally:
        _TIME_LIMIT.reset(token)


def _time_limit() -> float:
    limit = _TIME_LIMIT.get()
    return PROBE_TIME_LIMIT if limit is None else limit


#: A step of the probe running longer than this is reported as still running (once).
PROBE_PROGRESS_AFTER = 15.0


#: Files whose probe ended normally, by (path, size, modification time): not probed again.
_PROBED: set[tuple[str, int, int]] = set()


def probe_readable(path: Path, *, heal: float | None = None) -> None:
    """Read ``path`` once with OpenCASCADE in a child process; a crash there is a CadFileError here.

    The child imports, synchronizes, heals (with ``heal``) and meshes the faces coarsely, announcing
    each step, which is logged as it starts (and again if it runs past :data:`PROBE_PROGRESS_AFTER`).
    Only a child ended by a signal counts (a segfault, an abort, or the kernel's out-of-memory
    killer) or one running past the time limit (:func:`probe_time_limit`); read errors are left to the real import,
    which reports them with gmsh's message.  A file that passed is not probed again while its size
    and modification time (and the healing asked for) stay the same.
    """
    if not sys.executable:  # an embedded interpreter: no Python to start
        return
    try:
        st = Path(path).stat()
        key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns, heal)
    except OSError:  # the import reports it
        key = None
    if key is not None and key in _PROBED:
        return
    limit = _time_limit()
    returncode, phase = _run_probe(path, heal, limit)
    if returncode is None:
        raise CadFileError(
            f"{path}: OpenCASCADE took longer than {limit:g} s {phase or 'reading'} it (with a coarse trial "
            "mesh): the model is too large or damaged; export it again, simplify it, or allow more time "
            "(--cad-time-limit SECONDS)"
        )
    if returncode >= 0:
        with _LOCK:
            if key is not None:
                _PROBED.add(key)
        return
    try:
        name = signal.Signals(-returncode).name
    except ValueError:
        name = f"signal {-returncode}"
    why = "possibly out of memory" if name == "SIGKILL" else "the file is damaged or truncated"
    doing = "reading it" if phase in ("", "reading") else f"{phase} it"
    raise CadFileError(
        f"{path}: OpenCASCADE crashed {doing} ({name}; {why}): export the model again from the CAD system, "
        "or check that the file was copied whole"
    )


def _run_probe(path: Path, heal: float | None, limit: float) -> tuple[int | None, str]:
    """Run the probe child, logging its steps as they start; ``(return code or None on time-out, last step)``."""
    import selectors
    import time

    args = [sys.executable, "-c", _PROBE, str(path), "" if heal is None else repr(float(heal))]
    child = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    start = time.monotonic()
    phase, since, told = "", start, False
    buffer = b""
    with selectors.DefaultSelector() as sel:
        sel.register(child.stdout, selectors.EVENT_READ)
        while True:
            now = time.monotonic()
            if now - start > limit:
                child.kill()
                child.wait()
                return None, phase
            if not told and phase and now - since > PROBE_PROGRESS_AFTER:
                logger.warning("%s: still %s after %.0f s (OpenCASCADE)", path, phase, now - since)
                told = True
            if sel.select(timeout=1.0):
                chunk = os.read(child.stdout.fileno(), 4096)
                if not chunk:
                    break
                buffer += chunk
                *lines, buffer = buffer.split(b"\n")
                for line in lines:
                    word = line.decode(errors="replace").strip()
                    if word in _PHASES and word != "done":
                        phase, since, told = word, time.monotonic(), False
                        logger.info("%s: %s (OpenCASCADE, in a child process)", path, word)
    child.stdout.close()
    return child.wait(), phase


#: The steps the probe announces.
_PHASES = ("reading", "synchronizing", "healing", "meshing", "done")


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """File descriptor 1 pointed at the null device for the duration (C++ output cannot be redirected otherwise)."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _last_message(err: Exception) -> str:
    text = str(err).strip().splitlines()
    return text[-1] if text else type(err).__name__
