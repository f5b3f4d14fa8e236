"""The ``shapedna`` console script: ``--version`` answered before anything heavy is imported."""

from __future__ import annotations

import os
import sys

__all__ = ["main", "one_blas_thread"]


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


def main() -> int:
    """``shapedna``: the version at once, everything else through :func:`shapedna.cli.main.main`."""
    if sys.argv[1:] == ["--version"]:
        from .._version import __version__

        print(f"shapedna {__version__}")
        return 0
    one_blas_thread()
    from .main import main as run

    return run()
