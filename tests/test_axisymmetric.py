"""The axisymmetric (r, z) mode (sphpetsc/core/geometry/axisymmetric.py,
docs/GEOMETRY.md G1-G6): its stress kinematics, the velocity field's
divergence with the hoop rate at every particle (the rows by the axis
included), bodies across the axis refused, the planar shock along z
against Rankine-Hugoniot and the spherical Verney collapse against its
rigid-plastic closed form; the projection's (G10-G14): its PPE matrix's
Laplacian of r^2 and z^2, its divergence of a uniform expansion, its
planar shock (compressible), its Verney shell (incompressible), restart."""
import math

import numpy as np
import pytest
from mpi4py import MPI

from sph_setup import check_verney_collapse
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


@pytest.mark.parametrize("setting", ["shifting", "density_invariance"])
def test_the_projections_position_moves_are_refused(tmp_path, setting):
    with pytest.raises(CaseError, match=rf"^numerics\.{setting}: is not available with the projection in geometry "
                                        r"= 'axisymmetric' \(got 0\.1\); remove it or give 0$"):
        _case(tmp_path, [ROD], scheme="projection", **{setting: 0.1})


def _projection_stages(comm, outdir, last, u=None, dt=1e-9, **numerics):
    """The projection's step on the rod, from u (a function of the positions,
    None: at rest) up to the stage ``last``: the simulation and the step's state."""
    from sphpetsc.schemes.projection import StepState

    sim = Simulation(comm, _case(outdir, [ROD], scheme="projection", dt=dt, **numerics), outdir)
    p, scheme = sim.particles, sim.scheme
    if u is not None:
        p.u[: p.n_owned] = u(p.x[: p.n_owned])
        sim.manager.update_ghosts(p, ["u"])
    section = scheme.geometry.planar(p)
    s = StepState(p, dt, p.n_owned, u_n=p.u.copy(), vol=section.m / p.rho, section=section)
    for stage in scheme.stages:
        stage(scheme, s)
        if stage.__name__ == last:
            return sim, s
    raise ValueError(last)


def _rod_rows(p, h):
    """The owned particles' radii, and which are 2 h from the rod's free
    surfaces (the faces r = 6 mm, z = 0 and z = 8 mm; the axis rows included)."""
    x, reach = p.x[: p.n_owned], 2.0 * h[: p.n_owned]
    return x[:, 0], (x[:, 0] < 0.006 - reach) & (x[:, 1] > reach) & (x[:, 1] < 0.008 - reach)


def test_rz_ppe_matrix_is_the_axisymmetric_laplacian(comm, mpi_tmp_path):
    # The PPE's PETSc matrix (G12, assembled as a step does, the axis images'
    # couplings folded) applied to P = r^2 and P = z^2: row a is -m_a L(P)_a
    # with L = (1/rho) [(1/r) d/dr (r dP/dr) + d2P/dz2], exactly 4 / rho and
    # 2 / rho. Away from the axis, E12's lattice constant (-0.48 % at h =
    # 1.5 dx); the first two rows by the axis +4.2 % and +1.1 % (r^2), +2.2 %
    # and -1.4 % (z^2), where the r-weighted operator has no images.
    sim, s = _projection_stages(comm, mpi_tmp_path, "ppe_operator")
    p, ppe, g = sim.particles, sim.scheme.ppe, s.at_tilde
    n = p.n_owned
    r, interior = _rod_rows(p, p.h)
    rho0 = p.rho0[0]
    ppe.assemble(sim.manager.fold_walls(s.w, g.pairs), np.zeros(len(p.rho), bool), np.zeros(n), np.zeros(n),
                 g.pairs, g.full_index)
    for field, exact in ((p.x[:, 0] ** 2, 4.0), (p.x[:, 1] ** 2, 2.0)):
        v, out = ppe.x.duplicate(), ppe.x.duplicate()
        v.array[:] = field[:n]
        ppe.mat.mult(v, out)
        lap = -out.array * rho0 / p.m[:n]  # L(P) rho0
        away = interior & (r > 2.0 * DX)
        assert comm.allreduce(int(np.sum(interior & ~away))) == 2 * 10  # the axis's two rows
        assert np.allclose(lap[away], exact * (1.0 - 4.8e-3), rtol=2e-4)
        assert np.allclose(lap[interior], exact, rtol=0.05)
        print(f"L(P) {exact:g}: away from the axis {np.mean(lap[away]) / exact - 1:+.2%}, rows r = dx/2 and 3dx/2 "
              + " ".join(f"{np.mean(lap[interior & np.isclose(r, k * DX)]) / exact - 1:+.2%}" for k in (0.5, 1.5)))


def test_rz_projection_divergence_of_a_uniform_expansion(comm, mpi_tmp_path):
    # u_r = a r, u_z = b z: the provisional density's rate (E14 at x~ with G1's
    # hoop rate, G11) is -rho div u with div u = 2a + b: the difference form's
    # A M (M the lattice's moment matrix, 1.0067 I where the support is full,
    # the mirrored rows by the axis too) plus the exact hoop rate a.
    a, b, dt = 1e3, -5e2, 1e-12
    sim, s = _projection_stages(comm, mpi_tmp_path, "provisional_density",
                                u=lambda x: np.column_stack([a * x[:, 0], b * x[:, 1]]), dt=dt)
    p, n = sim.particles, sim.particles.n_owned
    div = -(s.rho_tilde[:n] - p.rho[:n]) / (p.rho[:n] * dt)
    moment = op.moment_matrix(s.at_tilde, s.vol_tilde)
    assert np.allclose(div, a * moment[:, 0, 0] + b * moment[:, 1, 1] + a, rtol=1e-6)
    _, interior = _rod_rows(p, p.h)
    assert comm.allreduce(int(np.sum(interior & (p.x[:n, 0] < DX)))) == 10
    assert np.allclose(div[interior], 2 * a + b, rtol=0.01)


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


def _planar_shock(comm, outdir, settings):
    """cases/planar_impact.toml in (r, z), plates r in [0, 12 mm], with
    ``settings``: the run's shock metrics (analysis.shock.measure_shock_run)."""
    from sph_setup import REPO
    from sphpetsc.analysis.shock import measure_shock_run
    from sphpetsc.setup.case import load_case

    case = load_case(REPO / "cases" / "planar_impact.toml", [
        "numerics.geometry=axisymmetric", "bodies.target.lower=[0.0, -0.010]", "bodies.flyer.lower=[0.0, 0.0]",
        f"output.directory={outdir}", *settings])
    Simulation(comm, case, outdir).run()
    return measure_shock_run(outdir)


@pytest.mark.skip_in_parallel  # (serial: a run's 1 and 2 ranks agree, test_physics)
@pytest.mark.slow
def test_planar_shock_along_z_is_rankine_hugoniots(comm, mpi_tmp_path):
    # cases/planar_impact.toml in (r, z): plates r in [0, 12 mm] hit along z at
    # 1 km/s (strength 1 kPa); on the axis the explicit scheme's shock is the
    # Hugoniot's, 8.35 GPa and 5997 m/s (aluminium on aluminium, u_p = 500 m/s).
    m = _planar_shock(comm, mpi_tmp_path, ["numerics.scheme=sav1", "numerics.projection=incompressible"])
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


def test_planar_shock_along_z_with_the_compressible_projection(comm, mpi_tmp_path):
    # The same plates with the compressible projection (the case's defaults, E27
    # with the Hugoniot relation and the shock dissipation, G12's PPE): the
    # plateau and the shock speed within 5 % of the material's Hugoniot state
    # (U_s = c0 + s u_p and rho0 U_s u_p at u_p = 500 m/s, computed here;
    # measured -0.90 % and -0.41 %, the 2D case's -0.8 % and -0.4 %).
    from sph_setup import assert_aluminium_shock

    assert_aluminium_shock(_planar_shock(comm, mpi_tmp_path, []), "RZ planar shock, compressible projection")


@pytest.mark.slow
@pytest.mark.parametrize("settings", [
    ["numerics.projection=incompressible", "numerics.dt=2.5e-10"],
    ["numerics.shock_viscosity=[1.0, 1.5]", "numerics.artificial_stress=0.3"],
    ["numerics.projection=incompressible", "numerics.dt=2.5e-10", "numerics.free_surface_condition=extrapolated",
     "numerics.surface_pressure=traction_free", "numerics.gradient_correction=true"]])
def test_rz_projection_options_run_a_few_steps(comm, mpi_tmp_path, settings):
    # The planar impact's plates for 3 steps with the projection's options in
    # (r, z) (E38 and E31 over the section's masses, E32's rows with G14, the
    # traction-free surface with S's four components): the PPE iterates, the
    # fields stay finite and the flyer's momentum goes into the target.
    from sph_setup import REPO
    from sphpetsc.setup.case import load_case

    case = load_case(REPO / "cases" / "planar_impact.toml", [
        "numerics.geometry=axisymmetric", "bodies.target.lower=[0.0, -0.010]", "bodies.flyer.lower=[0.0, 0.0]",
        f"output.directory={mpi_tmp_path}", *settings])
    sim = Simulation(comm, case, mpi_tmp_path)
    for _ in range(3):
        info = sim.advance(case.numerics.dt)
    p, n = sim.particles, sim.particles.n_owned
    target = p.body[:n] == 0
    assert info.ppe_iterations > 0
    assert comm.allreduce(bool(np.all(np.isfinite(p.u[:n])) and np.all(np.isfinite(p.P[:n]))), op=MPI.LAND)
    assert comm.allreduce(float(np.sum(p.m[:n][target] * p.u[:n, 1][target]))) < 0.0


#: beryllium: rho0 and Y0 of the issue's Verney shell; the shear modulus G0 =
#: 1.51 Mbar of Steinberg, Cochran & Guinan (1980, J. Appl. Phys. 51, 1498,
#: Table I, S-200 Be; its Y0 = 3.3 kbar); the Hugoniot c0 = 7.998 km/s, s =
#: 1.124, Grueneisen 1.11 of Steinberg's (1996, UCRL-MA-106439) Be table
BERYLLIUM = {"rho0": 1845.0, "mu": 1.51e11, "Y0": 3.306e8, "c0": 7998.0, "s": 1.124, "gamma0": 1.11}
SHELL = (0.08, 0.10)  # m: the inner and outer radius


def _verney_shell(outdir, speed, **numerics):
    """The Be shell (SHELL) given u_r = -speed (R0 / r)^2 at dx = 4 mm, SAV1 unless ``numerics`` say."""
    inner0, outer0 = SHELL
    shell = {"name": "shell", "shape": "half_annulus", "material": "beryllium", "centre": [0.0, 0.0],
             "inner_radius": inner0, "outer_radius": outer0,
             "radial": {"centre": [0.0, 0.0], "speed": speed, "radius": inner0}}
    return case_from_dict({"numerics": {"geometry": "axisymmetric", "scheme": "sav1", "dx": 4e-3, "dt": 1e-6,
                                        "t_end": 1e-3, **numerics},
                           "materials": {"beryllium": BERYLLIUM}, "bodies": [shell],
                           "output": {"directory": str(outdir)}})


@pytest.mark.slow
@pytest.mark.parametrize("speed", [300.0, 500.0])
def test_spherical_verney_shell_stops_at_the_rigid_plastic_radius(comm, mpi_tmp_path, speed):
    # The Be shell (8 - 10 cm, its section) given u_r = -speed (R0 / r)^2
    # collapses until plastic work has taken its kinetic energy: the inner
    # radius where the kinetic energy is least is the closed form's (G7-G9:
    # 7.106 cm at 300 m/s, 5.503 cm at 500 m/s) to 5 % (measured at dx = 4 mm
    # with G15-G16: 7.107 and 5.681 cm, +0.01 % and +3.2 %). The run:
    # drivers/verney_report.py's.
    check_verney_collapse(comm, mpi_tmp_path, "axisymmetric", speed, 1.0 / (2.0 * math.pi), 4e-3)


@pytest.mark.slow
def test_incompressible_projection_collapses_the_verney_shell_without_gaining_energy(comm, mpi_tmp_path):
    # The incompressible projection (E20 with G10-G13) on the shell at 300 m/s,
    # 0.2 us steps (the shear wave's Courant number 0.45 at dx = 4 mm) until
    # the kinetic energy is 5 % of its start: the total energy never rises above
    # E0 and the fields stay finite. (The inner radius there, 6.75 cm against
    # the closed form's 7.106, is not asserted: 4 of the wall's 5 layers are
    # Dirichlet rows, not held incompressible; docs/GEOMETRY.md.)
    sim = Simulation(comm, _verney_shell(mpi_tmp_path, 300.0, scheme="projection", dt=2e-7), mpi_tmp_path)
    e0 = sim.total_energy()
    ke0 = sim.energies()["kinetic_energy"]
    energies = []
    while sim.energies()["kinetic_energy"] > 0.05 * ke0:
        assert sim.t < 2e-4
        sim.advance(sim.next_dt())
        energies.append(sim.total_energy())
    p, n = sim.particles, sim.particles.n_owned
    assert max(energies) <= e0
    assert comm.allreduce(bool(np.all(np.isfinite(p.u[:n])) and np.all(np.isfinite(p.S[:n]))
                               and np.all(np.isfinite(p.P[:n]))), op=MPI.LAND)
    assert comm.allreduce(float(np.sum(p.m[:n] * p.eps_p[:n]))) > 0.0  # the plastic work took it


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["sav1", "mon", "con"])
def test_elastic_sphere_on_a_plate_keeps_its_energy_and_axial_momentum(comm, mpi_tmp_path, scheme):
    # G15's pair forces are equal and opposite per radian (an axis image's
    # z-force comes back from the mirrored pair) and G16's hoop force does the
    # work G3 takes: without plasticity the total energy per radian (kinetic +
    # internal) is kept to the midpoint rule's error and the axial momentum
    # to round-off (measured over 60 steps: E/E0 0.999997 SAV1, 1.000026 MON,
    # 1.000004 CON; the axial momentum to 1e-16).
    ball = {"name": "ball", "shape": "half_disk", "material": "aluminium", "centre": [0.0, 0.003],
            "radius": 0.003, "velocity": [0.0, -1000.0]}
    plate = {"name": "plate", "shape": "rectangle", "material": "aluminium", "lower": [0.0, -0.002],
             "upper": [0.008, 0.0]}
    case = case_from_dict({"numerics": {"geometry": "axisymmetric", "scheme": scheme, "dx": DX, "dt": 1e-8,
                                        "t_end": 1e-6},
                           "materials": {"aluminium": {"Y0": 1e12}}, "bodies": [ball, plate],
                           "output": {"directory": str(mpi_tmp_path)}})
    sim = Simulation(comm, case, mpi_tmp_path)

    def axial_momentum():
        p, n = sim.particles, sim.particles.n_owned
        return comm.allreduce(float(np.sum(p.m[:n] * p.u[:n, 1])))

    e0, pz0 = sim.total_energy(), axial_momentum()
    for _ in range(60):
        sim.advance(sim.next_dt())
    e = sim.energies()
    assert e["plastic_work"] == 0.0 and e["kinetic_energy"] < 0.9 * e0
    assert sim.total_energy() == pytest.approx(e0, rel=1e-4)
    assert abs(axial_momentum() - pz0) < 1e-12 * abs(pz0)


def test_a_uniform_pressure_is_balanced_beyond_the_two_rows_by_the_axis(comm, mpi_tmp_path):
    # A rod at rest compressed to 1.01 rho0 (a uniform pressure P): G15's pair
    # sums give -P / (rho r) e_r, which G16's hoop force cancels, to the
    # lattice's 0.7 % wherever the support is full (r >= 2 dx here). On the
    # two rows by the axis the images, of positive mass, push outwards:
    # less than 0.6 and 0.1 of P / (rho r) (docs/GEOMETRY.md, "The axis").
    rod = dict(ROD, upper=[0.006, 0.016])
    sim = Simulation(comm, _case(mpi_tmp_path, [rod]), mpi_tmp_path)
    p, n = sim.particles, sim.particles.n_owned
    p.rho[:n] = 1.01 * p.rho0[:n]
    sim.manager.update_ghosts(p, ["rho"])
    accel, _, _, _ = sim.scheme.rates(p, 0.0, None)
    pressure = sim.scheme.eos.pressure(p.rho[:n], p.e[:n], p.mat[:n])[0]
    x = p.x[:n]
    residual = accel[:, 0] * p.rho[:n] * x[:, 0] / pressure  # the net radial force over P / (rho r)
    away = (x[:, 0] < 0.006 - 2.0 * p.h[:n]) & (x[:, 1] > 2.0 * p.h[:n]) & (x[:, 1] < 0.016 - 2.0 * p.h[:n])
    row = np.rint(x[:, 0] / DX - 0.5).astype(int)
    worst = {k: comm.allreduce(float(np.max(np.abs(residual[away & (row == k)]), initial=0.0)), op=MPI.MAX)
             for k in range(4)}
    least = {k: comm.allreduce(float(np.min(residual[away & (row == k)], initial=np.inf)), op=MPI.MIN)
             for k in (0, 1)}
    assert worst[2] < 0.01 and worst[3] < 0.01
    assert 0.0 < least[0] <= worst[0] < 0.6 and 0.0 < least[1] <= worst[1] < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("numerics", [{"scheme": "sav1", "dt": 1e-9},
                                      {"scheme": "projection", "projection": "compressible", "dt": 1e-9},
                                      {"scheme": "projection", "dt": 2.5e-10}])
def test_rz_restart_same_ranks_is_bitwise(comm, mpi_tmp_path, numerics):
    # An RZ impact (SAV1, the compressible and the incompressible projection)
    # restarted from its mid checkpoint ends bitwise as the run through: the
    # four stress components, the axis images and the PPE's pressure travel.
    from test_restart import FIELDS, final, interrupted_copy

    steps, dt = 40, numerics["dt"]
    full, part = mpi_tmp_path / "full", mpi_tmp_path / "part"

    def run(outdir, restart=None):
        ball = {"name": "ball", "shape": "half_disk", "material": "steel", "centre": [0.0, 0.004],
                "radius": 0.004, "velocity": [0.0, -3100.0]}
        plate = {"name": "plate", "shape": "rectangle", "material": "aluminium", "lower": [0.0, -0.002],
                 "upper": [0.01, 0.0]}
        case = case_from_dict({"numerics": {"geometry": "axisymmetric", "dx": DX, "t_end": steps * dt,
                                            "skin_over_dx": 0.05, **numerics},
                               "bodies": [plate, ball],
                               "output": {"directory": str(outdir), "times": [steps * 0.5 * dt, steps * dt],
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
