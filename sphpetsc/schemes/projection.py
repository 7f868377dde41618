"""One time step of the three-step SPH-projection scheme (E16-E23).

The particle arrays hold owned particles then ghosts; at entry the ghosts of
x, u, rho, h, S, m, rho0, h0 and mat are current, and so they are on return.
Choices the method leaves open (see docs/METHOD.md):
- free surface: particles whose position divergence (operators.position_divergence
  at x~) is below ``free_surface_threshold`` (with ``free_surface_test =
  "truncated_support"`` and whose kernel sum is below one) and that are not compressed get
  Dirichlet rows P = 0 (sphpetsc.schemes.surface: :func:`free_surface`), or with
  ``surface_pressure = "traction_free"`` P = S_nn, so that the solid's
  surface carries no normal stress (:func:`surface_pressure`; E32's rows:
  :func:`surface_extrapolation`);
- density after the step: rho~ corrected by the projection with the PPE's own
  operator, rho^{n+1} = rho~ / (1 - dt^2 L_E12(P)); where a PPE row holds and
  rho~ = rho0 (1 + delta) this is rho0 (1 + delta) / (1 + r delta) with the
  relaxation r (rho0 to the solver tolerance for r = 1), positive for any
  compression; free-surface (P = 0) particles are set to rho0;
- the kernel: the cubic spline (E7) or a Wendland function (``kernel``), and
  the stress rate's velocity gradient with the kernel-gradient correction
  (``gradient_correction``, operators.gradient_correction) or without
  (the difference form of step 2, docs/METHOD.md);
- particle shifting after the step (``shifting``, sphpetsc.schemes.shifting), off by default;
- Monaghan's artificial stress in the stress step (``artificial_stress``, E31), off by default;
- damage (a material's ``damage``, sphpetsc.materials.damage, F1): E17 with
  (1 - D) S, and the PPE's P with its tension scaled by (1 - D) before E21
  (and the density after the step) use it;
- density invariance after the step (``density_invariance``, E29-E30,
  :meth:`ProjectionScheme.restore_positions`), off by default;
- S_zz in the yield function: optional (``szz_in_yield``), off as in E5;
- the pair coefficient of E21: the PPE's density average 4 / (rho_a + rho_b)^2
  (``pressure_gradient = "consistent"``, the default) or E21's
  1/rho_a^2 + 1/rho_b^2 (``"symmetric"``); equal for equal densities;
- h_ab = (h_a + h_b) / 2, h_a = h0_a (rho0_a / rho_a)^(1/dim) (E13);
- projection relaxation: the PPE removes the share ``relaxation`` (default 0.5)
  of the density error per step (E20's right-hand side times it); 1 is E20 as
  written, which let a local overshoot grow step by step into a kick;
- the geometry (``geometry``, docs/GEOMETRY.md): axisymmetric, the sums
  over the section with the masses m / r and the hoop terms G10-G14;
- the constraint: rho^{n+1} = rho0 (E20, ``projection = "incompressible"``)
  or, with a :class:`~sphpetsc.materials.pressure_density.PressureDensity` relation
  (``"compressible"``), the materials' P(rho) linearised in eta = 1 - rho0/rho
  about rho~ (E26): the PPE gains a diagonal term (E27), the density after the
  step is the relation's rho0 / (1 - P/K) (linear) to the solver tolerance,
  and the next step's rho~ carries that compression; no relaxation.

:class:`ProjectionScheme` also gives what it reads from the case (its
relation, :func:`pressure_density`; what it asks of the materials).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
from mpi4py import MPI

from sphpetsc.core import operators as op
from sphpetsc.schemes import shifting
from sphpetsc.core import stress
from sphpetsc.errors import SimulationError, fail
from sphpetsc.parallel.manager import ParticleManager
from sphpetsc.core.particles import Particles, largest_norm
from sphpetsc.solvers.ppe import PressureSolver, density_invariance_solver
from sphpetsc.materials.pressure_density import RELATIONS, PressureDensity
from sphpetsc.profiling import event
from sphpetsc.materials.damage import ByMaterial
from sphpetsc.materials.strength import StrengthModel
from sphpetsc.materials.thermal import Thermal
from sphpetsc.schemes.base import SCHEMES, Scheme, StepInfo, StepParams
from sphpetsc.schemes.surface import free_surface, surface_extrapolation, surface_pressure
from sphpetsc.schemes.shock_viscosity import monaghan_pi
from sphpetsc.settings import Setting, declare, dimension

#: the values of ``numerics.projection`` (the first is the default)
PROJECTIONS: tuple[str, ...] = ("incompressible", "compressible")
#: the compressible projection's default (alpha, beta) of E38 (docs/METHOD.md 5.5:
#: with it every planar check is on the material's Hugoniot within 5 % and
#: the paper-resolution projectile stays whole, docs/PARTICLE_ORDER.md)
COMPRESSIBLE_SHOCK_VISCOSITY: tuple[float, float] = (1.0, 1.5)
#: the values of ``numerics.surface_pressure`` (the first is the default; :func:`surface_pressure`)
SURFACE_PRESSURES: tuple[str, ...] = ("zero", "traction_free")
#: the values of ``numerics.free_surface_test`` (the first is the default; :func:`free_surface`)
FREE_SURFACE_TESTS: tuple[str, ...] = ("divergence", "truncated_support")
#: the values of ``numerics.free_surface_condition`` (the first is the default)
FREE_SURFACE_CONDITIONS: tuple[str, ...] = ("dirichlet", "extrapolated")


def _below_dim(threshold: float, values) -> str | None:
    dim = dimension(values)
    if not threshold < dim:
        return (f"must be in (0, {dim}) for dim = {dim} (got {threshold!r}); dim - 0.1 (the default: 1.9 in 2D, "
                f"2.9 in 3D) holds the two outer particle layers at P = 0")
    return None


def _compressible(values: Mapping[str, Any]) -> bool:
    """Whether the numerics' values choose the compressible projection."""
    return values["projection"] == "compressible"


def _viscosity_of_compressible(coefficients: tuple[float, float], values) -> str | None:
    if any(c < 0.0 for c in coefficients):
        return f"alpha and beta must be >= 0 (got {list(coefficients)}); give e.g. [1.0, 2.0], or [0, 0] for none"
    if not _compressible(values) and any(coefficients):
        return ("applies to the compressible projection only (the incompressible one has no sound speed); "
                "remove it or set numerics.projection = 'compressible'")
    return None


def _relaxation_of_constraint(relax: float, values) -> str | None:
    if _compressible(values) and relax != 1.0:
        return (f"applies to the incompressible projection only (got {relax!r} with numerics.projection = "
                f"'compressible', whose PPE follows the materials' pressure-density relation); remove it or give 1")
    return None


_PROJECTION = ("projection",)
declare(
    "numerics",
    Setting("projection", "choice", "the PPE's constraint: rho = rho0 (E20) or the materials' P(rho) (E27)",
            default="incompressible", choices=PROJECTIONS, used_by=_PROJECTION),
    Setting("projection_relaxation", "float", "the share of the density error E20 removes per step (1 with "
            "the compressible projection, its only value)", default=0.5, low=0.0, high=1.0, low_open=True,
            example="0.5", used_by=_PROJECTION, check=_relaxation_of_constraint,
            default_from=lambda v: 1.0 if _compressible(v) else 0.5),
    Setting("pressure_density", "choice", "the compressible projection's P(rho): 'hugoniot' the material's "
            "U_s = c0 + s u_p Hugoniot on compression (E25), 'linear' P = rho0 c0^2 eta (E24)",
            default="hugoniot", choices=RELATIONS, used_by=_PROJECTION),
    Setting("pressure_gradient", "choice", "E21's pair coefficient ('consistent' matches the PPE's weights)",
            default="consistent", choices=op.PRESSURE_GRADIENTS, used_by=_PROJECTION),
    Setting("free_surface_threshold", "float", "the position divergence below which a particle is a free "
            "surface one (div r of a lattice's outer two layers: 1.23, 1.80 in 2D, 1.99, 2.81 in 3D; the bulk's "
            "2.01, 3.03)", default=1.9, low=0.0, low_open=True, example="1.9", used_by=_PROJECTION,
            check=_below_dim, default_from=lambda v: dimension(v) - 0.1, group="method"),
    Setting("free_surface_test", "choice", "'divergence' marks div r < free_surface_threshold; "
            "'truncated_support' also asks for a kernel sum below one (crowded particles are not surface ones)",
            default="divergence", choices=FREE_SURFACE_TESTS, used_by=_PROJECTION, group="method"),
    Setting("free_surface_condition", "choice", "the surface rows: 'dirichlet' at the surface pressure, "
            "'extrapolated' unknowns whose missing neighbours carry the extrapolated pressure (E32)",
            default="dirichlet", choices=FREE_SURFACE_CONDITIONS, used_by=_PROJECTION, group="method"),
    Setting("surface_pressure", "choice", "the free surface's Dirichlet pressure: 'zero' (the method's) or "
            "'traction_free' P = S_nn", default="zero", choices=SURFACE_PRESSURES, used_by=_PROJECTION, group="method"),
    Setting("shock_viscosity", "vector", "alpha and beta of Monaghan's viscosity (E38) added to the compressible "
            "projection's provisional acceleration, a dissipation that acts only where particles close in "
            "(default [1.0, 1.5] with the compressible projection, [0, 0] with the incompressible one)",
            default=(0.0, 0.0), length=2, example="[1.0, 1.5]", used_by=_PROJECTION,
            check=_viscosity_of_compressible, group="method",
            default_from=lambda v: COMPRESSIBLE_SHOCK_VISCOSITY if _compressible(v) else (0.0, 0.0)),
    Setting("density_invariance", "float", "the share beta of the kernel sum's excess removed per step by "
            "moving positions (E29-E30; 0: off)", default=0.0, low=0.0, high=1.0, example="0.1",
            used_by=_PROJECTION, group="method"),
)


# Each end of a pair moves by dt |u~~| on the way to x~ (E19); the bound of
# that move takes 1.1 times the fastest |u~| (E16), allowing for E17's change.
REACH_OVER_SPEED_DT = 2.2


def step_reach(u1: np.ndarray, dt: float) -> float:
    """How much closer [m] two of these particles can come on the way to x~
    in a step of ``dt`` [s] from the velocities ``u1`` = u~ [m/s] (E16, E19),
    with the allowance for E17 (checked in the step)."""
    return REACH_OVER_SPEED_DT * dt * largest_norm(u1)


def field_carry(manager: ParticleManager, g: op.PairGeometry, vol: np.ndarray, m: np.ndarray,
                dr: np.ndarray, carry: str) -> Callable[[np.ndarray], np.ndarray]:
    """The increment of the fields the shifts ``dr`` [m] (n_owned, 2) carry,
    over the pairs of ``g``: shifting.taylor_carry or, for ``carry`` =
    "conservative", shifting.conservative_carry of the corrected shifts
    C_a dr_a, whose ghosts it updates. Collective."""
    n = g.n
    correction = op.gradient_correction(g, vol)
    if carry != "conservative":
        return shifting.taylor_carry(g, vol, dr, correction)
    s = np.zeros((len(vol), g.dim))
    s[:n] = np.einsum("akj,aj->ak", correction, dr)  # C_a dr_a
    manager.update_arrays([s], n)
    return shifting.conservative_carry(g, vol, m, s)


def relaxed_source(relaxation: float, m: np.ndarray, rho1: np.ndarray, rho0: np.ndarray, dt: float) -> np.ndarray:
    """E20's right-hand side [Pa], row a times -m_a, of particles of mass ``m``
    [kg/m], provisional density ``rho1`` = rho~ and reference density ``rho0``
    [kg/m^3] in a step of ``dt`` [s], times the projection ``relaxation``."""
    return relaxation * m * (rho1 - rho0) / (rho0 * dt * dt)


def pressure_density(case) -> PressureDensity | None:
    """The materials' pressure-density relation of a compressible projection
    (``numerics.pressure_density``, :data:`RELATIONS`), None for the
    incompressible one."""
    num = case.numerics
    if num.projection == "incompressible":
        return None
    return RELATIONS.get(num.pressure_density).from_materials(case.materials)


@SCHEMES.register
class ProjectionScheme(Scheme):
    """The SPH-projection step on the particles of a :class:`ParticleManager`.

    ``mu`` and ``y0`` are per-material tables [Pa] indexed by material id;
    ``relation`` the materials' pressure-density relation of the compressible
    projection (None: the incompressible one, E20).
    """

    name = "projection"

    # -- what the case gives the scheme ------------------------------------------
    @classmethod
    def case_arguments(cls, case) -> dict[str, Any]:
        """The relation of the compressible projection (:func:`pressure_density`)."""
        return {"relation": pressure_density(case)}

    @classmethod
    def check_materials(cls, numerics, materials_by_body: Mapping[str, Any]) -> None:
        """The compressible projection's relation needs every material's
        sound speed c0 > 0; the incompressible projection needs nothing.
        An optional setting the geometry mode does not provide is refused."""
        for name in numerics.mode.projection_refuses:
            if getattr(numerics, name):
                raise fail(f"numerics.{name}", f"is not available with the projection in geometry = "
                           f"{numerics.mode.name!r} (got {getattr(numerics, name)!r}); remove it or give 0")
        if numerics.projection == "incompressible":
            return
        relation = RELATIONS.get(numerics.pressure_density)
        for mat in materials_by_body.values():
            relation.check_material(mat, f"numerics.projection = {numerics.projection!r}",
                                    "use projection = 'incompressible'")

    # -- the scheme ----------------------------------------------------------------
    def __init__(self, comm, manager: ParticleManager, mu: np.ndarray, y0: np.ndarray,
                 params: StepParams, relation: PressureDensity | None = None,
                 strength: StrengthModel | None = None, thermal: Thermal | None = None,
                 damage: ByMaterial | None = None) -> None:
        super().__init__(comm, manager, mu, y0, params, strength, thermal, damage)
        self.relation = relation
        self.ppe = PressureSolver(comm)
        # E29-E30's second solve, with its own options prefix (dinv_): made only when it is on
        self.invariance_solver = density_invariance_solver(comm) if params.density_invariance > 0.0 else None
        self.stages = self.stage_sequence()  # the step's, chosen from the settings once

    @property
    def solver_setups(self) -> int:
        """How often the preconditioners of the PPE and of the density
        invariance's solve were set up."""
        return sum(solver.setups for solver in self.solvers)

    @property
    def solvers(self) -> list[PressureSolver]:
        """The scheme's linear solvers: the PPE's, then the density invariance's
        (prefix ``dinv_``) when it is on."""
        return [self.ppe] + ([self.invariance_solver] if self.invariance_solver is not None else [])

    def structure_changed(self, fresh_solver: bool = False) -> None:
        """Call after every ``manager.rebuild``: new support cut and PPE
        sparsity pattern (of the PPE and of the density invariance's solve).
        Their preconditioners are kept for reuse when the rebuild left the
        owned particles as they were, unless ``fresh_solver``."""
        super().structure_changed(fresh_solver)
        m = self.manager
        for solver in self.solvers:
            solver.set_structure(m.pairs, m.petsc_index, m.n_global,
                                 rows_kept=m.rows_kept and not fresh_solver, n_local=m.n_local)

    def stored_energy(self, p: Particles) -> float:
        """The compression's energy [J/m] of the owned particles
        (PressureDensity.stored_energy; 0 for the incompressible projection)."""
        if self.relation is None:
            return 0.0
        n = p.n_owned
        return self.relation.stored_energy(p.m[:n], p.rho[:n], p.rho0[:n], p.mat[:n])

    def reach(self, p: Particles, dt: float) -> float:
        """:func:`step_reach` of the step of ``dt`` [s] from ``p`` (this rank's
        particles, ghosts included): the pair list must hold at x~ too."""
        return step_reach(p.u + np.asarray(self.params.gravity) * dt, dt)

    def shift(self, p: Particles, g: op.PairGeometry, surface: np.ndarray, dt: float) -> None:
        """Particle shifting (sphpetsc.schemes.shifting) after a step of ``dt`` [s] with
        the pair geometry ``g`` at x~: the owned particles move and carry their
        fields, those of the free surface (``surface``) not at all (Fickian) or
        along the surface (delta-plus); ghosts updated. Collective."""
        n = p.n_owned
        c_shear = np.sqrt(self.mu[p.mat[:n]] / p.rho0[:n])
        dr = shifting.shift_vectors(g, p.m / p.rho, p.h, self.params.shifting * p.h[:n] * c_shear * dt, surface,
                                    self.params.shifting_form, self.params.dx)
        self.displace(p, g, dr)

    def restore_positions(self, p: Particles, g: op.PairGeometry, dirichlet: np.ndarray, dt: float) -> None:
        """Density invariance (Hu & Adams 2007, E29-E30; ``density_invariance`` = beta):
        a second PPE with the same operator (E12 at x^{n+1}, pair geometry ``g``)
        and Dirichlet rows, solved by its own solver (``invariance_solver``,
        options prefix ``dinv_``, made when ``density_invariance`` > 0), whose
        source is the kernel sum's excess over the
        lattice's (operators.kernel_sum: the summation density of the
        positions, which sees the pairing mode E14 cannot), and a move of the
        positions, not the velocities, that removes the share beta of it:

            E12(Q)_a = -beta (Gamma_a / Gamma_lattice - 1) / dt^2          (E29)
            dr_a = dt u^(Q)_a   (E21 with Q for P; div dr = -beta excess)   (E30)

        capped like a shift; the fields move with the particles. Collective."""
        mgr, n, prm = self.manager, p.n_owned, self.params
        m, rho = p.m, p.rho
        excess = op.kernel_sum(g, m / rho, p.h) / self.lattice_sum - 1.0
        w = op.laplacian_weights(g, m, rho)
        q = np.zeros(len(rho))
        source = prm.density_invariance * m[:n] * excess / (dt * dt)  # E29's row a times -m_a
        q[:n] = self.invariance_solver.solve(mgr.fold_walls(w, g.pairs), dirichlet, source, np.zeros(n),
                                             g.pairs, g.full_index, near=lambda c: g.r < c * g.hij)
        mgr.update_arrays([q], n)
        dr = dt * op.pressure_velocity(g, q, rho, m, dt, prm.pressure_gradient)
        self.displace(p, g, shifting.capped(dr, p.h))

    def displace(self, p: Particles, g: op.PairGeometry, dr: np.ndarray) -> None:
        """Move the owned particles by ``dr`` [m] (n_owned, 2) with their fields,
        carried as ``shift_carry`` says (:func:`field_carry` over the pairs of
        the geometry ``g`` within each body); ghosts updated. Collective."""
        mgr, n = self.manager, p.n_owned
        mgr.update_ghosts(p, ["eps_p", "w_p"])
        # Within each body: across a contact the fields jump (rho between two
        # materials, u along a sliding contact), and a carry across it mixes them.
        increment = field_carry(mgr, g.within(p.arrays["body"]), p.m / p.rho, p.m, dr, self.params.shift_carry)
        moved = shifting.shifted_fields({k: p.arrays[k] for k in shifting.SHIFTED_FIELDS}, increment, n)
        for name, value in moved.items():
            p.arrays[name][:n] = value
        p.x[:n] += dr
        mgr.update_ghosts(p, ["x", *shifting.SHIFTED_FIELDS])

    def stage_sequence(self) -> tuple[Stage, ...]:
        """The stages of :meth:`step` in the method's order (docs/METHOD.md 3,
        docs/ARCHITECTURE.md's data flow), chosen once from the settings: an
        optional setting's stage is in the sequence or not, and a setting with
        two forms picks one of two stages. Each stage is a function of the
        scheme and the step's :class:`StepState`."""
        prm, scheme = self.params, type(self)
        truncated = prm.free_surface_test == "truncated_support"
        extrapolated = prm.free_surface_condition == "extrapolated"
        stages = (
            (scheme.body_force, True),  # E16: u~
            (scheme.geometry_at_x, True),  # the pairs at x^n
            (scheme.stress_update, True),  # E4-E6 from grad u~ (corrected with gradient_correction)
            (scheme.stress_acceleration, True),  # E17: T
            (scheme.add_artificial_stress, prm.artificial_stress > 0.0),  # E31 added to T
            (scheme.add_shock_viscosity, any(prm.shock_viscosity)),  # E38 added to T (5.5)
            (scheme.velocity_update, True),  # E18: u~~
            (scheme.geometry_at_x_tilde, True),  # E19: the pairs at x~
            (scheme.provisional_density, True),  # E14: rho~
            (scheme.kernel_sums_at_x_tilde, truncated or extrapolated),  # Gamma at x~ (6.5, E32)
            (scheme.surface_by_truncated_support if truncated else scheme.surface_by_divergence, True),  # 4.3
            (scheme.flag_sparse_support, extrapolated),  # 6.9: the Dirichlet rows that stay
            (scheme.exchange_rows, True),  # ghosts of rho~ and the flags
            (scheme.dirichlet_at_sparse_support if extrapolated else scheme.dirichlet_at_surface, True),
            (scheme.ppe_operator, True),  # E12 with rho~
            (scheme.compressible_source if self.relation is not None else scheme.incompressible_source, True),
            (scheme.traction_free_surface, prm.surface_pressure == "traction_free"),  # P_s = S_nn (6.3)
            (scheme.extrapolated_surface_rows, extrapolated),  # E32
            (scheme.solve_ppe, True),  # P
            (scheme.damage_pressure, self.damage is not None),  # F1: the tension damaged particles carry
            (scheme.project, True),  # E21, the density after the step (4.7), E22
            (scheme.positions, True),  # E23
            (scheme.restore_density_invariance, prm.density_invariance > 0.0),  # E29-E30
            (scheme.shift_particles, prm.shifting > 0.0),  # 6.4
            (scheme.smoothing_lengths, True),  # E13
        )
        return tuple(stage for stage, present in stages if present)

    @property
    def stage_names(self) -> list[str]:
        """The names of :meth:`step`'s stages, in order."""
        return [stage.__name__ for stage in self.stages]

    def step(self, p: Particles, dt: float) -> StepInfo:
        """Advance ``p`` in place from t - dt to t: the stages of
        :meth:`stage_sequence` in turn, on one :class:`StepState` (the
        step's fields, with their equations). Collective."""
        section = self.geometry.planar(p)  # axisymmetric: the section's masses m / r at x^n (G1-G4, G10)
        s = StepState(p, dt, p.n_owned, u_n=p.u.copy(), vol=section.m / p.rho, section=section)
        for stage in self.stages:
            stage(self, s)
        return self.step_info(s)

    # The stages, in the method's order. Step 1 (E16).

    def body_force(self, s: StepState) -> None:
        """E16: u~ = u^n + g dt, ghosts included (g is uniform)."""
        s.u_tilde = s.p.u + np.asarray(self.params.gravity) * s.dt

    # Step 2: velocity gradient, Hooke + Jaumann (E4), radial return (E5-E6), E17-E18.

    def geometry_at_x(self, s: StepState) -> None:
        """The pair geometry at x^n: the pairs within the kernel support, with
        a margin for the move to x~ (step_reach of u~; a larger reach is
        checked at x~)."""
        p, prm = s.p, self.params
        with event("SPH pair geometry"):
            s.margin = step_reach(s.u_tilde, s.dt)
            s.at_n = op.PairGeometry(self.manager.pairs, p.x, p.h, prm.dim, s.margin, self.cut, self.smoothing)

    def stress_update(self, s: StepState) -> None:
        """E4-E6 over dt with the velocity gradient of u~ at x^n (corrected with
        ``gradient_correction``: Scheme.update_stress; axisymmetric: over the
        section, S_tt by G4 with the hoop rate u~_r / r); S's ghosts updated."""
        s.rate, s.correction, _ = self.update_stress(s.section, s.at_n, s.u_tilde, s.vol, s.dt)

    def stress_acceleration(self, s: StepState) -> None:
        """E17: T = (1/rho) div S at x^n with rho^n (owned); axisymmetric:
        over the section with G2's hoop terms (G10)."""
        p, mode, q = s.p, self.geometry, s.section
        with event("SPH stress divergence"):
            carried = self.damaged_stress(p, p.S)
            s.accel = op.stress_divergence(s.at_n, mode.section_stress(carried), p.rho, q.m, s.correction)
            hoop = mode.hoop_acceleration(q, carried)  # G2 (None but axisymmetric: G10)
            if hoop is not None:
                s.accel += hoop

    def add_artificial_stress(self, s: StepState) -> None:
        """E31 added to T: Monaghan's artificial stress of the total stress
        with the last step's pressure (``artificial_stress`` = epsilon)."""
        p, prm = s.p, self.params
        with event("SPH stress divergence"):
            self.manager.update_ghosts(p, ["P"])
            tension = self.geometry.section_stress(stress.artificial_stress(p.S, p.P, prm.artificial_stress))
            s.accel += op.artificial_stress_acceleration(s.at_n, tension, p.rho, s.section.m, prm.dx)

    def add_shock_viscosity(self, s: StepState) -> None:
        """E38 added to T (docs/METHOD.md 5.5): -sum_b m_b Pi_ab grad_a W_ab
        at x^n with u~, Monaghan's viscosity of ``shock_viscosity`` = (alpha,
        beta) and each material's bulk sound speed c0 = sqrt(K / rho0) of
        the pressure-density relation."""
        p, (alpha, beta) = s.p, self.params.shock_viscosity
        g = s.at_n
        with event("SPH stress divergence"):
            sound = np.sqrt(self.relation.bulk[p.mat] / p.rho0)
            pi = monaghan_pi(g, g.differences(s.u_tilde), sound, p.rho, alpha, beta)
            s.accel += op.antisymmetric_sum(g, [-pi * c for c in g.gc], s.section.m)

    def velocity_update(self, s: StepState) -> None:
        """E18: u~~ = u~ + T dt; ghosts updated (wall images: E45)."""
        with event("SPH stress divergence"):
            s.u_tilde2 = s.u_tilde.copy()
            s.u_tilde2[: s.n] += s.dt * s.accel
        self.manager.update_velocity(s.u_tilde2, s.n, np.asarray(self.params.gravity) * s.dt)

    # Step 3: provisional density (E14 with u~~ at x~), PPE (E20), projection (E21-E22), E23.

    def geometry_at_x_tilde(self, s: StepState) -> None:
        """E19: the pair geometry at x~ = x^n + u~~ dt (r_ab moved by
        dt (u~~_a - u~~_b), h unchanged); the one at x^n taken wider first if
        u~~ outran its margin. Notes whether the pair list may miss pairs at
        x~ (the step then stops: :meth:`step_info`)."""
        p, prm, mgr = s.p, self.params, self.manager
        with event("SPH pair geometry"):
            reach = 2.0 * s.dt * largest_norm(s.u_tilde2)  # the largest change of a pair distance
            s.short = not mgr.holds(reach)
            if reach > s.margin:  # the margin was too small: take a wider one
                s.at_n = op.PairGeometry(mgr.pairs, p.x, p.h, prm.dim, 1.01 * reach, self.cut, self.smoothing)
            s.du_tilde2 = s.at_n.differences(s.u_tilde2)
            s.at_tilde = s.at_n.moved(s.du_tilde2, s.dt)
            # the section at x~ (axisymmetric: its masses m / r~; the particles themselves elsewhere)
            s.section_tilde = self.geometry.planar(p, s.u_tilde2, s.dt)
            s.vol_tilde = s.section_tilde.m / p.rho

    def provisional_density(self, s: StepState) -> None:
        """E14 with u~~ at x~: rho~ = rho^n + dt drho/dt (owned; ghosts in
        :meth:`exchange_rows`), with G1's hoop rate -rho u_r / r at x~
        (axisymmetric: G11)."""
        p, q, n = s.p, s.section_tilde, s.n
        with event("SPH continuity"):
            rate = op.continuity(s.at_tilde, s.u_tilde2, p.rho, s.vol_tilde, s.du_tilde2)
            hoop = self.geometry.hoop_strain_rate(q.x[:n], s.u_tilde2, q.h)  # None but axisymmetric
            if hoop is not None:
                rate -= p.rho[:n] * hoop
            s.rho_tilde = p.rho.copy()
            s.rho_tilde[:n] += s.dt * rate

    def kernel_sums_at_x_tilde(self, s: StepState) -> None:
        """Gamma_a at x~ (operators.kernel_sum): the truncated-support test's
        (6.5) and E32's depths (6.9)."""
        with event("SPH continuity"):
            s.kernel_sums = op.kernel_sum(s.at_tilde, s.vol_tilde, s.p.h)

    def surface_by_divergence(self, s: StepState) -> None:
        """4.3: the free-surface rows at x~ by the position divergence
        (:func:`free_surface`): flag 1 (owned)."""
        self.mark_free_surface(s, None)

    def surface_by_truncated_support(self, s: StepState) -> None:
        """6.5 (``free_surface_test = "truncated_support"``): 4.3's rows whose
        kernel sum is also below one."""
        self.mark_free_surface(s, s.kernel_sums)

    def mark_free_surface(self, s: StepState, kernel_sums: np.ndarray | None) -> None:
        """div r at x~ and the free-surface flags (owned) of :func:`free_surface`
        with ``kernel_sums`` (None: the divergence test)."""
        p, prm = s.p, self.params
        with event("SPH continuity"):
            s.divr = op.position_divergence(s.at_tilde, s.vol_tilde)
            s.free = np.zeros(len(p.rho), dtype=float)
            s.free[: s.n] = free_surface(s.at_tilde, s.vol_tilde, s.rho_tilde, p.rho0, prm.free_surface_threshold,
                                         prm.dim, kernel_sums, s.divr)

    def flag_sparse_support(self, s: StepState) -> None:
        """6.9 (``free_surface_condition = "extrapolated"``): flag 2 on the
        rows of a sparse support (operators.sparse_support), the only ones
        that stay Dirichlet rows."""
        with event("SPH continuity"):
            s.free[: s.n] += op.sparse_support(s.divr, self.params.dim)

    def exchange_rows(self, s: StepState) -> None:
        """Ghosts of rho~ and the flags; the free-surface rows (flag 1 or 2)."""
        self.manager.update_arrays([s.rho_tilde, s.free], s.n)
        s.surface = s.free > 0.5

    def dirichlet_at_surface(self, s: StepState) -> None:
        """4.3: the PPE's Dirichlet rows are the free-surface rows."""
        s.dirichlet = s.surface

    def dirichlet_at_sparse_support(self, s: StepState) -> None:
        """6.9: the PPE's Dirichlet rows are those flagged 2; the other
        free-surface rows are unknowns with E32's term."""
        s.dirichlet = s.free > 1.5

    def ppe_operator(self, s: StepState) -> None:
        """E12 with rho~ in the weights: w_ab (4.4; axisymmetric: of the
        section's masses at x~, times the pair's mean radius, G12), and
        rho~_a + rho~_b (E12's density average, and E21's). Row a's mass is
        the particle's own m (per radian when axisymmetric)."""
        q = s.section_tilde
        with event("PPE assemble"):
            s.rho_sum = s.at_tilde.sum_ends(s.rho_tilde)
            s.w_section = op.laplacian_weights(s.at_tilde, q.m, s.rho_tilde, rho_sum=s.rho_sum)
            s.w = self.geometry.ppe_weights(s.w_section, s.at_tilde, q)

    def incompressible_source(self, s: StepState) -> None:
        """The PPE's right-hand side for rho^{n+1} = rho0: E20's, row a times
        -m_a (per radian when axisymmetric, G12), with the relaxation (4.6;
        :func:`relaxed_source`); no diagonal term."""
        p, n = s.p, s.n
        s.rhs, s.diagonal = relaxed_source(self.params.relaxation, p.m[:n], s.rho_tilde[:n], p.rho0[:n], s.dt), None

    def compressible_source(self, s: StepState) -> None:
        """The compressible projection's (``projection = "compressible"``, 5):
        the relation's E27 right-hand side and diagonal term at rho~
        (PressureDensity.ppe_terms) of row a's mass m_a (per radian when
        axisymmetric, G12)."""
        p, n = s.p, s.n
        s.rhs, s.diagonal = self.relation.ppe_terms(p.m[:n], s.rho_tilde[:n], p.rho0[:n], p.mat[:n], s.dt)

    def traction_free_surface(self, s: StepState) -> None:
        """6.3 (``surface_pressure = "traction_free"``): the surface rows'
        pressure P_s = S_nn (:func:`surface_pressure`), ghosts included."""
        p = s.p
        s.boundary = np.zeros(len(p.rho), dtype=float)
        s.boundary[: s.n] = surface_pressure(s.at_tilde, s.vol_tilde, p.S)
        self.manager.update_arrays([s.boundary], s.n)

    def extrapolated_surface_rows(self, s: StepState) -> None:
        """E32 on the free-surface rows that are not Dirichlet rows: D_a on the
        diagonal, D_a P_s on the right-hand side (P = P_s on the Dirichlet rows);
        D_a of the section's weights, times the row's radius (axisymmetric: G14)."""
        n = s.n
        with event("PPE assemble"):
            term = surface_extrapolation(s.at_tilde, s.w_section, s.kernel_sums / self.lattice_sum, s.p.h)
            radius = self.geometry.ppe_row_radius(s.section_tilde)  # None but axisymmetric
            if radius is not None:
                term *= radius
            term[~s.surface[:n] | s.dirichlet[:n]] = 0.0
            s.diagonal = term if s.diagonal is None else s.diagonal + term
            if s.boundary is not None:
                s.rhs = s.rhs + term * s.boundary[:n]

    def solve_ppe(self, s: StepState) -> None:
        """The PPE as assembled (E20 or E27, Dirichlet rows at P_s) with the
        wall images' share of the right-hand side -> P (owned); ghosts updated."""
        p, mgr, g, n = s.p, self.manager, s.at_tilde, s.n
        # A wall image's pressure: its source's unknown and the hydrostatic offset (sphpetsc.core.walls).
        rhs = s.rhs + mgr.wall_pressure_rhs(s.w, g.pairs, p.x, p.rho)
        p.P[:n] = self.ppe.solve(mgr.fold_walls(s.w, g.pairs), s.dirichlet, rhs, p.P[:n], g.pairs, g.full_index,
                                 near=lambda c: g.r < c * g.hij,  # the preconditioner's near operator
                                 diagonal=s.diagonal, boundary=s.boundary)
        s.iterations = self.ppe.iterations
        mgr.update_ghosts(p, ["P"])

    def damage_pressure(self, s: StepState) -> None:
        """F1 (a material with damage): the PPE's P with its tension scaled by
        (1 - D), ghosts included (D and P are current there), so that E21 and
        the density after the step both use the pressure a damaged particle
        carries."""
        s.p.P[:] = self.damaged_pressure(s.p, s.p.P)

    def project(self, s: StepState) -> None:
        """E21: u^ (axisymmetric: over the section at x~, G13); the density
        after the step (4.7, with the PPE's operator; axisymmetric: G13's);
        E22: u = u~~ + u^; ghosts of u and rho updated."""
        p, n, dt, g, dirichlet = s.p, s.n, s.dt, s.at_tilde, s.dirichlet
        with event("SPH pressure velocity"):
            p_ends = g.ends(p.P)  # for E21 and the density update
            s.u_hat = op.pressure_velocity(g, p.P, s.rho_tilde, s.section_tilde.m, dt, self.params.pressure_gradient,
                                           rho_sum=s.rho_sum, p_ends=p_ends)  # E21
            # Density after the step: rho~ with the divergence the projection made,
            # dt div(u^) = -dt^2 div((1/rho~) grad P) with the PPE's E12 operator, as
            # rho = rho~ / (1 + dt div u^): where the PPE row holds, rho0 (1 + delta) /
            # (1 + r delta) for the relaxation r (rho0 to the solver tolerance for r = 1),
            # and positive for any compression (rho~ (1 - dt div u^)
            # left rho0 (1 - delta^2) and went negative beyond delta = 1); the
            # compressible relation's density where P != 0 (E28);
            # on the free surface (P = 0) rho = rho0, which both constraints give there.
            p.rho[:n] = s.rho_tilde[:n] / (1.0 - dt * dt * op.weighted_laplacian(g, s.w, p.P, p.m, a_ends=p_ends))
            p.rho[:n][dirichlet[:n]] = p.rho0[:n][dirichlet[:n]]  # (also with the traction-free surface's P = S_nn)
        p.u[:n] = s.u_tilde2[:n] + s.u_hat  # E22
        self.manager.update_ghosts(p, ["u", "rho"])

    def positions(self, s: StepState) -> None:
        """E23: x^{n+1} = x^n + (dt/2) (u^n + u^{n+1}), on owned particles and
        ghosts alike (bitwise-equal copies)."""
        s.p.x += 0.5 * s.dt * (s.p.u + s.u_n)

    def restore_density_invariance(self, s: StepState) -> None:
        """E29-E30 (``density_invariance``): :meth:`restore_positions` with the
        pair geometry at x^{n+1} (the one at x^n moved by the step's
        displacement) and the free-surface rows as Dirichlet rows."""
        p, at_n = s.p, s.at_n
        with event("SPH density invariance"):
            self.restore_positions(p, at_n.moved(at_n.differences(0.5 * (p.u + s.u_n)), s.dt), s.surface, s.dt)

    def shift_particles(self, s: StepState) -> None:
        """6.4 (``shifting``): :meth:`shift` with the pair geometry at x~."""
        with event("SPH shifting"):
            self.shift(s.p, s.at_tilde, s.surface[: s.n], s.dt)

    def smoothing_lengths(self, s: StepState) -> None:
        """E13: h = h0 (rho0 / rho)^(1/dim) (axisymmetric: of the section's
        area), on owned particles and ghosts alike."""
        p = s.p
        p.h[:] = self.geometry.smoothing_length(p, self.params.dx, len(p.h))

    def step_info(self, s: StepState) -> StepInfo:
        """What the step reports (the free-surface rows counted over the
        ranks); SimulationError if the pair list may have missed pairs at x~.
        Collective."""
        counts = np.array([np.count_nonzero(s.surface[: s.n]), s.short], dtype=np.int64)
        self.comm.Allreduce(MPI.IN_PLACE, counts, op=MPI.SUM)
        if counts[1]:
            raise SimulationError("the step brought particles closer than the pair list allows (its skin "
                                  "plus the reach of a step): decrease numerics.dt or increase "
                                  "numerics.skin_over_dx")
        return StepInfo(s.iterations, int(counts[0]), float(np.max(np.abs(s.rate), initial=0.0)))


@dataclass(eq=False)
class StepState:
    """The fields of one :meth:`ProjectionScheme.step`, which its stages pass
    on (docs/METHOD.md 3). Arrays are of the owned particles then the ghosts
    unless marked (owned); a stage's results are None until it has run.

    - ``p``, ``dt``, ``n``: the particles (changed in place), the step [s],
      the owned count.
    - ``u_n``: u^n [m/s], the velocity at the start of the step (E23).
    - ``section``: the particles as the pair sums at x^n see them (the
      geometry mode's ``planar``: ``p`` itself but axisymmetric, where the
      masses are m / r); ``vol``: V = m / rho^n [m^2] of its masses, the
      volumes at x^n.
    - ``u_tilde``: u~ = u^n + g dt (E16).
    - ``margin``: how far [m] the pairs of ``at_n`` reach beyond the support
      (step_reach of u~).
    - ``at_n``: the pair geometry at x^n (E4, E17); taken wider at x~ if u~~
      outran the margin.
    - ``rate``: the stress rate (E4) [Pa/s] (owned, 3); ``correction``: the
      kernel-gradient correction (operators.gradient_correction), None
      without ``gradient_correction``.
    - ``accel``: T = (1/rho) div S (E17), with E31's term with artificial
      stress [m/s^2] (owned, 2).
    - ``u_tilde2``: u~~ = u~ + T dt (E18).
    - ``short``: whether the pair list may miss pairs at x~ (the step stops).
    - ``du_tilde2``: u~~_a - u~~_b per pair of ``at_n``; ``at_tilde``: the
      pair geometry at x~ = x^n + u~~ dt (E19), h unchanged;
      ``section_tilde`` and ``vol_tilde``: ``section`` and ``vol`` at x~.
    - ``rho_tilde``: rho~ = rho^n + dt drho/dt with u~~ at x~ (E14).
    - ``kernel_sums``: Gamma at x~ (owned; operators.kernel_sum), for 6.5 and
      E32 (None when neither is on); ``divr``: div r at x~ (owned; 4.3).
    - ``free``: the rows' flags, 1 a free-surface row, 2 one of a sparse
      support (extrapolated surface rows only); ``surface`` and ``dirichlet``:
      the free-surface rows and the PPE's Dirichlet rows (bool).
    - ``rho_sum``: rho~_a + rho~_b per pair of ``at_tilde``; ``w``: the PPE's
      pair weights w_ab (E12 with rho~, 4.4; axisymmetric: G12 of
      ``w_section``, E12's of the section's masses; the same array otherwise).
    - ``rhs``, ``diagonal``: the PPE's right-hand side [Pa] (owned; E20 with
      the relaxation, or E27, and E32's D_a P_s) and diagonal term [-] (E27,
      E32; None: none); ``boundary``: P_s [Pa] on the Dirichlet rows (None:
      0; 6.3).
    - ``iterations``: the PPE solve's; ``u_hat``: u^ (E21) [m/s] (owned, 2).
    """

    p: Particles
    dt: float
    n: int
    u_n: np.ndarray
    vol: np.ndarray
    section: Particles
    u_tilde: np.ndarray | None = None
    margin: float = 0.0
    at_n: op.PairGeometry | None = None
    rate: np.ndarray | None = None
    correction: np.ndarray | None = None
    accel: np.ndarray | None = None
    u_tilde2: np.ndarray | None = None
    short: bool = False
    du_tilde2: list[np.ndarray] | None = None
    at_tilde: op.PairGeometry | None = None
    section_tilde: Particles | None = None
    vol_tilde: np.ndarray | None = None
    rho_tilde: np.ndarray | None = None
    kernel_sums: np.ndarray | None = None
    divr: np.ndarray | None = None
    free: np.ndarray | None = None
    surface: np.ndarray | None = None
    dirichlet: np.ndarray | None = None
    rho_sum: np.ndarray | None = None
    w_section: np.ndarray | None = None
    w: np.ndarray | None = None
    rhs: np.ndarray | None = None
    diagonal: np.ndarray | None = None
    boundary: np.ndarray | None = None
    iterations: int = 0
    u_hat: np.ndarray | None = None


#: a stage of ProjectionScheme.step: a function of the scheme and the step's StepState
Stage = Callable[[ProjectionScheme, StepState], None]
