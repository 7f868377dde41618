#!/usr/bin/env python3
"""The flyer-plate spall runs of tests/test_damage.py and their scan, as the JSON of docs/data/damage/spall.json.

    python drivers/spall_report.py > docs/data/damage/spall.json     # the whole scan (about 3 min, 1 process)
    mpirun -n 2 python drivers/spall_report.py --dx 5e-4 --strengths 1.5e9 --speeds 400 --dts 5e-9

The case (:func:`plates_case`): a flyer of strength-free aluminium (FLYER
thick) at SPEED onto a target of it (TARGET thick), four particles wide
between two mirror walls, the contact scheme CON, the tensile cut-off
(docs/MATERIALS.md F2) at a spall strength sigma_s in both plates. Each run
is stepped here and read after every step (:func:`trace`): the mean speed
of each lattice row of the target towards the free surface, and the first
step at which a row holds a failed particle (D = 1). The free surface is
the target's bottom row; its pull-back is its peak speed minus its lowest
speed after the peak (:func:`pull_back`), beside the acoustic
2 sigma_s / (rho0 c0).

The JSON: "test", the test's run (dx = 0.125 mm, 400 m/s, 1.5 GPa, the
case's step); "scan", a row per (dx, speed, sigma_s, step cap); and
"unspalled", the runs without a failure model at each dx: the free
surface's peak, its 10-90 % rise time, the time its speed takes from the
peak to fall by the acoustic pull-back (the dip a sharp spall signal would
have to end), and the shock front's width in the target at 0.4 us (the
depth over which the row speed rises from 10 % to 90 % of SPEED / 2).
"""
from __future__ import annotations

import json
import sys

import numpy as np

from sphpetsc.cli import driver_parser

FLYER, TARGET = 2e-3, 4e-3  # m: the plates' thicknesses
SPEED = 400.0  # m/s: the flyer's (the test's)
SPALL = 1.5e9  # Pa: the test's spall strength
STEP = 5e-9  # s: numerics.dt of the test (E37 may take less)
RHO0, C0 = 2785.0, 5328.0  # the built-in aluminium's reference density [kg/m^3] and bulk sound speed [m/s]
T_END = 1.6e-6  # s
SHOCK_TIME = 4e-7  # s: when the shock front's width is read (inside the target, before it reaches the free surface)
#: the scan's rows: (dx [m], speed [m/s], sigma_s [Pa], numerics.dt [s]; at 0.03125 mm E37's step is below 2.5 ns)
SCAN = ([(1.25e-4, 400.0, s, STEP) for s in (1.0e9, 1.5e9, 2.0e9, 2.5e9)]
        + [(1.25e-4, 600.0, s, STEP) for s in (1.5e9, 2.0e9, 2.5e9)]
        + [(1.25e-4, 400.0, 1.5e9, dt) for dt in (2.5e-9, 1.25e-9)]
        + [(6.25e-5, 400.0, 1.5e9, dt) for dt in (STEP, 2.5e-9)] + [(3.125e-5, 400.0, 1.5e9, STEP)])
RESOLUTIONS = (1.25e-4, 6.25e-5, 3.125e-5)


def plates_case(outdir, dx: float, damage: dict | None = None, t_end: float = T_END, every: float = 1e-8,
                checkpoint_every: int = 0, speed: float = SPEED, dt: float = STEP):
    """The planar flyer-plate impact: FLYER of strength-free aluminium at
    ``speed`` [m/s] onto TARGET of it, four particles of ``dx`` [m] wide
    between two free-slip walls (the mirror images make it laterally
    infinite), the contact scheme CON with numerics.dt ``dt`` [s];
    ``damage``: the plates' damage model and its constants (None: none)."""
    from sphpetsc.setup.case import case_from_dict

    width = 4 * dx
    material = {"Y0": 1e3, **(damage or {})}  # (1 kPa: hydrodynamic, the acoustic analysis's material)
    return case_from_dict({
        "case": {"name": "plates"},
        "numerics": {"dx": dx, "dt": dt, "t_end": t_end, "scheme": "con"},
        "materials": {"aluminium": material},
        "bodies": [
            {"name": "target", "shape": "rectangle", "material": "aluminium",
             "lower": [-width / 2, -TARGET], "upper": [width / 2, 0.0]},
            {"name": "flyer", "shape": "rectangle", "material": "aluminium",
             "lower": [-width / 2, 0.0], "upper": [width / 2, FLYER], "velocity": [0.0, -speed]}],
        "walls": [{"point": [-width / 2, 0.0], "normal": [1.0, 0.0]},
                  {"point": [width / 2, 0.0], "normal": [-1.0, 0.0]}],
        "domain": {"lower": [-0.01, -0.01], "upper": [0.01, 0.01]},
        "output": {"directory": str(outdir), "every": every, "checkpoint_every": checkpoint_every},
    })


def target_rows(case) -> np.ndarray:
    """The lattice row of each gid [-]: 0 under the impact face, rows - 1 the
    free surface's; negative in the flyer."""
    from sphpetsc.setup.lattice import lattice

    lat = lattice(case)
    y0 = np.empty(len(lat["gid"]))
    y0[lat["gid"]] = lat["x"][:, 1]
    return np.floor(-y0 / case.numerics.dx).astype(int)


def trace(comm, case) -> dict:
    """Step ``case`` to its end (a Simulation without output but its
    directory's): after every step the time [s], each target row's mean
    speed towards the free surface [m/s] (rows as :func:`target_rows`), and
    the step at which each row first held a failed particle (-1: never);
    the total energy (Simulation.energies) at the start and after every step
    [J/m]; at the end, each row's mean height [m]. Collective; the same on
    every rank."""
    from sphpetsc.run.simulation import Simulation

    sim = Simulation(comm, case, case.output.directory)
    rows = target_rows(case)
    n_rows = int(round(TARGET / case.numerics.dx))
    t, speed, failed, energy = [], [], np.full(n_rows, -1), [sim.energies()["total_energy"]]
    while sim.t < case.numerics.t_end * (1 - 1e-12):
        sim.advance(sim.next_dt())
        p, n = sim.particles, sim.particles.n_owned
        row = rows[p.gid[:n]]
        mine = row >= 0
        local = np.concatenate([np.bincount(row[mine], -p.u[:n][mine, 1], n_rows),
                                np.bincount(row[mine], minlength=n_rows),
                                np.bincount(row[mine], p.D[:n][mine] >= 1.0, n_rows),
                                np.bincount(row[mine], p.x[:n][mine, 1], n_rows)])
        total = comm.allreduce(local)
        count = total[n_rows:2 * n_rows]
        speed.append(total[:n_rows] / count)
        failed[(failed < 0) & (total[2 * n_rows:3 * n_rows] > 0)] = len(t)
        t.append(sim.t)
        energy.append(sim.energies()["total_energy"])
    return {"t": np.array(t), "speed": np.array(speed), "failed_step": failed, "energy": np.array(energy),
            "height": total[3 * n_rows:] / count}


def integrity(run: dict, dx: float) -> dict:
    """The largest distance between successive rows' mean heights at the end
    over dx, and the largest and the last total energy over the first."""
    energy = run["energy"] / run["energy"][0]
    return {"largest_row_spacing_over_dx": round(float(np.max(-np.diff(run["height"])) / dx), 3),
            "energy_max_over_start": round(float(energy.max()), 6), "energy_end_over_start": round(float(energy[-1]), 6)}


def pull_back(t: np.ndarray, u: np.ndarray) -> dict:
    """The free surface's peak speed ``u`` [m/s] over times ``t`` [s], its
    lowest speed after the peak and their difference, the pull-back."""
    peak = int(np.argmax(u))
    low = peak + int(np.argmin(u[peak:]))
    return {"peak_m_s": round(float(u[peak]), 1), "peak_t_s": round(float(t[peak]), 10),
            "minimum_m_s": round(float(u[low]), 1), "minimum_t_s": round(float(t[low]), 10),
            "pull_back_m_s": round(float(u[peak] - u[low]), 1)}


def spalled_row(run: dict, dx: float, speed: float, spall: float, dt: float) -> dict:
    """The figures of a run with the cut-off: the pull-back beside the
    acoustic value, the failed rows (their depths below the impact face in
    dx, the time each first held a failed particle, the first failure's
    time and the rows that failed in that step)."""
    t, u = run["t"], run["speed"][:, -1]
    acoustic = 2.0 * spall / (RHO0 * C0)
    figures = pull_back(t, u)
    failed = np.flatnonzero(run["failed_step"] >= 0)
    first = int(run["failed_step"][failed].min()) if len(failed) else -1
    return {"dx_m": dx, "speed_m_s": speed, "spall_strength_Pa": spall, "dt_cap_s": dt, **figures,
            "acoustic_m_s": round(acoustic, 1), "error": round(figures["pull_back_m_s"] / acoustic - 1.0, 3),
            "failed_rows": failed.tolist(), "failure_t_s": [round(float(t[k]), 10) for k in run["failed_step"][failed]],
            "first_failure_t_s": round(float(t[first]), 10) if first >= 0 else None,
            "rows_failing_first": np.flatnonzero(run["failed_step"] == first).tolist() if first >= 0 else [],
            "acoustic_spall_row": (TARGET - FLYER) / dx - 0.5, **integrity(run, dx)}


def crossing(t: np.ndarray, u: np.ndarray, level: float) -> float:
    """The first ``t`` at which ``u`` reaches ``level`` (linear between samples; ``t[0]`` if ``u[0]`` is there already)."""
    k = max(int(np.argmax(u >= level)), 1)
    return float(np.interp(level, u[k - 1:k + 1], t[k - 1:k + 1]))


def unspalled_row(run: dict, dx: float) -> dict:
    """The figures of a run without failure: the free surface's peak, its
    10-90 % rise time, the time from the peak to a fall by the test's
    acoustic pull-back (None if it never does), and the shock front's width at SHOCK_TIME [m]."""
    t, u = run["t"], run["speed"][:, -1]
    peak = int(np.argmax(u))
    fall = 2.0 * SPALL / (RHO0 * C0)
    fallen = np.flatnonzero(u[peak:] <= u[peak] - fall)
    rise = crossing(t[:peak + 1], u[:peak + 1], 0.9 * u[peak]) - crossing(t[:peak + 1], u[:peak + 1], 0.1 * u[peak])
    profile = run["speed"][int(np.argmin(np.abs(t - SHOCK_TIME)))]  # row speeds, impact face first
    above = (np.arange(len(profile)) + 0.5) * dx  # the rows' heights above the free surface, its row first
    rising = profile[::-1]
    width = crossing(above, rising, 0.9 * 0.5 * SPEED) - crossing(above, rising, 0.1 * 0.5 * SPEED)
    return {"dx_m": dx, "peak_m_s": round(float(u[peak]), 1), "rise_10_90_s": round(rise, 10),
            "fall_by_pull_back_s": round(float(t[peak + fallen[0]] - t[peak]), 10) if len(fallen) else None,
            "shock_width_m": round(float(width), 7), **integrity(run, dx)}


def scan(comm, rows, resolutions, directory) -> dict:
    """Every run of ``rows`` ((dx, speed, sigma_s, dt)) and the unspalled run at each of ``resolutions``."""
    out = {"scan": [], "unspalled": []}
    for dx, speed, spall, dt in rows:
        run = trace(comm, plates_case(directory, dx, {"damage": "tensile_cutoff", "spall_strength": spall},
                                      speed=speed, dt=dt, every=T_END))
        out["scan"].append(spalled_row(run, dx, speed, spall, dt))
    for dx in resolutions:
        out["unspalled"].append(unspalled_row(trace(comm, plates_case(directory, dx, every=T_END)), dx))
    return out


def as_json(report: dict) -> str:
    """``report`` as JSON, a line per key and per row of its lists."""
    lines = []
    for key, value in report.items():
        if isinstance(value, list):
            rows = ",\n".join("  " + json.dumps(r) for r in value)
            lines.append(f' "{key}": [\n{rows}\n ]')
        else:
            lines.append(f" {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}"


def main(argv: list[str] | None = None) -> int:
    from sphpetsc.petsc_setup import ensure_petsc_dir

    ensure_petsc_dir()
    import tempfile

    from mpi4py import MPI

    parser = driver_parser(__doc__)
    parser.add_argument("--dx", type=float, nargs="+", help="the resolutions [m] (default: the scan's rows)")
    parser.add_argument("--speeds", type=float, nargs="+", default=[SPEED], help="with --dx: flyer speeds [m/s]")
    parser.add_argument("--strengths", type=float, nargs="+", default=[SPALL], help="with --dx: sigma_s [Pa]")
    parser.add_argument("--dts", type=float, nargs="+", default=[STEP], help="with --dx: numerics.dt [s]")
    args = parser.parse_args(argv)
    comm = MPI.COMM_WORLD
    if args.dx:
        rows = [(dx, v, s, dt) for dx in args.dx for v in args.speeds for s in args.strengths for dt in args.dts]
        resolutions = args.dx
    else:
        rows, resolutions = [(1.25e-4, SPEED, SPALL, STEP)] + SCAN, RESOLUTIONS
    directory = comm.bcast(tempfile.mkdtemp(prefix="spall_") if comm.rank == 0 else None)
    out = scan(comm, rows, resolutions, directory)
    if comm.rank == 0:
        report = {"what": "the flyer-plate case of tests/test_damage.py (drivers/spall_report.py's docstring)",
                  "ranks": comm.size, "test": out["scan"][0], **out}
        if not args.dx:
            report["scan"] = report["scan"][1:]
        print(as_json(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
