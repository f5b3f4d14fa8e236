"""What a batch still has to compute: the resume planner of ``db add`` (``--jobs`` and ``--scheduler`` alike)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..geometry import load_shape
from ..geometry.read_options import ReadOptions, canonical_recipe
from ..solve.spectrum_io import read_if_spectrum

__all__ = ["plan_additions"]


def plan_additions(
    store: Any, sources: Sequence[str], options: dict[str, Any]
) -> tuple[list[str], dict[str, list[int]]]:
    """The sources to compute, and the stale rows each one replaces.

    Parameters
    ----------
    store : shapedna.store.Store or PostgresStore
    sources : sequence of str
        Paths and shape specs.
    options : dict
        The keyword arguments the batch computes with (:func:`~shapedna.batch.worker.compute_one`):
        ``k``, ``degree``, ``bc``, ``estimate_errors`` and ``read`` (a :class:`ReadOptions`).

    A source is already there when a row of it with these settings was read by the recipe these
    options read it by (:meth:`ReadOptions.recipe`; older recipes in today's form,
    :func:`~shapedna.geometry.read_options.canonical_recipe`), or — for rows read by another
    recipe, or stored before recipes were recorded — when such a row holds the geometry the source
    reads as now (its content hash, from reading it again: no solve).  Rows of an unknown reading
    that hold other geometry (a mesh read before welding, say) are stale: the source is recomputed
    and its spectrum replaces them; rows read with other options (another ``resolution``) stay.
    """
    read = options.get("read") or ReadOptions()
    k, degree, bc = options.get("k", 50), options.get("degree", 1), options.get("bc", "neumann")
    recipe_now = read.recipe()
    todo, stale = [], {}
    for source in sources:
        rows = store.stored_for(source, degree, bc, k, with_errors=bool(options.get("estimate_errors")))
        if any(canonical_recipe(recipe) == recipe_now for _, _, recipe in rows):
            continue
        if rows:
            current = _reading_hash(source, read)
            if current in {h for _, h, _ in rows}:
                continue
            # only rows of an unknown reading can be stale; a row read with other options is another reading
            stale[source] = [i for i, h, recipe in rows if h != current and not canonical_recipe(recipe)]
        todo.append(source)
    return todo, stale


def _reading_hash(source: str, read: ReadOptions) -> str | None:
    """The content hash that computing ``source`` would store (read, not solved); ``None`` if it cannot be read."""
    try:
        spectrum = read_if_spectrum(source)
        if spectrum is not None:
            return spectrum.source_hash or spectrum.source
        return load_shape(source, read).content_hash()
    except (Exception, SystemExit):  # whatever it is, computing it will record it
        return None
