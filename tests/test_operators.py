"""SPH operators on lattice patches with analytic fields, and 1-rank vs
2-rank agreement of every operator."""
import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.core import kernel
from sphpetsc.core import operators as op
from sphpetsc.schemes.surface import free_surface
from sphpetsc.setup.blocks import RHO0, distribute, lattice_block
from sph_setup import gather_by_gid, on_full_list

DX = 1e-4


def _interior(p, n_side, dx, margin=3.5):
    """Owned particles at least ``margin`` dx (> 2h + skin) from the patch edge."""
    half = (n_side - 1) / 2 * dx
    x = p.x[: p.n_owned]
    return np.all(np.abs(x) < half - margin * dx, axis=1)


def _moment(g, vol):
    """Discrete moment matrix M_a = -sum_b V_b r_ab (x) grad_a W_ab (the identity
    for a continuous kernel); the difference-form gradient of a linear field
    A x is exactly A M_a."""
    t = -np.einsum("pi,pj->pij", g.rij, g.gradw)
    vi, vj = vol[g.i][:, None, None], vol[g.j][:, None, None]
    m = np.zeros((g.n, 2, 2))
    np.add.at(m, g.i, t * vj)
    owned_j = g.j < g.n
    np.add.at(m, g.j[owned_j], (t * vi)[owned_j])
    return m


def test_difference_gradient_exact_for_linear_fields(comm):
    mgr, p = distribute(comm, lattice_block(24, DX), 0.5 * DX)
    A = np.array([[3.0, -1.5], [0.7, 2.0]]) * 1e5  # 1/s
    u = p.x @ A.T + np.array([10.0, -4.0])
    vol = p.m / p.rho
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    grad = op.velocity_gradient(g, u, vol)
    M = _moment(g, vol)
    # Exact to round-off everywhere for the A M form, zero for a constant field.
    assert np.allclose(grad, np.einsum("ik,akj->aij", A, M), rtol=0, atol=1e-9 * np.abs(A).max())
    assert np.abs(op.velocity_gradient(g, np.ones_like(u) * 7.0, vol)).max() == 0.0
    # In the interior M = I up to the lattice error of the kernel at h = 1.5 dx.
    inner = _interior(p, 24, DX)
    assert np.abs(M[inner] - np.eye(2)).max() < 1e-2  # measured: 6.7e-3 on the diagonal
    off = np.abs(M[inner][:, 0, 1]).max()
    assert off < 1e-12  # by the lattice's symmetry


def _surface_layer(p, n_side, dx):
    """Owned particles of the outermost lattice row or column of an n x n block."""
    half = (n_side - 1) / 2 * dx
    return np.any(np.abs(p.x[: p.n_owned]) > half - 0.5 * dx, axis=1)


@pytest.mark.parametrize("smoothing", list(kernel.KERNELS))
@pytest.mark.parametrize("shape,jitter", [("block", 0.0), ("block", 0.2), ("disk", 0.1)])
def test_corrected_gradient_exact_for_linear_fields_at_every_particle(comm, smoothing, shape, jitter):
    # The kernel-gradient correction: (grad u) M^-1 = A for u = A x + c at every
    # particle, surfaces and corners included, for every kernel, on a lattice
    # and on jittered particles; the difference form alone falls short at the
    # surface (the truncated support).
    n_side = 20
    mgr, p = distribute(comm, lattice_block(n_side, DX, jitter=jitter, disk=shape == "disk"), 0.5 * DX)
    A = np.array([[3.0, -1.5], [0.7, 2.0]]) * 1e5  # 1/s
    u = p.x @ A.T + np.array([10.0, -4.0])
    vol = p.m / p.rho
    g = op.PairGeometry(mgr.pairs, p.x, p.h, smoothing=kernel.KERNELS.get(smoothing)())
    corrected = op.velocity_gradient(g, u, vol, op.gradient_correction(g, vol))
    assert np.abs(corrected - A).max() < 1e-10 * np.abs(A).max()
    assert np.abs(op.velocity_gradient(g, np.full_like(u, 7.0), vol, op.gradient_correction(g, vol))).max() == 0.0
    if shape == "block" and jitter == 0.0 and comm.allreduce(p.n_owned) == n_side * n_side:
        plain = op.velocity_gradient(g, u, vol)
        outer = _surface_layer(p, n_side, DX)
        ratio = comm.allreduce(np.min(np.diagonal(plain[outer] / A, axis1=1, axis2=2), initial=np.inf), op=MPI.MIN)
        assert ratio < 0.75  # the outermost layer sees well under the true gradient (about half of it)


def test_gradient_correction_keeps_the_difference_form_where_the_moment_is_singular(comm):
    # Particles on one line: M has rank 1 (det 0), so the correction is the identity there.
    if comm.size > 1:
        pytest.skip("a single row of particles: one rank")
    lat = lattice_block(6, DX)
    keep = np.abs(lat["x"][:, 1] - lat["x"][0, 1]) < 1e-12
    mgr, p = distribute(comm, {k: v[keep] for k, v in lat.items()}, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    assert np.array_equal(op.gradient_correction(g, p.m / p.rho), np.broadcast_to(np.eye(2), (p.n_owned, 2, 2)))


def test_symmetric_gradient_and_divergence_linear(comm):
    # E10/E11 on an interior point with a symmetric neighbourhood: sum grad W = 0,
    # so they reduce to the moment form g . M (exact to round-off).
    mgr, p = distribute(comm, lattice_block(24, DX), 0.5 * DX)
    gvec = np.array([2.0e6, -3.0e6])
    a = p.x @ gvec + 5.0
    u = p.x @ np.array([[1.0, 2.0], [-0.5, 3.0]]).T * 1e4
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    vol = p.m / p.rho
    M = _moment(g, vol)
    inner = _interior(p, 24, DX)
    grad = op.gradient(g, a, p.rho, p.m)
    assert np.allclose(grad[inner], np.einsum("k,akj->aj", gvec, M[inner]), rtol=1e-10, atol=0)
    div = op.divergence(g, u, p.rho, p.m)
    want = np.einsum("ik,aki->a", np.array([[1.0, 2.0], [-0.5, 3.0]]) * 1e4, M)
    assert np.allclose(div[inner], want[inner], rtol=1e-10)


def test_continuity_uniform_dilatation(comm):
    # u = eps x: drho/dt = -rho eps tr(M) exactly, = -2 rho eps in the continuum.
    mgr, p = distribute(comm, lattice_block(24, DX), 0.5 * DX)
    eps = 1e4
    u = eps * p.x
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    vol = p.m / p.rho
    drho = op.continuity(g, u, p.rho, vol)
    M = _moment(g, vol)
    n = p.n_owned
    assert np.allclose(drho, -p.rho[:n] * eps * np.trace(M, axis1=1, axis2=2), rtol=1e-12)
    inner = _interior(p, 24, DX)
    assert np.allclose(drho[inner], -2.0 * RHO0 * eps, rtol=1e-2)  # lattice error 6.7e-3
    # Position divergence: dim in the interior, lower at the free surface.
    divr = op.position_divergence(g, vol)
    assert np.allclose(divr[inner], 2.0, rtol=1e-2)
    if n:
        assert divr[~inner].min() < 1.5


def _laplacian_errors(comm, n_side, length=1.2e-3):
    """(signed lattice error on a quadratic, truncation error on sin*cos) of E12
    in the interior of an n_side^2 patch of side ``length``."""
    dx = length / n_side
    mgr, p = distribute(comm, lattice_block(n_side, dx), 0.5 * dx)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    inner = _interior(p, n_side, dx, margin=4.0)
    quad = 1e6 * (p.x[:, 0] ** 2 + 2.0 * p.x[:, 1] ** 2)  # div((1/rho) grad) = 6e6 / rho
    lap_q = op.laplacian(g, quad, p.m, p.rho)[inner] / (6e6 / RHO0) - 1.0
    lattice = comm.allreduce(float(lap_q.mean()) if len(lap_q) else 0.0, op=MPI.MAX)
    spread = comm.allreduce(float(np.ptp(lap_q)) if len(lap_q) else 0.0, op=MPI.MAX)
    k = np.pi / length
    a = np.sin(k * p.x[:, 0]) * np.cos(k * p.x[:, 1])
    exact = -2 * k * k * a[: p.n_owned] / RHO0
    lap = op.laplacian(g, a, p.m, p.rho)
    trunc = np.abs(lap[inner] - (1 + lattice) * exact[inner]).max(initial=0.0) / (2 * k * k / RHO0)
    return lattice, spread, comm.allreduce(trunc, op=MPI.MAX)


def test_laplacian_quadratic_and_convergence(comm):
    # With h/dx fixed, E12 reproduces a quadratic up to a resolution-independent
    # lattice constant (the same at every dx); what is left for a smooth field,
    # the truncation error, falls with dx (observed order printed, expected 2).
    sizes = [24, 48, 96]
    res = [_laplacian_errors(comm, n) for n in sizes]
    lattice = [r[0] for r in res]
    trunc = [r[2] for r in res]
    orders = [np.log(trunc[k] / trunc[k + 1]) / np.log(2) for k in range(len(sizes) - 1)]
    print(f"E12: lattice constant {lattice}, truncation errors {trunc}, observed orders {orders}")
    assert max(abs(v) for v in lattice) < 1e-2
    assert max(r[1] for r in res) < 1e-10  # the quadratic's error is uniform in the interior
    assert np.ptp(lattice) < 1e-10
    assert min(orders) > 1.5


def _all_operators(mgr, p):
    """Every operator on smooth but non-trivial fields (owned values)."""
    x = p.x
    u = np.stack([np.sin(3e3 * x[:, 1]) * 50.0, np.cos(2e3 * x[:, 0]) * 30.0], axis=1)
    a = 1e9 * np.cos(4e3 * x[:, 0] + 1e3 * x[:, 1])
    s = np.stack([a, -0.5 * a, 0.3 * a], axis=1)
    rho = RHO0 * (1 + 0.05 * np.sin(5e3 * x[:, 0]))
    vol = p.m / rho
    g = op.PairGeometry(mgr.pairs, x, p.h)
    return {
        "velocity_gradient": op.velocity_gradient(g, u, vol).reshape(p.n_owned, 4),
        "continuity": op.continuity(g, u, rho, vol),
        "divergence": op.divergence(g, u, rho, p.m),
        "gradient": op.gradient(g, a, rho, p.m),
        "stress_divergence": op.stress_divergence(g, s, rho, p.m),
        "laplacian": op.laplacian(g, a, p.m, rho),
        "pressure_velocity": op.pressure_velocity(g, a, rho, p.m, 1e-9),
        "pressure_velocity_symmetric": op.pressure_velocity(g, a, rho, p.m, 1e-9, "symmetric"),
        "position_divergence": op.position_divergence(g, vol),
    }


@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="compares all ranks with one: the same run on one "
                    "process (run under mpirun -n 2)")
def test_operators_same_on_one_and_all_ranks(comm):
    lat = lattice_block(26, DX, jitter=0.25, seed=7)
    n_global = len(lat["gid"])
    mgr, p = distribute(comm, lat, 0.5 * DX)
    mgr1, p1 = distribute(MPI.COMM_SELF, lat, 0.5 * DX)
    par = _all_operators(mgr, p)
    ser = _all_operators(mgr1, p1)
    for name in par:
        got = gather_by_gid(comm, p, par[name], n_global)
        want = np.empty_like(got)
        want[p1.gid[: p1.n_owned]] = ser[name]
        scale = np.abs(want).max()
        assert np.abs(got - want).max() <= 1e-12 * scale, name


def test_symmetric_forms_conserve_momentum(comm):
    # sum_a m_a T_a = 0 and sum_a m_a u^_a = 0 (no boundaries, any fields).
    lat = lattice_block(20, DX, jitter=0.3, seed=3)
    mgr, p = distribute(comm, lat, 0.5 * DX)
    ops = _all_operators(mgr, p)
    n = p.n_owned
    for name in ("stress_divergence", "pressure_velocity", "pressure_velocity_symmetric"):
        local = (p.m[:n, None] * ops[name]).sum(axis=0)
        total = np.empty(2)
        comm.Allreduce(local, total, op=MPI.SUM)
        scale = comm.allreduce(float(np.abs(p.m[:n, None] * ops[name]).sum()), op=MPI.SUM)
        assert np.abs(total).max() < 1e-13 * scale, name


def test_pair_sums_match_unbuffered_add(comm):
    # The pair list's sparse-product sums against np.add.at: t f_j into i and
    # sign t f_i into j, for even and odd terms and f = 1; the ghost end j of
    # a pair adds nothing.
    mgr, p = distribute(comm, lattice_block(18, DX, jitter=0.3, seed=5), 0.5 * DX)
    pairs, n = mgr.pairs, p.n_owned
    rng = np.random.default_rng(comm.rank)
    t, f = rng.normal(size=len(pairs)), rng.normal(size=p.n_total)
    for sign in (1.0, -1.0):
        for values in (f, None):
            fv = np.ones(p.n_total) if values is None else values
            want = np.zeros(p.n_total)
            np.add.at(want, pairs.i, t * fv[pairs.j])
            np.add.at(want, pairs.j, sign * t * fv[pairs.i])
            got = pairs.pair_sum(t, values, sign)
            assert got.shape == (n,)
            assert np.allclose(got, want[:n], rtol=1e-13, atol=1e-13 * np.abs(want).max())
    # A subset's sums (its own pattern; the parent's is untouched by them).
    keep = np.flatnonzero(rng.random(len(pairs)) < 0.6)
    sub = pairs.subset(keep)
    want = np.zeros(p.n_total)
    np.add.at(want, pairs.i[keep], t[keep] * f[pairs.j[keep]])
    np.add.at(want, pairs.j[keep], t[keep] * f[pairs.i[keep]])
    whole = pairs.pair_sum(t, f)
    assert np.allclose(sub.pair_sum(t[keep], f), want[:n], rtol=1e-13, atol=1e-13 * np.abs(want).max())
    assert np.array_equal(pairs.pair_sum(t, f), whole)
    with pytest.raises(ValueError, match="pair term"):
        pairs.pair_sum(t[keep], f)  # a term per pair of another list


def test_moved_geometry_equals_geometry_at_moved_positions(comm):
    mgr, p = distribute(comm, lattice_block(16, DX, jitter=0.2, seed=9), 0.5 * DX)
    rng = np.random.default_rng(4)
    u = rng.normal(0.0, 500.0, p.x.shape)  # m/s
    mgr.update_arrays([u], p.n_owned)  # ghosts carry their owners' velocities
    dt = 2e-8  # moves ~1e-5 m = 0.1 dx
    g0 = op.PairGeometry(mgr.pairs, p.x, p.h)
    assert np.array_equal(g0.rdotg, g0.dot_grad(g0.rc))  # computed once, kept
    moved = g0.moved(g0.differences(u), dt)
    direct = op.PairGeometry(mgr.pairs, p.x + dt * u, p.h)
    for name in ("rc", "r", "gc", "rdotg"):  # rdotg at the moved positions, not g0's
        a, b = np.asarray(getattr(moved, name)), np.asarray(getattr(direct, name))
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max()), name
    assert np.abs(moved.rc[0] - g0.rc[0]).max() > 1e-7  # the pairs did move


def test_pressure_velocity_forms(comm):
    # Equal densities: the consistent form is E21 (to round-off); it differs
    # only on particles with a neighbour of another density.
    mgr, p = distribute(comm, lattice_block(20, DX, jitter=0.2, seed=2), 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    pressure = 1e9 * (1.0 + np.sin(4e3 * p.x[:, 0]))
    rho = np.full(p.n_total, RHO0)
    a = op.pressure_velocity(g, pressure, rho, p.m, 1e-9)
    b = op.pressure_velocity(g, pressure, rho, p.m, 1e-9, "symmetric")
    assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()
    rho = np.where(p.x[:, 0] > 0, 7900.0, RHO0)
    m = rho * DX * DX
    ri, rj = g.ends(rho)
    cross = ri != rj
    near = np.zeros(p.n_total, bool)
    near[g.i[cross]] = near[g.j[cross]] = True
    a = op.pressure_velocity(g, pressure, rho, m, 1e-9)
    b = op.pressure_velocity(g, pressure, rho, m, 1e-9, "symmetric")
    inner = ~near[: p.n_owned]
    assert np.allclose(a[inner], b[inner], rtol=1e-12, atol=1e-12 * np.abs(b).max())
    assert np.abs(a[~inner] - b[~inner]).max() > 0.1 * np.abs(b[~inner]).max()
    with pytest.raises(ValueError, match="pressure gradient form"):
        op.pressure_velocity(g, pressure, rho, m, 1e-9, "E21")


def test_pressure_velocity_pair_coefficients():
    # One aluminium-steel pair at uniform P: E21's impulse is
    # (1/rho_a^2 + 1/rho_b^2) (rho_a + rho_b)^2 / 8 times the consistent one,
    # whose coefficient 8 / (rho_a + rho_b)^2 is the E12 weight's.
    lat = {k: v[:2] for k, v in lattice_block(2, DX).items()}
    lat["x"] = np.array([[0.0, 0.0], [0.8 * DX, 0.0]])
    mgr, p = distribute(MPI.COMM_SELF, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    rho = np.array([RHO0, 7900.0])
    m = rho * DX * DX
    uniform = np.full(2, 1e9)
    a = op.pressure_velocity(g, uniform, rho, m, 1e-9)
    b = op.pressure_velocity(g, uniform, rho, m, 1e-9, "symmetric")
    ratio = (1 / rho[0] ** 2 + 1 / rho[1] ** 2) * (rho[0] + rho[1]) ** 2 / 8
    assert abs(ratio - 2.07) < 0.01
    assert np.allclose(b, ratio * a, rtol=1e-12, atol=0)
    # the consistent impulse m_a m_b 8 P / (rho_a + rho_b)^2 grad W, the E12 pair weight's coefficient
    want = -1e-9 * m[1] * 8e9 / (rho.sum() ** 2) * np.array([c[0] for c in g.gc])
    assert np.allclose(a[0], want, rtol=1e-12, atol=0)
    assert np.allclose(m[0] * a[0], -m[1] * a[1], rtol=1e-12, atol=0)  # momentum


def test_sums_within_the_support_are_bitwise_those_over_all_pairs(comm):
    # The pairs outside 2 h_ab + margin (the Verlet skin) contribute exact
    # zeros, at x^n and at positions moved by less than the margin, so every
    # operator on the subset equals the one on all pairs bit for bit.
    mgr, p = distribute(comm, lattice_block(18, DX, jitter=0.2, seed=3), 0.5 * DX)
    rng = np.random.default_rng(7 + comm.rank)
    u = rng.normal(0.0, 300.0, p.x.shape)
    mgr.update_arrays([u], p.n_owned)
    s = rng.normal(0.0, 1e8, (p.n_total, 3))
    pressure = rng.normal(0.0, 1e9, p.n_total)
    dt = 2e-9
    full = op.PairGeometry(mgr.pairs, p.x, p.h)
    reach = 2.0 * dt * np.sqrt((u * u).sum(1)).max()
    part = op.PairGeometry(mgr.pairs, p.x, p.h, margin=1.01 * reach)
    assert len(part.pairs) < 0.9 * len(mgr.pairs)  # the skin is left out
    vol = p.m / p.rho
    for g in (full, part):
        assert g.pairs.n_owned == p.n_owned
    pairs_of = {}
    for name, g in (("full", full), ("part", part)):
        moved = g.moved(g.differences(u), dt)
        w = op.laplacian_weights(moved, p.m, p.rho)
        pairs_of[name] = [op.velocity_gradient(g, u, vol), op.stress_divergence(g, s, p.rho, p.m),
                          op.continuity(moved, u, p.rho, vol), op.position_divergence(moved, vol),
                          op.pressure_velocity(moved, pressure, p.rho, p.m, dt),
                          op.weighted_laplacian(moved, w, pressure, p.m), on_full_list(moved, w, len(mgr.pairs))]
    for a, b in zip(pairs_of["full"], pairs_of["part"]):
        assert np.array_equal(a, b)
    # The pair gathers the step shares between E12, E21 and the density update
    # give the same sums as the operators' own.
    rho_sum, p_ends = moved.sum_ends(p.rho), moved.ends(pressure)
    w = op.laplacian_weights(moved, p.m, p.rho, rho_sum=rho_sum)
    shared = [op.pressure_velocity(moved, pressure, p.rho, p.m, dt, rho_sum=rho_sum, p_ends=p_ends),
              op.weighted_laplacian(moved, w, pressure, p.m, a_ends=p_ends), on_full_list(moved, w, len(mgr.pairs))]
    for a, b in zip(pairs_of["part"][4:], shared):
        assert np.array_equal(a, b)


def _within_support(pairs, x, h, margin):
    """Indices (into ``pairs``) of the pairs closer than h_a + h_b + margin, by
    a direct distance test (the reference for the cut)."""
    r = np.hypot(*(x[pairs.i] - x[pairs.j]).T)
    return set(np.flatnonzero(r < h[pairs.i] + h[pairs.j] + margin).tolist())


def test_support_cut_is_reused_only_while_no_pair_can_have_entered(comm):
    # A second Verlet level: the cut (support + margin + reserve) serves later
    # positions while 2 max|displacement| + 2 max(growth of h) + margin fits in
    # its width; every call returns a superset of the pairs within the support
    # plus the margin at the new positions, and the left-out pairs carry zeros.
    from sphpetsc.core.neighbours import SupportCut

    mgr, p = distribute(comm, lattice_block(16, DX, jitter=0.3, seed=5), 0.5 * DX)
    margin, reserve = 0.02 * DX, 0.1 * DX
    cut = SupportCut(mgr.pairs, reserve)
    first, index, fresh = cut.within(p.x, p.h, margin)
    assert cut.cuts == 1 and fresh is not None and len(first) < len(mgr.pairs)
    assert set(index.tolist()) >= _within_support(mgr.pairs, p.x, p.h, margin)
    assert np.array_equal(first.i, mgr.pairs.i[index]) and np.array_equal(first.j, mgr.pairs.j[index])
    rng = np.random.default_rng(3 + comm.rank)
    # Inside the budget: random moves of at most 0.045 dx (2 x 0.045 + 0.02 <= 0.12).
    step = rng.normal(size=p.x.shape)
    x = p.x + 0.045 * DX * step / np.linalg.norm(step, axis=1).max()
    again, index2, fresh2 = cut.within(x, p.h, margin)
    assert again is first and index2 is index and fresh2 is None and cut.cuts == 1
    assert set(index.tolist()) >= _within_support(mgr.pairs, x, p.h, margin)
    # A smoothing length that grew by 0.02 dx leaves 2 x 0.045 + 2 x 0.02 + 0.02 > 0.12: a new cut.
    h = p.h.copy()
    h[0] += 0.02 * DX
    third, index3, fresh3 = cut.within(x, h, margin)
    assert cut.cuts == 2 and fresh3 is not None and third is not first
    assert set(index3.tolist()) >= _within_support(mgr.pairs, x, h, margin)
    hsum, rx, ry = fresh3
    assert np.array_equal(rx, (x[:, 0][third.i] - x[:, 0][third.j])) and np.array_equal(hsum, h[third.i] + h[third.j])
    # A larger margin than the cut allows forces a cut too.
    cut.within(x, h, margin + reserve + 1e-9 * DX)
    assert cut.cuts == 3
    with pytest.raises(ValueError, match="reserve"):
        SupportCut(mgr.pairs, -1.0)


def test_close_pairs_with_extents_are_those_closer_than_the_sum_of_the_extents():
    # One search within twice the extent most points have, and one around each
    # point of a larger extent (a few fast ones): exactly the pairs closer
    # than extent_i + extent_j, each once as (i, j) with i < j, against all pairs.
    from scipy.spatial.distance import pdist

    from sphpetsc.core.neighbours import SEARCH_SHARE, close_pairs

    rng = np.random.default_rng(2)
    x = rng.uniform(0.0, 40 * DX, (1600, 2))
    extent = rng.uniform(1.5 * DX, 2.0 * DX, len(x))
    extent[rng.choice(len(x), 60, replace=False)] = rng.uniform(3.0 * DX, 6.0 * DX, 60)  # beyond the share
    assert np.mean(extent > np.quantile(extent, SEARCH_SHARE)) > 0.01
    i, j = np.triu_indices(len(x), 1)
    for n_owned in (len(x), 1000):  # all points owned, and the last 600 ghosts: no pair of two ghosts
        got_i, got_j = close_pairs(x, n_owned, 0.0, extent)
        want = np.flatnonzero((pdist(x) < extent[i] + extent[j]) & (i < n_owned))
        assert np.all(got_i < got_j)
        assert np.array_equal(np.sort(got_i * len(x) + got_j), np.sort(i[want] * len(x) + j[want]))
    got_i, _ = close_pairs(x, len(x), 3.0 * DX)
    assert len(got_i) == np.count_nonzero(pdist(x) < 3.0 * DX)  # one radius: every pair within it


def test_support_cut_with_own_widths_is_reused_while_each_particle_keeps_within_its_width(comm):
    # With a room per particle (fast particles a wide one) a pair is left out
    # where |r_ab| >= h_a + h_b + w_a + w_b, w_a = margin / 2 + max(reserve / 2,
    # room_a), and the cut serves later positions while no particle moved (and
    # grew) more than its own w_a - margin / 2: a fast particle moving far
    # keeps the cut that a uniform width (2 max|displacement|) would give up.
    from sphpetsc.core.neighbours import SupportCut

    mgr, p = distribute(comm, lattice_block(16, DX, jitter=0.3, seed=5), 0.5 * DX)
    margin, reserve = 0.02 * DX, 0.1 * DX
    rng = np.random.default_rng(4 + comm.rank)
    room = np.where(rng.uniform(size=p.n_total) < 0.05, 0.3 * DX, 0.0)
    cut = SupportCut(mgr.pairs, reserve)
    cut.room = room
    first, index, fresh = cut.within(p.x, p.h, margin)
    width = 0.5 * margin + np.maximum(0.5 * reserve, room)
    r = np.hypot(*(p.x[mgr.pairs.i] - p.x[mgr.pairs.j]).T)
    assert np.array_equal(index, np.flatnonzero(r < p.h[mgr.pairs.i] + p.h[mgr.pairs.j] + width[mgr.pairs.i]
                                                + width[mgr.pairs.j]))
    hsum, rx, _ = fresh
    assert np.array_equal(hsum, p.h[first.i] + p.h[first.j]) and np.array_equal(rx, p.x[first.i, 0] - p.x[first.j, 0])
    # Each particle moved by up to its own width less half the margin: the cut is kept and holds.
    step = rng.normal(size=p.x.shape)
    step /= np.linalg.norm(step, axis=1)[:, None]
    x = p.x + (0.999 * (width - 0.5 * margin))[:, None] * step
    again, index2, fresh2 = cut.within(x, p.h, margin)
    assert again is first and index2 is index and fresh2 is None and cut.cuts == 1
    assert set(index.tolist()) >= _within_support(mgr.pairs, x, p.h, margin)
    # One particle a little beyond its width: a new cut, which holds there.
    x[0] += 0.01 * DX * step[0]
    third, index3, fresh3 = cut.within(x, p.h, margin)
    assert cut.cuts == 2 and fresh3 is not None and third is not first
    assert set(index3.tolist()) >= _within_support(mgr.pairs, x, p.h, margin)


def test_geometry_refuses_a_cut_of_another_pair_list(comm):
    from sphpetsc.core.neighbours import SupportCut

    mgr, p = distribute(comm, lattice_block(10, DX), 0.5 * DX)
    other, _ = distribute(comm, lattice_block(10, DX), 0.5 * DX)
    with pytest.raises(ValueError, match="another pair list"):
        op.PairGeometry(mgr.pairs, p.x, p.h, margin=0.0, cut=SupportCut(other.pairs))


def test_row_major_order_is_lexsort_for_narrow_and_wide_matrices():
    # Distinct entries sorted by (row, column): the radix path (at most 2^16
    # columns: a rank's particles) and the plain sparse conversion (a global
    # numbering) against numpy's lexsort, with the permutation that sorts them.
    from sphpetsc.core.neighbours import row_major_order

    rng = np.random.default_rng(11)
    for n_cols in (40_000, 1 << 16, 300_000):
        flat = rng.choice(500 * n_cols, 20_000, replace=False)
        rows, cols = flat // n_cols, flat % n_cols
        order = np.lexsort((cols, rows))
        indptr, got_cols, perm = row_major_order(rows, cols, (500, n_cols))
        assert np.array_equal(perm, order) and np.array_equal(got_cols, cols[order])
        assert np.array_equal(indptr, np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=500))]))


@pytest.mark.parametrize("corrected", [False, True])
def test_stress_divergence_is_the_partner_of_the_velocity_gradient(comm, corrected):
    # At one density the work the stress does on the particles, sum m u . T, is
    # minus the stress power sum V S : grad u that the stress rate sees (E17
    # with the difference form; the corrected divergence with the corrected
    # gradient), for any u and S, to round-off; and the pair terms are equal
    # and opposite (total force zero).
    mgr, p = distribute(comm, lattice_block(14, DX, jitter=0.2, disk=True), 0.5 * DX)
    rng = np.random.default_rng(11 + comm.rank)
    n = p.n_owned
    u = np.zeros((p.n_total, 2))
    s = np.zeros((p.n_total, 3))
    u[:n] = rng.normal(0.0, 100.0, (n, 2))
    s[:n] = rng.normal(0.0, 1e8, (n, 3))
    mgr.update_arrays([u, s], n)
    vol = p.m / p.rho
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    correction = None
    if corrected:
        correction = np.empty((p.n_total, 2, 2))
        correction[:n] = op.gradient_correction(g, vol)
        mgr.update_arrays([correction.reshape(p.n_total, 4)], n)
    t = op.stress_divergence(g, s, p.rho, p.m, correction)
    grad = op.velocity_gradient(g, u, vol, correction)
    sxx, syy, sxy = s[:n, 0], s[:n, 1], s[:n, 2]
    power = np.sum(vol[:n] * (sxx * grad[:, 0, 0] + syy * grad[:, 1, 1] + sxy * (grad[:, 0, 1] + grad[:, 1, 0])))
    work = np.sum(p.m[:n] * np.einsum("ak,ak->a", u[:n], t))
    power, work = comm.allreduce(power), comm.allreduce(work)
    assert abs(work + power) < 1e-12 * np.sum(comm.allreduce(np.sum(np.abs(p.m[:n, None] * u[:n] * t))))
    force = comm.allreduce(np.sum(p.m[:n, None] * t, axis=0))
    assert np.abs(force).max() < 1e-12 * comm.allreduce(np.sum(np.abs(p.m[:n, None] * t)))


def test_kernel_sum_tells_a_cut_support_from_a_close_pair(comm):
    # A 16 x 16 lattice with one particle moved to 0.1 dx of its neighbour.
    n_side = 16
    lat = lattice_block(n_side, DX)
    k = (n_side // 2) * n_side + n_side // 2  # a bulk particle; k + 1 is its neighbour at +dx in y
    lat["x"][k, 1] += 0.9 * DX
    mgr, p = distribute(comm, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    vol = p.m / p.rho
    n_global = n_side * n_side
    gamma = gather_by_gid(comm, p, op.kernel_sum(g, vol, p.h), n_global).reshape(n_side, n_side)
    mid = n_side // 4  # a column away from the pair and the corners
    # A flat surface layer and the one beneath are short of one (0.730, 0.975),
    # the lattice's bulk is 1.003 and the close pair's ends are above 1.05.
    assert gamma[mid, 0] == pytest.approx(0.730, abs=1e-3)
    assert gamma[mid, 1] == pytest.approx(0.975, abs=1e-3)
    assert gamma[mid, n_side // 2] == pytest.approx(1.003, abs=1e-3)
    assert gamma.ravel()[[k, k + 1]].min() > 1.05
    # The divergence test alone takes the pair for a free surface (div r 1.88,
    # below 1.9); with the kernel sum it keeps the surface layers and not the pair.
    flags = {}
    for test, sums in (("divergence", None), ("truncated_support", op.kernel_sum(g, vol, p.h))):
        fixed = free_surface(g, vol, p.rho, p.rho0, 1.9, 2, sums).astype(float)
        flags[test] = gather_by_gid(comm, p, fixed, n_global) > 0.5
    assert flags["divergence"][[k, k + 1]].all()
    assert not flags["truncated_support"][[k, k + 1]].any()
    others = np.ones(n_global, dtype=bool)
    others[[k, k + 1]] = False
    assert np.array_equal(flags["divergence"][others], flags["truncated_support"][others])
    layers = flags["truncated_support"].reshape(n_side, n_side)
    assert layers[:, [0, 1, -2, -1]].all() and layers[[0, 1, -2, -1], :].all()
    assert not layers[2:-2, 2:-2].any()


def test_pairing_mode_is_invisible_to_continuity_and_the_velocity_gradient(comm):
    # The pairing mode: alternate columns of a lattice move towards each other,
    # u_x = +v on even columns, -v on odd ones. By the lattice's mirror symmetry
    # about each particle, E14's divergence and the difference-form velocity
    # gradient of this field are zero at every bulk particle: neither the PPE's
    # density nor the stress rate resists the pairs. The kernel sum (the
    # summation density) and the concentration gradient see them.
    n_side, v = 24, 100.0
    lat = lattice_block(n_side, DX)
    column = np.rint(lat["x"][:, 0] / DX + (n_side - 1) / 2).astype(int)
    lat["u"][:, 0] = np.where(column % 2 == 0, v, -v)
    mgr, p = distribute(comm, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    vol = p.m / p.rho
    inner = _interior(p, n_side, DX)
    scale = RHO0 * v / DX  # the size of one pair's term of E14
    assert np.abs(op.continuity(g, p.u, p.rho, vol)[inner]).max(initial=0.0) < 1e-12 * scale
    assert np.abs(op.velocity_gradient(g, p.u, vol)[inner]).max(initial=0.0) < 1e-12 * v / DX
    # Moved 0.2 dx along the mode (pairs 0.6 dx apart): the kernel sum rises, grad C is nonzero.
    moved = g.moved(g.differences(p.u), 0.2 * DX / v)
    before, after = op.kernel_sum(g, vol, p.h)[inner], op.kernel_sum(moved, vol, p.h)[inner]
    if inner.any():
        assert after.min() > before.max() + 0.005  # 1.0102 against 1.0034
        h_grad_c = [np.hypot(*op.concentration_gradient(geo, vol)[inner].T) * 1.5 * DX for geo in (g, moved)]
        assert h_grad_c[0].max() < 1e-12 and h_grad_c[1].min() > 0.04  # 0 on the lattice, 0.047 in pairs


def test_a_stretched_lattice_loses_the_gradient_along_its_stretch(comm):
    # A lattice deformed by an incompressible pure shear (stretches lambda along x, 1/lambda
    # along y; eps_p = (2/sqrt 3) ln lambda), h unchanged (its density is): the
    # difference-form gradient of x along x (M_xx) is 1 within 1 % up to lambda = 1.5 and
    # falls to 0.75 at lambda = 2 (eps_p = 0.8, neighbours 0.5 dx apart across the stretch),
    # where only one neighbour on each side is left inside the support along x; the
    # corrected gradient is exact there too.
    n_side = 30
    results = {}
    for stretch in (1.5, 2.0):
        lat = lattice_block(n_side, DX)
        lat["x"] = lat["x"] * [stretch, 1.0 / stretch]
        mgr, p = distribute(comm, lat, 0.5 * DX)
        g = op.PairGeometry(mgr.pairs, p.x, p.h)
        vol = p.m / p.rho
        x = p.x[: p.n_owned]
        centre = np.all(np.abs(x) < [6 * DX * stretch, 6 * DX / stretch], axis=1)
        m = op.field_gradient(g, p.x, vol)[centre]
        exact = op.field_gradient(g, p.x, vol, op.gradient_correction(g, vol))[centre]
        results[stretch] = comm.allgather((m[:, 0, 0].tolist(), np.abs(exact - np.eye(2)).max(initial=0.0)))
    for stretch, low, high in ((1.5, 0.99, 1.01), (2.0, 0.70, 0.80)):
        values = [v for part, _ in results[stretch] for v in part]
        assert values and low < min(values) and max(values) < high
        assert max(err for _, err in results[stretch]) < 1e-10
