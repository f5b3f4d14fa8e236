"""Command-line interface.

A command runs its BLAS on one thread unless ``OPENBLAS_NUM_THREADS`` says otherwise: set here, before
NumPy loads OpenBLAS.  The library holds one BLAS thread in its solves and assemblies anyway
(threadpoolctl, ``EigenOptions.blas_threads``), and an idle OpenBLAS thread pool spins on the other
core: ``shapedna spectrum femur.off -k 50`` (3.9k vertices, 2-core machine, 2026-12-22, 9 paired runs)
used 0.47 s of CPU against 0.60 s with the pool's two threads — 0.472 against 0.480 s wall idle, 0.479
against 0.520 s with one other process spinning a core.
"""

import os as _os

_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
