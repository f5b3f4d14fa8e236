"""Option groups with flat keywords beside them: the sentinel default and the one rule that joins the two."""

from __future__ import annotations

__all__ = ["UNSET", "grouped"]


class _Unset:
    """The default of a flat keyword that also lives in an options group (told apart from any value)."""

    _instance: _Unset | None = None

    def __new__(cls) -> _Unset:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "<default>"

    def __reduce__(self) -> str:
        return "UNSET"  # unpickles as this module's UNSET


#: Default of the flat keywords of ``load_shape`` and ``compute_spectrum`` (the group's value applies).
UNSET: object = _Unset()


def grouped(cls: type, group: object | None, flat: dict[str, object], *, name: str) -> object:
    """``group`` (an instance of the dataclass ``cls``, or its defaults) with the flat keywords that were given.

    Raises
    ------
    TypeError
        A flat keyword is given together with its group (``name=``), or ``group`` is not a ``cls``.
    """
    given = {k: v for k, v in flat.items() if v is not UNSET}
    if group is None:
        return cls(**given)
    if not isinstance(group, cls):
        raise TypeError(f"{name}= must be a {cls.__name__}, got {type(group).__name__}")
    if given:
        raise TypeError(f"give {', '.join(sorted(given))} or {name}=, not both")
    return group
