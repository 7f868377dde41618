#!/usr/bin/env python3
"""Time of each pair operator on a jittered square lattice (one process).

    python drivers/bench_operators.py [--side 134] [--repeat 10] [--save FLOOR.json]
    python drivers/bench_operators.py --floor-from docs/data/bench/floor.json   # the floor table again

134 x 134 particles at dx = 0.1 mm (the paper case's size, ~316k pairs with
the default skin). Prints milliseconds per call of the pair geometry (of all
pairs, and cut to the kernel support as in a step), every operator of a step
(on all pairs) and the PPE pattern and assembly; then the floor of a step
in vectorised numpy (``FLOOR``): the least number of gathers, pair sums,
elementwise passes and square roots the step's equations need, times what
each costs here. ``--side 95`` is a rank's share of the paper case on 2
ranks (about 125k pairs within the support). ``--save`` keeps the floor's
unit costs and pair count as JSON; ``--floor-from`` prints the floor table
from such a file without measuring.
"""
from __future__ import annotations

import json
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from sphpetsc.cli import driver_parser

# The least numpy work of one step, by equation: per-particle values gathered
# to the pairs' ends (one gather per scalar and end), pair sums back to the
# particles (PairList.pair_sum), elementwise passes over the pairs and square
# roots; each row a lower bound of what vectorised numpy needs for it
# (docs/BENCHMARKS.md, "The floor of a step in numpy"; tests/test_physics.py checks
# that a step does at least these gathers and pair sums).
FLOOR = [  # (what, gathers, pair sums, passes, square roots)
    ("geometry at x^n (E9, E13): x, h at both ends; distance, grad W", 6, 0, 15, 1),
    ("velocity gradient (E4): u~ at both ends, times grad W", 4, 4, 6, 0),
    ("stress divergence (E17): S / rho^2 at both ends", 6, 2, 9, 0),
    ("geometry at x~ (E19): u~~ at both ends; distance, grad W", 4, 0, 17, 1),
    ("continuity (E14), free-surface test (div r)", 0, 2, 6, 0),
    ("E12 weights: rho~ at both ends (m_a m_b kept per cut)", 2, 0, 7, 0),
    ("PPE matrix (E20): Dirichlet ends, diagonal, CSR order", 3, 1, 2, 0),
    ("pressure velocity (E21): P at both ends", 2, 2, 4, 0),
    ("density after the step (E12 of P)", 0, 1, 2, 0),
]


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("--side", type=int, default=134, help="particles per side of the lattice (default 134)")
    ap.add_argument("--repeat", type=int, default=10, help="calls per timing (default 10)")
    ap.add_argument("--save", type=Path, metavar="JSON", help="keep the floor's unit costs in this file")
    ap.add_argument("--floor-from", type=Path, metavar="JSON", help="print the floor table of a --save file")
    args = ap.parse_args(argv)
    if args.floor_from:
        print_floor(**json.loads(args.floor_from.read_text()))
        return 0
    from sphpetsc.petsc_setup import init_petsc

    init_petsc([])
    from mpi4py import MPI

    from sphpetsc.core import operators as op
    from sphpetsc.setup.blocks import distribute, lattice_block
    from sphpetsc.solvers.ppe import PressureSolver

    dx = 1e-4
    mgr, p = distribute(MPI.COMM_SELF, lattice_block(args.side, dx, jitter=0.05), 0.5 * dx)
    rng = np.random.default_rng(0)
    p.u[:] = rng.normal(0.0, 10.0, p.u.shape)
    p.rho[:] = p.rho0 * (1.0 + 1e-3 * rng.random(len(p.rho)))
    p.S[:] = rng.normal(0.0, 1e8, p.S.shape)
    vol = p.m / p.rho
    print(f"{p.n_owned} particles, {len(mgr.pairs)} pairs")

    def timed(name, f):
        f()
        t = time.perf_counter()
        for _ in range(args.repeat):
            out = f()
        print(f"{name:24s} {1e3 * (time.perf_counter() - t) / args.repeat:8.2f} ms")
        return out

    g = timed("pair geometry", lambda: op.PairGeometry(mgr.pairs, p.x, p.h))
    # The step's form: the pairs within the support + a margin (0.1 dx, a step at ~10 km/s).
    cut = timed("pair geometry, cut", lambda: op.PairGeometry(mgr.pairs, p.x, p.h, margin=0.1 * dx))
    timed("velocity gradient", lambda: op.velocity_gradient(g, p.u, vol))
    timed("stress divergence", lambda: op.stress_divergence(g, p.S, p.rho, p.m))
    timed("continuity", lambda: op.continuity(g, p.u, p.rho, vol))
    timed("position divergence", lambda: op.position_divergence(g, vol))
    w = timed("laplacian weights", lambda: op.laplacian_weights(g, p.m, p.rho))
    timed("pressure velocity", lambda: op.pressure_velocity(g, p.P, p.rho, p.m, 1e-9))
    timed("weighted laplacian", lambda: op.weighted_laplacian(g, w, p.P, p.m))
    ppe = PressureSolver(MPI.COMM_SELF)
    timed("PPE pattern", lambda: ppe.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global))
    fixed = np.zeros(p.n_total, bool)
    fixed[::50] = True
    rhs = rng.random(p.n_owned)
    # As in the step: the weights on the cut list, a subset of the pattern's list.
    w_cut = op.laplacian_weights(cut, p.m, p.rho)
    timed("PPE assembly", lambda: ppe.assemble(w_cut, fixed, rhs, np.zeros(p.n_owned),
                                               cut.pairs, cut.full_index))
    floor = {"n_pairs": len(cut.pairs), "unit_ms": unit_costs(cut.pairs, p.n_total, args.repeat)}
    if args.save:
        args.save.write_text(json.dumps(floor, indent=1) + "\n")
    print_floor(**floor)
    return 0


def unit_costs(pairs, n_total: int, repeat: int) -> dict[str, float]:
    """Milliseconds per call of a gather, a pair sum, an elementwise pass and
    a square root on ``pairs`` (of ``n_total`` particles): the least of five
    timings of ``repeat`` calls each."""
    rng = np.random.default_rng(1)
    a, t, b = rng.random(n_total), rng.random(len(pairs)), rng.random(len(pairs))
    unit = {}
    for name, f in (("gather", lambda: np.take(a, pairs.j)), ("pair sum", lambda: pairs.pair_sum(t, a)),
                    ("pass", lambda: t * b), ("square root", lambda: np.sqrt(t))):
        f()
        unit[name] = 1e3 * min(timeit.repeat(f, number=repeat, repeat=5)) / repeat
    return unit


def print_floor(n_pairs: int, unit_ms: dict[str, float]) -> None:
    """Print :data:`FLOOR` in ms per step at the unit costs ``unit_ms`` (ms
    per call on ``n_pairs`` pairs), a row per equation and their total."""
    unit = unit_ms
    print(f"floor of a step in numpy on {n_pairs} pairs: " +
          ", ".join(f"{name} {ms:.4f} ms" for name, ms in unit.items()))
    print()
    print("| equation | gathers | pair sums | passes | square roots | ms per step |")
    print("|---|---|---|---|---|---|")
    rows = FLOOR + [("**floor**", *(sum(column) for column in zip(*(counts for _, *counts in FLOOR))))]
    for what, *counts in rows:
        ms = sum(c * u for c, u in zip(counts, unit.values()))
        print(f"| {what} | " + " | ".join(map(str, counts)) + f" | {ms:.2f} |")


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
