"""Lattice generation (sphpetsc.setup.lattice): counts, mass, ids, contact gap."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphpetsc.setup.bodies import Body
from sphpetsc.setup.case import case_from_dict, load_case
from sphpetsc.errors import CaseError
from sphpetsc.setup.lattice import body_points, check_body, lattice, lattice_count

CASES = Path(__file__).resolve().parent.parent / "cases"


@pytest.fixture(scope="module")
def paper():
    return load_case(CASES / "howell_ball_steel_al.toml")


@pytest.fixture(scope="module")
def paper_particles(paper):
    return lattice(paper)


def test_counts(paper):
    dx = paper.numerics.dx
    plate, proj = paper.bodies
    assert lattice_count(plate, dx) == 20 * 500 == 10000
    n = lattice_count(proj, dx)
    expected = math.pi * proj.radius ** 2 / dx ** 2          # 7854
    assert abs(n - expected) / expected < 0.01
    assert n == 7860


def test_arrays(paper, paper_particles):
    p = paper_particles
    n = 10000 + 7860
    assert p["x"].shape == (n, 2) and p["u"].shape == (n, 2)
    for k in ("m", "rho0", "h0", "mat", "body", "gid"):
        assert p[k].shape == (n,), k
    assert p["x"].dtype == np.float64 and p["u"].dtype == np.float64
    assert p["mat"].dtype == np.int32 and p["body"].dtype == np.int32 and p["gid"].dtype == np.int64
    assert np.array_equal(p["gid"], np.arange(n))
    assert len(np.unique(p["gid"])) == n
    # body order, then row-major
    assert np.array_equal(p["body"], np.repeat([0, 1], [10000, 7860]))
    for b in (0, 1):
        xb = p["x"][p["body"] == b]
        order = np.lexsort((xb[:, 0], xb[:, 1]))            # by y, then x
        assert np.array_equal(order, np.arange(len(xb)))
    assert np.all(p["u"][p["body"] == 0] == 0.0)
    assert np.all(p["u"][p["body"] == 1] == [0.0, -3100.0])
    al, steel = paper.material_id("aluminium"), paper.material_id("steel")
    assert np.all(p["mat"][:10000] == al) and np.all(p["mat"][10000:] == steel)
    assert np.all(p["rho0"][:10000] == 2785.0) and np.all(p["rho0"][10000:] == 7900.0)
    assert np.allclose(p["h0"], 1.5e-4)
    # every particle inside its body, no duplicates
    x = p["x"]
    plate, proj = paper.bodies
    xp = x[:10000]
    assert np.all((xp > plate.lower) & (xp < plate.upper))
    assert np.all(np.hypot(*(x[10000:] - proj.centre).T) < proj.radius)
    assert len(np.unique(np.round(x / 1e-6).astype(np.int64), axis=0)) == n


def test_total_mass(paper, paper_particles):
    p = paper_particles
    dx = paper.numerics.dx
    assert np.allclose(p["m"], p["rho0"] * dx * dx)
    for b, body in enumerate(paper.bodies):
        mat = paper.materials[paper.material_id(body.material)]
        mass = p["m"][p["body"] == b].sum()
        exact = mat.rho0 * body.area
        # lattice error: at most the boundary cells, ~ perimeter * dx
        if body.shape == "rectangle":
            assert mass == pytest.approx(exact, rel=1e-12)
        else:
            assert abs(mass - exact) <= mat.rho0 * 2 * math.pi * body.radius * dx
            assert abs(mass - exact) / exact < 0.01


def test_no_overlap_at_contact(paper, paper_particles):
    p = paper_particles
    dx = paper.numerics.dx
    plate = p["x"][p["body"] == 0]
    proj = p["x"][p["body"] == 1]
    d, _ = cKDTree(plate).query(proj)
    assert d.min() >= dx * (1 - 1e-9)
    assert d.min() == pytest.approx(dx, rel=1e-9)        # touching: exactly one spacing across
    # and within each body the nearest neighbour is dx
    dd, _ = cKDTree(proj).query(proj, k=2)
    assert np.allclose(dd[:, 1], dx)


def test_coarse_counts():
    case = load_case(CASES / "howell_ball_al_al_coarse.toml")
    p = lattice(case)
    assert np.bincount(p["body"]).tolist() == [1600, 1264]
    assert np.all(p["mat"] == 0)


def _brute_disk(cx, cy, r, dx):
    n = int(math.ceil(r / dx)) + 2
    i = np.arange(-n, n)
    oi = (i + 0.5) * dx
    ox, oy = np.meshgrid(oi, oi)                 # rows of y, x within a row
    inside = ox * ox + oy * oy < r * r
    return np.column_stack([cx + ox[inside], cy + oy[inside]])


@pytest.mark.parametrize("r,dx", [(0.005, 1e-4), (0.005, 2.5e-4), (1.0, 0.3), (0.75, 0.5), (0.5, 1.0),
                                  (0.5 * math.sqrt(2) + 1e-12, 1.0), (3.0, 0.1), (1e-3, 7e-5),
                                  (0.25 * math.sqrt(2), 1.0)])
def test_disk_matches_brute_force(r, dx):
    body = Body(name="d", shape="disk", material="steel", centre=(0.1, -0.2), radius=r)
    brute = _brute_disk(0.1, -0.2, r, dx)
    assert lattice_count(body, dx) == len(brute)
    if len(brute):
        assert np.array_equal(body_points(body, dx), brute)


def test_rectangle_counts_exact():
    for lo, hi, dx, n in [((-0.025, -0.002), (0.025, 0.0), 1e-4, (500, 20)),
                          ((0.0, 0.0), (1.0, 1.0), 0.1, (10, 10)),
                          ((0.0, 0.0), (1.0, 0.05), 0.1, (10, 0)),
                          ((0.0, 0.0), (1.0, 0.06), 0.1, (10, 1)),
                          ((0.3, 0.7), (1.0, 1.3), 0.1, (7, 6))]:
        body = Body(name="r", shape="rectangle", material="steel", lower=lo, upper=hi)
        assert lattice_count(body, dx) == n[0] * n[1], (lo, hi, dx)


def test_empty_body_error():
    body = Body(name="pebble", shape="disk", material="steel", centre=(0.0, 0.0), radius=0.4e-4)
    assert lattice_count(body, 1e-4) == 0
    with pytest.raises(CaseError) as info:
        check_body(body, 1e-4)
    msg = str(info.value)
    assert msg.startswith("bodies.pebble: no particles at dx=0.0001") and "numerics.dx" in msg
    assert "\n" not in msg
    # the same error from the case validation
    data = {"numerics": {"dx": 1e-4, "dt": 1e-9, "t_end": 1e-6},
            "bodies": [{"name": "pebble", "shape": "disk", "material": "steel", "centre": [0, 0],
                        "radius": 0.4e-4}]}
    with pytest.raises(CaseError) as info2:
        case_from_dict(data)
    assert str(info2.value) == msg


def test_too_many_particles():
    body = Body(name="big", shape="disk", material="steel", centre=(0.0, 0.0), radius=1.0)
    with pytest.raises(CaseError, match="bodies.big: about"):
        lattice_count(body, 1e-6)
    body = Body(name="slab", shape="rectangle", material="steel", lower=(0.0, 0.0), upper=(1e300, 1.0))
    with pytest.raises(CaseError, match="bodies.slab: about"):
        lattice_count(body, 1e-3)
