"""The artificial-viscosity schemes of the comparison: SAV1, SAV2, BAL, MON (E38-E40).

The pressure enters E35 in the symmetric form of E10, and the shock
through Monaghan's viscosity (Monaghan 1992):

    t_ab = -(P_a/rho_a^2 + P_b/rho_b^2 + Pi_ab) grad_a W_ab
    Pi_ab = f_ab (-alpha_ab c_ab mu_ab + beta_ab mu_ab^2) / rho_ab,
    mu_ab = h_ab (u_ab . r_ab) / (r_ab^2 + eta^2 h_ab^2)  where u_ab . r_ab < 0, else 0    (E38)

with pair means c_ab, rho_ab, eta = 0.1. The schemes differ in alpha,
beta and f_ab:

- ``sav1``: alpha = 1, beta = 1.5, f = 1; ``sav2``: alpha = beta = 2.5, f = 1
  (the values common in the literature: the constants of Mehra &
  Chaturvedi 2006 are not in the sources at hand, docs/SCHEMES.md 1);
- ``bal``: SAV1's constants and Balsara's switch f_ab = (f_a + f_b)/2,

      f_a = |div u|_a / (|div u|_a + |curl u|_a + 1e-4 c_a / h_a)          (E39)

  which keeps the viscosity off in shear;
- ``mon``: the Morris & Monaghan (1997) coefficient of each particle,
  alpha_ab = (alpha_a + alpha_b)/2, beta_ab = 2 alpha_ab, with

      d alpha_a/dt = -(alpha_a - alpha_min) / tau_a + max(-div u_a, 0) (alpha_max - alpha_a),
      tau_a = h_a / (0.1 c_a),  alpha_min = 0.1, alpha_max = 2               (E40)

  starting at alpha_min.

div u and curl u are the stress step's velocity gradient's (its trace and
du_y/dx - du_x/dy). Each scheme is a class registered under its name
(:data:`sphpetsc.schemes.base.SCHEMES`): its :class:`Viscosity` constants
and, for BAL and MON, its switch.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sphpetsc.core import operators as op
from sphpetsc.core.geometry.base import PairSums
from sphpetsc.core.particles import Particles
from sphpetsc.schemes.base import SCHEMES
from sphpetsc.schemes.explicit import ExplicitScheme, PairForces
from sphpetsc.schemes.shock_viscosity import monaghan_pi

#: the sound-speed term of Balsara's switch (E39), over c_a / h_a
BALSARA_EPSILON = 1e-4
#: E40's constants: the decay time's speed share, the floor and the cap of alpha
MORRIS_MONAGHAN_DECAY = 0.1
ALPHA_MIN, ALPHA_MAX = 0.1, 2.0


@dataclass(frozen=True)
class Viscosity:
    """E38's constants of one scheme (before its switch, if any)."""

    alpha: float
    beta: float


def divergence_and_curl(grad_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """div u and |curl u| [1/s] of a velocity gradient ``grad_u[:, i, j]`` =
    du^i/dx^j (n, dim, dim): in 2D |du_y/dx - du_x/dy|, in 3D the norm of
    the curl's three components."""
    dim = grad_u.shape[1]
    div = grad_u[:, 0, 0]
    for k in range(1, dim):
        div = div + grad_u[:, k, k]
    curl = [grad_u[:, j, i] - grad_u[:, i, j] for i in range(dim) for j in range(i + 1, dim)]
    return div, op.magnitude(curl)


class ViscosityScheme(ExplicitScheme):
    """An explicit scheme with Monaghan's viscosity (E38) of the constants
    ``viscosity`` (the class's, or the argument's) and f_ab = 1; a subclass
    gives its constants and may give a switch (:meth:`pair_coefficients`,
    :meth:`switch_rate`)."""

    #: E38's constants of the scheme
    viscosity: Viscosity

    def __init__(self, *args, viscosity: Viscosity | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if viscosity is not None:
            self.viscosity = viscosity

    def pair_coefficients(self, p: Particles, g: op.PairGeometry, sound: np.ndarray,
                          grad_u: np.ndarray) -> tuple[np.ndarray | float, np.ndarray | float]:
        """alpha_ab f_ab and beta_ab f_ab of E38 per pair (or constants)."""
        return self.viscosity.alpha, self.viscosity.beta

    def pressure_pairs(self, p: Particles, g: op.PairGeometry, du: list[np.ndarray], pressure: np.ndarray,
                       sound: np.ndarray, grad_u: np.ndarray, sums: PairSums) -> PairForces:
        """E38's pair vector: the pressure's symmetric form and the viscosity."""
        alpha, beta = self.pair_coefficients(p, g, sound, grad_u)
        viscous = sums.pair_scaled(g, monaghan_pi(g, du, sound, p.rho, alpha, beta))
        rho2 = p.rho * p.rho
        q = g.sum_ends(sums.scaled(pressure) / rho2) + viscous
        return PairForces([-q * c for c in g.gc])


@SCHEMES.register
class StandardViscosity1(ViscosityScheme):
    """SAV1: alpha = 1, beta = 1.5."""

    name = "sav1"
    viscosity = Viscosity(1.0, 1.5)


@SCHEMES.register
class StandardViscosity2(ViscosityScheme):
    """SAV2: alpha = beta = 2.5."""

    name = "sav2"
    viscosity = Viscosity(2.5, 2.5)


@SCHEMES.register
class BalsaraViscosity(ViscosityScheme):
    """BAL: SAV1's constants and Balsara's switch (E39)."""

    name = "bal"
    viscosity = StandardViscosity1.viscosity

    def pair_coefficients(self, p: Particles, g: op.PairGeometry, sound: np.ndarray,
                          grad_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """E39's f_ab = (f_a + f_b)/2 times alpha and beta."""
        v = self.viscosity
        n = p.n_owned
        div, curl = divergence_and_curl(grad_u)
        f = np.zeros(p.n_total)
        f[:n] = np.abs(div) / (np.abs(div) + curl + BALSARA_EPSILON * sound[:n] / p.h[:n])
        self.manager.update_arrays([f], n)
        f_ab = 0.5 * g.sum_ends(f)
        return v.alpha * f_ab, v.beta * f_ab


@SCHEMES.register
class MorrisMonaghanViscosity(ViscosityScheme):
    """MON: the Morris & Monaghan coefficient alpha of each particle (E40),
    beta = 2 alpha, starting at alpha_min."""

    name = "mon"
    viscosity = Viscosity(ALPHA_MIN, 2.0 * ALPHA_MIN)

    def initialise(self, p: Particles) -> None:
        """The Morris-Monaghan coefficient starts at alpha_min (E40)."""
        p.alpha[:] = ALPHA_MIN

    def pair_coefficients(self, p: Particles, g: op.PairGeometry, sound: np.ndarray,
                          grad_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """alpha_ab = (alpha_a + alpha_b)/2 and beta_ab = 2 alpha_ab."""
        alpha = 0.5 * g.sum_ends(p.alpha)
        return alpha, 2.0 * alpha

    def switch_rate(self, p: Particles, sound: np.ndarray, grad_u: np.ndarray) -> np.ndarray:
        """E40's d(alpha)/dt of the owned particles."""
        n = p.n_owned
        alpha = p.alpha[:n]
        div, _ = divergence_and_curl(grad_u)
        decay = (alpha - ALPHA_MIN) * MORRIS_MONAGHAN_DECAY * sound[:n] / p.h[:n]
        return -decay + np.maximum(-div, 0.0) * (ALPHA_MAX - alpha)
