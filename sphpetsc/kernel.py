"""Cubic-spline smoothing kernel W(r, h) and its radial derivative (E7, E9).

Support is 2h. Lengths in metres; W has units of 1/m^dim, dW/dr of 1/m^(dim+1).
"""
from __future__ import annotations

import numpy as np

# E7: normalisation kappa for nu = 1, 2, 3 dimensions.
KAPPA = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * np.pi), 3: 1.0 / np.pi}


def _norm(h: np.ndarray | float, dim: int) -> np.ndarray:
    if dim not in KAPPA:
        raise ValueError(f"kernel dimension must be 1, 2 or 3 (got {dim})")
    return KAPPA[dim] / np.asarray(h, dtype=float) ** dim


def w(r: np.ndarray, h: np.ndarray | float, dim: int = 2) -> np.ndarray:
    """Kernel value W(r, h) (E7) for distances r >= 0 [m], smoothing length h [m]."""
    s = np.asarray(r, dtype=float) / h
    inner = 1.0 - 1.5 * s**2 + 0.75 * s**3
    outer = 0.25 * np.clip(2.0 - s, 0.0, None) ** 3
    return _norm(h, dim) * np.where(s < 1.0, inner, outer)


def grad_scale(h: np.ndarray | float, dim: int = 2) -> np.ndarray:
    """kappa / h^(dim+2) [1/m^(dim+2)]: the factor of :func:`grad_factor` that
    depends on h only (pairs whose h_ab did not change can share it)."""
    return _norm(h, dim) / np.square(h)


def grad_factor(r: np.ndarray, h: np.ndarray | float, dim: int = 2,
                scale: np.ndarray | None = None) -> np.ndarray:
    """(dW/dr) / r [1/m^(dim+2)], so that grad_a W_ab = grad_factor * r_ab (E9);
    finite at r = 0 (where r_ab = 0 makes the gradient zero), zero for r >= 2h.
    ``scale`` = ``grad_scale(h, dim)`` when already at hand."""
    s = np.asarray(r, dtype=float) / h
    inner = -3.0 + 2.25 * s
    outer = -0.75 * np.square(np.maximum(2.0 - s, 0.0)) / np.maximum(s, 1.0)
    # The branch as arithmetic (exact: x 1 + y 0 = x for finite x, y), several
    # times faster than np.where on the pair list's unordered distances.
    near = s < 1.0
    return (grad_scale(h, dim) if scale is None else scale) * (inner * near + outer * ~near)


def dwdr(r: np.ndarray, h: np.ndarray | float, dim: int = 2) -> np.ndarray:
    """Radial derivative dW/dr (E9 uses it as grad_a W_ab = dW/dr * r_ab / |r_ab|).

    Non-positive everywhere; zero at r = 0 and for r >= 2h.
    """
    return np.asarray(r, dtype=float) * grad_factor(r, h, dim)
