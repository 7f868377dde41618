"""The 3D geometry mode (numerics.geometry = "3d", docs/GEOMETRY.md): the
operators on a cubic lattice, the objectivity of the full Jaumann rate, a
planar shock along z against the material's Rankine-Hugoniot state, the
3D cases for a few steps, the same run on 1, 2 and 4 ranks, snapshots
meshio reads, restart, and the bad input of the mode.

The module is also the 4-rank job's script:

    mpirun -n 4 --oversubscribe python tests/test_three_d.py OUT.npz
"""
import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.petsc_setup import ensure_petsc_dir

ensure_petsc_dir()  # as the 4-rank job's script: before the package imports petsc4py

from sph_setup import REPO, assert_aluminium_shock, check_verney_collapse, mpi_env, ppe_options  # noqa: E402
from sphpetsc.core import operators as op  # noqa: E402
from sphpetsc.core.geometry import geometry_mode  # noqa: E402
from sphpetsc.errors import CaseError  # noqa: E402
from sphpetsc.setup.blocks import distribute, lattice_block  # noqa: E402
from sphpetsc.setup.case import case_from_dict, load_case  # noqa: E402
from sphpetsc.run.simulation import Simulation  # noqa: E402
from sphpetsc.setup.solids import turn_matrix  # noqa: E402

THREE_D = geometry_mode("3d")
DX = 1e-4  # m
#: a linear velocity field u = A x + b [1/s, m/s]
A = np.array([[3.0, -1.0, 0.5], [2.0, 0.5, -2.0], [-1.5, 1.0, 4.0]]) * 1e5
B = np.array([10.0, -20.0, 5.0])


def _block(comm, n, jitter=0.0):
    lat = lattice_block(n, DX, jitter=jitter, seed=3, mode=THREE_D)
    mgr, p = distribute(comm, lat, 0.5 * DX, THREE_D)
    p.u[:] = p.x @ A.T + B
    return mgr, p, op.PairGeometry(mgr.pairs, p.x, p.h, 3)


def test_linear_velocity_gradient_is_exact_in_the_3d_interior(comm):
    # The difference form of a linear field is A M to round-off at every
    # particle (M the moment matrix, operators.moment_matrix); in the interior
    # M is the identity up to the cubic lattice's error of the kernel at
    # h = 1.5 dx (measured 1.0101 on the diagonal), its off-diagonal zero by
    # the lattice's symmetry.
    mgr, p, g = _block(comm, 10)
    n, vol = p.n_owned, p.m / p.rho
    grad = op.velocity_gradient(g, p.u, vol)
    moment = op.moment_matrix(g, vol)
    assert np.allclose(grad, np.einsum("ik,akj->aij", A, moment), rtol=0, atol=1e-9 * np.abs(A).max())
    inner = np.all(np.abs(p.x[:n]) < (10 / 2 - 3) * DX, axis=1)  # a full support (2 h = 3 dx) inside
    assert comm.allreduce(int(inner.sum())) == 64
    assert np.abs(moment[inner] - np.eye(3)).max() < 1.2e-2
    assert np.abs(moment[inner] * (1.0 - np.eye(3))).max() < 1e-12
    assert np.abs(op.velocity_gradient(g, np.full_like(p.u, 7.0), vol)).max() == 0.0


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_corrected_gradient_is_exact_at_3d_surfaces_and_corners(comm, jitter):
    mgr, p, g = _block(comm, 7, jitter)
    vol = p.m / p.rho
    grad = op.velocity_gradient(g, p.u, vol, op.gradient_correction(g, vol))
    assert comm.allreduce(p.n_owned) == 343  # every particle: the faces, edges and the eight corners too
    assert np.allclose(grad, A, rtol=0, atol=1e-9 * np.abs(A).max())


@pytest.mark.slow
def test_jaumann_rate_keeps_a_rigidly_rotating_stress_objective(comm):
    # A pre-stressed block in rigid rotation about an oblique axis: the SPH
    # velocity gradient of u = omega x (x - c) (corrected: exact at every
    # particle) in E4 integrated by the explicit schemes' midpoint rule
    # over a quarter turn gives S = R S0 R^T (R the turn so far) to 1e-6
    # (3000 steps of 0.03 degrees: the midpoint rule's error is 2nd order,
    # measured 3.3e-6 of |S0| with 1000).
    mgr, p, g = _block(comm, 6)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    omega = 1e5  # rad/s
    spin = omega * np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    p.u[:] = p.x @ spin.T
    vol = p.m / p.rho
    grad = op.velocity_gradient(g, p.u, vol, op.gradient_correction(g, vol))
    assert np.allclose(grad, spin, rtol=0, atol=1e-9 * omega)
    s0 = np.array([[2.0, 1.0, -0.5], [1.0, -1.5, 0.3], [-0.5, 0.3, -0.5]]) * 1e8  # Pa, trace-free
    s = np.tile(THREE_D.stored(s0[None]), (p.n_owned, 1))
    mu = np.full(p.n_owned, 27.6e9)
    steps, quarter = 3000, 0.5 * math.pi / omega
    dt = quarter / steps
    for _ in range(steps):
        half = s + 0.5 * dt * THREE_D.jaumann_rate(s, grad, mu)
        s = s + dt * THREE_D.jaumann_rate(half, grad, mu)
    turn = turn_matrix(axis, 90.0)
    want = THREE_D.stored((turn @ s0 @ turn.T)[None])
    assert np.abs(s - want).max() < 1e-6 * np.abs(s0).max()
    assert np.abs(want - THREE_D.stored(s0[None])).max() > 0.5 * np.abs(s0).max()  # it did turn


def test_jaumann_rate_and_yield_norm_of_plane_flows_are_plane_strains():
    # On a plane flow (no z velocity nor z dependence) the 3D mode's E4 and
    # J2 norm (with S_zz = -(S_xx + S_yy)) are plane strain's with S_zz in the yield.
    rng = np.random.default_rng(5)
    plane = geometry_mode("plane_strain")
    s2 = rng.normal(size=(20, 3)) * 1e8
    grad2 = rng.normal(size=(20, 2, 2)) * 1e5
    s3 = np.zeros((20, 6))
    s3[:, [0, 1, 3]] = s2
    s3[:, 2] = -(s2[:, 0] + s2[:, 1])
    grad3 = np.zeros((20, 3, 3))
    grad3[:, :2, :2] = grad2
    mu = np.full(20, 27.6e9)
    rate3 = THREE_D.jaumann_rate(s3, grad3, mu)
    assert np.allclose(rate3[:, [0, 1, 3]], plane.jaumann_rate(s2, grad2, mu), rtol=1e-12, atol=1e-3)
    assert np.allclose(rate3[:, 2], -(rate3[:, 0] + rate3[:, 1]), rtol=1e-12, atol=1e-3)
    assert np.allclose(rate3[:, 4:], 0.0)
    assert np.allclose(THREE_D.j2_norm2(s3), plane.j2_norm2(s2, include_szz=True), rtol=1e-14)


def shock_case(outdir, scheme="sav1", end=1e-6, **numerics):
    """cases/planar_impact.toml along -z (aluminium on aluminium at 1 km/s,
    dx = 0.25 mm, a weak yield stress: the pressure alone carries the
    shock, the plateau and speed from ``end`` / 2 and ``end`` [s], the
    plates 10 and 5 mm thick at 1 us, in proportion to ``end``) in a 1 x 1 mm
    column of free-slip walls: uniaxial strain, no release from the sides
    (their images stand for the rest of the plates), so the column can be
    4 x 4 particles wide."""
    side, depth = 0.0005, 0.01 * end / 1e-6

    def plate(name, z0, z1, **kw):
        return {"name": name, "shape": "box", "material": "aluminium", "lower": [-side, -side, z0],
                "upper": [side, side, z1], **kw}

    walls = [{"point": [sign * side, 0.0, 0.0], "normal": [-sign, 0.0, 0.0]} for sign in (1, -1)] + \
            [{"point": [0.0, sign * side, 0.0], "normal": [0.0, -sign, 0.0]} for sign in (1, -1)]
    return case_from_dict({
        "numerics": {"geometry": "3d", "scheme": scheme, "dx": 2.5e-4, "dt": 1e-8, "t_end": end, **numerics},
        "materials": {"aluminium": {"Y0": 1e3}},
        "bodies": [plate("target", -depth, 0.0), plate("flyer", 0.0, 0.5 * depth, velocity=[0.0, 0.0, -1000.0])],
        "walls": walls,
        "measure": {"target": "target", "flyer": "flyer", "shock_times": [0.5 * end, end]},
        "output": {"directory": str(outdir), "times": [0.5 * end, end]}})


@pytest.mark.slow
def test_3d_planar_shock_along_z_has_the_rankine_hugoniot_plateau_and_speed(comm, mpi_tmp_path):
    # SAV1 with the Mie-Grueneisen EOS: the plateau and the shock speed within
    # 5 % of the material's Hugoniot state at u_p = 500 m/s (from 0.3
    # and 0.6 us: the front 3.6 mm, 9.6 h0, deep).
    metrics = Simulation(comm, shock_case(mpi_tmp_path, end=6e-7), mpi_tmp_path).run()
    assert_aluminium_shock(metrics, "3D planar shock, sav1")


@pytest.mark.slow
@pytest.mark.parametrize("relation", ["hugoniot"])
def test_3d_planar_shock_with_the_compressible_projection(comm, mpi_tmp_path, relation):
    # The PPE assembled and solved in 3D (E27 with the relation's terms, the
    # walls' images folded into the pairs): the plateau and the shock speed
    # within 5 % of the material's Hugoniot (U_s = c0 + s u_p, computed here),
    # at the 2D planar impact's times (0.5 and 1 us), where the default
    # relation's 2D figures are +2.7 % and -1.0 % (test_shock.py). The linear
    # relation misses the material by 8 % (docs/VALIDATION.md): not tested here.
    case = shock_case(mpi_tmp_path, "projection", projection="compressible", pressure_density=relation)
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        metrics = Simulation(comm, case, mpi_tmp_path).run()
    assert_aluminium_shock(metrics, f"3D planar shock, compressible projection ({relation})")


def test_shell_octant_is_the_shells_lattice_in_its_octant():
    # The octant's points are the whole shell's with x, y, z > centre (first
    # layers at dx / 2 from the three planes), an eighth of them by symmetry;
    # its radial field is u = -speed (radius / r)^2 (x - c) / r; an inner
    # radius not below the outer one is one line.
    from sphpetsc.setup.lattice import lattice

    centre, dx = [0.01, -0.02, 0.03], 4e-3

    def points(shape, inner=0.08, **radial):
        body = {"name": "s", "shape": shape, "material": "aluminium", "centre": centre, "inner_radius": inner,
                "outer_radius": 0.1, **radial}
        return lattice(case_from_dict({"numerics": {"geometry": "3d", "dx": dx, "dt": 1e-6, "t_end": 1e-5},
                                       "bodies": [body]}))

    with pytest.raises(CaseError, match=r"^bodies\.s\.inner_radius: must be below outer_radius"):
        points("shell_octant", inner=0.1)

    whole, octant = points("spherical_shell")["x"], points("shell_octant", radial={
        "centre": centre, "speed": 300.0, "radius": 0.08})
    inside = whole[np.all(whole > centre, axis=1)]
    assert len(whole) == 8 * len(inside) and np.array_equal(octant["x"], inside)
    assert np.allclose((octant["x"] - centre).min(axis=0), dx / 2, rtol=1e-9)
    d = octant["x"] - centre
    r = np.linalg.norm(d, axis=1)
    assert np.allclose(octant["u"], -300.0 * (0.08 / r[:, None]) ** 2 * d / r[:, None], rtol=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("speed, dx", [(300.0, 6e-3),
                                       # (on 1 rank: the same collapse on 2 ranks is the 300 m/s one's)
                                       pytest.param(500.0, 4.5e-3, marks=pytest.mark.skip_in_parallel)])
def test_spherical_verney_shell_octant_stops_at_the_rigid_plastic_radius(comm, mpi_tmp_path, speed, dx):
    # The Be shell (8 - 10 cm) in 3D: its octant between the mirror walls
    # x = 0, y = 0, z = 0 (free slip, the shell's flow along them), given
    # u_r = -speed (R0 / r)^2, stops where plastic work has taken its kinetic
    # energy: the inner radius there G9's to 5 %, the octant's kinetic energy
    # G7's / 8 to 2 %. Measured at 300 m/s on 1 and 2 ranks: +0.08 % at
    # dx = 6 mm (-0.06 % at 5 mm, -0.12 % at 4 mm); at 500 m/s the error grows
    # with dx (3 mm +2.7 %, 4 mm +3.5 %, 4.5 mm +3.8 %, 5 mm +4.4 %, 6 mm
    # +5.8 %). RZ's at 4 mm: +0.01 % and +3.2 %.
    check_verney_collapse(comm, mpi_tmp_path, "3d", speed, 1.0 / 8.0, dx)


@pytest.mark.parametrize("scheme", ["sav1", "sav2", "bal", "mon", "con"])
def test_3d_sphere_on_plate_runs_a_few_steps(comm, mpi_tmp_path, scheme):
    # Momentum and energy of the sphere's impact: the explicit schemes conserve
    # the momentum to round-off (symmetric pair terms, no walls) in 3D too.
    case = load_case(REPO / "cases" / "sphere_plate_steel_al_3d_coarse.toml",
                     [f"numerics.scheme={scheme}", "numerics.dx=0.002", "numerics.t_end=1e-8",
                      f"output.directory={mpi_tmp_path}"])
    sim = Simulation(comm, case, mpi_tmp_path)
    before = sim.energies()
    for _ in range(5):
        sim.advance(case.numerics.dt)
    after = sim.energies()
    assert after["mass"] == pytest.approx(before["mass"], rel=1e-14)
    assert np.allclose(after["momentum"], before["momentum"], rtol=1e-9, atol=1e-9 * abs(before["momentum"][2]))
    assert len(before["momentum"]) == 3 and sim.particles.S.shape[1] == 6


@pytest.mark.slow
@pytest.mark.parametrize("numerics", [{"dt": 2.5e-10}, {"projection": "compressible", "pressure_density": "hugoniot"},
                                      {"dt": 2.5e-10, "free_surface_condition": "extrapolated",
                                       "surface_pressure": "traction_free", "gradient_correction": True}])
def test_3d_projection_runs_a_few_steps(comm, mpi_tmp_path, numerics):
    # The PPE assembled and solved in 3D (the incompressible and the
    # compressible projection, the extrapolated surface rows of E32 with the
    # 3D half-space's depth) on the planar impact's column, 3 steps (the
    # incompressible one at the Howell-Ball case's 0.25 ns: at 10 ns its CG
    # diverges in the second step): the solver iterates, the flyer's momentum
    # goes into the target.
    case = shock_case(mpi_tmp_path, "projection", end=2e-7, **numerics)
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        sim = Simulation(comm, case, mpi_tmp_path)
        for _ in range(3):
            info = sim.advance(case.numerics.dt)
    assert info.ppe_iterations > 0 and case.numerics.free_surface_threshold == pytest.approx(2.9)
    n = sim.particles.n_owned
    target = sim.particles.body[:n] == 0
    pushed = comm.allreduce(float(np.sum(sim.particles.m[:n][target] * sim.particles.u[:n, 2][target])))
    assert pushed < 0.0  # the target moves with the flyer, along -z


@pytest.mark.parametrize("mode, n", [("plane_strain", 16), ("3d", 10)])
def test_free_surface_default_holds_two_outer_layers(mode, n):
    # div r of a flat lattice face's layers (docs/GEOMETRY.md: 1.23, 1.80 and
    # the bulk 2.01 in 2D; 1.99, 2.81, 3.03 in 3D): the default threshold
    # dim - 0.1 lies between the second layer and the third.
    geometry = geometry_mode(mode)
    lat = lattice_block(n, DX, mode=geometry)
    mgr, p = distribute(MPI.COMM_SELF, lat, 0.5 * DX, geometry)
    g = op.PairGeometry(mgr.pairs, p.x, p.h, geometry.dim)
    divr = op.position_divergence(g, p.m / p.rho)
    half = (n - 1) / 2 * DX
    layer = np.round((half - np.abs(p.x[:, 0])) / DX).astype(int)
    middle = np.all(np.abs(p.x[:, 1:]) < half - 3 * DX, axis=1)
    depth = [float(divr[middle & (layer == k)].mean()) for k in range(3)]
    assert depth[0] < depth[1] < geometry.dim - 0.1 < depth[2]
    assert depth[1] == pytest.approx(geometry.dim - 0.2, abs=0.02)


@pytest.mark.slow
def test_surface_depth_of_the_3d_kernel():
    # The 3D kernel's integral over the half-space z < q h (a direct sum over
    # a grid of the ball) against kernel.surface_depth's ring integral.
    from sphpetsc.core.kernel import CubicSpline

    k = CubicSpline()
    g = np.linspace(-2.0, 2.0, 61)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    w = k.w(np.sqrt(x * x + y * y + z * z), 1.0, 3) * (g[1] - g[0]) ** 3
    for q in (0.2, 0.5, 1.0, 1.5):
        gamma = float(w[z < q].sum() + 0.5 * w[np.isclose(z, q)].sum())  # the material below a surface q h above
        assert k.surface_depth(np.array([gamma]), 3)[0] == pytest.approx(q, abs=0.03)
    assert k.surface_depth(np.array([0.5]), 3)[0] == pytest.approx(0.0, abs=1e-3)


def test_bad_input_of_the_3d_mode_is_one_line():
    def bad(**change):
        raw = {"numerics": {"geometry": "3d", "dx": 1e-3, "dt": 1e-9, "t_end": 1e-8},
               "bodies": [{"name": "b", "shape": "sphere", "material": "steel", "centre": [0, 0, 0],
                           "radius": 0.005}]}
        for key, value in change.items():
            section, _, name = key.partition("__")
            if not name:
                raw[section] = value
                continue
            target = raw["bodies"][0] if section == "body" else raw.setdefault(section, {})
            target[name] = value
        with pytest.raises(CaseError) as e:
            case_from_dict(raw)
        assert "\n" not in str(e.value)
        return str(e.value)

    assert bad(body__shape="disk").startswith("bodies.b.shape: 'disk' is a 2D shape, this is a 3D case")
    assert bad(body__radius=-1.0).startswith("bodies.b.radius: must be > 0")
    assert bad(body__velocity=[1.0, 2.0]).startswith("bodies.b.velocity: expected 3 numbers for a 3D case")
    assert bad(numerics__dim=2).startswith("numerics.dim: must be 3 for geometry = '3d'")
    assert bad(numerics__gravity=[0.0, -9.8]).startswith("numerics.gravity: expected 3 numbers for a 3D case")
    assert bad(walls=[{"point": [0, 0, -0.01], "normal": [0, 0, 0]}]).startswith("walls[0].normal: must not be zero")
    assert bad(walls=[{"point": [0, 0], "normal": [0, 1]}]).startswith("walls[0].point: expected 3 numbers")
    assert bad(body__rotation=30.0).startswith("bodies.b.rotation: a 2D setting, this is a 3D case")
    assert bad(body__radial={"centre": [0.0, 0.0], "speed": 1.0, "radius": 0.01}).startswith(
        "bodies.b.radial.centre: expected 3 numbers for a 3D case")
    assert bad(body__shape="cylinder", body__axis=[0, 0, 0], body__length=0.01).startswith(
        "bodies.b.axis: must not be zero")


#: the fields compared between rank counts, and the steps of that run
COMPARED, STEPS = ("x", "u", "P", "S", "rho", "e"), 20


def sphere_on_plate(comm, outdir, steps=STEPS, **numerics):
    """``steps`` steps of the coarse 3D sphere on a plate (cases/sphere_plate_steel_al_3d_coarse.toml)
    on ``comm``: its whole fields, sorted by gid, on every rank. Collective."""
    from sphpetsc.io.snapshots import gather_fields

    overrides = [f"numerics.{k}={v}" for k, v in numerics.items()]
    if comm.rank == 0:
        Path(outdir).mkdir(parents=True, exist_ok=True)
    comm.barrier()
    case = load_case(REPO / "cases" / "sphere_plate_steel_al_3d_coarse.toml",
                     [f"numerics.t_end={steps * 2e-9}", f"output.directory={outdir}", *overrides])
    sim = Simulation(comm, case, outdir)
    for _ in range(steps):
        sim.advance(case.numerics.dt)
    return comm.bcast(gather_fields(comm, sim.fields()), root=0)


@pytest.mark.slow
def test_a_3d_frame_shows_the_cut_through_the_impact_axis(comm, mpi_tmp_path):
    # The coarse sphere on the plate (dx = 2 mm), 3 steps: a frame's two panels
    # draw the particles within dx of y = 0 (the plane through the sphere's
    # centre, the measure's projectile, holding its velocity along -z), each at
    # its (x, z), and no other; `sphpetsc plot` writes the frame.
    from sphpetsc.analysis import plot
    from sphpetsc.cli import main
    from sphpetsc.io.snapshots import list_snapshots, read_snapshot

    dx = 0.002
    case = load_case(REPO / "cases" / "sphere_plate_steel_al_3d_coarse.toml",
                     [f"numerics.dx={dx}", "numerics.t_end=6e-9", "output.every=0", "output.times=[6e-9]",
                      f"output.directory={mpi_tmp_path}"])
    Simulation(comm, case, mpi_tmp_path).run()
    if comm.rank == 0:
        snap = list_snapshots(mpi_tmp_path)[-1]
        _, fields, _ = read_snapshot(snap)
        x = fields["x"]
        cut = np.abs(x[:, 1] - 0.0) < dx
        want = x[cut][:, [0, 2]] * 1e3
        fig, _ = plot.frame_figure(snap)
        assert 0 < cut.sum() < len(x) / 4
        for ax in fig.axes[:2]:
            drawn = np.asarray(ax.collections[0].get_offsets())
            assert drawn.shape == want.shape
            assert np.array_equal(drawn[np.lexsort(drawn.T)], want[np.lexsort(want.T)])
            assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (mm)", "z (mm)")
        assert main(["plot", str(mpi_tmp_path), "--times", "0.006"]) == 0
        assert (mpi_tmp_path / "frame_0.006us.png").stat().st_size > 1000


def _largest_differences(got: dict, one: dict) -> dict:
    assert np.array_equal(got["gid"], one["gid"])
    return {k: float(np.abs(got[k] - one[k]).max() / np.abs(one[k]).max()) for k in COMPARED}


def test_3d_run_is_the_same_on_one_and_all_ranks(comm, mpi_tmp_path):
    if comm.size == 1:
        pytest.skip("compares all ranks with one: the same run on one process (run under mpirun -n 2)")
    every = sphere_on_plate(comm, mpi_tmp_path / "all", steps=5, dx=0.002, gradient_correction="true")
    one = sphere_on_plate(MPI.COMM_SELF, mpi_tmp_path / f"one_{comm.rank}", steps=5, dx=0.002,
                          gradient_correction="true")
    assert all(rel <= 1e-9 for rel in _largest_differences(every, one).values())


def main(argv: list[str]) -> int:
    """The 4-rank job: the sphere on the plate, its fields written to OUT.npz on rank 0."""
    comm = MPI.COMM_WORLD
    workdir = comm.bcast(tempfile.mkdtemp(prefix="three_d_") if comm.rank == 0 else None)
    fields = sphere_on_plate(comm, Path(workdir))
    if comm.rank == 0:
        np.savez(argv[0], size=comm.size, **{k: fields[k] for k in ("gid", *COMPARED)})
        shutil.rmtree(workdir, ignore_errors=True)
    return 0


@pytest.mark.slow
@pytest.mark.skip_in_parallel  # the test launches its own mpirun
def test_3d_four_ranks_agree_with_one_rank_particle_by_particle(tmp_path):
    # The coarse sphere on the plate, 20 steps of SAV1 on 4 oversubscribed
    # ranks (the bisection cuts the plate in four columns of the impact
    # axis, ghosts and migration in 3D) against 1: every field to 1e-9.
    out = tmp_path / "four.npz"
    cmd = [shutil.which("mpirun"), "-n", "4", "--oversubscribe", sys.executable, __file__, str(out)]
    proc = subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = np.load(out)
    assert int(got["size"]) == 4
    worst = _largest_differences(got, sphere_on_plate(MPI.COMM_SELF, tmp_path / "one"))
    print(f"3D, 4 ranks vs 1: largest difference / largest value {worst}")
    assert all(rel <= 1e-9 for rel in worst.values()), worst


@pytest.mark.slow
def test_3d_snapshots_open_in_meshio_and_restart_bitwise(comm, mpi_tmp_path):
    # The XDMF index of a 3D run (XYZ geometry, 3-component vectors, S's six
    # components) read by meshio; a run restarted from its first checkpoint
    # ends where the uninterrupted one does, bitwise.
    from sphpetsc.io.snapshots import gather_fields

    def run(name, restart=None):
        if comm.rank == 0:
            (mpi_tmp_path / name).mkdir()
        comm.barrier()
        case = load_case(REPO / "cases" / "sphere_plate_steel_al_3d_coarse.toml",
                         ["numerics.dx=0.002", "numerics.t_end=8e-9", f"output.directory={mpi_tmp_path / name}",
                          "output.every=4e-9", "output.checkpoint_every=2"])
        sim = Simulation(comm, case, mpi_tmp_path / name, restart=restart)
        sim.run()
        return comm.bcast(gather_fields(comm, sim.fields()), root=0)

    whole = run("a")
    if comm.rank == 0:
        meshio = pytest.importorskip("meshio")
        with meshio.xdmf.TimeSeriesReader(str(mpi_tmp_path / "a" / "particles.xdmf")) as reader:
            points, _ = reader.read_points_cells()
            _, data, _ = reader.read_data(reader.num_steps - 1)
        assert points.shape[1] == 3 and reader.num_steps == 3
        assert data["u"].shape == (len(points), 3)
        assert {"Sxx", "Syy", "Szz", "Sxy", "Syz", "Szx"} <= set(data)
    first = comm.bcast(str(sorted((mpi_tmp_path / "a").glob("checkpoint_*.h5"))[0]) if comm.rank == 0 else None)
    again = run("b", Path(first))
    assert whole["S"].shape[1] == 6 and all(np.array_equal(whole[k], again[k]) for k in COMPARED)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))


def _box_meshes(tmp_path):
    """A 10 x 6 x 4 mm box as two hexahedra and as the Delaunay tetrahedra of
    the same 12 nodes, written as .vtu files (meshio)."""
    meshio = pytest.importorskip("meshio")
    from scipy.spatial import Delaunay

    x, y, z = np.meshgrid([0.0, 5.0, 10.0], [0.0, 6.0], [0.0, 4.0], indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)  # mm; node (i, j, k) is 4 i + 2 j + k

    def node(i, j, k):
        return 4 * i + 2 * j + k

    hexa = [[node(i, 0, 0), node(i + 1, 0, 0), node(i + 1, 1, 0), node(i, 1, 0),
             node(i, 0, 1), node(i + 1, 0, 1), node(i + 1, 1, 1), node(i, 1, 1)] for i in range(2)]
    paths = {"hexahedron": tmp_path / "box_hex.vtu", "tetra": tmp_path / "box_tet.vtu"}
    meshio.write(paths["hexahedron"], meshio.Mesh(nodes, [("hexahedron", np.array(hexa))]))
    meshio.write(paths["tetra"], meshio.Mesh(nodes, [("tetra", Delaunay(nodes).simplices)]))
    return paths


def _case(bodies, geometry="3d"):
    return case_from_dict({"numerics": {"geometry": geometry, "dx": 1e-3, "dt": 1e-9, "t_end": 1e-8},
                           "bodies": bodies})


def test_a_3d_mesh_body_is_the_cubic_lattice_inside_it(tmp_path):
    # Either mesh of the box, in mm (scale 1e-3): the points of the box's own
    # lattice, 10 x 6 x 4, and its volume.
    from sphpetsc.setup.lattice import lattice

    box = lattice(_case([{"name": "b", "shape": "box", "material": "steel", "lower": [0, 0, 0],
                          "upper": [0.01, 0.006, 0.004]}]))["x"]
    assert len(box) == 240
    for kind, path in _box_meshes(tmp_path).items():
        case = _case([{"name": "b", "shape": "mesh", "material": "steel", "file": str(path), "scale": 1e-3}])
        assert case.bodies[0].geometry.volume == pytest.approx(240e-9, rel=1e-12), kind
        assert np.allclose(lattice(case)["x"], box, rtol=0, atol=1e-15), kind
        shifted = _case([{"name": "b", "shape": "mesh", "material": "steel", "file": str(path), "scale": 1e-3,
                          "offset": [0.0, 0.0, 0.002]}])
        assert np.allclose(lattice(shifted)["x"], box + [0.0, 0.0, 0.002], rtol=0, atol=1e-15), kind


def test_a_mesh_of_the_wrong_dimension_is_one_line(tmp_path):
    meshio = pytest.importorskip("meshio")
    flat = tmp_path / "square.vtu"
    meshio.write(flat, meshio.Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * 0.01,
                                   [("quad", np.array([[0, 1, 2, 3]]))]))
    solid = _box_meshes(tmp_path)["tetra"]
    for path, geometry, says in [(solid, "plane_strain", "is a 3D mesh, this is a 2D case"),
                                 (flat, "3d", "is a 2D mesh, this is a 3D case")]:
        with pytest.raises(CaseError) as e:
            _case([{"name": "b", "shape": "mesh", "material": "steel", "file": str(path)}], geometry)
        assert str(e.value).startswith(f"bodies.b.file: {says}") and "\n" not in str(e.value)
    with pytest.raises(CaseError, match=r"^bodies\.b\.offset: expected 3 numbers for a 3D mesh"):
        _case([{"name": "b", "shape": "mesh", "material": "steel", "file": str(solid), "offset": [1.0, 2.0]}])
