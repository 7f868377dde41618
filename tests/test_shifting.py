"""Particle shifting (sphpetsc.schemes.shifting): no shift on a regular lattice, a
crowded pair pushed apart, fields carried exactly for linear fields, and the
case setting's checks."""
import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.core import operators as op
from sphpetsc.schemes import shifting
from sphpetsc.setup.case import case_from_dict
from sphpetsc.errors import CaseError
from sphpetsc.schemes.projection import field_carry
from sphpetsc.setup.blocks import distribute, lattice_block
from sph_setup import gather_by_gid

DX = 1e-4


def _setup(comm, lat):
    mgr, p = distribute(comm, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    return mgr, p, g, p.m / p.rho


def test_no_shift_inside_a_regular_lattice(comm):
    mgr, p, g, vol = _setup(comm, lattice_block(20, DX))
    grad_c = op.concentration_gradient(g, vol)
    inner = np.all(np.abs(p.x[: p.n_owned]) < 9.5 * DX - 3.5 * DX, axis=1)
    assert np.abs(grad_c[inner]).max() < 1e-9 / DX  # zero by the lattice's symmetry
    # at the surface it points into the body (x . grad C < 0)
    outer = np.any(np.abs(p.x[: p.n_owned]) > 9.0 * DX, axis=1)
    assert np.all(np.einsum("ak,ak->a", p.x[: p.n_owned][outer], grad_c[outer]) < 0)


def test_a_crowded_pair_is_pushed_apart(comm):
    # Two neighbours in the middle of a lattice moved to 0.3 dx apart: the shift
    # moves each away from the other (along the pair), and no more than the cap.
    lat = lattice_block(16, DX)
    x = lat["x"]
    a, b = sorted(np.flatnonzero(np.hypot(x[:, 0], x[:, 1] - 0.5 * DX) < 0.6 * DX)[:2])
    mid = 0.5 * (x[a] + x[b])
    x[a], x[b] = mid + 0.15 * (x[a] - mid) / np.linalg.norm(x[a] - mid) * DX, \
        mid + 0.15 * (x[b] - mid) / np.linalg.norm(x[b] - mid) * DX
    mgr, p, g, vol = _setup(comm, lat)
    n = p.n_owned
    h = p.h
    dr = shifting.shift_vectors(g, vol, h, np.full(n, 0.1 * DX * DX), np.zeros(n, bool))
    dr_all = gather_by_gid(comm, p, dr, len(x))
    if comm.rank == 0:
        sep = x[a] - x[b]
        assert np.dot(dr_all[a] - dr_all[b], sep) > 0  # apart
        assert np.linalg.norm(dr_all, axis=1).max() <= shifting.MAX_SHIFT_OVER_H * 1.5 * DX * (1 + 1e-12)
    frozen = shifting.shift_vectors(g, vol, h, np.full(n, 0.1 * DX * DX), np.ones(n, bool))
    assert np.all(frozen == 0.0)


def _carry(mgr, p, g, vol, dr, conservative=False):
    """The fields u, S carried by the shifts ``dr`` (projection.field_carry)."""
    increment = field_carry(mgr, g, vol, p.m, dr, "conservative" if conservative else "taylor")
    return shifting.shifted_fields({"u": p.u, "S": p.S}, increment, p.n_owned)


def _linear_fields(p):
    A = np.array([[3.0, -1.5], [0.7, 2.0]]) * 1e5
    B = np.array([[1e12, 2e12], [-3e12, 5e11], [7e11, 1e11]])
    p.u[:] = p.x @ A.T + 10.0
    p.S[:] = p.x @ B.T
    return A, B


def test_shifted_fields_are_exact_for_linear_fields(comm):
    mgr, p, g, vol = _setup(comm, lattice_block(16, DX, jitter=0.2))
    A, B = _linear_fields(p)
    rng = np.random.default_rng(5)
    dr = 0.05 * DX * rng.uniform(-1, 1, (p.n_owned, 2))
    moved = _carry(mgr, p, g, vol, dr)
    x1 = p.x[: p.n_owned] + dr
    assert np.abs(moved["u"] - (x1 @ A.T + 10.0)).max() < 1e-10 * np.abs(p.u).max()
    assert np.abs(moved["S"] - x1 @ B.T).max() < 1e-10 * np.abs(p.S).max()


def test_conservative_carry_keeps_the_mass_weighted_sums(comm):
    # Random shifts of a jittered lattice carrying linear u and S: the conservative
    # carry keeps sum m u and sum m S to round-off on any number of ranks, where the
    # Taylor carry changes the momentum by sum m dr . grad u.
    mgr, p, g, vol = _setup(comm, lattice_block(16, DX, jitter=0.2))
    _linear_fields(p)
    n = p.n_owned
    rng = np.random.default_rng(comm.rank + 7)
    dr = 0.05 * DX * rng.uniform(-1, 1, (n, 2))

    def total(f):
        return comm.allreduce((p.m[:n, None] * f.reshape(n, -1)).sum(axis=0))

    before_u, before_s = total(p.u[:n]), total(p.S[:n])
    kept = _carry(mgr, p, g, vol, dr, conservative=True)
    assert np.abs(total(kept["u"]) - before_u).max() < 1e-13 * total(np.abs(p.u[:n])).max()
    assert np.abs(total(kept["S"]) - before_s).max() < 1e-13 * total(np.abs(p.S[:n])).max()
    assert np.abs(kept["u"] - p.u[:n]).max() > 1.0  # it does carry the fields
    taylor = _carry(mgr, p, g, vol, dr)
    assert np.abs(total(taylor["u"]) - before_u).max() > 1e-9 * total(np.abs(p.u[:n])).max()


def test_a_shift_carries_the_fields_within_each_body(comm):
    # Two bodies in contact (the halves of a jittered lattice), of two densities, and
    # moving along the contact in opposite directions with different linear fields: the
    # carry over the pairs within each body keeps each body's uniform density and gives
    # each body's own linear u at the moved positions, the contact rows included. Over
    # all pairs the contact rows take the other body's values.
    lat = lattice_block(16, DX, jitter=0.2)
    right = lat["x"][:, 0] > 0
    lat["body"][right] = 1
    mgr, p, g, vol = _setup(comm, lat)
    n, body = p.n_owned, p.arrays["body"]
    A = np.where(body[:, None, None] == 1, [[1e5, 2e5], [-3e5, 0.5e5]], [[-2e5, 1e5], [0.4e5, 3e5]])
    p.u[:] = np.einsum("akj,aj->ak", A, p.x) + np.where(body[:, None] == 1, [0.0, -500.0], [0.0, 500.0])
    p.rho[:] = np.where(body == 1, 7850.0, 2785.0)
    p.m[:] = p.rho * DX * DX  # each body's particles of one lattice volume
    vol = p.m / p.rho
    rng = np.random.default_rng(3 + comm.rank)
    dr = 0.05 * DX * rng.uniform(-1, 1, (n, 2))
    gb = g.within(body)
    carry = shifting.taylor_carry(gb, vol, dr, op.gradient_correction(gb, vol))
    moved = shifting.shifted_fields({"u": p.u, "rho": p.rho}, carry, n)
    x1 = p.x[:n] + dr
    exact = np.einsum("akj,aj->ak", A[:n], x1) + np.where(body[:n, None] == 1, [0.0, -500.0], [0.0, 500.0])
    assert np.abs(moved["u"] - exact).max() < 1e-9 * np.abs(p.u).max()
    assert np.array_equal(moved["rho"], p.rho[:n])
    across = shifting.taylor_carry(g, vol, dr, op.gradient_correction(g, vol))
    mixed = shifting.shifted_fields({"rho": p.rho}, across, n)["rho"]
    assert comm.allreduce(np.abs(mixed - p.rho[:n]).max(), op=MPI.MAX) > 10.0


def _case(**numerics):
    return {"numerics": {"dx": 1e-4, "dt": 1e-9, "t_end": 1e-6, **numerics},
            "bodies": [{"name": "b", "shape": "disk", "material": "aluminium", "centre": [0, 0],
                        "radius": 1e-3, "velocity": [0, 0]}]}


def test_shifting_setting_and_its_checks():
    assert case_from_dict(_case()).numerics.shifting == 0.0
    assert case_from_dict(_case(shifting=1.0)).numerics.shifting == 1.0
    with pytest.raises(CaseError, match=r"^numerics.shifting: must be in \[0, 10\]"):
        case_from_dict(_case(shifting=-1.0))
    # aluminium: c_s = 3148 m/s, h0 = 0.15 mm: A c_s dt / h0 = 0.52 at A = 10, dt = 2.5 ns
    with pytest.raises(CaseError, match=r"^numerics.shifting: A c_s dt / h0 = 0.525 for materials.aluminium"):
        case_from_dict(_case(shifting=10.0, dt=2.5e-9))
    assert case_from_dict(_case(shifting_form="delta_plus")).numerics.shifting_form == "delta_plus"
    with pytest.raises(CaseError, match=r"^numerics.shifting_form: "):
        case_from_dict(_case(shifting_form="lind"))
    assert case_from_dict(_case()).numerics.shift_carry == "taylor"
    assert case_from_dict(_case(shift_carry="conservative")).numerics.shift_carry == "conservative"
    with pytest.raises(CaseError, match=r"^numerics.shift_carry: must be one of 'taylor', 'conservative'"):
        case_from_dict(_case(shift_carry="ale"))


def test_delta_plus_pushes_a_pair_harder_and_shifts_the_surface_along_it(comm):
    # A 16 x 16 lattice with a pair 0.3 dx apart in the bulk and one surface particle
    # (middle of the x = max edge) moved 0.2 dx along the edge: delta-plus separates the pair
    # faster than the Fickian form, and shifts the surface particle along the edge only (its
    # normal from the moment matrix, about (1, 0) there), where the Fickian form leaves it.
    n_side = 16
    lat = lattice_block(n_side, DX)
    x = lat["x"]
    k = (n_side // 2) * n_side + n_side // 2
    x[k, 1] += 0.7 * DX  # 0.3 dx below its neighbour k + 1
    edge = (n_side - 1) * n_side + n_side // 2  # on the x = max edge
    x[edge, 1] += 0.2 * DX
    mgr, p, g, vol = _setup(comm, lat)
    n = p.n_owned
    surface = np.abs(p.x[:n, 0]) > (n_side / 2 - 1) * DX  # the x = +-max layers
    normals = gather_by_gid(comm, p, op.surface_normal(g, vol), len(x))
    assert np.abs(np.abs(normals[edge]) - [1.0, 0.0]).max() < 0.01  # 0.004 off: its neighbours are not symmetric
    shifts = {}
    for form in ("fickian", "delta_plus"):
        dr = shifting.shift_vectors(g, vol, p.h, np.full(n, 0.01 * DX * DX), surface, form, DX)
        shifts[form] = gather_by_gid(comm, p, dr, len(x))
    apart = {form: (dr[k] - dr[k + 1])[1] for form, dr in shifts.items()}  # k moves down, k + 1 up
    assert apart["delta_plus"] < 1.2 * apart["fickian"] < 0.0
    assert np.all(shifts["fickian"][edge] == 0.0)
    assert shifts["delta_plus"][edge, 1] < 0.0  # back towards its place on the edge
    assert abs(shifts["delta_plus"][edge, 0]) < 0.01 * abs(shifts["delta_plus"][edge, 1])


def test_delta_plus_leaves_debris_where_it_is(comm):
    # A line of four particles (debris, a jet's tip: div r < 1) beside a lattice: its
    # grad C points back along the line, yet delta-plus does not move it.
    lat = lattice_block(12, DX)
    n0 = len(lat["x"])
    line = np.stack([np.arange(4) * DX + 20 * DX, np.zeros(4)], axis=1)
    lat = {k: np.concatenate([v, v[:4]]) for k, v in lat.items()}
    lat["x"][n0:] = line
    lat["gid"] = np.arange(len(lat["x"]), dtype=np.int64)
    mgr, p, g, vol = _setup(comm, lat)
    n = p.n_owned
    dr = shifting.shift_vectors(g, vol, p.h, np.full(n, 0.01 * DX * DX), np.ones(n, bool), "delta_plus", DX)
    everyone = gather_by_gid(comm, p, dr, len(lat["x"]))
    grad_c = gather_by_gid(comm, p, op.concentration_gradient(g, vol), len(lat["x"]))
    assert np.abs(grad_c[n0]).max() > 0.0 and np.all(everyone[n0:] == 0.0)
