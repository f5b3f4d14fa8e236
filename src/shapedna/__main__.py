"""``python -m shapedna``."""

import sys

from .cli.entry import start_process

start_process(sys.argv[1:])  # before NumPy loads OpenBLAS (see there)

from .cli.main import main  # noqa: E402

sys.exit(main())
