"""A short impact on 4 ranks (a real ``mpirun -n 4`` job) agrees particle by
particle with the same impact on 1 rank, on a decomposition whose boxes meet
at a corner (a rank with three neighbour ranks, one of them across a corner
only), so the halo's corner ghosts are exercised.

The module is also the 4-rank job's script:

    mpirun -n 4 --oversubscribe python tests/test_four_ranks.py OUT.npz
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.petsc_setup import ensure_petsc_dir

ensure_petsc_dir()  # as the 4-rank job's script: before test_physics imports petsc4py

from sph_setup import REPO, mpi_env, ppe_options  # noqa: E402
from test_physics import _gathered, advance, disk, make_sim  # noqa: E402

RANKS = 4
STEPS = 200
DT = 1e-9  # s
DX = 5e-4  # m
FIELDS = ("x", "u", "P", "S", "rho")
#: the solver tolerance of test_short_impact_same_on_one_and_all_ranks (P agrees to 1e-6)
PINNED = [("ppe_ksp_rtol", "1e-8")]

pytestmark = pytest.mark.skip_in_parallel  # the test launches its own mpirun


def corner_impact_bodies() -> list[dict]:
    """The coarse impact of test_physics on a plate 11 mm wide and 4 mm thick
    under a disk of radius 3 mm: wider than tall, so RCB cuts it at x = 0
    first, then each (mirror-image) half at the same height: four boxes
    meeting at one point, each rank touching the diagonal one at a corner."""
    return [{"name": "plate", "shape": "rectangle", "material": "aluminium",
             "lower": [-0.0055, -0.004], "upper": [0.0055, 0.0]},
            disk("projectile", (0.0, 0.003), 0.003, (0.0, -3100.0))]


def layout(comm: MPI.Comm, manager) -> dict:
    """The decomposition's boxes and, per rank, the ranks its halo exchanges
    rows with and its ghost count (on every rank). Collective."""
    rows = manager.halo.rows
    partners = sorted({r for r, _, _ in rows.sends} | {r for r, _, _ in rows.recvs})
    return {"lower": manager.boxes.lower.tolist(), "upper": manager.boxes.upper.tolist(),
            "partners": comm.allgather(partners), "ghosts": comm.allgather(int(rows.n_recv)),
            "rebalances": manager.rebalances, "rebuilds": manager.rebuilds}


def run_impact(comm: MPI.Comm, outdir: Path) -> tuple[dict, list[dict]]:
    """STEPS steps of the corner impact on ``comm``: the gathered fields
    (sorted by gid, on every rank; ``x0`` the start positions) and the
    layout after the first and the last rebuild. Collective."""
    with ppe_options(PINNED):
        sim = make_sim(comm, outdir, corner_impact_bodies(), dt=DT, t_end=STEPS * DT, dx=DX)
        first, x0 = layout(comm, sim.manager), _gathered(comm, sim)["x"]
        advance(sim, STEPS)
        return {**_gathered(comm, sim), "x0": x0}, [first, layout(comm, sim.manager)]


def corner_contacts(lower: np.ndarray, upper: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of boxes (r < s) whose closures meet in a single point."""
    out = []
    for r in range(len(lower)):
        for s in range(r + 1, len(lower)):
            overlap = np.minimum(upper[r], upper[s]) - np.maximum(lower[r], lower[s])
            if np.all(overlap == 0.0):
                out.append((r, s))
    return out


def main(argv: list[str]) -> int:
    """The 4-rank job: run the impact and write OUT.npz (fields, layout) on rank 0."""
    comm = MPI.COMM_WORLD
    workdir = comm.bcast(tempfile.mkdtemp(prefix="four_ranks_") if comm.rank == 0 else None)
    fields, layouts = run_impact(comm, Path(workdir))
    if comm.rank == 0:
        np.savez(argv[0], layout=json.dumps(layouts), size=comm.size,
                 **{k: fields[k] for k in ("gid", "x0", *FIELDS)})
        shutil.rmtree(workdir, ignore_errors=True)
    return 0


@pytest.mark.slow
def test_four_ranks_agree_with_one_rank_particle_by_particle(tmp_path):
    start = time.monotonic()
    out = tmp_path / "four.npz"
    cmd = [shutil.which("mpirun"), "-n", str(RANKS), "--oversubscribe", sys.executable, __file__, str(out)]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=240,
                          stdin=subprocess.DEVNULL, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    four_s = time.monotonic() - start
    one, _ = run_impact(MPI.COMM_SELF, tmp_path / "one")
    got = np.load(out)
    assert int(got["size"]) == RANKS
    assert np.array_equal(got["gid"], one["gid"])
    # The same tolerances as test_short_impact_same_on_one_and_all_ranks:
    # another rank count is another AMG hierarchy, so P agrees to the solver
    # tolerance (-ppe_ksp_rtol 1e-8), the other fields to round-off level.
    worst = {}
    for name in FIELDS:
        scale = np.abs(one[name]).max()
        worst[name] = float(np.abs(got[name] - one[name]).max() / scale)
    print(f"4 ranks vs 1: largest difference / largest value {worst}; "
          f"mpirun -n {RANKS} {four_s:.1f} s, total {time.monotonic() - start:.1f} s")
    for name, rel in worst.items():
        assert rel <= (1e-6 if name == "P" else 1e-9), (name, rel)
    # What the test claims to cover: four boxes, a rank with three neighbour
    # ranks, one of them across a corner only, and ghosts from it.
    first, last = json.loads(str(got["layout"]))
    lower, upper = np.array(first["lower"]), np.array(first["upper"])
    corners = corner_contacts(lower, upper)
    print(f"layout at the start: {first}\nat the end: {last}\ncorner contacts {corners}")
    assert max(len(p) for p in first["partners"]) >= 3
    assert corners and all(s in first["partners"][r] and r in first["partners"][s] for r, s in corners)
    assert all(g > 0 for g in first["ghosts"])
    # ... and particles that changed rank on the way (migration), here in the
    # boxes of the start (no rebalance since: the same boxes at the end).
    assert last["rebalances"] == first["rebalances"] and last["rebuilds"] > 1
    from sphpetsc.parallel.decomposition import Boxes

    boxes = Boxes(lower, upper)
    moved = int(np.count_nonzero(boxes.owner(got["x0"]) != boxes.owner(got["x"])))
    print(f"{moved} particles changed rank")
    assert moved > 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
