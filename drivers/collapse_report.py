#!/usr/bin/env python3
"""The annulus collapse (cases/annulus_collapse.toml) of finished runs against
its closed form, as a Markdown table.

    python drivers/collapse_report.py runs/annulus_collapse [RUN ...] [--save DIR] [--json]
    python drivers/collapse_report.py docs/data/collapse      # the kept summaries (the table of docs/VALIDATION.md)

Per run, at its last snapshot (sphpetsc/analysis/collapse.py): the settings that
differ from the defaults, dx, the inner radius, the accumulated plastic
strain over the strain the particles' positions imply (all particles, and
the outermost two rows of particles at each surface), the plastic work over
its closed form for that inner radius, the spread of the particles' area
change, and the energy (kinetic + elastic + plastic work) at the end over
the start; then the command of each run. Each argument is a run directory,
a summary JSON file that ``--save DIR`` wrote (DIR/<run>.json) or a
directory of them.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from sphpetsc.cli import report_driver
from sphpetsc.setup.case import changed_settings

def report(run: Path) -> dict:
    """The collapse figures of one finished run directory. Serial."""
    from sphpetsc.analysis import collapse
    from sphpetsc.io import snapshots as io
    from sphpetsc.errors import CaseError

    snaps = io.list_snapshots(run)
    if len(snaps) < 2:
        raise CaseError(f"{run}: fewer than two snapshots (snap_*.h5); run the case first")
    _, first, meta = io.read_snapshot(snaps[0])
    t, last, _ = io.read_snapshot(snaps[-1])
    case = meta["case"]
    rings = [b for b in case["bodies"] if b["shape"] == "annulus" and "radial" in b]
    if len(rings) != 1:
        raise CaseError(f"{run}: not an annulus collapse (one annulus body with a radial velocity field)")
    ring = rings[0]
    num = case["numerics"]
    dx = num["dx"]
    order0, order = np.argsort(first["gid"]), np.argsort(last["gid"])
    x0, x, eps_p = first["x"][order0], last["x"][order], last["eps_p"][order]
    vol0 = np.full(len(x0), dx * dx)
    y0 = case["materials"][ring["material"]]["Y0"]
    a0, b0 = ring["inner_radius"], ring["outer_radius"]
    r0 = np.hypot(*(x0 - ring["centre"]).T)
    surface = (r0 < a0 + 2 * dx) | (r0 > b0 - 2 * dx)  # the outermost two rows of particles at each surface
    out = collapse.collapse_check(x0, x, eps_p, vol0, ring["centre"], y0, a0, b0, surface)
    metrics = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").exists() else {}
    out.update(t_s=t, dx_m=dx, settings=changed_settings(num), command=metrics.get("command", "-"),
               energy_end_over_start=metrics.get("energy_end_over_start"),
               energy_max_over_start=metrics.get("energy_max_over_start"))
    return out


def table(rows: list[tuple[str, dict]]) -> str:
    """The Markdown table of the runs, then each run's command."""
    out = ["| run | settings | dx (mm) | t (us) | inner radius (mm) | eps_p / positions | surface rows | "
           "W / closed form | area change spread | E end / max (E0) |", "|---" * 10 + "|"]
    for name, r in rows:
        energy = "-" if r["energy_end_over_start"] is None else \
            f"{r['energy_end_over_start']:.3f} / {r['energy_max_over_start']:.3f}"
        out.append(f"| {name} | {r['settings']} | {r['dx_m'] * 1e3:g} | {r['t_s'] * 1e6:g} | "
                   f"{r['inner_radius_m'] * 1e3:.3f} | {r['plastic_strain_over_positions']:.3f} | "
                   f"{r['surface_strain_over_positions']:.3f} | "
                   f"{r['plastic_work_J_per_m'] / r['plastic_work_closed_form_J_per_m']:.3f} | "
                   f"{r['area_change_spread']:.2f} | {energy} |")
    out += ["", "Commands:", ""] + [f"- {name}: `{r['command']}`" for name, r in rows]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    return report_driver(__doc__, report, table, argv)


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
