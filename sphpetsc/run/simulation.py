"""The run loop: set-up from a case, time stepping, output schedule, progress on
rank 0, blow-up detection, and the final metrics."""
from __future__ import annotations

import datetime
import subprocess
import time as wallclock
from pathlib import Path

import numpy as np
from mpi4py import MPI

from sphpetsc import __version__
from sphpetsc.run import checkpoint
from sphpetsc.analysis.clusters import fragment_masses
from sphpetsc.analysis.measures import measure_run, measured_keys
from sphpetsc.analysis.order import ORDER_METRICS, particle_order_history, particle_order_of
from sphpetsc.analysis.probes import pressure_probe_gid
from sphpetsc.setup import lattice as geometry
from sphpetsc.io import snapshots as io
from sphpetsc.core import budget, stress
from sphpetsc.setup.case import Case
from sphpetsc.errors import CaseError, SimulationError
from sphpetsc.parallel.manager import ParticleManager, room_of, room_state
from sphpetsc.core.particles import Particles, largest_norm
from sphpetsc.core.walls import Wall
from sphpetsc.profiling import event
from sphpetsc.schemes import StepInfo, make_scheme
from sphpetsc.schemes.timestep import adaptive_dt


def git_revision() -> str:
    """The source tree's git revision, or 'unknown'."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def initial_particles(comm: MPI.Comm, case: Case) -> Particles:
    """The lattice of every body, split over ranks in contiguous blocks of
    global id (the first rebuild bisects them properly). Collective."""
    lat = geometry.lattice(case)
    n = len(lat["gid"])
    lo, hi = n * comm.rank // comm.size, n * (comm.rank + 1) // comm.size
    return Particles.from_lattice({k: v[lo:hi] for k, v in lat.items()}, case.numerics.mode)


# Columns of probe.csv, one row per step: the projectile-centre pressure, the
# energies (J per m of depth) and the largest particle speed.
PROBE_COLUMNS = ["step", "time_s", "p_center_Pa", "kinetic_J_per_m", "elastic_J_per_m",
                 "plastic_work_J_per_m", "max_speed_m_s"]
# Columns of fragments.csv, one row per fragment of each body at each snapshot
# (analysis.clusters.fragment_masses: clusters linked closer than 2 h0, lone
# particles included; a body's fragments numbered by falling mass).
FRAGMENT_COLUMNS = ["step", "time_s", "body", "fragment", "particles", "mass_kg_per_m"]
#: an explicit run whose stable step (E37) falls below this share of its first
#: is diverging (a speed or a sound speed grown as many times) and stops
STABLE_STEP_COLLAPSE = 1e-4


def study_simulation(comm: MPI.Comm, case_path: str | None, overrides: list[str], prefix: str,
                     restart: Path | None = None) -> "Simulation":
    """A Simulation of a case file, or continued from the checkpoint
    ``restart`` (checkpoint.case_of_run), in a fresh temporary directory,
    with the PPE option defaults applied (code < case [petsc] < command line)
    and checked (``CaseError``): for drivers that time or freeze steps. Call
    after ``petsc_setup.init_petsc``. Collective."""
    import tempfile

    from sphpetsc.solvers import ppe

    case = checkpoint.case_of_run(case_path, restart, overrides)
    ppe.apply_options(comm, case.petsc)
    outdir = comm.bcast(tempfile.mkdtemp(prefix=prefix) if comm.rank == 0 else None)
    return Simulation(comm, case, outdir, restart=restart)


def run_walls(case: Case) -> tuple[Wall, ...]:
    """The rigid walls of a run: the geometry mode's mirrors (the axis of an
    axisymmetric case, first) and the case's."""
    return tuple(Wall(point=point, normal=normal) for point, normal in case.numerics.mode.mirrors()) + case.walls


class Simulation:
    """One run of ``case`` writing to ``outdir``. Collective over ``comm``."""

    def __init__(self, comm: MPI.Comm, case: Case, outdir: Path, vtu: bool = False,
                 command: str = "", restart: Path | None = None) -> None:
        self.comm, self.case, self.outdir = comm, case, Path(outdir)
        num = case.numerics
        self.manager = ParticleManager(comm, skin=num.skin_over_dx * num.dx,
                                       walls=run_walls(case), gravity=num.gravity)
        self.restarted = restart is not None
        if restart is None:
            self.particles = self.manager.rebuild(initial_particles(comm, case))
            state = {"t": 0.0, "step": 0, "last_rate": 0.0, "probe_gid": None}
        else:
            fields, boxes, ranks, state, _ = checkpoint.read_checkpoint(restart)
            if ranks == comm.size:  # the same layout as when it was written: bitwise restart
                self.manager.boxes = boxes
            self.manager.room = room_of(state.get("pair_room", 0.0))  # the written list's room
            self.particles = self.manager.rebuild(checkpoint.share(comm, fields), rebalance=False)
        self.scheme = make_scheme(comm, self.manager, case)
        self.mu, self.y0 = self.scheme.mu, self.scheme.y0  # per material [Pa]
        if restart is None:
            self.scheme.initialise(self.particles)
        self.meta = {"case": case.to_dict(), "ranks": comm.size, "version": __version__,
                     "git_revision": git_revision(), "command": command}
        self.writer = io.SnapshotWriter(comm, self.outdir, self.meta, vtu=vtu)
        self.t, self.step_count, self.last_rate = state["t"], state["step"], state["last_rate"]
        self.probe_gid = state["probe_gid"] if state["probe_gid"] is not None else self._probe_gid()
        self.ppe_iterations: list[int] = []
        self.dt_range = [float("inf"), 0.0]  # [s] the smallest and largest step next_dt gave (before landings)
        self.first_stable_dt = float("inf")  # [s] the scheme's first stable step of this process's run (E37)
        self.order_rows: list[list] = []  # rank 0: [t, share below dx/2, closest pair / dx] per snapshot
        self.fragment_table: io.ProbeWriter | None = None  # fragments.csv while run() writes it
        # Kinetic + elastic energy + plastic work at t = 0 [J/m]: can only fall (E/E0 <= 1).
        energy0 = state.get("energy0")
        self.energy0 = self.total_energy() if energy0 is None else energy0

    def over_start(self, energy: float) -> float | None:
        """``energy`` [J/m] over E(0); None when the run started without energy (bodies at rest)."""
        return float(energy / self.energy0) if self.energy0 > 0 else None

    def total_energy(self) -> float:
        """Kinetic + elastic energy + plastic work [J/m]. Collective."""
        return self.energies()["total_energy"]

    def _probe_gid(self) -> int:
        case, p = self.case, self.particles
        name = case.measure.projectile if case.measure else None
        if name is None:
            return -1
        bid = case.body_id(name)
        centre = case.bodies[bid].centre
        n = p.n_owned
        return pressure_probe_gid(p.x[:n], p.body[:n], centre, bid, p.gid[:n], self.comm)

    # -- output ---------------------------------------------------------------
    def fields(self) -> dict[str, np.ndarray]:
        """Owned-particle fields of a snapshot (and the scheme's own: an
        explicit scheme's internal energy; a state-dependent strength model's
        temperature, plastic work and plastic strain rate)."""
        p, n = self.particles, self.particles.n_owned
        out = {k: p.arrays[k][:n] for k in ("gid", "x", "u", "P", "S", "eps_p", "rho", "mat", "body", "h", "m",
                                            "D", "flaws")}
        out["von_mises"] = stress.von_mises(out["S"], self.case.numerics.szz_in_yield)
        return {**out, **self.scheme.output_fields(p), **self.scheme.strength_fields(p)}

    def snapshot(self) -> Path:
        """Write the owned particles' fields at the current time (XDMF + HDF5);
        returns the snapshot's path. Collective."""
        with event("SPH output"):
            return self.writer.write(self.step_count, self.t, self.fields())

    def output(self) -> None:
        """A snapshot, and on rank 0 its fragments (the rows of
        fragments.csv while :meth:`run` writes it) and its particle order
        (clumping, order.particle_order of the gathered fields) kept for
        metrics.json and printed on one line. Collective."""
        snap = self.snapshot()
        if self.comm.rank:
            return
        if self.fragment_table is not None:
            whole, num = self.writer.last_fields, self.case.numerics
            for row in fragment_masses(whole["x"], whole["body"], whole["m"], 2.0 * num.h_over_dx * num.dx):
                self.fragment_table.write(self.step_count, self.t, *row)
        order = particle_order_of(self.writer.last_fields, self.meta["case"])
        share, closest = (order[k] for k in ORDER_METRICS)
        self.order_rows.append([self.t, share, closest])
        if share is not None:
            print(f"snapshot {snap.name}  t {self.t:.4e} s  nearest neighbour < dx/2: {100 * share:.1f} % "
                  f"of the counted particles  closest pair {closest:.3f} dx", flush=True)

    def write_checkpoint(self) -> Path:
        """Rebuild the layout (so a restart rebuilds the same one) with a fresh
        PPE solver (as a restart starts), then checkpoint."""
        self.relayout(self.particles, fresh_solver=True)
        state = {"t": self.t, "step": self.step_count, "last_rate": self.last_rate,
                 "probe_gid": self.probe_gid, "energy0": self.energy0, "pair_room": room_state(self.manager.room)}
        return checkpoint.write_checkpoint(self.comm, self.outdir, self.particles, self.manager.boxes,
                                           state, self.meta)

    def probe_pressure(self) -> float:
        """The pressure [Pa] of the projectile-centre particle (0 without one). Collective."""
        p, n = self.particles, self.particles.n_owned
        hit = p.gid[:n] == self.probe_gid
        return self.comm.allreduce(float(p.P[:n][hit].sum()), op=MPI.SUM)

    def energies(self) -> dict:
        """Kinetic, elastic energy, plastic work and their total [J/m] and the
        largest particle speed [m/s], global; the elastic energy includes what
        the scheme stores beyond the deviatoric one (Scheme.stored_energy: the
        compressible projection's compression). Collective."""
        p, n = self.particles, self.particles.n_owned
        mat = p.mat[:n]
        out = budget.totals(self.comm, p.m[:n], p.u[:n], p.rho[:n],
                            (p.S[:n], p.eps_p[:n], self.mu[mat], self.y0[mat]), self.scheme.plastic_work(p))
        out["elastic_energy"] += self.comm.allreduce(self.scheme.stored_energy(p), op=MPI.SUM)
        out["max_speed"] = self.comm.allreduce(largest_norm(p.u[:n]), op=MPI.MAX)
        out["total_energy"] = out["kinetic_energy"] + out["elastic_energy"] + out["plastic_work"]
        return out

    def probe_row(self) -> list[float]:
        """One row of probe.csv after the current step (see PROBE_COLUMNS). Collective."""
        e = self.energies()
        return [self.step_count, self.t, self.probe_pressure(), e["kinetic_energy"],
                e["elastic_energy"], e["plastic_work"], e["max_speed"]]

    # -- checks ---------------------------------------------------------------
    def check_health(self) -> None:
        """Stop every rank in the same step on NaN/Inf, a non-positive density or a
        particle outside the domain."""
        p, n = self.particles, self.particles.n_owned
        dom = self.case.domain
        # The usual case by a few reductions (1-D ones: numpy reduces or
        # compares an (n, 2) array along its short axis several times slower):
        # a NaN or Inf anywhere makes its field's sum non-finite (an
        # overflowing sum of finite values only sends the check on to the
        # per-particle test, which finds nothing).
        fields = (p.x[:n], p.u[:n], p.P[:n], p.S[:n], p.rho[:n])
        with np.errstate(over="ignore"):
            total = sum(float(a.sum()) for a in fields)
        healthy = (bool(np.isfinite(total))
                   and bool(p.rho[:n].min(initial=np.inf) > 0)
                   and all(p.x[:n, k].min(initial=np.inf) >= lo and p.x[:n, k].max(initial=-np.inf) < hi
                           for k, (lo, hi) in enumerate(zip(dom.lower, dom.upper))))
        if self.comm.allreduce(healthy, op=MPI.LAND):
            return
        bad = ~(np.isfinite(p.x[:n]).all(1) & np.isfinite(p.u[:n]).all(1) & np.isfinite(p.P[:n])
                & np.isfinite(p.S[:n]).all(1) & np.isfinite(p.rho[:n]) & (p.rho[:n] > 0))
        out = ~bad & ((p.x[:n] < dom.lower).any(1) | (p.x[:n] >= dom.upper).any(1))
        big = np.iinfo(np.int64).max
        local = np.array([p.gid[:n][bad].min(initial=big), p.gid[:n][out].min(initial=big)])
        worst = np.empty_like(local)
        self.comm.Allreduce(local, worst, op=MPI.MIN)
        where = f"at step {self.step_count}, t = {self.t:.6e} s"
        if worst[0] != big:
            raise SimulationError(f"NaN or Inf in the particle fields, or a non-positive density, {where} "
                                  f"(particle gid {worst[0]})")
        if worst[1] != big:
            raise SimulationError(f"particle gid {worst[1]} left the domain "
                                  f"[{list(dom.lower)}, {list(dom.upper)}] {where}")

    # -- stepping -------------------------------------------------------------
    def next_dt(self) -> float:
        """The next time step [s]: the case's fixed dt at the current time
        (``numerics.dt_from``), or the adaptive one (timestep.adaptive_dt);
        at most the scheme's stable step (Scheme.max_dt: E37 for an explicit
        scheme). Collective."""
        num = self.case.numerics
        if not num.adaptive_dt:
            return min(num.dt_at(self.t), self.stable_dt())
        p, n = self.particles, self.particles.n_owned
        mat = p.mat[:n]
        rho0 = np.array([m.rho0 for m in self.case.materials])
        c_shear = np.sqrt(self.mu[mat] / rho0[mat])
        return adaptive_dt(self.comm, p.h[:n], p.u[:n], c_shear, self.y0[mat], self.last_rate,
                           num.cfl, num.dt_max or num.dt * 1e3)

    def stable_dt(self) -> float:
        """The scheme's stable step [s] (Scheme.max_dt, inf without one);
        SimulationError on every rank when it has fallen below
        STABLE_STEP_COLLAPSE of the run's first: the run diverges, and the
        snapshots written so far are its last good output. Collective."""
        stable = self.scheme.max_dt(self.particles)
        if np.isfinite(stable) and np.isinf(self.first_stable_dt):
            self.first_stable_dt = stable
        if stable < STABLE_STEP_COLLAPSE * self.first_stable_dt:
            raise SimulationError(f"the run diverges at step {self.step_count}, t = {self.t:.6e} s: the stable "
                                  f"step (E37) fell to {stable:.3e} s, below {STABLE_STEP_COLLAPSE:g} of the run's "
                                  f"first ({self.first_stable_dt:.3e} s): a particle's speed or sound speed grew as "
                                  f"many times")
        return stable

    def relayout(self, particles: Particles, fresh_solver: bool = False,
                 reach: float | None = None) -> None:
        """Make ``particles`` (owned first; ghosts are rebuilt) the run's state:
        decomposition, ghosts, pair list and PPE pattern (``fresh_solver``: a
        new PPE preconditioner even if the owned particles did not move
        between ranks; ``reach`` [m]: this rank's reach of the coming step,
        :meth:`Scheme.reach`, None keeps the pair list's room). Collective."""
        self.particles = self.manager.rebuild(particles, reach=reach)
        self.scheme.structure_changed(fresh_solver)

    def advance(self, dt: float, t_new: float | None = None) -> StepInfo:
        """One step of ``dt`` [s] (rebuilding the layout first if needed), then the
        health check; ``t_new`` sets the new time exactly (an output time). Collective."""
        with event("SPH checks"):
            reach = self.scheme.reach(self.particles, dt)
            rebuild = self.manager.needs_rebuild(self.particles, reach)
        if rebuild:
            self.relayout(self.particles, reach=reach)
        try:
            info = self.scheme.step(self.particles, dt)
        except SimulationError as exc:  # a failed PPE solve: say where
            raise type(exc)(f"at step {self.step_count + 1}, t = {self.t + dt:.6e} s: {exc}") from None
        self.manager.keep_in_front(self.particles)  # a rigid wall's last line of defence
        self.t = self.t + dt if t_new is None else t_new
        self.step_count += 1
        self.last_rate = info.max_stress_rate
        self.ppe_iterations.append(info.ppe_iterations)
        with event("SPH checks"):
            self.check_health()
        return info

    def output_times(self) -> list[float]:
        """The snapshot times [s]: the case's list, or every ``output.every``,
        and always t_end and the planar shock's ``measure.shock_times``."""
        out, num = self.case.output, self.case.numerics
        if out.times:
            times = list(out.times)
        elif out.every > 0:
            times = list(np.arange(1, int(np.floor(num.t_end / out.every * (1 + 1e-9))) + 1) * out.every)
        else:
            times = []
        if not times or times[-1] < num.t_end * (1 - 1e-12):
            times.append(num.t_end)
        shock = [tk for tk in self.case.measure.shock_times if all(abs(tk - t) > 1e-9 * num.t_end for t in times)]
        return sorted(times + shock)

    def run(self) -> dict:
        """Step to t_end; returns the metrics (also written to metrics.json)."""
        comm, case, num = self.comm, self.case, self.case.numerics
        root = comm.rank == 0
        probe_path, fragments_path = self.outdir / "probe.csv", self.outdir / "fragments.csv"
        if self.restarted:  # continue the interrupted run's outputs from the checkpoint on
            self.writer.resume(self.t)
            if root:  # the particle order of the snapshots kept from the interrupted run
                self.order_rows = particle_order_history(self.outdir)
            if root:
                io.truncate_csv(probe_path, "step", self.step_count)
                io.truncate_csv(fragments_path, "step", self.step_count)
        probe = io.ProbeWriter(comm, probe_path, PROBE_COLUMNS,
                               append=self.restarted, comment=io.to_json(self.meta))
        self.fragment_table = io.ProbeWriter(comm, fragments_path, FRAGMENT_COLUMNS, append=self.restarted)
        if not self.restarted:
            self.output()
            probe.write(*self.probe_row())
        targets = [t for t in self.output_times() if t > self.t]
        every = case.output.checkpoint_every
        start = last_print = wallclock.perf_counter()
        t_start = self.t
        n_global = self.manager.n_global
        for target in targets:
            while self.t < target:
                dt = self.next_dt()
                self.dt_range = [min(self.dt_range[0], dt), max(self.dt_range[1], dt)]
                # Land on the output time, or on a change of the fixed step, exactly.
                stop = min(target, num.next_change(self.t))
                remaining = stop - self.t
                hit = remaining <= dt * (1.0 + 1e-6)
                dt = remaining if hit else dt
                info = self.advance(dt, stop if hit else None)
                with event("SPH checks"):
                    row = self.probe_row()
                probe.write(*row)
                if every and self.step_count % every == 0:
                    with event("SPH output"):
                        self.write_checkpoint()
                now = wallclock.perf_counter()
                if root and (now - last_print > case.output.progress_every or hit and self.t >= num.t_end):
                    last_print = now
                    # The wall time per step so far times the steps left (at the scheduled dt).
                    done = num.steps_between(t_start, self.t)
                    eta = (now - start) * num.steps_between(self.t, num.t_end) / max(done, 1e-300)
                    ratio = self.over_start(sum(row[3:6]))
                    print(f"step {self.step_count:7d}  t {self.t:.4e} s  dt {dt:.3e} s  "
                          f"PPE its {info.ppe_iterations:3d}  free surface {info.n_free_surface:6d}  "
                          f"E/E0 {'-' if ratio is None else f'{ratio:.4f}':>6s}  v_max {row[6]:7.0f} m/s  "
                          f"wall {now - start:7.1f} s  ETA {eta:7.1f} s", flush=True)
            self.output()
        probe.close()
        self.fragment_table.close()
        self.fragment_table = None
        wall = wallclock.perf_counter() - start
        return self.finish(wall, n_global)

    def finish(self, wall: float, n_global: int) -> dict:
        """metrics.json from the last snapshot (rank 0 computes, all ranks
        return it; an I/O error is raised on every rank)."""
        totals = self.energies()  # collective
        metrics, err = None, None
        if self.comm.rank == 0:
            try:
                metrics = self._metrics(wall, n_global, totals)
                io.write_json_atomic(self.outdir / "metrics.json", metrics)
            except OSError as exc:
                err = f"writing {self.outdir / 'metrics.json'}: {exc}"
        metrics, err = self.comm.bcast((metrics, err), root=0)
        if err:
            raise OSError(err)
        return metrics

    def _metrics(self, wall: float, n_global: int, totals: dict) -> dict:
        """The run's metrics (rank 0): the benchmark lengths of the last
        snapshot (None, with the reason, for a case that is no impact), the
        centre pressure at 1 us, energies, counts and the resolved case."""
        try:
            metrics = measure_run(self.outdir)  # the lengths, a planar shock, a rebound, ...
        except CaseError as exc:  # a projectile at rest, no target body, no shock front: nothing to measure
            keys, reason = measured_keys(self.meta["case"]["measure"])
            metrics = {**dict.fromkeys(keys), reason: str(exc)}
        metrics["totals_end"] = totals
        # Particle order at every snapshot (clusters of >= 1 % of their body), and at the end.
        metrics.update(zip(ORDER_METRICS, self.order_rows[-1][1:]))
        metrics["particle_order_over_time"] = {"columns": ["t_s", *ORDER_METRICS],
                                               "rows": self.order_rows}
        probe = io.read_csv(self.outdir / "probe.csv")
        metrics["p_center_1us_GPa"] = (float(np.interp(1e-6, probe["time_s"], probe["p_center_Pa"])) / 1e9
                                       if probe["time_s"][-1] >= 1e-6 else None)
        if "kinetic_J_per_m" in probe:  # (probe files of older versions lack the energies)
            energy = probe["kinetic_J_per_m"] + probe["elastic_J_per_m"] + probe["plastic_work_J_per_m"]
            metrics.update(energy_end_over_start=self.over_start(energy[-1]),
                           energy_max_over_start=self.over_start(energy.max()),
                           max_speed_m_s=float(probe["max_speed_m_s"].max()))
        metrics.update(t_end_s=self.t, steps=self.step_count, n_particles=n_global,
                       ranks=self.comm.size, wall_s=wall,
                       ppe_iterations_mean=float(np.mean(self.ppe_iterations or [0])),
                       dt_smallest_s=self.dt_range[0] if self.dt_range[1] > 0 else None,
                       dt_largest_s=self.dt_range[1] if self.dt_range[1] > 0 else None,
                       version=__version__, git_revision=self.meta["git_revision"],
                       command=(f"mpirun -n {self.comm.size} " if self.comm.size > 1 else "") + self.meta["command"],
                       finished_utc=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
                       case=self.meta["case"])
        return metrics
