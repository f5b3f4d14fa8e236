"""Mesh maps for identification: the suspect's mesh against the undecided stored shapes' meshes.

When the spectra leave a stored shape undecided and both it and the suspect are
triangle (or tetrahedral) meshes, a verified cell-for-cell map between them
(:func:`shapedna.geometry.mesh.correspondence.find_map`) proves the ratio of their
exact eigenvalues (:class:`~shapedna.fingerprint.RatioBound`).  The stored mesh is
read again from the row's source, as it was stored (the options its recipe records);
a source that is gone, is not a mesh file, or no longer holds the stored mesh (its content
hash differs from the row's) is passed over with a note.
"""

from __future__ import annotations

import logging
from typing import Any

from ..errors import StoredSourceChangedError
from ..fingerprint.budget import is_polyhedral_source
from ..fingerprint.decision import RatioBound
from ..geometry import load_shape
from ..geometry.read_options import ReadOptions
from .rows import StoredShape

__all__ = ["MAP_CANDIDATES", "load_stored", "mesh_ratios"]

logger = logging.getLogger(__name__)

#: Undecided stored shapes whose meshes :func:`mesh_ratios` reads and matches at most.
MAP_CANDIDATES = 10


def load_stored(row: StoredShape) -> Any:
    """A stored shape loaded again from its source, read as it was stored (every option its recipe records).

    Raises
    ------
    StoredSourceChangedError
        The source now holds another shape (edited, replaced, or another file of that name):
        its content hash is not the row's, so nothing computed from it speaks for the stored spectrum.
    ValueError, OSError
        The source cannot be read.
    """
    shape = load_shape(row.spectrum.source, ReadOptions.from_recipe(row.spectrum.recipe))
    if row.spectrum.source_hash and shape.content_hash() != row.spectrum.source_hash:
        raise StoredSourceChangedError(
            f"{row.spectrum.source!r} no longer holds the shape that was stored (its content hash differs)"
        )
    return shape


def mesh_ratios(suspect: Any, store: Any, undecided: list, *, limit: int = MAP_CANDIDATES) -> tuple[dict, list[str]]:
    """The proven eigenvalue ratios of ``suspect`` over each undecided stored shape with a mesh map.

    A map proves something about the stored *spectrum* only if the mesh read again is the one it
    was computed from: a source whose content hash is not the row's gives no map.

    Parameters
    ----------
    suspect : Shape
        The suspect as read (a :class:`~shapedna.geometry.TriangleMesh` or ``TetMesh`` to have maps).
    store : BaseStore
    undecided : list of Candidate
        :attr:`Identification.undecided`, nearest first; the first ``limit`` are tried.

    Returns
    -------
    ratios : dict of int to RatioBound
        For :func:`shapedna.store.identify`'s ``ratios``.
    notes : list of str
        One per map found, and one per stored source that could not be read.
    """
    ratios: dict[int, RatioBound] = {}
    notes: list[str] = []
    for c in undecided[:limit]:
        if not is_polyhedral_source(c.source):
            continue
        row = store.get(c.id)
        try:
            stored = load_stored(row)  # edited, moved, or another file of that name: refused
        except StoredSourceChangedError as err:
            notes.append(f"mesh map: #{c.id} {c.name}: {err}: no map")
            continue
        except (ValueError, OSError) as err:
            notes.append(f"mesh map: #{c.id} {c.name} could not be read from {c.source!r}: {err}")
            continue
        ratio = RatioBound.between(suspect, stored)
        if ratio is not None:
            ratios[c.id] = ratio
            notes.append(f"mesh map: #{c.id} {c.name}: {ratio.evidence}")
    logger.info("mesh maps: %d of %d undecided stored shapes", len(ratios), min(len(undecided), limit))
    return ratios, notes
