"""The axisymmetric mode (``numerics.geometry = "axisymmetric"``): 2D arrays
in the meridian half-plane, x = (r, z) with r >= 0, u = (u_r, u_z), no swirl.

The cylindrical terms the section's derivatives leave out (docs/GEOMETRY.md,
equations G1-G5, G15-G16):

    drho/dt = -rho (div u + u_r / r)                                        (G1)
    de/dt  += (S_tt - P) u_r / (rho r)                                      (G3)
    dS_tt/dt = 2 mu (u_r / r - (div u + u_r / r) / 3)                        (G4)

(div u the section's, u_r / r the hoop strain rate). The kinematic sums
(velocity gradient, continuity) are the plane-strain ones over the
section with the areas V = m / (rho r) (:meth:`planar`, :meth:`pair_sums`).
The explicit schemes' force sums (:meth:`pair_sums`, G15) take the
per-radian masses m and each particle's stress and pressure over its own
radius (a pair term over the pair's geometric mean radius), the
density-weighted form of Brookshaw (2003) and Garcia-Senz et al. (2009):
they approximate (1 / (rho r)) div (r sigma), to which the particle adds
the hoop force

    a_r += -sigma_tt / (rho r) = (P - S_tt) / (rho r)                        (G16)

whose work G3 takes. The pair forces m_a m_b t_ab are equal and opposite
per radian: the axial momentum is kept to round-off, the energy to the
time integration's error. The
deviatoric stress is stored as (rr, zz, rz, tt), S_tt independent: its Jaumann part has no rotation
term (the spin has no r-theta or z-theta part without swirl) and the
yield test is the full J2 with S_tt (E5). A particle's mass is per radian,
m = rho0 r dx^2 [kg/rad] (the ring's is 2 pi m).

The axis r = 0 is a mirror (G5): the mode's mirror (:meth:`mirrors`, a
rigid wall of the run) gives every particle within the pair-search radius of the axis a mirror
image at -r through the rigid walls' machinery (sphpetsc.core.walls): u_r
odd, u_z even, rho, P and every S component even but S_rz, which is odd,
so that the fields are even or odd about the axis as regularity asks
(u_r = S_rz = 0 there) and a linear field continues linearly across it;
an image carries its source's mass, so that G15's forces repel under
compression (a uniform pressure then pushes the two rows by the axis
outwards, docs/GEOMETRY.md). 1 / r is taken at r >= R_FLOOR h
(:func:`inverse_radius`).

The projection (docs/GEOMETRY.md, G10-G14) takes the area-weighted view of
the section of Spheral's solid RZ hydro (``SolidSPHHydroBaseRZ``: every
sum with the masses m / r, :meth:`planar`, at x^n and at its x~), with

    a_r    += (S_rr - S_tt) / (rho r),   a_z += S_rz / (rho r)              (G2)

in its stress acceleration, G1's hoop rate in its provisional density, and a PPE whose
row a, with the per-radian mass m_a, is the axisymmetric Laplacian's
(1/r) d/dr (r dP/dr) + d2P/dz2: E12's section weights times the pair's
mean radius (:meth:`ppe_weights`), symmetric positive definite as E12's.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from sphpetsc.core.geometry.base import GEOMETRY_MODES, GeometryMode, PairSums, geometry_mode

#: 1 / r is taken at max(|r|, R_FLOOR h) (Spheral's newer RZ hydro bounds
#: its 1/r at a tenth of the smoothing length); the lattice's first row
#: sits at r = dx / 2 = h / 3 at h = 1.5 dx, above it
R_FLOOR = 0.25
#: trial: the explicit schemes' sums area-weighted (Spheral's SolidSPHRZ form)
AREA = True


def floored_radius(r: np.ndarray, h: np.ndarray) -> np.ndarray:
    """max(|r|, R_FLOOR h) [m] of radii ``r`` [m] (images have r < 0)."""
    return np.maximum(np.abs(r), R_FLOOR * h)


def inverse_radius(r: np.ndarray, h: np.ndarray) -> np.ndarray:
    """1 / max(|r|, R_FLOOR h) [1/m] of radii ``r`` [m] (images have r < 0)."""
    return 1.0 / floored_radius(r, h)


@GEOMETRY_MODES.register
class Axisymmetric(GeometryMode):
    """(r, z) with four stored components (rr, zz, rz, tt), mass per radian."""

    name = "axisymmetric"
    dim = 2
    stress_components = ("rr", "zz", "rz", "tt")
    voigt_index = ((0, 2), (2, 1))
    lattice = "square"
    mass_unit = "kg/rad"
    radial_power = 2  # a body's radial field is a sphere's, about a centre on the axis
    # the projection's position moves (their carry of the fields would keep the
    # section's sums of m / r, not the rings' masses)
    projection_refuses = ("shifting", "density_invariance")

    def particle_mass(self, rho0: np.ndarray, dx: float, x: np.ndarray | None = None) -> np.ndarray:
        """m = rho0 r dx^2 [kg/rad] at the lattice points ``x`` (N, 2) [m]."""
        return rho0 * x[:, 0] * dx * dx

    def mirrors(self) -> tuple:
        """The axis as a mirror (G5): the line r = 0 with its normal along +r."""
        return (((0.0, 0.0), (1.0, 0.0)),)

    def check_bodies(self, bodies: Sequence, points) -> None:
        """CaseError naming the body when its lattice reaches r <= 0 (a body
        across the axis: an axisymmetric body is its section in r >= 0) or its
        radial field's centre is off the axis."""
        from sphpetsc.errors import fail

        for b in bodies:
            if b.radial is not None and b.radial[0][0] != 0.0:
                raise fail(f"bodies.{b.name}.radial.centre", f"must be on the axis (got r = {b.radial[0][0]!r}): "
                           f"the radial field is a sphere's about its centre; give [0, z]")
            r_min = float(np.min(points(b)[:, 0]))
            if r_min <= 0.0:
                raise fail(f"bodies.{b.name}", f"crosses the axis r = 0 (its particles reach r = {r_min:.4g} m); "
                           f"give the section in r >= 0 (a sphere is a half_disk centred on the axis)")

    def solid_centre(self, lower, upper) -> np.ndarray:
        """On the axis, at the box's middle z: a box of the section is a
        cylinder (or a ring) about the axis."""
        return np.array([0.0, 0.5 * (float(lower[1]) + float(upper[1]))])

    def meridian(self, x: np.ndarray) -> tuple[np.ndarray, int]:
        """The meridian plane: the section and its mirror image at -r, so that
        a length across the axis (a crater's or a foot's diameter, 2 r) is
        measured as in plane strain."""
        return np.concatenate([x, x * np.array([-1.0, 1.0])]), 2

    def material_weights(self, m: np.ndarray) -> np.ndarray:
        """The per-radian masses ``m`` [kg/rad] themselves: a particle's ring
        holds 2 pi m, so a share counted in particles would be one of the
        section's area (the rows by the axis weighed as the rim's)."""
        return m

    def planar(self, p, u: np.ndarray | None = None, dt: float = 0.0):
        """The particles as the section's pair sums see them: each mass m / r
        [kg/m] (the projection's area weighting, the damage's areas), the other fields shared; with ``u``
        [m/s] at the positions x + dt u (the projection's x~, E19: the view's
        x is those positions, a new array)."""
        arrays = dict(p.arrays)
        if u is not None:
            arrays["x"] = p.x + dt * u
        arrays["m"] = p.m * inverse_radius(arrays["x"][:, 0], p.h)
        return type(p)(arrays, p.n_owned)

    def hoop_strain_rate(self, x: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray:
        """u_r / r [1/s] (the hoop strain rate, G1 and G4's) of the first len(x) particles."""
        n = len(x)
        return u[:n, 0] * inverse_radius(x[:, 0], h[:n])

    def kinematic_gradient(self, grad_u: np.ndarray, x: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The (n, 3, 3) velocity gradient in (r, z, theta): the section's
        ``grad_u`` (n, 2, 2) and the hoop strain rate u_r / r at [2, 2]."""
        n = len(grad_u)
        full = np.zeros((n, 3, 3))
        full[:, :2, :2] = grad_u
        full[:, 2, 2] = self.hoop_strain_rate(x[:n], u, h)
        return full

    def section_stress(self, s: np.ndarray) -> np.ndarray:
        """(rr, zz, rz): the components the section's pair sums take (S_tt acts through G2)."""
        return s[:, :3]

    def pair_sums(self, p) -> PairSums:
        """G15's weights of the explicit schemes' pair sums over the particles
        ``p`` (ghosts and images included): the per-radian masses m (an axis
        image carries its source's), the section areas m / (rho r) of the
        kinematic sums and the scale 1 / r (|r| floored at R_FLOOR h) of the
        stresses and pressures in the pair vectors."""
        inverse = inverse_radius(p.x[:, 0], p.h)
        if AREA:
            return PairSums(p.m * inverse, p.m * inverse / p.rho)
        return PairSums(p.m, p.m * inverse / p.rho, inverse)

    def hoop_rates(self, p, pressure: np.ndarray, s: np.ndarray, grad_u: np.ndarray):
        """G1, G16 and G3's per-particle terms of the owned particles of ``p``
        at the pressure [Pa] and stress ``s`` (n, 4) [Pa] that G15's pair sums
        took: (the acceleration (n, 2) [m/s^2], the density rate
        [kg/m^3/s], the energy rate [J/kg/s]); G16's hoop force and G3's hoop
        work cancel in the total energy."""
        n = p.n_owned
        rho = p.rho[:n]
        hoop = grad_u[:, 2, 2]  # u_r / r
        tension = s[:n, 3] - pressure[:n]  # sigma_tt
        over_rho_r = inverse_radius(p.x[:n, 0], p.h[:n]) / rho
        accel = np.stack([-tension * over_rho_r, np.zeros(n)], axis=1)
        if AREA:
            accel = self.hoop_acceleration(p, s)
        return accel, -rho * hoop, tension * hoop / rho  # G16, G1, G3

    def hoop_acceleration(self, p, s: np.ndarray) -> np.ndarray:
        """The projection's G2 (G10): a_r = (S_rr - S_tt) / (rho r), a_z = S_rz / (rho r) [m/s^2]
        (n_owned, 2) of the owned particles of ``p`` at stress ``s`` (n, 4) [Pa]."""
        n = p.n_owned
        over_rho_r = inverse_radius(p.x[:n, 0], p.h[:n]) / p.rho[:n]
        srr, srz, stt = s[:n, 0], s[:n, 2], s[:n, 3]
        return np.stack([(srr - stt) * over_rho_r, srz * over_rho_r], axis=1)

    def ppe_weights(self, w: np.ndarray, g, p) -> np.ndarray:
        """G12: E12's section weights ``w`` (of the masses m / r) times the
        pair's mean radius (r_a + r_b) / 2 (each floored at R_FLOOR h) over
        the pair geometry ``g`` of the particles ``p`` (:meth:`planar`'s at
        the PPE's positions), and zero for a pair with an axis image (r < 0):
        row a of the PPE, with the per-radian mass m_a = (m_a / r_a) r_a, is
        the axisymmetric Laplacian's (docs/GEOMETRY.md), symmetric as E12's,
        whose coefficient r vanishes on the axis (no flux through it)."""
        r = p.x[:, 0]
        ri, rj = g.ends(r)
        mean = 0.5 * g.sum_ends(floored_radius(r, p.h))
        return w * np.where((ri < 0.0) | (rj < 0.0), 0.0, mean)

    def ppe_row_radius(self, p) -> np.ndarray:
        """r_a (floored at R_FLOOR h) [m] of the owned particles of ``p``: a PPE
        row is the section's times its radius (G12), and so is E32's term (G14)."""
        n = p.n_owned
        return floored_radius(p.x[:n, 0], p.h[:n])

    def smoothing_length(self, p, dx: float, count: int | None = None) -> np.ndarray:
        """E13 on the section: h = h0 sqrt(dA / dx^2) of the first ``count``
        particles (None: the owned ones), dA = m / (rho r) the section's area
        (rho0 r0 dx^2 / (rho r))."""
        n = p.n_owned if count is None else count
        return p.h0[:n] * np.sqrt(p.m[:n] * inverse_radius(p.x[:n, 0], p.h[:n]) / (p.rho[:n] * dx * dx))

    # -- stress kinematics -------------------------------------------------------------
    def jaumann_rate(self, s: np.ndarray, grad_u: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """E4 with G4: ``grad_u`` (n, 3, 3) of :meth:`kinematic_gradient`."""
        err, ezz, ett = grad_u[:, 0, 0], grad_u[:, 1, 1], grad_u[:, 2, 2]
        erz = 0.5 * (grad_u[:, 0, 1] + grad_u[:, 1, 0])
        wrz = 0.5 * (grad_u[:, 0, 1] - grad_u[:, 1, 0])
        third = (err + ezz + ett) / 3.0
        srr, szz, srz = s[:, 0], s[:, 1], s[:, 2]
        rate = np.empty_like(s)
        rate[:, 0] = 2.0 * mu * (err - third) + 2.0 * srz * wrz
        rate[:, 1] = 2.0 * mu * (ezz - third) - 2.0 * srz * wrz
        rate[:, 2] = 2.0 * mu * erz + wrz * (szz - srr)
        rate[:, 3] = 2.0 * mu * (ett - third)  # G4: no spin about theta without swirl
        return rate

    def j2_norm2(self, s: np.ndarray, include_szz: bool = False) -> np.ndarray:
        """S_rr^2 + S_zz^2 + S_tt^2 + 2 S_rz^2 (E5, every component stored)."""
        return s[:, 0] ** 2 + s[:, 1] ** 2 + s[:, 3] ** 2 + 2.0 * s[:, 2] ** 2

    def normal_stress(self, s: np.ndarray, n: np.ndarray) -> np.ndarray:
        """n . S . n for normals in the section (n, 2)."""
        nr, nz = n[:, 0], n[:, 1]
        return s[:, 0] * nr * nr + s[:, 1] * nz * nz + 2.0 * s[:, 2] * nr * nz

    def artificial_stress(self, s: np.ndarray, p: np.ndarray, epsilon: float) -> np.ndarray:
        """The section's principal stresses as in plane strain, and the hoop
        one, sigma_tt = S_tt - P, a principal stress of its own (the hoop
        part enters no pair sum: only the section's components act)."""
        planar = geometry_mode("plane_strain").artificial_stress(s[:, :3], p, epsilon)
        return np.column_stack([planar, -epsilon * np.maximum(s[:, 3] - p, 0.0)])

    def tensor(self, s: np.ndarray) -> np.ndarray:
        """The section's (n, 2, 2) part of S."""
        return s[:, np.asarray(self.voigt_index)]

    def reflect_stress(self, s: np.ndarray, mirror: np.ndarray) -> np.ndarray:
        """M S M in the section for the reflection ``mirror`` (2, 2) of the
        section (the axis, or a wall of constant z); S_tt unchanged."""
        t = mirror @ self.tensor(s) @ mirror
        return np.column_stack([t[:, 0, 0], t[:, 1, 1], t[:, 0, 1], s[:, 3]])
