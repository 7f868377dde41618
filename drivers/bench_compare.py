#!/usr/bin/env python3
"""Two commits' steps (or two sets of PETSc flags) timed in the same hour:
the benchmark window of drivers/bench_step.py run in turn (A, B, A, B, ...)
from a git worktree of each commit.

    python drivers/bench_compare.py 3ee9270 HEAD [--reps 4] [--ranks 2] [--out DIR] [-- bench_step arguments]
    python drivers/bench_compare.py HEAD HEAD --flags-b "-ppe_pc_reuse 10"     # a solver option, same code
    python drivers/bench_compare.py f966cff HEAD --run -- cases/howell_ball_al_al.toml --set numerics.scheme=sav1

This machine's speed drifts by tens of per cent from hour to hour
(docs/BENCHMARKS.md), so a change is only seen against the code before it
run alternately with it. The bench_step arguments default to the paper
Al-Al window of docs/BENCHMARKS.md (100 steps of 0.25 ns past contact, 80
timed); relative paths in them are read from this checkout, the same case
file for both commits; ``--flags-a``/``--flags-b`` add PETSc flags to one
side's runs only. Prints the per-phase medians of each commit (the
table of drivers/bench_summary.py) and their differences; the JSON of
every run is kept in --out (A_1.json, B_1.json, ...).

With ``--run`` each run is the whole of ``sphpetsc run`` with the arguments
after ``--`` (each commit's own command line, into a temporary directory):
its wall time (the run loop's, metrics.json ``wall_s``), steps and lengths,
the processor time of all its ranks (user + system, start-up and the
final measurements included: ``cpu_time_s``, less sensitive than the wall
time to other jobs on the machine) and the machine's load average
(/proc/loadavg, 1 minute) before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from sphpetsc.analysis.tables import phase_table
from sphpetsc.petsc_setup import ensure_petsc_dir

REPO = Path(__file__).resolve().parents[1]

WINDOW = ["cases/howell_ball_al_al.toml", "--dt", "2.5e-10", "--advance", "100", "--steps", "80",
          "--set", "output.times=[]"]
# OpenMPI as root, no CMA single-copy in containers, one BLAS/OpenMP thread (as drivers/run_benchmarks.sh)
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1", "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
           "OMP_NUM_THREADS": "1"}


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()


def revision(rev: str) -> str:
    """The short hash of ``rev``; exit 2 with the reason if git does not know it."""
    try:
        return git("rev-parse", "--short", "--verify", f"{rev}^{{commit}}")
    except (OSError, subprocess.CalledProcessError):
        print(f"bench_compare: '{rev}' is not a commit of {REPO}; give a hash, a tag or HEAD", file=sys.stderr)
        sys.exit(2)


def bench(tree: Path, ranks: int, args: list[str]) -> dict:
    """One bench_step run of the code in ``tree`` (its package first on the path)."""
    env = {**os.environ, **{k: os.environ.get(k, v) for k, v in MPI_ENV.items()},
           "PYTHONPATH": os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")])}
    cmd = [shutil.which("mpirun") or "mpirun", "-n", str(ranks), sys.executable,
           str(tree / "drivers" / "bench_step.py"), *args, "--json"]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"bench_compare: bench_step.py of {tree.name} failed (exit {proc.returncode})")
    return json.loads(proc.stdout)


def whole_run(tree: Path, rev: str, ranks: int, args: list[str], outdir: Path) -> dict:
    """One ``sphpetsc run`` of the code in ``tree`` (commit ``rev``) into
    ``outdir``: what its metrics.json says of the run's time and lengths,
    and the load around it."""
    env = {**os.environ, **{k: os.environ.get(k, v) for k, v in MPI_ENV.items()},
           "PYTHONPATH": os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")])}
    # -P: not this checkout's package from the working directory, ahead of the tree's
    cmd = [shutil.which("mpirun") or "mpirun", "-n", str(ranks), sys.executable, "-P", "-m", "sphpetsc", "run",
           *args, "--out", str(outdir)]
    load, before = [_load()], resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"bench_compare: sphpetsc run of {tree.name} failed (exit {proc.returncode})")
    m = json.loads((outdir / "metrics.json").read_text())
    if m.get("git_revision") != rev:
        raise SystemExit(f"bench_compare: the run of {rev} ran the code of {m.get('git_revision')}")
    keys = ("wall_s", "steps", "t_end_s", "n_particles", "ranks", "git_revision", "command", "finished_utc",
            "d_cra_cm", "L_exten_cm", "L_proj_cm")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    # the run directory by its name: a kept result names no temporary path
    m["command"] = str(m.get("command", "")).replace(str(outdir), outdir.name)
    return {**{k: m.get(k) for k in keys}, "wall_s_per_step": m["wall_s"] / m["steps"], "load_1min": load + [_load()],
            "cpu_time_s": cpu}


def _load() -> float | None:
    """The machine's 1-minute load average (None where /proc/loadavg is not)."""
    try:
        return float(Path("/proc/loadavg").read_text().split()[0])
    except OSError:
        return None


def _flags_joined(argv: list[str]) -> list[str]:
    """``--flags-b -ppe_x`` as ``--flags-b=-ppe_x``: argparse takes a value
    that starts with a dash (every PETSc flag) for an option of its own."""
    out = []
    for token in argv:
        if out and out[-1] in ("--flags-a", "--flags-b"):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ours, theirs = (argv[: argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--reps", type=int, default=4, help="runs of each commit (default 4)")
    ap.add_argument("--ranks", type=int, default=2, help="MPI ranks per run (default 2)")
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "compare", help="directory for the runs' JSON")
    ap.add_argument("--flags-a", default="", help="PETSc flags for A's runs only, e.g. \"-ppe_pc_reuse 10\"")
    ap.add_argument("--flags-b", default="", help="PETSc flags for B's runs only")
    ap.add_argument("--run", action="store_true", help="time whole `sphpetsc run`s (the arguments after --) "
                    "instead of bench_step windows")
    args = ap.parse_args(_flags_joined(ours))
    flags = {"A": shlex.split(args.flags_a), "B": shlex.split(args.flags_b)}
    for name in ("reps", "ranks"):
        if getattr(args, name) < 1:
            print(f"bench_compare: --{name} must be at least 1 (got {getattr(args, name)})", file=sys.stderr)
            return 2
    if args.run and not theirs:
        print("bench_compare: --run needs the run's arguments after --, e.g. -- cases/howell_ball_al_al.toml",
              file=sys.stderr)
        return 2
    revs = {"A": revision(args.rev_a), "B": revision(args.rev_b)}
    ensure_petsc_dir()  # the runs inherit PETSC_DIR
    args.out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, list[dict]] = {"A": [], "B": []}
    with tempfile.TemporaryDirectory(prefix="bench_compare_") as tmp:
        trees = {label: Path(tmp) / f"{label}_{rev}" for label, rev in revs.items()}
        try:
            for label, tree in trees.items():
                git("worktree", "add", "--detach", str(tree), revs[label])
            for k in range(1, args.reps + 1):
                for label, tree in trees.items():
                    if args.run:
                        result = whole_run(tree, revs[label], args.ranks, [*theirs, *flags[label]],
                                           Path(tmp) / f"run_{label}_{k}")
                    else:
                        result = bench(tree, args.ranks, [*(theirs or WINDOW), *flags[label]])
                    (args.out / f"{label}_{k}.json").write_text(json.dumps(result, indent=2))
                    runs[label].append(result)
                    print(f"run {k} of {args.reps}, {label} ({revs[label]}): "
                          f"{result['wall_s_per_step'] * 1e3:.2f} ms/step", flush=True)
        finally:
            for tree in trees.values():
                if tree.exists():
                    git("worktree", "remove", "--force", str(tree))
    if args.run:
        a, b = (statistics.median(r["wall_s"] for r in runs[x]) for x in "AB")
        loads = [v for x in "AB" for r in runs[x] for v in r["load_1min"] if v is not None]
        ca, cb = (statistics.median(r["cpu_time_s"] for r in runs[x]) for x in "AB")
        print(f"whole runs: A {revs['A']} {a:.1f} s, B {revs['B']} {b:.1f} s (medians; B / A = {b / a:.3f}); "
              f"processor time of the ranks A {ca:.1f} s, B {cb:.1f} s (B / A = {cb / ca:.3f}); "
              + (f"load average {min(loads):.2f}-{max(loads):.2f}" if loads else "load unknown"))
        return 0
    table = {f"{x} {revs[x]} {' '.join(flags[x])}".strip(): runs[x] for x in "AB"}
    print("\n".join(phase_table(table)))
    for key, label in (("wall_s_per_step", "wall"), ("other_s_per_step", "everything but the PPE"),
                       ("ppe_s_per_step", "PPE setup + solve")):
        a, b = (statistics.median(r[key] for r in runs[x]) for x in "AB")
        share = f" ({100 * (b / a - 1):+.1f} %)" if a > 0 else ""  # an explicit scheme has no PPE
        print(f"{label}: B - A = {(b - a) * 1e3:+.2f} ms/step{share}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
