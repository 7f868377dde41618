"""Impact measurements on synthetic particle sets with known answers; totals under MPI."""
from __future__ import annotations

import numpy as np
import pytest

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.analysis.lengths import REFERENCE, THIS_RUN, format_comparison, measure, measure_case
from sphpetsc.analysis.measures import MEASURE_KINDS, measure_run
from sphpetsc.analysis.order import pairing_by_row, pairing_by_strain, particle_order
from sphpetsc.analysis.probes import CORE_FRACTION, core_pressure, pressure_probe_gid
from sphpetsc.core.budget import totals
from sphpetsc.io import snapshots as io
from sphpetsc.errors import CaseError

DX = 1.0e-4
H0 = 1.5 * DX
PLATE_LO, PLATE_UP = (-25e-3, 0.0), (25e-3, 2e-3)  # 50 mm x 2 mm, front face y = 2 mm
CENTRE = (0.0, 2e-3 + 5e-3 + DX / 2)
VELOCITY = (0.0, -3100.0)  # downwards: d = (0, -1), s = -y, s_front = -2 mm


def lattice(lo, up, dx=DX):
    xs = np.arange(lo[0] + dx / 2, up[0], dx)
    ys = np.arange(lo[1] + dx / 2, up[1], dx)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def plate(hole_mm=None):
    x = lattice(PLATE_LO, PLATE_UP)
    if hole_mm is not None:
        x = x[np.abs(x[:, 0]) > hole_mm * 1e-3 / 2]
    return x


def kw(**over):
    base = dict(projectile_id=0, target_id=1, velocity=VELOCITY, centre=CENTRE,
                target_lower=PLATE_LO, target_upper=PLATE_UP, dx=DX, h0=H0)
    base.update(over)
    return base


def projectile_block(s_front_m, length_m=7e-3, width_m=4e-3):
    """A block of projectile particles 7 mm long axially, leading edge (max s = -y) at s_front_m."""
    y = np.arange(0, round(length_m / DX) + 1) * DX
    q = np.arange(-width_m / 2, width_m / 2 + DX / 2, DX)
    Y, Q = np.meshgrid(-s_front_m + y, q, indexing="ij")
    return np.column_stack([Q.ravel(), Y.ravel()])


def test_crater_of_a_hole():
    xt = plate(hole_mm=19.0)
    debris = np.array([[0.0, 1e-3], [DX, 1e-3], [3e-3, 1.05e-3]])  # stray target bits in the hole
    xp = projectile_block(s_front_m=-3.0e-3)  # above the plate (y from 3 mm up)
    x = np.vstack([xp, xt, debris])
    body = np.r_[np.zeros(len(xp), int), np.ones(len(xt) + len(debris), int)]
    m = measure(x, body, **kw())
    assert m["d_cra_cm"] == pytest.approx(1.9, abs=1.5 * DX * 100)
    assert m["n_target_debris"] == 3


def test_unperforated_plate():
    xt = plate()
    body = np.ones(len(xt), int)
    assert measure(xt, body, **kw())["d_cra_cm"] == 0.0


def test_projectile_extension_ignores_strays_and_penetration():
    s_lead = 15e-3  # leading edge 15 mm past the y = 0 plane, i.e. 17 mm past the front face s = -2 mm
    xp = projectile_block(s_front_m=s_lead)
    stray = np.array([[0.0, -s_lead - 20e-3]])  # far ahead of the cluster, on the axis
    x = np.vstack([xp, stray, plate(hole_mm=19.0)])
    body = np.r_[np.zeros(len(xp) + 1, int), np.ones(len(x) - len(xp) - 1, int)]
    m = measure(x, body, **kw())
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)
    assert m["n_projectile_stray"] == 1
    assert m["L_proj_cm"] == pytest.approx((s_lead - (-2e-3)) * 100, abs=1e-9)


def torn_impact():
    """The projectile in two pieces (its main block and a piece 10 mm ahead)
    and one stray; the plate holed through (two pieces) with three debris
    bits: (main, piece, xp, xt, x, body)."""
    main = projectile_block(s_front_m=5e-3)
    piece = projectile_block(s_front_m=17e-3, length_m=2e-3)
    stray = np.array([[0.0, -40e-3]])
    xp = np.vstack([main, piece, stray])
    xt = np.vstack([plate(hole_mm=19.0), [[0.0, 1e-3], [DX, 1e-3], [3e-3, 1.05e-3]]])
    x = np.vstack([xp, xt])
    body = np.r_[np.zeros(len(xp), int), np.ones(len(xt), int)]
    return main, piece, xp, xt, x, body


def test_measure_says_how_much_of_each_body_it_measured():
    # The projectile in two pieces (its main block and a piece 10 mm ahead) and
    # one stray; the plate holed through (two pieces) with three debris bits.
    main, piece, xp, xt, x, body = torn_impact()
    m = measure(x, body, **kw())
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)  # of the main block, as before
    assert m["n_projectile"] == len(xp) and m["n_projectile_stray"] == len(piece) + 1
    assert m["projectile_cluster_share"] == pytest.approx(len(main) / len(xp)) and m["projectile_cluster_share"] < 0.9
    assert m["projectile_fragments"] == 2  # the stray is below 1 % of the projectile
    s = -xp[:, 1]  # d = (0, -1)
    assert m["projectile_extent_p01_p99_cm"] == pytest.approx(100 * (np.percentile(s, 99) - np.percentile(s, 1)))
    assert m["projectile_extent_p01_p99_cm"] > m["L_exten_cm"]
    assert m["target_fragments"] == 2 and m["n_target_debris"] == 3
    assert m["target_cluster_share"] == pytest.approx(1 - 3 / len(xt))
    # A whole body: one fragment, all of it measured; no particles: NaN, 0.
    whole = measure(x[body == 0][: len(main)], np.zeros(len(main), int), **kw())
    assert whole["projectile_cluster_share"] == 1.0 and whole["projectile_fragments"] == 1
    assert np.isnan(whole["target_cluster_share"]) and whole["target_fragments"] == 0


def test_measure_weighs_each_particle_by_its_material_when_given_weights():
    # The body of the test above with each particle weighted (an RZ run's
    # per-radian masses: a ring's mass over 2 pi): the shares are of the
    # weights, the fragments' 1 % threshold is of their sum, the percentiles
    # are the material's. Expectations from the weights by hand.
    main, piece, xp, xt, x, body = torn_impact()
    w = np.ones(len(x))
    w[len(main):len(main) + len(piece)] = 1000.0  # the piece ahead holds over 99 % of the projectile's material
    m = measure(x, body, **kw(), weights=w)
    held = len(main) / (len(main) + 1000.0 * len(piece) + 1.0)
    assert m["projectile_cluster_share"] == pytest.approx(held) and held < 0.01
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)  # the lengths are the largest cluster's, by count
    # the material's 1st and 99th percentiles lie in the heavy piece: its extent, within a row
    s_piece = -piece[:, 1]
    assert m["projectile_extent_p01_p99_cm"] == pytest.approx(100 * np.ptp(s_piece), abs=100 * DX)
    assert m["projectile_fragments"] == 1 and m["target_fragments"] == 2  # the main block holds under 1 % of it
    assert m["target_cluster_share"] == pytest.approx(1 - 3 / len(xt))  # equal weights: the count's share
    # equal weights give the count's shares
    even = measure(x, body, **kw(), weights=np.full(len(x), 3.0))
    plain = measure(x, body, **kw())
    for key in ("projectile_cluster_share", "target_cluster_share", "projectile_fragments", "target_fragments"):
        assert even[key] == pytest.approx(plain[key]), key


def test_other_impact_direction():
    # projectile moving along +x into a plate normal to x: s = x, s_front = 0
    lower, upper = (0.0, -25e-3), (2e-3, 25e-3)
    xt = lattice(lower, upper)
    xt = xt[np.abs(xt[:, 1]) > 9.5e-3]
    xp = lattice((8e-3 - DX / 2, -2e-3), (15e-3 + DX / 2, 2e-3))  # centres at x = 8 ... 15 mm
    x = np.vstack([xp, xt])
    body = np.r_[np.zeros(len(xp), int), np.ones(len(xt), int)]
    m = measure(x, body, **kw(velocity=(3100.0, 0.0), centre=(-5e-3, 0.0), target_lower=lower, target_upper=upper))
    assert m["d_cra_cm"] == pytest.approx(1.9, abs=1.5 * DX * 100)
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)
    assert m["L_proj_cm"] == pytest.approx(1.5, abs=1e-9)


CASE = {
    "bodies": [
        {"name": "projectile", "shape": "disk", "material": "aluminium", "velocity": list(VELOCITY),
         "centre": list(CENTRE), "radius": 5e-3},
        {"name": "plate", "shape": "rectangle", "material": "aluminium", "velocity": [0.0, 0.0],
         "lower": list(PLATE_LO), "upper": list(PLATE_UP)},
    ],
    "measure": {"projectile": "projectile", "target": "plate"},
    "numerics": {"dx": DX, "h_over_dx": 1.5},
}


def _scene():
    xp = projectile_block(s_front_m=15e-3)
    xt = plate(hole_mm=19.0)
    x = np.vstack([xp, xt])
    body = np.r_[np.zeros(len(xp), np.int32), np.ones(len(xt), np.int32)]
    return x, body


def test_case_view_reads_the_stored_case_by_attribute():
    view = CaseView(CASE)
    assert view.numerics.dx == DX and view.bodies[1].lower == list(PLATE_LO) and view.measure.target == "plate"
    assert [b.name for b in view.bodies] == ["projectile", "plate"] and view.get("walls", ()) == ()
    # A numerics setting the dict leaves out (a run written before it existed): its declared default.
    assert view.numerics.kernel == "cubic_spline" and view.numerics.dt_from == []
    # A missing entry without a default: one line naming it (and the file read, when given).
    with pytest.raises(CaseError) as err:
        view.bodies[0].lower
    assert str(err.value) == "bodies[projectile].lower missing: needed for the measurements"
    with pytest.raises(CaseError, match=r"^run/metrics.json: numerics\.dt missing: needed for the measurements$"):
        CaseView(CASE, source="run/metrics.json").numerics.dt
    # The case parser's sections have no fallback: an unset measure.flyer is left out, read with get.
    assert view.measure.get("flyer") is None
    with pytest.raises(CaseError, match=r"^measure\.flyer missing"):
        view.measure.flyer


def test_measure_case_and_bad_case():
    x, body = _scene()
    m = measure_case({"x": x, "body": body}, CASE)
    assert m["d_cra_cm"] == pytest.approx(1.9, abs=1.5 * DX * 100)
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)
    assert m["L_proj_cm"] == pytest.approx(1.7, abs=1e-9)
    bad = dict(CASE, measure={"projectile": "projectile", "target": "wall"})
    with pytest.raises(CaseError, match="wall"):
        measure_case({"x": x, "body": body}, bad)


def test_measure_run_from_snapshots(comm, mpi_tmp_path):
    x, body = _scene()
    n = len(x)
    gid = np.arange(n, dtype=np.int64)
    w = io.SnapshotWriter(comm, mpi_tmp_path, {"case": CASE, "ranks": comm.size})
    mine = np.arange(n) % comm.size == comm.rank  # interleaved ownership
    for k, t in enumerate((0.0, 8e-6)):
        f = {"gid": gid[mine], "x": x[mine], "body": body[mine], "P": np.full(mine.sum(), -1e9 * k)}
        w.write(k, t, f)
    m = measure_run(mpi_tmp_path)
    assert set(MEASURE_KINDS["impact"].metrics) <= set(m) and m["snapshot"] == "snap_00001.h5"
    assert m["t_s"] == 8e-6
    assert m["L_exten_cm"] == pytest.approx(0.7, abs=1e-9)
    assert m["d_cra_cm"] == pytest.approx(1.9, abs=1.5 * DX * 100)
    text = format_comparison(m)
    assert "1.70" in text


def test_measure_run_empty_dir(tmp_path):
    with pytest.raises(CaseError):
        measure_run(tmp_path)


def test_format_comparison_has_every_row():
    text = format_comparison({"d_cra_cm": 1.93, "L_exten_cm": 0.71, "L_proj_cm": float("nan"), "t_s": 8e-6})
    for r in REFERENCE:
        assert r.method in text
    assert THIS_RUN in text and "1.93" in text and "0.71" in text
    assert [r.key for r in REFERENCE] == ["HB", "SPH-projection", "SAV1", "SAV2", "BAL", "MON", "CON"]
    hb = REFERENCE[0]
    assert (hb.d_cra_cm, hb.L_exten_cm, hb.L_proj_cm) == (1.9, 0.7, 2.0)


def test_pressure_probe_gid(comm):
    # the disk lattice of the projectile, offset by half a spacing: 4 particles tie
    c = np.array(CENTRE)
    pts = lattice((c[0] - 5e-3, c[1] - 5e-3), (c[0] + 5e-3, c[1] + 5e-3))
    pts = pts[np.hypot(*(pts - c).T) < 5e-3]
    xt = plate()
    x = np.vstack([xt, pts])
    body = np.r_[np.ones(len(xt), int), np.zeros(len(pts), int)]
    gid = np.arange(len(x), dtype=np.int64)[::-1].copy()  # gids not equal to the index
    serial = pressure_probe_gid(x, body, CENTRE, 0, gid=gid)
    r = np.hypot(*(x - c).T)
    cand = gid[(body == 0) & np.isclose(r, r[body == 0].min())]
    assert serial == cand.min()
    mine = (np.arange(len(x)) * 7) % comm.size == comm.rank
    assert pressure_probe_gid(x[mine], body[mine], CENTRE, 0, gid=gid[mine], comm=comm) == serial
    with pytest.raises(CaseError):
        pressure_probe_gid(x, body, CENTRE, 5)


def test_core_pressure_is_the_ball_average_in_rz_and_in_3d():
    # P = c rho_c^2 (rho_c the distance from the axis) averaged over a ball of
    # radius a is c 2 a^2 / 5; the RZ half-disk's per-radian masses m ~ r
    # weigh its rings as the 3D lattice's equal masses weigh the ball
    radius, dx, c = 5e-3, 2.5e-4, 1e18
    a = CORE_FRACTION * radius
    centre = np.array([0.0, 0.0, 2e-3])
    axis = np.arange(-radius + dx / 2, radius, dx)
    x3 = np.stack(np.meshgrid(axis, axis, axis + centre[2], indexing="ij"), -1).reshape(-1, 3)
    p3 = c * (x3[:, 0] ** 2 + x3[:, 1] ** 2)
    expected = c * 2 * a**2 / 5
    assert core_pressure(x3, np.ones(len(x3)), p3, centre, radius) == pytest.approx(expected, rel=0.05)
    r = np.arange(dx / 2, radius, dx)
    xrz = np.stack(np.meshgrid(r, axis + centre[2], indexing="ij"), -1).reshape(-1, 2)
    prz = c * xrz[:, 0] ** 2
    assert core_pressure(xrz, xrz[:, 0] * dx**2, prz, centre[[0, 2]], radius) == pytest.approx(expected, rel=0.05)
    # counted per particle (equal weights) the rows by the axis would weigh as the rim's: c a^2 / 4 in place of 2 c a^2 / 5
    assert core_pressure(xrz, np.ones(len(xrz)), prz, centre[[0, 2]], radius) < 0.9 * expected
    assert core_pressure(x3, np.ones(len(x3)), p3, centre + 1.0, radius) is None


def test_totals_parallel_equals_serial(comm):
    rng = np.random.default_rng(3)
    n = 1001
    m, u, rho = rng.random(n), rng.normal(size=(n, 2)), 2000 + rng.random(n)
    ref = totals(None, m, u, rho)
    assert ref["mass"] == pytest.approx(m.sum(), rel=1e-14)
    assert ref["kinetic_energy"] == pytest.approx(0.5 * np.sum(m * (u**2).sum(1)), rel=1e-14)
    cuts = np.linspace(0, n, comm.size + 1).astype(int)
    cuts[1:-1] = np.minimum(cuts[1:-1] + 100, n)  # uneven
    sl = slice(cuts[comm.rank], cuts[comm.rank + 1])
    got = totals(comm, m[sl], u[sl], rho[sl])
    assert got["mass"] == pytest.approx(ref["mass"], rel=1e-13)
    np.testing.assert_allclose(got["momentum"], ref["momentum"], rtol=1e-12, atol=1e-12)
    assert got["kinetic_energy"] == pytest.approx(ref["kinetic_energy"], rel=1e-13)
    assert got["volume"] == pytest.approx(ref["volume"], rel=1e-13)
    assert "volume" not in totals(comm, m[sl], u[sl])


def test_elastic_energy_and_plastic_work():
    # Pure shear S = (s, -s, 0) has S:S = 2 s^2 (S_zz = 0): energy V s^2 / (2 mu);
    # S = (s, s, 0) has S_zz = -2 s, S:S = 6 s^2. Plastic work V Y0 eps_p.
    s, mu, y0, rho, m = 1e8, 26e9, 3e8, 2700.0, 2.7e-5
    vol = m / rho
    S = np.array([[s, -s, 0.0], [s, s, 0.0]])
    eps = np.array([0.0, 0.25])
    out = totals(None, [m, m], np.zeros((2, 2)), [rho, rho], (S, eps, np.full(2, mu), np.full(2, y0)))
    assert out["elastic_energy"] == pytest.approx(vol * (2 * s**2 + 6 * s**2) / (4 * mu), rel=1e-14)
    assert out["plastic_work"] == pytest.approx(vol * y0 * 0.25, rel=1e-14)
    assert out["kinetic_energy"] == 0.0


@pytest.mark.slow
def test_plot_run(comm, mpi_tmp_path):
    pytest.importorskip("matplotlib")
    from sphpetsc.analysis import plot

    x, body = _scene()
    n = len(x)
    gid = np.arange(n, dtype=np.int64)
    mine = np.arange(n) % comm.size == comm.rank
    w = io.SnapshotWriter(comm, mpi_tmp_path, {"case": CASE})
    for k, t in enumerate((0.0, 2e-6, 4e-6)):
        P = np.sin(x[:, 0] * 1e3 + k) * 5e9
        w.write(k, t, {"gid": gid[mine], "x": x[mine], "body": body[mine], "mat": np.zeros(mine.sum(), np.int32), "P": P[mine]})
    with io.ProbeWriter(comm, mpi_tmp_path / "probe.csv", ["step", "time_s", "p_center_Pa"]) as pw:
        for i in range(30):
            pw.write(i, i * 1e-7, 3e10 * np.exp(-i / 5))
    paths = plot.plot_run(mpi_tmp_path, times_us=(2, 4)) if comm.rank == 0 else None
    paths = comm.bcast(paths, root=0)
    assert [p.name for p in paths] == ["frame_2us.png", "frame_4us.png", "pressure_center.png"]
    for p in paths:
        assert p.stat().st_size > 1000 and p.read_bytes()[:4] == b"\x89PNG"
    # Times the run (to 4 us) did not reach get no frame; if it reached none, its last snapshot.
    if comm.rank == 0:
        assert [p.name for p in plot.plot_run(mpi_tmp_path, times_us=(4, 6))][:-1] == ["frame_4us.png"]
        assert [p.name for p in plot.plot_run(mpi_tmp_path, times_us=(6, 8))][:-1] == ["frame_4us.png"]
        assert [p.name for p in plot.plot_run(mpi_tmp_path, times_us=(1,))][:-1] == ["frame_1us.png"]


@pytest.mark.slow
def test_plot_runs_side_by_side(comm, mpi_tmp_path):
    # Two runs of one scene at two spacings: one grid of frames (a row per run,
    # the same times) and their centre-pressure histories on one axis.
    pytest.importorskip("matplotlib")
    from sphpetsc.analysis import plot
    from sphpetsc.cli import main

    x, body = _scene()
    runs = []
    for k, scale in enumerate((1.0, 2.0)):
        run = mpi_tmp_path / f"run{k}"
        if comm.rank == 0:
            run.mkdir()
        comm.Barrier()
        n = len(x)
        mine = np.arange(n) % comm.size == comm.rank
        w = io.SnapshotWriter(comm, run, {"case": CASE})
        for i, t in enumerate((0.0, 2e-6, 4e-6)):
            w.write(i, t, {"gid": np.arange(n, dtype=np.int64)[mine], "x": scale * x[mine], "body": body[mine],
                           "mat": np.zeros(mine.sum(), np.int32), "P": np.full(mine.sum(), 1e9 * i)})
        with io.ProbeWriter(comm, run / "probe.csv", ["step", "time_s", "p_center_Pa"]) as pw:
            for i in range(200):
                pw.write(i, i * 2e-8, 3e10 * np.exp(-i / (20 * scale)))
        runs.append(run)
    if comm.rank == 0:
        paths = plot.plot_runs(runs, mpi_tmp_path / "img", times_us=(2, 4), labels=["fine", "coarse"])
        assert [p.name for p in paths] == ["compare_frames.png", "compare_pressure_center.png"]
        for p in paths:
            assert p.stat().st_size > 1000 and p.read_bytes()[:4] == b"\x89PNG"
        # The command line: several directories make the comparison; labels one per run.
        assert main(["plot", str(runs[0]), str(runs[1]), "--out", str(mpi_tmp_path / "cli"), "--times", "4"]) == 0
        assert (mpi_tmp_path / "cli" / "compare_frames.png").exists()
        # A reference value on the history (HB's at 1 us): its star is drawn, the figure differs.
        plain = (mpi_tmp_path / "cli" / "compare_pressure_center.png").read_bytes()
        assert main(["plot", str(runs[0]), str(runs[1]), "--out", str(mpi_tmp_path / "cli"), "--times", "4",
                     "--reference", "1", "18.6", "HB"]) == 0
        assert (mpi_tmp_path / "cli" / "compare_pressure_center.png").read_bytes() != plain
        with pytest.raises(SystemExit) as stop:
            main(["plot", str(runs[0]), str(runs[1]), "--labels", "only-one"])
        assert stop.value.code == 2
        with pytest.raises(SystemExit) as stop:
            main(["plot", str(runs[0]), "--out", str(mpi_tmp_path / "x")])
        assert stop.value.code == 2 and not (mpi_tmp_path / "x").exists()
    comm.Barrier()


def test_particle_order_counts_pairs_of_the_bodies_not_their_debris():
    # A 20 x 20 lattice (dx = 1) is in order: nobody closer than dx/2, the
    # closest pair 1 dx apart. Move one particle 0.3 dx from its neighbour:
    # two particles (that one and its neighbour) of 400 count, the closest
    # pair is 0.3 dx. A clumped pair of debris (a cluster of 2 < 1 % of the
    # body, far away) does not count.
    g = np.arange(20.0)
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    body = np.zeros(len(x), int)
    assert particle_order(x, body, 1.0, 2.0) == {"share_nearest_below_half_dx": 0.0,
                                                    "min_pair_distance_over_dx": 1.0}
    moved = x.copy()
    moved[0] = [0.7, 0.0]  # 0.3 from (1, 0)
    order = particle_order(moved, body, 1.0, 2.0)
    assert order["share_nearest_below_half_dx"] == pytest.approx(2 / 400)
    assert order["min_pair_distance_over_dx"] == pytest.approx(0.3)
    debris = np.vstack([x, [[100.0, 100.0], [100.1, 100.0]]])
    order = particle_order(debris, np.zeros(len(debris), int), 1.0, 2.0)
    assert order == {"share_nearest_below_half_dx": 0.0, "min_pair_distance_over_dx": 1.0}
    # The same pair as a body of its own is all of that body: it counts, for both.
    two = particle_order(debris, np.r_[body, [1, 1]], 1.0, 2.0)
    assert two["share_nearest_below_half_dx"] == pytest.approx(2 / 402)
    assert two["min_pair_distance_over_dx"] == pytest.approx(0.1)


def test_pairing_by_row_puts_each_pair_in_its_row_class():
    # A 20 x 20 lattice (dx = 1, h = 1.5) with the PPE's Dirichlet rows where
    # the kernel support is cut (the two outer layers: kernel sum 0.73 and
    # 0.975) and one close pair in the bulk, also held at P = 0 (the divergence
    # test's mistake): a full support, kernel sum above 1. Of 400 particles, 144
    # are in the outer layers, 2 are the pair and 254 projected; only the pair is
    # paired, and only it is in tension along the axis to its nearest neighbour.
    n = 20
    g = np.arange(float(n))
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    k = 10 * n + 10
    x[k, 1] += 0.9  # 0.1 from particle k + 1
    edge = (np.minimum(x[:, 0], n - 1 - x[:, 0]) < 1.5) | (np.minimum(x[:, 1], n - 1 - x[:, 1]) < 1.5)
    pressure = np.where(edge, 0.0, 1e8)
    pressure[[k, k + 1]] = 0.0
    dev = np.zeros((len(x), 3))
    dev[[k, k + 1], 1] = 1e8  # the pair in tension along its axis (y); everybody else is not
    fields = {"x": x, "h": np.full(len(x), 1.5), "rho": np.full(len(x), 1000.0), "mat": np.zeros(len(x), int),
              "body": np.zeros(len(x), int), "P": pressure, "S": dev}
    case = {"numerics": {"dx": 1.0, "h_over_dx": 1.5}, "materials": {"m": {"rho0": 1000.0}}}
    rows = pairing_by_row(fields, case)
    assert rows["share_dirichlet_cut_support"] == pytest.approx(144 / 400)
    assert rows["share_dirichlet_full_support"] == pytest.approx(2 / 400)
    assert rows["share_projected"] == pytest.approx(254 / 400)
    assert rows["close_dirichlet_full_support"] == 1.0
    assert rows["close_dirichlet_cut_support"] == rows["close_projected"] == 0.0
    assert rows["tensile_axis_paired"] == 1.0 and rows["tensile_axis_all"] == pytest.approx(2 / 400)


def test_pairing_by_strain_of_an_affinely_stretched_lattice_is_its_spacing():
    # A 30 x 30 lattice (dx = 1) stretched by lambda = 1.6 along x and 1/1.6 along y
    # (incompressible pure shear): every particle carries eps_p = (2/sqrt 3) ln 1.6 =
    # 0.543, its nearest neighbour is 1/1.6 = 0.625 dx away, the affine spacing of
    # that strain; at lambda = 2.5 (0.4 dx) every particle is paired.
    g = np.arange(30.0)
    for stretch, paired in ((1.6, 0.0), (2.5, 1.0)):
        x = np.stack(np.meshgrid(g * stretch, g / stretch, indexing="ij"), axis=-1).reshape(-1, 2)
        eps = np.full(len(x), 2.0 / np.sqrt(3.0) * np.log(stretch))
        fields = {"x": x, "eps_p": eps, "body": np.zeros(len(x), int)}
        rows = pairing_by_strain(fields, {"numerics": {"dx": 1.0, "h_over_dx": 1.5}})
        assert len(rows) == 1 and rows[0]["share"] == 1.0 and rows[0]["paired"] == paired
        assert rows[0]["nearest_median_over_dx"] == pytest.approx(1.0 / stretch)
        assert rows[0]["affine_spacing_over_dx"] == pytest.approx(1.0 / stretch)
