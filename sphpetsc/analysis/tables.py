"""Tables of benchmark results and finished runs that more than one driver
prints: the benchmark's milliseconds per step by phase (drivers/bench_summary.py,
drivers/bench_compare.py) and the time-step study's runs compared with the
smallest fixed dt's (drivers/dt_study.py, drivers/projection_table.py);
and the label of a run's projection (drivers/validation_report.py,
drivers/shock_report.py, drivers/projection_table.py).

Serial, on plain data: the JSON of drivers/bench_step.py, and the
``metrics.json`` of run directories.
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.analysis.lengths import LENGTHS


def projection_label(numerics: dict) -> str:
    """The projection of a resolved case's ``numerics``: "incompressible",
    or "compressible (RELATION, Pi ALPHA/BETA)" with its shock dissipation
    (E38; "no Pi" at [0, 0], and for a record older than the setting)."""
    projection = numerics.get("projection", "incompressible")
    if projection == "incompressible":
        return projection
    viscosity = numerics.get("shock_viscosity", (0.0, 0.0))
    pi = f"Pi {viscosity[0]:g}/{viscosity[1]:g}" if any(viscosity) else "no Pi"
    return f"{projection} ({numerics['pressure_density']}, {pi})"


def median(rows: list[dict], key: str) -> float:
    """The median of ``key`` over ``rows``."""
    return statistics.median(r[key] for r in rows)


def phase_table(runs: dict[str, list[dict]]) -> list[str]:
    """The Markdown lines of the milliseconds per step of each phase, then
    the PPE's and the rest's share, the throughput, memory and size: one
    column per label of ``runs`` (its bench_step JSON results, medians of
    the repeats; labels with no results left out)."""
    labels = [k for k, rows in runs.items() if rows]
    lines = ["| phase (ms/step) | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    names = runs[labels[0]][0]["phases"]
    for name in names:
        cells = [f"{statistics.median(r['phases'][name] for r in runs[k]) * 1e3:.1f}" for k in labels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    for key, label in (("ppe_s_per_step", "**PPE setup + solve**"),
                       ("other_s_per_step", "**everything else**"), ("wall_s_per_step", "wall per step")):
        lines.append(f"| {label} | " + " | ".join(f"{median(runs[k], key) * 1e3:.1f}" for k in labels) + " |")
    for key, label, digits in (("ppe_iterations_per_step", "PPE iterations per step", 1),
                               ("ppe_setups_per_step", "PPE set-ups per step", 2)):
        if all(key in r for k in labels for r in runs[k]):
            lines.append(f"| {label} | " + " | ".join(
                f"{median(runs[k], key):.{digits}f}" for k in labels) + " |")
    lines.append("| particle-steps per second | "
                 + " | ".join(f"{median(runs[k], 'particle_steps_per_s'):.3g}" for k in labels) + " |")
    lines.append("| peak RSS per rank (MB) | " + " | ".join(
        ", ".join(f"{x:.0f}" for x in runs[k][0]["peak_rss_mb_per_rank"]) for k in labels) + " |")
    lines.append("| particles, ranks | " + " | ".join(
        f"{runs[k][0]['n_particles']}, {runs[k][0]['ranks']}" for k in labels) + " |")
    lines.append("| walls of the runs (ms/step) | " + " | ".join(
        ", ".join(f"{r['wall_s_per_step'] * 1e3:.1f}" for r in runs[k]) for k in labels) + " |")
    return lines


def dt_study_table(runs: list[Path], tolerance: float) -> dict:
    """The time-step study of run directories: rows per run, sorted by dt (a
    fixed-dt run before one with the same first dt that changes it; runs
    alike in both in the order given), each run's lengths (cm) compared with
    the first run of the smallest fixed dt, within ``tolerance`` (cm) or
    not, and the largest fixed dt within it."""
    runs_by_dt = []  # (numerics of the run's case, its row)
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        num = CaseView(m["case"], source=run / "metrics.json").numerics
        runs_by_dt.append((num, {"run": str(run), "dt_s": num.dt, "dt_from": num.dt_from,
                                 "steps": m["steps"], "wall_s": m["wall_s"],
                                 "p_center_1us_GPa": m.get("p_center_1us_GPa"), "commit": m.get("git_revision"),
                                 **{k: m[k] for k in LENGTHS}}))
    runs_by_dt.sort(key=lambda run: (run[0].dt, len(run[0].dt_from)))
    rows = [row for _, row in runs_by_dt]
    ref = rows[0]
    for r in rows:
        r["max_diff_cm"] = max(abs(r[k] - ref[k]) for k in LENGTHS)
        r["matches_reference"] = r["max_diff_cm"] <= tolerance
    largest = max((num.dt for num, r in runs_by_dt if r["matches_reference"] and not num.dt_from),
                  default=ref["dt_s"])
    return {"reference_dt_s": ref["dt_s"], "tolerance_cm": tolerance, "rows": rows,
            "largest_matching_dt_s": largest}
