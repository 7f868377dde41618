#!/usr/bin/env python3
"""Whether a change of the code changes any number: a fixed set of short runs,
their final states digested field by field and compared between two versions of the code.

    python drivers/bitwise_check.py --against 51a983f [--code COMMIT] [--ranks 2]   # two versions of the code
    python drivers/bitwise_check.py --save docs/data/bitwise/reference.json --code 51a983f   # keep the digests
    python drivers/bitwise_check.py --reference docs/data/bitwise/reference.json    # this checkout against them
    python drivers/bitwise_check.py --digests A.json --reference B.json             # two kept files, no runs
    options: --runs NAME ... (a subset of the set), --keep DIR (keep the run directories), --timeout S

The code under test is this checkout (cwd = the repository, its package first
on PYTHONPATH), or with --code COMMIT the code of COMMIT from a temporary
`git worktree` (cwd = the worktree, its package first on PYTHONPATH);
--against COMMIT runs the same set with the code of COMMIT the same way.
Both sides read the case files of this checkout, and run each case through
the command line alone (`mpirun -n RANKS python -m sphpetsc run CASE --out
DIR --set ...`), so that the driver works whatever the package's layout.

The set (RUNS; 200 steps each): the coarse Al-Al Howell-Ball case
(cases/howell_ball_al_al_coarse.toml) with the projection (incompressible),
the compressible projection (its linear relation, then the Hugoniot one) and
the explicit schemes sav1, sav2, bal, mon and con, all at the case's fixed
step (0.25 ns; E37's stable step, about 6 ns, only caps it), t_end = 200 dt;
the annulus collapse (cases/annulus_collapse.toml, 0.25 ns, t_end = 200 dt);
the GMS rings (cases/gms_rings.toml, SAV1 with artificial stress) at the
case's own step, E37's (about 70 ns under the case's 100 ns cap), with
t_end = 14 us, which step 200 reaches. Every run also gets output.every = 0
and output.times = [] (one snapshot at the start, one at t_end),
output.checkpoint_every = 200 (the last step writes a checkpoint) and, for a
case with a numerics.dt_from schedule, numerics.dt_from = [].

The final state is the last checkpoint (every particle field) if it is of
the last snapshot's step, else the last snapshot; each particle array is
sorted by global id (gid) and digested with its dtype, shape, min and max;
t and the step count are compared exactly. Digests depend on the rank count:
compare runs of the same --ranks. With both sides run (--against) the table
gives the largest absolute difference of a field that differs; against a
kept file only a lower bound (from the kept min and max).

A field that only the code under test (A) has is listed ("new in A") but is
no difference: the check is that every number the other side made is
unchanged. A field only the other side has is a difference.

Exit status: 0 every run equal, 1 a run differs (or failed on one side),
2 bad input (one line naming the flag), 3 a run failed with --save alone.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

REPO = Path(__file__).resolve().parents[1]
PROG = "bitwise_check"
FORMAT = "sphpetsc-bitwise-1"
# OpenMPI as root, no CMA single-copy in containers, one BLAS/OpenMP thread (as the Makefile)
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1", "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
           "OMP_NUM_THREADS": "1"}
#: datasets of a checkpoint that are no particle arrays (the decomposition's boxes)
NOT_PARTICLE_ARRAYS = ("boxes_lower", "boxes_upper")


@dataclass(frozen=True)
class Run:
    """One run of the set: a case file of this checkout, its own ``--set``
    overrides, the steps it must take and its end time [s] (None: ``steps``
    times the case's fixed numerics.dt)."""

    name: str
    case: str
    settings: tuple[str, ...] = ()
    steps: int = 200
    t_end: float | None = None


HB = "cases/howell_ball_al_al_coarse.toml"
RUNS: tuple[Run, ...] = (
    Run("hb_projection", HB),
    # without the shock dissipation (the compressible default since 1.0, 1.5; the reference's runs are without)
    Run("hb_compressible", HB, ("numerics.projection=compressible", "numerics.pressure_density=linear",
                                "numerics.shock_viscosity=[0.0, 0.0]")),
    Run("hb_compressible_hugoniot", HB, ("numerics.projection=compressible", "numerics.pressure_density=hugoniot",
                                         "numerics.shock_viscosity=[0.0, 0.0]")),
    *(Run(f"hb_{scheme}", HB, (f"numerics.scheme={scheme}",)) for scheme in ("sav1", "sav2", "bal", "mon", "con")),
    Run("annulus_collapse", "cases/annulus_collapse.toml"),
    # E37's step (about 70 ns): t = 13.94 us after step 199, 14.01 us after step 200 at 51a983f
    Run("gms_rings", "cases/gms_rings.toml", t_end=1.4e-5),
)


class BadInput(Exception):
    """Bad input: one line naming the flag and the fix (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line instead of the usage and the message
        print(f"{PROG}: error: {message}; see --help", file=sys.stderr)
        raise SystemExit(2)


def parser() -> argparse.ArgumentParser:
    first, _, rest = __doc__.strip("\n").partition("\n\n")
    ap = _Parser(prog="bitwise_check.py", description=" ".join(first.split()), epilog=rest,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", metavar="COMMIT", help="run the set with the code of COMMIT too and compare")
    ap.add_argument("--reference", type=Path, metavar="FILE", help="compare with digests kept by --save")
    ap.add_argument("--save", type=Path, metavar="FILE", help="write the code under test's digests as JSON")
    ap.add_argument("--code", metavar="COMMIT", help="the code under test is COMMIT's (a worktree), not this checkout")
    ap.add_argument("--digests", type=Path, metavar="FILE",
                    help="take the code under test's digests from FILE (kept by --save) instead of running")
    ap.add_argument("--ranks", type=int, default=2, help="MPI ranks per run (default 2)")
    ap.add_argument("--runs", nargs="+", metavar="NAME", help="only these runs of the set (default: all)")
    ap.add_argument("--keep", type=Path, metavar="DIR", help="keep the run directories in DIR/<side>/<run>")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds a run may take (default 600)")
    return ap


# ----------------------------------------------------------------------------
# git and the code's trees


def git(*args: str) -> str:
    """git in this checkout (read-only commands, and worktree add/remove)."""
    return subprocess.run(["git", "--no-optional-locks", *args], cwd=REPO, capture_output=True, text=True,
                          check=True).stdout.strip()


def commit_of(rev: str, flag: str) -> str:
    """The full hash of ``rev``; BadInput naming ``flag`` if git does not know it."""
    try:
        return git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    except (OSError, subprocess.CalledProcessError):
        raise BadInput(f"{flag} {rev}: not a commit of {REPO}; give a hash, a tag or HEAD") from None


@contextmanager
def code_tree(commit: str | None, tmp: Path, side: str) -> Iterator[Path]:
    """This checkout (``commit`` None), or a detached worktree of ``commit``
    in ``tmp`` (one per ``side``), removed afterwards."""
    if commit is None:
        yield REPO
        return
    tree = tmp / f"{side}_{commit[:12]}"
    git("worktree", "add", "--detach", str(tree), commit)
    try:
        yield tree
    finally:
        git("worktree", "remove", "--force", str(tree))


def checkout_state() -> dict:
    """HEAD of this checkout and whether its package differs from it."""
    head = git("rev-parse", "HEAD")
    changes = git("status", "--porcelain", "--untracked-files=normal", "--", "sphpetsc")
    return {"code_commit": head, "code": "this checkout", "code_modified": bool(changes)}


# ----------------------------------------------------------------------------
# running the set


def run_env(tree: Path) -> dict[str, str]:
    """The environment of a run of the code in ``tree``: the MPI settings,
    PETSC_DIR (Debian's petsc4py without its -dev package, as
    sphpetsc.petsc_setup finds it) and the tree's package first on PYTHONPATH."""
    env = {**os.environ, **{k: os.environ.get(k, v) for k, v in MPI_ENV.items()}}
    if not os.path.exists("/usr/lib/petsc") and not env.get("PETSC_DIR"):
        import glob

        found = sorted(glob.glob("/usr/lib/petscdir/petsc*/x86_64-linux-gnu-real")) or sorted(
            glob.glob("/usr/lib/petscdir/petsc*/*-real"))
        if found:
            env["PETSC_DIR"] = found[-1]
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(tree), os.environ.get("PYTHONPATH", "")) if p)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def case_table(run: Run) -> dict:
    with open(REPO / run.case, "rb") as f:
        return tomllib.load(f)


def case_digest(path: Path) -> str:
    """sha256 of the case file's parsed table (canonical JSON): a comment or
    the layout of the file does not change it, any value does."""
    table = tomllib.loads(path.read_text())
    return hashlib.sha256(json.dumps(table, sort_keys=True).encode()).hexdigest()


def overrides(run: Run) -> list[str]:
    """The run's ``--set`` values: its own, then the end time, the output
    schedule (one snapshot at the end, a checkpoint at the last step) and no
    dt_from schedule."""
    numerics = case_table(run).get("numerics", {})
    t_end = run.t_end if run.t_end is not None else run.steps * float(numerics["dt"])
    out = [*run.settings, f"numerics.t_end={t_end!r}", "output.every=0.0", "output.times=[]",
           f"output.checkpoint_every={run.steps}"]
    if numerics.get("dt_from"):
        out.append("numerics.dt_from=[]")
    return out


def run_one(run: Run, tree: Path, outdir: Path, ranks: int, timeout: float) -> dict:
    """``sphpetsc run`` of ``run`` with the code of ``tree`` into ``outdir``;
    the digests of its final state, or {"error": ...}."""
    sets = overrides(run)
    cli = [run.case, *(x for s in sets for x in ("--set", s))]
    record = {"case": run.case, "case_sha256": case_digest(REPO / run.case),
              "settings": sets, "expected_steps": run.steps,
              "command": f"mpirun -n {ranks} python -m sphpetsc run {shlex.join(cli)} --out DIR"}
    cmd = [shutil.which("mpirun") or "mpirun", "-n", str(ranks), sys.executable, "-m", "sphpetsc", "run",
           str(REPO / run.case), "--out", str(outdir), *cli[1:]]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=tree, env=run_env(tree), capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {**record, "error": f"timed out after {timeout:g} s"}
    record["wall_s"] = round(time.perf_counter() - start, 2)
    if proc.returncode != 0:
        lines = [line.strip() for line in proc.stderr.splitlines() if line.strip("- \n")]
        print("\n".join(lines[-15:]), file=sys.stderr)
        said = [line for line in lines if "error" in line.lower()] or lines or ["no message"]
        return {**record, "error": f"exit {proc.returncode}: {said[0]}"}
    try:
        return {**record, **digest_run(outdir)}
    except (OSError, KeyError, ValueError) as exc:
        return {**record, "error": f"unreadable output: {exc}"}


def run_set(runs: Sequence[Run], tree: Path, label: str, root: Path, ranks: int, timeout: float) -> dict:
    """Every run of ``runs`` with the code of ``tree``, into ``root/<run>``."""
    out = {}
    for k, run in enumerate(runs, 1):
        record = run_one(run, tree, root / run.name, ranks, timeout)
        out[run.name] = record
        status = record.get("error") or (f"step {record['step']}, t {record['t']:.6g} s, "
                                         f"{len(record['fields'])} fields from {record['file']}")
        print(f"{label}: run {k} of {len(runs)} {run.name}: {record.get('wall_s', '-')} s, {status}", flush=True)
        if "error" not in record and record["step"] != run.steps:
            print(f"{label}: warning: {run.name} took {record['step']} steps, not {run.steps}", flush=True)
    return out


# ----------------------------------------------------------------------------
# final states and digests


def read_state(path: Path) -> tuple[dict, dict]:
    """({"t", "step"}, the particle arrays sorted by gid) of a checkpoint or a snapshot file."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        attrs = f.attrs
        if "state" in attrs:  # a checkpoint: its state as JSON
            state = json.loads(attrs["state"])
            t, step = float(state["t"]), int(state["step"])
        else:  # a snapshot
            t, step = float(attrs["time"]), int(attrs["step"])
        data = {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset) and k not in NOT_PARTICLE_ARRAYS}
    n = len(data["gid"]) if "gid" in data else None
    arrays = {k: v for k, v in data.items() if v.ndim >= 1 and (n is None or v.shape[0] == n)}
    if n is not None and n > 1 and not bool(np.all(np.diff(arrays["gid"]) > 0)):
        order = np.argsort(arrays["gid"], kind="stable")
        arrays = {k: v[order] for k, v in arrays.items()}
    return {"t": t, "step": step}, arrays


def final_file(run_dir: Path) -> tuple[Path, str]:
    """(the final state's file, 'checkpoint' or 'snapshot'): the last
    checkpoint if it is of the last snapshot's step, else the last snapshot."""
    snaps = sorted(Path(run_dir).glob("snap_*.h5"))
    ckpts = sorted(Path(run_dir).glob("checkpoint_*.h5"))
    if not snaps and not ckpts:
        raise ValueError(f"{run_dir}: no snap_*.h5 or checkpoint_*.h5")
    if ckpts and (not snaps or read_state(ckpts[-1])[0]["step"] == read_state(snaps[-1])[0]["step"]):
        return ckpts[-1], "checkpoint"
    return snaps[-1], "snapshot"


def digest(a) -> dict:
    """sha256 of an array's raw (C-order) bytes, with its dtype, shape, min and max."""
    import numpy as np

    a = np.ascontiguousarray(a)
    out = {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "dtype": a.dtype.str, "shape": list(a.shape)}
    if a.size and (a.dtype.kind in "fiub"):
        lo, hi = a.min(), a.max()
        out.update(min=lo.item(), max=hi.item())
    return out


def digest_run(run_dir: Path) -> dict:
    """The digests of a run directory's final state (:func:`final_file`)."""
    path, kind = final_file(run_dir)
    state, arrays = read_state(path)
    n = len(next(iter(arrays.values()))) if arrays else 0
    return {"file": path.name, "source": kind, **state, "n_particles": n,
            "fields": {k: digest(v) for k, v in sorted(arrays.items())}}


# ----------------------------------------------------------------------------
# comparing


def _number(v) -> str:
    return f"{v:.3e}" if isinstance(v, float) else str(v)


def field_difference(name: str, a: dict, b: dict, arrays: tuple[dict, dict] | None = None) -> str:
    """How field ``name`` differs: dtype or shape, else the largest absolute
    difference (from the arrays when given, else a lower bound from the kept
    min and max)."""
    if a["dtype"] != b["dtype"]:
        return f"{name} (dtype {a['dtype']} vs {b['dtype']})"
    if a["shape"] != b["shape"]:
        return f"{name} (shape {a['shape']} vs {b['shape']})"
    if arrays is not None and name in arrays[0] and name in arrays[1]:
        import numpy as np

        x, y = arrays[0][name], arrays[1][name]
        if x.dtype.kind in "fiub":
            x, y = x.astype(np.float64), y.astype(np.float64)
            both = ~(np.isnan(x) | np.isnan(y))
            worst = float(np.max(np.abs(x[both] - y[both]), initial=0.0))
            nan = bool((np.isnan(x) != np.isnan(y)).any())
            return f"{name} (max abs diff {_number(worst)}" + (", NaN on one side only" if nan else "") + ")"
    bounds = [abs(a[k] - b[k]) for k in ("min", "max") if k in a and k in b]
    if bounds and max(bounds) > 0:
        return f"{name} (max abs diff >= {_number(float(max(bounds)))})"
    return f"{name} (max abs diff unknown: digests only)"


def compare_run(a: dict | None, b: dict | None,
                arrays: Callable[[], tuple[dict, dict]] | None = None) -> tuple[str, bool, str]:
    """(fields compared, equal, what differs) of one run's records ``a`` (the
    code under test) and ``b`` (the other side); ``arrays()`` their final
    states' arrays, read when a field differs."""
    if a is None or b is None:
        return "-", False, f"no such run in {'A' if a is None else 'B'}"
    failed = [f"failed on {side}: {r['error']}" for side, r in (("A", a), ("B", b)) if "error" in r]
    if failed:
        return "-", False, "; ".join(failed)
    notes = []
    if a.get("settings") != b.get("settings") or a.get("case_sha256") != b.get("case_sha256"):
        changed = [k for k in ("case", "case_sha256", "settings") if a.get(k) != b.get(k)]
        notes.append(f"not the same run ({', '.join(changed)} differ)")
    fa, fb = a["fields"], b["fields"]
    common = [k for k in fa if k in fb]
    notes += [f"only in B: {', '.join(k for k in fb if k not in fa)}"] if set(fb) - set(fa) else []
    for key in ("step", "t"):
        if a[key] != b[key]:
            notes.append(f"{key} {a[key]!r} vs {b[key]!r}")
    different = [k for k in common if any(fa[k][q] != fb[k][q] for q in ("sha256", "dtype", "shape"))]
    if different:
        both = arrays() if arrays is not None else None
        notes.append("fields " + ", ".join(field_difference(k, fa[k], fb[k], both) for k in different))
    compared = f"{len(common)} + t, step" + (f" ({a['source']} vs {b['source']})" if a["source"] != b["source"] else "")
    # a field only the code under test has is a new output, not a changed number: listed, not a difference
    new = [f"new in A: {', '.join(k for k in fa if k not in fb)}"] if set(fa) - set(fb) else []
    return compared, not notes, "; ".join(notes + new)


def compare(a: dict, b: dict, names: Sequence[str], dirs: tuple[Path, Path] | None = None) -> list[tuple]:
    """The table's rows (run, fields compared, equal, details) of the runs
    ``names`` of the digest sets ``a`` and ``b`` (their "runs"); ``dirs``:
    the two sides' run directories, to measure the differences."""
    rows = []
    for name in names:
        ra, rb = a["runs"].get(name), b["runs"].get(name)
        arrays = None
        if dirs is not None and ra and rb and "error" not in ra and "error" not in rb:
            def arrays(name=name, records=(ra, rb)):
                return tuple(read_state(d / name / r["file"])[1] for d, r in zip(dirs, records))
        rows.append((name, *compare_run(ra, rb, arrays)))
    return rows


def print_table(rows: Sequence[tuple], labels: tuple[str, str]) -> None:
    print(f"\nA: {labels[0]}\nB: {labels[1]}\n")
    print("| run | fields compared | A vs B |")
    print("|---|---|---|")
    for name, compared, equal, details in rows:
        verdict = ("equal" + (f" ({details})" if details else "")) if equal else f"different: {details}"
        print(f"| {name} | {compared} | {verdict} |")
    bad = [r[0] for r in rows if not r[2]]
    print(f"\n{len(rows) - len(bad)} of {len(rows)} runs bitwise equal"
          + (f"; different: {', '.join(bad)}" if bad else ""))


def print_saved(digests: dict) -> None:
    print("\n| run | final state | step | t (s) | fields | wall (s) |")
    print("|---|---|---|---|---|---|")
    for name, r in digests["runs"].items():
        if "error" in r:
            print(f"| {name} | failed: {r['error']} | - | - | - | {r.get('wall_s', '-')} |")
        else:
            print(f"| {name} | {r['file']} | {r['step']} | {r['t']!r} | {len(r['fields'])} | {r.get('wall_s', '-')} |")


def label_of(d: dict) -> str:
    code = d.get("code", "?")
    commit = str(d.get("code_commit", "?"))[:10]
    modified = " + uncommitted changes to sphpetsc/" if d.get("code_modified") else ""
    return f"{code} at {commit}{modified}, {d.get('ranks', '?')} ranks"


def load_digests(path: Path, flag: str) -> dict:
    """A digest file kept by --save; BadInput naming ``flag`` otherwise."""
    fix = "give a file written by --save"
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise BadInput(f"{flag} {path}: no such file; {fix}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadInput(f"{flag} {path}: unreadable ({' '.join(str(exc).split())}); {fix}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("runs"), dict):
        raise BadInput(f"{flag} {path}: not a digest file (format {FORMAT}); {fix}")
    return data


# ----------------------------------------------------------------------------
# main


def _writable(path: Path) -> bool:
    """Whether ``path`` can be written (tried on an existing folder; the
    nearest existing folder's permission otherwise), leaving nothing behind."""
    path = path.resolve()
    if path.is_dir():
        return False
    if not path.parent.is_dir():
        probe = path.parent
        while not probe.exists():
            probe = probe.parent
        return probe.is_dir() and os.access(probe, os.W_OK | os.X_OK)
    existed = path.exists()
    try:
        with open(path, "a"):
            pass
    except OSError:
        return False
    if not existed:
        path.unlink()
    return True


def _check(args: argparse.Namespace) -> list[Run]:
    """The runs to do; BadInput for a bad combination of flags."""
    if args.against and args.reference:
        raise BadInput("--against and --reference: give one of them (two versions of the code, or one against a file)")
    if not (args.against or args.reference or args.save):
        raise BadInput("nothing to do: give --against COMMIT, --reference FILE or --save FILE")
    if args.digests and (args.code or args.against or args.save):
        raise BadInput("--digests: goes with --reference alone (it replaces the runs of the code under test)")
    if args.ranks < 1:
        raise BadInput(f"--ranks {args.ranks}: must be at least 1")
    if args.timeout <= 0:
        raise BadInput(f"--timeout {args.timeout:g}: must be > 0 seconds")
    names = [r.name for r in RUNS]
    unknown = [n for n in args.runs or () if n not in names]
    if unknown:
        raise BadInput(f"--runs {unknown[0]}: not a run of the set; choose from {', '.join(names)}")
    if args.save is not None and not _writable(args.save):
        raise BadInput(f"--save {args.save}: cannot write that file; give a writable file path")
    return [r for r in RUNS if not args.runs or r.name in args.runs]


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    try:
        runs = _check(args)
        names = [r.name for r in runs]
        reference = load_digests(args.reference, "--reference") if args.reference else None
        if args.digests:
            ours = load_digests(args.digests, "--digests")
            missing = [n for n in args.runs or () if n not in ours["runs"]]
            if missing:
                raise BadInput(f"--runs {missing[0]}: not in {args.digests}; choose from {', '.join(ours['runs'])}")
            names = list(args.runs or ours["runs"])
            ranks_flag = "--digests"
            ranks = ours.get("ranks")
        else:
            ranks_flag, ranks = "--ranks", args.ranks
        if reference is not None and reference.get("ranks") != ranks:
            raise BadInput(f"{ranks_flag} {ranks}: {args.reference} was run on {reference.get('ranks')} ranks "
                           f"(the digests depend on the rank count); give --ranks {reference.get('ranks')}")
        code = commit_of(args.code, "--code") if args.code else None
        against = commit_of(args.against, "--against") if args.against else None
    except BadInput as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2

    start = time.perf_counter()
    dirs = None
    with ExitStack() as stack:
        if not args.digests:
            tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bitwise_check_")))
            keep = args.keep.resolve() if args.keep else tmp / "runs"
            ours = {"format": FORMAT, **(checkout_state() if code is None else
                                         {"code_commit": code, "code": "worktree of the commit"}),
                    "checkout_commit": git("rev-parse", "HEAD"),
                    "command": "python drivers/bitwise_check.py " + shlex.join(argv),
                    "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                    "ranks": args.ranks, "python": platform.python_version(),
                    "mpirun": _mpirun_version(), "runs": {}}
            tree = stack.enter_context(code_tree(code, tmp, "A"))
            ours["runs"] = run_set(runs, tree, "A", keep / "A", args.ranks, args.timeout)
            ours["wall_s"] = round(time.perf_counter() - start, 1)
            if against is not None:
                other_tree = stack.enter_context(code_tree(against, tmp, "B"))
                theirs = {"format": FORMAT, "code_commit": against, "code": "worktree of the commit",
                          "ranks": args.ranks}
                theirs["runs"] = run_set(runs, other_tree, "B", keep / "B", args.ranks, args.timeout)
                reference = theirs
                dirs = (keep / "A", keep / "B")
            failed = [n for n, r in ours["runs"].items() if "error" in r]
            if args.save and failed:
                print(f"{PROG}: {args.save} not written: {', '.join(failed)} failed", file=sys.stderr, flush=True)
            elif args.save:
                try:
                    args.save.parent.mkdir(parents=True, exist_ok=True)
                    args.save.write_text(json.dumps(ours, indent=1) + "\n")
                except OSError as exc:
                    print(f"{PROG}: error: --save {args.save}: {exc.strerror or exc}; give a writable file path",
                          file=sys.stderr)
                    return 2
                print(f"digests of {len(ours['runs'])} runs ({label_of(ours)}) -> {args.save}, "
                      f"{ours['wall_s']} s", flush=True)
        if reference is None:
            print_saved(ours)
            return 3 if any("error" in r for r in ours["runs"].values()) else 0  # (--save alone)
        rows = compare(ours, reference, names, dirs)
        print_table(rows, (label_of(ours), label_of(reference) + (f" ({args.reference})" if args.reference else "")))
        print(f"{time.perf_counter() - start:.1f} s", flush=True)
        return 0 if all(r[2] for r in rows) else 1


def _mpirun_version() -> str:
    try:
        out = subprocess.run([shutil.which("mpirun") or "mpirun", "--version"], capture_output=True, text=True,
                             timeout=30, env=run_env(REPO)).stdout
        return out.splitlines()[0].strip() if out.strip() else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


if __name__ == "__main__":
    sys.exit(main())
