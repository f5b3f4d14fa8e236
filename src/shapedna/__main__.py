"""``python -m shapedna``."""

import sys

from .cli.entry import one_blas_thread

one_blas_thread()  # before NumPy loads OpenBLAS (see there)

from .cli.main import main  # noqa: E402

sys.exit(main())
