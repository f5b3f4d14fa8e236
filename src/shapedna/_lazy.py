"""A package's public names imported on first use (PEP 562): the one module ``__getattr__`` they share."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_getattr"]


def lazy_getattr(package: str, names: Mapping[str, str], namespace: dict[str, Any]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports each of ``names`` from its module on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : mapping
        Each name and its module, relative to the package (``"model"`` or ``".model"``).
    namespace : dict
        The package's ``globals()``: a name once imported is kept there (no second lookup).
    """

    def lookup(name: str) -> Any:
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = names[name] if names[name].startswith(".") else f".{names[name]}"
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    return lookup
