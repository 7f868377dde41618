"""Deviatoric stress kinematics: Hooke + Jaumann rate (E4), its invariants
(the von Mises stress), the surface's normal stress and Monaghan's
artificial stress. The yield test and return (E5-E6) are the materials'
strength models (sphpetsc.materials.strength).

Plane strain; S is stored in Voigt form (xx, yy, xy) [Pa]. Because
eps_dot_zz = 0 and the rotation terms cancel in the trace, E4 keeps S
trace-free with S_zz = -(S_xx + S_yy), so S_zz is derived, not stored.
"""
from __future__ import annotations

import numpy as np

from sphpetsc.settings import Setting, declare

declare("numerics", Setting("szz_in_yield", "bool", "whether the out-of-plane stress S_zz enters the yield test (E5)", default=False))


def jaumann_rate(s: np.ndarray, grad_u: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """E4: dS/dt = 2 mu (eps_dot - tr(eps_dot)/3 I) + S w^T + w S  [Pa/s].

    ``grad_u[:, i, j]`` = du^i/dx^j [1/s], ``mu`` the shear modulus [Pa] (n,).
    """
    exx, eyy = grad_u[:, 0, 0], grad_u[:, 1, 1]
    exy = 0.5 * (grad_u[:, 0, 1] + grad_u[:, 1, 0])
    wxy = 0.5 * (grad_u[:, 0, 1] - grad_u[:, 1, 0])
    third = (exx + eyy) / 3.0
    sxx, syy, sxy = s[:, 0], s[:, 1], s[:, 2]
    rate = np.empty_like(s)
    rate[:, 0] = 2.0 * mu * (exx - third) + 2.0 * sxy * wxy
    rate[:, 1] = 2.0 * mu * (eyy - third) - 2.0 * sxy * wxy
    rate[:, 2] = 2.0 * mu * exy + wxy * (syy - sxx)
    return rate


def j2_norm2(s: np.ndarray, include_szz: bool = False) -> np.ndarray:
    """S:S as used by the yield function: Sxx^2 + Syy^2 + 2 Sxy^2 (E5), plus
    Szz^2 = (Sxx + Syy)^2 when ``include_szz``. [Pa^2]"""
    q = s[:, 0] ** 2 + s[:, 1] ** 2 + 2.0 * s[:, 2] ** 2
    if include_szz:
        q = q + (s[:, 0] + s[:, 1]) ** 2
    return q


def von_mises(s: np.ndarray, include_szz: bool = False) -> np.ndarray:
    """Equivalent (von Mises) stress sqrt(3/2 S:S) [Pa]."""
    return np.sqrt(1.5 * j2_norm2(s, include_szz))


def normal_stress(s: np.ndarray, n: np.ndarray) -> np.ndarray:
    """n . S . n [Pa] of the deviatoric stress S (Voigt, (k, 3)) on planes of
    unit normal n (k, 2): the pressure that makes the traction-free surface's
    normal stress -P + S_nn zero."""
    nx, ny = n[:, 0], n[:, 1]
    return s[:, 0] * nx * nx + s[:, 1] * ny * ny + 2.0 * s[:, 2] * nx * ny


def artificial_stress(s: np.ndarray, p: np.ndarray, epsilon: float) -> np.ndarray:
    """Monaghan's artificial stress (Gray, Monaghan & Swift 2001), times rho^2:
    A = -epsilon sum_k max(sigma_k, 0) e_k e_k^T [Pa] (Voigt, (n, 3)), the
    tensile principal stresses sigma_k (directions e_k) of the in-plane total
    stress sigma = -P I + S (S (n, 3), P (n,) [Pa]); zero under compression.
    E31 puts A_a / rho_a^2 + A_b / rho_b^2 beside E17's stresses."""
    sxx, syy, sxy = s[:, 0] - p, s[:, 1] - p, s[:, 2]
    centre = 0.5 * (sxx + syy)
    radius = np.hypot(0.5 * (sxx - syy), sxy)
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # e_1 = (cos, sin): the larger principal stress
    c, s1 = np.cos(theta), np.sin(theta)
    t1, t2 = np.maximum(centre + radius, 0.0), np.maximum(centre - radius, 0.0)
    out = np.empty_like(s)
    out[:, 0] = -epsilon * (t1 * c * c + t2 * s1 * s1)
    out[:, 1] = -epsilon * (t1 * s1 * s1 + t2 * c * c)
    out[:, 2] = -epsilon * (t1 - t2) * c * s1
    return out
