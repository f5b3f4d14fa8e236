"""Result records: the eigensolver's (:class:`SolverInfo`, :class:`EigenResult`) and :class:`Spectrum`.

:class:`Spectrum` is the result object of the library, with its plain-data
form (:meth:`Spectrum.to_dict`, :meth:`Spectrum.from_dict`); the solver
records are what :func:`shapedna.solve.smallest_eigenpairs` returns.  This
module imports nothing else from :mod:`shapedna.solve`, so every solver path
can return these records without an import circle.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "BOUNDARY_CONDITIONS",
    "EigenResult",
    "ProblemKind",
    "SolverInfo",
    "Spectrum",
    "not_ascending",
    "problem_kind",
]

BOUNDARY_CONDITIONS = ("neumann", "dirichlet")


@dataclass(frozen=True)
class SolverInfo:
    """How a spectrum was computed.

    Attributes
    ----------
    method : str
        ``"block-lanczos"``, ``"arpack"``, ``"lobpcg-amg"`` or ``"dense"``.
    backend : str
        Factorization backend; ``"pyamg"`` for LOBPCG, ``"lapack"`` for the dense path.
    sigma : float
        The shift; the dense path shift-inverts too (spectra computed before it did say 0).
    n_requested : int
        k.
    n_computed : int
        Eigenpairs computed in the main run (k plus the margin; the block size for LOBPCG).
    check : str
        Completeness check used: ``"deflation"``, ``"inertia"`` or ``"none"``;
        ``"exact"`` for the dense path.
    n_recovered : int
        Eigenvalues the check found missing from the main run (and added).
    inertia_count : int or None
        Eigenvalues below ``inertia_point`` by Sylvester's law, if counted.
    inertia_point : float or None
    n_solves : int
        Applications of the factorization (LOBPCG: iterations).
    max_residual : float
        Largest normwise backward error ``‖Au − λBu‖ / ((‖A‖₁ + |λ| ‖B‖₁) ‖u‖)``.  It is small
        on a mesh with a sliver whatever the eigenpairs, so it is reported, not trusted: dense and
        shift-invert results have passed :func:`shapedna.solve.pairs.verify_pairs` (shift-invert residuals).
    timings : dict
        Seconds per phase: ``factorize`` (LOBPCG: the AMG setup), ``lanczos``
        (the iteration; the whole solve for the dense path), ``check`` (the
        completeness check and the verification of the pairs).
    """

    method: str
    backend: str
    sigma: float
    n_requested: int
    n_computed: int
    check: str
    n_recovered: int = 0
    inertia_count: int | None = None
    inertia_point: float | None = None
    n_solves: int = 0
    max_residual: float = float("nan")
    timings: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class EigenResult:
    """Eigenvalues (ascending), optional B-orthonormal eigenvectors (columns), and solver info."""

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray | None
    info: SolverInfo


def _check_values(eigenvalues: np.ndarray, errors: np.ndarray | None) -> None:
    """ValueError unless the eigenvalues are one row of finite numbers and the error estimates finite and
    not negative: a fingerprint of anything else would be quietly wrong.  (Their order is checked where
    spectra come in from files, :func:`not_ascending`: the tests build per-index perturbations in code.)"""
    ev = eigenvalues
    if ev.ndim != 1:
        raise ValueError(f"the eigenvalues must be one row of numbers, not an array of shape {ev.shape}")
    bad = np.flatnonzero(~np.isfinite(ev))
    if len(bad):
        raise ValueError(f"eigenvalue {bad[0]} is {ev[bad[0]]}: a spectrum holds finite numbers only")
    if errors is not None:
        wrong = np.flatnonzero(~(np.isfinite(errors) & (errors >= 0)))
        if len(wrong):
            raise ValueError(f"error estimate {wrong[0]} is {errors[wrong[0]]}: estimates are finite and not negative")


def not_ascending(eigenvalues: np.ndarray) -> str | None:
    """Why these eigenvalues are not a spectrum's ascending list (to rounding: a drop below 1e-10 of the
    largest is none), or ``None`` if they are."""
    ev = np.asarray(eigenvalues, dtype=float)
    if len(ev) < 2:
        return None
    drops = np.flatnonzero(np.diff(ev) < -1e-10 * float(np.abs(ev).max()))
    if not len(drops):
        return None
    i = int(drops[0])
    return (
        f"the eigenvalues are not ascending (eigenvalue {i} is {ev[i]:.10g}, eigenvalue {i + 1} "
        f"{ev[i + 1]:.10g}): a spectrum lists them from the smallest; sort them, or check where they came from"
    )


def _readonly(a: Any) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.array(a, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


def problem_kind(
    boundary: str | np.ndarray, has_boundary: bool | np.ndarray, n_components: int | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The kind of eigenvalue problem and its zero modes: the one rule, for one spectrum or columns of many.

    Dirichlet conditions on a shape with a boundary make the *Dirichlet kind*:
    no eigenvalue is zero.  Every other spectrum — Neumann conditions, or a
    closed shape, where the two conditions are the same problem — has one zero
    eigenvalue (the constants) per connected component.  Spectra of different
    kinds, or of different dimensions, are not compared (:attr:`Spectrum.problem`).

    Parameters
    ----------
    boundary : str or (m,) array of str
        ``"neumann"`` or ``"dirichlet"``.
    has_boundary : bool or (m,) bool array
    n_components : int or (m,) int array
        Connected components of each shape.

    Returns
    -------
    dirichlet : (m,) bool array
        Whether each spectrum is of the Dirichlet kind (0-d for scalar arguments).
    n_zero_modes : (m,) int array
        Its zero eigenvalues: 0 for the Dirichlet kind, ``n_components`` otherwise.
    """
    dirichlet = np.asarray((np.asarray(boundary) == "dirichlet") & np.asarray(has_boundary, dtype=bool))
    return dirichlet, np.where(dirichlet, 0, np.asarray(n_components))


class ProblemKind(NamedTuple):
    """The kind of eigenvalue problem a spectrum solves; spectra of other kinds are not compared.

    ``dim`` is 2 (surfaces) or 3 (solids); ``dirichlet`` says whether the boundary is held at zero
    (a Dirichlet spectrum of a shape with a boundary).  Neumann spectra and those of closed shapes
    are of one kind: they start with a zero eigenvalue per component.
    """

    dim: int
    dirichlet: bool

    @classmethod
    def of(cls, dim: int, boundary: str, has_boundary: bool = True, n_components: int = 1) -> ProblemKind:
        """The kind of a spectrum with this ``boundary`` condition on a shape (with a boundary by default)."""
        dirichlet, _ = problem_kind(boundary, has_boundary, n_components)
        return cls(int(dim), bool(dirichlet))


@dataclass(frozen=True, eq=False)
class Spectrum:
    """Eigenvalues of the Laplace–Beltrami operator of a shape, with provenance.

    Attributes
    ----------
    eigenvalues : (k,) array
        Ascending; for Neumann and closed surfaces the first one per connected
        component is zero up to round-off (it is not clipped).
    degree : int or None
        Polynomial degree p of the Lagrange elements; ``None`` for exact eigenvalues
        (``exact``) or for values of unknown discretization (a spectrum file that states
        neither a degree nor that it is exact: another tool's FEM values).
    n_dofs : int
        Number of degrees of freedom of the discrete space (before Dirichlet
        DOFs are removed).
    boundary : str
        ``"neumann"`` or ``"dirichlet"`` as requested.  On a closed surface both
        are the same problem (there is no boundary); ``has_boundary`` tells.
    measure : float
        ``1ᵀB1``: the area (surfaces) or volume (solids) of the discrete shape.
    dim : int
        2 for surfaces, 3 for solids.
    has_boundary : bool
        Whether the shape has a boundary.
    n_components : int
        Connected components of the shape.
    eigenvectors : (n_dofs, k) array or None
        Eigenfunctions as DOF coefficient vectors, B-orthonormal
        (``UᵀBU = I``), zero on Dirichlet DOFs, each with its largest entry
        positive.  Vertex values are ``eigenvectors[vertex_dofs]``.
    vertex_dofs : (n_points,) int array or None
        DOF of each mesh vertex (``-1`` if unused); with ``eigenvectors``.
    solver : SolverInfo
    source : str
        Path or shape spec.
    source_hash : str
        SHA-256 of the discrete geometry (points and cells).
    notes : tuple of str
        What happened on the way (triangulation, repairs, boundary remarks).
    timings : dict
        Seconds per phase (``load``, ``assemble``, ``factorize``, ``lanczos``, ``check``).
    version : str
        shapedna version that computed it.
    errors : (k,) array or None
        Estimated discretization error of each eigenvalue (≥ 0), when asked
        for: ``λ(P_p) − λ(P_{p+1})`` on the same cells.  The spaces are nested,
        so by the min–max principle both are upper bounds of the exact
        eigenvalue of the discretized geometry and the degree-(p+1) one is
        much closer; the difference is the error of ``λ(P_p)`` up to a factor
        ``1 + O(h²)``.
    recipe : str
        How the input was read into the shape (e.g. ``"read-v2;weld"``): spectra of the
        same source read by another recipe are not the same computation.  Empty for spectra
        computed before recipes were recorded.
    polyhedral : bool or None
        Whether the shape was a polyhedral stand-in for a curved geometry (mesh data; see
        ``Shape.polyhedral``); ``None`` when not recorded (older files and stores: told from the source).
    corner_term : bool or None
        Whether the heat trace's constant term is a polygon's corner term (``Shape.corner_term``).
    exact : bool
        The eigenvalues are the exact spectrum (closed forms; ``degree`` is then None): the
        same-shape rule takes them as their own bounds.  False for every computed spectrum and
        for values of unknown discretization, which carry no bounds (never a verdict).
    """

    eigenvalues: np.ndarray
    degree: int | None
    n_dofs: int
    boundary: str
    measure: float
    dim: int = 2
    has_boundary: bool = False
    n_components: int = 1
    eigenvectors: np.ndarray | None = None
    vertex_dofs: np.ndarray | None = None
    solver: SolverInfo | None = None
    source: str = ""
    source_hash: str = ""
    notes: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
    version: str = ""
    errors: np.ndarray | None = None
    recipe: str = ""
    polyhedral: bool | None = None
    corner_term: bool | None = None
    exact: bool = False

    def __post_init__(self) -> None:
        if self.exact and self.degree is not None:
            raise ValueError(f"a spectrum computed with degree {self.degree} elements cannot be exact")
        object.__setattr__(self, "eigenvalues", _readonly(self.eigenvalues))
        object.__setattr__(self, "errors", _readonly(self.errors))
        if self.errors is not None and self.errors.shape != self.eigenvalues.shape:
            raise ValueError(f"{len(self.errors)} error estimates for {len(self.eigenvalues)} eigenvalues")
        _check_values(self.eigenvalues, self.errors)
        object.__setattr__(self, "eigenvectors", _readonly(self.eigenvectors))
        if self.vertex_dofs is not None:
            vd = np.array(self.vertex_dofs, dtype=np.intp, copy=True)
            vd.setflags(write=False)
            object.__setattr__(self, "vertex_dofs", vd)
        if self.boundary not in BOUNDARY_CONDITIONS:
            raise ValueError(f"boundary must be one of {BOUNDARY_CONDITIONS}, got {self.boundary!r}")

    def __len__(self) -> int:
        return len(self.eigenvalues)

    @property
    def element(self) -> str:
        """``"P2"``: the Lagrange degree as written; ``"exact"`` for exact eigenvalues, else ``"unknown degree"``."""
        if self.degree is not None:
            return f"P{self.degree}"
        return "exact" if self.exact else "unknown degree"

    @property
    def problem(self) -> ProblemKind:
        """The kind of eigenvalue problem (:class:`ProblemKind`); spectra of other kinds are not compared."""
        return ProblemKind.of(self.dim, self.boundary, self.has_boundary, self.n_components)

    @property
    def n_zero_modes(self) -> int:
        """Number of zero eigenvalues of the problem: one per component, none for the Dirichlet kind."""
        _, n_zero = problem_kind(self.boundary, self.has_boundary, self.n_components)
        return int(n_zero)

    @property
    def n_nonzero(self) -> int:
        """Number of eigenvalues after the zero modes."""
        return len(self) - self.n_zero_modes

    def vertex_values(self, n_vertices: int | None = None) -> np.ndarray:
        """The eigenfunctions at the shape's vertices (those of ``stacked_mesh()``), ``(n_vertices, k)``.

        For every degree: ``eigenvectors[vertex_dofs]``, NaN at vertices that no cell uses (and, up to
        ``n_vertices`` if given, at the unused vertices after the last one ``vertex_dofs`` numbers).

        Raises
        ------
        ValueError
            If the spectrum was computed without eigenvectors (or read from a file without them).
        """
        if self.eigenvectors is None or self.vertex_dofs is None:
            raise ValueError(
                f"the spectrum of {self.source or 'this shape'} has no eigenvectors and vertex map: "
                "compute it with vectors=True (CLI: --vectors)"
            )
        n = len(self.vertex_dofs) if n_vertices is None else int(n_vertices)
        if n < len(self.vertex_dofs):
            raise ValueError(
                f"{n} vertices, but the vertex map of {self.source or 'the spectrum'} numbers {len(self.vertex_dofs)}"
            )
        used = np.flatnonzero(self.vertex_dofs >= 0)
        out = np.full((n, self.eigenvectors.shape[1]), np.nan)
        out[used] = self.eigenvectors[self.vertex_dofs[used]]
        return out

    def __repr__(self) -> str:
        head = np.array2string(self.eigenvalues[:5], precision=6, separator=", ")
        return (
            f"Spectrum(k={len(self)}, degree={self.degree}, n_dofs={self.n_dofs}, "
            f"boundary={self.boundary!r}, measure={self.measure:.6g}, eigenvalues={head[:-1]}, ...])"
        )

    def to_dict(self, *, eigenvectors: bool = False) -> dict[str, Any]:
        """Plain JSON-ready data (eigenvectors, with the vertex map ``vertex_dofs``, only if asked)."""
        out: dict[str, Any] = {
            "eigenvalues": self.eigenvalues.tolist(),
            "degree": self.degree,
            "n_dofs": self.n_dofs,
            "boundary": self.boundary,
            "dim": self.dim,
            "measure": self.measure,
            "has_boundary": self.has_boundary,
            "n_components": self.n_components,
            "source": self.source,
            "source_hash": self.source_hash,
            "notes": list(self.notes),
            "timings": dict(self.timings),
            "version": self.version,
            "solver": dataclasses.asdict(self.solver) if self.solver else None,
            "recipe": self.recipe,
        }
        for fact in ("polyhedral", "corner_term"):
            if getattr(self, fact) is not None:
                out[fact] = getattr(self, fact)
        if self.exact:
            out["exact"] = True
        if self.errors is not None:
            out["errors"] = self.errors.tolist()
        if eigenvectors and self.eigenvectors is not None:
            out["eigenvectors"] = self.eigenvectors.tolist()
            if self.vertex_dofs is not None:
                out["vertex_dofs"] = self.vertex_dofs.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Spectrum:
        """Inverse of :meth:`to_dict`; only ``eigenvalues`` and ``boundary`` are required."""
        missing = [key for key in ("eigenvalues", "boundary") if key not in data]
        if missing:
            raise ValueError(f"spectrum data lacks the field(s) {', '.join(missing)}")
        solver = data.get("solver")
        return cls(
            eigenvalues=np.asarray(data["eigenvalues"], dtype=np.float64),
            degree=None if data.get("degree") is None else int(data["degree"]),
            n_dofs=int(data.get("n_dofs", 0)),
            boundary=str(data["boundary"]),
            measure=float(data.get("measure", float("nan"))),
            dim=int(data.get("dim", 2)),
            has_boundary=bool(data.get("has_boundary", False)),
            n_components=int(data.get("n_components", 1)),
            eigenvectors=data.get("eigenvectors"),
            vertex_dofs=data.get("vertex_dofs"),
            solver=SolverInfo(**solver) if solver else None,
            source=str(data.get("source", "")),
            source_hash=str(data.get("source_hash", "")),
            notes=tuple(data.get("notes", ())),
            timings=dict(data.get("timings", {})),
            version=str(data.get("version", "")),
            errors=data.get("errors"),
            recipe=str(data.get("recipe", "")),
            polyhedral=None if data.get("polyhedral") is None else bool(data["polyhedral"]),
            corner_term=None if data.get("corner_term") is None else bool(data["corner_term"]),
            exact=data.get("exact") is True,  # only a stated ``true``: values of unknown origin have no bounds
        )
