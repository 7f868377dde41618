"""The study drivers run end to end on a small case under mpirun -n 2 and
print what docs/BENCHMARKS.md and docs/METHOD.md quote from them."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sph_setup import REPO, load_driver, mpi_env

COARSE = REPO / "cases" / "howell_ball_al_al_coarse.toml"
SMALL = ["--set", "numerics.dx=5e-4", "--set", "output.times=[]"]
pytestmark = pytest.mark.skip_in_parallel  # each test launches its own mpirun


def driver(name: str, *args: str, nproc: int = 2, check: bool = True, cwd=REPO) -> subprocess.CompletedProcess:
    cmd = [shutil.which("mpirun"), "-n", str(nproc), "--oversubscribe", sys.executable,
           str(REPO / "drivers" / name), *args]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=180,
                          stdin=subprocess.DEVNULL, cwd=cwd)
    assert proc.returncode == 0 or not check, proc.stderr[-2000:]
    return proc


@pytest.mark.slow
def test_bench_step_json(tmp_path):
    out = json.loads(driver("bench_step.py", str(COARSE), "--advance", "3", "--steps", "4", "--json", *SMALL).stdout)
    for key in ("phases", "ppe_s_per_step", "other_s_per_step", "particle_steps_per_s",
                "peak_rss_mb_per_rank", "n_particles", "ranks"):
        assert key in out
    assert out["ranks"] == 2 and len(out["peak_rss_mb_per_rank"]) == 2
    assert out["ppe_s_per_step"] == pytest.approx(out["phases"]["PPE setup"] + out["phases"]["PPE solve"])
    assert out["other_s_per_step"] == pytest.approx(sum(out["phases"].values()) - out["ppe_s_per_step"])
    assert all(v >= 0 for v in out["phases"].values()) and out["phases"]["PPE solve"] > 0
    assert out["ppe_iterations_per_step"] >= 1
    assert 0.0 <= out["ppe_setups_per_step"] <= 1.0  # at most one AMG set-up per solve
    # at most one cut to the support per step, two if a step's reach outgrew its margin
    assert 0.0 <= out["support_cuts_per_step"] <= 2.0
    ranks = out["per_rank"]
    assert len(ranks) == 2 and sum(r["n_owned"] for r in ranks) == out["n_particles"]
    for name, worst in out["phases"].items():  # the table is the per-phase maximum
        assert worst == pytest.approx(max(r["phases"][name] for r in ranks))
    for r in ranks:  # each rank's phases, with the rest no event covers, make up its own wall time
        # (to 0.1 %: the events run on PETSc's clock, the wall on perf_counter)
        assert sum(r["phases"].values()) == pytest.approx(r["wall_s_per_step"], rel=1e-3)
    assert out["wall_s_per_step"] == max(r["wall_s_per_step"] for r in ranks)  # the run's is the longest
    # the halo's traffic: at least the projection's five updates of 11 float64 per ghost (docs/METHOD.md)
    assert out["scheme"] == "projection" and out["dx_m"] == 5e-4 and len(out["load_1min"]) == 2
    assert out["ghost_updates_per_step"] >= 5 and out["ghost_columns_per_step"] >= 11
    (tmp_path / "paper_1rank_1.json").write_text(json.dumps(out))
    (tmp_path / "paper_2rank_1.json").write_text(json.dumps(out))
    (tmp_path / "concurrent_1rank_1a.json").write_text(json.dumps(out))
    summary = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_summary.py"), str(tmp_path)],
                             capture_output=True, text=True, timeout=60)
    assert summary.returncode == 0 and "c1. strong scaling 1.00x" in summary.stdout
    assert "perfect scaling on this machine would be 2.00x" in summary.stdout
    assert "| PPE iterations per step |" in summary.stdout
    # e: the validated schedule times its 0.25 ns part to 5 us from the window, the 4 ns rest not
    assert f"{round(5e-6 / out['dt_s'])} steps x" in summary.stdout and "750 longer steps" in summary.stdout
    # One part at a time (the blocks of docs/BENCHMARKS.md), and the plot by phase.
    phases = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_summary.py"), str(tmp_path), "--part",
                             "phases", "--plot", str(tmp_path / "phases.png")], capture_output=True, text=True,
                            timeout=60)
    assert phases.returncode == 0 and phases.stdout.startswith("| phase (ms/step) |")
    assert "c1." not in phases.stdout and phases.stdout in summary.stdout
    assert (tmp_path / "phases.png").read_bytes()[:4] == b"\x89PNG"
    # bench_compare.py's runs kept in subfolders: windows side by side, a line per set of whole runs.
    whole = {"wall_s": 100.0, "cpu_time_s": 190.0, "steps": 3655, "ranks": 2, "git_revision": "abc1234",
             "load_1min": [1.0, 2.5]}
    for name, sides in (("window", (out, out)), ("run", (whole, {**whole, "wall_s": 80.0, "git_revision": "def5678"}))):
        (tmp_path / name).mkdir()
        for x, result in zip("AB", sides):
            (tmp_path / name / f"{x}_1.json").write_text(json.dumps(result))
    compare = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_summary.py"), str(tmp_path), "--part",
                              "compare", "--sets", "window", "run"], capture_output=True, text=True, timeout=60)
    assert compare.returncode == 0 and compare.stdout.startswith("| phase (ms/step) | window, A | window, B |")
    assert ("run: A abc1234 100.0 s, B def5678 80.0 s wall (medians of 1 and 1, B / A = 0.800; runs 100.0 and "
            "80.0 s); processor time of the ranks 190.0 and 190.0 s; 3655 and 3655 steps on 2 ranks; load average "
            "1.00-2.50") in compare.stdout
    empty = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_summary.py"), str(tmp_path), "--part",
                            "compare", "--sets", "none"], capture_output=True, text=True, timeout=60)
    assert empty.returncode == 2 and "no bench_compare runs" in empty.stderr


def _window(case: str, pairs: int, seconds: dict[str, float], wall: float) -> dict:
    """A bench_step.py --json window of SAV1 on 2 ranks of 1000 particles and ``pairs`` pairs each, each rank
    ``seconds`` per step of the phases given."""
    rank = {"phases": seconds, "wall_s_per_step": wall, "n_owned": 1000, "pairs": pairs}
    return {"case": case, "scheme": "sav1", "n_particles": 2000, "ranks": 2, "steps": 80, "dt_s": 1e-10,
            "wall_s_per_step": wall, "per_rank": [rank, rank], "load_1min": [0.9, 1.2]}


def test_bench_summary_per_pair_sets_3d_beside_2d(tmp_path, capsys):
    # 2D: 20000 pairs a rank, pair geometry 0.2 ms a step on each (10 ns per pair), two windows whose wall
    # times 40 and 60 ms give the median 50; 3D: 80000 pairs, 1.2 ms (15 ns per pair).
    summary = load_driver("bench_summary")
    two = {"pair geometry": 2e-4, "stress step": 6e-4, "continuity": 1e-4, "pair search": 4e-5}
    three = {"pair geometry": 1.2e-3, "stress step": 4.0e-3, "continuity": 4e-4, "pair search": 8e-5}
    for name, window in (("2d_1", _window("plane", 20000, two, 0.04)), ("2d_2", _window("plane", 20000, two, 0.06)),
                         ("3d_1", _window("cube", 80000, three, 0.2))):
        (tmp_path / f"{name}.json").write_text(json.dumps(window))
    assert summary.main([str(tmp_path), "--part", "per_pair"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("2D: plane, 2000 particles, sav1, 2 ranks, 80 steps of 1e-10 s; 3D: cube, 2000 particles, "
                          "sav1, 2 ranks, 80 steps of 1e-10 s. Medians of 2 and 1 windows, load average 0.90-1.20.")
    rows = {r[0]: r[1:] for r in ([c.strip() for c in line.strip("|").split("|")] for line in out.splitlines()
                                  if line.startswith("| ") and "---" not in line)}
    assert rows["pairs per rank"] == ["20000", "80000", "4.00"]
    assert rows["pairs per particle"] == ["20.0", "80.0", "4.00"]
    assert rows["pair geometry (ns/pair/step)"] == ["10.0", "15.0", "1.50"]
    assert rows["stress step (ns/pair/step)"] == ["30.0", "50.0", "1.67"]
    assert rows["continuity (ns/pair/step)"] == ["5.0", "5.0", "1.00"]
    assert rows["the three (ns/pair/step)"] == ["45.0", "70.0", "1.56"]
    assert rows["pair search (ns/pair/step)"] == ["2.0", "1.0", "0.50"]
    assert rows["wall (ms/step)"] == ["50.0", "200.0", "4.00"]
    # 2D windows at the 3D one's pairs per rank (80000), pair geometry 1.0 ms (12.5 ns per pair): beside them
    large = {"pair geometry": 1.0e-3, "stress step": 3.2e-3, "continuity": 4e-4, "pair search": 1.6e-4}
    (tmp_path / "large2d_1.json").write_text(json.dumps(_window("plane", 80000, large, 0.16)))
    assert summary.main([str(tmp_path), "--part", "per_pair"]) == 0
    out = capsys.readouterr().out
    assert "; 2D at the 3D's pairs per rank: plane, 2000 particles" in out and "Medians of 2 and 1 and 1 windows" in out
    rows = {r[0]: r[1:] for r in ([c.strip() for c in line.strip("|").split("|")] for line in out.splitlines()
                                  if line.startswith("| ") and "---" not in line)}
    assert rows["pair geometry (ns/pair/step)"] == ["10.0", "15.0", "1.50", "12.5", "1.20"]
    assert rows["the three (ns/pair/step)"] == ["45.0", "70.0", "1.56", "57.5", "1.22"]
    (tmp_path / "3d_1.json").unlink()
    assert summary.main([str(tmp_path), "--part", "per_pair"]) == 2
    assert "no 2D and 3D windows" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_step_from_a_checkpoint(tmp_path):
    # A window late in a run: bench_step continues a checkpoint (its own case,
    # no case file) and times the steps after it.
    run = tmp_path / "run"
    made = subprocess.run([shutil.which("mpirun"), "-n", "2", "--oversubscribe", sys.executable, "-m", "sphpetsc",
                           "run", str(COARSE), "--out", str(run), "--set", "numerics.dx=5e-4", "--set",
                           "numerics.dt=1e-9", "--set", "numerics.t_end=6e-9", "--set", "output.every=0.0",
                           "--set", "output.checkpoint_every=4"],
                          env=mpi_env(), capture_output=True, text=True, timeout=120, cwd=REPO)
    assert made.returncode == 0, made.stderr[-2000:]
    ckpt = run / "checkpoint_000000004.h5"
    out = json.loads(driver("bench_step.py", "--restart", str(ckpt), "--advance", "0", "--steps", "2",
                            "--json").stdout)
    assert out["restart"] == str(ckpt) and out["t_start_s"] == pytest.approx(4e-9, rel=1e-12)
    assert out["n_particles"] == json.loads((run / "metrics.json").read_text())["n_particles"]
    assert out["steps"] == 2 and out["phases"]["PPE solve"] > 0


@pytest.mark.slow
def test_solver_study_json(tmp_path):
    sets = tmp_path / "sets.txt"
    sets.write_text("-ksp_type cg -pc_type hypre  # BoomerAMG on the matrix\n-ksp_type cg -pc_type jacobi\n"
                    "-ksp_type cg -pc_type hypre -pc_near_radius 1.15  # on its near operator\n")
    out = json.loads(driver("solver_study.py", str(COARSE), "--time", "5e-9", "--dt", "1e-9", "--json",
                            "--options-file", str(sets), "--save", str(tmp_path), *SMALL).stdout)
    names = [r["options"] for r in out["results"]]
    assert names == ["-ksp_type cg -pc_type hypre", "-ksp_type cg -pc_type jacobi",
                     "-ksp_type cg -pc_type hypre -pc_near_radius 1.15", "-ksp_type richardson -pc_type jacobi"]
    for r in out["results"]:  # the same residual from the same guess
        assert r["true_relative_residual"] <= 1.01e-8 and r["iterations"] > 0
    assert out["speedup_default_vs_point"] == pytest.approx(out["results"][0]["speedup_vs_point"])
    assert all((tmp_path / f).stat().st_size > 0 for f in ("ppe_A.bin", "ppe_b.bin", "ppe_P.bin"))
    assert json.loads((tmp_path / "ppe_near.json").read_text()) == {"near_radius": 1.15}
    # The saved system, loaded on one rank, is the same system: same iterations per set.
    again = json.loads(driver("solver_study.py", "--load", str(tmp_path), "--json", "--options-file", str(sets),
                              nproc=1).stdout)
    assert again["n_rows"] == out["n_rows"] and again["ranks"] == 1
    for a, b in zip(again["results"], out["results"]):
        assert a["options"] == b["options"] and a["true_relative_residual"] <= 1.01e-8
    assert again["results"][1]["iterations"] == out["results"][1]["iterations"]  # CG + Jacobi: rank-independent
    # The near operator is a sparser matrix of the same system: BoomerAMG on it
    # reaches the same residual (the set that used it converged, above).
    # A radius the system has no near operator for is refused, naming both.
    sets.write_text("-ksp_type cg -pc_type hypre -pc_near_radius 2\n")
    bad = driver("solver_study.py", "--load", str(tmp_path), "--options-file", str(sets), nproc=1, check=False)
    assert bad.returncode != 0 and "-pc_near_radius 2" in bad.stderr and "radius 1.15 only" in bad.stderr
    # The built-in list holds a set on the near operator, and it converges on the saved one.
    builtin = json.loads(driver("solver_study.py", "--load", str(tmp_path), "--json", nproc=1).stdout)["results"]
    on_near = [r for r in builtin if "-pc_near_radius 1.15" in r["options"]]
    assert len(on_near) == 1 and on_near[0]["true_relative_residual"] <= 1.01e-8
    assert "-pc_near_radius" not in builtin[0]["options"]  # the run's default: on the matrix itself
    # The printed table names every set in full (they differ at their ends).
    table = driver("solver_study.py", "--load", str(tmp_path), nproc=1).stdout
    assert all(r["options"] in table for r in builtin)
    # The option files shipped with the drivers hold valid sets: each one converges on the saved system.
    for shipped in sorted((REPO / "drivers").glob("solver_sets_*.txt")):
        study = json.loads(driver("solver_study.py", "--load", str(tmp_path), "--json", "--options-file",
                                  str(shipped), nproc=1).stdout)
        assert len(study["results"]) > 5 and all(r["reason"] > 0 for r in study["results"]), shipped.name


# A saved system whose near operator has an empty row, on which hypre's
# set-up with the l1-Jacobi smoother fails inside hypre.
FAILING_SYSTEM = """
import json, sys
from sphpetsc.petsc_setup import init_petsc
PETSc = init_petsc([])
n, out = 60, sys.argv[1]
def laplacian(empty_row=None):
    A = PETSc.Mat().createAIJ([n, n], nnz=3, comm=PETSc.COMM_SELF)
    for i in range(n):
        if i != empty_row:
            A[i, i] = 2.0
            for j in (i - 1, i + 1):
                if 0 <= j < n and j != empty_row:
                    A[i, j] = -1.0
    A.assemble()
    return A
b = PETSc.Vec().createSeq(n)
b.set(1.0)
for obj, name in ((laplacian(), "ppe_A.bin"), (b, "ppe_b.bin"), (laplacian(10), "ppe_P.bin")):
    viewer = PETSc.Viewer().createBinary(f"{out}/{name}", "w", comm=PETSc.COMM_SELF)
    obj.view(viewer)
    viewer.destroy()
open(f"{out}/ppe_near.json", "w").write(json.dumps({"near_radius": 1.15}))
"""


@pytest.mark.slow
def test_solver_study_writes_its_system_by_default(tmp_path):
    # Without --save the advanced system still goes to disk (runs/<case stem>_ppe_<time>s).
    sets = tmp_path / "sets.txt"
    sets.write_text("-ksp_type cg -pc_type jacobi\n")
    out = json.loads(driver("solver_study.py", str(COARSE), "--time", "3e-9", "--dt", "1e-9", "--json",
                            "--options-file", str(sets), *SMALL, cwd=tmp_path).stdout)
    saved = tmp_path / "runs" / "howell_ball_al_al_coarse_ppe_3e-09s"
    assert out["saved_to"] == str(saved.relative_to(tmp_path))
    assert all((saved / f).stat().st_size > 0 for f in ("ppe_A.bin", "ppe_b.bin", "ppe_near.json"))
    again = json.loads(driver("solver_study.py", "--load", str(saved), "--json", "--options-file", str(sets),
                              cwd=tmp_path).stdout)
    assert again["saved_to"] is None  # --load writes nothing
    assert again["results"][0]["iterations"] == out["results"][0]["iterations"]  # the same system


@pytest.mark.slow
def test_solver_study_goes_on_after_a_failing_set(tmp_path):
    # hypre keeps one process-wide error flag: unless the study clears it, the
    # set after a failed BoomerAMG set-up fails too, and so does PETSc's
    # clean-up of the failed KSP at exit.
    made = subprocess.run([sys.executable, "-c", FAILING_SYSTEM, str(tmp_path)], env=mpi_env(),
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert made.returncode == 0, made.stderr[-2000:]
    sets = tmp_path / "sets.txt"
    sets.write_text("-ksp_type cg -pc_type hypre -pc_hypre_boomeramg_relax_type_all l1scaled-Jacobi "
                    "-pc_near_radius 1.15\n-ksp_type cg -pc_type hypre\n")
    proc = driver("solver_study.py", "--load", str(tmp_path), "--json", "--options-file", str(sets), nproc=1)
    failed, after, point = json.loads(proc.stdout)["results"]
    assert failed["error"].startswith("PETSc error 76: Error in external library"), failed
    assert after["reason"] > 0 and after["true_relative_residual"] <= 1.01e-8  # not poisoned by the failure
    assert point["reason"] > 0
    assert "Exception ignored" not in proc.stderr and "PETSC ERROR" not in proc.stderr
    table = driver("solver_study.py", "--load", str(tmp_path), "--options-file", str(sets), nproc=1).stdout
    assert "-pc_near_radius 1.15 failed: PETSc error 76" in table


@pytest.mark.slow
def test_replay_study_finds_a_kick_and_replays_it_per_value():
    # A low limit (just above the impact speed) makes the first jetting step the "kick".
    proc = driver("replay_study.py", str(COARSE), "--set", "numerics.dt=1e-9", "--find", "speed", "--limit", "3200",
                  "--until", "2e-7", "--vary", "numerics.pressure_gradient", "consistent", "symmetric", *SMALL)
    assert "--find speed: the state before step" in proc.stdout
    lines = [l for l in proc.stdout.splitlines() if l.startswith("numerics.pressure_gradient = ")]
    assert [l.split(":")[0] for l in lines] == ["numerics.pressure_gradient = consistent",
                                                "numerics.pressure_gradient = symmetric"]
    # The replayed step is the one that made a particle faster than the limit.
    assert all(float(l.split("fastest particle ")[1].split()[0]) > 3200 for l in lines)


@pytest.mark.slow
def test_replay_study_finds_the_first_step_over_an_energy_threshold():
    # An impact only loses energy; the first step that loses less than 1e-3 E0
    # comes after the first contact steps. Replayed with the case as given, it
    # must again change the energy by more than -1e-3 E0, and start where the
    # search left it.
    proc = driver("replay_study.py", str(COARSE), "--set", "numerics.dt=1e-9", "--find", "energy-rise",
                  "--rise=-1e-3", "--until", "2e-7", *SMALL)
    head, line = proc.stdout.splitlines()[-2:]
    step = int(head.split("the state before step ")[1].split()[0])
    assert step > 1, proc.stdout
    assert line.startswith("case as given: ")
    assert float(line.split("largest rise in a step ")[1].split(",")[0]) > -1e-3


@pytest.mark.slow
def test_replay_study_continues_one_state_per_value():
    proc = driver("replay_study.py", str(COARSE), "--set", "numerics.dt=1e-9", "--at-step", "5", "--steps", "3",
                  "--vary", "numerics.projection_relaxation", "1", "0.5", *SMALL)
    lines = [l for l in proc.stdout.splitlines() if l.startswith("numerics.projection_relaxation")]
    assert [l.split(":")[0] for l in lines] == ["numerics.projection_relaxation = 1",
                                                "numerics.projection_relaxation = 0.5"]
    # Both continue from the same state: the same starting energy, and different ends.
    starts = {l.split("E/E0 ")[1].split(" ")[0] for l in lines}
    ends = {l.split("-> ")[1].split(" ")[0] for l in lines}
    assert len(starts) == 1 and len(ends) == 2


@pytest.mark.slow
def test_validation_report_of_a_run_and_of_its_kept_summary(tmp_path):
    # A short impact on 2 ranks; the report measures it from its snapshots, keeps
    # a small summary, and prints the same tables from the summary alone.
    run = tmp_path / "impact"
    cmd = [shutil.which("mpirun"), "-n", "2", "--oversubscribe", sys.executable, "-m", "sphpetsc", "run", str(COARSE),
           "--out", str(run), "--set", "numerics.dx=5e-4", "--set", "numerics.t_end=3e-7", "--set",
           "numerics.dt=1e-9", "--set", "output.every=1e-7"]
    made = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert made.returncode == 0, made.stderr[-2000:]
    report = [sys.executable, str(REPO / "drivers" / "validation_report.py")]
    kept = tmp_path / "kept"
    first = subprocess.run([*report, str(run), "--save", str(kept)], env=mpi_env(), capture_output=True, text=True,
                           timeout=120)
    assert first.returncode == 0, first.stderr[-2000:]
    again = subprocess.run([*report, str(kept)], env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and again.stdout == first.stdout
    summary = json.loads((kept / "impact.json").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    assert summary["d_cra_cm"] == metrics["d_cra_cm"] and summary["steps"] == metrics["steps"] == 300
    assert summary["ranks"] == 2 and summary["command"].startswith("mpirun -n 2 sphpetsc run ")
    # An impact of one material on 2 ranks: momentum kept to round-off, kinetic energy lost, nothing kicked.
    assert summary["momentum_drift_rel"] < 1e-12 and summary["ke_end_over_start"] < 1.0
    assert summary["n_faster_than_5x_impact"] == 0 and summary["energy_max_over_start"] == 1.0
    assert (kept / "impact.json").stat().st_size < 4000
    # the core pressure: none at 1 us (the run ends at 0.3 us); at 0.3 us a mass-weighted mean of the
    # pressures of the projectile's particles that started within a fifth of its radius of its centre
    assert summary["p_core_1us_GPa"] is None
    from sphpetsc.io import snapshots as io
    snaps = io.list_snapshots(run)
    _, first_fields, meta = io.read_snapshot(snaps[0])
    _, last_fields, _ = io.read_snapshot(snaps[-1])
    case = meta["case"]
    disk = next(b for b in case["bodies"] if b["name"] == case["measure"]["projectile"])
    core = (first_fields["body"] == case["bodies"].index(disk)) & (
        np.linalg.norm(first_fields["x"] - disk["centre"], axis=1) < 0.2 * disk["radius"])
    at = load_driver("validation_report").core_pressure_at(last_fields, first_fields, case)  # the 0.3 us snapshot
    assert core.sum() >= 4 and last_fields["P"][core].min() / 1e9 <= at <= last_fields["P"][core].max() / 1e9
    assert at == pytest.approx(np.mean(last_fields["P"][core]) / 1e9, rel=1e-12)  # one material: equal masses
    assert "| impact | incompressible | 0.5 | 1 |" in first.stdout  # projection, dx (mm), dt (ns)
    # The dt study's history of the same run: its lengths at 0.1, 0.2, 0.3 us, the last the metrics'.
    hist = subprocess.run([sys.executable, str(REPO / "drivers" / "dt_study.py"), "--table", str(run), "--history",
                           "--every", "1e-7"], env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert hist.returncode == 0, hist.stderr[-2000:]
    assert hist.stdout.splitlines()[0] == "| run | 0.1 us | 0.2 us | 0.3 us |"
    last = " / ".join(f"{metrics[k]:.2f}" for k in ("d_cra_cm", "L_exten_cm", "L_proj_cm"))
    assert hist.stdout.splitlines()[2].startswith("| impact | ") and hist.stdout.splitlines()[2].endswith(f"| {last} |")
    # --keep writes the lengths beside the run; a kept directory without snapshots prints them again.
    history = [sys.executable, str(REPO / "drivers" / "dt_study.py"), "--table"]
    subprocess.run([*history, str(run), "--history", "--every", "1e-7", "--keep"], env=mpi_env(), check=True,
                   capture_output=True, timeout=60)
    kept_run = tmp_path / "kept_run" / "impact"
    kept_run.mkdir(parents=True)
    shutil.copy(run / "lengths_over_time.json", kept_run)
    again = subprocess.run([*history, str(kept_run), "--history", "--every", "1e-7"], env=mpi_env(),
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and again.stdout == hist.stdout, again.stderr[-2000:]
    # The pairing report of the same run: rows at 0.3 us (the snapshot nearest 1 us, also the last), whose
    # classes add up to all counted particles; the same table again from its kept summary.
    pairing = [sys.executable, str(REPO / "drivers" / "pairing_report.py")]
    first = subprocess.run([*pairing, str(run), "--save", str(tmp_path / "pairs")], env=mpi_env(),
                           capture_output=True, text=True, timeout=60)
    assert first.returncode == 0, first.stderr[-2000:]
    rows = json.loads((tmp_path / "pairs" / "impact.json").read_text())["snapshots"]
    assert [r["t_s"] for r in rows] == [pytest.approx(3e-7)]
    assert sum(rows[0][f"share_{c}"] for c in ("projected", "dirichlet_full_support", "dirichlet_cut_support")) \
        == pytest.approx(1.0)
    assert "| impact | 0.3 | " in first.stdout and "numerics.dx=5e-4" in first.stdout
    again = subprocess.run([*pairing, str(tmp_path / "pairs")], env=mpi_env(), capture_output=True, text=True,
                           timeout=60)
    assert again.returncode == 0 and again.stdout == first.stdout
    # The fragmentation report of the same run: at t = 0 the disk is one piece, none of it in tension, and
    # its lattice interior has the full support's position divergence, dim = 2 (to the lattice sum's 1 %).
    fragments = [sys.executable, str(REPO / "drivers" / "fragmentation_report.py")]
    first = subprocess.run([*fragments, str(run), "--save", str(tmp_path / "frag")], env=mpi_env(),
                           capture_output=True, text=True, timeout=60)
    assert first.returncode == 0, first.stderr[-2000:]
    rows = json.loads((tmp_path / "frag" / "impact.json").read_text())["rows"]
    assert [r["t_us"] for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert rows[0]["largest_cluster_share"] == 1.0 and rows[0]["fragments"] == 1
    assert rows[0]["in_tension_share"] == 0.0 and rows[0]["position_divergence_median"] == pytest.approx(2.0, rel=0.01)
    assert 0.0 < rows[0]["surface_test_share"] < 0.5  # the disk's outer layers, not its interior
    again = subprocess.run([*fragments, str(tmp_path / "frag")], env=mpi_env(), capture_output=True, text=True,
                           timeout=60)
    assert again.returncode == 0 and again.stdout == first.stdout
    bad = subprocess.run([*report, str(tmp_path / "nothing")], env=mpi_env(), capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2 and "neither a run directory" in bad.stderr


@pytest.mark.slow
def test_validation_report_marks_lengths_of_a_small_cluster(tmp_path):
    # Kept summaries (synthetic): one with the share (97 %), an older one whose
    # share is derived from its strays (150 of 1000: 85 %, marked), one with neither.
    base = {"projection": "incompressible", "command": "sphpetsc run x", "ranks": 1, "commit": "abc1234",
            "date_utc": "2026-12-18 20:20", "n_particles": 2864, "dx_m": 2.5e-4, "dt_s": 2.5e-10, "dt_from": [],
            "steps": 10, "wall_s": 60.0, "t_s": 8e-6, "d_cra_cm": 1.99, "L_exten_cm": 0.71, "L_proj_cm": 1.99,
            "p_center_1us_GPa": 1.56, "energy_end_over_start": 0.9, "energy_max_over_start": 1.0,
            "ke_max_over_start": 1.0, "ke_end_over_start": 0.8, "density_dev_median": 0.0, "density_dev_p99": 1e-7,
            "momentum_drift_rel": 1e-14, "min_pair_distance_over_dx": 0.1, "share_nearest_below_half_dx": 0.2,
            "ignored_debris": 10, "ignored_stray": 150, "n_faster_than_5x_impact": 0, "max_speed_km_s": 3.0}
    runs = {"a_kept": {"projectile_cluster_share": 0.97, "projectile_extent_p01_p99_cm": 0.93, "n_projectile": 1000},
            "b_older": {"n_projectile": 1000}, "c_unknown": {}}
    for name, extra in runs.items():
        (tmp_path / f"{name}.json").write_text(json.dumps({**base, **extra}))
    report = [sys.executable, str(REPO / "drivers" / "validation_report.py"), str(tmp_path)]
    proc = subprocess.run(report, env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("| run | scheme / projection | dx (mm) | dt (ns) | d_cra (cm) | L_exten (cm) | L_proj (cm) | "
                               "projectile in cluster | projectile p1-p99 (cm) |")
    assert lines[2] == "| a_kept | incompressible | 0.25 | 0.25 | 1.99 | 0.71 | 1.99 | 97.0 % | 0.93 | 1.56 |"
    assert lines[3] == ("| b_older | incompressible | 0.25 | 0.25 | 1.99\u2020 | 0.71\u2020 | 1.99\u2020 | 85.0 % | n/a "
                        "| 1.56 |")
    assert lines[4] == "| c_unknown | incompressible | 0.25 | 0.25 | 1.99 | 0.71 | 1.99 | n/a | n/a | 1.56 |"
    assert lines[6:10] == ["", "\u2020 lengths of a cluster holding less than 90 % of its body",
                           "share of a record kept without it: 1 - stray / projectile particles (n_projectile_stray)",
                           "n/a: a record kept without the share and without the projectile's particle count"]
    again = subprocess.run(report, env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert again.stdout == proc.stdout  # deterministic
    # Without a marked, derived or unknown share: no footnote.
    for name in ("b_older", "c_unknown"):
        (tmp_path / f"{name}.json").unlink()
    alone = subprocess.run(report, env=mpi_env(), capture_output=True, text=True, timeout=60).stdout.splitlines()
    assert alone[4] == "" and alone[5].startswith("| run | E end / max (E0) |")

@pytest.mark.slow
def test_validation_report_sets_rz_beside_3d_and_gives_no_plane_strain_reference(tmp_path):
    # Kept summaries (synthetic) of one impact in RZ and in 3D at dx = 0.5 mm,
    # h0 = 1.5 dx (2 h0 = 0.15 cm), and an RZ run at another dx with no twin:
    # one twin row whose largest difference is the L_exten's 0.08 cm; HB's
    # plane-strain disk is no reference for a sphere, so no HB row.
    base = {"scheme": "sav1", "projection": "incompressible", "h_over_dx": 1.5, "command": "sphpetsc run x",
            "ranks": 2, "commit": "abc1234", "date_utc": "2026-12-23 22:00", "n_particles": 9000, "dx_m": 5e-4,
            "dt_s": 1e-7, "dt_from": [], "steps": 10, "wall_s": 60.0, "t_s": 8e-6, "p_center_1us_GPa": 9.0,
            "energy_end_over_start": 0.9, "energy_max_over_start": 1.0, "ke_max_over_start": 1.0,
            "ke_end_over_start": 0.8, "density_dev_median": 0.0, "density_dev_p99": 1e-3, "momentum_drift_rel": 1e-3,
            "min_pair_distance_over_dx": 0.1, "share_nearest_below_half_dx": 0.2, "n_faster_than_5x_impact": 0,
            "max_speed_km_s": 3.0, "projectile_cluster_share": 0.97, "n_projectile": 1000}
    runs = {"p_rz": {"case": "sphere_p_rz", "geometry": "axisymmetric", "d_cra_cm": 1.70, "L_exten_cm": 0.60,
                     "L_proj_cm": 1.90, "projectile_fragments": 1, "projectile_extent_p01_p99_cm": 1.81},
            "p_3d": {"case": "sphere_p_3d", "geometry": "3d", "d_cra_cm": 1.65, "L_exten_cm": 0.68, "L_proj_cm": 1.93,
                     "projectile_cluster_share": 0.9, "projectile_fragments": 2, "p_center_1us_GPa": 10.5,
                     "p_core_1us_GPa": 10.25},
            "p_rz_fine": {"case": "sphere_p_rz", "geometry": "axisymmetric", "dx_m": 1e-4, "d_cra_cm": 1.7,
                          "L_exten_cm": 0.6, "L_proj_cm": 1.9},
            # the same pair with Monaghan's artificial stress (E31): a twin pair of its own, not mixed with the above
            "q_rz": {"case": "sphere_p_rz", "geometry": "axisymmetric", "artificial_stress": 0.3, "d_cra_cm": 1.60,
                     "L_exten_cm": 1.30, "L_proj_cm": 1.95},
            "q_3d": {"case": "sphere_p_3d", "geometry": "3d", "artificial_stress": 0.3, "d_cra_cm": 1.72,
                     "L_exten_cm": 1.35, "L_proj_cm": 1.90}}
    for name, extra in runs.items():
        (tmp_path / f"{name}.json").write_text(json.dumps({**base, **extra}))
    proc = subprocess.run([sys.executable, str(REPO / "drivers" / "validation_report.py"), str(tmp_path)],
                          env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[2].startswith("| p_3d | sav1 | 0.5 |") and not any(line.startswith("| HB") for line in lines)
    twins = [line for line in lines if line.startswith("| sphere_p |")]
    assert twins[:2] == ["| sphere_p | sav1 | 0.5 | 1.70 / 1.65 | 0.60 / 0.68 | 1.90 / 1.93 | 0.08 | 0.15 |",
                         "| sphere_p | sav1 + E31 0.3 | 0.5 | 1.60 / 1.72 | 1.30 / 1.35 | 1.95 / 1.90 | 0.12 | 0.15 |"]
    assert any(line.startswith("| q_3d | sav1 + E31 0.3 | 0.5 |") for line in lines)
    # --twins: only the twin tables, the lengths' and the conservation's (VALIDATION's block)
    only = subprocess.run([sys.executable, str(REPO / "drivers" / "validation_report.py"), "--twins", str(tmp_path)],
                          env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert only.returncode == 0, only.stderr
    # how much of the projectile each describes, its centre's and its core's pressure (a figure not kept: n/a)
    assert [line for line in only.stdout.splitlines() if line.startswith("| sphere_p | sav1 |")] == [
        twins[0], "| sphere_p | sav1 | 0.5 | 97.0 % / 90.0 % | 1 / 2 | 1.81 / n/a | 9.00 / 10.50 | n/a / 10.25 |",
        "| sphere_p | sav1 | 0.5 | 1.000 / 1.000 | 1.0e-03 / 1.0e-03 | 9000 / 9000 | 1.0 / 1.0 |"]
    assert only.stdout.startswith("| case | method | dx (mm) | d_cra RZ / 3D (cm) |") and "p_rz_fine" not in only.stdout


def test_centre_pressure_report_finds_the_front_and_the_value_at_1_us(tmp_path):
    # A synthetic probe: a front rising linearly from 0 at 0.6 us to 20 GPa
    # at 0.8 us, then falling linearly to 0 at 1.8 us. Half the peak is first
    # passed at 0.7 us; at 1 us the pressure is 16 GPa; the peak is at 0.8 us.
    run = tmp_path / "run"
    run.mkdir()
    (run / "snap_00000.h5").write_bytes(b"")  # (a run directory; the driver reads only its probe)
    t = np.arange(0, 2001) * 1e-9
    p = np.interp(t, [0.0, 0.6e-6, 0.8e-6, 1.8e-6, 2.0e-6], [0.0, 0.0, 20e9, 0.0, 0.0])
    head = {"case": {"numerics": {"dx": 1e-4, "projection": "compressible", "pressure_density": "hugoniot",
                                  "shock_viscosity": [1.0, 1.5]}}, "ranks": 2, "git_revision": "abc1234",
            "command": "sphpetsc run x"}
    rows = "\n".join(f"{k},{tk!r},{pk!r}" for k, (tk, pk) in enumerate(zip(t, p)))
    (run / "probe.csv").write_text(f"# {json.dumps(head)}\nstep,time_s,p_center_Pa\n{rows}\n")
    driver = [sys.executable, str(REPO / "drivers" / "centre_pressure_report.py")]
    proc = subprocess.run([*driver, str(run), "--until", "1.5e-6", "--every", "10", "--save", str(tmp_path / "kept")],
                          env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    kept = json.loads((tmp_path / "kept" / "run.json").read_text())
    assert kept["p_center_1us_GPa"] == pytest.approx(16.0, rel=1e-9)
    assert kept["p_center_peak_GPa"] == pytest.approx(20.0) and kept["t_peak_us"] == pytest.approx(0.8)
    assert kept["t_half_peak_us"] == pytest.approx(0.7, abs=1e-3)
    assert kept["relation"] == "compressible (hugoniot, Pi 1/1.5)" and kept["command"] == "mpirun -n 2 sphpetsc run x"
    assert kept["time_us"][-1] == pytest.approx(1.5) and len(kept["time_us"]) == 151  # to --until, every 10th step
    again = subprocess.run([*driver, str(tmp_path / "kept")], env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert "| run | compressible (hugoniot, Pi 1/1.5) | 0.1 | 0.700 | 20.00 | 0.800 | 16.00 |" in again.stdout


def _planar_metrics(dx: float, plateau: float, speed: float, scheme: str = "projection") -> dict:
    """A synthetic planar run's metrics.json: Al on Al at 1 km/s (the
    material Hugoniot: u_p = 500 m/s, U = 5328 + 1.338 * 500 = 5997 m/s,
    P = 2785 * 5997 * 500 = 8.351 GPa)."""
    case = {"numerics": {"dx": dx, "dt": 40 * dx * 1e-6, "scheme": scheme, "projection": "compressible",
                         "pressure_density": "hugoniot", "shock_viscosity": [1.0, 1.5]},
            "materials": {"aluminium": {"rho0": 2785.0, "c0": 5328.0, "s": 1.338, "Y0": 1e3}},
            "bodies": [{"name": "target", "material": "aluminium", "velocity": [0.0, 0.0]},
                       {"name": "flyer", "material": "aluminium", "velocity": [0.0, -1000.0]}],
            "measure": {"flyer": "flyer", "target": "target"}}
    return {"case": case, "p_plateau_GPa": plateau, "shock_speed_m_s": speed, "t_end_s": 1e-6, "steps": 100,
            "energy_end_over_start": 0.95, "wall_s": 4.6, "git_revision": "abc1234", "command": "sphpetsc run x",
            "finished_utc": "2026-12-18 21:00"}


@pytest.mark.slow
def test_shock_report_tabulates_planar_runs_beside_the_material_hugoniot(tmp_path):
    # Two resolutions of one case and scheme make one row, coarse first: the
    # plateau 2 % and 1 % above the material Hugoniot's 8.351 GPa, the shock
    # 1 % slow and on it (5997 m/s), whatever the stored reference said.
    for dx, plateau, speed in ((2.5e-4, 1.02 * 8.3508, 0.99 * 5997.0), (1.25e-4, 1.01 * 8.3508, 5997.0)):
        run = tmp_path / "al_al_1" / f"projection_{dx * 1e3:g}"
        run.mkdir(parents=True)
        metrics = _planar_metrics(dx, plateau, speed)
        metrics["p_rankine_hugoniot_GPa"] = 7.419  # an older run's stored reference: not read
        (run / "metrics.json").write_text(json.dumps(metrics))
    report = [sys.executable, str(REPO / "drivers" / "shock_report.py")]
    proc = subprocess.run([*report, str(tmp_path / "al_al_1")], env=mpi_env(), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    row = [line for line in proc.stdout.splitlines() if line.startswith("| Al on Al, 1 km/s |")]
    assert row == ["| Al on Al, 1 km/s | projection, compressible (hugoniot, Pi 1/1.5) | 0.25 / 0.125 | 8.351 | +2.0 % / +1.0 % | "
                   "5997 | -1.0 % / +0.0 % | 10 / 10 | 0.950 / 0.950 | 5 / 5 |"]
    assert "abc1234" in proc.stdout and "`sphpetsc run x`" in proc.stdout
    # An impact's metrics (no shock figures) and a directory without metrics are refused in one line.
    bad_run = tmp_path / "impact"
    bad_run.mkdir()
    metrics = _planar_metrics(2.5e-4, 8.0, 6000.0)
    del metrics["p_plateau_GPa"]
    (bad_run / "metrics.json").write_text(json.dumps(metrics))
    (tmp_path / "nothing").mkdir()
    (tmp_path / "nothing" / "empty").mkdir()
    for where in ("impact", "nothing"):
        bad = subprocess.run([*report, str(tmp_path / where)], env=mpi_env(), capture_output=True, text=True,
                             timeout=60)
        assert bad.returncode == 2 and bad.stderr.startswith("shock_report.py: error:"), bad.stderr


@pytest.mark.slow
def test_spall_report_prints_the_pull_back_beside_the_acoustic_value():
    # The flyer-plate scan's driver on 2 ranks at dx = 0.5 mm (8 rows of
    # target): its JSON has the test's row, the scan row and the unspalled
    # run; the pull-back is the peak less the minimum, the acoustic value
    # 2 sigma_s / (rho0 c0) of the built-in aluminium (2785 kg/m^3,
    # 5328 m/s), the failed rows are in the target, each with its time, and
    # those of the first failure among them.
    out = json.loads(driver("spall_report.py", "--dx", "5e-4", "--strengths", "1.5e9", "--dts", "2e-8").stdout)
    assert out["ranks"] == 2 and out["test"] == out["scan"][0] and len(out["unspalled"]) == 1
    row = out["test"]
    assert row["pull_back_m_s"] == pytest.approx(row["peak_m_s"] - row["minimum_m_s"], abs=0.11)
    assert row["acoustic_m_s"] == pytest.approx(2 * 1.5e9 / (2785.0 * 5328.0), abs=0.05)
    assert row["error"] == pytest.approx(row["pull_back_m_s"] / row["acoustic_m_s"] - 1, abs=1e-3)
    assert row["failed_rows"] and all(0 <= r < 8 for r in row["failed_rows"])
    assert set(row["rows_failing_first"]) <= set(row["failed_rows"]) and row["rows_failing_first"]
    assert len(row["failure_t_s"]) == len(row["failed_rows"]) and min(row["failure_t_s"]) == row["first_failure_t_s"]
    assert row["minimum_t_s"] > row["peak_t_s"] and 0.0 < out["unspalled"][0]["shock_width_m"] < 4e-3


@pytest.mark.slow
def test_projection_table_puts_both_projections_side_by_side(tmp_path):
    # Synthetic kept data in run_validation.sh's layout: each quantity's row
    # holds the incompressible value, the compressible one and the reference.
    (tmp_path / "validation").mkdir()
    for k, run in enumerate(("al_al", "al_al_compressible", "steel_al", "steel_al_compressible",
                             "al_al_coarse", "al_al_coarse_compressible")):
        summary = {"d_cra_cm": 1.8 + 0.01 * k, "L_exten_cm": 0.7, "L_proj_cm": 2.0, "p_center_1us_GPa": 1.5 + 10 * (k % 2),
                   "energy_end_over_start": 0.9, "energy_max_over_start": 1.0, "wall_s": 600.0 * (k + 1), "ranks": 2,
                   "projection": "compressible (hugoniot)" if k % 2 else "incompressible"}
        if run == "al_al_compressible":  # an older summary: 438 of 1264 strays, 65.3 %: marked
            summary.update(ignored_stray=438, n_projectile=1264)
        elif run != "steel_al":  # steel_al keeps no share: n/a
            summary.update(projectile_cluster_share=0.95)
        (tmp_path / "validation" / f"{run}.json").write_text(json.dumps(summary))
    for name, plateau, speed in (("incompressible_0.25", 0.2, 174.0), ("projection_0.25", 8.6, 5940.0)):
        (tmp_path / "planar" / "al_al_1" / name).mkdir(parents=True)
        (tmp_path / "planar" / "al_al_1" / name / "metrics.json").write_text(json.dumps(
            _planar_metrics(2.5e-4, plateau, speed)))
    for study, lengths in (("dt_study", {1e-10: 1.94, 2.5e-10: 1.98, 5e-10: 1.69}),
                           ("dt_study_compressible", {1e-10: 2.10, 2.5e-10: 2.12, 5e-10: 2.13, 1e-9: 1.9})):
        for dt, d_cra in lengths.items():
            run = tmp_path / study / f"dt_{dt:g}"
            run.mkdir(parents=True)
            run.joinpath("metrics.json").write_text(json.dumps(
                {"case": {"numerics": {"dt": dt}}, "steps": 1, "wall_s": 1.0, "p_center_1us_GPa": 1.0,
                 "d_cra_cm": d_cra, "L_exten_cm": 0.7, "L_proj_cm": 2.0, "ppe_iterations_mean": 1e10 * dt}))
    proc = subprocess.run([sys.executable, str(REPO / "drivers" / "projection_table.py"), str(tmp_path)],
                          env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1:4] for line in proc.stdout.splitlines()[2:]}
    assert rows["Al-Al 0.1 mm: d_cra / L_exten / L_proj (cm)"] == ["1.80 / 0.70 / 2.00",
                                                                    "1.81\u2020 / 0.70\u2020 / 2.00\u2020",
                                                                    "HB 1.9 / 0.7 / 2.0"]
    assert rows["Al-Al 0.1 mm: projectile in its measured cluster"] == ["95.0 %", "65.3 %", "-"]
    assert rows["steel-Al 0.1 mm: projectile in its measured cluster"][:2] == ["n/a", "95.0 %"]
    assert rows["steel-Al 0.1 mm: d_cra / L_exten / L_proj (cm)"][:2] == ["1.82 / 0.70 / 2.00", "1.83 / 0.70 / 2.00"]
    assert proc.stdout.splitlines()[-4:] == [
        "", "\u2020 lengths of a cluster holding less than 90 % of its body",
        "share of a record kept without it: 1 - stray / projectile particles (n_projectile_stray)",
        "n/a: a record kept without the share and without the projectile's particle count"]
    assert rows["Al-Al 0.1 mm: p centre, 1 us (GPa)"] == ["1.50", "11.50", "HB 18.6"]
    assert rows["steel-Al 0.1 mm: p centre, 1 us (GPa)"][2] == "kept back"
    assert rows["steel-Al 0.1 mm: wall (min, ranks)"][:2] == ["30.0 (2)", "40.0 (2)"]
    assert rows["planar Al-Al 1 km/s, 0.25 mm: plateau (GPa)"] == ["0.2", "8.6", "Hugoniot 8.351"]
    assert "| HB 18.6 | al_al, al_al_compressible: hugoniot |" in proc.stdout  # the runs, the relation
    assert rows["Al-Al 0.25 mm: largest dt within 0.05 cm of the smallest"][:2] == \
        ["0.25 ns (of 0.1, 0.25, 0.5)", "0.5 ns (of 0.1, 0.25, 0.5, 1)"]
    assert rows["Al-Al 0.25 mm: CG iterations per step at 0.25 ns"][:2] == ["2.50", "2.50"]


@pytest.mark.slow
def test_dt_study_table_compares_with_the_smallest_fixed_dt(tmp_path):
    """The table of finished runs (synthetic metrics.json files): the smallest
    fixed dt is the reference (the first given of its dt), a run that changes
    its step is compared but never counts as the largest matching dt."""
    runs = {"perturbed": (2.5e-10, [], 1.90), "fine": (1e-10, [], 1.94), "fine_perturbed": (1e-10, [], 2.05),
            "mid": (2.5e-10, [], 1.98), "coarse": (5e-10, [], 1.69), "changed": (1e-9, [[6e-6, 2e-9]], 1.95)}
    for name, (dt, changes, d_cra) in runs.items():
        (tmp_path / name).mkdir()
        metrics = {"case": {"numerics": {"dt": dt, "dt_from": changes}}, "steps": 1, "wall_s": 1.0,
                   "p_center_1us_GPa": 1.0, "d_cra_cm": d_cra, "L_exten_cm": 0.7, "L_proj_cm": 2.0}
        (tmp_path / name / "metrics.json").write_text(json.dumps(metrics))
    proc = subprocess.run([sys.executable, str(REPO / "drivers" / "dt_study.py"), "--json", "--table",
                           *(str(tmp_path / n) for n in runs)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["reference_dt_s"] == 1e-10
    assert [Path(r["run"]).name for r in result["rows"]] == ["fine", "fine_perturbed", "perturbed", "mid", "coarse",
                                                             "changed"]
    assert result["rows"][1]["max_diff_cm"] == pytest.approx(0.11)
    same = {Path(r["run"]).name: r["matches_reference"] for r in result["rows"]}
    assert same == {"fine": True, "fine_perturbed": False, "perturbed": True, "mid": True, "coarse": False,
                    "changed": True}
    assert result["largest_matching_dt_s"] == 2.5e-10  # the changed run matches at 1 ns, but is no fixed dt
    text = subprocess.run([sys.executable, str(REPO / "drivers" / "dt_study.py"), "--table",
                           *(str(tmp_path / n) for n in runs)], capture_output=True, text=True, timeout=60).stdout
    assert "2e-09 s from 6e-06 s" in text and "largest dt matching the reference: 2.5e-10 s" in text
    assert "| fine_perturbed | 1e-10 | 1 |" in text


@pytest.mark.slow
def test_scheme_table_sets_each_run_beside_its_quoted_row(tmp_path):
    """The comparison table of finished runs (synthetic metrics.json files):
    each Al-Al run beside the row the method paper quotes for its scheme and
    the largest difference from it; steel-Al has no quoted row."""
    runs = {"projection": ("projection", "aluminium", 1.99), "sav1": ("sav1", "aluminium", 2.30),
            "steel_con": ("con", "steel", 1.50)}
    for name, (scheme, projectile, d_cra) in runs.items():
        (tmp_path / name).mkdir()
        case = {"numerics": {"dx": 2.5e-4, "scheme": scheme}, "measure": {"projectile": "disk", "target": "plate"},
                "bodies": [{"name": "plate", "material": "aluminium"}, {"name": "disk", "material": projectile}]}
        metrics = {"case": case, "d_cra_cm": d_cra, "L_exten_cm": 0.7, "L_proj_cm": 1.95, "p_center_1us_GPa": 14.0,
                   "share_nearest_below_half_dx": 0.125, "energy_end_over_start": 0.9999,
                   "energy_max_over_start": 1.00001, "steps": 1300, "wall_s": 95.0, "ranks": 2,
                   "git_revision": "abc1234"}
        if name == "projection":  # the share and the extent kept
            metrics.update(projectile_cluster_share=0.95, projectile_extent_p01_p99_cm=0.93)
        elif name == "sav1":  # an older metrics.json: the share derived from the strays, 85 %: marked
            metrics.update(n_projectile=1000, n_projectile_stray=150)
        (tmp_path / name / "metrics.json").write_text(json.dumps(metrics))
    table = [sys.executable, str(REPO / "drivers" / "scheme_table.py"), "--table", *(str(tmp_path / n) for n in runs)]
    rows = json.loads(subprocess.run([*table, "--json"], capture_output=True, text=True, timeout=60,
                                     check=True).stdout)
    assert [r["scheme"] for r in rows] == ["projection", "sav1", "con"]
    assert rows[0]["quoted"] == [1.9, 0.7, 1.9] and rows[0]["max_diff_cm"] == pytest.approx(0.09)
    assert rows[1]["quoted"] == [2.0, 0.7, 1.8] and rows[1]["max_diff_cm"] == pytest.approx(0.30)
    assert rows[2]["quoted"] is None and rows[2]["max_diff_cm"] is None
    assert [r["projectile_share"] for r in rows] == [0.95, 0.85, None]
    assert [r["marked"] for r in rows] == [False, True, False]
    text = subprocess.run(table, capture_output=True, text=True, timeout=60, check=True).stdout
    assert ("| sav1 | Al-Al | 0.25 | 2.30\u2020 | 0.70\u2020 | 1.95\u2020 | 85.0 % | n/a | 14.00 | 12.5 % | 0.9999 / 1.0000 "
            "| 1300 | 95 | 2 | 2.0 / 0.7 / 1.8 | 0.30 |") in text
    assert "| projection | Al-Al | 0.25 | 1.99 | 0.70 | 1.95 | 95.0 % | 0.93 | 14.00 |" in text
    assert "| con | steel-Al | 0.25 | 1.50 | 0.70 | 1.95 | n/a | n/a |" in text
    assert text.splitlines()[4].endswith("| - | - |")
    assert text.splitlines()[-3:] == [
        "\u2020 lengths of a cluster holding less than 90 % of its body",
        "share of a record kept without it: 1 - stray / projectile particles (n_projectile_stray)",
        "n/a: a record kept without the share and without the projectile's particle count"]
    assert subprocess.run(table, capture_output=True, text=True, timeout=60, check=True).stdout == text


@pytest.mark.slow
def test_bench_operators_prints_every_operator(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_operators.py"), "--side", "20",
                           "--repeat", "1"], env=mpi_env(), capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("pair geometry", "pair geometry, cut", "velocity gradient", "stress divergence", "continuity",
                 "pressure velocity", "PPE pattern", "PPE assembly"):
        assert name in proc.stdout
    # The floor of a step: a row per equation, priced by the unit costs, and their total.
    lines = proc.stdout.splitlines()
    unit = dict(re.findall(r"(gather|pair sum|pass|square root) ([\d.]+) ms", lines[-14]))
    assert len(unit) == 4
    rows = [re.match(r"\| (.*?) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \| ([\d.]+) \|$", line) for line in lines[-10:]]
    assert all(rows), lines[-10:]
    for row in rows[:-1]:
        counts = [int(c) for c in row.groups()[1:5]]
        assert float(row[6]) == pytest.approx(sum(c * float(u) for c, u in zip(counts, unit.values())), abs=0.01)
    assert float(rows[-1][6]) == pytest.approx(sum(float(row[6]) for row in rows[:-1]), abs=0.05)
    assert [int(c) for c in rows[-1].groups()[1:5]] == [sum(int(row[k]) for row in rows[:-1]) for k in range(2, 6)]
    # The table again from the kept unit costs, without measuring: the same rows.
    kept = tmp_path / "floor.json"
    saved = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_operators.py"), "--side", "20",
                            "--repeat", "1", "--save", str(kept)], env=mpi_env(), capture_output=True, text=True,
                           timeout=120, cwd=REPO)
    again = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_operators.py"), "--floor-from", str(kept)],
                           env=mpi_env(), capture_output=True, text=True, timeout=60, cwd=REPO)
    assert again.returncode == 0 and again.stdout.splitlines() == saved.stdout.splitlines()[-14:]


@pytest.mark.slow
def test_bench_compare_runs_both_commits_in_turn(tmp_path):
    # HEAD against itself on a small case: both run, in turn, from worktrees
    # that are removed afterwards; the same code makes the same PPE iterations.
    if subprocess.run(["git", "rev-parse", "--verify", "HEAD"], cwd=REPO, capture_output=True).returncode:
        pytest.skip("not a git checkout: no commits to compare")
    trees = subprocess.run(["git", "worktree", "list"], cwd=REPO, capture_output=True, text=True).stdout
    cmd = [sys.executable, str(REPO / "drivers" / "bench_compare.py"), "HEAD", "HEAD", "--reps", "2",
           "--ranks", "1", "--out", str(tmp_path), "--", str(COARSE), "--advance", "2", "--steps", "2", *SMALL]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    order = [line.split(",")[1].split()[0] for line in proc.stdout.splitlines() if line.startswith("run ")]
    assert order == ["A", "B", "A", "B"]
    runs = {k: [json.loads((tmp_path / f"{k}_{i}.json").read_text()) for i in (1, 2)] for k in "AB"}
    assert {r["ppe_iterations_per_step"] for rs in runs.values() for r in rs} == {
        runs["A"][0]["ppe_iterations_per_step"]}
    assert "| wall per step |" in proc.stdout and "everything but the PPE: B - A =" in proc.stdout
    assert subprocess.run(["git", "worktree", "list"], cwd=REPO, capture_output=True, text=True).stdout == trees
    bad = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_compare.py"), "no-such-commit", "HEAD"],
                         env=mpi_env(), capture_output=True, text=True, timeout=60, cwd=REPO)
    assert bad.returncode == 2 and "'no-such-commit' is not a commit" in bad.stderr


@pytest.mark.slow
def test_bench_compare_flags_go_to_one_side_only(tmp_path):
    # The same code with a solver flag on B only: B sets the AMG up on every
    # solve, A (the default -ppe_pc_reuse 5) on fewer; the table names the flags.
    if subprocess.run(["git", "rev-parse", "--verify", "HEAD"], cwd=REPO, capture_output=True).returncode:
        pytest.skip("not a git checkout: no commits to compare")
    cmd = [sys.executable, str(REPO / "drivers" / "bench_compare.py"), "HEAD", "HEAD", "--reps", "1",
           "--ranks", "1", "--out", str(tmp_path), "--flags-b", "-ppe_pc_reuse 1",
           "--flags-a", "-ppe_ksp_initial_guess_nonzero",  # one bare flag: a value with a leading dash
           "--", str(COARSE), "--advance", "2", "--steps", "3", *SMALL]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    a, b = (json.loads((tmp_path / f"{k}_1.json").read_text()) for k in "AB")
    assert b["ppe_setups_per_step"] == 1.0 and a["ppe_setups_per_step"] < 1.0
    assert b["ppe_options"]["ppe_pc_reuse"] == "1" and a["ppe_options"]["ppe_pc_reuse"] == "5"
    assert "ppe_ksp_initial_guess_nonzero" in a["ppe_options"] and "ppe_ksp_initial_guess_nonzero" not in b["ppe_options"]
    assert "-ppe_pc_reuse 1" in proc.stdout


@pytest.mark.slow
def test_bench_compare_times_whole_runs_in_turn(tmp_path):
    # --run: each side a whole `sphpetsc run` (SAV1 at E37, a few steps): in
    # turn, each with its steps, wall time and the load around it; the same
    # code reaches the same lengths. Without the run's arguments: one line, exit 2.
    if subprocess.run(["git", "rev-parse", "--verify", "HEAD"], cwd=REPO, capture_output=True).returncode:
        pytest.skip("not a git checkout: no commits to compare")
    cmd = [sys.executable, str(REPO / "drivers" / "bench_compare.py"), "HEAD", "HEAD", "--run", "--reps", "1",
           "--ranks", "1", "--out", str(tmp_path), "--", str(COARSE), *SMALL, "--set", "numerics.scheme=sav1",
           "--set", "numerics.dt=1e-7", "--set", "numerics.t_end=2e-7"]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    order = [line.split(",")[1].split()[0] for line in proc.stdout.splitlines() if line.startswith("run ")]
    assert order == ["A", "B"] and "whole runs: A " in proc.stdout
    a, b = (json.loads((tmp_path / f"{k}_1.json").read_text()) for k in "AB")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                          text=True).stdout.strip()
    assert a["git_revision"] == b["git_revision"] == head  # each tree's own code ran, not this checkout's
    assert a["steps"] == b["steps"] > 1 and a["t_end_s"] == pytest.approx(2e-7) and a["wall_s"] > 0
    assert a["L_proj_cm"] == b["L_proj_cm"] and len(a["load_1min"]) == 2 and 0 < a["cpu_time_s"]
    assert a["command"].endswith("--out run_A_1") and str(tmp_path) not in a["command"]  # no temporary path kept
    bad = subprocess.run([sys.executable, str(REPO / "drivers" / "bench_compare.py"), "HEAD", "HEAD", "--run"],
                         env=mpi_env(), capture_output=True, text=True, timeout=60, cwd=REPO)
    assert bad.returncode == 2 and "--run needs the run's arguments" in bad.stderr


@pytest.mark.parametrize("script", ["run_validation.sh", "run_benchmarks.sh"])
def test_run_scripts_say_what_they_run(script, tmp_path):
    # --help describes the script; --dry-run prints its commands and runs or
    # writes nothing; every case a command runs loads with its overrides.
    import shlex

    from sphpetsc.setup.case import load_case

    helped = subprocess.run(["bash", str(REPO / "drivers" / script), "--help"], capture_output=True, text=True,
                            timeout=30, cwd=REPO)
    assert helped.returncode == 0 and "--dry-run" in helped.stdout and "#" not in helped.stdout
    out = tmp_path / "out"
    proc = subprocess.run(["bash", str(REPO / "drivers" / script), "--dry-run", str(out)], capture_output=True,
                          text=True, timeout=30, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert not out.exists() and not (REPO / "runs" / "dry").exists()
    cases = 0
    for line in proc.stdout.splitlines():
        words = shlex.split(line.split("> ")[0])
        for word in words:
            if word.endswith(".toml"):
                load_case(REPO / word, [words[i + 1] for i, w in enumerate(words) if w == "--set"])
                cases += 1
    assert cases >= 4, proc.stdout


@pytest.mark.parametrize("name, args, says", [
    ("bench_step.py", [str(COARSE), "--set", "numerics.dt=-1e-9"], "numerics.dt"),
    ("bench_step.py", [str(COARSE), "-ppe_ksp_type", "nosuch"], "-ppe_ksp_type nosuch"),
    ("solver_study.py", ["--load", "no/such/dir"], "no ppe_A.bin"),
    ("solver_study.py", ["--load", "no/such/dir", "--options-file", "no/such/sets.txt"], "--options-file"),
])
@pytest.mark.slow
def test_drivers_refuse_bad_input_with_one_line(name, args, says):
    # As `sphpetsc run` does: one line on rank 0, exit status 2, no traceback.
    proc = driver(name, *args, check=False)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [l for l in proc.stderr.splitlines() if l.startswith(f"{name}: error:")]
    assert len(lines) == 1 and says in lines[0], proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr


def test_case_table_prints_each_cases_own_figures(tmp_path):
    """The case table of finished runs (synthetic metrics.json files): a
    rebound's and a Taylor bar's figures in their rows, the closest pair over
    the run's snapshots."""
    common = {"n_particles": 4392, "energy_end_over_start": 0.9999, "energy_max_over_start": 1.0,
              "share_nearest_below_half_dx": 0.0, "steps": 5700, "wall_s": 400.0, "ranks": 2, "git_revision": "abc1234",
              "particle_order_over_time": {"rows": [[0.0, 0.0, 1.0], [1e-4, 0.0, 0.61], [2e-4, 0.0, 0.72]]}}
    runs = {"rings": ({"kind": "rebound"}, "sav1", {"rebound_speed_m_s": 150.2, "restitution": 0.631,
                                                    "contact_time_s": 9e-5, "fragments_max": 1, "stray_max": 2,
                                                    "min_inner_radius_m": 0.0215}),
            "bar": ({"kind": "taylor"}, "projection", {"final_length_m": 0.0182, "initial_length_m": 0.0254,
                                                       "length_ratio": 0.7165, "foot_width_m": 0.0131,
                                                       "initial_width_m": 0.0076, "max_plastic_strain": 1.234,
                                                       "undeformed_length_m": 0.01, "taylor_yield_Pa": 6.5e8})}
    for name, (measure, scheme, own) in runs.items():
        (tmp_path / name).mkdir()
        case = {"case": {"name": name}, "numerics": {"dx": 1e-3, "scheme": scheme}, "measure": measure,
                "materials": {"iron": {"Y0": 6e8}}, "bodies": [{"material": "iron", "velocity": [0.0, -200.0]}]}
        (tmp_path / name / "metrics.json").write_text(json.dumps({"case": case, **common, **own}))
    table = [sys.executable, str(REPO / "drivers" / "case_table.py"), "--table", *(str(tmp_path / n) for n in runs)]
    rows = json.loads(subprocess.run([*table, "--json"], capture_output=True, text=True, timeout=60,
                                     check=True).stdout)
    assert [r["case"] for r in rows] == ["rings", "bar"] and rows[0]["closest_over_dx"] == 0.61
    text = subprocess.run(table, capture_output=True, text=True, timeout=60, check=True).stdout
    assert ("| rings | sav1 | 1 | 4392 | rebound 150.2 m/s, restitution 0.631, contact 90 us, pieces 1 (stray "
            "particles 2), inner radius down to 21.5 mm | 0.9999 / 1.0000 | 0.0 % | 0.61 | 5700 | 400 | 2 |") in text
    assert ("length 18.20 of 25.40 mm (0.717), foot 13.10 of 7.60 mm, eps_p up to 1.23, Taylor's flow stress "
            "0.65 GPa (2 Y0 / sqrt 3 = 0.69)") in text


@pytest.mark.slow
def test_memory_per_particle_json():
    # a plain process (its runs start MPI themselves: not under mpirun)
    proc = subprocess.run([sys.executable, str(REPO / "drivers" / "memory_per_particle.py"),
                           str(REPO / "cases" / "sphere_plate_steel_al_3d_coarse.toml"), "--dx", "0.002", "0.0015",
                           "--steps", "1", "--json"], env=mpi_env(), capture_output=True, text=True, timeout=180,
                          stdin=subprocess.DEVNULL, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out["n_particles"][0] < out["n_particles"][1] and len(out["kb_per_added_particle"]) == 1
    assert all(r > 0 for r in out["peak_rss_mb"])


@pytest.mark.slow
def test_verney_report_keeps_the_collapse_and_prints_its_table(tmp_path):
    # The 3D shell's octant at dx = 1 cm (two particles across its wall) on 2
    # ranks: the kept record's run, at rest, names G9's radius and its
    # particles (an eighth of the shell's lattice), and --table prints it.
    import math

    from sphpetsc.analysis import collapse

    kept = tmp_path / "verney.json"
    driver("verney_report.py", "--geometry", "3d", "--dx", "0.01", "--speeds", "300", "--save", str(kept))
    record = json.loads(kept.read_text())
    (run,) = record["runs"]
    assert record["ranks"] == 2 and record["command"].startswith("mpirun -n 2 python drivers/verney_report.py")
    assert run["closed_form_m"] == pytest.approx(collapse.spherical_final_inner_radius(1845.0, 3.306e8, 300.0,
                                                                                       0.08, 0.10), rel=1e-12)
    assert run["least_kinetic_over_start"] < 0.05 and run["error"] == run["inner_radius_m"] / run["closed_form_m"] - 1
    assert run["particles"] == pytest.approx(math.pi / 6 * (0.10 ** 3 - 0.08 ** 3) / 0.01 ** 3, rel=0.3)
    text = subprocess.run([sys.executable, str(REPO / "drivers" / "verney_report.py"), "--table", str(kept)],
                          capture_output=True, text=True, timeout=60, check=True).stdout
    assert f"| 3d | 10 | {run['particles']} | 300 | {run['inner_radius_m'] * 100:.3f} | " in text
