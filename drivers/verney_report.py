#!/usr/bin/env python3
"""The spherical Verney problem (docs/GEOMETRY.md G6-G9): a beryllium shell
(inner radius 8 cm, outer 10 cm) given u_r = -u0 (R0 / r)^2 run until its
kinetic energy is least, its inner radius then against the rigid-plastic
closed form.

    mpirun -n 2 python drivers/verney_report.py --geometry 3d --dx 2.5e-3 --save docs/data/geometry/verney_3d.json
    python drivers/verney_report.py --table docs/data/geometry/verney_3d.json   # the kept figures as Markdown

The shell is SAV1's, at each ``--speeds`` u0 [m/s] (default 300 and 500):
in 3D its octant (``shell_octant``) between the three mirror walls x = 0,
y = 0, z = 0; axisymmetric, its (r, z) section (``half_annulus``) by the
axis mirror. Each run stops once the kinetic energy, below 5 % of its
start, rises again (the shell has stopped) or at ``--t-max``; the inner
radius where the kinetic energy was least is a^3 = a0^3 - median(r0^3 - r^3)
(sphpetsc.analysis.collapse.spherical_inner_radius), the closed form
G9's (spherical_final_inner_radius). ``--save`` keeps the figures, the
command, ranks, commit and wall time as JSON.
"""
from __future__ import annotations

import contextlib
import datetime
import json
import math
import sys
import tempfile
import time
from pathlib import Path

from sphpetsc.cli import driver_parser, run_driver

#: beryllium: rho0 and Y0 of the issue's Verney shell (Howell & Ball's); the
#: shear modulus G0 = 1.51 Mbar of Steinberg, Cochran & Guinan (1980,
#: J. Appl. Phys. 51, 1498, Table I, S-200 Be; its Y0 = 3.3 kbar); the Hugoniot
#: c0 = 7.998 km/s, s = 1.124, Grueneisen 1.11 of Steinberg's (1996,
#: UCRL-MA-106439) Be table
BERYLLIUM = {"rho0": 1845.0, "mu": 1.51e11, "Y0": 3.306e8, "c0": 7998.0, "s": 1.124, "gamma0": 1.11}
INNER, OUTER = 0.08, 0.10  # m: the shell's radii
#: the stop: the least kinetic energy must be below this share of the start's
AT_REST = 0.05


def shell_case(geometry: str, speed: float, dx: float, outdir: Path) -> dict:
    """The Verney shell's case (a dict for case_from_dict) in ``geometry``
    ("3d": the octant between three mirror walls; "axisymmetric": the
    section) at ``speed`` [m/s] and ``dx`` [m], writing to ``outdir``."""
    radial = {"speed": speed, "radius": INNER}
    shell = {"name": "shell", "material": "beryllium", "inner_radius": INNER, "outer_radius": OUTER}
    if geometry == "3d":
        origin = [0.0, 0.0, 0.0]
        shell.update(shape="shell_octant", centre=origin, radial={"centre": origin, **radial})
        walls = [{"point": origin, "normal": [float(i == k) for i in range(3)]} for k in range(3)]
    else:
        shell.update(shape="half_annulus", centre=[0.0, 0.0], radial={"centre": [0.0, 0.0], **radial})
        walls = []
    return {"numerics": {"geometry": geometry, "scheme": "sav1", "dx": dx, "dt": 1e-6, "t_end": 1e-3},
            "materials": {"beryllium": BERYLLIUM}, "bodies": [shell], "walls": walls,
            "output": {"directory": str(outdir)}}


def whole_shell_share(geometry: str) -> float:
    """The share of the whole shell's kinetic energy (G7) the run holds: an
    octant's 1/8 in 3D, per radian 1 / (2 pi) axisymmetric."""
    return 1.0 / 8.0 if geometry == "3d" else 1.0 / (2.0 * math.pi)


def collapse_run(comm, geometry: str, speed: float, dx: float, outdir: Path, t_max: float = 2e-4) -> dict:
    """Run the shell (:func:`shell_case`) until its kinetic energy, below
    AT_REST of the start, rises again (or to ``t_max`` [s]); its figures:
    the inner radius at the least kinetic energy [m] (None if it never fell
    below AT_REST), G9's, their ratio - 1, the kinetic energy at the start
    [J: the octant's, or per radian] and over G7's share, the least over the
    start, the time [s] and step of the least, steps, particles, wall time.
    Collective; the same dict on every rank."""
    from sphpetsc.analysis import collapse
    from sphpetsc.io.snapshots import gather_fields
    from sphpetsc.run.simulation import Simulation
    from sphpetsc.setup.case import case_from_dict

    start = time.perf_counter()
    sim = Simulation(comm, case_from_dict(shell_case(geometry, speed, dx, outdir)), outdir)

    def positions():  # (the particles' arrays are new after a rebuild)
        p = sim.particles
        owned = gather_fields(comm, {"gid": p.gid[: p.n_owned], "x": p.x[: p.n_owned]})
        return comm.bcast(None if owned is None else owned["x"])

    centre = (0.0,) * sim.particles.x.shape[1]
    x0 = positions()
    ke0 = sim.energies()["kinetic_energy"]
    least, inner, at = ke0, None, (0.0, 0)
    while sim.t < t_max:
        sim.advance(sim.next_dt())
        ke = sim.energies()["kinetic_energy"]
        if least < ke < AT_REST * ke0:
            break  # past the least kinetic energy: the shell has stopped
        if ke < least:
            least = ke
            if ke < AT_REST * ke0:
                inner, at = collapse.spherical_inner_radius(x0, positions(), centre, INNER), (sim.t, sim.step_count)
    rho0, y0 = BERYLLIUM["rho0"], BERYLLIUM["Y0"]
    closed = collapse.spherical_final_inner_radius(rho0, y0, speed, INNER, OUTER)
    kinetic = collapse.spherical_kinetic_energy(rho0, speed, INNER, OUTER) * whole_shell_share(geometry)
    return {"geometry": geometry, "speed_m_s": speed, "dx_m": dx, "particles": sim.manager.n_global,
            "inner_radius_m": inner, "closed_form_m": closed,
            "error": None if inner is None else inner / closed - 1.0,
            "kinetic0_J": ke0, "kinetic0_over_closed_form": ke0 / kinetic, "least_kinetic_over_start": least / ke0,
            "t_least_s": at[0], "step_least": at[1], "steps": sim.step_count,
            "wall_s": time.perf_counter() - start}


def table(record: dict) -> str:
    """The Markdown table of a kept record, then how it was made."""
    out = ["| geometry | dx (mm) | particles | u0 (m/s) | inner radius (cm) | G9 (cm) | difference | "
           "KE0 / G7 | least KE / KE0 | t at least KE (us) | steps | wall (s) |", "|---" * 12 + "|"]
    for r in record["runs"]:
        stopped = r["inner_radius_m"] is not None
        inner, error = (f"{r['inner_radius_m'] * 1e2:.3f}", f"{r['error']:+.2%}") if stopped else ("not at rest", "-")
        out.append(f"| {r['geometry']} | {r['dx_m'] * 1e3:g} | {r['particles']} | {r['speed_m_s']:g} | "
                   f"{inner} | {r['closed_form_m'] * 1e2:.3f} | {error} | "
                   f"{r['kinetic0_over_closed_form']:.4f} | {r['least_kinetic_over_start']:.4f} | "
                   f"{r['t_least_s'] * 1e6:.1f} | {r['steps']} | {r['wall_s']:.0f} |")
    out += ["", f"Made on {record['ranks']} rank(s) from commit `{record['commit']}`, finished "
                f"{record['finished_utc']} UTC: `{record['command']}`"]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("--geometry", choices=("3d", "axisymmetric"), default="3d")
    ap.add_argument("--dx", type=float, default=4e-3, help="the lattice spacing [m] (default 4 mm)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[300.0, 500.0], metavar="M_S")
    ap.add_argument("--t-max", type=float, default=2e-4, help="the longest run [s] (default 200 us)")
    ap.add_argument("--save", type=Path, metavar="JSON", help="keep the figures in this file")
    ap.add_argument("--table", type=Path, metavar="JSON", help="print a kept file's table and stop")
    args = ap.parse_args(argv)
    if args.table:
        print(table(json.loads(args.table.read_text())))
        return 0
    from sphpetsc.petsc_setup import init_petsc

    init_petsc([])
    from mpi4py import MPI

    from sphpetsc.run.simulation import git_revision

    comm = MPI.COMM_WORLD
    with tempfile.TemporaryDirectory() if comm.rank == 0 else contextlib.nullcontext() as scratch:
        outdir = Path(comm.bcast(scratch))
        runs = [collapse_run(comm, args.geometry, speed, args.dx, outdir / f"u{speed:g}", args.t_max)
                for speed in args.speeds]
    record = {"runs": runs, "ranks": comm.size, "commit": git_revision(),
              "finished_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
              "command": (f"mpirun -n {comm.size} " if comm.size > 1 else "")
              + "python " + " ".join(["drivers/verney_report.py", *(argv if argv is not None else sys.argv[1:])])}
    if comm.rank == 0:
        if args.save:
            args.save.parent.mkdir(parents=True, exist_ok=True)
            args.save.write_text(json.dumps(record, indent=2) + "\n")
        print(table(record))
    return 0


if __name__ == "__main__":
    sys.exit(run_driver(main))
