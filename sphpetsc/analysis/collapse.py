"""The collapse of an annulus under the radial field u_r = -A / r: the strain
its particles' positions imply and the plastic work in closed form.

The field is incompressible (div u = 0) and in plane strain a pure shear in
the (r, theta) axes of each particle, which do not turn: a particle that
moved from r0 to r has the hoop log strain ln(r / r0) = -(radial strain), so
its equivalent strain is

    eps_eq = (2 / sqrt 3) |ln(r / r0)|,

and area conservation gives every particle the same s0 - s, s = r^2. A
rigid-perfectly-plastic annulus (yield stress Y, S_zz = 0 in this flow, so
E5 with or without S_zz) dissipates per unit depth, while its inner radius
goes from a0 to a (outer radius b, b^2 - a^2 = c fixed),

    W(a) = (pi Y / sqrt 3) [F(a0^2) - F(a^2)],   F(s) = (s + c) ln(s + c) - s ln s,

the integral of Y eps_eq over the annulus (the plastic work depends on the
geometry only, not on how fast it collapses). The elastic strain, about
Y / (sqrt 3 mu) = 0.6 % for aluminium, is neglected.
"""
from __future__ import annotations

import math

import numpy as np


def position_strain(x0: np.ndarray, x: np.ndarray, centre) -> np.ndarray:
    """eps_eq = (2 / sqrt 3) |ln(r / r0)| [-] per particle from its first and
    current positions x0, x (n, 2) [m] about ``centre``."""
    c = np.asarray(centre, dtype=float)
    return (2.0 / math.sqrt(3.0)) * np.abs(np.log(np.hypot(*(x - c).T) / np.hypot(*(x0 - c).T)))


def plastic_work(y0: float, inner0: float, outer0: float, inner: float) -> float:
    """W [J/m] of the annulus (inner0, outer0) [m] of yield stress ``y0`` [Pa]
    collapsed to the inner radius ``inner`` [m] (the module docstring)."""
    c = outer0 * outer0 - inner0 * inner0

    def f(s: float) -> float:
        return (s + c) * math.log(s + c) - s * math.log(s)

    return math.pi * y0 / math.sqrt(3.0) * (f(inner0 * inner0) - f(inner * inner))


def collapse_check(x0: np.ndarray, x: np.ndarray, eps_p: np.ndarray, vol0: np.ndarray, centre,
                   y0: float, inner0: float, outer0: float, surface: np.ndarray | None = None) -> dict:
    """The collapse of the annulus (inner0, outer0) [m] about ``centre``, from
    its particles' first and current positions x0, x [m], accumulated
    plastic strain ``eps_p`` and first volumes ``vol0`` [m^2]:

    - ``inner_radius_m``: a from area conservation, a^2 = a0^2 - median(r0^2 - r^2);
    - ``area_change_spread``: the spread (max - min) of r0^2 - r^2 over
      its median (0 for an incompressible collapse);
    - ``plastic_strain_over_positions``: sum V eps_p / sum V eps_eq(positions),
      and with a bool mask ``surface`` the same over those particles alone
      (``surface_strain_over_positions``);
    - ``plastic_work_J_per_m``: sum V Y eps_p (the run's plastic work), and
      ``plastic_work_closed_form_J_per_m``: W(a). The particles' own sum of
      Y eps_eq(positions) approaches it as dx falls (an exact collapse of
      the lattice: 2.3 % below at dx = a0 / 8, 0.7 % at a0 / 16, 0.3 % at a0 / 32).
    """
    c = np.asarray(centre, dtype=float)
    ds = np.sum(np.square(x0 - c), axis=1) - np.sum(np.square(x - c), axis=1)
    shrink = float(np.median(ds))
    inner = math.sqrt(inner0 * inner0 - shrink)
    strain = position_strain(x0, x, c)
    out = {"inner_radius_m": inner,
           "area_change_spread": float((ds.max() - ds.min()) / shrink) if shrink else 0.0,
           "plastic_strain_over_positions": float(np.sum(vol0 * eps_p) / np.sum(vol0 * strain)),
           "plastic_work_J_per_m": float(np.sum(vol0 * y0 * eps_p)),
           "plastic_work_closed_form_J_per_m": plastic_work(y0, inner0, outer0, inner)}
    if surface is not None:
        out["surface_strain_over_positions"] = float(np.sum(vol0[surface] * eps_p[surface])
                                                     / np.sum(vol0[surface] * strain[surface]))
    return out


# -- the spherical shell (the axisymmetric mode's Verney problem, docs/GEOMETRY.md G7-G9) --------

def spherical_kinetic_energy(rho0: float, speed: float, inner0: float, outer0: float) -> float:
    """G7: the kinetic energy [J] of the shell (inner0, outer0) [m] of density
    ``rho0`` [kg/m^3] in the field u_r = -speed (inner0 / r)^2:
    2 pi rho0 speed^2 inner0^4 (1 / inner0 - 1 / outer0)."""
    return 2.0 * math.pi * rho0 * speed * speed * inner0 ** 4 * (1.0 / inner0 - 1.0 / outer0)


def spherical_plastic_work(y0: float, inner0: float, outer0: float, inner: float) -> float:
    """G8: the plastic work [J] of the rigid-perfectly-plastic shell (inner0,
    outer0) [m] of yield stress ``y0`` [Pa] collapsed to the inner radius
    ``inner`` [m] (outer b^3 = outer0^3 - inner0^3 + inner^3):
    (8 pi y0 / 3) [outer0^3 ln outer0 - b^3 ln b - inner0^3 ln inner0 + inner^3 ln inner]."""
    b3 = outer0 ** 3 - inner0 ** 3 + inner ** 3
    return 8.0 * math.pi * y0 / 3.0 * (outer0 ** 3 * math.log(outer0) - b3 * math.log(b3) / 3.0
                                       - inner0 ** 3 * math.log(inner0) + inner ** 3 * math.log(inner))


def spherical_final_inner_radius(rho0: float, y0: float, speed: float, inner0: float, outer0: float) -> float:
    """G9: the inner radius [m] at which the plastic work (G8) has taken the
    kinetic energy (G7) of the collapsing shell (0 if it never does)."""
    from scipy.optimize import brentq

    energy = spherical_kinetic_energy(rho0, speed, inner0, outer0)
    left = lambda a: spherical_plastic_work(y0, inner0, outer0, a) - energy
    tiny = 1e-9 * inner0
    return 0.0 if left(tiny) < 0.0 else brentq(left, tiny, inner0, xtol=1e-12 * inner0)


def spherical_inner_radius(x0: np.ndarray, x: np.ndarray, centre, inner0: float) -> float:
    """The inner radius [m] of a shell whose inner radius was ``inner0`` [m],
    from its particles' first and current positions x0, x [m] about
    ``centre``: (n, 2) in (r, z), the centre on the axis, or (n, 3) in 3D; by
    volume conservation, a^3 = inner0^3 - median(r0^3 - r^3)."""
    c = np.asarray(centre, dtype=float)
    shrink = float(np.median(np.linalg.norm(x0 - c, axis=1) ** 3 - np.linalg.norm(x - c, axis=1) ** 3))
    return (inner0 ** 3 - shrink) ** (1.0 / 3.0)
