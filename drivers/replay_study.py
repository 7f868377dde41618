#!/usr/bin/env python3
"""Find a step of a run (where energy was created, a particle was kicked, or
step N) and continue from the state before it once per value of a setting.

    mpirun -n 2 python drivers/replay_study.py cases/howell_ball_steel_al.toml \\
        --set numerics.dt=5e-10 --find energy-rise --until 4e-6 \\
        --vary numerics.pressure_gradient consistent symmetric
    mpirun -n 2 python drivers/replay_study.py cases/howell_ball_al_al.toml \\
        --set numerics.dt=5e-10 --set numerics.projection_relaxation=1 \\
        --at-step 1590 --steps 100 --vary numerics.projection_relaxation 1 0.7 0.5

The run advances with the case as given (``--set`` overrides; ``--restart
CHECKPOINT`` starts from a checkpoint of a run instead) until the step that
``--find`` names:

- ``energy-rise``: the first step whose total energy (kinetic + elastic +
  plastic work, the budget every run logs) rose by more than ``--rise`` E0.
  An impact can only lose energy (docs/METHOD.md), so this is where the
  scheme created some;
- ``speed``: the first step that made more particles faster than
  ``--limit`` m/s than there were before it (a numerical kick);
- ``--at-step N``: the state at step N of the run (its step count).

The state before that step is kept, and ``--steps`` steps (default 1: the
step itself) are run from it once per value of ``--vary KEY VALUE...``
(default: once, with the case as given). Each line gives E/E0 at the start
and end of the continuation and its largest value, the largest rise in one
step, the change of kinetic energy and the fastest particle at the end.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sphpetsc.cli import driver_parser


def fast_count(sim, limit: float) -> int:
    """Particles faster than ``limit`` [m/s], global. Collective."""
    p = sim.particles
    speed = np.hypot(p.u[: p.n_owned, 0], p.u[: p.n_owned, 1])
    return sim.comm.allreduce(int(np.count_nonzero(speed > limit)))


def find_state(sim, args) -> tuple | None:
    """Advance ``sim`` to the step ``args`` names; return (state before it,
    t, step count) or None if no step up to ``args.until`` qualifies. Collective."""
    energy = sim.total_energy()
    fast = fast_count(sim, args.limit) if args.find == "speed" else 0
    while sim.t < args.until * (1 - 1e-12):
        if args.at_step is not None and sim.step_count >= args.at_step:
            return sim.particles.owned_copy(), sim.t, sim.step_count
        before, t, step = sim.particles.owned_copy(), sim.t, sim.step_count
        sim.advance(sim.next_dt())
        if args.find == "energy-rise":
            new = sim.total_energy()
            if new - energy > args.rise * sim.energy0:
                return before, t, step
            energy = new
        elif args.find == "speed":
            now = fast_count(sim, args.limit)
            if now > fast:
                return before, t, step
            fast = now
    if args.at_step is not None and sim.step_count >= args.at_step:
        return sim.particles.owned_copy(), sim.t, sim.step_count
    return None


def continue_from(sim, state, t: float, step: int, steps: int, energy0: float) -> dict:
    """Run ``steps`` steps of ``sim`` from ``state`` at time ``t`` [s]; the
    energy history over ``energy0`` [J/m] and the fastest speed [m/s]. Collective."""
    sim.relayout(state.owned_copy())
    sim.t, sim.step_count = t, step
    e = sim.energies()
    ratio, ke0 = [e["total_energy"] / energy0], e["kinetic_energy"]
    for _ in range(steps):
        sim.advance(sim.next_dt())
        e = sim.energies()
        ratio.append(e["total_energy"] / energy0)
    r = np.array(ratio)
    return {"start": r[0], "end": r[-1], "max": r.max(), "largest_rise": np.diff(r).max(),
            "kinetic_change": e["kinetic_energy"] - ke0, "kinetic_start": ke0, "fastest": e["max_speed"]}


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("case", nargs="?", help="case file (not with --restart, which uses the checkpoint's case)")
    ap.add_argument("--restart", type=Path, metavar="CHECKPOINT", help="start from a checkpoint of a run")
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--find", choices=("energy-rise", "speed"), help="the step to find (see below)")
    which.add_argument("--at-step", type=int, metavar="N", help="the state at step N of the run")
    ap.add_argument("--rise", type=float, default=1e-6, help="energy rise that counts, over E0 (default 1e-6)")
    ap.add_argument("--limit", type=float, default=15000.0, help="speed limit for --find speed [m/s] (default 15000)")
    ap.add_argument("--until", type=float, default=np.inf, help="give up at this time [s] (default: the case's end)")
    ap.add_argument("--steps", type=int, default=1, help="steps of each continuation (default 1)")
    ap.add_argument("--vary", nargs="+", metavar=("KEY", "VALUE"), help="a case setting and its values")
    args, petsc_args = ap.parse_known_args(argv)
    if args.vary is not None and len(args.vary) < 2:
        ap.error("--vary needs a setting and at least one value, e.g. --vary numerics.projection_relaxation 1 0.5")
    if (args.case is None) == (args.restart is None):
        ap.error("give a case file or --restart CHECKPOINT (one of them)")

    from sphpetsc.petsc_setup import init_petsc

    init_petsc(petsc_args)
    from mpi4py import MPI

    from sphpetsc.run.simulation import study_simulation

    comm = MPI.COMM_WORLD
    root = comm.rank == 0
    sets = [*args.set, "output.times=[]"]
    sim = study_simulation(comm, args.case, sets, "replay_", restart=args.restart)
    args.until = min(args.until, sim.case.numerics.t_end)
    found = find_state(sim, args)
    what = f"--at-step {args.at_step}" if args.find is None else f"--find {args.find}"
    if found is None:
        if root:
            print(f"no step matched {what} up to t = {sim.t:.6e} s")
        return 0
    state, t, step = found
    if root:
        print(f"{what}: the state before step {step + 1} (t = {t:.6e} s); {args.steps} step(s) from it per value")
    key, values = (args.vary[0], args.vary[1:]) if args.vary else (None, [None])
    for value in values:
        extra = [] if key is None else [f"{key}={value}"]
        run = study_simulation(comm, args.case, [*sets, *extra], "replay_", restart=args.restart)
        r = continue_from(run, state, t, step, args.steps, sim.energy0)
        if root:
            label = "case as given" if key is None else f"{key} = {value}"
            print(f"{label}: E/E0 {r['start']:.6f} -> {r['end']:.6f} (max {r['max']:.6f}), largest rise in a step "
                  f"{r['largest_rise']:+.2e}, kinetic energy change {r['kinetic_change']:+.3e} J/m of "
                  f"{r['kinetic_start']:.4e}, fastest particle {r['fastest']:.0f} m/s", flush=True)
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
