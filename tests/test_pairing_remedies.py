"""Remedies for pairing beside the method: density invariance (E29-E30,
ProjectionScheme.restore_positions: the lattice's kernel sum, a close pair
moved apart by the position correction, a lattice left where it is; its
solve's own options prefix dinv_, and unused options reported) and
Monaghan's artificial stress (E31: tension only, a pair under tension pushed
apart with momentum kept, a lattice unmoved); the settings' checks."""
import re

import numpy as np
import pytest
from mpi4py import MPI

from sphpetsc.core import kernel
from sphpetsc.core import stress
from sphpetsc.core import operators as op
from sphpetsc.setup.case import case_from_dict
from sphpetsc.errors import CaseError
from sphpetsc.schemes.base import StepParams
from sphpetsc.schemes.projection import ProjectionScheme
from sphpetsc.schemes.surface import free_surface
from sphpetsc.solvers.ppe import DENSITY_INVARIANCE_PREFIX, PREFIX, default_options
from sphpetsc.setup.blocks import distribute, lattice_block
from sph_setup import REPO, gather_by_gid, ppe_options

DX = 1e-4
N_SIDE = 16


def test_lattice_sum_is_the_kernel_sum_of_a_lattice_bulk():
    # The infinite lattice's sum against the direct sum at the middle of a large patch.
    for smoothing in [part() for _, part in kernel.KERNELS.items()]:
        g = np.arange(-6.0, 7.0)
        r = np.hypot(*np.meshgrid(g, g, indexing="ij"))
        assert smoothing.lattice_sum(1.5) == pytest.approx(float(np.sum(smoothing.w(r, 1.5))), rel=1e-14)
        assert 1.0 < smoothing.lattice_sum(1.5) < 1.006
    assert kernel.CUBIC_SPLINE.lattice_sum(1.5) == pytest.approx(1.00344, abs=1e-5)


def _corrected(comm, lat, beta):
    """(positions before, positions after one restore_positions of beta, by gid; the kernel sums before, after)."""
    mgr, p = distribute(comm, lat, 0.5 * DX)
    params = StepParams(gravity=(0.0, 0.0), free_surface_threshold=1.9, szz_in_yield=False, dim=2,
                        free_surface_test="truncated_support", density_invariance=beta)
    scheme = ProjectionScheme(comm, mgr, np.array([27.6e9]), np.array([0.3e9]), params)
    scheme.structure_changed()
    n, n_global = p.n_owned, len(lat["x"])
    vol = p.m / p.rho
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    dirichlet = np.zeros(p.n_total)
    dirichlet[:n] = free_surface(g, vol, p.rho, p.rho0, 1.9, 2, op.kernel_sum(g, vol, p.h))
    mgr.update_arrays([dirichlet], n)
    before = gather_by_gid(comm, p, p.x[:n], n_global), gather_by_gid(comm, p, op.kernel_sum(g, vol, p.h), n_global)
    scheme.restore_positions(p, g, dirichlet > 0.5, 1e-9)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    after = gather_by_gid(comm, p, p.x[:n], n_global), gather_by_gid(comm, p, op.kernel_sum(g, p.m / p.rho, p.h),
                                                                      n_global)
    return before, after


def test_a_close_pair_is_moved_apart_and_a_lattice_is_not_moved(comm):
    with ppe_options([("dinv_ksp_rtol", "1e-10")]):  # the density invariance's solve (E29-E30)
        # A lattice: its bulk is at the lattice sum and its outer layers are Dirichlet rows: nothing moves.
        (x0, _), (x1, _) = _corrected(comm, lattice_block(N_SIDE, DX), 0.5)
        assert np.abs(x1 - x0).max() < 1e-9 * DX
        # A pair 0.3 dx apart in the bulk: its kernel sums' excess (4.8 and 7.9 %) falls (to 3.4 and 6.1 %), and it moves apart.
        lat = lattice_block(N_SIDE, DX)
        k = (N_SIDE // 2) * N_SIDE + N_SIDE // 2  # k + 1 is its neighbour at +dx in y
        lat["x"][k, 1] += 0.7 * DX
        (x0, s0), (x1, s1) = _corrected(comm, lat, 0.5)
    lattice = kernel.CUBIC_SPLINE.lattice_sum(1.5)
    e0, e1 = s0[[k, k + 1]] / lattice - 1.0, s1[[k, k + 1]] / lattice - 1.0
    assert e0.min() > 0.04 and np.all(e1 < 0.8 * e0)
    assert np.linalg.norm(x1[k + 1] - x1[k]) > np.linalg.norm(x0[k + 1] - x0[k])
    assert np.abs(x1 - x0).max() <= 0.05 * 1.5 * DX * (1 + 1e-12)  # the shift's cap


def _invariance_scheme(comm, beta=0.5):
    """A ProjectionScheme with density invariance beta on a small lattice, its
    solvers set up (structure_changed)."""
    mgr, p = distribute(comm, lattice_block(8, DX), 0.5 * DX)
    params = StepParams(gravity=(0.0, 0.0), free_surface_threshold=1.9, szz_in_yield=False, dim=2,
                        density_invariance=beta)
    scheme = ProjectionScheme(comm, mgr, np.array([27.6e9]), np.array([0.3e9]), params)
    scheme.structure_changed()
    return scheme


def test_density_invariance_solve_has_its_own_options_prefix(comm):
    # E29-E30's second solve has a KSP of its own, prefix dinv_: it reads
    # -dinv_ksp_rtol and the PPE does not; -ppe_* options do not carry over to
    # it (it takes the same code defaults instead).
    assert (PREFIX, DENSITY_INVARIANCE_PREFIX) == ("ppe_", "dinv_")
    with ppe_options([("dinv_ksp_rtol", "1e-3"), ("ppe_ksp_rtol", "1e-10")]):
        scheme = _invariance_scheme(comm)
        ppe, dinv = scheme.ppe.ksp, scheme.invariance_solver.ksp
        assert (ppe.getOptionsPrefix(), dinv.getOptionsPrefix()) == ("ppe_", "dinv_")
        assert dinv.getTolerances()[0] == 1e-3 and ppe.getTolerances()[0] == 1e-10
        assert scheme.solvers == [scheme.ppe, scheme.invariance_solver]
    # The PPE's options given (a case's [petsc] table of ppe_* only, and the
    # PPE's code defaults alone): the second solve has the code defaults, put
    # in place when it is made.
    with ppe_options([("ppe_ksp_rtol", "1e-10"), ("ppe_ksp_type", "gmres")], prefixes=[PREFIX]):
        scheme = _invariance_scheme(comm)
        ppe, dinv = scheme.ppe.ksp, scheme.invariance_solver.ksp
        assert (ppe.getType(), ppe.getTolerances()[0]) == ("gmres", 1e-10)
        defaults = dict(default_options(DENSITY_INVARIANCE_PREFIX))
        assert (dinv.getType(), dinv.getTolerances()[0]) == (defaults["dinv_ksp_type"], 1e-8) == ("cg", 1e-8)
        assert dinv.getPC().getType() == defaults["dinv_pc_type"]
        assert scheme.invariance_solver.pc_reuse == 5
    # Its own -dinv_pc_reuse, and no second solver (nor its stage) without density invariance.
    with ppe_options([("dinv_pc_reuse", "2")]):
        assert _invariance_scheme(comm).invariance_solver.pc_reuse == 2
        assert _invariance_scheme(comm).ppe.pc_reuse == 5
        scheme = _invariance_scheme(comm, beta=0.0)
        assert scheme.invariance_solver is None and scheme.solvers == [scheme.ppe]
        assert "restore_density_invariance" not in scheme.stage_names


def test_the_steps_stages_are_chosen_by_the_settings(comm):
    # Every optional setting is a stage in the step's sequence or not (a setting
    # with two forms picks one of two stages), in the method's order.
    mgr, _ = distribute(comm, lattice_block(8, DX), 0.5 * DX)

    def stages(**settings):
        params = StepParams(gravity=(0.0, 0.0), free_surface_threshold=1.9, szz_in_yield=False, dim=2, **settings)
        with ppe_options():  # (the solvers' code defaults, removed afterwards)
            return ProjectionScheme(comm, mgr, np.array([27.6e9]), np.array([0.3e9]), params).stage_names

    default = stages()
    assert default == ["body_force", "geometry_at_x", "stress_update", "stress_acceleration", "velocity_update",
                       "geometry_at_x_tilde", "provisional_density", "surface_by_divergence", "exchange_rows",
                       "dirichlet_at_surface", "ppe_operator", "incompressible_source", "solve_ppe", "project", "positions",
                       "smoothing_lengths"]
    every = stages(artificial_stress=0.3, free_surface_test="truncated_support",
                   free_surface_condition="extrapolated", surface_pressure="traction_free",
                   density_invariance=0.1, shifting=1.0)
    added = {"add_artificial_stress", "kernel_sums_at_x_tilde", "flag_sparse_support", "traction_free_surface",
             "extrapolated_surface_rows", "restore_density_invariance", "shift_particles"}
    swapped = {"surface_by_divergence": "surface_by_truncated_support",
               "dirichlet_at_surface": "dirichlet_at_sparse_support"}
    assert [swapped.get(s, s) for s in default] == [s for s in every if s not in added]
    assert set(every) - {swapped.get(s, s) for s in default} == added
    assert every.index("add_artificial_stress") == every.index("stress_acceleration") + 1
    assert every.index("restore_density_invariance") < every.index("shift_particles") < every.index("smoothing_lengths")
    assert stages(free_surface_condition="extrapolated")[7:11] == [
        "kernel_sums_at_x_tilde", "surface_by_divergence", "flag_sparse_support", "exchange_rows"]


@pytest.mark.skip_in_parallel  # launches its own mpirun
@pytest.mark.parametrize("beta", [0.1, 0.0])
@pytest.mark.slow
def test_unused_solver_options_are_reported(tmp_path, beta):
    # -options_left (on for sphpetsc run) reports the options nothing read, of
    # either prefix (misspelt ones), and none of the code defaults, whether the
    # run makes the density invariance's solve or not; a -dinv_* option PETSc
    # refuses stops the run before it writes, like a -ppe_* one.
    import shutil
    import subprocess
    import sys

    from sph_setup import mpi_env

    def run(out, *flags):
        cmd = [shutil.which("mpirun"), "-n", "2", "--oversubscribe", sys.executable, "-m", "sphpetsc", "run",
               str(REPO / "cases" / "howell_ball_al_al_coarse.toml"), "--out", str(out),
               "--set", "numerics.dx=5e-4", "--set", "numerics.dt=1e-9", "--set", "output.every=0.0",
               "--set", "numerics.t_end=2e-9", "--set", f"numerics.density_invariance={beta}", *flags]
        return subprocess.run(cmd, env=mpi_env(), capture_output=True, text=True, timeout=120,
                              stdin=subprocess.DEVNULL, cwd=REPO)

    proc = run(tmp_path / "o", "-dinv_ksp_typo", "cg", "-ppe_ksp_typo", "cg", "-dinv_ksp_rtol", "1e-9")
    assert proc.returncode == 0, proc.stderr
    left = re.findall(r"Option left: name:-(\S+)", proc.stdout + proc.stderr)
    assert sorted(set(left)) == ["dinv_ksp_typo", "ppe_ksp_typo"], proc.stdout + proc.stderr
    proc = run(tmp_path / "bad", "-dinv_ksp_type", "nosuch")
    lines = [line for line in proc.stderr.splitlines() if line.startswith("sphpetsc: error:")]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "density-invariance solver" in lines[0] and "-dinv_ksp_type nosuch" in lines[0], proc.stderr
    assert not (tmp_path / "bad").exists()


def test_density_invariance_setting_and_its_checks():
    base = {"numerics": {"dx": 1e-4, "dt": 1e-9, "t_end": 1e-6},
            "bodies": [{"name": "b", "shape": "disk", "material": "aluminium", "centre": [0, 0], "radius": 1e-3}]}
    assert case_from_dict(base).numerics.density_invariance == 0.0
    base["numerics"]["density_invariance"] = 0.1
    assert case_from_dict(base).numerics.density_invariance == 0.1
    for bad in (-0.1, 1.5, "yes"):
        base["numerics"]["density_invariance"] = bad
        with pytest.raises(CaseError, match=r"^numerics\.density_invariance: "):
            case_from_dict(base)


def test_artificial_stress_is_minus_epsilon_times_the_tensile_principal_part():
    eps = 0.3
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    e1, e2 = np.array([c, s]), np.array([-s, c])
    # In-plane total stress -P I + S with principal values 2e8 (along e1) and -5e8 (along e2).
    sigma = 2e8 * np.outer(e1, e1) - 5e8 * np.outer(e2, e2)
    pressure = 1e8
    dev = sigma + pressure * np.eye(2)  # S = sigma + P I
    voigt = np.array([[dev[0, 0], dev[1, 1], dev[0, 1]]])
    want = -eps * 2e8 * np.outer(e1, e1)
    got = stress.artificial_stress(voigt, np.array([pressure]), eps)[0]
    assert got == pytest.approx([want[0, 0], want[1, 1], want[0, 1]], abs=1e-6)
    # All compressive, or isotropic tension T: zero, and -eps T I.
    assert np.all(stress.artificial_stress(np.array([[1e8, -1e8, 5e7]]), np.array([1e9]), eps) == 0.0)
    assert stress.artificial_stress(np.zeros((1, 3)), np.array([-1e8]), eps)[0] == pytest.approx([-3e7, -3e7, 0.0])


def test_artificial_stress_pushes_a_pair_under_tension_apart_and_keeps_momentum(comm):
    # A lattice under uniaxial tension sigma_xx = 1e8 Pa with a pair 0.5 dx apart along x in
    # the bulk: E31 accelerates its ends apart; its pair terms are equal and opposite, so the
    # total force is zero; the bulk far from the pair feels nothing (the lattice's symmetry).
    lat = lattice_block(N_SIDE, DX)
    k = (N_SIDE // 2) * N_SIDE + N_SIDE // 2
    j = k + N_SIDE  # the neighbour at +dx in x (index = i N + j, x from i)
    lat["x"][k, 0] += 0.5 * DX
    mgr, p = distribute(comm, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    tension = stress.artificial_stress(np.tile([1e8, 0.0, 0.0], (p.n_total, 1)), np.zeros(p.n_total), 0.3)
    acc = op.artificial_stress_acceleration(g, tension, p.rho, p.m, DX)
    n, n_global = p.n_owned, len(lat["x"])
    total = comm.allreduce(np.sum(p.m[:n, None] * acc, axis=0))
    scale = comm.allreduce(float(np.abs(p.m[:n, None] * acc).sum()))
    everyone = gather_by_gid(comm, p, acc, n_global)
    assert scale > 0.0 and np.abs(total).max() < 1e-12 * scale
    assert everyone[j, 0] - everyone[k, 0] > 0.0  # apart along the pair
    x0 = lat["x"]
    far = (np.hypot(*(x0 - x0[k]).T) > 4 * DX) & np.all(np.abs(x0) < (N_SIDE / 2 - 4) * DX, axis=1)
    assert np.abs(everyone[far]).max() < 1e-9 * np.abs(everyone[[j, k]]).max()


def test_closeness_to_a_power_is_the_power_of_the_closeness(comm):
    # E31's f_ab^n by squarings and products, against numpy's power of f_ab, on a lattice with
    # a pair 0.3 dx apart (f_ab 1.70 at h = 1.5 dx): to round-off for every n up to 6, and f = 1 at dx.
    lat = lattice_block(N_SIDE, DX)
    k = (N_SIDE // 2) * N_SIDE + N_SIDE // 2
    lat["x"][k, 0] += 0.7 * DX
    mgr, p = distribute(comm, lat, 0.5 * DX)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    f = op.closeness(g, DX)
    # the close pair is on one rank: its f over all ranks
    assert comm.allreduce(float(f.max()), op=MPI.MAX) > 1.6 and np.any(np.abs(f - 1.0) < 1e-12)
    for n in range(1, 7):
        assert op.closeness(g, DX, n) == pytest.approx(np.power(f, n), rel=1e-14)


def test_artificial_stress_setting_and_its_checks():
    base = {"numerics": {"dx": 1e-4, "dt": 1e-9, "t_end": 1e-6},
            "bodies": [{"name": "b", "shape": "disk", "material": "aluminium", "centre": [0, 0], "radius": 1e-3}]}
    assert case_from_dict(base).numerics.artificial_stress == 0.0
    for bad in (-0.1, 2.0):
        base["numerics"]["artificial_stress"] = bad
        with pytest.raises(CaseError, match=r"^numerics\.artificial_stress: "):
            case_from_dict(base)
