#!/usr/bin/env python3
"""The standard solid cases beyond the benchmark, run and tabulated.

    mpirun -n 2 python drivers/case_table.py [--cases gms_rings ring_wall taylor_bar] [--out runs/cases]
    python drivers/case_table.py --table RUN_DIR ...      # tabulate finished runs

Each case is one `sphpetsc run cases/<case>.toml --out OUT/<case>` (extra
``--set`` and PETSc flags go to every run). The table has, per run: the
case, its scheme and dx, the particles, the figures of its
``measure.kind`` (sphpetsc.analysis.motion: a rebound's speed, restitution, contact
time, pieces and smallest inner radius; a Taylor bar's length and foot
width against the initial ones, its largest plastic strain, and the flow
stress Taylor's theory infers from its lengths beside the plane-strain
flow stress 2 Y0 / sqrt(3)), the
energy at the end and its largest (over the start's), the share of
particles paired closer than dx/2 at the end, the closest pair over all
snapshots, the steps, the wall time and the rank count; a row is named
by its run directory (a variant's name says what it changed).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.cli import driver_parser, energy_cell, print_markdown, run_then_tabulate, share_cell

CASES = ("gms_rings", "ring_wall", "taylor_bar")


def figures(m: dict) -> str:
    """The run's own figures as one cell."""
    kind = m["case"]["measure"].get("kind")
    if kind == "rebound":
        contact = m.get("contact_time_s")
        inner = m.get("min_inner_radius_m")
        return (f"rebound {m['rebound_speed_m_s']:.1f} m/s, restitution {m['restitution']:.3f}, contact "
                f"{'-' if contact is None else f'{contact * 1e6:.0f} us'}, pieces {m['fragments_max']} "
                f"(stray particles {m.get('stray_max', '-')})"
                + ("" if inner is None else f", inner radius down to {inner * 1e3:.1f} mm"))
    if kind == "taylor":
        bar = next(b for b in m["case"]["bodies"] if any(b["velocity"]))
        y0 = m["case"]["materials"][bar["material"]]["Y0"]
        # a round rod's (RZ or 3D) uniaxial flow stress is Y0; a plane-strain bar's 2 Y0 / sqrt 3
        rod = m["case"]["numerics"].get("geometry", "plane_strain") != "plane_strain"
        flow = f"Y0 = {y0 / 1e9:.2f}" if rod else f"2 Y0 / sqrt 3 = {2.0 / 3.0 ** 0.5 * y0 / 1e9:.2f}"
        taylor = m.get("taylor_yield_Pa")
        return (f"length {m['final_length_m'] * 1e3:.2f} of {m['initial_length_m'] * 1e3:.2f} mm "
                f"({m['length_ratio']:.3f}), foot {m['foot_width_m'] * 1e3:.2f} of {m['initial_width_m'] * 1e3:.2f} mm, "
                f"eps_p up to {m['max_plastic_strain']:.2f}, Taylor's flow stress "
                f"{'-' if taylor is None else f'{taylor / 1e9:.2f}'} GPa ({flow})")
    return "-"


def rows(runs: list[Path]) -> list[dict]:
    """One row per run directory (its metrics.json)."""
    out = []
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        num = m["case"]["numerics"]
        history = m.get("particle_order_over_time", {}).get("rows", [])
        closest = [r[2] for r in history if r[2] is not None]
        out.append({"run": str(run), "case": m["case"]["case"]["name"], "scheme": num.get("scheme", "projection"),
                    "dx_mm": num["dx"] * 1e3, "particles": m["n_particles"], "figures": figures(m),
                    "energy": [m.get("energy_end_over_start"), m.get("energy_max_over_start")],
                    "paired": m.get("share_nearest_below_half_dx"),
                    "closest_over_dx": min(closest) if closest else None,
                    "steps": m["steps"], "wall_s": m["wall_s"], "ranks": m["ranks"], "commit": m.get("git_revision")})
    return out


def print_table(table: list[dict]) -> None:
    """The rows as a Markdown table."""
    header = ("run", "scheme", "dx (mm)", "particles", "figures", "E end / max (E0)", "paired at the end",
              "closest pair (dx)", "steps", "wall (s)", "ranks")
    cells = [(Path(r["run"]).name, r["scheme"], f"{r['dx_mm']:g}", r["particles"], r["figures"], energy_cell(r["energy"]),
              share_cell(r["paired"]), "-" if r["closest_over_dx"] is None else f"{r['closest_over_dx']:.2f}",
              r["steps"], f"{r['wall_s']:.0f}", r["ranks"]) for r in table]
    print_markdown(header, cells, f"(the runs' commits: {', '.join(sorted({str(r['commit']) for r in table}))})")


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES), help="the cases to run (all)")
    ap.add_argument("--out", default="runs/cases", help="parent of the runs' directories (default runs/cases)")
    ap.add_argument("--table", nargs="+", type=Path, help="tabulate finished run directories")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args, extra = ap.parse_known_args(argv)
    planned = lambda: [(Path(args.out) / case, [f"cases/{case}.toml", *extra]) for case in args.cases]
    return run_then_tabulate(args.table or [], planned, rows, print_table, args.json)

if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
