"""The axisymmetric (r, z) mode (sphpetsc/core/geometry/axisymmetric.py,
docs/GEOMETRY.md G1-G6): its stress kinematics, the velocity field's
divergence with the hoop rate at every particle (the rows by the axis
included), bodies across the axis and the projection refused, the planar
shock along z against Rankine-Hugoniot and the spherical Verney collapse
against its rigid-plastic closed form."""
import math

import numpy as np
import pytest

from sph_setup import load_driver
from sphpetsc.core import operators as op
from sphpetsc.core.geometry import geometry_mode
from sphpetsc.errors import CaseError
from sphpetsc.run.simulation import Simulation
from sphpetsc.setup.case import case_from_dict

RZ = geometry_mode("axisymmetric")
DX = 5e-4


def _case(outdir, bodies, scheme="sav1", **numerics):
    return case_from_dict({"numerics": {"geometry": "axisymmetric", "scheme": scheme, "dx": DX, "dt": 1e-9,
                                        "t_end": 1e-6, **numerics},
                           "bodies": bodies, "output": {"directory": str(outdir)}})


ROD = {"name": "rod", "shape": "rectangle", "material": "aluminium", "lower": [0.0, 0.0], "upper": [0.006, 0.008]}


def test_hoop_kinematics_of_a_uniform_expansion():
    # u_r = a r, u_z = b z: eps_tt = a, the deviatoric rates 2 mu (eps - tr/3),
    # trace-free; the J2 norm counts S_tt; the axis mirror keeps S_tt, flips S_rz.
    a, b, mu = 1e3, -5e2, 2.6e10
    grad = np.array([[[a, 0.0], [0.0, b]]])
    full = RZ.kinematic_gradient(grad, np.array([[2e-3, 0.0]]), np.array([[a * 2e-3, 0.0]]), np.array([1e-3]))
    assert full[0, 2, 2] == pytest.approx(a, rel=1e-15) and np.trace(full[0]) == pytest.approx(2 * a + b)
    rate = RZ.jaumann_rate(np.zeros((1, 4)), full, np.array([mu]))[0]
    third = (2 * a + b) / 3
    assert rate == pytest.approx(2 * mu * np.array([a - third, b - third, 0.0, a - third]), rel=1e-14)
    assert abs(rate[0] + rate[1] + rate[3]) < 1e-6 * abs(rate[0])
    s = np.array([[1.0, 2.0, 3.0, -3.0]])
    assert RZ.j2_norm2(s)[0] == 1 + 4 + 9 + 2 * 9
    assert np.array_equal(RZ.reflect_stress(s, np.diag([-1.0, 1.0])), [[1.0, 2.0, -3.0, -3.0]])


@pytest.mark.parametrize("correct", [False, True])
def test_divergence_of_a_uniform_expansion_at_every_particle(comm, mpi_tmp_path, correct):
    # div u = du_r/dr + u_r/r + du_z/dz = 2a + b: the stress step's gradient
    # with the hoop rate, and the continuity rate -rho (div u + u_r/r) (G1):
    # with the gradient correction 2a + b at every particle; without it the
    # difference form's A M (M the moment matrix, I to the lattice's 0.7 % where
    # the support is full: the rows by the axis, mirrored, too) plus the exact a.
    a, b = 1e3, -5e2
    sim = Simulation(comm, _case(mpi_tmp_path, [ROD], gradient_correction=correct), mpi_tmp_path)
    p, scheme = sim.particles, sim.scheme
    n = p.n_owned
    p.u[:n] = np.column_stack([a * p.x[:n, 0], b * p.x[:n, 1]])
    sim.manager.update_ghosts(p, ["u"])
    q = RZ.planar(p)
    g = op.PairGeometry(sim.manager.pairs, q.x, q.h)
    _, _, grad_u = scheme.update_stress(q, g, q.u, q.m / q.rho, 0.0)
    div = np.trace(grad_u, axis1=1, axis2=2)
    _, drho, _, _ = scheme.rates(p, 0.0, None)
    x = p.x[:n]
    reach = 2.0 * p.h[:n]
    interior = (x[:, 0] < 0.006 - reach) & (x[:, 1] > reach) & (x[:, 1] < 0.008 - reach)
    by_axis = x[:, 0] < DX
    total = comm.allreduce(int(np.sum(interior & by_axis)))
    assert total == 16 - 2 * 3  # the first row's particles away from the z faces
    if correct:
        assert np.allclose(div, 2 * a + b, rtol=1e-12)
    else:  # the difference form of u = A x is A M (M the lattice's moment, 1.0067 I at h = 1.5 dx)
        moment = op.moment_matrix(g, q.m / q.rho)
        assert np.allclose(moment[interior], np.eye(2), atol=0.01)
        assert np.allclose(div, a * moment[:, 0, 0] + b * moment[:, 1, 1] + a, rtol=1e-12)
    # the continuity's divergence is E14's (uncorrected): A M's trace and the hoop rate
    moment = op.moment_matrix(g, q.m / q.rho)
    assert np.allclose(-drho / p.rho[:n], a * moment[:, 0, 0] + b * moment[:, 1, 1] + a, rtol=1e-12)


@pytest.mark.parametrize("body, says", [
    (dict(ROD, lower=[-0.001, 0.0]), r"^bodies\.rod: crosses the axis r = 0"),
    ({"name": "ball", "shape": "disk", "material": "aluminium", "centre": [0.0, 0.0], "radius": 0.005},
     r"^bodies\.ball: crosses the axis r = 0 .*half_disk"),
    (dict(ROD, radial={"centre": [0.001, 0.0], "speed": 1.0, "radius": 0.001}),
     r"^bodies\.rod\.radial\.centre: must be on the axis"),
])
def test_a_body_across_the_axis_or_off_centre_is_refused(tmp_path, body, says):
    with pytest.raises(CaseError, match=says):
        _case(tmp_path, [body])


def test_the_projection_is_refused(tmp_path):
    with pytest.raises(CaseError, match=r"^numerics\.scheme: the projection's PPE is not available with geometry"):
        _case(tmp_path, [ROD], scheme="projection")


def test_a_sphere_is_a_half_disk_on_the_axis(tmp_path):
    ball = {"name": "ball", "shape": "half_disk", "material": "aluminium", "centre": [0.0, 0.0], "radius": 0.005}
    case = _case(tmp_path, [ball])
    from sphpetsc.setup import lattice

    lat = lattice.lattice(case)
    r = lat["x"][:, 0]
    assert r.min() == pytest.approx(0.5 * DX) and np.all(np.hypot(*lat["x"].T) < 0.005)
    # mass per radian rho0 r dx^2: the rings' 2 pi sum is the sphere's mass to the lattice's error
    rho0 = case.materials[0].rho0
    assert np.allclose(lat["m"], rho0 * r * DX * DX, rtol=1e-15)
    assert 2 * math.pi * lat["m"].sum() == pytest.approx(rho0 * 4 / 3 * math.pi * 0.005 ** 3, rel=0.02)


@pytest.mark.skip_in_parallel  # (serial: a run's 1 and 2 ranks agree, test_physics)
@pytest.mark.slow
def test_planar_shock_along_z_is_rankine_hugoniots(comm, mpi_tmp_path):
    # cases/planar_impact.toml in (r, z): plates r in [0, 12 mm] hit along z at
    # 1 km/s (strength 1 kPa); on the axis the explicit scheme's shock is the
    # Hugoniot's, 8.35 GPa and 5997 m/s (aluminium on aluminium, u_p = 500 m/s).
    from sph_setup import REPO
    from sphpetsc.analysis.shock import measure_shock_run
    from sphpetsc.setup.case import load_case

    case = load_case(REPO / "cases" / "planar_impact.toml", [
        "numerics.geometry=axisymmetric", "numerics.scheme=sav1", "numerics.projection=incompressible",
        "bodies.target.lower=[0.0, -0.010]", "bodies.flyer.lower=[0.0, 0.0]", f"output.directory={mpi_tmp_path}"])
    Simulation(comm, case, mpi_tmp_path).run()
    m = measure_shock_run(mpi_tmp_path)
    assert m["p_hugoniot_GPa"] == pytest.approx(8.3508, rel=1e-4)
    assert m["p_plateau_GPa"] == pytest.approx(m["p_hugoniot_GPa"], rel=0.05)
    assert m["shock_speed_m_s"] == pytest.approx(m["shock_speed_hugoniot_m_s"], rel=0.05)


@pytest.mark.slow
def test_an_rz_frame_is_the_meridian_half_plane(comm, mpi_tmp_path):
    # A frame of an RZ run draws every particle at its (r, z), r > 0, and
    # its mirror image at (-r, z), its axes named r and z, and the axis
    # r = 0 (the run's mirror) as a line.
    from sphpetsc.analysis import plot
    from sphpetsc.io.snapshots import list_snapshots, read_snapshot

    case = _case(mpi_tmp_path, [dict(ROD, velocity=[0.0, -100.0])], t_end=2e-9)
    Simulation(comm, case, mpi_tmp_path).run()
    if comm.rank == 0:
        snap = list_snapshots(mpi_tmp_path)[-1]
        x = read_snapshot(snap)[1]["x"] * 1e3
        fig, _ = plot.frame_figure(snap)
        for ax in fig.axes[:2]:
            drawn = np.asarray(ax.collections[0].get_offsets())
            both = np.concatenate([x, x * [-1.0, 1.0]])
            assert np.array_equal(drawn[np.lexsort(drawn.T)], both[np.lexsort(both.T)]) and x[:, 0].min() > 0
            assert (ax.get_xlabel(), ax.get_ylabel()) == ("r (mm)", "z (mm)")
            assert any(np.all(np.asarray(line.get_xdata()) == 0.0) for line in ax.lines)


@pytest.mark.slow
@pytest.mark.parametrize("speed", [300.0, 500.0])
def test_spherical_verney_shell_stops_at_the_rigid_plastic_radius(comm, mpi_tmp_path, speed):
    # The Be shell (8 - 10 cm, its section) given u_r = -speed (R0 / r)^2
    # collapses until plastic work has taken its kinetic energy: the inner
    # radius where the kinetic energy is least is the closed form's (G7-G9:
    # 7.106 cm at 300 m/s, 5.503 cm at 500 m/s) to 5 % (measured at dx = 4 mm:
    # 7.097 and 5.689 cm, -0.13 % and +3.4 %; at 2.5 mm 7.094 and 5.564 cm,
    # -0.17 % and +1.1 %). The run: drivers/verney_report.py's.
    check_verney_collapse(comm, mpi_tmp_path, "axisymmetric", speed, 1.0 / (2.0 * math.pi))


def check_verney_collapse(comm, outdir, geometry: str, speed: float, share: float) -> None:
    """The Verney shell's run in ``geometry`` at ``speed`` [m/s], dx = 4 mm
    (drivers/verney_report.py): its kinetic energy at the start G7's times
    ``share`` (the part of the whole shell the run holds) to 2 %, at rest
    (below 5 %) at the end, and the inner radius there G9's to 5 %."""
    from sphpetsc.analysis import collapse

    verney = load_driver("verney_report")
    got = verney.collapse_run(comm, geometry, speed, 4e-3, outdir)
    rho0, y0, inner0, outer0 = verney.BERYLLIUM["rho0"], verney.BERYLLIUM["Y0"], verney.INNER, verney.OUTER
    assert got["kinetic0_J"] == pytest.approx(collapse.spherical_kinetic_energy(rho0, speed, inner0, outer0) * share,
                                              rel=0.02)
    assert got["least_kinetic_over_start"] < 0.05 and got["inner_radius_m"] is not None
    closed = collapse.spherical_final_inner_radius(rho0, y0, speed, inner0, outer0)
    assert closed == pytest.approx({300.0: 0.07106, 500.0: 0.05503}[speed], abs=1e-5)
    inner = got["inner_radius_m"]
    print(f"inner radius {inner:.5f} m, closed form {closed:.5f} m, {inner / closed - 1:+.2%}")
    assert inner == pytest.approx(closed, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["sav1", "mon", "con"])
def test_elastic_sphere_on_a_plate_keeps_its_energy_to_the_discretisation(comm, mpi_tmp_path, scheme):
    # Without plasticity the total energy per radian (kinetic + internal) of an
    # RZ impact is kept to the area-weighted form's order (its pair forces are
    # equal and opposite in the section, not per radian): 2 %, where plane
    # strain keeps 1e-3 (measured E/E0 0.9864 SAV1, 0.9882 MON, 0.9958 CON).
    ball = {"name": "ball", "shape": "half_disk", "material": "aluminium", "centre": [0.0, 0.003],
            "radius": 0.003, "velocity": [0.0, -1000.0]}
    plate = {"name": "plate", "shape": "rectangle", "material": "aluminium", "lower": [0.0, -0.002],
             "upper": [0.008, 0.0]}
    case = case_from_dict({"numerics": {"geometry": "axisymmetric", "scheme": scheme, "dx": DX, "dt": 1e-8,
                                        "t_end": 1e-6},
                           "materials": {"aluminium": {"Y0": 1e12}}, "bodies": [ball, plate],
                           "output": {"directory": str(mpi_tmp_path)}})
    sim = Simulation(comm, case, mpi_tmp_path)
    e0 = sim.total_energy()
    for _ in range(60):
        sim.advance(sim.next_dt())
    e = sim.energies()
    assert e["plastic_work"] == 0.0 and e["kinetic_energy"] < 0.9 * e0
    assert sim.total_energy() == pytest.approx(e0, rel=0.02)


@pytest.mark.slow
def test_rz_restart_same_ranks_is_bitwise(comm, mpi_tmp_path):
    # An RZ impact (SAV1) restarted from its mid checkpoint ends bitwise as
    # the run through: the four stress components and the axis images travel.
    from test_restart import FIELDS, final, interrupted_copy

    steps = 40
    full, part = mpi_tmp_path / "full", mpi_tmp_path / "part"

    def run(outdir, restart=None):
        ball = {"name": "ball", "shape": "half_disk", "material": "steel", "centre": [0.0, 0.004],
                "radius": 0.004, "velocity": [0.0, -3100.0]}
        plate = {"name": "plate", "shape": "rectangle", "material": "aluminium", "lower": [0.0, -0.002],
                 "upper": [0.01, 0.0]}
        case = case_from_dict({"numerics": {"geometry": "axisymmetric", "scheme": "sav1", "dx": DX, "dt": 1e-9,
                                            "t_end": steps * 1e-9, "skin_over_dx": 0.05},
                               "bodies": [plate, ball],
                               "output": {"directory": str(outdir), "times": [steps * 0.5e-9, steps * 1e-9],
                                          "checkpoint_every": steps // 2}})
        Simulation(comm, case, outdir, restart=restart).run()

    if comm.rank == 0:
        full.mkdir()
    comm.Barrier()
    run(full)
    ckpt = sorted(full.glob("checkpoint_*.h5"))
    interrupted_copy(comm, full, part, ckpt[0], 2)
    run(part, restart=ckpt[0])
    a, b = final(full), final(part)
    assert a["S"].shape[1] == 4
    for name in FIELDS:
        assert np.array_equal(a[name], b[name]), name
