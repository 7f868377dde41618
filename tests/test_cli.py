"""The command line under a real ``mpirun -n 2``: bad input ends with one line
naming the field, exit status 2 on every rank and nothing written; a short
run writes its snapshots, index and metrics."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sph_setup import REPO, mpi_env

COARSE = REPO / "cases" / "howell_ball_al_al_coarse.toml"
pytestmark = pytest.mark.skip_in_parallel  # each test launches its own mpirun


def sphpetsc(*args: str, nproc: int = 2, cwd: Path | None = None) -> subprocess.CompletedProcess:
    cmd = [shutil.which("mpirun"), "-n", str(nproc), "--oversubscribe",
           sys.executable, "-m", "sphpetsc", *args]
    return subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL, cwd=cwd or REPO)


def write(tmp: Path, text: str) -> Path:
    path = tmp / "case.toml"
    path.write_text(text)
    return path


BASE = COARSE.read_text()
BAD = {
    "toml_syntax": (lambda t: BASE.replace('shape = "disk"', 'shape = "disk'), [], "case.toml"),
    "unknown_key": (lambda t: BASE.replace("[numerics]", "[numerics]\ndxx = 1.0"), [], "numerics.dxx"),
    "wrong_type": (lambda t: BASE, ["numerics.dt=\"fast\""], "numerics.dt"),
    "negative_dx": (lambda t: BASE, ["numerics.dx=-1e-4"], "numerics.dx"),
    "negative_dt": (lambda t: BASE, ["numerics.dt=-1e-9"], "numerics.dt"),
    "zero_t_end": (lambda t: BASE, ["numerics.t_end=0.0"], "numerics.t_end"),
    "unknown_material": (lambda t: BASE, ["bodies.projectile.material=unobtainium"], "material"),
    "empty_body": (lambda t: BASE, ["bodies.projectile.radius=1e-5"], "projectile"),
    "overlap": (lambda t: BASE, ["bodies.projectile.centre=[0.0, 0.001]"], "overlap"),
    "h_over_dx": (lambda t: BASE, ["numerics.h_over_dx=7.0"], "numerics.h_over_dx"),
    "missing_key": (lambda t: BASE, ["numerics.no_such_key=1"], "numerics.no_such_key"),
    "no_sound_speed": (lambda t: BASE, ["numerics.projection=compressible", "materials.aluminium.c0=0"],
                       "materials.aluminium.c0"),
    "compressible_relaxation": (lambda t: BASE, ["numerics.projection=compressible",
                                                 "numerics.projection_relaxation=0.5"],
                                "numerics.projection_relaxation"),
    "unknown_scheme": (lambda t: BASE, ["numerics.scheme=sph"], "numerics.scheme"),
    "explicit_with_shifting": (lambda t: BASE, ["numerics.scheme=sav1", "numerics.shifting=1"], "numerics.shifting"),
    "explicit_without_c0": (lambda t: BASE, ["numerics.scheme=con", "materials.aluminium.c0=0"],
                            "materials.aluminium.c0"),
    "unreadable_mesh": (lambda t: BASE + extra_body(t, 'shape = "mesh"\nfile = "case.toml"'), [], "bodies.extra.file"),
    "mesh_3d": (lambda t: BASE + extra_body(t, f'shape = "mesh"\nfile = "{tetra_mesh(t)}"'), [], "bodies.extra.file"),
    "self_intersecting_polygon": (lambda t: BASE + extra_body(
        t, 'shape = "polygon"\nvertices = [[0.03, 0.0], [0.04, 0.01], [0.04, 0.0], [0.03, 0.01]]'), [],
        "bodies.extra.vertices"),
    "body_behind_wall": (lambda t: BASE + '\n[[walls]]\npoint = [0.0, 0.0]\nnormal = [0.0, -1.0]\n', [],
                         "behind walls[0]"),
    "body_across_the_axis": (lambda t: BASE, ["numerics.geometry=axisymmetric", "numerics.scheme=sav1"],
                             "bodies.plate: crosses the axis r = 0"),
    "annulus_inner_above_outer": (lambda t: BASE + extra_body(
        t, 'shape = "annulus"\ncentre = [0.04, 0.01]\ninner_radius = 0.004\nouter_radius = 0.003'), [],
        "bodies.extra.inner_radius"),
}


def extra_body(tmp: Path, shape_lines: str) -> str:
    """A [[bodies]] table named extra, of aluminium, with ``shape_lines``."""
    return f'\n[[bodies]]\nname = "extra"\nmaterial = "aluminium"\n{shape_lines}\n'


def tetra_mesh(tmp: Path) -> str:
    """The file name of a one-tetrahedron mesh written into ``tmp``."""
    import meshio
    import numpy as np

    meshio.write(tmp / "tetra.vtu", meshio.Mesh(np.eye(4, 3), [("tetra", np.array([[0, 1, 2, 3]]))]))
    return "tetra.vtu"


@pytest.mark.parametrize("kind", sorted(BAD))
@pytest.mark.slow
def test_bad_input_exits_2_with_one_line(kind, tmp_path):
    make, sets, field = BAD[kind]
    case = write(tmp_path, make(tmp_path))
    out = tmp_path / "out"
    args = [str(case), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    proc = sphpetsc("run", *args)
    assert proc.returncode == 2, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.startswith("sphpetsc: error:")]
    assert len(lines) == 1, proc.stderr  # printed once, by rank 0
    assert field in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()


@pytest.mark.slow
def test_unwritable_output_and_stray_argument(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    proc = sphpetsc("run", str(COARSE), "--out", str(blocker / "out"))
    assert proc.returncode == 2 and "--out" in proc.stderr
    proc = sphpetsc("run", str(COARSE), "extra_word", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "extra_word" in proc.stderr
    proc = sphpetsc("run", str(tmp_path / "missing.toml"))
    assert proc.returncode == 2 and "missing.toml" in proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_short_run_writes_outputs(tmp_path):
    out = tmp_path / "run"
    proc = sphpetsc("run", str(COARSE), "--out", str(out), "--set", "numerics.dx=5e-4",
                    "--set", "numerics.t_end=2e-8", "--set", "numerics.dt=1e-9",
                    "--set", "output.times=[1e-8, 2e-8]", "--set", "output.every=0.0", "--vtu")
    assert proc.returncode == 0, proc.stderr
    assert "step" in proc.stdout and "ETA" in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("d_cra_cm", "L_exten_cm", "L_proj_cm", "p_center_1us_GPa", "t_end_s", "steps",
                "n_particles", "ranks", "wall_s", "case", "energy_end_over_start", "max_speed_m_s",
                "command", "finished_utc"):
        assert key in metrics
    # The energy of an impact can only fall; the fastest particle is the projectile (3.1 km/s) at most
    # a few times over (jets), never the tens of km/s of a numerical kick.
    assert metrics["energy_end_over_start"] <= metrics["energy_max_over_start"] <= 1.0 + 1e-9
    assert 3000.0 <= metrics["max_speed_m_s"] < 4 * 3100.0
    assert "E/E0" in proc.stdout and "v_max" in proc.stdout
    assert metrics["ranks"] == 2 and metrics["steps"] == 20
    assert len(list(out.glob("snap_*.h5"))) == 3 and len(list(out.glob("snap_*.vtu"))) == 3
    assert (out / "particles.xdmf").exists() and (out / "probe.csv").exists()
    # Particle order at every snapshot (a line each) and at the end: the start is a lattice.
    order = metrics["particle_order_over_time"]
    assert order["columns"] == ["t_s", "share_nearest_below_half_dx", "min_pair_distance_over_dx"]
    assert [row[0] for row in order["rows"]] == pytest.approx([0.0, 1e-8, 2e-8])
    assert order["rows"][0][1:] == pytest.approx([0.0, 1.0])
    assert [metrics["share_nearest_below_half_dx"], metrics["min_pair_distance_over_dx"]] == order["rows"][-1][1:]
    assert proc.stdout.count("nearest neighbour < dx/2") == 3


@pytest.mark.slow
def test_measured_projectile_at_rest_is_refused_before_the_run(tmp_path):
    out = tmp_path / "rest"
    proc = sphpetsc("run", str(COARSE), "--out", str(out), "--set", "bodies.projectile.velocity=[0.0, 0.0]")
    assert proc.returncode == 2
    assert 'measure.projectile: body "projectile" has no velocity' in proc.stderr
    assert not out.exists()


@pytest.mark.slow
def test_run_without_an_impact_leaves_the_lengths_unmeasured(tmp_path):
    # A plate at rest, no projectile: E(0) = 0 and nothing to measure. The run
    # still succeeds and says so; metrics.json is strict JSON (no NaN, no Infinity).
    case = tmp_path / "plate.toml"
    case.write_text('[numerics]\ndx = 5e-4\ndt = 1e-9\nt_end = 5e-9\n[output]\ntimes = [5e-9]\n'
                    '[[bodies]]\nname = "plate"\nshape = "rectangle"\nmaterial = "aluminium"\n'
                    'lower = [-0.01, -0.002]\nupper = [0.01, 0.0]\n')
    out = tmp_path / "out"
    proc = sphpetsc("run", str(case), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "lengths not measured: measure.projectile" in proc.stdout
    assert "E/E0      -" in proc.stdout

    def no_constants(name):
        raise AssertionError(f"metrics.json holds {name}")
    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=no_constants)
    assert all(metrics[k] is None for k in ("d_cra_cm", "L_exten_cm", "L_proj_cm"))
    assert metrics["energy_end_over_start"] is None and metrics["energy_max_over_start"] is None
    assert metrics["steps"] == 5 and metrics["max_speed_m_s"] == 0.0


def _short(out: Path, *extra: str) -> list[str]:
    return [str(COARSE), "--out", str(out), "--set", "numerics.dx=5e-4", "--set", "numerics.dt=1e-9",
            "--set", "output.every=0.0", *extra]


@pytest.mark.slow
def test_restart_errors_and_restart(tmp_path):
    out = tmp_path / "run"
    proc = sphpetsc("run", *_short(out, "--set", "numerics.t_end=2e-8", "--set", "output.times=[1e-8, 2e-8]",
                                   "--set", "output.checkpoint_every=10"))
    assert proc.returncode == 0, proc.stderr
    ckpt = sorted(out.glob("checkpoint_*.h5"))
    assert len(ckpt) == 2
    before = sorted(p.name for p in out.iterdir())
    # A missing checkpoint, and a checkpoint of another case: exit 2, nothing touched.
    proc = sphpetsc("run", "--restart", str(out / "checkpoint_000000999.h5"))
    assert proc.returncode == 2 and "checkpoint_000000999.h5" in proc.stderr
    steel = REPO / "cases" / "howell_ball_steel_al_coarse.toml"
    proc = sphpetsc("run", str(steel), "--restart", str(ckpt[0]), "--set", "numerics.dx=5e-4")
    assert proc.returncode == 2 and "different case" in proc.stderr, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == before
    # The checkpoint's own case, with a later end time and a PETSc flag with a
    # value (not to be taken for the optional case file): continues the run.
    proc = sphpetsc("run", "--restart", str(ckpt[-1]), "--set", "numerics.t_end=3e-8",
                    "--set", "output.times=[1e-8, 2e-8, 3e-8]", "-ppe_pc_reuse", "3")
    assert proc.returncode == 0, proc.stderr
    assert "-ppe_pc_reuse 3" in proc.stdout  # PETSc's table of the options set
    assert "Option left: name:-ppe_pc_reuse" not in proc.stdout + proc.stderr  # and it was used
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["steps"] == 30 and abs(metrics["t_end_s"] - 3e-8) < 1e-20


def _descendants(pid: int) -> list[int]:
    """All processes below ``pid`` (OpenMPI puts the ranks in their own process groups)."""
    parent = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(stat.parent.name)] = int(fields[1])
    found, frontier = [], [pid]
    while frontier:
        children = [c for c, p in parent.items() if p in frontier]
        found += children
        frontier = children
    return found


@pytest.mark.slow
def test_killed_run_leaves_readable_outputs(tmp_path):
    import signal
    import time
    import xml.etree.ElementTree as ET

    import h5py

    out = tmp_path / "run"
    cmd = [shutil.which("mpirun"), "-n", "2", "--oversubscribe", sys.executable, "-m", "sphpetsc", "run",
           *_short(out, "--set", "numerics.t_end=2e-6", "--set", "output.every=2e-8",
                   "--set", "output.checkpoint_every=15")]
    proc = subprocess.Popen(cmd, env=mpi_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(list(out.glob("checkpoint_*.h5"))) < 2:
        time.sleep(0.2)
    for pid in [*_descendants(proc.pid), proc.pid]:  # mid-run, possibly mid-write
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(timeout=30)
    time.sleep(0.5)
    index = ET.parse(out / "particles.xdmf")  # still valid XML
    files = {item.text.split(":")[0].strip() for item in index.iter("DataItem")}
    assert files
    for name in files:  # every snapshot the index lists is complete
        with h5py.File(out / name, "r") as f:
            assert f["x"].shape[0] == f.attrs["n_particles"]
    ckpt = sorted(out.glob("checkpoint_*.h5"))
    assert ckpt
    # The last checkpoint continues 30 steps of 1 ns (past the next snapshot).
    step = int(ckpt[-1].stem.split("_")[1])
    proc = sphpetsc("run", "--restart", str(ckpt[-1]), "--set", f"numerics.t_end={(step + 30) * 1e-9!r}",
                    "--set", "output.every=2e-8")
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
def test_misspelt_petsc_option_is_reported(tmp_path):
    proc = sphpetsc("run", *_short(tmp_path / "o", "--set", "numerics.t_end=2e-9"), "-ppe_ksp_typo", "cg")
    assert proc.returncode == 0, proc.stderr
    assert "ppe_ksp_typo" in proc.stdout + proc.stderr


@pytest.mark.parametrize("where", ["command line", "case file"])
@pytest.mark.slow
def test_bad_near_radius_exits_2_before_writing(where, tmp_path):
    # -ppe_pc_near_radius is sphpetsc's own PETSc option: a negative or
    # non-numeric value is refused with one line that names it, nothing written.
    out = tmp_path / "out"
    if where == "command line":
        proc = sphpetsc("run", str(COARSE), "--out", str(out), "-ppe_pc_near_radius", "abc")
    else:
        case = write(tmp_path, BASE + "ppe_pc_near_radius = -1.0\n")  # the [petsc] table is last
        proc = sphpetsc("run", str(case), "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.startswith("sphpetsc: error:")]
    assert len(lines) == 1 and "-ppe_pc_near_radius" in lines[0] and ">= 0" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("flag, says", [
    (["-ppe_ksp_type", "nosuch"], "Unable to find requested KSP type nosuch"),
    (["-ppe_pc_hypre_boomeramg_max_levels", "1"], "Number of levels 1 must be at least two"),
    (["-ppe_pc_reuse", "0"], "give an integer >= 1"),  # sphpetsc's own option
    (["-ppe_pc_reuse", "2.5"], "give an integer >= 1"),
])
@pytest.mark.slow
def test_solver_flag_petsc_refuses_exits_2_before_writing(flag, says, tmp_path):
    # PETSc's own checks of the -ppe_* flags run before the output directory
    # is made: one line, with the flag and PETSc's reason, exit status 2.
    out = tmp_path / "out"
    proc = sphpetsc("run", str(COARSE), "--out", str(out), *flag)
    assert proc.returncode == 2, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.startswith("sphpetsc: error:")]
    assert len(lines) == 1 and " ".join(flag) in lines[0] and says in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


@pytest.mark.slow
def test_solver_failing_inside_petsc_stops_the_run_with_status_3(tmp_path):
    # ICC has no parallel factorisation: PETSc fails in the first PPE set-up on
    # 2 ranks. The run stops with the reason and where, status 3, no hang,
    # and keeps the snapshot written before.
    out = tmp_path / "out"
    proc = sphpetsc("run", *_short(out, "--set", "numerics.t_end=2e-9"), "-ppe_pc_type", "icc")
    assert proc.returncode == 3, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if "sphpetsc: error: run stopped:" in l]
    assert lines and all("at step 1, t = " in l and "failed inside PETSc (PETSc error" in l for l in lines), proc.stderr
    assert "Traceback" not in proc.stderr
    assert (out / "snap_00000.h5").is_file() and (out / "particles.xdmf").is_file()


def test_petsc_flags_are_split_from_the_command_line():
    from sphpetsc.cli import split_petsc_flags

    # A flag's value is its own, even where a case file could stand.
    assert split_petsc_flags(["run", "--restart", "c.h5", "-ppe_pc_reuse", "10"]) == (
        ["run", "--restart", "c.h5"], ["-ppe_pc_reuse", "10"])
    # A case file after a bare flag is the case; negative numbers are values.
    assert split_petsc_flags(["run", "-log_view", "case.toml", "--set", "numerics.dt=-1e-9",
                              "-ppe_ksp_atol", "-1e-3", "-ppe_ksp_monitor"]) == (
        ["run", "case.toml", "--set", "numerics.dt=-1e-9"], ["-log_view", "-ppe_ksp_atol", "-1e-3", "-ppe_ksp_monitor"])
    assert split_petsc_flags(["run", "case.toml", "stray", "-h"]) == (["run", "case.toml", "stray", "-h"], [])


@pytest.mark.parametrize("name, coarse, figures, frames", [
    ("gms_rings", ["numerics.dx=2.5e-3", "numerics.t_end=1e-5"], ("restitution", "contact_time_s"), "energy.png"),
    ("ring_wall", ["numerics.dx=2.5e-3", "numerics.t_end=1e-5"], ("restitution", "fragments_max"), "energy.png"),
    ("taylor_bar", ["numerics.dx=7.6e-4", "numerics.dt=4e-8", "numerics.t_end=4e-6"],
     ("final_length_m", "foot_width_m"), "energy.png"),
])
@pytest.mark.slow
def test_every_case_runs_measures_and_plots_on_two_ranks(name, coarse, figures, frames, tmp_path):
    out = tmp_path / name
    args = ["run", str(REPO / "cases" / f"{name}.toml"), "--out", str(out)]
    for s in coarse:
        args += ["--set", s]
    proc = sphpetsc(*args)
    assert proc.returncode == 0, proc.stderr
    assert all(f"{k} = " in proc.stdout for k in figures)
    metrics = json.loads((out / "metrics.json").read_text())
    assert all(metrics[k] is not None for k in figures) and "d_cra_cm" not in metrics
    serial = [sys.executable, "-m", "sphpetsc"]  # measure and plot are serial commands
    again = subprocess.run([*serial, "measure", str(out)], env=mpi_env(), capture_output=True, text=True,
                           timeout=120, cwd=REPO)
    assert again.returncode == 0 and json.loads(again.stdout)[figures[0]] == metrics[figures[0]]
    drawn = subprocess.run([*serial, "plot", str(out)], env=mpi_env(), capture_output=True, text=True,
                           timeout=120, cwd=REPO)
    assert drawn.returncode == 0, drawn.stderr
    assert (out / frames).exists() and len(list(out.glob("frame_*us.png"))) >= 1
