"""drivers/scaling_model.py: the -log_view parser, the halo counts of the
serial decomposition (by hand on a lattice, and against the real halo on
this communicator), the model's scaling, and the driver on the data kept in
docs/data/scaling. Everything runs in-process, on 1 rank and on each of N."""
from __future__ import annotations

import importlib.util
import math
import re
import sys

import numpy as np
import pytest

from sphpetsc.setup.blocks import distribute, lattice_block
from sph_setup import REPO

DATA = REPO / "docs" / "data" / "scaling"
BENCH, LOG = DATA / "bench_2rank.json", DATA / "logview_2rank.txt"
STORED = ["--bench", str(BENCH), "--log-view", str(LOG)]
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


def test_serial_decomposition_is_the_real_halo_on_this_communicator(comm):
    # The same jittered lattice distributed by the ParticleManager (rcb over
    # comm, migration, Halo.build, PairList) and decomposed serially.
    lat = lattice_block(24, DX, jitter=0.2, seed=3)
    skin = 0.5 * DX
    manager, particles = distribute(comm, lat, skin)
    lay = sm.decompose(lat["x"], comm.size, 2.0 * 1.5 * DX + skin)
    rows = manager.halo.rows
    partners = {r for r, _, _ in rows.sends} | {r for r, _, _ in rows.recvs}
    assert particles.n_owned == lay.owned[comm.rank]
    assert rows.n_recv == lay.ghosts[comm.rank] and len(partners) == lay.neighbours[comm.rank]
    assert len(manager.pairs) == lay.pairs[comm.rank]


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
