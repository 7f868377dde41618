"""Command line: ``sphpetsc run | measure | plot | settings`` (also ``python -m sphpetsc``).

``sphpetsc run CASE [--set section.key=value ...] [--out DIR] [--vtu] [PETSc flags]``
Flags the driver does not know go to PETSc (``-ppe_ksp_type gmres``,
``-ppe_pc_type gamg``, ``-ppe_ksp_monitor``, ``-log_view``, ``-options_left``);
``-help`` lists PETSc's, ``--help`` the driver's. Bad input exits with status 2
on every rank, a diverging run with status 3.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Callable, NoReturn, Sequence

from sphpetsc.errors import CaseError, LibraryError, SimulationError
from sphpetsc.petsc_setup import is_flag

# Files a run writes into its directory; a new run into the same directory removes them first.
RUN_OUTPUTS = ("snap_*.h5", "snap_*.vtu", "particles.xdmf", "metrics.json", "probe.csv", "*.png", "*.tmp")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="sphpetsc", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case (under mpirun for several ranks)",
                         epilog="Other flags go to PETSc, e.g. -ppe_ksp_type gmres -ppe_pc_type gamg -log_view.")
    run.add_argument("case", nargs="?", help="case file (TOML); optional with --restart")
    run.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override a case value (validated like the file); repeatable")
    run.add_argument("--out", help="output directory (default: the case's output.directory)")
    run.add_argument("--vtu", action="store_true", help="also write VTU files (meshio)")
    run.add_argument("--restart", type=Path, metavar="CHECKPOINT",
                     help="continue a run from one of its checkpoint_*.h5 files")
    meas = sub.add_parser("measure", help="recompute the benchmark metrics of a run directory")
    meas.add_argument("outdir")
    meas.add_argument("--compare", action="store_true", help="print beside the reference table")
    meas.add_argument("--json", action="store_true", help="print the metrics as JSON")
    plot = sub.add_parser("plot", help="PNG frames at 2, 4, 6, 8 us and the centre-pressure history; "
                          "several run directories: the runs side by side (a 3D run: its cut through the "
                          "impact axis, docs/GEOMETRY.md; an axisymmetric run: its (r, z) section mirrored about the axis)")
    plot.add_argument("outdir", nargs="+", help="run directory; more than one: compare_frames.png and "
                      "compare_pressure_center.png of them all")
    plot.add_argument("--times", type=float, nargs="+", default=None, metavar="US",
                      help="frame times in us (default 2 4 6 8; for a case with measure.kind the "
                           "quarters of the run)")
    plot.add_argument("--out", type=Path, help="where the comparison goes (default: the first run directory)")
    plot.add_argument("--labels", nargs="+", help="row labels of the comparison, one per run (default: name and dx)")
    plot.add_argument("--reference", nargs=3, metavar=("US", "GPA", "WHOSE"),
                      help="a reference centre pressure drawn on the comparison's history, e.g. 1 18.6 HB")
    ref = sub.add_parser("settings", help="print the reference of every case-file setting (Markdown)")
    ref.add_argument("--json-schema", action="store_true",
                     help="print the JSON Schema of a case file instead (for an editor's completion and checks)")
    mats = sub.add_parser("materials", help="list the built-in materials with their models (Markdown); "
                          "name some to see their constants and the source of each")
    mats.add_argument("name", nargs="*", help="materials whose constants and sources to print")
    return ap


def driver_parser(doc: str) -> argparse.ArgumentParser:
    """A study driver's argument parser from its module docstring: the first
    paragraph is the description, the rest (usage lines, notes) the epilog,
    printed as written."""
    first, _, rest = doc.strip("\n").partition("\n\n")
    return argparse.ArgumentParser(description=" ".join(first.split()), epilog=rest,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def load_kept(paths: Sequence[Path], report: Callable[[Path], dict]) -> list[tuple[str, dict]]:
    """(name, summary) of each argument of a report driver: a run directory
    (``report(run)`` of its snapshots), a summary file that the driver's
    ``--save`` wrote, or a directory of such files (in name order)."""
    out = []
    for path in map(Path, paths):
        if path.is_file():
            out.append((path.stem, json.loads(path.read_text())))
        elif any(path.glob("snap_*.h5")):
            out.append((path.name, report(path)))
        elif any(path.glob("*.json")):
            out.extend((f.stem, json.loads(f.read_text())) for f in sorted(path.glob("*.json")))
        else:
            raise CaseError(f"{path}: neither a run directory (snap_*.h5) nor kept summaries (*.json)")
    return out


def save_kept(rows: Sequence[tuple[str, dict]], directory: Path, keys: Sequence[str] | None = None) -> None:
    """Keep each summary as ``directory/<name>.json`` (only ``keys`` if given)."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, r in rows:
        kept = r if keys is None else {k: r[k] for k in keys}
        (directory / f"{name}.json").write_text(json.dumps(kept, indent=1) + "\n")


def report_driver(doc: str, report: Callable[..., dict], table: Callable[[list], str],
                  argv: Sequence[str] | None = None, keys: Sequence[str] | None = None,
                  options: Callable[[argparse.ArgumentParser], None] | None = None) -> int:
    """The main of a report driver (validation_report.py, collapse_report.py):
    RUN... (run directories, kept summaries or directories of them:
    :func:`load_kept`), ``--save DIR`` (:func:`save_kept` of ``keys``) and
    ``--json``; prints ``table(rows)`` or the summaries as JSON. ``options``
    adds the driver's own arguments; ``report`` and ``table`` then take
    them too: ``report(run, args)``, ``table(rows, args)``."""
    ap = driver_parser(doc)
    ap.add_argument("runs", nargs="+", type=Path, help="run directories, summary files or directories of them")
    ap.add_argument("--save", type=Path, metavar="DIR", help="keep each run's summary as DIR/<name>.json")
    ap.add_argument("--json", action="store_true", help="print the summaries as JSON instead of the table")
    if options is not None:
        options(ap)
    args = ap.parse_args(argv)
    rows = load_kept(args.runs, report if options is None else lambda run: report(run, args))
    if args.save:
        save_kept(rows, args.save, keys)
    print(json.dumps(dict(rows), indent=2) if args.json else table(rows) if options is None else table(rows, args))
    return 0


def commands_footer(rows: Sequence[tuple[str, dict]]) -> list[str]:
    """The lines a report table ends with: each run's changed settings and
    its command (the ``settings`` and ``command`` of its summary)."""
    return ["", "Settings and commands:", "", *(f"- {name} ({r['settings']}): `{r['command']}`" for name, r in rows)]


def _fail(message: str, status: int, rank: int = 0, prog: str = "sphpetsc") -> NoReturn:
    if rank == 0:
        print(f"{prog}: error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(status)


def energy_cell(energy: Sequence[float | None]) -> str:
    """A table cell of E end / E max over E0 (each '-' when unknown)."""
    return " / ".join("-" if e is None else f"{e:.4f}" for e in energy)


def share_cell(share: float | None) -> str:
    """A table cell of a share in per cent ('-' when unknown)."""
    return "-" if share is None else f"{100 * share:.1f} %"


def print_markdown(header: Sequence[str], cells: Sequence[Sequence[object]], note: str = "") -> None:
    """A Markdown table of ``header`` and rows of ``cells``, then ``note`` after a blank line."""
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in cells:
        print("| " + " | ".join(str(c) for c in row) + " |")
    if note:
        print()
        print(note)


def run_then_tabulate(finished: Sequence[Path], planned: Callable[[], Sequence[tuple[Path, list[str]]]],
                      table: Callable[[list[Path]], list[dict]], print_table: Callable[[list[dict]], None],
                      as_json: bool) -> int:
    """The main of a driver that runs cases and tabulates them (scheme_table.py,
    case_table.py): without ``finished`` run directories, ``sphpetsc run``
    each of ``planned()`` ((out directory, the run's arguments after ``run``))
    on every rank; then on rank 0 ``print_table(table(runs))``, or the rows as
    JSON. Returns the first failed run's status."""
    runs = list(finished)
    if not runs:
        from mpi4py import MPI

        for out, arguments in planned():
            status = main(["run", *arguments, "--out", str(out)])
            if status:
                return status
            runs.append(out)
        if MPI.COMM_WORLD.rank:
            return 0
    rows = table(runs)
    if as_json:
        print(json.dumps(rows, indent=2))
    else:
        print_table(rows)
    return 0


def run_driver(main: Callable[[], int | None]) -> int:
    """A study driver's ``main`` with the exits of ``sphpetsc run``
    (:func:`_stop`); any other exception aborts the communicator."""
    from sphpetsc.mpiutil import install_abort_hook

    install_abort_hook()
    try:
        return main() or 0
    except (CaseError, SimulationError) as exc:
        _stop(exc, Path(sys.argv[0]).name)


def _stop(exc: CaseError | SimulationError, prog: str = "sphpetsc", kept: str = "") -> NoReturn:
    """Exit for bad input (``CaseError``, raised on every rank: one line on
    rank 0, status 2) or a run that cannot go on (status 3; a
    ``LibraryError``, maybe one rank's alone, from that rank by aborting the
    communicator); ``kept`` ends the message (what the run leaves)."""
    from mpi4py import MPI

    from sphpetsc.mpiutil import abort

    rank = MPI.COMM_WORLD.Get_rank()
    if isinstance(exc, CaseError):
        _fail(str(exc), 2, rank, prog)
    if isinstance(exc, LibraryError):
        abort(f"{prog}: error: run stopped: {exc}{kept}", 3)
    _fail(f"run stopped: {exc}{kept}", 3, rank, prog)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input, 3 run stopped)."""
    # One BLAS/OpenMP thread per MPI rank: threads competing with ranks for the
    # cores make PETSc's vector kernels several times slower. Before numpy loads.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    argv = list(sys.argv[1:] if argv is None else argv)
    ours, flags = split_petsc_flags(argv)
    args, extra = _parser().parse_known_args(ours)
    petsc_args = extra + flags  # a stray argument (in extra) first, to be reported
    if args.command == "run":
        return _run(args, petsc_args, argv)
    if petsc_args:
        _fail(f"unknown arguments {' '.join(petsc_args)}; see sphpetsc {args.command} --help", 2)
    try:
        return {"measure": _measure, "plot": _plot, "settings": _settings, "materials": _materials}[args.command](args)
    except CaseError as exc:
        _fail(str(exc), 2)
    return 0


def split_petsc_flags(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the rest, the PETSc flags) of a command line: a PETSc flag is a token
    with one dash and a letter (``-ppe_ksp_type``; sphpetsc's own options have
    two dashes, but for ``-h``), with the value that follows it unless that
    is another flag or a case file (``*.toml``). Split off before argparse,
    which would take a flag's value for the optional case file
    (``run --restart CK -ppe_pc_reuse 10``)."""
    rest, flags = [], []
    tokens = list(argv)
    k = 0
    while k < len(tokens):
        token = tokens[k]
        if token.startswith("-") and token[1:2].isalpha() and token != "-h":
            flags.append(token)
            after = tokens[k + 1] if k + 1 < len(tokens) else None
            if after is not None and not is_flag(after) and not after.endswith(".toml"):
                flags.append(after)
                k += 1
        else:
            rest.append(token)
        k += 1
    return rest, flags


def _check_outdir(path: Path) -> None:
    """Refuse an output directory that cannot be written, before anything is written."""
    if path.exists() and not path.is_dir():
        raise CaseError(f"--out {path}: exists and is not a directory; choose another output directory")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise CaseError(f"--out {path}: {probe} is not writable; choose a writable output directory")


def _prepare_outdir(path: Path, keep_outputs: bool = False) -> None:
    """Create the run directory; a new run (not a restart) removes an earlier run's outputs."""
    path.mkdir(parents=True, exist_ok=True)
    if keep_outputs:
        return
    for pattern in RUN_OUTPUTS + ("checkpoint_*.h5",):
        for old in path.glob(pattern):
            old.unlink()


def _run(args: argparse.Namespace, petsc_args: list[str], argv: list[str]) -> int:
    from sphpetsc.mpiutil import install_abort_hook, root_print
    from sphpetsc.petsc_setup import apply_defaults, init_petsc

    install_abort_hook()
    init_petsc(petsc_args)
    from mpi4py import MPI

    from sphpetsc.run import checkpoint

    comm = MPI.COMM_WORLD
    try:
        if petsc_args and not petsc_args[0].startswith("-"):
            raise CaseError(f"unexpected argument {petsc_args[0]!r}; PETSc flags start with '-', "
                            "case overrides use --set section.key=value")
        case = checkpoint.case_of_run(args.case, args.restart, args.set)
        outdir = Path(args.out or (args.restart.parent if args.restart else case.output.directory))
        _check_outdir(outdir)
    except CaseError as exc:
        _fail(str(exc), 2, comm.rank)
    from sphpetsc.analysis.measures import measured_keys
    from sphpetsc.solvers import ppe
    from sphpetsc.run.simulation import Simulation

    # Report misspelt or unused options (case [petsc] table and command line)
    # when PETSc finalises; -options_left 0 silences it.
    try:
        ppe.apply_options(comm, case.petsc)  # a bad solver flag stops the run before its directory is touched
    except CaseError as exc:
        _fail(str(exc), 2, comm.rank)
    apply_defaults([("options_left", "true")])
    if comm.rank == 0:
        _prepare_outdir(outdir, keep_outputs=args.restart is not None)
    comm.Barrier()
    command = "sphpetsc " + shlex.join(argv)
    try:
        sim = Simulation(comm, case, outdir, vtu=args.vtu or case.output.vtu, command=command,
                         restart=args.restart)
        root_print(f"sphpetsc {case.name}: {sim.manager.n_global} particles on {comm.size} rank(s), "
                   f"dt {case.numerics.dt:.3e} s{' (adaptive)' if case.numerics.adaptive_dt else ''}, "
                   f"t_end {case.numerics.t_end:.3e} s -> {outdir}", comm=comm)
        metrics = sim.run()
    except (CaseError, SimulationError) as exc:
        _stop(exc, kept=f"; earlier snapshots in {outdir} are kept")
    figures, reason = measured_keys(case.measure.to_dict())
    probe = () if case.measure.kind else ("p_center_1us_GPa",)
    keys = (*figures, *probe, "steps", "wall_s")
    root_print("metrics: " + ", ".join(f"{k} = {metrics.get(k)}" for k in keys), comm=comm)
    if metrics.get(reason):
        what = case.measure.kind or ("shock" if case.measure.flyer else "lengths")
        root_print(f"metrics: {what} not measured: {metrics[reason]}", comm=comm)
    return 0


def _measure(args: argparse.Namespace) -> int:
    from sphpetsc.analysis.lengths import format_comparison
    from sphpetsc.analysis.measures import measure_run

    metrics = measure_run(args.outdir)
    if args.json or not args.compare:
        print(json.dumps({k: v for k, v in metrics.items() if k != "case"}, indent=2, default=float))
    if args.compare:
        print(format_comparison(metrics))
    return 0


def _settings(args: argparse.Namespace) -> int:
    from sphpetsc.setup import reference

    if args.json_schema:
        print(json.dumps(reference.json_schema(), indent=1))
    else:
        print(reference.markdown(), end="")
    return 0


def _materials(args: argparse.Namespace) -> int:
    from sphpetsc.materials.library import library_markdown

    print(library_markdown(tuple(args.name)), end="")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from sphpetsc.analysis.plot import plot_run, plot_runs

    if args.labels is not None and len(args.labels) != len(args.outdir):
        raise CaseError(f"--labels: {len(args.labels)} labels for {len(args.outdir)} run directories; give one per run")
    if len(args.outdir) == 1:
        if args.out is not None or args.labels is not None or args.reference is not None:
            raise CaseError("--out, --labels and --reference are for a comparison: give two or more run directories")
        paths = plot_run(args.outdir[0], args.times)
    else:
        reference = None if args.reference is None else (float(args.reference[0]), float(args.reference[1]),
                                                          args.reference[2])
        paths = plot_runs(args.outdir, args.out or Path(args.outdir[0]), args.times, args.labels, reference)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
