#!/usr/bin/env python3
"""The planar-impact figures of finished runs, beside Rankine-Hugoniot, as a Markdown table.

    python drivers/shock_report.py runs/val/planar_*                 # run directories
    python drivers/shock_report.py docs/data/planar/*                # their kept metrics.json

Each argument is a run directory of a planar case (``cases/planar_impact.toml``:
``measure.flyer``) or a directory holding only its ``metrics.json``. Per run:
the projection and the pressure-density relation of the Rankine-Hugoniot
reference (the scheme's ``shock_relation``: the projection's
``numerics.pressure_density``, an explicit scheme's Hugoniot), dx, dt and the acoustic
Courant number c0 dt / dx, the plateau pressure behind the shock and the
shock speed on the impact axis (``sphpetsc.analysis.shock.measure_shock``) beside the
Rankine-Hugoniot values of the relation, the yield stress, the energy over
its start at the end, and the wall time; then the commit and command of each.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.cli import driver_parser
from sphpetsc.errors import CaseError
from sphpetsc.schemes import SCHEMES


def row(name: str, m: dict) -> str:
    """One table row of a run's ``metrics.json`` content ``m``."""
    num, case = m["case"]["numerics"], m["case"]
    materials = case["materials"]
    flyer = next(b for b in case["bodies"] if b["name"] == case["measure"]["flyer"])
    mat = materials[flyer["material"]]
    projection = num.get("projection", "incompressible")
    numerics = CaseView(case).numerics
    relation = SCHEMES.get(numerics.scheme).shock_relation(numerics)

    def versus(value, reference) -> str:
        return "-" if value is None else f"{value:.4g} | {100 * (value / reference - 1):+.1f} %"

    return (f"| {name} | {projection} | {relation} | {num['dx'] * 1e3:g} | {num['dt'] * 1e9:g} | "
            f"{mat['c0'] * num['dt'] / num['dx']:.2f} | {versus(m['p_plateau_GPa'], m['p_rankine_hugoniot_GPa'])} | "
            f"{m['p_rankine_hugoniot_GPa']:.4g} | "
            f"{versus(m['shock_speed_m_s'], m['shock_speed_rankine_hugoniot_m_s'])} | "
            f"{m['shock_speed_rankine_hugoniot_m_s']:.4g} | {mat['Y0'] / 1e9:g} | "
            f"{m['energy_end_over_start']:.3f} | {m['wall_s']:.1f} |")


def table(runs: list[tuple[str, dict]]) -> str:
    """The Markdown table of the runs, then each run's commit and command."""
    out = ["| run | projection | relation | dx (mm) | dt (ns) | c0 dt/dx | plateau (GPa) | vs RH | RH (GPa) | "
           "shock speed (m/s) | vs RH | RH (m/s) | Y0 (GPa) | E end (E0) | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    out += [row(name, m) for name, m in runs]
    out += ["", "Commits, finishing times (UTC) and commands:", ""]
    out += [f"- {name}: `{m['git_revision']}`, {m.get('finished_utc') or '-'}, `{m.get('command') or '-'}`"
            for name, m in runs]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("runs", nargs="+", type=Path, help="run directories (or directories of their metrics.json)")
    args = ap.parse_args(argv)
    runs = []
    for run in args.runs:
        path = run / "metrics.json"
        if not path.is_file():
            raise CaseError(f"{run}: no metrics.json (a finished run of a planar case)")
        metrics = json.loads(path.read_text())
        if "p_plateau_GPa" not in metrics:
            raise CaseError(f"{path}: not a planar impact's metrics (no p_plateau_GPa; the case needs measure.flyer)")
        runs.append((run.name, metrics))
    print(table(runs))
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
