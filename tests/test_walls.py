"""Rigid walls (sphpetsc.core.walls) on 1 and 2 ranks: a wall is the mirror plane
of a symmetric collision, keeps the momentum along it and is never crossed,
and a block resting on a floor in a tank carries its weight hydrostatically."""
import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.setup.case import case_from_dict
from sphpetsc.errors import CaseError
from sphpetsc.run.simulation import Simulation
from sphpetsc.core.walls import Wall, reflect_fields
from sphpetsc.analysis.clusters import body_pieces, cluster_labels

from test_physics import _gathered, ppe_options

DX = 5e-4
#: a soft elastic solid: slow waves, so that a bounce takes a hundred steps
SOFT = {"rho0": 1000.0, "mu": 1e7, "Y0": 1e12, "c0": 300.0, "s": 1.0, "gamma0": 1.0}
FLOOR = {"point": [0.0, 0.0], "normal": [0.0, 1.0]}


def soft_disk(name, centre, velocity):
    return {"name": name, "shape": "disk", "material": "soft", "centre": list(centre), "radius": 5e-3,
            "velocity": list(velocity)}


def simulation(comm, outdir, bodies, walls=(), dt=1e-6, **numerics):
    case = case_from_dict({"numerics": {"dx": DX, "dt": dt, "t_end": 1.0, **numerics},
                           "materials": {"soft": SOFT}, "bodies": bodies, "walls": list(walls),
                           "output": {"directory": str(outdir)}})
    return Simulation(comm, case, outdir)


def test_reflections_are_involutions_and_keep_invariants():
    wall = Wall(point=(0.3, -0.2), normal=(0.6, 0.8))
    rng = np.random.default_rng(3)
    x, v, s, a = rng.normal(size=(5, 2)), rng.normal(size=(5, 2)), rng.normal(size=(5, 3)), rng.normal(size=(5, 4))
    xr = reflect_fields(x, wall, position=True)
    assert np.allclose(wall.distance(xr), -wall.distance(x))
    assert np.allclose((xr + x) / 2 - np.asarray(wall.point), ((xr + x) / 2 - wall.point) @ (np.eye(2) - np.outer(
        wall.normal, wall.normal)))  # the midpoint lies on the line
    for f in (v, s, a):
        assert np.allclose(reflect_fields(reflect_fields(f, wall), wall), f)
    vr = reflect_fields(v, wall)
    assert np.allclose(vr @ wall.normal, -(v @ wall.normal))  # the normal component flips
    sr = reflect_fields(s, wall)
    assert np.allclose(sr[:, 0] + sr[:, 1], s[:, 0] + s[:, 1])  # trace and
    assert np.allclose(sr[:, 0] * sr[:, 1] - sr[:, 2] ** 2, s[:, 0] * s[:, 1] - s[:, 2] ** 2)  # determinant kept
    assert np.array_equal(reflect_fields(np.arange(5.0), wall), np.arange(5.0))


@pytest.mark.parametrize("scheme", ["projection", "sav1", "con"])
@pytest.mark.slow
def test_a_wall_is_the_mirror_plane_of_a_symmetric_collision(comm, mpi_tmp_path, scheme):
    """A disk hitting a floor obliquely moves exactly as one of two disks
    colliding head-on in mirror image, while no particle of the pair has
    reached the plane between them (later the wall reflects such a particle,
    while in the pair it passes into the other disk); the wall keeps the
    momentum along it to round-off."""
    disk, mirror = soft_disk("d", (0.0, 5.5e-3), (5.0, -20.0)), soft_disk("m", (0.0, -5.5e-3), (5.0, 20.0))
    with ppe_options([("ppe_ksp_rtol", "1e-12")]):
        wall = simulation(comm, mpi_tmp_path / "wall", [disk], [FLOOR], scheme=scheme)
        pair = simulation(comm, mpi_tmp_path / "pair", [disk, mirror], scheme=scheme)
        n0 = wall.manager.n_global
        p, n = wall.particles, wall.particles.n_owned
        px0 = comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 0])))
        while wall.t < 3e-5:  # 0.5 mm closer, through the first contact
            wall.advance(wall.next_dt())
            pair.advance(pair.next_dt())
    # E37's steps agree to round-off: on 2 ranks the two runs' decompositions
    # sum in other orders (a step 1 ulp apart from step 48 on, measured)
    assert wall.t == pytest.approx(pair.t, rel=1e-14)
    a, b = _gathered(comm, wall), _gathered(comm, pair)
    upper = b["gid"] < n0  # the first disk's particles: the same ids in both runs
    assert np.array_equal(a["gid"], b["gid"][upper])
    assert 0.0 < b["x"][upper][:, 1].min() < DX  # from 1.46 dx to within a spacing of the plane, not beyond
    assert np.abs(b["P"]).max() > 1e5  # in contact: a pressure of some bar
    for name in ("x", "u", "P", "S", "rho"):
        scale = np.abs(b[name]).max()
        assert np.abs(a[name] - b[name][upper]).max() <= 1e-9 * scale, name
    p, n = wall.particles, wall.particles.n_owned
    px = comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 0])))
    assert abs(px - px0) <= 1e-12 * abs(px0)


@pytest.mark.parametrize("scheme", ["projection", "sav1"])
@pytest.mark.slow
@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="compares all ranks with one: the same run on one "
                    "process (run under mpirun -n 2)")
def test_a_wall_run_is_the_same_on_one_and_all_ranks(comm, mpi_tmp_path, scheme):
    """The images of ghosts and double images in a corner of two walls: the
    rank count changes only the order of the sums (and the PPE's solve, to its
    tolerance)."""
    bodies = [soft_disk("d", (5.5e-3, 5.5e-3), (-10.0, -20.0))]
    walls = [FLOOR, {"point": [0.0, 0.0], "normal": [1.0, 0.0]}]
    with ppe_options([("ppe_ksp_rtol", "1e-12")]):
        par = simulation(comm, mpi_tmp_path / "par", bodies, walls, scheme=scheme)
        ser = simulation(MPI.COMM_SELF, mpi_tmp_path / f"ser{comm.rank}", bodies, walls, scheme=scheme)
        while par.t < 3e-5:
            par.advance(par.next_dt())
            ser.advance(ser.next_dt())
    a, b = _gathered(comm, par), _gathered(MPI.COMM_SELF, ser)
    assert np.array_equal(a["gid"], b["gid"]) and np.abs(b["P"]).max() > 1e5
    for name in ("x", "u", "P", "S", "rho"):
        assert np.abs(a[name] - b[name]).max() <= 1e-9 * np.abs(b[name]).max(), name


@pytest.mark.skip_in_parallel  # (the suite's time; walls on 2 ranks: test_a_wall_run_is_the_same_on_one_and_all_ranks)
@pytest.mark.parametrize("scheme, dt", [("sav1", 1e-6), ("projection", 5e-7)])
@pytest.mark.slow
def test_a_disk_bounces_off_a_wall_in_one_piece(comm, mpi_tmp_path, scheme, dt):
    """Through the whole contact: the disk leaves the wall upward at most at
    its impact speed, the momentum along the wall kept to round-off, every
    particle in front of the wall, the energy never above E0: kept to 1e-3
    by SAV1; the incompressible projection takes the normal velocity out of
    the contact (E/E0 0.73 at the end, measured); and in one piece: at the
    end every particle of the disk is in one cluster linked closer than 2 h0
    (sphpetsc.analysis.clusters.body_pieces), no debris."""
    sim = simulation(comm, mpi_tmp_path, [soft_disk("d", (0.0, 5.5e-3), (5.0, -10.0))], [FLOOR], dt=dt,
                     scheme=scheme)
    p, n = sim.particles, sim.particles.n_owned
    px0, e0 = comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 0]))), sim.total_energy()
    mass = comm.allreduce(float(p.m[:n].sum()))
    lowest, highest_energy = np.inf, e0
    while sim.t < 1.4e-4:
        sim.advance(sim.next_dt())
        p, n = sim.particles, sim.particles.n_owned
        lowest = min(lowest, comm.allreduce(float(p.x[:n, 1].min(initial=np.inf)), op=MPI.MIN))
        highest_energy = max(highest_energy, sim.total_energy())
    py = comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 1])))
    px = comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 0])))
    assert 0.3 * 10.0 < py / mass <= 10.0  # rebounding
    assert abs(px - px0) <= 1e-12 * abs(px0)
    assert highest_energy <= e0 * (1 + 1e-3)
    if scheme == "sav1":
        assert sim.total_energy() == pytest.approx(e0, rel=1e-3)
    assert lowest > 0.0
    f = _gathered(comm, sim)
    link = 2.0 * sim.case.numerics.h_over_dx * DX
    counted, pieces = body_pieces(f["x"], f["body"], link)
    assert pieces == {0: 1}  # one piece
    assert np.all(counted)  # holding every particle of the disk
    assert np.all(cluster_labels(f["x"], link) == 0)  # (no stray below ORDER_MIN_CLUSTER either)


@pytest.mark.slow
def test_a_block_in_a_tank_carries_its_weight_hydrostatically(comm, mpi_tmp_path):
    """An aluminium block filling a tank (floor and two side walls) under
    gravity: confined and incompressible, it cannot deform, so its vertical
    stress -sigma_yy = P - S_yy is the weight above, rho g (H - y): its slope
    within 5 % of rho g; it stays on the floor and at rest (the free surface's
    row, which the elastic stress alone holds, moves most: 3 % of the free
    fall's speed)."""
    width, height, dx, g = 0.02, 0.01, 1e-3, 1e4
    walls = [FLOOR, {"point": [0.0, 0.0], "normal": [1.0, 0.0]}, {"point": [width, 0.0], "normal": [-1.0, 0.0]}]
    case = case_from_dict({"numerics": {"dx": dx, "dt": 5e-8, "t_end": 1.0, "gravity": [0.0, -g]},
                           "bodies": [{"name": "block", "shape": "rectangle", "material": "aluminium",
                                       "lower": [0.0, 0.0], "upper": [width, height]}],
                           "walls": walls, "output": {"directory": str(mpi_tmp_path)}})
    sim = Simulation(comm, case, mpi_tmp_path)
    for _ in range(200):
        sim.advance(5e-8)
    f = _gathered(comm, sim)
    y, sigma_yy = f["x"][:, 1], -f["P"] + f["S"][:, 1]
    below = y < 8 * dx  # below the two rows the free surface's condition holds at P = 0
    slope = np.polyfit(y[below], sigma_yy[below], 1)[0]
    assert slope == pytest.approx(2785.0 * g, rel=0.05)
    assert y.min() >= 0.5 * dx * (1 - 1e-3)  # on the floor: the first row stays at dx/2
    assert np.abs(f["u"]).max() < 0.05 * g * sim.t
    assert np.abs(f["u"][below]).max() < 0.01 * g * sim.t  # below the surface rows: 0.4 %


@pytest.mark.parametrize("wall, says", [
    ({"point": [0.0, 0.0], "normal": [0.0, 0.0]}, r"^walls\[0\]\.normal: must not be zero"),
    ({"point": [0.0, 0.004], "normal": [0.0, 1.0]}, r"^bodies\.d: lies behind walls\[0\]"),
    ({"point": [0.0, -1.0], "normal": [0.0, 1.0]}, r"^walls\[0\]\.point: .* outside the domain"),
    ({"point": [0.0, 0.0], "normal": [0.0, 1.0], "friction": 0.3}, r"^walls\[0\]\.friction: unknown key"),
    ({"normal": [0.0, 1.0]}, r"^walls\[0\]\.point: required"),
])
def test_bad_walls_name_the_field(wall, says):
    with pytest.raises(CaseError, match=says) as e:
        case_from_dict({"numerics": {"dx": DX, "dt": 1e-6, "t_end": 1e-5}, "materials": {"soft": SOFT},
                        "bodies": [soft_disk("d", (0.0, 5.5e-3), (0.0, -1.0))], "walls": [wall],
                        "domain": {"lower": [-0.02, -0.02], "upper": [0.02, 0.02]}})
    assert "\n" not in str(e.value)


def test_walls_round_trip_and_widen_the_default_domain():
    case = case_from_dict({"numerics": {"dx": DX, "dt": 1e-6, "t_end": 1e-5}, "materials": {"soft": SOFT},
                           "bodies": [soft_disk("d", (0.0, 5.5e-3), (0.0, -1.0))],
                           "walls": [{"point": [0.0, -0.05], "normal": [0.0, 3.0]}]})
    assert case.walls[0].normal == (0.0, 1.0)  # normalised
    assert case.domain.lower[1] < -0.05  # the wall's point is inside the default domain
    assert case_from_dict(case.to_dict()) == case
