"""Lazy imports of optional dependencies with a message naming the extra."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import MissingDependencyError


def require(module: str, *, extra: str, purpose: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError`.

    Parameters
    ----------
    module : str
        Importable module name, e.g. ``"meshio"``.
    extra : str
        The shapedna extra that installs it, e.g. ``"io"``.
    purpose : str
        What the module is needed for, used in the message.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingDependencyError(
            f"{purpose} needs the optional package '{module}', which is not installed; "
            f"install it with: pip install 'shapedna[{extra}]'"
        ) from err


def available(module: str) -> bool:
    """Return whether ``module`` can be imported (without raising)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True
