"""Implicit functions ``F: R³ → R`` whose zero sets are smooth closed surfaces, with exact derivatives.

A surface ``{F = 0}`` is meshed by :mod:`.marching` and :mod:`.relax` and its
curved cells are evaluated through :func:`.surface.projection` — which needs
``F``, its gradient and its Hessian.  Everything is vectorized over points
``(N, 3)``; ``F < 0`` is inside.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["ImplicitFunction", "SmoothMin", "TorusDistance"]


class ImplicitFunction(ABC):
    """``F`` with its first and second derivatives; ``name`` identifies it (provenance and content hash)."""

    name: str

    @abstractmethod
    def derivatives(self, x: np.ndarray, *, hessian: bool = False) -> tuple[np.ndarray, ...]:
        """``(F, ∇F)`` at ``x`` ``(N, 3)`` — shapes ``(N,)``, ``(N, 3)`` — and ``∇²F`` ``(N, 3, 3)`` if asked."""

    def value(self, x: np.ndarray) -> np.ndarray:
        """``F(x)`` ``(N,)``."""
        return self.derivatives(x)[0]


class TorusDistance(ImplicitFunction):
    """The signed distance to the torus of revolution (R, r) about the vertical axis through ``center``.

    ``D = √((ρ − R)² + z²) − r`` with ``ρ`` the distance from the axis; smooth
    off the axis (in the hole, R − r from the surface) and off the tube's centre
    circle (inside, r from the surface).
    Through ``T = (ρ − R)² + z² − r²`` (a polynomial in ``ρ``): ``D = √(T + r²) − r``.
    """

    def __init__(self, R: float, r: float, center: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.R, self.r = float(R), float(r)
        self.center = np.asarray(center, dtype=np.float64)
        self.name = f"torus(R={self.R:g},r={self.r:g},center={tuple(float(c) for c in self.center)})"

    def derivatives(self, x: np.ndarray, *, hessian: bool = False) -> tuple[np.ndarray, ...]:
        """See :meth:`ImplicitFunction.derivatives`."""
        p = np.asarray(x, dtype=np.float64) - self.center
        px, py, pz = p[:, 0], p[:, 1], p[:, 2]
        rho = np.hypot(px, py)
        d = rho - self.R
        w = np.sqrt(d * d + pz * pz)  # distance to the centre circle
        s = 2 * d / rho
        grad_t = np.column_stack([s * px, s * py, 2 * pz])  # ∇T
        grad = grad_t / (2 * w)[:, None]
        if not hessian:
            return w - self.r, grad
        hess_t = np.zeros((len(p), 3, 3))
        r2, r3 = rho * rho, rho**3
        hess_t[:, 0, 0] = 2 * px * px / r2 + 2 * d * py * py / r3
        hess_t[:, 1, 1] = 2 * py * py / r2 + 2 * d * px * px / r3
        hess_t[:, 0, 1] = hess_t[:, 1, 0] = 2 * self.R * px * py / r3
        hess_t[:, 2, 2] = 2.0
        hess = hess_t / (2 * w)[:, None, None] - grad[:, :, None] * grad[:, None, :] / w[:, None, None]
        return w - self.r, grad, hess


class SmoothMin(ImplicitFunction):
    """The union of two solids with its crease rounded: ``F = −k log(e^(−f/k) + e^(−g/k))``.

    For signed distances ``f``, ``g`` this is within ``k log 2`` of ``min(f, g)``
    and exponentially close to it a few ``k`` away from the crease, so the
    surface follows each solid there and is rounded with a radius of about
    ``k`` where they meet; it is smooth (C^∞) wherever ``f`` and ``g`` are.
    With ``s = softmax(−f/k, −g/k)``: ``∇F = s_f ∇f + s_g ∇g`` and
    ``∇²F = s_f ∇²f + s_g ∇²g − (s_f s_g / k)(∇f − ∇g)(∇f − ∇g)ᵀ``.
    """

    def __init__(self, f: ImplicitFunction, g: ImplicitFunction, radius: float) -> None:
        if not radius > 0:
            raise ValueError(f"the blend radius of a smooth union must be positive, got {radius}")
        self.f, self.g, self.k = f, g, float(radius)
        self.name = f"smooth-min({f.name},{g.name},k={self.k:g})"

    def derivatives(self, x: np.ndarray, *, hessian: bool = False) -> tuple[np.ndarray, ...]:
        """See :meth:`ImplicitFunction.derivatives`."""
        fa = self.f.derivatives(x, hessian=hessian)
        ga = self.g.derivatives(x, hessian=hessian)
        (f, df), (g, dg) = fa[:2], ga[:2]
        k = self.k
        value = -k * np.logaddexp(-f / k, -g / k)
        sf = np.exp((value - f) / k)  # e^(−f/k) / (e^(−f/k) + e^(−g/k))
        sg = 1.0 - sf
        grad = sf[:, None] * df + sg[:, None] * dg
        if not hessian:
            return value, grad
        diff = df - dg
        hess = sf[:, None, None] * fa[2] + sg[:, None, None] * ga[2]
        hess -= (sf * sg / k)[:, None, None] * diff[:, :, None] * diff[:, None, :]
        return value, grad, hess
