#!/usr/bin/env python3
"""Continue one state of a run with several projection relaxations.

    mpirun -n 2 python drivers/relaxation_study.py cases/howell_ball_al_al.toml --dt 5e-10 \\
        --advance 1590 --steps 100 --relaxations 1 0.7 0.5

Advances the case ``--advance`` steps with ``numerics.projection_relaxation
= 1`` (E20 as written), keeps that state, then continues ``--steps`` steps
from it once per value of ``--relaxations``, printing the energy (kinetic +
elastic + plastic work, over the energy at t = 0), its largest rise in one
step and the fastest particle. docs/METHOD.md quotes this run.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case")
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--advance", type=int, required=True, help="steps before the kept state")
    ap.add_argument("--steps", type=int, default=100, help="steps of each continuation")
    ap.add_argument("--relaxations", type=float, nargs="+", default=[1.0, 0.7, 0.5])
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    args, petsc_args = ap.parse_known_args(argv)

    from sphpetsc.petsc_setup import init_petsc

    init_petsc(petsc_args)
    from mpi4py import MPI

    from sphpetsc.simulation import study_simulation

    comm = MPI.COMM_WORLD
    sets = [*args.set, f"numerics.dt={args.dt!r}", "output.times=[]"]
    sim = study_simulation(comm, args.case, [*sets, "numerics.projection_relaxation=1"], "relax_")
    e0 = sim.energy0
    for _ in range(args.advance):
        sim.advance(args.dt)
    state = sim.particles.owned_copy()
    for relax in args.relaxations:
        run = study_simulation(comm, args.case, [*sets, f"numerics.projection_relaxation={relax!r}"], "relax_")
        run.relayout(state.owned_copy())
        run.t, run.step_count = sim.t, sim.step_count
        energy, fastest = [run.total_energy() / e0], 0.0
        for _ in range(args.steps):
            run.advance(args.dt)
            e = run.energies()
            energy.append(e["total_energy"] / e0)
            fastest = max(fastest, e["max_speed"])
        if comm.rank == 0:
            e = np.array(energy)
            print(f"relaxation {relax:g}: E/E0 {e[0]:.4f} -> {e[-1]:.4f} (max {e.max():.4f}), largest rise in a step "
                  f"{np.diff(e).max():+.2e}, fastest particle {fastest:.0f} m/s", flush=True)
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
