"""The compressible projection's pressure-density relations (E24-E25) and
the Rankine-Hugoniot state they predict, and the planar impact that checks
the compressible projection and the explicit schemes against the
materials' own Hugoniot (cases/planar_impact.toml)."""
import numpy as np
import pytest

from sph_setup import REPO, planar_run, ppe_options
from sphpetsc.setup.case import load_case
from sphpetsc.analysis.measures import measure_run
from sphpetsc.analysis.shock import SHOCK_METRICS
from sphpetsc.errors import CaseError
from sphpetsc.materials.pressure_density import PressureDensity, compression, hugoniot_pressure, rankine_hugoniot
from sphpetsc.run.simulation import Simulation

RHO0, C0, S = 2785.0, 5328.0, 1.338
BULK = RHO0 * C0 ** 2


@pytest.fixture(autouse=True)
def _ppe_defaults():
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        yield


def test_hugoniot_pressure_and_its_slope():
    eta = np.linspace(-0.3, 0.5, 8001)
    p, slope = hugoniot_pressure(eta, np.full_like(eta, BULK), np.full_like(eta, S))
    on = eta > 0
    assert np.allclose(p[on], BULK * eta[on] / (1.0 - S * eta[on]) ** 2, rtol=1e-14)
    assert np.array_equal(p[~on], BULK * eta[~on])  # expansion: the linear form
    step = eta[1] - eta[0]  # the slope is the derivative (central differences, continuous at 0)
    assert np.allclose(slope[1:-1], np.gradient(p, step)[1:-1], rtol=1e-3)
    assert np.all(slope > 0)
    # s = 0 is the linear relation P = K eta everywhere.
    lin, lin_slope = hugoniot_pressure(eta, np.full_like(eta, BULK), np.zeros_like(eta))
    assert np.array_equal(lin, BULK * eta) and np.all(lin_slope == BULK)


@pytest.mark.parametrize("s", [0.0, S])
def test_the_relation_holds_on_its_rankine_hugoniot_state(s):
    # Mass and momentum across a steady shock of speed U into material at rest:
    # rho0 U = rho (U - u_p), P = rho0 U u_p; the relation's P at that density.
    u_p = 500.0
    pressure, speed = rankine_hugoniot(RHO0, C0, s, u_p)
    assert speed == C0 + s * u_p and pressure == RHO0 * speed * u_p
    rho = RHO0 * speed / (speed - u_p)
    on_relation, _ = hugoniot_pressure(compression(np.array([rho]), RHO0), np.array([BULK]), np.array([s]))
    assert on_relation[0] == pytest.approx(pressure, rel=1e-12)


def test_ppe_terms_of_the_linear_relation_are_e20s_right_hand_side():
    relation = PressureDensity.of_materials("linear", [RHO0, 7900.0], [C0, 4600.0], [S, 1.49])
    assert np.array_equal(relation.slope, [0.0, 0.0])
    m, dt = np.array([RHO0, 7900.0]) * 1e-8, 2.5e-10
    rho0 = np.array([RHO0, 7900.0])
    rho = rho0 * np.array([1.1, 0.97])
    rhs, diagonal = relation.ppe_terms(m, rho, rho0, np.array([0, 1]), dt)
    assert np.allclose(rhs, m * (rho - rho0) / (rho0 * dt * dt), rtol=1e-13)
    assert np.allclose(diagonal, m * rho / (rho0 * relation.bulk * dt * dt), rtol=1e-14)
    hugoniot = PressureDensity.of_materials("hugoniot", [RHO0], [C0], [S])
    assert hugoniot.slope[0] == S and hugoniot.bulk[0] == BULK


def test_shock_front_and_plateau_of_a_profile():
    from sphpetsc.analysis.shock import SHOCK_MARGIN, shock_front, shock_state

    # A plateau of 8 GPa ending in a linear ramp from 3 to 4 mm, particles every 0.25 mm.
    dx, h0 = 2.5e-4, 3.75e-4
    depth = np.repeat(np.arange(0.2e-3, 8e-3, dx), 5)
    pressure = 8e9 * np.clip((4e-3 - depth) / 1e-3, 0.0, 1.0)
    assert shock_front(depth, pressure, 4e9, dx) == pytest.approx(3.5e-3, rel=1e-12)
    plateau, front = shock_state(depth, pressure, h0, dx)
    assert front == pytest.approx(3.5e-3, rel=1e-12) and plateau == pytest.approx(8e9, rel=1e-12)
    assert 3.5e-3 - SHOCK_MARGIN * h0 < 3e-3  # the ramp is left out of the plateau
    with pytest.raises(CaseError, match="no front inside the target"):
        shock_front(depth, np.full_like(depth, 8e9), 4e9, dx)  # the shock left the target
    with pytest.raises(CaseError, match="too close to measure a plateau"):
        shock_state(depth, 8e9 * (depth < 0.6e-3), h0, dx)


#: the built-in materials' (rho0 [kg/m^3], c0 [m/s], s [-]) (docs/VALIDATION.md's table)
HUGONIOT_CONSTANTS = {"aluminium": (RHO0, C0, S), "steel": (7900.0, 4600.0, 1.49)}
#: the planar cases of cases/planar_impact.toml's header: (flyer material, speed [m/s], --sets)
PLANAR_CASES = {
    "al_al_1": ("aluminium", 1000.0, []),
    "al_al_3.1": ("aluminium", 3100.0, ["bodies.flyer.velocity=[0.0, -3100.0]"]),
    "steel_al_1": ("steel", 1000.0, ["bodies.flyer.material=steel", "materials.steel.Y0=1e3"]),
    "steel_al_3.1": ("steel", 3100.0, ["bodies.flyer.material=steel", "materials.steel.Y0=1e3",
                                       "bodies.flyer.velocity=[0.0, -3100.0]"]),
}
EXPLICIT_SCHEMES = ("sav1", "sav2", "bal", "mon", "con")
def impedance_match(flyer: tuple, target: tuple, v: float) -> tuple[float, float]:
    """(pressure [Pa], shock speed [m/s]) in the target: the particle speed u
    where rho_t (c_t + s_t u) u = rho_f (c_f + s_f (v - u)) (v - u), by
    bracketing on [0, v]."""
    from scipy.optimize import brentq

    def shock(mat, u):
        rho0, c0, s = mat
        return rho0 * (c0 + s * u) * u

    u = brentq(lambda u: shock(target, u) - shock(flyer, v - u), 0.0, v, xtol=1e-12)
    return shock(target, u), target[1] + target[2] * u


def planar_params():
    """(scheme, case) pairs: the projection on 1 and 2 ranks, the explicit
    schemes serially (1 vs N ranks: test_schemes' short-impact test)."""
    out = []
    for case in PLANAR_CASES:
        out.append(pytest.param("projection", case))
        out += [pytest.param(scheme, case, marks=pytest.mark.skip_in_parallel) for scheme in EXPLICIT_SCHEMES]
    return out


@pytest.mark.parametrize("scheme, case_name", planar_params())
@pytest.mark.slow
def test_planar_impact_is_on_the_material_hugoniot(comm, tmp_path_factory, scheme, case_name):
    # The case file at its coarse resolution (dx = 0.25 mm) with the --sets of
    # its header: the plateau and the shock speed within 5 % of the state the
    # materials' own Hugoniots give (impedance match solved here from rho0,
    # c0, s), for the compressible projection with its defaults (the Hugoniot
    # relation and the shock dissipation [1.0, 1.5]) and for every explicit
    # scheme at its E37 step (measured: docs/VALIDATION.md).
    flyer, speed, sets = PLANAR_CASES[case_name]
    scheme_sets = [] if scheme == "projection" else [f"numerics.scheme={scheme}", "numerics.projection=incompressible",
                                                     "numerics.dt=1e-7"]
    metrics, outdir = planar_run(comm, tmp_path_factory, [*sets, *scheme_sets])
    pressure, shock_speed = impedance_match(HUGONIOT_CONSTANTS[flyer], HUGONIOT_CONSTANTS["aluminium"], speed)
    assert metrics["p_hugoniot_GPa"] == pytest.approx(pressure / 1e9, rel=1e-9)
    assert metrics["shock_speed_hugoniot_m_s"] == pytest.approx(shock_speed, rel=1e-9)
    print(f"planar impact {case_name}, {scheme}: plateau {metrics['p_plateau_GPa']:.3f} GPa "
          f"(Hugoniot {pressure / 1e9:.3f}), shock speed {metrics['shock_speed_m_s']:.0f} m/s "
          f"(Hugoniot {shock_speed:.0f})")
    assert metrics["shock_speed_m_s"] == pytest.approx(shock_speed, rel=0.05)
    assert metrics["p_plateau_GPa"] == pytest.approx(pressure / 1e9, rel=0.05)
    assert "d_cra_cm" not in metrics and "not_measured" not in metrics  # no projectile: no lengths
    if scheme == "projection":
        again = measure_run(outdir)  # sphpetsc measure
        assert all(again[key] == metrics[key] for key in SHOCK_METRICS)


def test_the_run_writes_the_shock_times(comm, mpi_tmp_path):
    # measure.shock_times are snapshot times whatever output.times says.
    case = load_case(REPO / "cases" / "planar_impact.toml", ["output.times=[2e-7, 1e-6]",
                                                             f"output.directory={mpi_tmp_path}"])
    assert Simulation(comm, case, mpi_tmp_path).output_times() == [2e-7, 5e-7, 1e-6]


@pytest.mark.parametrize("s", [0.0, S])
def test_stored_energy_is_the_work_of_the_pressure(s):
    # de/d(eta) = P / rho0 (de = -P d(1/rho)), e(0) = 0, on compression and expansion.
    from sphpetsc.materials.pressure_density import hugoniot_energy

    eta = np.linspace(-0.2, 0.4, 6001)
    args = (np.full_like(eta, BULK), np.full_like(eta, s))
    energy = hugoniot_energy(eta, *args, np.full_like(eta, RHO0))
    pressure, _ = hugoniot_pressure(eta, *args)
    assert np.allclose(np.gradient(energy, eta[1] - eta[0])[1:-1], pressure[1:-1] / RHO0,
                       rtol=1e-4, atol=1e-8 * BULK / RHO0)
    assert hugoniot_energy(np.zeros(1), *(a[:1] for a in args), np.full(1, RHO0))[0] == 0.0
    assert np.all(energy >= 0.0)
    relation = PressureDensity.of_materials("hugoniot" if s else "linear", [RHO0], [C0], [S])
    total = relation.stored_energy(np.full(3, 2.0), RHO0 / (1.0 - eta[[0, 3000, 6000]]), np.full(3, RHO0),
                                   np.zeros(3, int))
    assert total == pytest.approx(2.0 * energy[[0, 3000, 6000]].sum(), rel=1e-12)
