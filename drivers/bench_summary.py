#!/usr/bin/env python3
"""Medians of the benchmark JSON files of drivers/run_benchmarks.sh, and the
performance targets they decide, as Markdown.

    python drivers/bench_summary.py runs/bench                       # everything
    python drivers/bench_summary.py docs/data/bench --part phases    # one part (phases, targets, solver)
    python drivers/bench_summary.py docs/data/bench --plot docs/img/phases.png   # also the plot by phase
    python drivers/bench_summary.py docs/data/bench/speed --part compare --sets window steps run
    python drivers/bench_summary.py docs/data/bench/per_pair --part per_pair

DIR holds the JSON files of one benchmark set: paper_1rank_*, paper_2rank_*,
double_2rank_* and concurrent_1rank_* (drivers/bench_step.py --json),
mem_N / mem_4N / mem_16N, and solver_study_2rank_* (drivers/solver_study.py
--json; ``--study NAME ...`` reads NAME_* instead, several side by side,
e.g. solver_study_2rank solver_study_compressible_2rank). Parts: ``phases``, the seconds per step of each phase (median of
the repeats); ``targets``, the figures that decide the performance targets
(a-e, docs/BENCHMARKS.md); ``solver``, the solver study's option sets;
``compare``, the runs of drivers/bench_compare.py kept in DIR's subfolders
``--sets`` (A_*.json, B_*.json each): the phases of its bench_step windows
side by side, then a line per set of whole runs (``--run``: wall and
processor time, medians, and the load average); ``per_pair``, the cost per
pair of DIR's 2D and 3D windows (2d_*.json, 3d_*.json, bench_step.py --json
of an explicit scheme; large2d_*.json, 2D windows at about the 3D one's
pairs per rank, beside them when present): pairs per rank and per particle,
nanoseconds per pair per step of the pair phases and of the pair search,
and ms/step.
"""
from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path
from typing import Sequence

from sphpetsc.analysis.tables import median, phase_table
from sphpetsc.cli import driver_parser
from sphpetsc.schemes.timestep import VALIDATED_DT_FROM

T_END = 8e-6  # s, the benchmark's measuring time
#: the phases whose work is a pass over the pairs every step (--part per_pair);
#: the pair search, once per rebuild, apart
PER_PAIR, SEARCH = ("pair geometry", "stress step", "continuity"), "pair search"
(T_SWITCH, DT_LATE), = VALIDATED_DT_FROM  # s: the validated schedule's longer step dt from t


def load(out: Path, stem: str) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted(out.glob(f"{stem}_*.json"))]


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("out", nargs="?", type=Path, default=Path("runs/bench"), help="the set's directory")
    ap.add_argument("--part", choices=("phases", "targets", "solver", "compare", "per_pair"),
                    help="print only this part")
    ap.add_argument("--sets", nargs="+", default=[], help="with --part compare: DIR's subfolders of "
                    "bench_compare.py runs")
    ap.add_argument("--plot", type=Path, metavar="PNG", help="also plot the seconds per step by phase")
    ap.add_argument("--study", nargs="+", default=["solver_study_2rank"],
                    help="the solver studies' file prefixes, side by side (default solver_study_2rank)")
    args = ap.parse_args(argv)
    out = args.out
    if args.part == "compare":
        return print_comparison(out, args.sets)
    if args.part == "per_pair":
        return print_per_pair(out)
    runs = {"paper, 1 rank": load(out, "paper_1rank"), "paper, 2 ranks": load(out, "paper_2rank"),
            "double, 2 ranks": load(out, "double_2rank")}
    if not runs["paper, 1 rank"]:
        print(f"bench_summary.py: error: no benchmark results (paper_1rank_*.json) in {out}", file=sys.stderr)
        return 2
    if args.plot:
        from sphpetsc.analysis.plot import plot_phases

        plot_phases({k: {name: statistics.median(r["phases"][name] for r in rows) for name in rows[0]["phases"]}
                     for k, rows in runs.items() if rows}, args.plot)
    if args.part in (None, "phases"):
        print("\n".join(phase_table(runs)))
    if args.part in (None, "targets"):
        print_targets(out, runs)
    if args.part in (None, "solver"):
        print_solver_study(out, args.study)
    return 0


def print_targets(out: Path, runs: dict[str, list[dict]]) -> None:
    """The lines that decide targets b-e (and a, from the solver study)."""
    one, two = median(runs["paper, 1 rank"], "wall_s_per_step"), median(runs["paper, 2 ranks"], "wall_s_per_step")
    p2 = runs["paper, 2 ranks"]
    print(f"b. other {median(p2, 'other_s_per_step') * 1e3:.1f} vs PPE {median(p2, 'ppe_s_per_step') * 1e3:.1f} "
          f"ms/step on 2 ranks: {'met' if median(p2, 'other_s_per_step') <= median(p2, 'ppe_s_per_step') else 'not met'}")
    print(f"c1. strong scaling {one / two:.2f}x (target 1.8x)")
    both = load(out, "concurrent_1rank")
    if both:
        shared = median(both, "wall_s_per_step")
        print(f"   two 1-rank runs at once: {shared * 1e3:.1f} ms/step each against {one * 1e3:.1f} alone "
              f"({100 * (shared / one - 1):+.0f} %): perfect scaling on this machine would be {2 * one / shared:.2f}x")
    if runs["double, 2 ranks"]:
        d = median(runs["double, 2 ranks"], "wall_s_per_step")
        print(f"c2. 2 ranks on 2N {d * 1e3:.1f} vs 1 rank on N {one * 1e3:.1f} ms/step: {100 * (d / one - 1):+.0f} % "
              f"(target within 15 %)")
    dt = runs["paper, 2 ranks"][0]["dt_s"]
    steps, early, late = round(T_END / dt), round(T_SWITCH / dt), round((T_END - T_SWITCH) / DT_LATE)
    print(f"e. 8 us at dt {dt:g} s: {steps} steps x {two * 1e3:.1f} ms = {steps * two / 60:.1f} min on 2 ranks "
          f"(target 15 min; the step cost varies through a run: see the full run); the validated schedule "
          f"({DT_LATE:g} s from {T_SWITCH:g} s): {early} steps x {two * 1e3:.1f} ms = "
          f"{early * two / 60:.1f} min, plus {late} longer steps that this window does not time")
    mem = {k: json.loads((out / f"{k}.json").read_text()) for k in ("mem_N", "mem_4N", "mem_16N")
           if (out / f"{k}.json").exists()}
    if len(mem) == 3:
        n = [mem[k]["n_particles"] for k in ("mem_N", "mem_4N", "mem_16N")]
        rss = [mem[k]["peak_rss_mb_per_rank"][0] for k in ("mem_N", "mem_4N", "mem_16N")]
        inc = [(rss[k + 1] - rss[k]) * 1024 / (n[k + 1] - n[k]) for k in range(2)]
        print(f"d. peak RSS {rss[0]:.0f} / {rss[1]:.0f} / {rss[2]:.0f} MB at N = {n[0]} / {n[1]} / {n[2]}: "
              f"{inc[0]:.1f} and {inc[1]:.1f} kB per added particle")
    studies = load(out, "solver_study_2rank")
    if studies:
        each = ", ".join(f"{s['speedup_default_vs_point']:.0f}" for s in studies)
        print(f"a. default vs point iteration: {median(studies, 'speedup_default_vs_point'):.0f}x "
              f"(median of {len(studies)} studies: {each}; target 100x)")


def print_comparison(out: Path, sets: Sequence[str]) -> int:
    """The phases (ms/step) of bench_compare.py's windows kept in ``out``'s
    subfolders ``sets``, A and B of each side by side, then one line per set
    of whole runs; 2 if a set holds no runs."""
    found = {name: {x: load(out / name, x) for x in "AB"} for name in sets}
    empty = [name for name, sides in found.items() if not all(sides.values())]
    if empty or not sets:
        print(f"bench_summary.py: error: no bench_compare runs (A_*.json and B_*.json) in "
              f"{', '.join(str(out / name) for name in empty) or out}; give --sets", file=sys.stderr)
        return 2
    windows = {f"{name}, {x}": rows for name, sides in found.items() for x, rows in sides.items()
               if "phases" in rows[0]}
    if windows:
        print("\n".join(phase_table(windows)))
    for name, sides in found.items():
        if "phases" not in sides["A"][0]:
            a, b = (sides[x] for x in "AB")
            loads = [v for rows in (a, b) for r in rows for v in r["load_1min"] if v is not None]
            each = [", ".join(f"{r['wall_s']:.1f}" for r in rows) for rows in (a, b)]
            print(f"{name}: A {a[0]['git_revision']} {median(a, 'wall_s'):.1f} s, B {b[0]['git_revision']} "
                  f"{median(b, 'wall_s'):.1f} s wall (medians of {len(a)} and {len(b)}, B / A = "
                  f"{median(b, 'wall_s') / median(a, 'wall_s'):.3f}; runs {each[0]} and {each[1]} s); "
                  f"processor time of the ranks "
                  f"{median(a, 'cpu_time_s'):.1f} and {median(b, 'cpu_time_s'):.1f} s; {a[0]['steps']} and "
                  f"{b[0]['steps']} steps on {a[0]['ranks']} ranks; load average "
                  f"{min(loads):.2f}-{max(loads):.2f}")
    return 0


def pair_costs(run: dict) -> dict[str, float]:
    """One bench_step.py window's pairs per rank (owned-owned and owned-ghost),
    pairs per owned particle, nanoseconds per pair per step of each pair
    phase, of the three, of the pair search, and its wall ms/step; a phase's
    cost per pair is its time summed over the ranks over their pairs."""
    ranks = run["per_rank"]
    pairs = sum(r["pairs"] for r in ranks)
    ns = {name: 1e9 * sum(r["phases"][name] for r in ranks) / pairs for name in (*PER_PAIR, SEARCH)}
    return {"pairs per rank": pairs / len(ranks), "pairs per particle": pairs / sum(r["n_owned"] for r in ranks),
            **{f"{name} (ns/pair/step)": ns[name] for name in PER_PAIR},
            "the three (ns/pair/step)": sum(ns[name] for name in PER_PAIR),
            f"{SEARCH} (ns/pair/step)": ns[SEARCH], "wall (ms/step)": 1e3 * run["wall_s_per_step"]}


def print_per_pair(out: Path) -> int:
    """The cost per pair of the 2D and 3D windows in ``out`` (2d_*.json,
    3d_*.json), and of 2D windows at about the 3D one's pairs per rank when
    there are some (large2d_*.json: the same cost at the same arrays'
    length): a line naming them, then :func:`pair_costs`' medians side by
    side and 3D over each 2D set; 2 if the 2D or the 3D set is empty."""
    runs = {dim: load(out, dim) for dim in ("2d", "3d", "large2d")}
    if not (runs["2d"] and runs["3d"]):
        print(f"bench_summary.py: error: no 2D and 3D windows (2d_*.json and 3d_*.json) in {out}", file=sys.stderr)
        return 2
    runs = {dim: rows for dim, rows in runs.items() if rows}
    label = {"2d": "2D", "3d": "3D", "large2d": "2D at the 3D's pairs per rank"}
    costs = {dim: [pair_costs(r) for r in rows] for dim, rows in runs.items()}
    loads = [v for rows in runs.values() for r in rows for v in r.get("load_1min", [])]
    print("; ".join(f"{label[dim]}: {rows[0]['case']}, {rows[0]['n_particles']} particles, "
                    f"{rows[0].get('scheme', 'scheme not recorded')}, {rows[0]['ranks']} ranks, {rows[0]['steps']} "
                    f"steps of {rows[0]['dt_s']:.3g} s" for dim, rows in runs.items())
          + f". Medians of {' and '.join(str(len(rows)) for rows in runs.values())} windows"
          + (f", load average {min(loads):.2f}-{max(loads):.2f}." if loads else "."))
    print()
    large = "large2d" in runs
    print("| | 2D | 3D | 3D / 2D |" + (" 2D, 3D's pairs per rank | 3D / it |" if large else ""))
    print("|---|---:|---:|---:|" + ("---:|---:|" if large else ""))
    for key in costs["2d"][0]:
        value = {dim: statistics.median(c[key] for c in rows) for dim, rows in costs.items()}
        digits = 0 if key == "pairs per rank" else 1
        line = f"| {key} | {value['2d']:.{digits}f} | {value['3d']:.{digits}f} | {value['3d'] / value['2d']:.2f} |"
        if large:
            line += f" {value['large2d']:.{digits}f} | {value['3d'] / value['large2d']:.2f} |"
        print(line)
    return 0


def print_solver_study(out: Path, studies: Sequence[str] = ("solver_study_2rank",)) -> None:
    """The solver studies' sets (files ``study``_*.json, one system each):
    iterations, set-up and solve time, residual and speed-up over the point
    iteration (medians of each study's repeats), the studies side by side."""
    runs = [load(out, study) for study in studies]
    if not all(runs):
        return
    first = runs[0][0]
    head = " | ".join("iterations | set-up (ms) | solve (ms) | true residual | vs point iteration" for _ in runs)
    if len(runs) > 1:
        head = " | ".join(f"{name}: iterations | set-up (ms) | solve (ms) | true residual | vs point iteration"
                          for name in studies)
    print(f"| options (prefix ppe_; {first['ranks']} ranks, {first['n_rows']} rows) | {head} |")
    print("|---" * (1 + 5 * len(runs)) + "|")
    for k, r in enumerate(first["results"]):
        cells = []
        for study in runs:
            rows = [s["results"][k] for s in study]
            if rows[0]["options"] != r["options"]:
                raise ValueError(f"the studies' option sets differ at set {k + 1}: {r['options']!r} against "
                                 f"{rows[0]['options']!r}")
            cells.append(f"{rows[0]['iterations']} | {median(rows, 'setup_s') * 1e3:.1f} | "
                         f"{median(rows, 'solve_s') * 1e3:.1f} | {rows[0]['true_relative_residual']:.1e} | "
                         f"{median(rows, 'speedup_vs_point'):.1f}x")
        print(f"| `{r['options']}` | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
