"""Checkpoint and restart: bitwise on the same rank count, round-off across
rank counts (1 <-> 2), and the outputs of the interrupted run are continued."""
import shutil

import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.run.checkpoint import checkpoint_info
from sphpetsc.setup.case import case_from_dict
from sphpetsc.io.snapshots import list_snapshots, read_csv, read_snapshot
from sphpetsc.run.simulation import Simulation
from sph_setup import ppe_options

FIELDS = ("x", "u", "P", "S", "rho", "h", "eps_p")
STEPS = 40


@pytest.fixture(autouse=True)
def _ppe_defaults():
    # The code's PPE defaults with the solver tolerance these tests assume
    # (restarts on another rank count agree in P to 1e-6), whatever the default tolerance.
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        yield


def impact_case(outdir, **numerics):
    return case_from_dict({
        "numerics": {"dx": 5e-4, "dt": 1e-9, "t_end": STEPS * 1e-9, **numerics},
        "bodies": [
            {"name": "plate", "shape": "rectangle", "material": "aluminium",
             "lower": [-0.01, -0.002], "upper": [0.01, 0.0]},
            {"name": "projectile", "shape": "disk", "material": "steel", "centre": [0.0, 0.004],
             "radius": 0.004, "velocity": [0.0, -3100.0]}],
        "output": {"directory": str(outdir), "times": [STEPS * 0.5e-9, STEPS * 1e-9],
                   "checkpoint_every": STEPS // 2},
    })


def final(outdir):
    return read_snapshot(list_snapshots(outdir)[-1])[1]


def run(comm, outdir, restart=None, **numerics):
    sim = Simulation(comm, impact_case(outdir, **numerics), outdir, restart=restart)
    sim.run()
    return sim


def interrupted_copy(comm, full, part, checkpoint, snapshots):
    """``part``: the directory of run ``full`` as it was when it wrote
    ``checkpoint`` (its first ``snapshots`` snapshots and its probe file)."""
    if comm.rank == 0:
        part.mkdir()
        for p in list_snapshots(full)[:snapshots] + [checkpoint, full / "probe.csv"]:
            shutil.copy(p, part / p.name)
    comm.Barrier()


@pytest.mark.parametrize("projection", ["incompressible", "compressible"])
@pytest.mark.slow
def test_restart_same_ranks_is_bitwise(comm, mpi_tmp_path, projection):
    full, part = mpi_tmp_path / "full", mpi_tmp_path / "part"
    if comm.rank == 0:
        full.mkdir()
    comm.Barrier()
    skin = {"skin_over_dx": 0.05, "projection": projection}  # the pair list rebuilt every few steps
    run(comm, full, **skin)
    ckpt = sorted(full.glob("checkpoint_*.h5"))
    assert [p.name for p in ckpt] == [f"checkpoint_{STEPS // 2:09d}.h5", f"checkpoint_{STEPS:09d}.h5"]
    interrupted_copy(comm, full, part, ckpt[0], 2)  # as it was at the first checkpoint
    # The pair list's room for a step's reach (its search radius) is kept:
    # the restart rebuilds the list the run had, as its rebuild test assumes.
    room = checkpoint_info(ckpt[0])[1]["pair_room"]
    assert room > 0.0
    restarted = Simulation(comm, impact_case(part, **skin), part, restart=part / ckpt[0].name)
    assert restarted.manager.room == room
    restarted.run()
    a, b = final(full), final(part)
    for name in FIELDS:
        assert np.array_equal(a[name], b[name]), name
    # Outputs continued: the same snapshot times and a probe row per step.
    assert len(list_snapshots(part)) == len(list_snapshots(full)) == 3
    probe = read_csv(part / "probe.csv")
    assert np.array_equal(probe["step"], np.arange(STEPS + 1))
    whole = read_csv(full / "probe.csv")
    for column in ("p_center_Pa", "kinetic_J_per_m", "elastic_J_per_m", "plastic_work_J_per_m", "max_speed_m_s"):
        assert np.array_equal(probe[column], whole[column]), column


@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="needs 2 ranks to change the rank count")
@pytest.mark.slow
def test_restart_on_another_rank_count(comm, mpi_tmp_path):
    serial = mpi_tmp_path / f"serial{comm.rank}"
    serial.mkdir()
    run(MPI.COMM_SELF, serial)  # every rank: an uninterrupted 1-rank run
    ref = final(serial)
    # 1 -> N: restart rank 0's 1-rank checkpoint on all ranks.
    up = mpi_tmp_path / "up"
    if comm.rank == 0:
        up.mkdir()
        shutil.copy(mpi_tmp_path / "serial0" / f"checkpoint_{STEPS // 2:09d}.h5", up)
    comm.Barrier()
    run(comm, up, restart=up / f"checkpoint_{STEPS // 2:09d}.h5")
    got = final(up)
    # N -> 1: a 2-rank run's checkpoint restarted on one rank.
    par = mpi_tmp_path / "par"
    if comm.rank == 0:
        par.mkdir()
    comm.Barrier()
    run(comm, par)
    down = mpi_tmp_path / f"down{comm.rank}"
    down.mkdir()
    shutil.copy(par / f"checkpoint_{STEPS // 2:09d}.h5", down)
    run(MPI.COMM_SELF, down, restart=down / f"checkpoint_{STEPS // 2:09d}.h5")
    back = final(down)
    # Another rank count means another AMG hierarchy: P agrees to the solver
    # tolerance (-ppe_ksp_rtol 1e-8), the other fields to round-off level.
    for name in FIELDS:
        tol = 1e-6 if name == "P" else 1e-9
        scale = np.abs(ref[name]).max() + 1e-300
        assert np.abs(got[name] - ref[name]).max() <= tol * scale, name
        assert np.abs(back[name] - final(par)[name]).max() <= tol * scale, name


@pytest.mark.slow
def test_same_case_same_ranks_is_bitwise_run_to_run(comm, mpi_tmp_path):
    one, two = mpi_tmp_path / "one", mpi_tmp_path / "two"
    if comm.rank == 0:
        one.mkdir()
        two.mkdir()
    comm.Barrier()
    run(comm, one)
    run(comm, two)
    a, b = final(one), final(two)
    for name in FIELDS:
        assert np.array_equal(a[name], b[name]), name


@pytest.mark.slow
def test_fixed_step_changes_land_exactly_and_hold_across_a_restart(comm, mpi_tmp_path):
    """numerics.dt_from: 1 ns steps to 25 ns, then 2 ns ones, the last one
    shortened to land on t_end; bitwise the fixed-dt run before the change
    (the snapshot at 20 ns); a restart from the checkpoint at 20 ns takes
    the same steps to the same fields, bitwise."""
    full, part, fixed = mpi_tmp_path / "full", mpi_tmp_path / "part", mpi_tmp_path / "fixed"
    if comm.rank == 0:
        full.mkdir()
        fixed.mkdir()
    comm.Barrier()
    run(comm, fixed)
    change = {"dt_from": [[25e-9, 2e-9]]}
    sim = run(comm, full, **change)
    time = read_csv(full / "probe.csv")["time_s"]
    assert time[25] == 25e-9 and time[-1] == STEPS * 1e-9  # landed exactly on the change and on t_end
    expected = [1e-9] * 25 + [2e-9] * 7 + [1e-9]
    assert np.allclose(np.diff(time), expected, rtol=1e-9, atol=0.0)
    assert sim.step_count == len(expected)
    before = [read_snapshot(list_snapshots(d)[1]) for d in (full, fixed)]  # both at 20 ns
    assert before[0][0] == before[1][0] == 20e-9
    for name in FIELDS:
        assert np.array_equal(before[0][1][name], before[1][1][name]), name
    checkpoint = full / f"checkpoint_{STEPS // 2:09d}.h5"
    interrupted_copy(comm, full, part, checkpoint, 2)
    run(comm, part, restart=part / checkpoint.name, **change)
    assert np.array_equal(read_csv(part / "probe.csv")["time_s"], time)
    a, b = final(full), final(part)
    for name in FIELDS:
        assert np.array_equal(a[name], b[name]), name
