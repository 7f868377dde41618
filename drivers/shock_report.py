#!/usr/bin/env python3
"""The planar checks: every scheme on the planar impact, beside the materials' own Hugoniot, as a Markdown table.

    mpirun -n 2 python drivers/shock_report.py [--schemes projection sav1 ...] [--cases al_al_1 ...] \
        [--dx 5e-4 2.5e-4 1.25e-4] [--out runs/planar] [PETSc flags]       # run, then tabulate
    python drivers/shock_report.py docs/data/planar/al_al_1 ...              # tabulate finished runs
    python drivers/shock_report.py --each docs/data/planar/diagnosis         # one row per run

The cases (CASES) are cases/planar_impact.toml with the ``--set``s its
header lists: aluminium or steel flyers on the aluminium target at 1 and
3.1 km/s, strength-free. Each run is one `sphpetsc run` into
OUT/<case>/<scheme>_<dx in mm>; the projection runs compressible with its
default relation at dt = DT_PER_DX dx (aluminium's c0 dt / dx = 0.21, the
case file's), the explicit schemes at their own stable step (E37:
numerics.dt = EXPLICIT_DT_CAP only caps it).

An argument is a run directory of a planar case (its ``metrics.json``) or a
directory of such directories (in name order). The rows group the runs of
one case and one scheme (its relation, and its yield stress where it is not
the case's 1 kPa) over their resolutions: the plateau pressure behind the
shock and the shock speed on the impact axis
(``sphpetsc.analysis.shock.measure_shock``) beside the materials' own
Hugoniot state (``material_hugoniot``: U_s = c0 + s u_p of flyer and
target, impedance-matched, whatever the scheme or relation under test),
computed here from each run's stored case; the energy at the end over
its start and the wall times; then the commits and how the runs were made.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.analysis.shock import material_hugoniot
from sphpetsc.analysis.tables import projection_label
from sphpetsc.cli import driver_parser, print_markdown, run_then_tabulate
from sphpetsc.errors import CaseError
from sphpetsc.schemes import SCHEMES, ExplicitScheme

#: the planar cases by name: the --sets of cases/planar_impact.toml's header
CASES: dict[str, list[str]] = {
    "al_al_1": [],
    "al_al_3.1": ["bodies.flyer.velocity=[0.0, -3100.0]"],
    "steel_al_1": ["bodies.flyer.material=steel", "materials.steel.Y0=1e3"],
    "steel_al_3.1": ["bodies.flyer.material=steel", "materials.steel.Y0=1e3", "bodies.flyer.velocity=[0.0, -3100.0]"],
}
#: the resolutions of the table [m]: the test's 0.25 mm, half and twice it
RESOLUTIONS = (5e-4, 2.5e-4, 1.25e-4)
#: [s/m] the projection's step per unit dx: 10 ns at 0.25 mm, c0 dt / dx = 0.21 for aluminium
DT_PER_DX = 4e-5
#: [s] numerics.dt of the explicit schemes' runs: above their stable step (E37 sets it)
EXPLICIT_DT_CAP = 1e-7
#: the case file's yield stress [Pa] (strength-free); a run with another is labelled
STRENGTH_FREE = 1e3
#: short names of the built-in materials
SHORT = {"aluminium": "Al", "steel": "steel"}


def scheme_label(case: dict) -> str:
    """The scheme of a stored case: the projection with its constraint and
    (compressible) its relation and shock dissipation (Pi alpha/beta of E38,
    or "no Pi"), an explicit scheme by name; the target's
    yield stress when it is not STRENGTH_FREE."""
    num = case["numerics"]
    scheme = num.get("scheme", SCHEMES.default)
    if scheme == "projection":
        scheme = f"projection, {projection_label(num)}"
    y0 = max(float(m["Y0"]) for m in case["materials"].values())
    return scheme if y0 <= STRENGTH_FREE else f"{scheme}, Y0 {y0 / 1e9:g} GPa"


def rows(runs: list[Path]) -> list[dict]:
    """One row per finished run directory (its metrics.json), with the
    materials' Hugoniot state of its case."""
    out = []
    for run in runs:
        path = run / "metrics.json"
        if not path.is_file():
            raise CaseError(f"{run}: no metrics.json (a finished run of a planar case)")
        m = json.loads(path.read_text())
        if "p_plateau_GPa" not in m:
            raise CaseError(f"{path}: not a planar impact's metrics (no p_plateau_GPa; the case needs measure.flyer)")
        case = m["case"]
        bodies = {b["name"]: b for b in case["bodies"]}
        flyer, target = bodies[case["measure"]["flyer"]], bodies[case["measure"]["target"]]
        p_h, speed_h = material_hugoniot(case)
        out.append({"run": str(run), "scheme": scheme_label(case),
                    "scheme_name": case["numerics"].get("scheme", SCHEMES.default),
                    "case": f"{SHORT.get(flyer['material'], flyer['material'])} on "
                            f"{SHORT.get(target['material'], target['material'])}, "
                            f"{abs(flyer['velocity'][1]) / 1e3:g} km/s",
                    "dx_mm": case["numerics"]["dx"] * 1e3, "dt_ns": 1e9 * m["t_end_s"] / m["steps"],
                    "p_plateau_GPa": m["p_plateau_GPa"], "p_hugoniot_GPa": p_h / 1e9,
                    "shock_speed_m_s": m["shock_speed_m_s"], "shock_speed_hugoniot_m_s": speed_h,
                    "energy_end": m["energy_end_over_start"], "wall_s": m["wall_s"],
                    "commit": m.get("git_revision"), "command": m.get("command"), "finished": m.get("finished_utc")})
    return out


def print_table(table: list[dict], each: bool = False) -> None:
    """The rows grouped by case (in the order given) and scheme (SCHEMES'
    order), the resolutions coarse to fine in each cell (``each``: one row
    per run, named by its directory), then the commits and the commands."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in table:
        groups.setdefault((r["case"], Path(r["run"]).name if each else r["scheme"]), []).append(r)
    cases, schemes = list(dict.fromkeys(r["case"] for r in table)), SCHEMES.names()
    groups = dict(sorted(groups.items(), key=lambda g: (cases.index(g[0][0]), schemes.index(g[1][0]["scheme_name"]),
                                                        g[0][1])))
    header = ["case", "run" if each else "scheme", "dx (mm)", "Hugoniot (GPa)", "plateau vs Hugoniot", "Hugoniot (m/s)",
              "shock speed vs Hugoniot", "mean dt (ns)", "E end (E0)", "wall (s)"]

    def each(rs: list[dict], text) -> str:
        return " / ".join(text(r) for r in rs)

    cells = []
    for (case, scheme), rs in groups.items():
        rs = sorted(rs, key=lambda r: -r["dx_mm"])
        cells.append([case, scheme, each(rs, lambda r: f"{r['dx_mm']:g}"), f"{rs[0]['p_hugoniot_GPa']:.4g}",
                      each(rs, lambda r: f"{100 * (r['p_plateau_GPa'] / r['p_hugoniot_GPa'] - 1):+.1f} %"),
                      f"{rs[0]['shock_speed_hugoniot_m_s']:.0f}",
                      each(rs, lambda r: f"{100 * (r['shock_speed_m_s'] / r['shock_speed_hugoniot_m_s'] - 1):+.1f} %"),
                      each(rs, lambda r: f"{r['dt_ns']:.3g}"), each(rs, lambda r: f"{r['energy_end']:.3f}"),
                      each(rs, lambda r: f"{r['wall_s']:.0f}")])
    commits = sorted({str(r["commit"]) for r in table})
    commands = sorted({r["command"] for r in table if r["command"]})
    note = [f"(the runs' commits: {', '.join(commits)}; each run's command is in its metrics.json"
            + (f", e.g. `{commands[0]}`)" if commands else ")")]
    print_markdown(header, cells, "\n".join(note))


def finished(paths: list[Path]) -> list[Path]:
    """The run directories of the arguments: each one holding a
    metrics.json, or the subdirectories (in name order) of one that does not."""
    out = []
    for path in paths:
        out += [path] if (path / "metrics.json").is_file() or not path.is_dir() else \
            sorted(p for p in path.iterdir() if p.is_dir())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("runs", nargs="*", type=Path, help="finished runs (or directories of them) to tabulate")
    ap.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES), help="the schemes to run (all)")
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES), help="the cases to run (all four)")
    ap.add_argument("--dx", nargs="+", type=float, default=list(RESOLUTIONS), help="the resolutions to run [m]")
    ap.add_argument("--out", default="runs/planar", help="parent of the runs' directories (default runs/planar)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--each", action="store_true", help="one row per run, named by its directory")
    args, petsc_args = ap.parse_known_args(argv)

    def planned() -> list[tuple[Path, list[str]]]:
        out = []
        for name in args.cases:
            for scheme in args.schemes:
                for dx in args.dx:
                    if issubclass(SCHEMES.get(scheme), ExplicitScheme):
                        step = [f"numerics.scheme={scheme}", "numerics.projection=incompressible",
                                f"numerics.dt={EXPLICIT_DT_CAP!r}"]
                    else:
                        step = [f"numerics.dt={DT_PER_DX * dx:.6g}"]
                    sets = [w for s in (*CASES[name], f"numerics.dx={dx:.6g}", *step) for w in ("--set", s)]
                    out.append((Path(args.out) / name / f"{scheme}_{dx * 1e3:g}",
                                ["cases/planar_impact.toml", *sets, *petsc_args]))
        return out

    return run_then_tabulate(finished(args.runs), planned, rows, lambda table: print_table(table, args.each),
                             args.json)


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
