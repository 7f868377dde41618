"""The annulus shape, the initial velocity fields and the collapse check
(sphpetsc/analysis/collapse.py) against the closed form."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from sphpetsc.analysis import collapse
from sphpetsc.setup import lattice as geometry
from sphpetsc.setup.case import case_from_dict
from sphpetsc.errors import CaseError

Y0, A0, B0 = 3e8, 4e-3, 8e-3  # Pa, m


def _case(body: dict, dx: float = 5e-4) -> dict:
    return {"numerics": {"dx": dx, "dt": 1e-9, "t_end": 1e-6},
            "bodies": [{"name": "ring", "material": "aluminium", **body}]}


ANNULUS = {"shape": "annulus", "centre": [0.0, 0.0], "inner_radius": A0, "outer_radius": B0}


def test_closed_form_plastic_work_is_the_integral_of_the_strain():
    # Independent of the code's formula: collapse the annulus to a = 3 mm and
    # integrate Y (2/sqrt 3) ln(r0/r) over its area (r^2 = r0^2 - (a0^2 - a^2)).
    a = 3e-3
    shrink = A0 * A0 - a * a
    integrand = lambda r0: Y0 * 2 / math.sqrt(3) * math.log(r0 / math.sqrt(r0 * r0 - shrink)) * 2 * math.pi * r0
    direct, _ = quad(integrand, A0, B0)
    assert collapse.plastic_work(Y0, A0, B0, a) == pytest.approx(direct, rel=1e-10)
    assert collapse.plastic_work(Y0, A0, B0, A0) == 0.0


def test_collapse_check_of_an_exact_collapse():
    # Particles moved along the incompressible field with the plastic strain the
    # positions imply: ratio 1, the closed-form work, the inner radius recovered.
    dx = 2.5e-4
    case = case_from_dict(_case(ANNULUS, dx))
    x0 = geometry.lattice(case)["x"]
    r0 = np.hypot(*x0.T)
    a = 3.1e-3
    r = np.sqrt(r0 * r0 - (A0 * A0 - a * a))
    x = x0 * (r / r0)[:, None]
    eps_p = collapse.position_strain(x0, x, (0.0, 0.0))
    vol0 = np.full(len(x0), dx * dx)
    out = collapse.collapse_check(x0, x, eps_p, vol0, (0.0, 0.0), Y0, A0, B0)
    assert out["inner_radius_m"] == pytest.approx(a, rel=1e-12)
    assert out["area_change_spread"] < 1e-9
    assert out["plastic_strain_over_positions"] == pytest.approx(1.0, rel=1e-12)
    # the lattice's sum approximates the closed form's integral (measured: 0.7 % below at dx = a0 / 16)
    assert out["plastic_work_J_per_m"] == pytest.approx(out["plastic_work_closed_form_J_per_m"], rel=0.01)


def test_annulus_lattice_and_the_initial_velocity_fields():
    body = dict(ANNULUS, velocity=[10.0, 0.0], rotation={"centre": [0.0, 0.0], "omega": 1e4},
                radial={"centre": [0.0, 0.0], "speed": 300.0, "radius": A0})
    case = case_from_dict(_case(body))
    lat = geometry.lattice(case)
    x, u = lat["x"], lat["u"]
    r = np.hypot(*x.T)
    assert len(x) == geometry.lattice_count(case.bodies[0], 5e-4) > 0
    assert r.min() >= A0 and r.max() < B0
    # the disk lattice of the outer radius minus that of the inner one
    disk = lambda radius: geometry.lattice_count(case_from_dict(_case(
        {"shape": "disk", "centre": [0.0, 0.0], "radius": radius})).bodies[0], 5e-4)
    assert len(x) == disk(B0) - disk(A0)
    radial = np.einsum("ak,ak->a", u - [10.0, 0.0], x) / r
    hoop = (x[:, 0] * (u[:, 1]) - x[:, 1] * (u[:, 0] - 10.0)) / r
    assert np.allclose(radial * r, -300.0 * A0, rtol=1e-12)  # u_r r constant: div u = 0
    assert np.allclose(hoop, 1e4 * r, rtol=1e-12)  # rigid spin
    assert case_from_dict(case.to_dict()) == case


@pytest.mark.parametrize("body,says", [
    (dict(ANNULUS, inner_radius=B0), r"^bodies.ring.inner_radius: must be below outer_radius"),
    (dict(ANNULUS, radius=B0), r"^bodies.ring.radius: not a key of a annulus"),
    (dict(ANNULUS, radial={"centre": [0, 0], "speed": 1.0}), r"^bodies.ring.radial.radius: "),
    (dict(ANNULUS, radial={"centre": [0, 0], "speed": 1.0, "radius": 1e-3, "omega": 1}),
     r"^bodies.ring.radial.omega: unknown key"),
    (dict(ANNULUS, rotation=[0, 0]), r"^bodies.ring.rotation: "),
])
def test_bad_annulus_or_velocity_field_is_one_line(body, says):
    with pytest.raises(CaseError, match=says):
        case_from_dict(_case(body))


@pytest.mark.slow
def test_a_collapsing_annulus_strains_and_dissipates_as_its_deformation_implies(comm, mpi_tmp_path):
    # The case file's collapse at 0.5 mm (8 rows across the wall) with the
    # corrected stress operators and the extrapolated free-surface rows (E32),
    # 3 us at 4 ns: the accumulated plastic strain is within 5 % of what the
    # particles' positions imply, the plastic work within 5 % of the closed form
    # of the inner radius reached (measured 1.011 / 1.003 on 1 and 2 ranks, at
    # 2 ns 1.009 / 1.002; at 10 ns the energy rises; with one Dirichlet surface
    # row instead 0.85 / 0.83, whose surface rows are not held incompressible:
    # docs/METHOD.md 6.8-6.9), and the energy never rises.
    from sphpetsc.setup.case import load_case
    from sphpetsc.run.simulation import Simulation
    from sph_setup import REPO

    case = load_case(REPO / "cases" / "annulus_collapse.toml", [
        "numerics.dx=5e-4", "numerics.dt=4e-9", "numerics.t_end=3e-6", "numerics.gradient_correction=true",
        "numerics.free_surface_condition=extrapolated", f"output.directory={mpi_tmp_path}"])
    sim = Simulation(comm, case, mpi_tmp_path)

    def gathered():
        p, n = sim.particles, sim.particles.n_owned
        parts = comm.allgather((p.gid[:n].copy(), p.x[:n].copy(), p.eps_p[:n].copy()))
        gid, x, eps = (np.concatenate([q[k] for q in parts]) for k in range(3))
        order = np.argsort(gid)
        return x[order], eps[order]

    x0, _ = gathered()
    energies = []
    for _ in range(15):
        for _ in range(50):
            sim.advance(4e-9)
        energies.append(sim.total_energy())
    x, eps_p = gathered()
    out = collapse.collapse_check(x0, x, eps_p, np.full(len(x0), 2.5e-7), (0.0, 0.0), Y0, A0, B0)
    assert 3.0e-3 < out["inner_radius_m"] < 3.4e-3  # 300 m/s inwards, slowing
    assert out["plastic_strain_over_positions"] == pytest.approx(1.0, abs=0.05)
    assert out["plastic_work_J_per_m"] / out["plastic_work_closed_form_J_per_m"] == pytest.approx(1.0, abs=0.05)
    assert max(energies) <= sim.energy0


@pytest.mark.slow
def test_collapse_report_of_a_short_run(tmp_path):
    import json
    import subprocess
    import sys

    from sph_setup import REPO, mpi_env

    run = tmp_path / "ring"
    made = subprocess.run([sys.executable, "-m", "sphpetsc", "run", str(REPO / "cases" / "annulus_collapse.toml"),
                           "--out", str(run), "--set", "numerics.dx=5e-4", "--set", "numerics.dt=1e-9", "--set",
                           "numerics.t_end=5e-8", "--set", "output.every=2.5e-8", "--set", "numerics.kernel=wendland_c2"],
                          env=mpi_env(), capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert made.returncode == 0, made.stderr[-2000:]
    report = [sys.executable, str(REPO / "drivers" / "collapse_report.py")]
    text = subprocess.run([*report, str(run)], env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert text.returncode == 0, text.stderr[-2000:]
    assert "| ring | kernel = wendland_c2 | 0.5 | 0.05 |" in text.stdout
    figures = json.loads(subprocess.run([*report, str(run), "--json"], env=mpi_env(), capture_output=True,
                                        text=True, timeout=60).stdout)["ring"]
    assert A0 - 5e-8 * 300.0 * 1.01 < figures["inner_radius_m"] < A0  # moved in by about 300 m/s x 50 ns
    kept = tmp_path / "kept"
    subprocess.run([*report, str(run), "--save", str(kept)], env=mpi_env(), check=True, capture_output=True, timeout=60)
    again = subprocess.run([*report, str(kept)], env=mpi_env(), capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and again.stdout == text.stdout
    bad = subprocess.run([*report, str(tmp_path / "nothing")], env=mpi_env(), capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2 and bad.stderr.startswith("collapse_report.py: error:"), bad.stderr


def test_spherical_shell_closed_forms_are_their_integrals():
    # G7 and G8 of docs/GEOMETRY.md against direct quadratures of their first lines:
    # the kinetic energy of u_r = -u0 (a0/r)^2 and the work 2 Y ln(r0/r) over the shell.
    rho, y, u0, a0, b0, a = 1845.0, 3.306e8, 300.0, 0.08, 0.10, 0.07
    kinetic, _ = quad(lambda r: 0.5 * rho * (u0 * (a0 / r) ** 2) ** 2 * 4 * math.pi * r * r, a0, b0)
    assert collapse.spherical_kinetic_energy(rho, u0, a0, b0) == pytest.approx(kinetic, rel=1e-12)
    shrink = a0 ** 3 - a ** 3
    work, _ = quad(lambda r0: 2 * y * math.log(r0 / (r0 ** 3 - shrink) ** (1 / 3)) * 4 * math.pi * r0 * r0, a0, b0)
    assert collapse.spherical_plastic_work(y, a0, b0, a) == pytest.approx(work, rel=1e-10)
    final = collapse.spherical_final_inner_radius(rho, y, u0, a0, b0)
    assert collapse.spherical_plastic_work(y, a0, b0, final) == pytest.approx(kinetic, rel=1e-9)
    # an exact collapse of the lattice's positions gives the inner radius back
    x0 = np.array([[0.085, 0.0], [0.06, 0.07], [0.01, -0.095]])
    r0 = np.hypot(*x0.T)
    x = x0 * (np.cbrt(r0 ** 3 - shrink) / r0)[:, None]
    assert collapse.spherical_inner_radius(x0, x, (0.0, 0.0), a0) == pytest.approx(a, rel=1e-12)
