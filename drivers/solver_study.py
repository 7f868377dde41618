#!/usr/bin/env python3
"""Linear-solver study on one frozen PPE of an impact.

    mpirun -n 2 python drivers/solver_study.py cases/howell_ball_al_al.toml --time 1e-6 [--dt 1e-9]
        [--options-file sets.txt] [--json] [--save DIR]
    mpirun -n 2 python drivers/solver_study.py --load DIR [--options-file sets.txt] [--json]

Advances the case to ``--time`` (default 1 us), keeps that step's pressure
Poisson system (matrix and right-hand side, and its near operator of radius
``--near-radius`` for the sets that build their preconditioner on it,
``-ppe_pc_near_radius``, sphpetsc.solvers.ppe), writes it as PETSc binary to
``DIR/ppe_A.bin``, ``DIR/ppe_b.bin``, ``DIR/ppe_P.bin`` and its radius to
``DIR/ppe_near.json`` (``--save DIR``, default
``runs/<case file's stem>_ppe_<time>s``), then solves it with each option set
(one per line of ``--options-file``, or the built-in list), all from a zero
initial guess to the same relative residual ||b - A x|| / ||b|| <= --rtol in
the unpreconditioned norm, each timed on its second solve (the first warms up
the libraries). A set with ``-pc_near_radius c`` builds its preconditioner on
the near operator (which the system must have for that c); the others on the
matrix itself. Prints iterations, set-up and solve time, the true
final residual and the speed-up over the paper's point iteration. ``--load DIR``
solves a system kept by ``--save DIR`` instead of advancing a case (seconds
instead of minutes, for trying option sets).
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from sphpetsc.errors import CaseError

POINT = "-ksp_type richardson -pc_type jacobi"
OTHERS = [
    "-ksp_type cg -pc_type hypre -pc_hypre_type boomeramg",  # hypre's own smoother (hybrid Gauss-Seidel)
    "-ksp_type cg -pc_type hypre -pc_hypre_boomeramg_coarsen_type HMIS -pc_hypre_boomeramg_interp_type ext+i",
    "-ksp_type cg -pc_type hypre -pc_hypre_boomeramg_strong_threshold 0.5",
    "-ksp_type cg -pc_type hypre -pc_hypre_boomeramg_agg_nl 1 -pc_hypre_boomeramg_coarsen_type HMIS",
    "-ksp_type gmres -ksp_pc_side right -pc_type hypre",
    "-ksp_type cg -pc_type gamg",
    "-ksp_type cg -pc_type jacobi",
    "-ksp_type cg -pc_type sor -pc_sor_local_symmetric",
    "-ksp_type gmres -ksp_pc_side right -pc_type sor",
    "-ksp_type cg -pc_type bjacobi -sub_pc_type icc",
    "-ksp_type preonly -pc_type lu -pc_factor_mat_solver_type mumps",
    POINT,
]


def frozen_system(args, petsc_args):
    """Advance the case and return (PETSc, comm, A, b) of the PPE at --time."""
    from sphpetsc.petsc_setup import init_petsc

    PETSc = init_petsc(petsc_args)
    from mpi4py import MPI

    from sphpetsc.solvers.ppe import NEAR_RADIUS
    from sphpetsc.run.simulation import study_simulation

    comm = MPI.COMM_WORLD
    sets = list(args.set) + ([f"numerics.dt={args.dt!r}"] if args.dt else [])
    sim = study_simulation(comm, args.case, sets, "solver_study_")
    dt = sim.case.numerics.dt
    steps = max(1, round(args.time / dt))
    solver = sim.scheme.ppe
    for k in range(steps):
        solver.keep_last = k == steps - 1  # the last system, for its near operator
        sim.advance(dt)
    radius = NEAR_RADIUS if args.near_radius is None else args.near_radius
    near = Near(solver.near_operator(radius), radius) if radius > 0 else Near(None, 0.0)
    return PETSc, comm, solver.mat, solver.b, sim.manager.n_global, near


class Near:
    """The near operator of a system (None if it has none) and its radius [h_ab]."""

    FILE = "ppe_near.json"

    def __init__(self, mat, radius: float) -> None:
        self.mat, self.radius = mat, radius if mat is not None else 0.0

    def operators(self, A, option_set: str):
        """(Amat, Pmat) for an option set: the near operator if the set asks for
        it with -pc_near_radius (the system's radius), else A twice."""
        radius = float(options_of(option_set).get("pc_near_radius") or 0.0)
        if radius == 0.0:
            return A, A
        if self.mat is None or abs(radius - self.radius) > 1e-12 * radius:
            have = f"the near operator of radius {self.radius:g} only" if self.mat is not None else "no near operator"
            raise CaseError(f"the set '{option_set}' asks for -pc_near_radius {radius:g}; "
                             f"the system has {have} (advance or --save it with -ppe_pc_near_radius {radius:g})")
        return A, self.mat


def options_of(option_set: str) -> dict[str, str]:
    """The (name, value) options of a set's flags, names without the ``ppe_``
    prefix (the sets are written as the run's flags or without the prefix)."""
    from sphpetsc.petsc_setup import option_pairs

    return {name.removeprefix("ppe_"): value for name, value in option_pairs(shlex.split(option_set))}


def builtin_sets() -> list[str]:
    """The run's default PPE solver (sphpetsc.solvers.ppe.default_options, without
    its tolerance and set-up reuse) first, then the other built-in sets."""
    from sphpetsc.solvers.ppe import NEAR_RADIUS, PREFIX, default_options

    skip = {PREFIX + "ksp_rtol", PREFIX + "pc_reuse"}
    default = " ".join(f"-{k.removeprefix(PREFIX)} {v}" for k, v in default_options() if k not in skip)
    # BoomerAMG (Jacobi smoother, HMIS coarsening) built on the near operator (-ppe_pc_near_radius)
    near = ("-ksp_type cg -pc_type hypre -pc_hypre_boomeramg_relax_type_all Jacobi "
            f"-pc_hypre_boomeramg_coarsen_type HMIS -pc_near_radius {NEAR_RADIUS}")
    return [default] + [s for s in OTHERS if s not in (default, POINT)] + [near, POINT]


def saved_system(directory: Path, petsc_args):
    """(PETSc, comm, A, b, n_rows, Near) of a system written by --save."""
    from sphpetsc.petsc_setup import init_petsc

    PETSc = init_petsc(petsc_args)
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    objs = []
    names = [("ppe_A.bin", PETSc.Mat), ("ppe_b.bin", PETSc.Vec)]
    near_file = directory / Near.FILE
    radius = json.loads(near_file.read_text())["near_radius"] if near_file.is_file() else 0.0
    if radius > 0:
        names.append(("ppe_P.bin", PETSc.Mat))
    for name, kind in names:
        path = directory / name
        if not path.is_file():
            raise CaseError(f"--load {directory}: no {name} (write it with --save)")
        viewer = PETSc.Viewer().createBinary(str(path), "r", comm=comm)
        obj = kind().create(comm=comm)
        if kind is PETSc.Mat:
            obj.setType(PETSc.Mat.Type.AIJ)
        obj.load(viewer)
        viewer.destroy()
        objs.append(obj)
    A, b = objs[:2]
    return PETSc, comm, A, b, A.getSize()[0], Near(objs[2] if radius > 0 else None, radius)


def clear_prefix(PETSc, prefix: str) -> None:
    opts = PETSc.Options()
    for name in list(opts.getAll()):
        if name.startswith(prefix):
            opts.delValue("-" + name)


def timed_solve(PETSc, comm, A, b, P, prefix: str, rtol: float, max_it: int) -> dict:
    """Set-up and solve of A x = b with a fresh KSP of options ``prefix`` from
    a zero guess, its preconditioner built on ``P``. The KSP is destroyed even
    when PETSc or hypre fails (the error propagates), and hypre's error flag
    is then cleared, so a failing set cannot fail the sets after it."""
    from sphpetsc.petsc_setup import clear_hypre_errors

    ksp = PETSc.KSP().create(comm=comm)
    try:
        ksp.setOptionsPrefix(prefix)
        ksp.setOperators(A, P)
        ksp.setTolerances(rtol=rtol, atol=0.0, max_it=max_it)
        ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
        ksp.setFromOptions()
        if ksp.getType() == "preonly":
            ksp.setNormType(PETSc.KSP.NormType.NONE)
        x = b.duplicate()
        x.set(0.0)  # the same zero initial guess for every set
        comm.Barrier()
        t0 = time.perf_counter()
        ksp.setUp()
        ksp.getPC().setUp()
        comm.Barrier()
        t1 = time.perf_counter()
        ksp.solve(b, x)
        comm.Barrier()
        t2 = time.perf_counter()
        r = b.duplicate()
        A.mult(x, r)
        r.aypx(-1.0, b)
        return {"ksp": ksp.getType(), "pc": ksp.getPC().getType(),
                "iterations": ksp.getIterationNumber(), "reason": int(ksp.getConvergedReason()),
                "setup_s": t1 - t0, "solve_s": t2 - t1, "total_s": t2 - t0,
                "true_relative_residual": r.norm() / b.norm()}
    except PETSc.Error:
        clear_hypre_errors()  # before the destroy: hypre would report the old error again
        raise
    finally:
        ksp.destroy()


def solve_with(PETSc, comm, A, b, near: Near, option_set: str, rtol: float, max_it: int) -> dict:
    """One option set on (A, b) (prefix 'study_'), timed on its second
    :func:`timed_solve`: the first pays each library's one-time start-up
    (hypre's, in particular, fell on whichever set came first), not the set's cost."""
    A, P = near.operators(A, option_set)
    prefix = "study_"
    clear_prefix(PETSc, prefix)
    opts = PETSc.Options()
    for name, value in options_of(option_set).items():
        if name != "pc_near_radius":  # sphpetsc's, not the KSP's: it chose P above
            opts.setValue(prefix + name, value)
    timed_solve(PETSc, comm, A, b, P, prefix, rtol, max_it)  # warm-up
    result = {"options": option_set, **timed_solve(PETSc, comm, A, b, P, prefix, rtol, max_it)}
    clear_prefix(PETSc, prefix)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", nargs="?", default="cases/howell_ball_al_al.toml")
    ap.add_argument("--time", type=float, default=1e-6, help="advance to this time [s] (default 1e-6)")
    ap.add_argument("--dt", type=float, help="override numerics.dt")
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    ap.add_argument("--options-file", type=Path, help="one PETSc option set per line ('#' comments)")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--near-radius", type=float,
                    help="radius [h_ab] of the near operator kept with the system (default sphpetsc.solvers.ppe.NEAR_RADIUS; 0: none)")
    ap.add_argument("--max-it", type=int, default=1000000)
    ap.add_argument("--save", type=Path, help="directory for ppe_A.bin, ppe_b.bin (and the near operator); "
                    "default runs/<case file's stem>_ppe_<time>s (not with --load)")
    ap.add_argument("--load", type=Path, help="solve the system a --save wrote there (no case run)")
    ap.add_argument("--json", action="store_true")
    args, petsc_args = ap.parse_known_args(argv)
    from sphpetsc.petsc_setup import error_message

    sets = None
    if args.options_file:
        if not args.options_file.is_file():
            raise CaseError(f"--options-file {args.options_file}: no such file; give one option set per line")
        lines = [l.split("#")[0].strip() for l in args.options_file.read_text().splitlines()]
        sets = [l for l in lines if l]
        if POINT not in sets:
            sets.append(POINT)
    if args.load:
        PETSc, comm, A, b, n, near = saved_system(args.load, petsc_args)
    else:
        PETSc, comm, A, b, n, near = frozen_system(args, petsc_args)
        args.save = args.save or Path("runs") / f"{Path(args.case).stem}_ppe_{args.time:g}s"
    sets = sets or builtin_sets()
    if args.save:
        if comm.rank == 0:
            args.save.mkdir(parents=True, exist_ok=True)
        comm.Barrier()
        objs = [(A, "ppe_A.bin"), (b, "ppe_b.bin")] + ([(near.mat, "ppe_P.bin")] if near.mat is not None else [])
        for obj, name in objs:
            viewer = PETSc.Viewer().createBinary(str(args.save / name), "w", comm=comm)
            obj.view(viewer)
            viewer.destroy()
        if comm.rank == 0:
            (args.save / Near.FILE).write_text(json.dumps({"near_radius": near.radius}) + "\n")
    results = []
    for option_set in sets:
        try:
            results.append(solve_with(PETSc, comm, A, b, near, option_set, args.rtol, args.max_it))
        except PETSc.Error as exc:  # an option set this build or system cannot run: report it, go on
            results.append({"options": option_set, "error": error_message(exc), "iterations": 0,
                            "setup_s": float("nan"), "solve_s": float("nan"), "total_s": float("nan"),
                            "true_relative_residual": float("nan")})
    point = next(r for r in results if r["options"] == POINT)
    for r in results:
        r["speedup_vs_point"] = point["total_s"] / r["total_s"] if r["total_s"] > 0 else float("nan")
    source = f"the system saved in {args.load}" if args.load else f"{args.case} at t = {args.time:g} s"
    out = {"case": str(args.load) if args.load else args.case, "time_s": None if args.load else args.time,
           "n_rows": n, "ranks": comm.size, "rtol": args.rtol, "saved_to": str(args.save) if args.save else None,
           "results": results, "speedup_default_vs_point": results[0]["speedup_vs_point"]}
    if comm.rank == 0:
        if args.json:
            print(json.dumps(out, indent=2))
        else:
            print(f"PPE of {source}: {n} rows, {comm.size} rank(s), "
                  f"relative residual {args.rtol:g}, zero initial guess"
                  + (f"; matrix and right-hand side written to {args.save}" if args.save else ""))
            width = max(len("options"), *(len(r["options"]) for r in results))  # whole sets: they differ at the end
            print(f"{'options':<{width}} {'its':>7} {'setup s':>8} {'solve s':>8} {'true res':>9} {'speed-up':>8}")
            for r in results:
                if "error" in r:
                    print(f"{r['options']:<{width}} failed: {r['error']}")
                    continue
                print(f"{r['options']:<{width}} {r['iterations']:7d} {r['setup_s']:8.3f} {r['solve_s']:8.3f} "
                      f"{r['true_relative_residual']:9.1e} {r['speedup_vs_point']:8.1f}")
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
