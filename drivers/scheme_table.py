#!/usr/bin/env python3
"""The method paper's comparison: every scheme on the Howell-Ball case, beside the row it quotes.

    mpirun -n 2 python drivers/scheme_table.py [--resolution coarse|paper] [--pair al_al|steel_al] \
        [--schemes projection sav1 ...] [--out runs/schemes] [PETSc flags]
    python drivers/scheme_table.py --table RUN_DIR ...      # tabulate finished runs

Each scheme is one `sphpetsc run` of cases/howell_ball_<pair>[_coarse].toml
with ``--set numerics.scheme=<scheme>`` into OUT/<pair>_<resolution>/<scheme>.
The explicit schemes step at their own stable step (E37, docs/SCHEMES.md 1);
the case's step, the projection's, would only cap it, so they run with
``numerics.dt`` = EXPLICIT_DT_CAP instead. The projection runs at its
validated step: the coarse case's 0.25 ns, and at the paper's resolution
the schedule of docs/VALIDATION.md (PAPER_SCHEDULE: 0.25 ns, 4 ns from 5 us). The table has, per run: the three
lengths (cm), the centre pressure at 1 us, the share of particles whose
nearest neighbour is closer than dx/2 at the end (clumping), the energy at
the end and its largest (over the start's), the steps, the wall time and
the rank count; and for Al-Al the row the method paper
quotes for the scheme (sphpetsc.analysis.lengths.REFERENCE) with the largest difference
from it. Steel-Al has no quoted rows here.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.analysis.lengths import LENGTHS, REFERENCE, SHARE_MARK, marked, share_note, share_of, share_text
from sphpetsc.cli import driver_parser, energy_cell, print_markdown, run_then_tabulate, share_cell
from sphpetsc.schemes import SCHEMES, ExplicitScheme

#: [s] numerics.dt of the explicit schemes' runs: above their stable step
#: (E37: about 6 ns at 0.25 mm, 2.5 ns at 0.1 mm), so that E37 sets it
EXPLICIT_DT_CAP = 1e-7
#: the projection's validated schedule at the paper's resolution (docs/VALIDATION.md)
PAPER_SCHEDULE = ["--set", "numerics.dt=2.5e-10", "--set", "numerics.dt_from=[[5e-6, 4e-9]]"]
#: short names of the built-in materials in the table's pair column
SHORT = {"aluminium": "Al", "steel": "steel"}
#: the row the method paper quotes for each scheme (Al-Al), by numerics.scheme
QUOTED = {"projection": "SPH-projection", "sav1": "SAV1", "sav2": "SAV2", "bal": "BAL", "mon": "MON", "con": "CON"}


def case_path(pair: str, resolution: str) -> str:
    """The case file of a material pair and a resolution."""
    return f"cases/howell_ball_{pair}{'_coarse' if resolution == 'coarse' else ''}.toml"


def rows(runs: list[Path]) -> list[dict]:
    """One row per finished run directory (its metrics.json), beside the
    quoted row of its scheme when the run is Al on Al (projectile-target,
    the case's measure bodies)."""
    out = []
    references = {r.key: r for r in REFERENCE}
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        case = m["case"]
        scheme = case["numerics"].get("scheme", SCHEMES.default)
        materials = {b["name"]: b["material"] for b in case["bodies"]}
        measure = case.get("measure", {})
        pair = "-".join(SHORT.get(materials.get(measure.get(k)), str(materials.get(measure.get(k))))
                        for k in ("projectile", "target"))
        al_al = pair == "Al-Al"
        quoted = references[QUOTED[scheme]] if al_al else None
        row = {"run": str(run), "scheme": scheme, "pair": pair, "dx_mm": case["numerics"]["dx"] * 1e3,
               **{k: m[k] for k in LENGTHS}, "projectile_share": share_of(m)[0],
               "projectile_share_derived": share_of(m)[1], "projectile_share_text": share_text(m),
               "marked": marked(m), "projectile_extent_p01_p99_cm": m.get("projectile_extent_p01_p99_cm"),
               "p_center_1us_GPa": m.get("p_center_1us_GPa"),
               "paired": m.get("share_nearest_below_half_dx"),
               "energy": [m.get("energy_end_over_start"), m.get("energy_max_over_start")],
               "steps": m["steps"], "wall_s": m["wall_s"],
               "ranks": m["ranks"], "commit": m.get("git_revision"),
               "quoted": None if quoted is None else [getattr(quoted, k) for k in LENGTHS]}
        row["max_diff_cm"] = None if quoted is None else max(abs(row[k] - q) for k, q in zip(LENGTHS, row["quoted"]))
        out.append(row)
    return out


def print_table(table: list[dict]) -> None:
    """The rows as a Markdown table."""
    header = ("scheme", "pair", "dx (mm)", "d_cra", "L_exten", "L_proj", "projectile in cluster",
              "projectile p1-p99", "p centre, 1 us (GPa)", "paired at 8 us",
              "E end / max (E0)", "steps", "wall (s)", "ranks", "quoted d_cra / L_exten / L_proj", "largest difference")
    cells = []
    for r in table:
        p = r["p_center_1us_GPa"]
        quoted = "-" if r["quoted"] is None else " / ".join(f"{q:.1f}" for q in r["quoted"])
        mark = SHARE_MARK if r["marked"] else ""
        extent = r["projectile_extent_p01_p99_cm"]
        cells.append((r["scheme"], r["pair"], f"{r['dx_mm']:g}", *(f"{r[k]:.2f}{mark}" for k in LENGTHS),
                      r["projectile_share_text"], "n/a" if extent is None else f"{extent:.2f}",
                      "-" if p is None else f"{p:.2f}", share_cell(r["paired"]), energy_cell(r["energy"]), r["steps"],
                      f"{r['wall_s']:.0f}", r["ranks"], quoted,
                      "-" if r["max_diff_cm"] is None else f"{r['max_diff_cm']:.2f}"))
    notes = share_note([(r["projectile_share"], r["projectile_share_derived"]) for r in table])
    print_markdown(header, cells, "\n".join([f"(lengths in cm; the runs' commits: "
                                             f"{', '.join(sorted({str(r['commit']) for r in table}))})", *notes]))


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("--resolution", choices=("coarse", "paper"), default="coarse",
                    help="dx 0.25 mm (coarse, the default) or the paper's 0.1 mm")
    ap.add_argument("--pair", choices=("al_al", "steel_al"), default="al_al", help="the material pair (al_al)")
    ap.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES), help="the schemes to run (all)")
    ap.add_argument("--out", default="runs/schemes", help="parent of the runs' directories (default runs/schemes)")
    ap.add_argument("--table", nargs="+", type=Path, help="tabulate finished run directories")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args, petsc_args = ap.parse_known_args(argv)

    def planned() -> list[tuple[Path, list[str]]]:
        out = []
        for scheme in args.schemes:
            if issubclass(SCHEMES.get(scheme), ExplicitScheme):  # (E37 sets its step)
                step = ["--set", f"numerics.dt={EXPLICIT_DT_CAP!r}"]
            else:
                step = PAPER_SCHEDULE if args.resolution == "paper" else []
            out.append((Path(args.out) / f"{args.pair}_{args.resolution}" / scheme,
                        [case_path(args.pair, args.resolution), "--set", f"numerics.scheme={scheme}", *step,
                         *petsc_args]))
        return out

    return run_then_tabulate(args.table or [], planned, rows, print_table, args.json)

if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
