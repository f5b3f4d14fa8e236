"""``python -m shapedna``."""

import sys

from .cli.entry import defer_numpy_extras, one_blas_thread

one_blas_thread()  # before NumPy loads OpenBLAS (see there)
defer_numpy_extras()

from .cli.main import main  # noqa: E402

sys.exit(main())
