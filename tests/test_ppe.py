"""Pressure Poisson solve: manufactured solution on a disk, 1 vs N ranks,
the paper's point iteration as a PETSc option set, and each solve's options
under its own prefix (ppe_, and dinv_ for the density invariance's)."""
import numpy as np
import pytest
from mpi4py import MPI
from petsc4py import PETSc

from sphpetsc.core import kernel
from sphpetsc.core import operators as op
from sphpetsc.errors import CaseError
from sphpetsc.solvers.ppe import (DENSITY_INVARIANCE_PREFIX, PREFIX, SOLVERS, PressureSolver, check_options,
                                  default_options)
from sphpetsc.schemes.surface import free_surface, surface_extrapolation
from sphpetsc.setup.blocks import RHO0, distribute, lattice_block
from sph_setup import gather_by_gid, on_full_list, ppe_options

P0 = 1e9  # Pa
RADIUS = 1e-3  # m


@pytest.fixture(autouse=True, name="ppe_options")
def _ppe_options():
    """Code defaults plus a tight tolerance; after the test the options
    database is as it was."""
    with ppe_options([("ppe_ksp_rtol", "1e-10")]) as opts:
        yield opts


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("hypre"), reason="PETSc without hypre")
def test_default_smoother_only_with_boomeramg(ppe_options):
    # The fixture put the code defaults (BoomerAMG) in the database.
    assert ("ppe_pc_hypre_boomeramg_relax_type_all", "Jacobi") in default_options()
    # Another PC chosen (command line or case file): no hypre options that would go unused.
    ppe_options.setValue("ppe_pc_type", "gamg")
    assert not any("hypre" in name for name, _ in default_options())
    ppe_options.setValue("ppe_pc_type", "hypre")
    ppe_options.setValue("ppe_pc_hypre_type", "euclid")
    assert not any("boomeramg" in name for name, _ in default_options())


def test_each_solve_has_the_same_code_defaults_under_its_own_prefix_and_checked_flags(comm, ppe_options):
    # The density invariance's solve (E29-E30) has the PPE's code defaults
    # under its own prefix; its flags are checked like the PPE's, and a
    # refused one is named with its prefix.
    assert list(SOLVERS) == [PREFIX, DENSITY_INVARIANCE_PREFIX] == ["ppe_", "dinv_"]
    assert ([(k.removeprefix("dinv_"), v) for k, v in default_options(DENSITY_INVARIANCE_PREFIX)]
            == [(k.removeprefix("ppe_"), v) for k, v in default_options()])
    assert all(k.startswith("dinv_") for k, _ in default_options(DENSITY_INVARIANCE_PREFIX))
    check_options(comm)
    ppe_options["dinv_pc_reuse"] = "0"
    with pytest.raises(CaseError, match=r"^-dinv_pc_reuse 0: give an integer >= 1"):
        check_options(comm)
    ppe_options["dinv_pc_reuse"] = "5"
    ppe_options["dinv_pc_near_radius"] = "-1"
    with pytest.raises(CaseError, match=r"^-dinv_pc_near_radius -1.0: give a number >= 0"):
        check_options(comm)
    ppe_options["dinv_pc_near_radius"] = "0"
    ppe_options["dinv_ksp_type"] = "nosuch"
    with pytest.raises(CaseError, match=r"^the density-invariance solver's options were refused "
                                        r"\(-dinv_ksp_type nosuch\): .*Unable to find requested KSP type nosuch"):
        check_options(comm)
    ppe_options.delValue("-dinv_ksp_type")
    check_options(comm)
    # A solver of either prefix reads only its own flags.
    ppe_options["dinv_ksp_rtol"] = "1e-3"
    solvers = [PressureSolver(comm), PressureSolver(comm, DENSITY_INVARIANCE_PREFIX)]
    mgr, _ = distribute(comm, lattice_block(6, 1e-4), 0.5e-4)
    for solver in solvers:
        solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    assert [s.ksp.getOptionsPrefix() for s in solvers] == ["ppe_", "dinv_"]
    assert [s.ksp.getTolerances()[0] for s in solvers] == [1e-10, 1e-3]  # (the fixture's -ppe_ksp_rtol)


def _disk_problem(comm, n_side, threshold=1.5):
    """PPE of the manufactured field P* = P0 (1 - r^2/R^2) on a disk of particles:
    div((1/rho) grad P*) = -4 P0 / (rho R^2), P* ~ 0 on the free surface."""
    dx = 2 * RADIUS / n_side
    lat = lattice_block(n_side, dx, disk=True)
    mgr, p = distribute(comm, lat, 0.5 * dx)
    return (mgr, p, *_disk_system(mgr, p, threshold), len(lat["gid"]))


def _disk_system(mgr, p, threshold=1.5):
    """(w, Dirichlet flags, right-hand side, P*) of the disk problem on the
    manager's current layout (the free-surface test at ``threshold``)."""
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    vol = p.m / p.rho
    n = p.n_owned
    fixed = np.zeros(p.n_total)
    fixed[:n] = free_surface(g, vol, p.rho, p.rho0, threshold)
    mgr.update_arrays([fixed], n)
    w = op.laplacian_weights(g, p.m, p.rho)
    # Row a of the matrix is -m_a times E12, so the right-hand side is -m_a L(P*).
    rhs = p.m[:n] * 4.0 * P0 / (RHO0 * RADIUS**2)
    exact = P0 * (1.0 - np.sum(p.x[:n] ** 2, axis=1) / RADIUS**2)
    return w, fixed > 0.5, rhs, exact


def _solve(comm, n_side):
    mgr, p, w, fixed, rhs, exact, n_global = _disk_problem(comm, n_side)
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    pressure = solver.solve(w, fixed, rhs, np.zeros(p.n_owned))
    return p, pressure, exact, fixed[: p.n_owned], solver, n_global


def test_manufactured_pressure_error_falls_with_resolution(comm):
    # The largest error sits on the Dirichlet layer (P = 0 where P* ~ P0 dx / R):
    # first order in dx.
    errors, inner = [], []
    for n_side in (20, 40, 80):
        p, pressure, exact, fixed, solver, _ = _solve(comm, n_side)
        assert solver.reason > 0
        assert np.all(pressure[fixed] == 0.0)
        err = np.abs(pressure - exact)
        errors.append(comm.allreduce(float(err.max(initial=0.0)), op=MPI.MAX) / P0)
        inner.append(comm.allreduce(float(err[~fixed].max(initial=0.0)), op=MPI.MAX) / P0)
    print(f"PPE manufactured solution: max error / P0 = {errors}, off the surface {inner}")
    assert errors[-1] < 0.06 and inner[-1] < 0.06
    assert errors[0] > errors[1] > errors[2]
    assert inner[0] > inner[1] > inner[2]


def test_extrapolated_surface_rows_are_nine_times_closer_to_the_field(comm):
    # The same manufactured field with the two outer rows (threshold 1.9) as
    # unknowns whose missing neighbours carry P extrapolated through P* = 0 on the
    # surface (E32, surface.surface_extrapolation), no Dirichlet row: first order in
    # dx like the Dirichlet rows, over nine times closer to P* (measured: the
    # Dirichlet rows' error over this one 10.3 / 10.2 / 9.9 at 20 / 40 / 80
    # across, so not ten at every size), and the rows off the surface too.
    lattice = kernel.CUBIC_SPLINE.lattice_sum(1.5)
    errors, dirichlet_errors = [], []
    for n_side in (20, 40, 80):
        mgr, p, w, fixed, rhs, exact, _ = _disk_problem(comm, n_side, threshold=1.9)
        g, vol, n = op.PairGeometry(mgr.pairs, p.x, p.h), p.m / p.rho, p.n_owned
        solver = PressureSolver(comm)
        solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
        held = solver.solve(w, fixed, rhs, np.zeros(n))
        term = np.where(fixed[:n], surface_extrapolation(g, w, op.kernel_sum(g, vol, p.h) / lattice, p.h), 0.0)
        free = solver.solve(w, np.zeros(p.n_total, bool), rhs, np.zeros(n), diagonal=term)
        assert solver.reason > 0
        errors.append(comm.allreduce(float(np.abs(free - exact).max(initial=0.0)), op=MPI.MAX) / P0)
        dirichlet_errors.append(comm.allreduce(float(np.abs(held - exact).max(initial=0.0)), op=MPI.MAX) / P0)
    print(f"extrapolated surface rows: max error / P0 = {errors}; Dirichlet rows {dirichlet_errors}")
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.012
    assert all(9.0 * e < d for e, d in zip(errors, dirichlet_errors))


@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="compares all ranks with one: the same run on one "
                    "process (run under mpirun -n 2)")
def test_one_and_all_ranks_agree(comm):
    p, pressure, _, _, _, n_global = _solve(comm, 40)
    p1, pressure1, _, _, _, _ = _solve(MPI.COMM_SELF, 40)
    got = gather_by_gid(comm, p, pressure, n_global)
    want = np.empty(n_global)
    want[p1.gid[: p1.n_owned]] = pressure1
    assert np.abs(got - want).max() < 1e-7 * P0


def test_point_iteration_reaches_same_answer(comm, ppe_options):
    p, pressure, _, _, solver, n_global = _solve(comm, 24)
    default_its = solver.iterations
    ppe_options["ppe_ksp_type"] = "richardson"
    ppe_options["ppe_pc_type"] = "jacobi"
    ppe_options["ppe_ksp_max_it"] = 200000
    try:
        p2, point, _, _, slow, _ = _solve(comm, 24)
        assert slow.ksp.getType() == "richardson" and slow.ksp.getPC().getType() == "jacobi"
    finally:
        ppe_options["ppe_ksp_type"] = "cg"
        ppe_options.delValue("-ppe_pc_type")
        ppe_options["ppe_pc_type"] = dict(default_options())["ppe_pc_type"]
    a = gather_by_gid(comm, p, pressure, n_global)
    b = gather_by_gid(comm, p2, point, n_global)
    assert np.abs(a - b).max() < 1e-6 * P0
    print(f"PPE iterations: default {default_its}, point iteration {slow.iterations}")
    assert slow.iterations > 10 * default_its


def test_each_solve_assembles_its_own_values(comm):
    # The pattern is set once per pair list, the matrix built by every solve;
    # doubling the weights must halve the pressure (a stale matrix would not),
    # and the assembled operator must equal the E12 sum row by row.
    mgr, p, w, fixed, rhs, _, _ = _disk_problem(comm, 30)
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    n = p.n_owned
    first = solver.solve(w, fixed, rhs, np.zeros(n))
    x = solver.x.duplicate()
    x.array[:] = np.where(fixed[:n], 0.0, first)
    y = solver.mat.createVecLeft()
    solver.mat.mult(x, y)
    full = np.zeros(p.n_total)
    full[:n] = x.array
    mgr.update_arrays([full], n)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    # Interior rows: (A P)_a = -m_a L(P)_a with the E12 operator.
    want = -p.m[:n] * op.weighted_laplacian(g, w, full, p.m)
    assert np.allclose(y.array[~fixed[:n]], want[~fixed[:n]], rtol=1e-12, atol=1e-12 * np.abs(want).max())
    second = solver.solve(2.0 * w, fixed, rhs, np.zeros(n))
    scale = comm.allreduce(float(np.abs(first).max(initial=0.0)), op=MPI.MAX)
    assert np.abs(second - 0.5 * first).max() < 1e-6 * scale


def test_matrix_stores_only_the_nonzero_couplings(comm):
    # Skin pairs (w = 0) and Dirichlet couplings are dropped, each row keeps
    # its diagonal, and columns are sorted within each row (PETSc's AIJ).
    mgr, p, w, fixed, rhs, _, _ = _disk_problem(comm, 30)
    pairs, n = mgr.pairs, p.n_owned
    assert np.any(w == 0.0) and np.any(fixed[:n])  # the case exercises both
    solver = PressureSolver(comm)
    solver.set_structure(pairs, mgr.petsc_index, mgr.n_global)
    solver.solve(w, fixed, rhs, np.zeros(n))
    indptr, cols, vals = solver.mat.getValuesCSR()
    assert np.all(vals != 0.0)
    rows = np.repeat(np.arange(n), np.diff(indptr))
    assert np.all(np.diff(cols)[np.diff(rows) == 0] > 0)
    rstart = solver.mat.getOwnershipRange()[0]
    assert np.array_equal(cols[np.flatnonzero(cols == rows + rstart)] - rstart, np.arange(n))
    coupled = (w != 0.0) & ~fixed[pairs.i] & ~fixed[pairs.j]
    assert len(vals) == n + np.count_nonzero(coupled) + np.count_nonzero(coupled & pairs.j_owned)


def test_preconditioner_kept_across_a_rebuild_that_keeps_the_rows(comm, ppe_options):
    # A rebuild that moves no particle between ranks keeps each row's particle
    # and global number: the AMG hierarchy stays valid for -ppe_pc_reuse and is
    # not set up again; after a layout that changed the rows, the KSP starts afresh.
    ppe_options.setValue("ppe_pc_reuse", "5")
    mgr, p, w, fixed, rhs, exact, n_global = _disk_problem(comm, 30)
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    first = solver.solve(w, fixed, rhs, np.zeros(p.n_owned))
    assert solver.setups == 1
    p = mgr.rebuild(p)  # nothing moved: new ghosts and pair list, the same rows
    assert mgr.rows_kept
    w, fixed, rhs, _ = _disk_system(mgr, p)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global, rows_kept=True)
    again = solver.solve(w, fixed, rhs, np.zeros(p.n_owned))
    assert solver.setups == 1 and solver.reason > 0
    scale = comm.allreduce(float(np.abs(first).max(initial=0.0)), op=MPI.MAX)
    assert np.abs(again - first).max() < 1e-7 * scale  # the same system, to the tolerance
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global, rows_kept=False)
    solver.solve(w, fixed, rhs, np.zeros(p.n_owned))
    assert solver.setups == 2


def test_weights_on_the_support_assemble_the_full_lists_matrix(comm):
    # The step passes E12's weights on the pairs within the support (the
    # geometry's cut) and their map onto the pattern's list: the same matrix,
    # bitwise, as the weights on the full list with zeros on the left-out pairs.
    mgr, p, _, fixed, rhs, _, _ = _disk_problem(comm, 30)
    g = op.PairGeometry(mgr.pairs, p.x, p.h, margin=0.0)
    assert len(g.pairs) < len(mgr.pairs)  # the skin pairs are left out
    w = op.laplacian_weights(g, p.m, p.rho)
    solved = []
    for args in ((on_full_list(g, w, len(mgr.pairs)),), (w, g.pairs, g.full_index)):
        solver = PressureSolver(comm)
        solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
        pressure = solver.solve(args[0], fixed, rhs, np.zeros(p.n_owned), *args[1:])
        solved.append((solver.mat.getValuesCSR(), pressure))
    (a, pa), (b, pb) = solved
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert np.array_equal(pa, pb)
    # The subset's pattern is made once per subset: a second solve on the same
    # cut reuses it, a new cut (a wider margin) makes its own, the same matrix again.
    blocks = solver._blocks_of(g.full_index)
    solver.solve(w, fixed, rhs, np.zeros(p.n_owned), g.pairs, g.full_index)
    assert solver._blocks_of(g.full_index) is blocks
    wide = op.PairGeometry(mgr.pairs, p.x, p.h, margin=0.25 * mgr.skin)
    assert len(g.pairs) < len(wide.pairs) < len(mgr.pairs)
    solver.solve(op.laplacian_weights(wide, p.m, p.rho), fixed, rhs, np.zeros(p.n_owned),
                 wide.pairs, wide.full_index)
    assert solver._blocks_of(wide.full_index) is not blocks
    assert all(np.array_equal(x, y) for x, y in zip(solver.mat.getValuesCSR(), a))


def test_an_empty_cut_list_assembles_the_diagonal(comm):
    # A rank whose pairs all lie outside the support (debris far apart) passes
    # an empty cut list: not the pattern's list in its place, but rows with no
    # coupling, whose diagonal falls back to 1, so P = rhs off the Dirichlet rows.
    mgr, p, _, fixed, rhs, _, _ = _disk_problem(comm, 30)
    empty = mgr.pairs.subset(np.array([], dtype=np.intp))
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    pressure = solver.solve(np.zeros(0), fixed, rhs, np.zeros(p.n_owned), empty,
                            np.array([], dtype=np.intp))
    indptr, cols, vals = solver.mat.getValuesCSR()
    rstart = comm.exscan(p.n_owned) or 0
    assert np.array_equal(indptr, np.arange(p.n_owned + 1))
    assert np.array_equal(cols, rstart + np.arange(p.n_owned)) and np.all(vals == 1.0)
    assert np.allclose(pressure, np.where(fixed[: p.n_owned], 0.0, rhs), rtol=1e-12, atol=0.0)


def test_candidate_pattern_is_every_pair_entry_sorted_by_row_and_column(comm):
    # The pattern placed without a sort against a lexsort of every candidate
    # entry (diagonal, (i, j) and, for an owned j, (j, i)) by (row, global column),
    # split into the diagonal block (local columns) and the off-diagonal one;
    # each entry's source is its row (diagonal) or n + its pair (both entries of a pair).
    dx = 2 * RADIUS / 24
    mgr, p = distribute(comm, lattice_block(24, dx, jitter=0.3, seed=7), 0.5 * dx)
    pairs, n = mgr.pairs, p.n_owned
    solver = PressureSolver(comm)
    solver.set_structure(pairs, mgr.petsc_index, mgr.n_global)
    jo = pairs.j < n
    rows = np.concatenate([np.arange(n), pairs.i, pairs.j[jo]])
    cols = mgr.petsc_index[np.concatenate([np.arange(n), pairs.j, pairs.i[jo]])]
    source = np.concatenate([np.arange(n), n + np.arange(len(pairs)), n + np.flatnonzero(jo)])
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    rstart = comm.exscan(n) or 0
    local = (cols >= rstart) & (cols < rstart + n)
    assert comm.size == 1 or np.any(~local)  # on 2 ranks both blocks have entries
    for (indptr, got_cols, sources), part, shift in zip(solver.blocks, (local, ~local), (rstart, 0)):
        assert np.array_equal(indptr, np.concatenate([[0], np.cumsum(np.bincount(rows[part], minlength=n))]))
        assert np.array_equal(got_cols, cols[part] - shift)
        assert np.array_equal(sources, source[order][part])


def _csr(mat):
    """This rank's rows of a PETSc AIJ matrix (global columns) as scipy CSR."""
    import scipy.sparse as sp

    indptr, cols, vals = mat.getValuesCSR()
    return sp.csr_matrix((vals, cols, indptr), shape=(len(indptr) - 1, mat.getSize()[1]))


def _near_problem(comm):
    """The disk problem on a jittered lattice (pair distances spread across
    the near radius) and its geometry's near test."""
    dx = 2 * RADIUS / 30
    lat = lattice_block(30, dx, disk=True, jitter=0.2, seed=3)
    mgr, p = distribute(comm, lat, 0.5 * dx)
    w, fixed, rhs, exact = _disk_system(mgr, p)
    g = op.PairGeometry(mgr.pairs, p.x, p.h)
    return mgr, p, w, fixed, rhs, lambda c: g.r < c * g.hij


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("hypre"), reason="PETSc without hypre")
def test_near_operator_keeps_the_near_couplings_and_every_row_sum(comm, ppe_options):
    # -ppe_pc_near_radius 1.15 builds the preconditioner on the near operator:
    # the couplings of pairs closer than 1.15 h_ab as in the matrix, the others
    # dropped (checked against the pair distances), every row sum the matrix's
    # own (the dropped couplings lumped), symmetric. Off by default.
    assert not any(name == "ppe_pc_near_radius" for name, _ in default_options())
    ppe_options.setValue("ppe_pc_near_radius", "1.15")
    mgr, p, w, fixed, rhs, near = _near_problem(comm)
    n = p.n_owned
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    solver.solve(w, fixed, rhs, np.zeros(n), near=near)
    assert solver.pmat is not None and solver.near_radius == 1.15
    a, pm = _csr(solver.mat), _csr(solver.pmat)
    scale = np.abs(a.diagonal(comm.exscan(n) or 0)).max()
    assert np.allclose(np.asarray(pm.sum(axis=1)).ravel(), np.asarray(a.sum(axis=1)).ravel(),
                       rtol=0.0, atol=1e-12 * scale)
    pairs, idx = mgr.pairs, mgr.petsc_index
    free = (w != 0.0) & ~fixed[pairs.i] & ~fixed[pairs.j]  # the couplings the matrix holds
    close = near(1.15)
    assert np.any(free & close) and np.any(free & ~close)  # both kinds are there
    rows, cols = pairs.i[free], idx[pairs.j[free]]
    assert np.array_equal(np.asarray(pm[rows, cols]).ravel(),
                          np.where(close[free], np.asarray(a[rows, cols]).ravel(), 0.0))
    assert pm.nnz == n + np.count_nonzero(free & close) + np.count_nonzero(free & close & pairs.j_owned)
    assert solver.pmat.isSymmetric(tol=0.0)


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("hypre"), reason="PETSc without hypre")
def test_near_preconditioner_solves_the_same_system_and_is_built_at_setups(comm, ppe_options):
    # CG solves the full system to its tolerance whichever matrix the AMG
    # hierarchy was built on; the near operator is made only for the solves
    # that set the preconditioner up (-ppe_pc_reuse); a system kept on request
    # (the solver study's) gives the near operator of its own pairs.
    ppe_options.setValue("ppe_pc_reuse", "3")
    mgr, p, w, fixed, rhs, near = _near_problem(comm)
    n = p.n_owned
    solved, pmats = {}, []
    for radius in ("0", "1.15"):
        ppe_options.setValue("ppe_pc_near_radius", radius)
        solver = PressureSolver(comm)
        solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
        for _ in range(4):
            solved[radius] = solver.solve(w, fixed, rhs, np.zeros(n), near=near)
            assert solver.reason > 0
            pmats.append(solver.pmat)
    assert pmats[:4] == [None] * 4  # radius 0: on the matrix itself
    assert pmats[4] is pmats[5] is pmats[6] and pmats[7] is not pmats[6]  # set-ups at solves 1 and 4
    scale = comm.allreduce(float(np.abs(solved["0"]).max()), op=MPI.MAX)
    assert np.abs(solved["1.15"] - solved["0"]).max() < 1e-7 * scale  # the same system, to the tolerance
    assert solver.last_system is None  # not kept unless asked
    solver.keep_last = True
    solver.solve(w, fixed, rhs, np.zeros(n), near=near)  # solve 5: reuses the preconditioner of solve 4
    assert solver.pmat is pmats[7]
    kept = _csr(solver.near_operator(1.15))
    built = _csr(solver.pmat)
    assert np.array_equal(kept.indptr, built.indptr) and np.array_equal(kept.data, built.data)


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("hypre"), reason="PETSc without hypre")
def test_a_failed_solve_on_the_near_operator_is_repeated_on_the_matrix(comm, ppe_options):
    # A near operator that cuts every coupling (a diagonal matrix) makes CG
    # fail within 40 iterations; the solve is repeated from the same guess with
    # the preconditioner built on the matrix itself, and converges to the
    # pressure of the run without a near operator.
    ppe_options.setValue("ppe_ksp_max_it", "40")
    ppe_options.setValue("ppe_pc_near_radius", "1.15")
    mgr, p, w, fixed, rhs, near = _near_problem(comm)
    n = p.n_owned
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    pressure = solver.solve(w, fixed, rhs, np.zeros(n), near=lambda c: np.zeros(len(w), dtype=bool))
    assert solver.fallbacks == 1 and solver.reason > 0 and solver.pmat is None
    assert solver.iterations > 40  # the failed attempt's iterations count too
    ppe_options.setValue("ppe_pc_near_radius", "0")
    reference = PressureSolver(comm)
    reference.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    expected = reference.solve(w, fixed, rhs, np.zeros(n))
    scale = comm.allreduce(float(np.abs(expected).max()), op=MPI.MAX)
    assert np.abs(pressure - expected).max() < 1e-8 * scale


def test_compressible_diagonal_term_keeps_the_matrix_symmetric_positive_definite(comm):
    # E27: the term c_a on the diagonal of the rows off the free surface,
    # nothing on the Dirichlet rows; the matrix stays symmetric, CG solves it
    # in fewer iterations (measured: 6 for E20, 5 with the term), and c -> 0
    # gives E20's pressure back.
    mgr, p, w, fixed, rhs, _, _ = _disk_problem(comm, 30)
    n = p.n_owned

    def solver_of(diagonal):  # a fresh preconditioner for each matrix
        solver = PressureSolver(comm)
        solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
        return solver, solver.solve(w, fixed, rhs, np.zeros(n), diagonal=diagonal)

    solver, plain = solver_of(None)
    plain_its, plain_diag = solver.iterations, solver.mat.getDiagonal().array.copy()
    scale = comm.allreduce(float(np.abs(plain_diag).max(initial=0.0)), op=MPI.MAX)
    # As in a step at the acoustic Courant number c0 dt / dx = 0.1: c_a ~ 100 sum_b w_ab.
    c = np.random.default_rng(comm.rank).uniform(50.0, 100.0, n) * scale
    solver, _ = solver_of(c)
    assert solver.mat.isSymmetric(1e-14 * scale)
    assert np.array_equal(solver.mat.getDiagonal().array, np.where(fixed[:n], plain_diag, plain_diag + c))
    print(f"PPE iterations: E20 {plain_its}, with the diagonal term {solver.iterations}")
    assert solver.reason > 0 and solver.iterations < plain_its
    _, tiny = solver_of(1e-12 * c)
    big = comm.allreduce(float(np.abs(plain).max(initial=0.0)), op=MPI.MAX)
    assert np.abs(tiny - plain).max() < 1e-7 * big


def test_dirichlet_pressures_set_the_boundary_and_are_carried_inside(comm):
    # Without a source the PPE is a discrete Laplace problem: a uniform boundary
    # pressure gives that pressure everywhere, and the boundary rows hold their
    # values exactly (the traction-free surface's P = S_nn, surface.surface_pressure).
    mgr, p, w, fixed, rhs, exact, n_global = _disk_problem(comm, 24)
    solver = PressureSolver(comm)
    solver.set_structure(mgr.pairs, mgr.petsc_index, mgr.n_global)
    boundary = np.full(p.n_total, 3.0e8)
    pressure = solver.solve(w, fixed, np.zeros(p.n_owned), np.zeros(p.n_owned), boundary=boundary)
    n = p.n_owned
    assert np.array_equal(pressure[fixed[:n]], boundary[:n][fixed[:n]])
    assert np.abs(pressure - 3.0e8).max() < 1e-6 * 3.0e8
    # The boundary values add to the source's solution (the problem is linear).
    plain = solver.solve(w, fixed, rhs, np.zeros(n))
    both = solver.solve(w, fixed, rhs, np.zeros(n), boundary=boundary)
    assert np.abs(both - (plain + 3.0e8)).max() < 1e-6 * np.abs(plain).max()
