"""CON: Parshikov & Medin's (2002) contact scheme, no artificial viscosity (E41-E42).

Each pair is an acoustic Riemann problem along its line e_ab = (x_b -
x_a)/r_ab, between the left state a (u_L = u_a . e_ab, P_a, impedance
Z_a = rho_a c_a) and the right state b (u_R = u_b . e_ab, P_b, Z_b). Its
contact pressure and velocity are

    P*_ab = (P_a Z_b + P_b Z_a + Z_a Z_b (u_L - u_R)) / (Z_a + Z_b)
    u*_ab = (u_L Z_a + u_R Z_b + P_a - P_b) / (Z_a + Z_b)                    (E41)

(symmetric in the pair). They replace the pair's mean values in the
pressure's force and in the continuity equation:

    t_ab      = -2 P*_ab / (rho_a rho_b) grad_a W_ab
    drho_a/dt = 2 rho_a sum_b V_b (u_L - u*_ab) |grad_a W_ab|                 (E42)

and the pressure's work is shared at u*_ab (E36): a gains P* (u_L - u*),
b gains P* (u* - u_R), so that the energy of the pair's contact is kept.
The Riemann solution dissipates at a shock as the viscosity of the other
schemes does, through the jump it puts between the two sides.

Departures, for want of the paper's own text (docs/SCHEMES.md 1): the
states are the particles' own (first order, no reconstruction), and the
deviatoric stress enters through E17 as in every scheme, not through the
contact's normal stress.
"""
from __future__ import annotations

import numpy as np

from sphpetsc.core import operators as op
from sphpetsc.core.geometry.base import PairSums
from sphpetsc.core.neighbours import columns, dot
from sphpetsc.core.particles import Particles
from sphpetsc.schemes.base import SCHEMES
from sphpetsc.schemes.explicit import ExplicitScheme, PairForces


@SCHEMES.register
class ContactScheme(ExplicitScheme):
    """The explicit scheme with Parshikov's contact pressure (E41-E42)."""

    name = "con"

    def pressure_pairs(self, p: Particles, g: op.PairGeometry, du: list[np.ndarray], pressure: np.ndarray,
                       sound: np.ndarray, grad_u: np.ndarray, sums: PairSums) -> PairForces:
        """E41's contact state per pair: E42's pair vector, continuity rate and
        the share of the pressure's work."""
        n = p.n_owned
        rho = p.rho
        r = np.where(g.r > 0.0, g.r, 1.0)
        e = [-c / r for c in g.rc]  # from a to b
        ua, ub = zip(*(g.ends(c) for c in columns(p.u)))
        u_left, u_right = dot(list(ua), e), dot(list(ub), e)
        closing = dot(du, e)  # u_L - u_R
        pa, pb = g.ends(pressure)
        za, zb = g.ends(rho * sound)
        z = za + zb
        # E41's P* with the geometry's weights: each side's pressure scaled as
        # its own, the impedance term as the pair (axisymmetric: G15)
        qa, qb = g.ends(sums.scaled(pressure))
        p_star = (qa * zb + qb * za + sums.pair_scaled(g, za * zb * closing)) / z  # E41
        u_star = (u_left * za + u_right * zb + pa - pb) / z
        ra, rb = g.ends(rho)
        gradw = np.where(g.r > 0.0, -g.rdotg / r, 0.0)  # |grad_a W_ab|
        coefficient = -2.0 * p_star / (ra * rb)  # E42's pair vector over grad_a W_ab
        x_side = u_left - u_star
        vol = sums.vol
        k = 2.0 * gradw
        drho = rho[:n] * (g.weighted_sum(0.5 * k * closing, vol) + g.weighted_sum(k * (x_side - 0.5 * closing),
                                                                                    vol, -1.0))  # E42
        f = -coefficient * gradw  # 2 P* |grad W| / (rho_a rho_b)
        return PairForces([0.0] * g.dim, ([coefficient * c for c in g.gc], f, x_side, closing), drho)
