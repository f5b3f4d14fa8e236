"""Command-line interface.

A command runs its BLAS on one thread unless ``OPENBLAS_NUM_THREADS`` says otherwise: set here, before
NumPy loads OpenBLAS.  The library holds one BLAS thread in its solves and assemblies anyway
(threadpoolctl, ``EigenOptions.blas_threads``); a pool of idle OpenBLAS threads still cost every process
(2026-12-22, ``shapedna spectrum`` P1 k = 50 on a 2-core machine: femur, 3.9k vertices, 0.50 → 0.455 s
idle and 0.54 → 0.487 s with one other process spinning a core; ``refined_elephant``, 44k, 1.72–1.86 →
1.61–1.69 s).
"""

import os as _os

_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
