"""What the explicit, equation-of-state schemes share (E33-E37).

Where the projection solves for the pressure, these schemes compute it
from the density and the specific internal energy e with the materials'
equations of state (each material's ``eos``, sphpetsc.materials.eos:
Mie-Grueneisen, E33, by default), and carry both:

    drho_a/dt = E14 (or the scheme's contact form)
    du_a/dt   = sum_b m_b t_ab                                             (E35)
    de_a/dt   = -sum_b m_b (u_a - u*_ab) . t_ab                            (E36)

t_ab is the pair vector of all the forces between a and b, odd in the
pair: the deviatoric stress's (E17's, or its corrected form), the
pressure's and the shock treatment's (the scheme's :meth:`pressure_pairs`),
and optionally Monaghan's artificial stress (E31). u*_ab is the velocity at
which the pair's work is shared: the pair's mean (u_a + u_b)/2 for every
term but a contact scheme's Riemann pressure, which gives a and b the work
of their own side of the contact. Each pair's work m_a m_b (u_a - u_b) .
t_ab is so split between a and b exactly, and the total energy, kinetic +
sum m e, is conserved but for the time integration. The deviatoric stress
follows the stress step every scheme shares (Scheme.update_stress, E4-E6).

The time integrator is the explicit midpoint rule (a predictor-corrector):
the rates at the state y^n take it half a step to y*, the rates at y* take
y^n a whole step:

    y* = y^n + dt/2 f(y^n),   y^{n+1} = y^n + dt f(y*),   x^{n+1} = x^n + dt u*

for y = (u, rho, e, S, alpha); the stress step's radial return and damage
step close each stage, and the plastic strain of the step (with its rate
and work) and its damage are those of the corrector; both stages' returns
read the last step's rate. A damaged particle's deviatoric stress and EOS
tension enter E35-E36 scaled by (1 - D) (F1, sphpetsc.materials.damage),
and P holds the pressure it carries. The
step is limited by the sound speed (E34) and the particle speed:

    dt <= cfl min_a h_a / (c_a + |u_a|)                                    (E37)

(:meth:`ExplicitScheme.max_dt`; the run takes the smaller of it and the
case's step). Subclasses give the pressure's and the shock treatment's pair
vectors: sphpetsc.schemes.viscosity (SAV1, SAV2, BAL, MON) and
sphpetsc.schemes.contact (CON).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from sphpetsc.core import budget
from sphpetsc.core import operators as op
from sphpetsc.core import stress
from sphpetsc.core.geometry.base import PairSums
from sphpetsc.materials.damage import DAMAGE_FIELDS, ByMaterial
from sphpetsc.materials.eos import EQUATIONS_OF_STATE, EquationOfState, equation_of_state
from sphpetsc.materials.strength import StrengthModel
from sphpetsc.materials.thermal import Thermal
from sphpetsc.parallel.manager import ParticleManager, SpeedReach
from sphpetsc.core.neighbours import dot
from sphpetsc.core.particles import Particles, sum_of_squares
from sphpetsc.profiling import event
from sphpetsc.schemes.base import SCHEMES, Scheme, StepInfo, StepParams

#: the support cut of a step (neighbours.SupportCut) gives each particle
#: room for this many steps at its speed (at least the cut's reserve): the
#: cut of the predictor serves the corrector (half a step at u^n) and, where
#: the particles slow down, the next step's predictor; a wider room lets
#: the lattice's next shell of neighbours (sqrt(10) dx, 0.16 dx beyond the
#: support at h = 1.5 dx) into the cut of the moving bodies
CUT_STEPS = 1.0
#: the fields the stress step's return changes (Scheme.update_stress): the
#: corrector starts them from y^n again
PLASTIC_FIELDS = ("eps_p", "eps_p_rate", "w_p")


def add(a: list, b: list) -> list:
    """The components of the sum of two vectors given by their components."""
    return [p + q for p, q in zip(a, b)]


@dataclass
class PairForces:
    """A scheme's pressure and shock pair vectors (E35) and how their work is
    shared (E36).

    ``t``: the dim components of a pair vector t_ab, odd in the pair
    [m^4/(kg s^2): m_b t_ab is an acceleration], whose work is shared at the
    pair's mean velocity (scalars 0.0 for none). ``contact``: a contact scheme's Riemann pressure,
    (c, f, x, d): its pair vector's components c, shared at the contact
    velocity: de_a/dt gains sum_b m_b f_ab x_ab and de_b/dt gains m_a f_ab
    (d_ab - x_ab), with the pair factor f_ab (even), the closing speed
    d_ab = (u_a - u_b) . e_ab along the pair line e_ab = (x_b - x_a)/r_ab
    and x_ab = u_a . e_ab - u*_ab. ``drho``: the scheme's continuity rate of
    the owned particles [kg/m^3/s] (None: E14)."""

    t: list[np.ndarray | float]
    contact: tuple[np.ndarray, ...] | None = None
    drho: np.ndarray | None = None


class ExplicitScheme(Scheme):
    """The midpoint-rule step of an explicit EOS scheme (E33-E37); subclasses
    give :meth:`pressure_pairs`.

    ``eos``: the materials' equation of state (sphpetsc.materials.eos, by
    each material's ``eos``); ``cfl``: the number of E37.
    """

    name = ""

    def __init__(self, comm, manager: ParticleManager, mu: np.ndarray, y0: np.ndarray, params: StepParams,
                 eos: EquationOfState, cfl: float, strength: StrengthModel | None = None,
                 thermal: Thermal | None = None, damage: ByMaterial | None = None) -> None:
        super().__init__(comm, manager, mu, y0, params, strength, thermal, damage)
        self.eos = eos
        self.cfl = float(cfl)
        self.kept_sound: tuple | None = None  # the last step's owned (rho, e, mat) and their E34 sound speed

    # -- what the case gives the scheme --------------------------------------------
    @classmethod
    def case_arguments(cls, case) -> dict:
        """The materials' equation of state and E37's ``numerics.cfl``."""
        return {"eos": equation_of_state(case.materials), "cfl": case.numerics.cfl}

    @classmethod
    def check_materials(cls, numerics, materials_by_body) -> None:
        """What each material's equation of state needs of it (Mie-Grueneisen
        and the relations: c0 > 0; Tillotson: A, E0 > 0, E_cv > E_iv)."""
        for mat in materials_by_body.values():
            eos = EQUATIONS_OF_STATE.get(mat.eos, f"materials.{mat.name}.eos")
            eos.check_material(mat, f"numerics.scheme = {cls.name!r}", f"use scheme = {SCHEMES.default!r}")

    # -- what the run loop asks ------------------------------------------------
    def reach(self, p: Particles, dt: float) -> SpeedReach:
        """The reach of a step of ``dt`` [s], particle by particle: the
        corrector's rates are taken at the predictor's positions x* = x^n +
        dt/2 u^n, so particle a moves dt/2 |u_a^n| before the pairs are used
        again; x^{n+1} is checked at the next step."""
        return SpeedReach(dt, 0.5)

    def max_dt(self, p: Particles) -> float:
        """E37's largest stable step [s] over every rank. Collective."""
        n = p.n_owned
        state = (p.rho[:n], p.e[:n], p.mat[:n])
        kept = self.kept_sound  # the last step's, while its owned state is the same (no step or rebuild since)
        same = kept is not None and all(np.array_equal(a, b) for a, b in zip(kept, state))
        c = kept[-1] if same else self.eos.pressure(*state)[1]
        speed = np.sqrt(sum_of_squares(p.u[:n]))
        local = float(np.min(p.h[:n] / (c + speed), initial=np.inf))
        return self.cfl * self.comm.allreduce(local, op=MPI.MIN)

    def output_fields(self, p: Particles) -> dict[str, np.ndarray]:
        """The specific internal energy e [J/kg] of the owned particles."""
        return {"e": p.e[: p.n_owned]}

    def temperature(self, p: Particles) -> np.ndarray:
        """The temperature [K] of the owned particles from their specific
        internal energy e (sphpetsc.materials.thermal T1)."""
        n = p.n_owned
        return self.thermal.from_energy(p.e[:n], p.mat[:n])

    def stored_energy(self, p: Particles) -> float:
        """The internal energy [J/m] of the owned particles beyond the elastic
        energy of S and the plastic work that the run's budget counts
        (core.budget.totals): sum m e carries both, and the compression's and
        the heat's."""
        n = p.n_owned
        mat = p.mat[:n]
        counted = budget.totals(None, p.m[:n], p.u[:n], p.rho[:n],
                                (p.S[:n], p.eps_p[:n], self.mu[mat], self.y0[mat]), self.plastic_work(p))
        return float(np.sum(p.m[:n] * p.e[:n])) - counted["elastic_energy"] - counted["plastic_work"]

    # -- the scheme's own terms ------------------------------------------------
    def pressure_pairs(self, p: Particles, g: op.PairGeometry, du: list[np.ndarray], pressure: np.ndarray,
                       sound: np.ndarray, grad_u: np.ndarray, sums: PairSums) -> PairForces:
        """The pressure's and the shock treatment's pair vectors at the state
        ``p`` (pair geometry ``g``, the pairs' velocity differences ``du``, the
        EOS pressure [Pa] and sound speed [m/s] of every particle, ghosts
        included; the owned velocity gradient [1/s]; the geometry mode's
        weights ``sums``: the pressure enters scaled, a pair term pair-scaled)."""
        raise NotImplementedError

    def switch_rate(self, p: Particles, sound: np.ndarray, grad_u: np.ndarray) -> np.ndarray | None:
        """d(alpha)/dt of the owned particles [1/s] (None: the scheme has no
        per-particle viscosity coefficient)."""
        return None

    # -- the step ----------------------------------------------------------------
    def rates(self, p: Particles, dt: float, start: np.ndarray | None) -> tuple:
        """(du/dt, drho/dt, de/dt, d(alpha)/dt) of the owned particles at the
        state ``p`` (ghosts current), and the stress step over ``dt`` [s]
        from ``start`` (Scheme.update_stress) into p.S. Collective."""
        mgr, prm, mode = self.manager, self.params, self.geometry
        sums = mode.pair_sums(p)  # axisymmetric: G15's per-radian masses and 1 / r
        p = mode.planar(p)  # axisymmetric: the section's masses m / r (the damage's areas)
        m, rho, vol = sums.m, p.rho, sums.vol
        pressure, sound = self.eos.pressure(rho, p.e, p.mat)  # ghosts too: rho and e are current there
        with event("SPH pair geometry"):
            g = op.PairGeometry(mgr.pairs, p.x, p.h, prm.dim, 0.0, self.cut, self.smoothing)
        s_now = p.S.copy()
        _, correction, grad_u = self.update_stress(p, g, p.u, vol, dt, start)
        # the stresses damaged particles carry (F1; D's ghosts current after the stress step)
        s_now, pressure = self.damaged_stress(p, s_now), self.damaged_pressure(p, pressure)
        with event("SPH stress divergence"):
            du = g.differences(p.u)
            forces = self.pressure_pairs(p, g, du, pressure, sound, grad_u, sums)
            t = add(forces.t, op.stress_pair_terms(g, sums.scaled(mode.section_stress(s_now)), rho, correction))
            if prm.artificial_stress > 0.0:  # E31
                tension = stress.artificial_stress(s_now, pressure, prm.artificial_stress)
                weight = op.closeness(g, prm.dx, op.ARTIFICIAL_STRESS_EXPONENT)
                t = add(t, op.symmetric_pair_terms(g, sums.scaled(mode.section_stress(tension)), rho, weight))
            de = -0.5 * g.weighted_sum(dot(du, t), m)  # E36 at the pair's mean velocity
            if forces.contact is not None:  # E36 at the contact velocity
                c, f, x_side, d = forces.contact
                t = add(t, c)
                de += g.weighted_sum(0.5 * f * d, m) + g.weighted_sum(f * (x_side - 0.5 * d), m, -1.0)
            accel = op.antisymmetric_sum(g, t, m)
        with event("SPH continuity"):
            drho = op.continuity(g, p.u, rho, vol, du) if forces.drho is None else forces.drho
        hoop = mode.hoop_rates(p, pressure, s_now, grad_u)  # None but axisymmetric: G1, G16, G3
        if hoop is not None:
            accel, drho, de = accel + hoop[0], drho + hoop[1], de + hoop[2]
        return accel, drho, de, self.switch_rate(p, sound, grad_u)

    def advance_state(self, p: Particles, base: dict[str, np.ndarray], rates: tuple, dt: float) -> list[str]:
        """The owned u, rho, e, alpha = ``base``'s + ``dt`` [s] times ``rates``
        (of :meth:`rates`), h from rho (E13); returns the fields set (u, rho,
        e, h, and alpha when it evolves), whose ghosts the step updates with
        the positions'."""
        n = p.n_owned
        accel, drho, de, dalpha = rates
        p.u[:n] = base["u"][:n] + dt * accel
        p.rho[:n] = base["rho"][:n] + dt * drho
        p.e[:n] = base["e"][:n] + dt * de
        if dalpha is not None:
            p.alpha[:n] = base["alpha"][:n] + dt * dalpha
        p.h[:n] = self.geometry.smoothing_length(p, self.params.dx)  # E13 (at the positions before the move)
        return ["u", "rho", "e", "h"] + ([] if dalpha is None else ["alpha"])

    def step(self, p: Particles, dt: float) -> StepInfo:
        """Advance ``p`` in place from t - dt to t by the midpoint rule. Collective."""
        mgr, n = self.manager, p.n_owned
        base = {k: p.arrays[k].copy() for k in ("x", "u", "rho", "e", "alpha", "S", *PLASTIC_FIELDS, *DAMAGE_FIELDS)}
        self.cut.room = CUT_STEPS * dt * np.sqrt(sum_of_squares(p.u))  # the cut's room, particle by particle
        # Predictor: half a step with the rates at y^n (one ghost update of the
        # stage's fields: nothing between reads a ghost).
        changed = self.advance_state(p, base, self.rates(p, 0.5 * dt, None), 0.5 * dt)
        p.x[:n] = base["x"][:n] + 0.5 * dt * base["u"][:n]
        mgr.update_ghosts(p, [*changed, "x"])
        # Corrector: the whole step with the rates at y* (the pair list holds
        # at x*: the step's reach), x moved at u*.
        u_mid = p.u[:n].copy()
        for name in (*PLASTIC_FIELDS, *DAMAGE_FIELDS):  # the corrector's return and damage start from y^n's
            p.arrays[name][:n] = base[name][:n]
        rates = self.rates(p, dt, base["S"][:n])
        changed = self.advance_state(p, base, rates, dt)
        p.x[:n] = base["x"][:n] + dt * u_mid
        state = (p.rho[:n].copy(), p.e[:n].copy(), p.mat[:n].copy())
        pressure, sound = self.eos.pressure(*state)
        self.kept_sound = (*state, sound)  # E37's next step reads the sound speed again (max_dt)
        p.P[:n] = self.damaged_pressure(p, pressure)
        mgr.update_ghosts(p, [*changed, "x", "P"])
        return StepInfo(0, 0, 0.0)
