"""Memory before work: what a spectrum computation will need, against what the process may use.

:func:`estimate_memory` predicts the peak of the two phases from the cells
alone, before anything is assembled:

* *assembly* — the local matrices (``cells × n_basis²`` entries, twice), the
  COO triplets (two int64 index arrays, their int32 copies) and the CSR
  arrays being built, beside the stiffness matrix already assembled; curved
  cells also hold the Jacobians and gradients at every quadrature point;
* *solve* — A and B, then either the dense arrays of the small path, or the
  Cholesky factor of ``A − σB`` with its transient copies and the Lanczos
  basis (``V`` and ``BV``, ``n × basis``).

:func:`memory_available` reads what the process may use: the cgroup limit
less the group's usage where there is a limit, else ``MemAvailable``.
:func:`check_memory` refuses with :class:`~shapedna.errors.InsufficientMemoryError`
when the estimate exceeds it.  The factorization's constants were fitted to the peak RSS of
P1–P8 surfaces (10k–41k vertices) and P1–P4 cube tetrahedra with CHOLMOD through
cholespy; with the supernodal CHOLMOD that ``auto`` now takes, the whole estimate was refitted
(``benchmarks/memory_model.py``, k = 50): on 14 surfaces and solids of 30k–1M DOFs (P1–P4) it is
0.92–1.08 of the measured peak of ``compute_spectrum`` (it was 0.70–0.98 before the refit, too low
on every case).  Below ~10k DOFs it overestimates by the fixed allowance for the process itself.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InsufficientMemoryError
from ..fem.quadrature import default_quadrature_degree, simplex_quadrature
from ..geometry import CellGeometry
from .backends import available_backends, estimate_factor_bytes
from .eigen import DENSE_FALLBACK_LIMIT, DENSE_LIMIT, FACTOR_MEMORY_LIMIT, block_params

__all__ = [
    "MemoryEstimate",
    "check_memory",
    "dof_counts",
    "estimate_memory",
    "format_bytes",
    "memory_available",
    "parse_memory_limit",
]

logger = logging.getLogger(__name__)

#: Bytes per local-matrix entry at the peak of assembly: a_loc and b_loc (8 + 8), row and column
#: indices (8 + 8), their int32 copies in the COO array (8), the CSR being built (12) and the
#: stiffness matrix already assembled (~12, it keeps the unpruned capacity).
_ASSEMBLY_BYTES_PER_ENTRY = 64.0
#: Process memory not counted by the model: Python with numpy, SciPy and a backend imported (59 MB
#: measured), allocator slack, small arrays.
_OVERHEAD = 90e6
#: Bytes per DOF of a surface's solve beside its factor and basis, fitted to the peak RSS with CHOLMOD
#: (``benchmarks/memory_model.py``): what the loaded mesh and the allocator's retained pages of its
#: reading and assembly keep resident (0.2–1 GB measured at 164k–1M vertices, beyond the model's terms).
_SURFACE_RESIDENT_PER_DOF = 700.0
#: SuperLU's (MMD ordering) peak while factorizing, relative to CHOLMOD's: surfaces, solids.
_SUPERLU_FILL = {2: 1.25, 3: 2.7}
#: The wheel's supernodal CHOLMOD (backend cholmod-wheel, AMD ordering, dense supernodes) on solids, relative to
#: the model: peak RSS of P1 cubes of 36k and 104k vertices and a P2 cube of 36k DOFs (k = 50) 0.513, 1.564 and
#: 0.531 GB, estimated at 1.00, 1.01 and 1.08 of them with this factor (0.85, 0.80, 0.90 without).  Surfaces
#: need none: 0.91 of the peak at 164k vertices, 1.07 at 1M.
_WHEEL_FILL = {2: 1.0, 3: 1.5}
_UNITS = {"": 1, "k": 1024, "m": 1024**2, "g": 1024**3, "t": 1024**4}


@dataclass(frozen=True)
class MemoryEstimate:
    """Predicted peak memory of a computation, in bytes.

    Attributes
    ----------
    n_dofs : int
        Estimated degrees of freedom.
    assembly, solve : float
        Peak of each phase (they do not overlap: the assembly's temporaries are gone before the solve).
    parts : dict
        The largest items of each phase, for the message.
    """

    n_dofs: int
    assembly: float
    solve: float
    parts: dict[str, float] = field(default_factory=dict)

    @property
    def peak(self) -> float:
        """The larger of the two phases."""
        return max(self.assembly, self.solve)


def format_bytes(n: float) -> str:
    """``1.5 GB``-style text (powers of 1024, as ``--memory-limit`` reads them)."""
    for unit in ("B", "KB", "MB", "GB"):
        if abs(n) < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GB"  # pragma: no cover - the loop always returns


def parse_memory_limit(value: float | str | None) -> float | None:
    """Bytes from ``8G``, ``512M``, ``1.5T``, ``2e9`` or a number (``None``: detect; ``inf``: no limit).

    Suffixes K, M, G, T are powers of 1024 (as ``docker --memory`` reads them); a
    trailing ``B`` or ``iB`` is allowed.

    Raises
    ------
    TypeError
        Neither a number, a string nor None.
    ValueError
        A string that is not a size, or a size that is not positive.
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise TypeError(f"memory limit must be a number of bytes or a size such as '8G', got {value!r}")
    if isinstance(value, str):
        text = value.strip().lower()
        match = re.fullmatch(r"([0-9]*\.?[0-9]+(?:e[+-]?[0-9]+)?)\s*([kmgt]?)(?:i?b)?", text)
        if text in ("inf", "unlimited", "none"):
            return math.inf
        if match is None:
            raise ValueError(f"memory limit must be a size such as 8G, 512M or 2e9 (bytes), got {value!r}")
        value = float(match.group(1)) * _UNITS[match.group(2)]
    if not value > 0:
        raise ValueError(f"memory limit must be positive, got {value!r}")
    return float(value)


def memory_available() -> tuple[float, str] | None:
    """Bytes this process may still allocate, and where that figure comes from; None if unknown.

    The cgroup's limit less its usage (without reclaimable page cache) where a
    limit is set (v2 ``memory.max``, v1 ``memory.limit_in_bytes``), and
    ``MemAvailable`` from ``/proc/meminfo``; the smaller of the two.
    """
    candidates = []
    group = _cgroup_room()
    if group is not None:
        candidates.append(group)
    meminfo = _read_meminfo_available()
    if meminfo is not None:
        candidates.append((meminfo, "available memory (MemAvailable)"))
    return min(candidates) if candidates else None


def _cgroup_room() -> tuple[float, str] | None:
    """``limit − usage + inactive file cache`` of this process's memory cgroup (v2, then v1), if it has a limit."""
    paths = _cgroup_dirs()
    layouts = (
        ("memory.max", "memory.current", "inactive_file"),
        ("memory.limit_in_bytes", "memory.usage_in_bytes", "total_inactive_file"),
    )
    for folder in paths:
        for limit_file, usage_file, cache_key in layouts:
            limit = _read_number(folder / limit_file)
            if limit is None or limit >= 2**60:  # "max", or v1's "no limit" (about 2^63)
                continue
            usage = _read_number(folder / usage_file) or 0.0
            cache = _read_stat(folder / "memory.stat", cache_key)
            room = max(limit - usage + cache, 0.0)
            return room, f"the cgroup memory limit ({format_bytes(limit)}, {folder / limit_file})"
    return None


def _cgroup_dirs() -> list[Path]:
    """This process's memory cgroup folders (v2 unified, v1 memory controller), then the mount roots."""
    root = Path("/sys/fs/cgroup")
    dirs = []
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:
        _, controllers, path = [*line.split(":", 2), "", ""][:3]
        rel = path.lstrip("/")
        if controllers == "":
            dirs.append(root / rel)
        elif "memory" in controllers.split(","):
            dirs.append(root / "memory" / rel)
    dirs += [root, root / "memory"]
    return [d for i, d in enumerate(dirs) if d not in dirs[:i]]


def _read_number(path: Path) -> float | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return float(text) if text.isdigit() else None


def _read_stat(path: Path, key: str) -> float:
    try:
        for line in path.read_text().splitlines():
            name, _, value = line.partition(" ")
            if name == key and value.strip().isdigit():
                return float(value)
    except OSError:
        pass
    return 0.0


def _read_meminfo_available() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except (OSError, IndexError, ValueError):
        pass
    return None


def estimate_memory(
    geometry: CellGeometry,
    degree: int,
    k: int,
    *,
    quadrature_degree: int | None = None,
    method: str = "auto",
    backend: str = "auto",
) -> MemoryEstimate:
    """Predicted peak memory of discretizing ``geometry`` at ``degree`` and solving for ``k`` eigenvalues.

    Parameters
    ----------
    geometry : CellGeometry
        The shape's cells (:meth:`shapedna.geometry.Shape.cell_geometry`); nothing is evaluated.
    degree : int
        Lagrange degree.
    k : int
        Eigenvalues requested.
    quadrature_degree : int, optional
        As for :func:`shapedna.compute_spectrum` (curved cells only).
    method : str
        The solver method (``"lobpcg"`` needs no factor).
    backend : str
        The factorization backend (SuperLU fills more than CHOLMOD).
    """
    d, m = geometry.ref_dim, len(geometry.cells)
    n_basis = math.comb(degree + d, d)
    entries = float(m) * n_basis**2
    n, nnz = dof_counts(geometry.n_vertices, m, d, degree)
    assembly = _ASSEMBLY_BYTES_PER_ENTRY * entries
    if geometry.cell_map is not None or geometry.boundary_projection is not None:
        # curved cells: Jacobians, metric and mapped gradients at every quadrature point of every cell
        q = quadrature_degree or default_quadrature_degree(degree, d)
        n_points = len(simplex_quadrature(d, q).weights)
        assembly = max(assembly, 16.0 * entries + 8.0 * m * n_points * (3.5 * d * n_basis + 24))
    matrices = 24.0 * (entries if nnz >= entries / 2 else nnz)  # CSR keeps its unpruned arrays
    solve, parts = _solve_bytes(n, nnz, d, k, method, backend)
    parts = {"local matrices": 16.0 * entries, "assembled A and B": matrices, **parts}
    return MemoryEstimate(round(n), assembly + _OVERHEAD, matrices + solve + _OVERHEAD, parts)


def _solve_bytes(n: float, nnz: float, d: int, k: int, method: str, backend: str) -> tuple[float, dict[str, float]]:
    """Peak of the eigensolve beside A and B, and its largest items (bytes).

    Dense path: B and ``A − σB`` in Fortran order, LAPACK's workspace (36 n²).
    Factorization: CHOLMOD's peak while factorizing beside the Lanczos basis ``V, BV``
    (``2 · 8 n · basis``, whose pages are touched meanwhile), or the factor it keeps beside
    that basis, the Ritz vectors and a few blocks, whichever is larger.  LOBPCG (no factor): the AMG
    hierarchy and its ``k + max(8, k/2)``-column blocks (SciPy keeps ~22 of them).
    """
    if n <= DENSE_LIMIT or (k >= n // 4 and n <= DENSE_FALLBACK_LIMIT):
        return 36.0 * n * n, {"dense matrices": 36.0 * n * n}
    nev = min(k, int(n) // 3)
    bs, basis = block_params(nev, int(n), None)
    basis_bytes = 16.0 * n * max(basis, nev + 3 * bs)  # V and BV
    # beside the basis at the end of the iteration: the Ritz vectors and their sorted copy, five blocks
    lanczos = basis_bytes + 8.0 * n * (2 * nev + 5 * bs)
    if method == "lobpcg" or (method == "auto" and (estimate_factor_bytes(round(n), d) or 0.0) > FACTOR_MEMORY_LIMIT):
        block = min(k + max(8, k // 2), int(n) // 3)
        lobpcg = 48.0 * nnz + 8.0 * n * block * 22  # 1.0–1.04 of the peak on a P2 sphere and cube (36k–41k DOFs)
        return lobpcg, {"AMG hierarchy and LOBPCG blocks": lobpcg}
    # CHOLMOD's peak while factorizing (copies of A − σB, the factor, its workspace), least squares on
    # the peak RSS of cholespy: surfaces P1–P8 with 26k–655k DOFs within 0.81–1.12 of 62 nnz + 42 n log₂n,
    # cube tetrahedra P1–P4 with 30k–118k DOFs within 0.94–1.07 of 67 nnz + 118 n^(4/3); rounded up
    if d == 2:
        peak = 65.0 * nnz + 45.0 * n * math.log2(n)
        kept = 0.5 * peak  # what stays during the iteration: 0.4–0.9 of the peak
    else:
        peak = 70.0 * nnz + 120.0 * n ** (4 / 3)
        kept = 0.85 * peak  # 0.6–0.95
    resolved = available_backends()[0] if backend == "auto" else backend
    if resolved == "superlu":  # measured on P2, 36k–41k DOFs
        peak, kept = peak * _SUPERLU_FILL[d], kept * _SUPERLU_FILL[d]
    elif resolved == "cholmod-wheel":
        peak, kept = peak * _WHEEL_FILL[d], kept * _WHEEL_FILL[d]
    # the basis's pages go in while the factorization runs (lanczos.BasisMemory): both are resident at its peak;
    # a surface's loaded mesh and the allocator's retained pages stay beside either
    resident = _SURFACE_RESIDENT_PER_DOF * n if d == 2 else 0.0
    parts = {"Cholesky factorization": peak, "Lanczos basis": lanczos}
    if resident:
        parts["loaded mesh and allocator"] = resident
    return max(peak + basis_bytes, kept + lanczos) + resident, parts


def dof_counts(n_vertices: int, m: int, d: int, p: int) -> tuple[float, float]:
    """Degrees of freedom and non-zeros of A of degree-p elements on m cells, from counts alone.

    Surfaces: ``E = V + m`` edges (Euler, up to χ).  Solids: ``F = 2m + F_b/2``
    faces and ``E = V + F − m`` edges, with a boundary of ``F_b ≈ 3.6 m^(2/3)``
    faces (a cube's).  The non-zeros are the cells' ``n_basis²`` pairs less
    those counted twice, by inclusion–exclusion over the shared (interior) faces,
    edges and vertices; they match the assembled matrices to ~0.2 % on surfaces, ~2 % on solids.
    """
    v = float(n_vertices)
    n_basis = math.comb(p + d, d)
    if d == 2:
        e = v + m
        n = v + (p - 1) * e + math.comb(p - 1, 2) * m
        nnz = m * n_basis**2 - e * (p + 1) ** 2 + v
    else:
        fb = 3.6 * m ** (2 / 3)
        f = 2.0 * m + fb / 2
        e = v + f - m
        n = v + (p - 1) * e + math.comb(p - 1, 2) * f + math.comb(p - 1, 3) * m
        nnz = m * n_basis**2 - (f - fb) * math.comb(p + 2, 2) ** 2 + (e - 1.5 * fb) * (p + 1) ** 2 - (v - fb / 2)
    return n, max(nnz, n)


def check_memory(
    geometry: CellGeometry,
    degree: int,
    k: int,
    *,
    quadrature_degree: int | None = None,
    method: str = "auto",
    backend: str = "auto",
    limit: float | str | None = None,
) -> MemoryEstimate:
    """Estimate the memory of a computation and refuse it if it cannot fit.

    Parameters
    ----------
    geometry, degree, k, quadrature_degree, method, backend
        See :func:`estimate_memory`.
    limit : float, str or None
        Bytes the computation may use (see :func:`parse_memory_limit`);
        ``None``: :func:`memory_available`; ``inf``: no check.

    Raises
    ------
    InsufficientMemoryError
        The estimate exceeds the limit; the message names both and what to do.
    """
    estimate = estimate_memory(geometry, degree, k, quadrature_degree=quadrature_degree, method=method, backend=backend)
    bound = parse_memory_limit(limit)
    source = "--memory-limit / memory_limit"
    if bound is None:
        found = memory_available()
        if found is None:
            logger.debug("memory: no limit known on this system; estimate %s", format_bytes(estimate.peak))
            return estimate
        bound, source = found
    logger.debug("memory: estimate %s, may use %s (%s)", format_bytes(estimate.peak), format_bytes(bound), source)
    if estimate.peak > bound:
        raise InsufficientMemoryError(_refusal(estimate, bound, source, degree, k), estimate=estimate.peak, limit=bound)
    return estimate


def _refusal(estimate: MemoryEstimate, bound: float, source: str, degree: int, k: int) -> str:
    """The one-line refusal: estimate, limit, where it comes from, the largest items, what to do."""
    phase = "assembly" if estimate.assembly >= estimate.solve else "eigensolve"
    biggest = sorted(estimate.parts.items(), key=lambda kv: -kv[1])[:2]
    items = ", ".join(f"{name} {format_bytes(size)}" for name, size in biggest)
    lower = f"a lower degree than {degree}" if degree > 1 else "a coarser mesh"
    return (
        f"this computation would need about {format_bytes(estimate.peak)} of memory ({phase} peak; "
        f"~{estimate.n_dofs:,} degrees of freedom; {items}), more than the {format_bytes(bound)} it may use "
        f"({source}); use {lower}, a coarser mesh or fewer eigenvalues than {k}, "
        "or raise the limit (--memory-limit / memory_limit=) if more memory is really available"
    )
