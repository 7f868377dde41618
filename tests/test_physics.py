"""Physics of the projection step on 1 and 2 ranks: translation, objectivity of
the Jaumann rate, conservation in a collision, the yield surface, a coarse
impact, and 1-rank vs N-rank agreement of a short impact."""
import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.core import operators as op
from sphpetsc.core import stress
from sphpetsc.errors import CaseError
from sphpetsc.materials.library import BUILTIN
from sphpetsc.materials.strength import (STRENGTH_MODELS, ElasticPerfectlyPlastic, StrengthState, radial_return,
                                         strength_model)
from sphpetsc.registry import Registry
from sphpetsc.setup.case import case_from_dict
from sphpetsc.run.simulation import Simulation
from sph_setup import ppe_options

DX = 5e-4


@pytest.fixture(autouse=True)
def _ppe_defaults():
    # The code's PPE defaults with the solver tolerance these tests assume
    # (one and two ranks agree in P to 1e-6), whatever the default tolerance.
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        yield


def disk(name, centre, radius, velocity=(0.0, 0.0), material="aluminium"):
    return {"name": name, "shape": "disk", "material": material, "centre": list(centre),
            "radius": radius, "velocity": list(velocity)}


def make_sim(comm, outdir, bodies, dt=1e-9, t_end=1e-6, dx=DX, materials=None, **numerics):
    case = case_from_dict({"numerics": {"dx": dx, "dt": dt, "t_end": t_end, **numerics},
                           "bodies": bodies, "output": {"directory": str(outdir)},
                           "materials": materials or {}})
    return Simulation(comm, case, outdir)


def advance(sim, steps):
    for _ in range(steps):
        sim.advance(sim.case.numerics.dt)


def global_sum(comm, a):
    out = np.empty_like(np.asarray(a, dtype=float))
    comm.Allreduce(np.asarray(a, dtype=float), out, op=MPI.SUM)
    return out


def test_uniform_translation_has_no_stress_or_pressure(comm, mpi_tmp_path):
    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0, 0), 5e-3, (250.0, -100.0))])
    advance(sim, 20)
    p, n = sim.particles, sim.particles.n_owned
    assert np.all(p.S[:n] == 0.0) and np.all(p.P[:n] == 0.0)
    assert np.allclose(p.u[:n], [250.0, -100.0], rtol=0, atol=1e-12)
    assert np.allclose(p.rho[:n], p.rho0[:n], rtol=1e-14)


@pytest.mark.slow
def test_rotating_prestressed_disk_keeps_invariants(comm, mpi_tmp_path):
    # Objectivity of E4: a rigid rotation must rotate S with the body. A very
    # soft material (mu = 1 kPa) isolates the rotation terms: the small spurious
    # strain rates of a discretised rotating disk then add no stress.
    omega = 7.5e5  # rad/s: 0.3 rad in 200 steps
    soft = {"soft": {"rho0": 2785.0, "mu": 1e3, "Y0": 1e12}}
    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0, 0), 5e-3, material="soft")], dt=2e-9,
                   dx=2.5e-4, materials=soft)
    p, n = sim.particles, sim.particles.n_owned
    s0 = np.array([1.0e8, -0.4e8, 0.5e8])  # inside the yield surface of aluminium
    p.u[:, 0], p.u[:, 1] = -omega * p.x[:, 1], omega * p.x[:, 0]
    p.S[:] = s0
    steps = 200
    advance(sim, steps)
    p, n = sim.particles, sim.particles.n_owned  # a rebuild makes a new particle set
    inner = np.hypot(p.x[:n, 0], p.x[:n, 1]) < 2.5e-3
    theta = omega * steps * sim.case.numerics.dt
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s], [s, c]])
    S0 = np.array([[s0[0], s0[2]], [s0[2], s0[1]]])
    want = R @ S0 @ R.T
    got = p.S[:n][inner]
    scale = np.abs(s0).max()
    # Components: the SPH rotation rate carries the lattice moment error (6.7e-3).
    assert np.abs(got[:, 0] - want[0, 0]).max() < 1e-2 * scale
    assert np.abs(got[:, 2] - want[0, 1]).max() < 1e-2 * scale
    # Invariants: trace and S:S of the in-plane tensor.
    # Forward Euler in time grows S:S by at most (1 + (2 omega dt)^2) per step.
    ratio = stress.j2_norm2(got) / stress.j2_norm2(s0[None])[0]
    bound = (1.0 + (2.0 * omega * sim.case.numerics.dt) ** 2) ** steps
    assert np.all(ratio > 1.0 - 1e-4) and np.all(ratio < bound * (1.0 + 1e-4))
    assert np.allclose(got[:, 0] + got[:, 1], s0[0] + s0[1], rtol=0, atol=1e-3 * scale)
    # With the sign of the rotation terms flipped, S would turn the other way:
    wrong = R.T @ S0 @ R
    assert abs(wrong[0, 1] - want[0, 1]) > 0.1 * scale


def test_collision_conserves_momentum_and_mass_and_yield(comm, mpi_tmp_path):
    bodies = [disk("a", (-4.01e-3, 0.0), 4e-3, (600.0, 0.0)),
              disk("b", (4.01e-3, 1e-3), 4e-3, (-300.0, 0.0), material="steel")]
    sim = make_sim(comm, mpi_tmp_path, bodies, dt=2e-9)
    p, n = sim.particles, sim.particles.n_owned
    mom0 = global_sum(comm, (p.m[:n, None] * p.u[:n]).sum(0))
    mass0 = global_sum(comm, p.m[:n].sum())
    count0 = sim.manager.n_global
    # Kinetic + elastic energy + plastic work falls in every step (measured: by
    # >= 1.5e-5 E0 per step); with E21's own pair coefficient across the
    # steel/aluminium contact it rose by up to 4.5e-6 E0 in a step.
    energy = [sim.total_energy()]
    for _ in range(60):
        advance(sim, 1)
        energy.append(sim.total_energy())
    assert np.all(np.diff(energy) <= 1e-9 * energy[0]), np.diff(energy).max() / energy[0]
    p, n = sim.particles, sim.particles.n_owned
    mom = global_sum(comm, (p.m[:n, None] * p.u[:n]).sum(0))
    scale = global_sum(comm, (p.m[:n] * np.abs(p.u[:n]).sum(1)).sum())
    assert np.abs(mom - mom0).max() < 1e-12 * scale
    assert global_sum(comm, p.m[:n].sum()) == mass0
    assert comm.allreduce(n, op=MPI.SUM) == count0
    # The bodies interacted (plastic flow at the contact) ...
    assert comm.allreduce(float(p.eps_p[:n].max(initial=0.0)), op=MPI.MAX) > 0
    # ... and no particle is outside the yield surface after the return (E5).
    y0 = sim.y0[p.mat[:n]]
    assert np.all(stress.j2_norm2(p.S[:n]) <= (2.0 / 3.0) * y0 * y0 * (1 + 1e-12))
    # Ghosts computed locally (x, h after E23/E13) equal their owners' values bitwise.
    fields = ["x", "u", "rho", "h", "S", "P"]
    before = {k: p.arrays[k][n:].copy() for k in fields}
    sim.manager.update_ghosts(p, fields)
    for k in fields:
        assert np.array_equal(p.arrays[k][n:], before[k]), k


def room_state(n):
    """The strength state of ``n`` unstrained particles at rest, 294 K."""
    zero = np.zeros(n)
    return StrengthState(eps_p=zero, rate=zero, T=np.full(n, 294.0), P=zero, rho=np.ones(n), rho0=np.ones(n))


def test_radial_return_is_on_the_surface():
    rng = np.random.default_rng(0)
    s = rng.normal(0.0, 1e9, (1000, 3))
    y0, mu = np.full(1000, 3e8), np.full(1000, 27.6e9)
    for szz in (False, True):
        out, deps = radial_return(s, y0, mu, szz)
        q = stress.j2_norm2(out, szz)
        over = stress.j2_norm2(s, szz) > (2 / 3) * y0**2
        assert np.allclose(q[over], (2 / 3) * y0[over] ** 2, rtol=1e-12)
        assert np.array_equal(out[~over], s[~over]) and np.all(deps[~over] == 0)
        assert np.allclose(stress.von_mises(out[over], szz), y0[over], rtol=1e-12)
        assert np.all(deps[over] > 0)


def test_strength_models_are_a_registry_chosen_by_name():
    assert STRENGTH_MODELS.names() == ("elastic_perfectly_plastic", "johnson_cook", "steinberg_guinan")
    with pytest.raises(CaseError) as info:
        STRENGTH_MODELS.get("zerilli_armstrong")
    assert str(info.value) == ("materials.NAME.strength: unknown strength model 'zerilli_armstrong'; give one of "
                               "'elastic_perfectly_plastic', 'johnson_cook', 'steinberg_guinan'")
    # The materials' model is each one's radial return (E5-E6) with its Y0 and mu, bitwise.
    mats = [BUILTIN["aluminium"], BUILTIN["steel"]]
    model = strength_model(mats, include_szz=True)
    assert isinstance(model, ElasticPerfectlyPlastic)
    rng = np.random.default_rng(1)
    s, mat = rng.normal(0.0, 1e9, (200, 3)), rng.integers(0, 2, 200)
    y0, mu = np.array([m.Y0 for m in mats])[mat], np.array([m.mu for m in mats])[mat]
    for got, want in zip(model.return_map(s, mat, room_state(200)), radial_return(s, y0, mu, True)):
        assert np.array_equal(got, want)


def test_a_new_strength_model_is_one_registered_class(monkeypatch):
    # A model registered in a registry of its own is chosen per material by name;
    # materials of different models each get their own (elastic: no return).
    models = Registry("strength model", "materials.NAME.strength")
    models.register(ElasticPerfectlyPlastic)

    @models.register
    class Elastic(ElasticPerfectlyPlastic):
        name = "elastic"

        def return_map(self, s, mat, state):
            return s.copy(), np.zeros(len(s))

    from dataclasses import replace

    import sphpetsc.materials.strength as strength

    mats = [BUILTIN["aluminium"], replace(BUILTIN["steel"], strength="elastic")]
    with monkeypatch.context() as m:
        m.setattr(strength, "STRENGTH_MODELS", models)
        model = strength_model(mats)
    s, mat = np.full((4, 3), 1e9), np.array([0, 1, 0, 1])
    out, deps = model.return_map(s, mat, room_state(4))
    assert np.array_equal(out[1::2], s[1::2]) and np.all(deps[1::2] == 0.0)
    assert np.array_equal(out[::2], radial_return(s[::2], np.full(2, 0.3e9), np.full(2, 27.6e9))[0])
    with pytest.raises(CaseError, match=r"^materials.steel.strength: unknown strength model 'elastic'"):
        strength_model(mats)


def _impact_case(outdir, t_end, dx=5e-4, dt=5e-10):
    return [
        {"name": "plate", "shape": "rectangle", "material": "aluminium",
         "lower": [-0.0125, -0.002], "upper": [0.0125, 0.0]},
        disk("projectile", (0.0, 0.005), 0.005, (0.0, -3100.0)),
    ]


@pytest.mark.slow
def test_coarse_impact_runs_to_1us(comm, mpi_tmp_path):
    sim = make_sim(comm, mpi_tmp_path, _impact_case(mpi_tmp_path, 1e-6), dt=1e-9, t_end=1e-6,
                   dx=5e-4)
    advance(sim, 1000)
    p, n = sim.particles, sim.particles.n_owned
    # Bulk (non-surface) density stays within 1 % of rho0 (measured at 1 ns steps on 1 and 2 ranks:
    # median 0, 99th percentile 9.1e-5, largest 6.8e-4; at 0.5 ns 3e-9, 4.9e-5, 8.0e-5).
    dev = np.abs(p.rho[:n] / p.rho0[:n] - 1.0)
    median = np.median(np.concatenate(comm.allgather(dev)))
    assert median < 1e-2
    assert all(np.isfinite(p.x[:n]).all() for _ in [0])


@pytest.mark.slow
def test_density_is_rho0_after_every_step(comm, mpi_tmp_path):
    # Where the PPE row holds, rho~ / (1 - dt^2 L(P)) = rho0 to the solver
    # tolerance; on the free surface rho = rho0 exactly (measured: 1.6e-12 at
    # most over the first 300 steps of the impact; the earlier product form
    # rho~ (1 + dt^2 L(P)) left rho0 (1 - delta^2), 3.6e-3 after a 6 % compression).
    sim = make_sim(comm, mpi_tmp_path, _impact_case(mpi_tmp_path, 1e-6), dt=5e-10, t_end=1e-6, dx=5e-4,
                   projection_relaxation=1.0)
    worst = 0.0
    for _ in range(300):
        advance(sim, 1)
        p, n = sim.particles, sim.particles.n_owned
        worst = max(worst, float(np.abs(p.rho[:n] / p.rho0[:n] - 1.0).max(initial=0.0)))
    assert comm.allreduce(worst, op=MPI.MAX) < 1e-9


@pytest.mark.slow
def test_relaxed_projection_carries_the_density_error_without_building_it_up(comm, mpi_tmp_path):
    # With relaxation a the PPE removes the share a of the density error of a
    # step, the rest is carried to the next one: the density of a projected
    # particle is rho0 + (1 - a) (rho~ - rho0), and no error builds up: over
    # 100 steps of an impact rho0 to 1e-9 for a = 1, for a = 0.5 bounded
    # (measured 9.6e-4). The share of one step:
    # test_a_relaxed_projection_step_removes_its_share_of_the_density_error.
    bodies = _impact_case(mpi_tmp_path, 1e-6)
    for relax in (0.5, 1.0):
        sim = make_sim(comm, mpi_tmp_path / str(relax), bodies, dt=5e-10, dx=5e-4, projection_relaxation=relax)
        worst = 0.0
        for _ in range(100):
            p, n = sim.particles, sim.particles.n_owned
            advance(sim, 1)
            worst = max(worst, float(np.abs(p.rho[:n] / p.rho0[:n] - 1.0).max(initial=0.0)))
        worst = comm.allreduce(worst, op=MPI.MAX)
        if relax == 1.0:
            assert worst < 1e-9
        else:
            assert 1e-5 < worst < 2e-2  # measured: see the printout
        print(f"relaxation {relax}: largest |rho/rho0 - 1| over 100 steps {worst:.2e}")


@pytest.mark.parametrize("relax", [0.5, 0.25])
def test_a_relaxed_projection_step_removes_its_share_of_the_density_error(comm, mpi_tmp_path, relax):
    # A disk at rest, compressed by delta = 1e-3: one step leaves each projected
    # particle at rho0 (1 + delta) / (1 + a delta), the error (1 - a) delta to
    # first order (schemes/projection.py, project), to the solver tolerance
    # (measured: 1.4e-7 of it, 208 projected particles); the surface rows (P = 0)
    # at rho0. Not a geometric law over steps: the velocity the projection
    # gives a step compresses the next (measured, a = 0.5: the largest error
    # 1.0, 1.5, 2.3, 5.0 times (1 - a)^k delta after k = 1..4 steps).
    delta = 1e-3
    sim = make_sim(comm, mpi_tmp_path, [disk("ball", (0.0, 0.0), 0.005, (0.0, 0.0))], dt=5e-10, dx=5e-4,
                   projection_relaxation=relax)
    p, n = sim.particles, sim.particles.n_owned
    p.rho[:n] = p.rho0[:n] * (1.0 + delta)
    sim.manager.update_ghosts(p, ["rho"])
    advance(sim, 1)
    p, n = sim.particles, sim.particles.n_owned
    err = p.rho[:n] / p.rho0[:n] - 1.0
    want = (1.0 + delta) / (1.0 + relax * delta) - 1.0
    surface = err == 0.0
    off = comm.allreduce(float(np.abs(err[~surface] / want - 1.0).max(initial=0.0)), op=MPI.MAX)
    projected = comm.allreduce(int((~surface).sum()))
    print(f"relaxation {relax}: one step's error / ((1 - a) delta) off by {off:.1e} on {projected} particles")
    assert projected > 0.5 * sim.manager.n_global
    assert off < 1e-3


def _gathered(comm, sim):
    from sphpetsc.io.snapshots import gather_fields

    whole = gather_fields(comm, sim.fields())
    return comm.bcast(whole, root=0)


#: the settings beside the method that move particles or add forces, all at once (docs/METHOD.md 6)
REMEDIES = {"free_surface_test": "truncated_support", "density_invariance": 0.1, "artificial_stress": 0.3,
            "shifting": 2.0, "shifting_form": "delta_plus", "shift_carry": "conservative"}
#: the corrected stress operators with the extrapolated free-surface rows (docs/METHOD.md 6.2, 6.9)
EXTRAPOLATED = {"gradient_correction": True, "free_surface_condition": "extrapolated"}


@pytest.mark.parametrize("projection, settings", [("incompressible", {}), ("compressible", {}),
                                                  ("incompressible", REMEDIES), ("incompressible", EXTRAPOLATED)],
                         ids=["incompressible", "compressible", "remedies", "extrapolated"])
@pytest.mark.slow
@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="compares all ranks with one: the same run on one "
                    "process (run under mpirun -n 2)")
def test_short_impact_same_on_one_and_all_ranks(comm, mpi_tmp_path, projection, settings):
    from sphpetsc.analysis.lengths import measure_case

    bodies = _impact_case(mpi_tmp_path, 1e-7)
    # The remedies' free-surface test compares a kernel sum with one: at the solver
    # tolerance 1e-8 a particle near it flipped between the rank counts (x then 1e-3
    # apart after 200 steps); at 1e-12 x agrees to 5e-15. The density invariance's
    # solve (its own prefix dinv_) moves positions too: the same tolerance for Q.
    with ppe_options([("ppe_ksp_rtol", "1e-12"), ("dinv_ksp_rtol", "1e-12")] if settings else []):
        par = make_sim(comm, mpi_tmp_path / "par", bodies, dt=1e-9, t_end=2e-7, projection=projection, **settings)
        ser = make_sim(MPI.COMM_SELF, mpi_tmp_path / f"ser{comm.rank}", bodies, dt=1e-9, t_end=2e-7,
                       projection=projection, **settings)
        advance(par, 200)
        advance(ser, 200)
    a, b = _gathered(comm, par), _gathered(MPI.COMM_SELF, ser)
    assert np.array_equal(a["gid"], b["gid"])
    # Another rank count means another AMG hierarchy: P agrees to the solver
    # tolerance (-ppe_ksp_rtol 1e-8), the other fields to round-off level
    # (measured, compressible: P 1.2e-10, u 7.5e-11, S 1.1e-9; incompressible:
    # P 2.6e-9, S 1.7e-10). The remedies' position moves use the solver's Q as well.
    loose = {"P": 1e-6, "S": 1e-8 if projection == "compressible" else 1e-9}
    for name in ("x", "u", "P", "S", "rho"):
        scale = np.abs(b[name]).max()
        assert np.abs(a[name] - b[name]).max() <= loose.get(name, 1e-9) * scale, name
    case = par.case.to_dict()
    ma, mb = measure_case(a, case), measure_case(b, case)
    for key in ("d_cra_cm", "L_exten_cm", "L_proj_cm"):
        assert ma[key] == pytest.approx(mb[key], rel=1e-6, abs=1e-9), key


CASES = sorted((__import__("pathlib").Path(__file__).resolve().parents[1] / "cases").glob("*.toml"))


#: the case files of tens of thousands of particles (a 3-step smoke test of each takes tens of seconds)
LARGE_CASES = ("howell_ball_al_al_double", "sphere_plate_al_al_3d", "sphere_plate_steel_al_3d")


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow)
                                  if p.stem in LARGE_CASES else p for p in CASES],
                         ids=[p.stem for p in CASES])
def test_case_file_smoke(comm, mpi_tmp_path, path):
    from sphpetsc.setup.case import load_case

    case = load_case(path)
    sim = Simulation(comm, case, mpi_tmp_path)
    for _ in range(3):  # the steps a run takes (E37's for an explicit scheme, numerics.dt its cap)
        sim.advance(sim.next_dt())
    assert comm.allreduce(sim.particles.n_owned, op=MPI.SUM) == sim.manager.n_global


@pytest.mark.parametrize("kind", ["nan", "density", "escape"])
def test_health_check_stops_every_rank_naming_the_particle(comm, mpi_tmp_path, kind):
    from sphpetsc.errors import SimulationError

    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0, 0), 3e-3, (10.0, 0.0))])
    advance(sim, 2)
    p, n = sim.particles, sim.particles.n_owned
    victim = 17
    mine = np.flatnonzero(p.gid[:n] == victim)  # only the owner breaks it
    if kind == "nan":
        p.u[mine, 0] = np.nan
    elif kind == "density":
        p.rho[mine] = -1.0
    else:
        p.x[mine, 1] = 10.0  # metres: outside the default domain
    with pytest.raises(SimulationError, match=f"gid {victim}") as info:
        sim.check_health()
    assert ("NaN" in str(info.value)) == (kind in ("nan", "density"))
    assert "step 2" in str(info.value)


def test_an_explicit_run_whose_stable_step_collapses_stops_every_rank(comm, mpi_tmp_path):
    # SAV1 at E37: one particle kicked to 1e9 m/s (a diverging step's speed,
    # 1e5 times the sound speed) makes the stable step fall below 1e-4 of the
    # run's first: every rank stops with the reason, at the next step's dt.
    from sphpetsc.errors import SimulationError

    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0, 0), 3e-3, (10.0, 0.0))], scheme="sav1", dt=1e-7)
    first = sim.next_dt()
    for _ in range(2):
        sim.advance(sim.next_dt())
    assert sim.next_dt() == pytest.approx(first, rel=0.05)  # a healthy run's step stays near its first
    p, n = sim.particles, sim.particles.n_owned
    p.u[:n][p.gid[:n] == 17, 0] = 1e9  # only the owner kicks it
    with pytest.raises(SimulationError, match="the stable step \\(E37\\) fell to") as info:
        sim.next_dt()
    assert "step 2" in str(info.value)


def test_health_check_passes_finite_fields_whose_sum_overflows(comm, mpi_tmp_path):
    # The quick test (a field's sum is finite) fails here, and the
    # per-particle test behind it must find every particle healthy.
    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0, 0), 3e-3, (10.0, 0.0))])
    advance(sim, 1)
    p, n = sim.particles, sim.particles.n_owned
    p.P[:n] = 1e308  # finite; the sum of two is inf
    with np.errstate(over="ignore"):
        assert n == 0 or not np.isfinite(p.P[:n].sum())
    sim.check_health()


class _AllPairs(op.PairGeometry):
    """The pair geometry without the cut to the support (every Verlet pair)."""

    def __init__(self, pairs, x, h, dim=2, margin=None, cut=None, smoothing=op.kernel.CUBIC_SPLINE):
        super().__init__(pairs, x, h, dim, smoothing=smoothing)


def test_step_on_the_cut_pair_list_is_bitwise_the_step_on_all_pairs(comm, mpi_tmp_path, monkeypatch):
    # A disk at rest with a deviatoric stress: the first cut (margin 2.2 dt |u~| = 0)
    # is too narrow once E17 accelerates it, so the step takes the wider cut;
    # both steps must equal the step on the whole Verlet list bit for bit.

    def run(outdir):
        sim = make_sim(comm, outdir, [disk("a", (0.0, 0.0), 4e-3)], dx=5e-4, dt=1e-9)
        p = sim.particles
        rng = np.random.default_rng(11)
        p.S[:] = 0.0
        p.S[: p.n_owned] = rng.normal(0.0, 5e7, (p.n_owned, 3))
        sim.manager.update_ghosts(p, ["S"])
        advance(sim, 2)
        return _gathered(comm, sim)

    cut = run(mpi_tmp_path / "cut")
    monkeypatch.setattr(op, "PairGeometry", _AllPairs)
    whole = run(mpi_tmp_path / "whole")
    assert np.abs(cut["u"]).max() > 0.0  # the stress did accelerate the disk
    for name in ("x", "u", "P", "S", "rho"):
        assert np.array_equal(cut[name], whole[name]), name


def test_impact_steps_reusing_the_support_cut_are_bitwise_the_steps_on_all_pairs(
        comm, mpi_tmp_path, monkeypatch):
    # The cut to the support is kept across steps while no left-out pair can
    # have come within the support (neighbours.SupportCut): an impact whose
    # steps reuse it must equal, bit for bit, the same steps cut afresh every
    # step (no reserve) and the steps on the whole Verlet list.
    from sphpetsc.schemes import base

    steps = 30

    def run(outdir):
        sim = make_sim(comm, outdir, _impact_case(outdir, 1e-6), dt=5e-10, t_end=1e-6)
        advance(sim, steps)
        return _gathered(comm, sim), sim.scheme.support_cuts, sim.manager.rebuilds

    reused, cuts, rebuilds = run(mpi_tmp_path / "reused")
    assert rebuilds < cuts < steps  # the cut outlived steps, the Verlet list outlived cuts
    monkeypatch.setattr(base, "CUT_RESERVE", 0.0)
    fresh, fresh_cuts, _ = run(mpi_tmp_path / "fresh")
    assert fresh_cuts == steps

    monkeypatch.setattr(op, "PairGeometry", _AllPairs)
    whole, _, _ = run(mpi_tmp_path / "whole")
    assert np.abs(reused["P"]).max() > 0.0  # a real impact: the PPE acted
    for name in ("x", "u", "P", "S", "rho", "eps_p"):
        assert np.array_equal(reused[name], fresh[name]), name
        assert np.array_equal(reused[name], whole[name]), name


@pytest.mark.slow
def test_pair_list_holds_at_x_tilde_of_a_step_longer_than_its_skin(comm, mpi_tmp_path):
    # At dt = 20 ns the projectile comes 62 um closer to the plate on the way
    # to x~ (E19), more than a skin of 0.05 dx (25 um) covers: the pair list,
    # built with the step's reach (ParticleManager.room), must hold every pair
    # within the support there, as a list with a skin of 2 dx (room for every
    # move of these steps) does. The steps must be bitwise the same (measured:
    # without the reach in the list, P differed by 17 % after 30 steps).
    def run(outdir, skin):
        sim = make_sim(comm, outdir, _impact_case(outdir, 1e-6), dt=2e-8, dx=5e-4, skin_over_dx=skin)
        advance(sim, 30)
        return _gathered(comm, sim), sim.manager.rebuilds

    tight, rebuilds = run(mpi_tmp_path / "tight", 0.05)
    wide, wide_rebuilds = run(mpi_tmp_path / "wide", 2.0)
    assert rebuilds > 4 * wide_rebuilds  # the tight list was rebuilt nearly every step
    assert np.abs(tight["P"]).max() > 0.0  # the bodies are in contact
    for name in ("x", "u", "P", "S", "rho"):
        assert np.array_equal(tight[name], wide[name]), name


@pytest.mark.slow
def test_explicit_steps_at_their_stable_step_are_bitwise_those_of_a_wide_skin(comm, mpi_tmp_path, monkeypatch):
    # SAV1 at E37's step (about 25 ns at 0.5 mm): each particle's own
    # allowance (skin / 2 plus LIST_STEPS steps at its speed) and the step's
    # reach (half a step at u^n, to the predictor's positions) keep every pair
    # within the support, so the steps on a 0.05 dx skin are bitwise those on
    # a 2 dx one, and the support cut with each particle's own width (the
    # same cut for both stages) bitwise those of a fresh cut at every call.
    from sphpetsc.schemes import base, explicit

    def run(outdir, skin):
        sim = make_sim(comm, outdir, _impact_case(outdir, 1e-6), dt=1e-7, dx=5e-4, skin_over_dx=skin,
                       scheme="sav1")
        for _ in range(30):
            sim.advance(sim.next_dt())
        return _gathered(comm, sim), sim.manager.rebuilds, sim.scheme.support_cuts

    tight, rebuilds, cuts = run(mpi_tmp_path / "tight", 0.05)
    wide, wide_rebuilds, _ = run(mpi_tmp_path / "wide", 2.0)
    assert wide_rebuilds < rebuilds <= 10 and cuts <= 30  # lists outlive steps, a cut serves both stages
    assert np.abs(tight["P"]).max() > 0.0  # the bodies are in contact
    for name in ("x", "u", "P", "S", "rho", "e"):
        assert np.array_equal(tight[name], wide[name]), name
    monkeypatch.setattr(explicit, "CUT_STEPS", 0.0)
    monkeypatch.setattr(base, "CUT_RESERVE", 0.0)
    fresh, _, fresh_cuts = run(mpi_tmp_path / "fresh", 0.05)
    assert fresh_cuts == 60
    for name in ("x", "u", "P", "S", "rho", "e"):
        assert np.array_equal(tight[name], fresh[name]), name


def test_a_step_that_outruns_its_pair_list_stops_every_rank(comm, mpi_tmp_path):
    # A stressed disk at rest: the step's reach, 2.2 dt |u~| = 0, cannot foresee
    # E17's acceleration, and with a skin of 1e-6 dx its pairs come closer on
    # the way to x~ than the list allows. The run stops on every rank, naming
    # the fix, instead of stepping on a list that may miss pairs.
    from sphpetsc.errors import SimulationError

    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0.0, 0.0), 4e-3)], dx=5e-4, dt=1e-8,
                   skin_over_dx=1e-6)
    p = sim.particles
    p.S[: p.n_owned] = np.random.default_rng(11).normal(0.0, 5e8, (p.n_owned, 3))
    sim.manager.update_ghosts(p, ["S"])
    with pytest.raises(SimulationError, match="at step 1, .*decrease numerics.dt or increase numerics.skin_over_dx"):
        sim.advance(sim.case.numerics.dt)


def test_a_step_does_at_least_the_numpy_floor_of_gathers_and_pair_sums(comm, mpi_tmp_path, monkeypatch):
    # drivers/bench_operators.py prices the least numpy work of a step by
    # equation (FLOOR, docs/BENCHMARKS.md); a step of a collision must do at
    # least its gathers (np.take of pair length, ghosts' packing is shorter)
    # and its pair sums, or the table claims more than the step needs.
    import importlib.util

    from sphpetsc.core.neighbours import PairList
    from sph_setup import REPO

    spec = importlib.util.spec_from_file_location("bench_operators", REPO / "drivers" / "bench_operators.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bodies = [disk("a", (-4.01e-3, 0.0), 4e-3, (600.0, 0.0)), disk("b", (4.01e-3, 1e-3), 4e-3, (-300.0, 0.0))]
    sim = make_sim(comm, mpi_tmp_path, bodies, dt=2e-9)
    advance(sim, 5)
    counts = {"gathers": 0, "pair sums": 0}
    n_local = len(sim.particles.h)
    take, pair_sum = np.take, PairList.pair_sum

    def counted_take(a, index, *args, **kwargs):
        counts["gathers"] += np.size(index) >= n_local
        return take(a, index, *args, **kwargs)

    def counted_sum(self, *args, **kwargs):
        counts["pair sums"] += 1
        return pair_sum(self, *args, **kwargs)

    monkeypatch.setattr(np, "take", counted_take)
    monkeypatch.setattr(PairList, "pair_sum", counted_sum)
    advance(sim, 1)
    assert counts["gathers"] >= sum(row[1] for row in bench.FLOOR), counts
    assert counts["pair sums"] >= sum(row[2] for row in bench.FLOOR), counts


# ---------------------------------------------------------------------------
# the compressible projection (docs/METHOD.md E24-E28)

def _compressible(outdir, steps, c0=None, **numerics):
    """A short impact with the compressible projection (``c0`` [m/s]: the
    aluminium's sound speed overridden), after ``steps`` steps."""
    materials = {} if c0 is None else {"aluminium": {"c0": c0}}
    sim = make_sim(MPI.COMM_WORLD, outdir, _impact_case(outdir, 1e-6), dt=5e-10, materials=materials,
                   projection="compressible", **numerics)
    advance(sim, steps)
    return sim


def test_default_projection_is_bitwise_the_incompressible_one(comm, mpi_tmp_path):
    runs = []
    for name, numerics in (("unset", {}), ("named", {"projection": "incompressible"})):
        sim = make_sim(comm, mpi_tmp_path / name, _impact_case(mpi_tmp_path, 1e-6), dt=5e-10, **numerics)
        advance(sim, 40)
        runs.append(_gathered(comm, sim))
    assert np.abs(runs[0]["P"]).max() > 0.0
    for name in ("x", "u", "P", "S", "rho", "eps_p"):
        assert np.array_equal(runs[0][name], runs[1][name]), name


def test_a_stiff_compressible_material_gives_the_incompressible_pressures(comm, mpi_tmp_path):
    # c0 = 1e9 m/s: the diagonal term is (dx / (c0 dt))^2 = 1e-6 of the
    # couplings, and P is E20's with relaxation 1 to 1e-6 of its largest value
    # (measured: 1.0e-8 after 50 steps, 2.2e-7 after 10). The linear
    # relation: the Hugoniot's right-hand side P~/K~ = eta~ (1 - s eta~) /
    # (1 + s eta~) differs from E20's eta~ at second order in the step's
    # compression (measured 6e-5 of the largest P with it). Without the shock
    # dissipation, whose Pi_ab grows with c0 (E38) and which E20 does not have.
    steps = 50
    stiff = _gathered(comm, _compressible(mpi_tmp_path / "stiff", steps, c0=1e9, pressure_density="linear",
                                          shock_viscosity=(0.0, 0.0)))
    sim = make_sim(comm, mpi_tmp_path / "incompressible", _impact_case(mpi_tmp_path, 1e-6), dt=5e-10,
                   projection_relaxation=1.0)
    advance(sim, steps)
    exact = _gathered(comm, sim)
    scale = np.abs(exact["P"]).max()
    assert scale > 1e10
    assert np.abs(stiff["P"] - exact["P"]).max() < 1e-6 * scale
    assert np.abs(stiff["x"] - exact["x"]).max() < 1e-9 * DX


def test_compressible_density_after_the_step_is_the_relations(comm, mpi_tmp_path):
    # The density after the step, rho~ / (1 - dt^2 L(P)), is the linear
    # relation's rho0 / (1 - P/K) to the solver tolerance (E28; measured
    # 1e-12 after the first steps, 6e-10 at most), the impact compresses
    # the aluminium (by 8 % within 30 ns at 3.1 km/s) and the PPE needs
    # fewer iterations than E20's.
    from sphpetsc.materials.pressure_density import hugoniot_pressure

    sim = _compressible(mpi_tmp_path, 60, pressure_density="linear")
    p, n = sim.particles, sim.particles.n_owned
    bulk = p.rho0[:n] * 5328.0 ** 2
    worst = float(np.abs(p.rho[:n] * (1.0 - p.P[:n] / bulk) / p.rho0[:n] - 1.0).max(initial=0.0))
    assert comm.allreduce(worst, op=MPI.MAX) < 1e-8
    assert comm.allreduce(float((p.rho[:n] / p.rho0[:n]).max(initial=0.0)), op=MPI.MAX) > 1.05
    assert np.mean(sim.ppe_iterations) < 4.0  # (measured 2.4; E20 with relaxation 1: 4.5)
    # The Hugoniot relation, linearised about rho~ (E26): P after the step is
    # P_H of the density after it to second order in the step's change of eta
    # (the default relation).
    sim = _compressible(mpi_tmp_path / "hugoniot", 60)
    p, n = sim.particles, sim.particles.n_owned
    want, _ = hugoniot_pressure(1.0 - p.rho0[:n] / p.rho[:n], p.rho0[:n] * 5328.0 ** 2, np.full(n, 1.338))
    scale = comm.allreduce(float(np.abs(p.P[:n]).max(initial=0.0)), op=MPI.MAX)
    error = comm.allreduce(float(np.abs(p.P[:n] - want).max(initial=0.0)), op=MPI.MAX)
    print(f"Hugoniot relation after 60 steps: |P - P_H(rho)| <= {error / scale:.1e} of max P = {scale:.3g} Pa")
    assert error < 1e-6 * scale  # (measured 1e-9)


def test_the_next_step_sees_the_carried_compression(comm, mpi_tmp_path):
    # A disk at rest compressed to the linear relation's density of 1 GPa:
    # the next step's PPE starts from rho~ = that density and returns the
    # relation's pressure inside, where the free surface's release (P = 0)
    # has not arrived (measured: within 1.1e-10 of 1 GPa after one step).
    sim = make_sim(comm, mpi_tmp_path, [disk("a", (0.0, 0.0), 5e-3)], dt=5e-10, projection="compressible",
                   pressure_density="linear")
    p = sim.particles
    bulk = 2785.0 * 5328.0 ** 2
    p.rho[:] = p.rho0 / (1.0 - 1e9 / bulk)
    p.h[:] = p.h0 * (p.rho0 / p.rho) ** 0.5
    advance(sim, 1)
    p, n = sim.particles, sim.particles.n_owned
    inner = np.hypot(p.x[:n, 0], p.x[:n, 1]) < 3e-3
    assert comm.allreduce(int(inner.sum()), op=MPI.SUM) > 50
    print(f"carried compression: interior P / 1 GPa - 1 within {np.abs(p.P[:n][inner] / 1e9 - 1.0).max(initial=0.0):.1e}")
    assert np.all(np.abs(p.P[:n][inner] / 1e9 - 1.0) < 1e-6)
