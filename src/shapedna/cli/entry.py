"""The ``shapedna`` console script: ``--version`` answered before anything heavy is imported."""

from __future__ import annotations

import os
import sys

__all__ = ["command_word", "defer_numpy_extras", "main", "one_blas_thread", "start_process"]


def one_blas_thread() -> None:
    """Run this process's BLAS on one thread unless ``OPENBLAS_NUM_THREADS`` says otherwise.

    For a process that *is* the command line (the console script, ``python -m shapedna``), before
    NumPy loads OpenBLAS; a program that imports the library keeps its own setting.  The library holds
    one BLAS thread in its solves and assemblies anyway (threadpoolctl, ``EigenOptions.blas_threads``),
    and an idle OpenBLAS thread pool spins on the other core: ``shapedna spectrum femur.off -k 50``
    (3.9k vertices, 2-core machine, 2026-12-22, 9 paired runs) used 0.47 s of CPU against 0.60 s with
    the pool's two threads — 0.472 against 0.480 s wall idle, 0.479 against 0.520 s with one other
    process spinning a core.
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


#: NumPy's subpackages that SciPy's array-API layer touches at import (it walks ``dir(numpy)``) and
#: the command line never uses: loaded on their first attribute access instead.
_DEFERRED = ("numpy.f2py", "numpy.testing", "numpy.polynomial", "numpy.ma")
#: Commands whose process runs threads that may reach NumPy (the web server's request threads, a batch's
#: or a cluster client's): Python 3.11's LazyLoader loads a module on first access without a lock, so two
#: threads could meet a half-loaded one; these import NumPy whole (their start-up does not count).
_THREADED_COMMANDS = ("serve", "db")


def defer_numpy_extras() -> None:
    """Import NumPy, registering the subpackages in :data:`_DEFERRED` as lazily loaded modules."""
    import importlib.util

    import numpy

    for name in _DEFERRED:
        if name in sys.modules:
            continue
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            continue
        loader = importlib.util.LazyLoader(spec.loader)
        spec.loader = loader
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        loader.exec_module(module)
        setattr(numpy, name.rpartition(".")[2], module)


def command_word(argv: list[str] | tuple[str, ...]) -> str | None:
    """The first word of ``argv`` after the top-level ``-v`` flags (the command, if it names one);
    ``None`` when another option comes first (``--help``, ``--version``) or there is none."""
    for arg in argv:
        if arg == "--verbose" or (arg.startswith("-v") and set(arg[1:]) == {"v"}):
            continue
        return None if arg.startswith("-") else arg
    return None


def start_process(argv: list[str]) -> None:
    """For the process that is the command line ``argv``: one BLAS thread, and NumPy's unused subpackages
    deferred unless the command runs threads (:data:`_THREADED_COMMANDS`)."""
    one_blas_thread()
    if command_word(argv) not in _THREADED_COMMANDS:
        defer_numpy_extras()


def main() -> int:
    """``shapedna``: the version at once, everything else through :func:`shapedna.cli.main.main`."""
    if sys.argv[1:] == ["--version"]:
        from .._version import __version__

        print(f"shapedna {__version__}")
        return 0
    start_process(sys.argv[1:])
    from .main import main as run

    return run()
