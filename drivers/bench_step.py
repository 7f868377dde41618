#!/usr/bin/env python3
"""Per-phase cost of the SPH-projection step, from the PETSc.Log events.

    mpirun -n 2 python drivers/bench_step.py cases/howell_ball_al_al.toml --steps 50 [--json] [PETSc flags]

The case is first advanced ``--advance`` steps past first contact (so the PPE
is a real impact system, default 100), then ``--steps`` steps are timed;
``--restart CHECKPOINT`` starts from a checkpoint of a run instead (its own
case, e.g. ``--advance 0`` at 6 us of the paper run).
Phases are the PETSc.Log events of sphpetsc/profiling.py (``-log_view`` shows
the same events) and the rest of the wall time, which no event covers, so the
phases add up to the wall time per step and "everything else" is all of the
step but the PPE set-up and solve. Times are the maximum over ranks, in
seconds per step; the JSON also has each rank's own phases, wall time, owned
particles and pairs (``per_rank``), the case's scheme and dx, the ghost
updates per step and their float64 columns per ghost in all (the halo's
counts, ``Halo.updates`` and ``Halo.columns``), and the machine's 1-minute
load average before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

# Table rows: phase name -> the PETSc.Log events it sums.
PHASES = {
    "pair search": ("SPH pair search", "SPH migrate"),
    "PPE pattern": ("PPE pattern",),
    "ghost updates": ("SPH ghost update",),
    "pair geometry": ("SPH pair geometry",),
    "stress step": ("SPH velocity gradient", "SPH stress update", "SPH stress divergence"),
    "continuity": ("SPH continuity",),
    "PPE assembly": ("PPE assemble",),
    "PPE setup": ("PPE setup",),
    "PPE solve": ("PPE solve",),
    "pressure velocity": ("SPH pressure velocity",),
    "checks": ("SPH checks",),
    "output": ("SPH output",),
}
REST = "rest of the step"  # the wall time no event covers (array copies, E23, E13)


def event_times() -> dict[str, float]:
    """This rank's wall time [s] so far of every event of PHASES."""
    from sphpetsc.profiling import event

    names = sorted({e for events in PHASES.values() for e in events})
    return {name: event(name).getPerfInfo()["time"] for name in names}


def per_step(before: dict[str, float], after: dict[str, float], steps: int,
             wall: float) -> dict[str, float]:
    """Seconds per step of every phase between two :func:`event_times`, and
    of the rest of the ``wall`` time [s] (what no event covers)."""
    phases = {name: sum(after[e] - before[e] for e in events) / steps for name, events in PHASES.items()}
    phases[REST] = max(wall / steps - sum(phases.values()), 0.0)
    return phases


def rank_max(comm, phases: dict[str, float]) -> dict[str, float]:
    """The per-phase maximum over ranks (an elementwise Allreduce: an
    allreduce of a Python list would compare whole lists)."""
    from mpi4py import MPI

    import numpy as np

    local = np.array(list(phases.values()))
    worst = np.empty_like(local)
    comm.Allreduce(local, worst, op=MPI.MAX)
    return dict(zip(phases, worst.tolist()))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", nargs="?", help="case file (default cases/howell_ball_al_al.toml, or with "
                    "--restart the checkpoint's own case)")
    ap.add_argument("--steps", type=int, default=50, help="timed steps (default 50)")
    ap.add_argument("--advance", type=int, default=100, help="untimed steps first (default 100)")
    ap.add_argument("--restart", type=Path, metavar="CHECKPOINT",
                    help="start from a checkpoint of a run (its case; no case file needed), e.g. late in an impact")
    ap.add_argument("--dt", type=float, help="override numerics.dt")
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    ap.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    args, petsc_args = ap.parse_known_args(argv)

    from sphpetsc.petsc_setup import init_petsc

    PETSc = init_petsc(petsc_args)
    PETSc.Log.begin()
    from mpi4py import MPI

    from sphpetsc.run.simulation import study_simulation

    comm = MPI.COMM_WORLD
    sets = list(args.set) + ([f"numerics.dt={args.dt!r}"] if args.dt else [])
    case_path = args.case or (None if args.restart else "cases/howell_ball_al_al.toml")
    sim = study_simulation(comm, case_path, sets, "bench_", restart=args.restart)
    case, dt = sim.case, sim.case.numerics.dt

    def run(steps: int) -> None:
        for _ in range(steps):  # an explicit scheme's own stable step (E37) when it is shorter
            sim.advance(min(dt, sim.scheme.max_dt(sim.particles)))

    load = [os.getloadavg()[0]]
    run(args.advance)
    t_start = sim.t
    before, setups, cuts = event_times(), sim.scheme.solver_setups, sim.scheme.support_cuts
    halo = sim.manager.halo
    updates, columns = halo.updates, halo.columns
    comm.Barrier()
    start = time.perf_counter()
    run(args.steps)
    mean_dt = (sim.t - t_start) / args.steps
    iterations = sum(sim.ppe_iterations[-args.steps:])  # the run's own per-step record
    setups = sim.scheme.solver_setups - setups
    cuts = comm.allreduce(sim.scheme.support_cuts - cuts, op=MPI.MAX)
    updates, columns = halo.updates - updates, halo.columns - columns
    sim.snapshot()  # one output, so the output phase is measured (per step: / steps)
    comm.Barrier()
    own_wall = time.perf_counter() - start
    local = per_step(before, event_times(), args.steps, own_wall)
    phases = rank_max(comm, local)
    # Each rank leaves the barriers at its own moment (by milliseconds, on an
    # oversubscribed machine), so its phases add up to its own wall time; the
    # run's wall time is the longest.
    wall = comm.allreduce(own_wall, op=MPI.MAX)
    # Load balance: each rank's own phases, wall time, owned particles and pairs.
    per_rank = comm.gather({"phases": local, "wall_s_per_step": own_wall / args.steps,
                            "n_owned": sim.particles.n_owned, "pairs": len(sim.manager.pairs)})
    ppe_s = phases["PPE setup"] + phases["PPE solve"]
    rss = comm.gather(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
    n = sim.manager.n_global
    load.append(os.getloadavg()[0])
    result = {"case": case.name, "scheme": case.numerics.scheme, "dx_m": case.numerics.dx,
              "restart": str(args.restart) if args.restart else None, "t_start_s": t_start,
              "phases": phases, "ppe_s_per_step": ppe_s,
              "other_s_per_step": sum(phases.values()) - ppe_s,
              "wall_s_per_step": wall / args.steps, "particle_steps_per_s": n * args.steps / wall,
              "peak_rss_mb_per_rank": rss, "n_particles": n, "ranks": comm.size,
              "steps": args.steps, "dt_s": mean_dt, "ppe_iterations_per_step": iterations / args.steps,
              "ppe_setups_per_step": setups / args.steps, "support_cuts_per_step": cuts / args.steps,
              "ghost_updates_per_step": updates / args.steps, "ghost_columns_per_step": columns / args.steps,
              "load_1min": load,
              "per_rank": per_rank, "ppe_options": {
                  k: v for k, v in PETSc.Options().getAll().items() if k.startswith("ppe_")}}
    if comm.rank == 0:
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            print(f"{case.name}: {n} particles, {comm.size} rank(s), {args.steps} steps of {mean_dt:.3g} s "
                  f"after {args.advance}")
            print(f"{'phase':<20} {'s/step':>10} {'share':>7}")
            total = sum(phases.values())
            for name, sec in phases.items():
                print(f"{name:<20} {sec:10.5f} {100 * sec / total:6.1f}%")
            print(f"{'sum of phases':<20} {total:10.5f}")
            print(f"{'wall per step':<20} {wall / args.steps:10.5f}")
            print(f"PPE (setup + solve) {ppe_s:.5f} s/step ({result['ppe_iterations_per_step']:.1f} iterations, "
                  f"{result['ppe_setups_per_step']:.2f} set-ups), "
                  f"everything else {result['other_s_per_step']:.5f} s/step")
            print(f"particle-steps per second {result['particle_steps_per_s']:.3g}; "
                  f"peak RSS per rank (MB) {', '.join(f'{r:.0f}' for r in rss)}")
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
