#!/usr/bin/env python3
"""Find the first step of a run that throws a particle faster than a speed
limit, and replay that step with each form of the pressure velocity (E21).

    mpirun -n 2 python drivers/kick_study.py cases/howell_ball_steel_al.toml --dt 5e-10 \\
        --limit 15000 --until 4e-6 [--state kick.pkl] [--set numerics.pressure_gradient=symmetric]

The run advances with the case as given (``--set`` overrides) until a step
makes more particles faster than ``--limit`` [m/s] than before it; the state
before that step is gathered (``--state`` keeps it as a pickle) and the step
is replayed from it once per form of ``numerics.pressure_gradient``, printing
the kinetic-energy change of the step and the fastest particles after it. An
impact step should lose kinetic energy (docs/METHOD.md); a gain is a kick.
"""
from __future__ import annotations

import argparse
import pickle
import sys

import numpy as np


def count_fast(comm, p, limit: float) -> int:
    return comm.allreduce(int(np.count_nonzero(np.hypot(p.u[: p.n_owned, 0], p.u[: p.n_owned, 1]) > limit)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case")
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--limit", type=float, default=15000.0, help="speed limit [m/s] (default 15 km/s)")
    ap.add_argument("--until", type=float, default=8e-6, help="give up at this time [s]")
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    ap.add_argument("--state", help="pickle file for the state before the kick")
    args, petsc_args = ap.parse_known_args(argv)

    from sphpetsc.petsc_setup import init_petsc

    init_petsc(petsc_args)
    from mpi4py import MPI

    from sphpetsc.operators import PRESSURE_GRADIENTS
    from sphpetsc.simulation import study_simulation

    comm = MPI.COMM_WORLD
    sets = [*args.set, f"numerics.dt={args.dt!r}", "output.times=[]"]
    sim = study_simulation(comm, args.case, sets, "kick_")
    root = comm.rank == 0
    while sim.t < args.until:
        before, fast = sim.particles.owned_copy(), count_fast(comm, sim.particles, args.limit)
        sim.advance(args.dt)
        if count_fast(comm, sim.particles, args.limit) > fast:
            break
    else:
        if root:
            print(f"no particle passed {args.limit:g} m/s up to t = {sim.t:.4e} s")
        return 0
    t_kick = sim.t - args.dt
    if args.state:
        parts = comm.gather(before.arrays)
        if root:
            state = {k: np.concatenate([d[k] for d in parts]) for k in before.arrays}
            with open(args.state, "wb") as f:
                pickle.dump({"arrays": state, "t": t_kick, "dt": args.dt, "case": args.case, "sets": sets}, f)
    if root:
        print(f"step from t = {t_kick:.4e} s made a particle faster than {args.limit:g} m/s; replaying it")
    for form in PRESSURE_GRADIENTS:
        replay = study_simulation(comm, args.case, [*sets, f"numerics.pressure_gradient={form}"], "kick_")
        replay.relayout(before.owned_copy())
        ke0 = replay.energies()["kinetic_energy"]
        replay.scheme.step(replay.particles, args.dt)
        p = replay.particles
        speed = np.hypot(p.u[: p.n_owned, 0], p.u[: p.n_owned, 1])
        top = np.sort(np.concatenate(comm.allgather(np.sort(speed)[-3:])))[-3:]
        dke = replay.energies()["kinetic_energy"] - ke0
        if root:
            print(f"{form:>10}: kinetic energy change {dke:+.3e} J/m of {ke0:.4e}; fastest {np.round(top[::-1])} m/s")
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
