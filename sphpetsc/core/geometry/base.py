"""What a geometry mode is: the registry :data:`GEOMETRY_MODES` and the
interface :class:`GeometryMode` its modes give.

A mode owns what depends on the geometry of the problem and nothing else:
the number of space dimensions, the per-particle layout of the stored
deviatoric stress (its component count and Voigt order), the stress
kinematics on that layout (the Jaumann rate E4, the J2 norm of the yield
test E5, the normal stress on a plane, Monaghan's artificial stress), the
lattice the bodies are filled with and what a particle's mass is per
(per unit thickness in 2D, kg in 3D). The rest of the code reads these
through the mode, never by testing the dimension; a new mode (the
axisymmetric one) is one more module registering one more class.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np

from sphpetsc.registry import Registry

@dataclass
class PairSums:
    """What the explicit schemes' pair sums weigh with (E35-E36).

    ``m``: the masses of the pair forces m_a m_b t_ab [the mode's
    ``mass_unit``], of every particle (ghosts and images included);
    ``vol``: the volumes [m^dim] of the kinematic sums (the velocity
    gradient, the continuity equation); ``scale``: a per-particle factor
    [1/m] of the stresses and pressures that enter the pair vectors (None: 1)."""

    m: np.ndarray
    vol: np.ndarray
    scale: np.ndarray | None = None

    def scaled(self, a: np.ndarray) -> np.ndarray:
        """The per-particle ``a`` (n,) or (n, k) times :attr:`scale` (``a`` itself without one)."""
        if self.scale is None:
            return a
        return a * (self.scale if a.ndim == 1 else self.scale[:, None])

    def pair_scaled(self, g, t: np.ndarray) -> np.ndarray:
        """A pair quantity ``t`` (per pair of the pair geometry ``g``: E38's
        Pi_ab, E41's impedance term) times the geometric mean of the pair's
        scales, sqrt(s_a s_b), symmetric in the pair (``t`` itself without a scale)."""
        if self.scale is None:
            return t
        sa, sb = g.ends(self.scale)
        return t * np.sqrt(sa * sb)


#: the geometry modes by their ``numerics.geometry`` name (the first registered is the default)
GEOMETRY_MODES: Registry = Registry("geometry mode", "numerics.geometry")


class GeometryMode:
    """One geometry mode (a subclass registered in :data:`GEOMETRY_MODES`).

    ``stress_components``: the names of the stored deviatoric stress
    components in Voigt order (e.g. ``("xx", "yy", "xy")``);
    ``voigt_index[i][j]``: the stored component holding S_ij for the
    in-space indices i, j < dim (a symmetric table)."""

    name: ClassVar[str] = ""
    dim: ClassVar[int] = 0
    stress_components: ClassVar[tuple[str, ...]] = ()
    voigt_index: ClassVar[tuple[tuple[int, ...], ...]] = ()
    #: the lattice the bodies are filled with ("square", "cubic")
    lattice: ClassVar[str] = ""
    #: what a particle's mass m = rho0 dx^dim is, in the snapshots' and budget's words
    mass_unit: ClassVar[str] = ""

    @property
    def n_stress(self) -> int:
        """How many deviatoric stress components a particle stores."""
        return len(self.stress_components)

    @property
    def radial_power(self) -> int:
        """k of the incompressible radial field u = -speed (radius / r)^k (x - c) / r
        about a centre c (a body's ``radial``): dim - 1 in a Cartesian mode (a
        cylinder's flow in plane strain, a sphere's in 3D; the axisymmetric
        mode's is a sphere's, about a point of the axis)."""
        return self.dim - 1

    #: the projection's optional settings (``numerics`` names, off at 0) that
    #: this mode does not provide: a case turning one on is refused
    projection_refuses: ClassVar[tuple[str, ...]] = ()

    def particle_mass(self, rho0: np.ndarray, dx: float, x: np.ndarray | None = None) -> np.ndarray:
        """A lattice particle's mass rho0 dx^dim [the mode's ``mass_unit``]
        (per unit thickness in 2D), multiplied out as rho0 dx dx (dx), of
        the lattice points ``x`` (N, dim) [m] (a mode whose mass depends on
        the position reads them)."""
        m = rho0
        for _ in range(self.dim):
            m = m * dx
        return m

    # -- what the schemes and the run ask of the geometry (no-ops in a Cartesian mode) --
    def mirrors(self) -> tuple:
        """The mirrors the geometry itself puts beside the case's walls (an
        axis of symmetry), as (point, normal) pairs of rigid walls (the run
        makes them sphpetsc.core.walls.Wall records): none here."""
        return ()

    def check_bodies(self, bodies: Sequence, points) -> None:
        """CaseError with one line naming the body unless the ``bodies`` (with
        their lattice ``points(body)`` (N, dim) [m]) fit the mode (any do here)."""

    def solid_centre(self, lower, upper) -> np.ndarray:
        """The centre [m] of the solid a box ``lower`` .. ``upper`` of the
        particles' space makes (an impact's axis goes through it): the box's midpoint."""
        return 0.5 * (np.asarray(lower, dtype=float) + np.asarray(upper, dtype=float))

    def meridian(self, x: np.ndarray) -> tuple[np.ndarray, int]:
        """The positions (k n, dim) [m] the impact measurements see of the
        particles at ``x`` (n, dim), and k, how many copies of each they hold:
        ``x`` itself, once, here."""
        return x, 1

    def planar(self, p, u: np.ndarray | None = None, dt: float = 0.0):
        """The particles as the pair sums see them at the positions x + dt u
        (``u`` [m/s], (n_total, dim); None: at x): the same here (no sum reads
        more of the positions than its pair geometry carries)."""
        return p

    def pair_sums(self, p) -> PairSums:
        """The masses, volumes and scale of the explicit schemes' pair sums
        of the particles ``p`` (ghosts included): m, m / rho and no scale here."""
        return PairSums(p.m, p.m / p.rho)

    def hoop_strain_rate(self, x: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        """The divergence's part beyond the pair sums' [1/s] at positions ``x``,
        velocities ``u`` and smoothing lengths ``h`` (None: none here)."""
        return None

    def hoop_acceleration(self, p, s: np.ndarray) -> np.ndarray | None:
        """The deviatoric stress's acceleration beyond the pair sums' [m/s^2]
        of the owned particles of ``p`` at stress ``s`` (None: none here)."""
        return None

    def ppe_weights(self, w: np.ndarray, g, p) -> np.ndarray:
        """The PPE's pair weights from E12's ``w`` over the pair geometry ``g``
        of the particles ``p`` (:meth:`planar`'s at the PPE's positions): ``w``
        itself here."""
        return w

    def ppe_row_radius(self, p) -> np.ndarray | None:
        """The factor [m] a PPE row of the owned particles of ``p`` carries
        beyond the section's (None: none here)."""
        return None

    def kinematic_gradient(self, grad_u: np.ndarray, x: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The velocity gradient the stress rate takes, from the pair sums'
        ``grad_u`` (n, dim, dim) at positions ``x``, velocities ``u`` and
        smoothing lengths ``h``: ``grad_u`` itself here."""
        return grad_u

    def section_stress(self, s: np.ndarray) -> np.ndarray:
        """The stored components of S that the pair sums take (all here)."""
        return s

    def hoop_rates(self, p, pressure: np.ndarray, s: np.ndarray, grad_u: np.ndarray, smoothing):
        """The per-particle (acceleration, density rate, energy rate) terms
        the pair sums leave out, of the owned particles (None: none here)."""
        return None

    def smoothing_length(self, p, dx: float, count: int | None = None) -> np.ndarray:
        """E13: h = h0 (rho0 / rho)^(1/dim) of the first ``count`` particles of
        ``p`` (None: the owned ones; ``dx`` the lattice spacing [m])."""
        n = p.n_owned if count is None else count
        return p.h0[:n] * (p.rho0[:n] / p.rho[:n]) ** (1.0 / self.dim)

    def field_shapes(self) -> dict[str, tuple[int, ...]]:
        """The trailing shapes of the per-particle fields that depend on the
        mode: positions and velocities (dim,), the deviatoric stress (n_stress,)."""
        return {"x": (self.dim,), "u": (self.dim,), "S": (self.n_stress,)}

    def zero_vector(self) -> tuple[float, ...]:
        """(0, ..., 0) of length dim (e.g. no gravity)."""
        return (0.0,) * self.dim

    # -- stress kinematics on the mode's layout (sphpetsc.core.stress) -----------
    def jaumann_rate(self, s: np.ndarray, grad_u: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """E4: dS/dt = 2 mu (eps_dot - tr(eps_dot)/3 I) + S w^T + w S [Pa/s]
        of the stored components ``s`` (n, n_stress) [Pa], ``grad_u[:, i, j]``
        = du^i/dx^j (n, dim, dim) [1/s], ``mu`` (n,) [Pa]."""
        raise NotImplementedError

    def j2_norm2(self, s: np.ndarray, include_szz: bool = False) -> np.ndarray:
        """S:S [Pa^2] (n,) of the yield test (E5); ``include_szz``: the
        derived out-of-plane component enters (a mode that stores every
        component ignores it)."""
        raise NotImplementedError

    def normal_stress(self, s: np.ndarray, n: np.ndarray) -> np.ndarray:
        """n . S . n [Pa] (k,) on planes of unit normals ``n`` (k, dim)."""
        out = None
        for i in range(self.dim):
            for j in range(self.dim):
                term = s[:, self.voigt_index[i][j]] * n[:, i] * n[:, j]
                out = term if out is None else out + term
        return out

    def artificial_stress(self, s: np.ndarray, p: np.ndarray, epsilon: float) -> np.ndarray:
        """Monaghan's artificial stress (Gray, Monaghan & Swift 2001), times
        rho^2: A = -epsilon sum_k max(sigma_k, 0) e_k e_k^T [Pa] on the
        stored layout, of the principal stresses sigma_k (directions e_k) of
        sigma = -P I + S."""
        raise NotImplementedError

    def tensor(self, s: np.ndarray) -> np.ndarray:
        """The in-space (n, dim, dim) symmetric tensor of stored components ``s``."""
        idx = np.asarray(self.voigt_index)
        return s[:, idx]

    def reflect_stress(self, s: np.ndarray, mirror: np.ndarray) -> np.ndarray:
        """The stored components of M S M for the reflection M (dim, dim) of
        the stored deviatoric stresses ``s`` (an image across a wall)."""
        return self.stored(mirror @ self.tensor(s) @ mirror)

    def stored(self, t: np.ndarray) -> np.ndarray:
        """The stored components of in-space symmetric tensors ``t`` (n, dim, dim)
        (the inverse of :meth:`tensor` for a mode that stores only in-space components)."""
        out = np.empty((len(t), self.n_stress))
        for i in range(self.dim):
            for j in range(i, self.dim):
                out[:, self.voigt_index[i][j]] = t[:, i, j]
        return out


def mode_of_stress(s: np.ndarray) -> GeometryMode:
    """The registered mode whose stored deviatoric stress has the trailing
    size of ``s`` (n, k) (each mode's count is its own)."""
    k = s.shape[-1]
    for name, cls in GEOMETRY_MODES.items():
        if len(cls.stress_components) == k:
            return geometry_mode(name)
    raise ValueError(f"no geometry mode stores {k} deviatoric stress components")


_INSTANCES: dict[str, GeometryMode] = {}


def geometry_mode(name: str) -> GeometryMode:
    """The (shared) instance of mode ``name`` (CaseError naming numerics.geometry for an unknown one)."""
    if name not in _INSTANCES:
        _INSTANCES[name] = GEOMETRY_MODES.get(name)()
    return _INSTANCES[name]
