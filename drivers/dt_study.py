#!/usr/bin/env python3
"""Time-step study: which dt gives the same benchmark lengths as a reference dt.

    mpirun -n 2 python drivers/dt_study.py cases/howell_ball_al_al_coarse.toml \
        --dt 1e-10 2.5e-10 5e-10 1e-9 2.5e-9 --out runs/dt_study [PETSc flags]
    python drivers/dt_study.py --table runs/dt_study/dt_*      # tabulate finished runs
    python drivers/dt_study.py --table runs/dt_study/dt_* --history [--keep]   # their lengths at every 1 us

Each dt is one `sphpetsc run` of the case (same code path) into OUT/dt_<dt>;
the table compares d_cra, L_exten, L_proj (cm) and the centre pressure at
1 us with the smallest fixed dt's run, and marks the dt within --tolerance
(cm). Runs whose step changes during the run (``numerics.dt_from``) are
tabulated with their changes and compared too, but only fixed-dt runs
count for the largest matching dt. Runs of the same dt keep the order
given, so the first is the reference and a perturbed copy of it (for
example ``--set 'bodies[1].velocity=[0.0, -3100.0031]'``) shows how far
the lengths move at a fixed step.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.analysis.lengths import LENGTHS
from sphpetsc.analysis.tables import dt_study_table
from sphpetsc.cli import driver_parser


def print_table(result: dict) -> None:
    """The study as a Markdown table, then the largest matching dt."""
    print(f"Reference dt {result['reference_dt_s']:.3g} s, tolerance {result['tolerance_cm']} cm (lengths in cm).")
    print()
    print("| run | dt (s) | steps | wall (s) | d_cra | L_exten | L_proj | p centre, 1 us (GPa) | max diff | within "
          "| dt changes |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in result["rows"]:
        p = r["p_center_1us_GPa"]
        changes = ", ".join(f"{dtk:.3g} s from {tk:.3g} s" for tk, dtk in r["dt_from"])
        print(f"| {Path(r['run']).name} | {r['dt_s']:.3g} | {r['steps']} | {r['wall_s']:.1f} | {r['d_cra_cm']:.3f} | {r['L_exten_cm']:.3f} | "
              f"{r['L_proj_cm']:.3f} | {'-' if p is None else f'{p:.2f}'} | {r['max_diff_cm']:.3f} | "
              f"{'yes' if r['matches_reference'] else 'no'} | {changes} |")
    print()
    print(f"largest dt matching the reference: {result['largest_matching_dt_s']:.3g} s "
          f"(the runs' commits: {', '.join(sorted({str(r['commit']) for r in result['rows']}))})")


HISTORY_FILE = "lengths_over_time.json"


def lengths_over_time(run: Path, every: float) -> dict[float, list[float]]:
    """The three lengths (cm) of a run at its snapshots every ``every`` [s]:
    measured from the snapshots, or read from the run's kept
    ``lengths_over_time.json`` (``--history --keep``) when it has none."""
    from sphpetsc.analysis.lengths import measure_case
    from sphpetsc.io import snapshots as io

    snaps = io.list_snapshots(run)
    if not snaps and (run / HISTORY_FILE).exists():
        kept = json.loads((run / HISTORY_FILE).read_text())
        return {float(t): v for t, v in kept.items() if round(float(t) / every, 6) == int(round(float(t) / every, 6))}
    out = {}
    for snap in snaps:
        t, fields, meta = io.read_snapshot(snap)
        k = round(t / every, 6)
        if t > 0 and k == int(k):
            m = measure_case(fields, meta["case"])
            out[t] = [m[key] for key in LENGTHS]
    return out


def history(runs: list[Path], every: float = 1e-6, keep: bool = False) -> str:
    """The three lengths (cm) of each run at its snapshots every ``every`` [s],
    as a Markdown table: where the runs of two steps part, and how; with
    ``keep`` each run's are also written to its lengths_over_time.json."""
    columns = {run: lengths_over_time(run, every) for run in runs}
    if keep:
        for run, rows in columns.items():
            (run / HISTORY_FILE).write_text(json.dumps({f"{t:.9g}": v for t, v in rows.items()}) + "\n")
    times = sorted({t for rows in columns.values() for t in rows})
    out = ["| run | " + " | ".join(f"{t * 1e6:g} us" for t in times) + " |", "|---" * (len(times) + 1) + "|"]
    for run in runs:
        cells = [" / ".join(f"{v:.2f}" for v in columns[run][t]) if t in columns[run] else "-" for t in times]
        out.append(f"| {Path(run).name} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("case", nargs="?", help="case file (with --dt)")
    ap.add_argument("--dt", type=float, nargs="+", default=[], help="the time steps to run [s]")
    ap.add_argument("--out", default="runs/dt_study", help="parent of the runs' directories (default runs/dt_study)")
    ap.add_argument("--table", nargs="+", type=Path, help="tabulate finished run directories")
    ap.add_argument("--tolerance", type=float, default=0.05, help="cm (default 0.05)")
    ap.add_argument("--json", action="store_true", help="print the table as JSON")
    ap.add_argument("--history", action="store_true", help="with --table: the lengths (d_cra / L_exten / "
                                                            "L_proj, cm) of each run at its snapshots every --every")
    ap.add_argument("--every", type=float, default=1e-6, help="the history's interval [s] (default 1e-6)")
    ap.add_argument("--keep", action="store_true", help="with --history: also write each run's lengths to its "
                                                        "lengths_over_time.json (read when it has no snapshots)")
    args, petsc_args = ap.parse_known_args(argv)
    runs = list(args.table or [])
    if not runs:
        if not args.case or not args.dt:
            ap.error("give CASE and --dt values, or --table RUN_DIRS")
        from sphpetsc.cli import main as sphpetsc_main

        for dt in args.dt:
            out = Path(args.out) / f"dt_{dt:g}"
            status = sphpetsc_main(["run", args.case, "--out", str(out), "--set", f"numerics.dt={dt!r}",
                                    *petsc_args])
            if status:
                return status
            runs.append(out)
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank:
            return 0
    if args.history:
        print(history(runs, args.every, args.keep))
        return 0
    result = dt_study_table(runs, args.tolerance)
    print(json.dumps(result, indent=2) if args.json else "", end="")
    if not args.json:
        print_table(result)
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
