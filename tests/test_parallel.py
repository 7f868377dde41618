"""Distributed particles: RCB, migration, ghosts, neighbour sets (1 and 2 ranks)."""
import numpy as np
from mpi4py import MPI
from scipy.spatial import cKDTree

from sphpetsc.setup.blocks import distribute, lattice_block
from sph_setup import gather_by_gid


def _owned_gids(comm, p):
    return np.concatenate(comm.allgather(p.gid[: p.n_owned]))


def test_each_gid_owned_once_and_count_kept(comm):
    dx = 1e-4
    lat = lattice_block(30, dx, jitter=0.2)
    mgr, p = distribute(comm, lat, 0.5 * dx)
    gids = _owned_gids(comm, p)
    assert np.array_equal(np.sort(gids), np.arange(len(lat["gid"])))
    # Every rank gets a share of the particles (balanced to within a row).
    counts = comm.allgather(p.n_owned)
    assert max(counts) - min(counts) <= 30
    # Move particles by a random displacement, migrate, and check again.
    rng = np.random.default_rng(comm.rank)
    for _ in range(3):
        n = p.n_owned
        p.x[:n] += rng.normal(0.0, 5 * dx, (n, 2))
        p = mgr.rebuild(p)
        gids = _owned_gids(comm, p)
        assert len(gids) == len(lat["gid"])
        assert np.array_equal(np.sort(gids), np.arange(len(lat["gid"])))
        # After migration each owned particle lies in its rank's box.
        assert np.all(mgr.boxes.owner(p.x[: p.n_owned]) == comm.rank)


def test_neighbour_sets_match_serial(comm):
    dx = 1e-4
    lat = lattice_block(28, dx, jitter=0.3, seed=4)
    mgr, p = distribute(comm, lat, 0.5 * dx)
    radius = mgr.pairs.radius
    serial = cKDTree(lat["x"]).query_pairs(radius, output_type="ndarray")
    want = [set() for _ in range(len(lat["gid"]))]
    for a, b in serial:
        want[a].add(b)
        want[b].add(a)
    gid = p.gid
    for local, nbrs in enumerate(mgr.pairs.neighbour_sets()):
        assert {int(gid[b]) for b in nbrs} == want[int(gid[local])]


def test_ghost_update_copies_owner_values(comm):
    dx = 1e-4
    lat = lattice_block(24, dx, jitter=0.1)
    mgr, p = distribute(comm, lat, 0.5 * dx)
    n = p.n_owned
    p.P[:n] = 3.0 * p.gid[:n] + 1.0
    p.S[:n] = np.stack([p.gid[:n], -p.gid[:n], 2.0 * p.gid[:n]], axis=1)
    p.P[n:] = np.nan
    mgr.update_ghosts(p, ["P", "S"])
    assert np.array_equal(p.P[n:], 3.0 * p.gid[n:] + 1.0)
    assert np.array_equal(p.S[n:, 2], 2.0 * p.gid[n:])
    # Ghost PETSc rows point at the owners' rows: gather gid by row and compare.
    rows = gather_by_gid(comm, p, mgr.petsc_index[:n].astype(float), len(lat["gid"]))
    gid_of_row = np.empty(len(rows), dtype=np.int64)
    gid_of_row[rows.astype(np.int64)] = np.arange(len(rows))
    assert np.array_equal(gid_of_row[mgr.petsc_index[n:]], p.gid[n:])
    if comm.size > 1:
        assert comm.allreduce(p.n_total - n, op=MPI.SUM) > 0


def test_rebuild_criterion_is_collective(comm):
    dx = 1e-4
    mgr, p = distribute(comm, lattice_block(20, dx), 0.5 * dx)
    assert not mgr.needs_rebuild(p)
    if comm.rank == comm.size - 1 and p.n_owned:
        p.x[0, 0] += 0.3 * dx  # 2 * 0.3 dx > skin = 0.5 dx
    assert mgr.needs_rebuild(p)


def test_rows_kept_only_when_no_particle_changes_rank(comm):
    # A rebuild without movement keeps every rank's owned particles in order;
    # a particle moved into another rank's box changes the rows of both.
    dx = 1e-4
    mgr, p = distribute(comm, lattice_block(16, dx), 0.5 * dx)
    p = mgr.rebuild(p, rebalance=False)
    assert mgr.rows_kept
    if comm.size > 1:
        n = p.n_owned
        # Rank 0's first particle onto the rank-1 particle farthest from rank 0's box.
        deep = p.x[int(np.argmax(mgr.boxes.distance(p.x[:n], 0)))] if comm.rank == 1 else None
        deep = comm.bcast(deep, root=1)
        if comm.rank == 0:
            p.x[0] = deep
        p = mgr.rebuild(p, rebalance=False)
        assert not mgr.rows_kept


def test_row_exchange_delivers_rows_grouped_by_source(comm):
    """Rank s sends (d + 1) * (s + 1) rows to rank d (none to some), each row
    tagged (source, destination, k); every rank gets them grouped by source,
    in order, through a migration's one-off exchange and a halo's plan alike."""
    from sphpetsc.parallel.exchange import RowExchange, exchange_rows

    size, me = comm.size, comm.rank
    sends = np.array([0 if (me + d) % 3 == 2 else (d + 1) * (me + 1) for d in range(size)])
    block = np.concatenate([np.stack([np.full(c, me), np.full(c, d), np.arange(c)], axis=1)
                            for d, c in enumerate(sends)]).astype(float)
    want = np.concatenate([np.stack([np.full(c, s), np.full(c, me), np.arange(c)], axis=1)
                           for s in range(size)
                           for c in [0 if (s + me) % 3 == 2 else (me + 1) * (s + 1)]]).astype(float)
    got = exchange_rows(comm, block, sends)
    assert np.array_equal(got, want.reshape(-1, 3))
    recv_counts = np.array(comm.alltoall(sends.tolist()))
    plan = RowExchange(me, sends, recv_counts)
    for _ in range(2):  # a plan serves every exchange of its layout
        assert np.array_equal(plan.exchange(comm, block), want.reshape(-1, 3))


def test_pair_list_built_for_a_step_reach_holds_pairs_that_close_by_it(comm):
    # A list built with a step's reach (the largest over the ranks) has room for
    # it beyond the skin: after every particle moved by up to reach / 2 (pairs
    # closer by up to reach) it still holds every pair within the support 2 h.
    dx, skin, reach = 1e-4, 0.5e-4, 0.8e-4
    lat = lattice_block(20, dx, jitter=0.2, seed=3)
    mgr, p = distribute(comm, lat, skin)
    last = comm.rank == comm.size - 1
    assert not mgr.needs_rebuild(p, 0.4 * dx)
    assert mgr.needs_rebuild(p, reach if last else 0.0)  # one rank's reach makes every rank rebuild
    p = mgr.rebuild(p, reach=reach if last else 0.0)
    assert mgr.room == reach and not mgr.needs_rebuild(p, reach)
    assert mgr.holds(reach) and not mgr.holds(skin + 1.01 * reach)
    n_all = len(lat["gid"])
    angle = np.random.default_rng(5).uniform(0.0, 2 * np.pi, n_all)
    move = 0.5 * reach * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    x = lat["x"] + move  # every particle's new position, by global id
    support = 2.0 * lat["h0"].max()
    want = [set() for _ in range(n_all)]
    for a, b in cKDTree(x).query_pairs(support, output_type="ndarray"):
        want[a].add(b)
        want[b].add(a)
    gid = p.gid
    for local, nbrs in enumerate(mgr.pairs.neighbour_sets()):
        assert want[int(gid[local])] <= {int(gid[b]) for b in nbrs}


def test_pair_list_with_own_allowances_holds_pairs_while_each_particle_keeps_within_its_own(comm):
    # With a SpeedReach (an explicit step's) each particle has its own
    # allowance A_a = skin / 2 + (share + LIST_STEPS) dt |u_a| and the list is
    # the pairs closer than h_a + h_b + A_a + A_b (its own h, not the largest):
    # after every particle moved by up to its A_a (less its reach), the list
    # still holds every pair within the support 2 h_ab at the provisional
    # positions; one particle beyond its own allowance makes every rank rebuild.
    from sphpetsc.parallel.manager import LIST_STEPS, SpeedReach

    dx, skin, dt = 1e-4, 0.5e-4, 2e-9
    lat = lattice_block(20, dx, jitter=0.2, seed=3)
    n_all = len(lat["gid"])
    rng = np.random.default_rng(8)
    speed = np.where(rng.uniform(size=n_all) < 0.05, 6000.0, 300.0)  # a few fast particles
    angle = rng.uniform(0.0, 2 * np.pi, n_all)
    lat["u"] = speed[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    h = 1.5 * dx * rng.uniform(0.95, 1.2, n_all)  # by global id
    mgr, p = distribute(comm, lat, skin)
    p.h[:] = h[p.gid]
    reach = SpeedReach(dt)
    assert mgr.needs_rebuild(p, reach)  # a list of one radius: rebuilt for its own allowances
    p = mgr.rebuild(p, reach=reach)
    assert mgr.room == reach and not mgr.needs_rebuild(p, reach)
    allowance = 0.5 * skin + (0.5 + LIST_STEPS) * dt * speed  # by global id
    extent = h + allowance

    def pairs_by_gid(x, within):
        """Pairs (a, b) of global ids with |x_a - x_b| < within(a, b)."""
        a, b = cKDTree(x).query_pairs(2.0 * extent.max(), output_type="ndarray").T
        close = np.hypot(*(x[a] - x[b]).T) < within(a, b)
        return {(int(min(s, t)), int(max(s, t))) for s, t in zip(a[close], b[close])}

    gid, n = p.gid, p.n_owned
    listed = {(int(min(gid[a], gid[b])), int(max(gid[a], gid[b]))) for a, b in zip(mgr.pairs.i, mgr.pairs.j)}
    mine = {k for k in pairs_by_gid(lat["x"], lambda a, b: extent[a] + extent[b]) if set(k) & set(gid[:n].tolist())}
    assert {k for k in listed} == mine  # exactly the pairs of this rank's owned particles within their extents
    # Each particle moved by up to its allowance less its reach: no rebuild, and
    # the provisional positions (the reach further on) keep every pair within the support.
    direction = rng.normal(size=(n_all, 2))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    x = lat["x"] + (0.999 * (allowance - 0.5 * dt * speed))[:, None] * direction
    p.x[:] = x[gid]
    assert not mgr.needs_rebuild(p, reach)
    ahead = x + (0.5 * dt * speed)[:, None] * direction
    support = pairs_by_gid(ahead, lambda a, b: h[a] + h[b])
    assert {k for k in support if set(k) & set(gid[:n].tolist())} <= listed
    if comm.rank == comm.size - 1 and n:
        p.x[0] += 0.01 * dx * direction[gid[0]]  # beyond its own allowance
    assert mgr.needs_rebuild(p, reach)
