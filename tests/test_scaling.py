"""drivers/scaling_model.py: the -log_view parser, the halo counts of the
serial decomposition in 2D and 3D (by hand on a lattice, by brute force,
and against the real halo on this communicator), the model's scaling, and
the driver on the data kept in docs/data/scaling. Everything runs
in-process, on 1 rank and on each of N."""
from __future__ import annotations

import importlib.util
import json
import math
import re
import sys

import numpy as np
import pytest
from scipy.spatial.distance import pdist, squareform

from sphpetsc.core.geometry import geometry_mode
from sphpetsc.parallel.decomposition import rcb
from sphpetsc.setup.blocks import distribute, lattice_block
from sph_setup import REPO

DATA = REPO / "docs" / "data" / "scaling"
BENCH, LOG = DATA / "bench_2rank.json", DATA / "logview_2rank.txt"
STORED = ["--bench", str(BENCH), "--log-view", str(LOG)]
BENCH_3D, LOG_3D = DATA / "bench_3d_2rank.json", DATA / "logview_3d_2rank.txt"
THREE_D = geometry_mode("3d")
DX = 1e-3  # m
CUTOFF = 3.5 * DX  # 2 h + skin with h = 1.5 dx, skin = 0.5 dx


def _load_driver():
    spec = importlib.util.spec_from_file_location("scaling_model", REPO / "drivers" / "scaling_model.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


sm = _load_driver()


def table_rows(text: str) -> list[list[str]]:
    """The data rows of the Markdown tables in ``text`` (cells stripped)."""
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if re.match(r"\| \d", line)]


def test_help_describes_the_model(capsys):
    with pytest.raises(SystemExit) as done:
        sm.main(["--help"])
    out = capsys.readouterr().out
    assert done.value.code == 0 and out.startswith("usage:")
    for flag in ("--bench", "--log-view", "--ranks", "--latency", "--bandwidth", "--weak"):
        assert flag in out
    assert "recursive coordinate bisection" in out and "InfiniBand" in out


def test_parser_reads_the_stored_log_view():
    # The numbers below are read by eye in docs/data/scaling/logview_2rank.txt.
    log = sm.parse_log_view(LOG.read_text())
    assert log.ranks == 2
    assert log.zero_send_s == pytest.approx(1.488e-06)
    ev = log.events
    assert (ev["MatMult"].count, ev["MatMult"].messages, ev["MatMult"].avg_length, ev["MatMult"].reductions) == (
        1204, 3000.0, 1600.0, 140.0)
    assert (ev["KSPSolve"].count, ev["KSPSolve"].messages, ev["KSPSolve"].reductions) == (140, 3000.0, 3600.0)
    assert (ev["PCSetUp"].count, ev["PCSetUp"].messages, ev["PCSetUp"].reductions) == (29, 0.0, 58.0)
    assert ev["PCApply"].count == 1344 and ev["PCApply"].messages == 0.0  # hypre's messages are not logged
    assert ev["VecTDot"].reductions == 2100.0  # the log's two digits of 2128
    # Event names with spaces, and their stage's time column
    assert ev["SPH velocity gradient"].count == 140 and ev["SPH ghost update"].count == 700
    assert ev["PPE solve"].time_s == pytest.approx(1.4180)
    assert ev["SPH pair search"].count == 10
    traffic = sm.solver_traffic(log)
    assert traffic.iterations == 1204 - 140  # one MatMult per iteration and one per warm start
    assert traffic.messages_per_iteration == pytest.approx(3000 / 2 / 1064)
    assert traffic.reductions_per_iteration == pytest.approx(3600 / 1064)
    assert traffic.reductions_per_step == pytest.approx((840 + 62 + 2) / 140)  # PPE assemble, setup, pattern
    assert traffic.rebuilds_per_step == pytest.approx(10 / 140)


def test_parser_sums_an_event_over_stages_and_refuses_other_text():
    row = ("MatMult              10 1.0 1.0e-02 1.1 1.0e+06 1.0 {m} 1.0e+03 5.0e+00  1 80 100 100  3   4 80 100 100"
           "  3  1280")
    text = ("x.py on a  named vm with 4 processors, by u\n--- Event Stage 0: Main Stage\n" + row.format(m="4.0e+01")
            + "\n--- Event Stage 1: Solve\n" + row.format(m="2.0e+01") + "\n")
    ev = sm.parse_log_view(text).events["MatMult"]
    assert (ev.count, ev.messages, ev.avg_length, ev.reductions) == (20, 60.0, 1000.0, 10.0)
    with pytest.raises(ValueError, match="not a -log_view"):
        sm.parse_log_view("hello\n")


def test_ghosts_of_two_boxes_are_the_strip_along_the_cut():
    # 20 x 20 lattice, one cut at x = 0.5 dx, on a lattice column (RCB's
    # bisection ends on the first coordinate past the median): the side
    # holding that column sees the other side's columns at dx, 2 dx, 3 dx
    # (< 3.5 dx): 3 x 20 ghosts; the other side sees 0, dx, 2 dx, 3 dx: 4 x 20.
    lay = sm.decompose(lattice_block(20, DX)["x"], 2, CUTOFF)
    assert lay.owned.tolist() == [200, 200]
    assert lay.ghosts.tolist() == [80, 60] and lay.neighbours.tolist() == [1, 1]
    assert lay.across[0] == lay.across[1]  # a pair across the cut is on both ranks


def test_ghosts_of_four_boxes_include_the_corner():
    # Cuts at x = 0.5 dx and y = 0.5 dx: rank 0 (lower left) sees 4 columns
    # and 4 rows of 10 from its side neighbours, and from the diagonal box the
    # points (i, j) >= 0 spacings from the corner with i^2 + j^2 < 3.5^2:
    # 4 + 4 + 3 + 2 = 13; rank 3 (upper right) 3 + 3 rows and columns of 10 and
    # (i, j) >= 1: 3 + 2 + 1 = 6; ranks 1 and 2: 40 + 30 + 9 (i >= 0, j >= 1: 3 + 3 + 2 + 1).
    lay = sm.decompose(lattice_block(20, DX)["x"], 4, CUTOFF)
    assert lay.owned.tolist() == [100] * 4
    assert lay.ghosts.tolist() == [40 + 40 + 13, 40 + 30 + 9, 40 + 30 + 9, 30 + 30 + 6]
    assert lay.neighbours.tolist() == [3] * 4


@pytest.mark.parametrize("side, mode", [(24, "plane_strain"), (10, "3d")])
def test_serial_decomposition_is_the_real_halo_on_this_communicator(comm, side, mode):
    # The same jittered lattice distributed by the ParticleManager (rcb over
    # comm, migration, Halo.build, PairList) and decomposed serially; the
    # halo counts the updates and their float64 columns per ghost.
    geometry = geometry_mode(mode)
    lat = lattice_block(side, DX, jitter=0.2, seed=3, mode=geometry)
    skin = 0.5 * DX
    manager, particles = distribute(comm, lat, skin, geometry)
    lay = sm.decompose(lat["x"], comm.size, 2.0 * 1.5 * DX + skin)
    rows = manager.halo.rows
    partners = {r for r, _, _ in rows.sends} | {r for r, _, _ in rows.recvs}
    assert lay.dim == geometry.dim and particles.n_owned == lay.owned[comm.rank]
    assert rows.n_recv == lay.ghosts[comm.rank] and len(partners) == lay.neighbours[comm.rank]
    assert len(manager.pairs) == lay.pairs[comm.rank]
    before = manager.halo.updates, manager.halo.columns
    manager.update_ghosts(particles, ["x", "u", "rho"])
    manager.update_ghosts(particles, ["S"])
    assert (manager.halo.updates - before[0], manager.halo.columns - before[1]) == (
        2, 2 * geometry.dim + 1 + geometry.n_stress)


def test_ghosts_of_3d_boxes_are_the_particles_of_other_boxes_within_the_cutoff():
    # A jittered 8 x 8 x 8 lattice in 2, 4 and 8 boxes of the project's RCB,
    # against brute force: each particle's distance to each box (to its
    # nearest point), the ranks a box receives from or sends to, and every
    # pair within the cutoff from the full distance matrix.
    x = lattice_block(8, DX, jitter=0.2, seed=5, mode=THREE_D)["x"]
    close = squareform(pdist(x)) < CUTOFF
    np.fill_diagonal(close, False)
    for ranks in (2, 4, 8):
        lay = sm.decompose(x, ranks, CUTOFF)
        boxes = rcb(sm.SerialParts(ranks), x)
        owner = boxes.owner(x)
        nearest = np.clip(x[None], boxes.lower[:, None], boxes.upper[:, None])  # (ranks, N, 3)
        ghost = (np.linalg.norm(x[None] - nearest, axis=2) < CUTOFF) & (owner[None] != np.arange(ranks)[:, None])
        sources = [set(owner[g].tolist()) for g in ghost]
        assert lay.dim == 3 and lay.owned.tolist() == np.bincount(owner, minlength=ranks).tolist()
        assert lay.ghosts.tolist() == ghost.sum(axis=1).tolist()
        assert lay.neighbours.tolist() == [len(sources[r] | {q for q in range(ranks) if r in sources[q]})
                                           for r in range(ranks)]
        for r in range(ranks):
            mine = owner == r
            assert lay.inner[r] == close[np.ix_(mine, mine)].sum() // 2
            assert lay.across[r] == close[np.ix_(mine, ghost[r])].sum()


def test_weak_scaling_ghosts_grow_as_the_two_thirds_power_in_3d():
    # Two boxes of a cube of n^3 particles at dx and of (2n)^3 at dx / 2, the
    # cutoff in dx: the ghosts are the same layers along the cut, four times
    # the particles each, for eight times the particles: (8)^(2/3). The
    # weak series' scaling of a layout says the same (in 2D: the square root).
    coarse = sm.decompose(lattice_block(8, DX, mode=THREE_D)["x"], 2, CUTOFF)
    fine = sm.decompose(lattice_block(16, DX / 2, mode=THREE_D)["x"], 2, CUTOFF / 2)
    assert fine.owned.tolist() == (8 * coarse.owned).tolist()
    assert fine.ghosts.tolist() == (4 * coarse.ghosts).tolist()
    scaled = coarse.scaled(8.0)
    assert scaled.dim == 3 and scaled.ghosts.tolist() == pytest.approx(fine.ghosts.tolist(), rel=1e-12)
    assert scaled.owned.tolist() == fine.owned.tolist()
    assert scaled.across.tolist() == pytest.approx((4 * coarse.across).tolist(), rel=1e-12)  # the pairs' band too
    plane = sm.Layout(coarse.owned, coarse.ghosts, coarse.neighbours, coarse.inner, coarse.across)  # dim 2
    assert plane.scaled(8.0).ghosts.tolist() == pytest.approx((math.sqrt(8.0) * coarse.ghosts).tolist(), rel=1e-12)
    assert sm.per_axis(8.0, 3) == pytest.approx(2.0, rel=1e-15) and sm.per_axis(17860.0, 2) == math.sqrt(17860.0)


def _model(latency: float = 0.0, bandwidth: float = math.inf):
    bench = sm.load_bench(BENCH)
    n = bench.n_particles

    def flat(p: int, ghosts: float = 0.0, neighbours: int = 0):
        return sm.Layout(np.full(p, n / p), np.full(p, ghosts), np.full(p, neighbours), np.full(p, 15.0 * n / p),
                         np.zeros(p))

    traffic = sm.solver_traffic(sm.parse_log_view(LOG.read_text()))
    return sm.Model(bench, flat(bench.ranks, 400.0, 1), traffic, sm.Network(latency, bandwidth), sm.Amg()), flat


def test_compute_term_scales_as_one_over_p():
    model, flat = _model()
    base = model.compute(flat(1))
    for p in (2, 8, 32, 1024):
        assert model.compute(flat(p)) == pytest.approx(base / p, rel=1e-12)
    # the bench's own rank count gives back its measured pair and per-particle phases
    ph = model.bench.phases
    assert model.compute(flat(model.bench.ranks)) == pytest.approx(
        sum(ph[k] for k in sm.PAIR_PHASES + sm.PARTICLE_PHASES))
    # with a latency, the step's reductions add ceil(log2 P) latencies each
    slow, _ = _model(latency=1e-6)
    extra = (model.traffic.reductions_per_step + sm.PY_REDUCTIONS_PER_STEP) * 1e-6 * 10
    assert slow.compute(flat(1024)) == pytest.approx(base / 1024 + extra, rel=1e-12)


def test_halo_and_ppe_terms():
    model, flat = _model(latency=2e-6, bandwidth=5e9)
    assert model.halo(flat(1)) == 0.0
    # the measured ghost update time at the bench's ghost count, then by ghosts
    assert model.halo(flat(2, 400.0)) > model.bench.phases["ghost updates"]
    free, _ = _model()  # no network: only the copies, in proportion to the ghosts
    assert free.halo(flat(8, 800.0)) == pytest.approx(2 * model.bench.phases["ghost updates"])
    given = sm.Model(free.bench, free.reference, free.traffic, free.net, free.amg, ghost_cost=2.5e-6)
    assert given.halo(flat(8, 800.0)) == pytest.approx(800 * 2.5e-6)  # --ghost-cost
    # the PPE's work at 1 rank is the bench's times the particles per rank
    ppe = model.bench.phases["PPE setup"] + model.bench.phases["PPE solve"]
    assert model.ppe(flat(1), model.bench.n_particles) == pytest.approx(ppe * model.bench.ranks)
    assert sm.Amg().levels(17860) == 7  # as BoomerAMG's statistics show at the benchmark
    # more ranks with more neighbours: the PPE's latency terms grow
    assert model.ppe(flat(1024, 100.0, 20), 17860) > model.ppe(flat(128, 100.0, 8), 17860)


@pytest.mark.slow
def test_driver_prints_a_row_per_rank_count_on_the_stored_inputs(capsys):
    assert sm.main(STORED) == 0
    out = capsys.readouterr().out
    rows = table_rows(out)
    assert [int(r[0]) for r in rows] == list(sm.RANKS)
    for r in rows:
        compute, halo, ppe, total = (float(c) for c in r[5:9])
        assert total == pytest.approx(compute + halo + ppe, abs=0.015)
    assert rows[0][9] == "100 %" and int(rows[0][2]) == 0 and int(rows[0][1]) == 17860
    assert int(rows[1][1]) == 8930 and int(rows[1][4]) == 1  # 2 ranks: one neighbour
    assert all(int(r[4]) >= 3 for r in rows[2:])  # from 8 ranks on, corners and more
    assert "Assumptions:" in out and out.count("\n- ") >= 8
    assert "InfiniBand" in out and "BoomerAMG" in out


@pytest.mark.slow
def test_driver_weak_series_scales_a_large_lattice(capsys):
    # 8 ranks at 5000 particles each (40000) are scaled from a 12000-particle lattice.
    assert sm.main([*STORED, "--ranks", "1,2,8", "--weak", "5000", "--max-build", "12000"]) == 0
    out = capsys.readouterr().out
    weak = out[out.index("Weak scaling"):]
    rows = table_rows(weak)
    assert [int(r[0]) for r in rows] == [1, 2, 8]
    assert int(rows[0][1]) == pytest.approx(5000, rel=0.05) and int(rows[2][1]) == 5000  # built, scaled
    assert rows[0][9] == "100 %" and "above 12000 particles" in out


def test_driver_refuses_files_of_different_windows(tmp_path, capsys):
    other = tmp_path / "log.txt"
    other.write_text(LOG.read_text().replace("with 2 processors", "with 4 processors"))
    with pytest.raises(SystemExit) as done:
        sm.main(["--bench", str(BENCH), "--log-view", str(other)])
    assert done.value.code == 2 and "use one window's files" in capsys.readouterr().err


def _log_row(name: str, count: int) -> str:
    """A -log_view event row of ``count`` calls, no messages and no reductions."""
    return f"{name} {count} 1.0 1.0e-02 1.1 0.00e+00 0.0 0.0e+00 0.0e+00 0.0e+00  1  0  0  0  0   1  0  0  0  0     0"


#: a -log_view of 180 steps of an explicit scheme on 2 ranks: 2 checks a step, 12 rebuilds, 4 ghost updates a step
EXPLICIT_LOG = "\n".join(["bench_step.py on a  named vm with 2 processors, by u", "--- Event Stage 0: Main Stage",
                          _log_row("SPH checks", 360), _log_row("SPH pair search", 12),
                          _log_row("SPH ghost update", 720)]) + "\n"


def _explicit_bench(dx: float = 1e-3) -> dict:
    """A bench_step.py --json window of SAV1 on the coarse 3D sphere-plate case
    on 2 ranks at ``dx``: no PPE, the halo's counts of 4 updates and 31
    float64 columns a step (S 6, u rho e h x 9, S 6, and P 10)."""
    phases = dict.fromkeys([*sm.PAIR_PHASES, *sm.PARTICLE_PHASES, *sm.HALO_PHASES, *sm.LEFT_OUT, sm.PPE_SETUP,
                            sm.PPE_SOLVE], 0.0)
    phases.update({"pair geometry": 0.02, "stress step": 0.05, "continuity": 0.005, "pair search": 0.004,
                   "ghost updates": 0.003, "checks": 0.001, "rest of the step": 0.006})
    rank = {"phases": phases, "wall_s_per_step": 0.089, "n_owned": 1876, "pairs": 90000}
    return {"case": "sphere_plate_steel_al_3d_coarse", "scheme": "sav1", "dx_m": dx, "phases": phases,
            "wall_s_per_step": 0.089, "n_particles": 3752, "ranks": 2, "ppe_iterations_per_step": 0.0,
            "ppe_setups_per_step": 0.0, "ghost_updates_per_step": 4.0, "ghost_columns_per_step": 31.0,
            "per_rank": [rank, rank]}


def test_stored_3d_window_counts_the_explicit_step_s_ghost_updates():
    # Read by eye in docs/data/scaling/logview_3d_2rank.txt: 180 steps (360 SPH checks), 4 rebuilds,
    # 720 ghost updates, no PPE. The halo's counts in the bench's timed window are the explicit step's
    # (docs/data/bench/per_pair's too): S, then u, x (dim each), rho, e, h, twice a step, P once.
    log = sm.parse_log_view(LOG_3D.read_text())
    ev = log.events
    assert log.ranks == 2 and "KSPSolve" not in ev and sm.PPE_SOLVE not in ev
    assert (ev["SPH checks"].count, ev["SPH pair search"].count, ev["SPH ghost update"].count) == (360, 4, 720)
    traffic = sm.solver_traffic(log)
    assert traffic.iterations == 0 and traffic.rebuilds_per_step == pytest.approx(4 / 180)
    bench = sm.load_bench(BENCH_3D)
    assert not bench.has_ppe and bench.scheme == "sav1" and bench.dx == 5e-4
    assert bench.ghost_updates == ev["SPH ghost update"].count / 180 == 4
    for path in [BENCH_3D, *sorted((REPO / "docs" / "data" / "bench" / "per_pair").glob("*d_*.json"))]:
        window = sm.load_bench(path)
        mode = THREE_D if path.name.startswith(("3d", "bench_3d")) else geometry_mode("plane_strain")
        assert window.ghost_traffic() == (4, 2 * mode.n_stress + 2 * (2 * mode.dim + 3) + 1), path.name


def test_a_log_without_a_ppe_gives_the_rebuilds_alone():
    traffic = sm.solver_traffic(sm.parse_log_view(EXPLICIT_LOG))
    assert (traffic.iterations, traffic.messages_per_iteration, traffic.reductions_per_iteration) == (0, 0.0, 0.0)
    assert traffic.rebuilds_per_step == pytest.approx(12 / 180) and traffic.reductions_per_step == 0.0


def test_a_window_without_a_ppe_has_no_ppe_term(tmp_path):
    path = tmp_path / "bench.json"
    path.write_text(json.dumps(_explicit_bench()))
    bench = sm.load_bench(path)
    assert not bench.has_ppe and bench.ghost_traffic() == (4.0, 31.0) and bench.scheme == "sav1"
    lay = sm.Layout(np.full(8, 469.0), np.full(8, 300.0), np.full(8, 5), np.full(8, 20000.0), np.full(8, 5000.0), 3)
    net = sm.Network(2e-6, 5e9)
    model = sm.Model(bench, lay, sm.solver_traffic(sm.parse_log_view(EXPLICIT_LOG)), net, sm.Amg())
    assert model.ppe(lay, 3752) == 0.0
    # the ghost updates: the copies at the reference's ghosts (the measured time), the bench's 4
    # messages to each of 5 neighbours and 31 float64 per ghost, and the rebuilds' collectives
    copies = bench.phases["ghost updates"]
    rebuild = (2 * 7 * 2e-6 + 7 * 3 * 2e-6 + 10 * 2e-6) * 12 / 180
    assert model.halo(lay) == pytest.approx(copies + 4 * 5 * 2e-6 + 8 * 31 * 300 / 5e9 + rebuild, rel=1e-12)
    # a window of an explicit scheme from before bench_step.py recorded the halo's counts
    old = {k: v for k, v in _explicit_bench().items() if not k.startswith("ghost_")}
    path.write_text(json.dumps(old))
    with pytest.raises(ValueError, match="measure it again"):
        sm.load_bench(path)


def test_driver_models_the_3d_coarse_case_without_a_ppe(tmp_path, capsys):
    # The coarse 3D case (3752 particles at the bench's dx = 1 mm) from a
    # window of SAV1: its lattice and decomposition, a PPE column of zeros,
    # the halo's counts in the assumptions, the weak series' 2/3 power.
    bench, log = tmp_path / "bench.json", tmp_path / "log.txt"
    bench.write_text(json.dumps(_explicit_bench()))
    log.write_text(EXPLICIT_LOG)
    assert sm.main(["--bench", str(bench), "--log-view", str(log), "--ranks", "1,2,8", "--weak", "2000",
                    "--max-build", "6000"]) == 0
    out = capsys.readouterr().out
    assert "sphere_plate_steel_al_3d_coarse (3752 particles, dx = 0.001 m" in out
    strong, weak = (table_rows(part) for part in out.split("Weak scaling at"))
    assert [int(r[0]) for r in strong] == [1, 2, 8] and int(strong[0][1]) == 3752
    assert [int(r[0]) for r in weak] == [1, 2, 8] and int(weak[2][1]) == 2000  # 16000: scaled from 6000
    for r in strong + weak:
        assert r[7] == "0.00" and float(r[8]) == pytest.approx(float(r[5]) + float(r[6]), abs=0.015)
    assert all(int(r[4]) >= 1 for r in strong[1:]) and int(strong[0][2]) == 0
    assert "- No PPE: the bench's scheme (sav1) is explicit" in out
    assert "4 updates per step of 31 float64 per ghost in all (the halo's counts in the bench)" in out
    assert "CG iteration" not in out and "BoomerAMG" not in out and "ghosts by its 2/3 power" in out
