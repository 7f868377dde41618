"""The compressible projection's pressure-density relations (E24-E25) and
the Rankine-Hugoniot state they predict, and the planar impact that checks
the projection against it (cases/planar_impact.toml)."""
import numpy as np
import pytest

from sphpetsc.pressure_density import PressureDensity, compression, hugoniot_pressure, rankine_hugoniot

RHO0, C0, S = 2785.0, 5328.0, 1.338
BULK = RHO0 * C0 ** 2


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
