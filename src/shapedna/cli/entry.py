"""The ``shapedna`` console script: ``--version`` answered before anything heavy is imported."""

from __future__ import annotations

import sys

__all__ = ["main"]


def main() -> int:
    """``shapedna``: the version at once, everything else through :func:`shapedna.cli.main.main`."""
    if sys.argv[1:] == ["--version"]:
        from .._version import __version__

        print(f"shapedna {__version__}")
        return 0
    from .main import main as run

    return run()
