"""The annulus shape, the initial velocity fields and the collapse check
(sphpetsc/collapse.py) against the closed form."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from sphpetsc import collapse, geometry
from sphpetsc.config import case_from_dict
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
