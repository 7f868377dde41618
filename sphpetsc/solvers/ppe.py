"""The pressure Poisson equation (E20) as a parallel PETSc AIJ matrix, solved
with a KSP whose options prefix is ``ppe_``; the density invariance's second
solve (E29-E30, a matrix of the same kind) has a KSP of its own, prefix
``dinv_``, with the same code defaults (:func:`default_options`) and none of
the PPE's options.

Row a (owned), scaled by m_a so the matrix is symmetric positive definite:
    sum_b w_ab (P_a - P_b) = m_a (rho~_a - rho0_a) / (rho0_a dt^2)
with the E12 weights w_ab >= 0 (``operators.laplacian_weights``). This is E20
multiplied by -m_a. Free-surface particles get Dirichlet rows P_a = 0; their
columns are dropped from the other rows (P_b = 0 there), which keeps the
matrix symmetric, so CG applies. The compressible projection (E27) adds a
positive term c_a to the diagonal of the other rows (``diagonal``): a
Helmholtz-type matrix, still symmetric positive definite, which is E20's as
c_a -> 0.

The preconditioner can be built on the near part of the operator instead
of the operator itself (``-ppe_pc_near_radius c``, in units of h_ab; off
by default): the couplings of pairs farther apart than c h_ab are dropped
and taken off the diagonal with them, so every row keeps its row sum (the
constant stays in the null space of the interior rows). On a square lattice
with h = 1.5 dx, c = 1.15 keeps the eight nearest neighbours (dx and
sqrt(2) dx) of the 28 within the support. BoomerAMG's hierarchy of that
sparser matrix costs about half as much to build and each V-cycle about
half as much; CG still solves the full system to its tolerance, in more
iterations. One solve from a zero guess takes 0.6 times as long with
HMIS coarsening, but the warm-started solves of a run take about twice the
iterations, and a whole impact run was no faster (docs/BENCHMARKS.md).
"""
from __future__ import annotations

import re
from typing import TYPE_CHECKING, Callable, Iterable

import numpy as np
import scipy.sparse as sp

from sphpetsc.errors import CaseError, LibraryError, SimulationError
from sphpetsc.core.neighbours import PairList, row_major_order
from sphpetsc.petsc_setup import PETSc, apply_defaults, error_message
from sphpetsc.profiling import event

if TYPE_CHECKING:
    from mpi4py import MPI

PREFIX = "ppe_"
#: the options prefix of the density invariance's solve (E29-E30, ProjectionScheme.restore_positions)
DENSITY_INVARIANCE_PREFIX = "dinv_"
#: every solve's options prefix, and the solve's name in messages
SOLVERS = {PREFIX: "PPE", DENSITY_INVARIANCE_PREFIX: "density-invariance"}
NEAR_RADIUS = 1.15  # a -ppe_pc_near_radius between the lattice's sqrt(2) dx and 2 dx shells [h_ab]


def default_options(prefix: str = PREFIX) -> list[tuple[str, str]]:
    """Code defaults for the solver of options prefix ``prefix`` (one of
    :data:`SOLVERS`; the same for each: the PPE's by default) (the case's
    [petsc] table and the command line override them; call after those are
    in the database): CG + hypre BoomerAMG (gamg without hypre), the AMG
    hierarchy rebuilt every 5 solves (``-ppe_pc_reuse``) and, when the PC is
    BoomerAMG, a Jacobi smoother on every level
    (``-ppe_pc_hypre_boomeramg_relax_type_all Jacobi``: a third less PPE time
    per step than hypre's default hybrid Gauss-Seidel at the benchmark,
    docs/BENCHMARKS.md)."""
    opts = [(prefix + "ksp_type", "cg"), (prefix + "ksp_rtol", "1e-8"), (prefix + "pc_reuse", "5")]
    default_pc = "hypre" if PETSc.Sys.hasExternalPackage("hypre") else "gamg"
    if default_pc != "hypre":
        PETSc.Sys.Print(f"sphpetsc: PETSc has no hypre; the {SOLVERS[prefix]} solver uses -{prefix}pc_type gamg")
    opts.append((prefix + "pc_type", default_pc))
    # BoomerAMG's options only when BoomerAMG is the PC (others would be reported unused).
    db = PETSc.Options()
    if db.getString(prefix + "pc_type", default_pc) == "hypre":
        opts.append((prefix + "pc_hypre_type", "boomeramg"))
        if db.getString(prefix + "pc_hypre_type", "boomeramg") == "boomeramg":
            opts.append((prefix + "pc_hypre_boomeramg_relax_type_all", "Jacobi"))
    return opts


def near_radius(prefix: str = PREFIX) -> float:
    """``-ppe_pc_near_radius`` [h_ab] (0: the preconditioner is built on the
    operator itself), or the option of that name with ``prefix``; CaseError
    unless a number >= 0."""
    return _own_option(prefix, "pc_near_radius", PETSc.Options().getReal, 0.0, lambda c: c >= 0.0,
                       "a number >= 0 (0, the default, builds the preconditioner on the whole "
                       f"operator; try {NEAR_RADIUS})")


def pc_reuse(prefix: str = PREFIX) -> int:
    """``-ppe_pc_reuse`` N, or the option of that name with ``prefix``: the
    preconditioner (AMG hierarchy) is rebuilt every N solves only (the matrix
    changes little from step to step; 1 = every solve); CaseError unless an
    integer >= 1."""
    return _own_option(prefix, "pc_reuse", PETSc.Options().getInt, 1, lambda n: n >= 1,
                       "an integer >= 1 (solves per preconditioner set-up; 1 rebuilds it every solve)")


def _own_option(prefix: str, name: str, get: Callable, default, valid: Callable[[float], bool], what: str):
    """The value of sphpetsc's own PETSc option ``-<prefix><name>`` (read with
    ``get``, ``default`` if unset); CaseError naming the option and ``what``
    it takes unless it parses and is ``valid``."""
    key = prefix + name
    try:
        value = get(key, default)
    except PETSc.Error:
        raise CaseError(f"-{key} {PETSc.Options().getString(key)}: give {what}") from None
    if not valid(value):
        raise CaseError(f"-{key} {value}: give {what}")
    return value


def apply_options(comm: MPI.Comm, case_petsc: Iterable[tuple[str, str]]) -> None:
    """Put every solver's options in PETSc's database, for each prefix of
    :data:`SOLVERS` the command line over the case's ``[petsc]`` table over
    the code defaults (:func:`default_options`; a prefix's options never
    fill in another's), and check them (:func:`check_options`: CaseError on
    a bad one). Collective."""
    apply_defaults(list(case_petsc))
    for prefix in SOLVERS:
        apply_defaults(default_options(prefix))
    check_options(comm)


def check_options(comm: MPI.Comm) -> None:
    """CaseError unless PETSc accepts every solver's options (each prefix of
    :data:`SOLVERS`): sphpetsc's own (:func:`near_radius`, :func:`pc_reuse`),
    and every ``-ppe_*`` (``-dinv_*``) flag a KSP reads (an unknown type, a
    value out of range), read by a throwaway KSP so that a bad flag stops a
    run before its output directory is touched (whether or not the run
    makes that solve). Collective (the same options, so the same verdict, on
    every rank)."""
    for prefix, solver in SOLVERS.items():
        near_radius(prefix)
        pc_reuse(prefix)
        ksp = PETSc.KSP().create(comm=comm)
        try:
            ksp.setOptionsPrefix(prefix)
            ksp.setFromOptions()
        except PETSc.Error as exc:
            message = error_message(exc)
            raise CaseError(f"the {solver} solver's options were refused ({_flag_in(message, prefix)}): {message}; "
                            "correct or remove the flag (command line or the case's [petsc] table)") from None
        finally:
            ksp.destroy()


def _flag_in(message: str, prefix: str = PREFIX) -> str:
    """The ``-<prefix>*`` flag whose value PETSc's ``message`` quotes, when
    exactly one does (PETSc's messages give the value, not the option's
    name), else ``-<prefix>*``."""
    opts = {k: v for k, v in PETSc.Options().getAll().items() if k.startswith(prefix) and v}
    quoted = [f"-{k} {v}" for k, v in opts.items()
              if re.search(rf"(?<![\w.+-]){re.escape(v)}(?![\w.+-])", message)]
    return quoted[0] if len(quoted) == 1 else f"-{prefix}*"


def density_invariance_solver(comm: MPI.Comm) -> PressureSolver:
    """The solver of the density invariance's second solve (E29-E30), prefix
    :data:`DENSITY_INVARIANCE_PREFIX`, with its code defaults
    (:func:`default_options`) put under whatever the options database holds:
    a run's :func:`apply_options` has put them there already; a scheme made
    without it (the tests' option contexts set the PPE's) gets them too,
    never the PPE's options. Collective."""
    apply_defaults(default_options(DENSITY_INVARIANCE_PREFIX))
    return PressureSolver(comm, DENSITY_INVARIANCE_PREFIX)


def _entries(indptr: np.ndarray, cols: np.ndarray, values: np.ndarray, keep: np.ndarray) -> tuple:
    """The CSR block (row pointer, columns, values) with only the entries
    ``keep`` (bool per entry): the kept entries before each row's start are
    its new row pointer."""
    kept = np.flatnonzero(keep)
    return np.searchsorted(kept, indptr).astype(PETSc.IntType), np.take(cols, kept), np.take(values, kept)


class PressureSolver:
    """Assembles and solves the PPE on the current pair list. Collective.

    :meth:`set_structure` after every pair-list rebuild (the entry order of
    the candidate pattern), :meth:`solve` every step: the matrix holds only
    the entries that are non-zero in that step. Pairs in the Verlet skin
    (beyond the kernel support) and Dirichlet rows and columns carry zeros;
    about a third of the candidate entries at the benchmark's skin, and
    storing them made the AMG set-up and every CG iteration a third slower.
    """

    def __init__(self, comm, prefix: str = PREFIX) -> None:
        self.comm = comm
        self.prefix = prefix  # the KSP's options prefix (one of SOLVERS; the PPE's by default)
        self.name = SOLVERS.get(prefix, prefix)  # the solve's name in messages
        self.ksp = PETSc.KSP().create(comm=comm)
        self.ksp.setOptionsPrefix(prefix)
        self.ksp.setInitialGuessNonzero(True)  # warm start from the previous P
        self.mat: PETSc.Mat | None = None
        self.pmat: PETSc.Mat | None = None  # the preconditioner's matrix, if not mat
        self.near_radius = 0.0
        self.last_system: tuple | None = None  # kept only on request (keep_last): the solver study's near operator
        self.keep_last = False
        self.iterations = 0
        self.reason = 0
        self.pc_reuse = 1
        self.solves_since_setup = 0
        self.setups = 0  # preconditioner set-ups so far
        self.fallbacks = 0  # solves repeated with the preconditioner on the operator itself

    def set_structure(self, pairs: PairList, petsc_index: np.ndarray, n_global: int,
                      rows_kept: bool = False, n_local: int | None = None) -> None:
        """Candidate CSR pattern of the owned rows straight from the pair list
        (every entry the pairs can make), sorted by row and column.

        ``petsc_index`` (n_total,) is each local particle's global row: the
        owned particles' rows are contiguous (rstart + a), the ghosts' belong
        to other ranks (the manager's numbering).
        ``rows_kept``: every rank owns the same particles in the same order as
        at the last call, so the rows and their global numbers are unchanged
        and the preconditioner (AMG hierarchy) stays valid for reuse
        (``-ppe_pc_reuse``) across the new pattern; otherwise the KSP starts
        afresh. ``n_local``: the owned particles and ghosts, after which come
        the wall images (sphpetsc.core.walls), whose couplings the pattern leaves
        out (their weights are folded onto their sources' pairs); None: all
        particles are owned or ghosts.
        """
        n = pairs.n_owned
        with event("PPE pattern"):
            self._set_structure(pairs, petsc_index, n_global, n_local)
            if not (rows_kept and self.mat is not None and (self.n, self.n_global) == (n, n_global)):
                self._fresh_solver(n, n_global)
            self.n, self.n_global = n, n_global

    def _set_structure(self, pairs: PairList, petsc_index: np.ndarray, n_global: int,
                       n_local: int | None) -> None:
        # Entry sources, in the concatenated (diagonal (n), pair values (one per
        # pair)): entries (i, j) and (j, i) of a pair (the latter for an owned j)
        # take its one value; every entry off the diagonal is zero or -w
        # (Dirichlet rows and columns: zero).
        jo = np.flatnonzero(pairs.j_owned)
        ghost = ~pairs.j_owned if n_local is None else ~pairs.j_owned & (pairs.j < n_local)
        self.blocks = [self._local_block(pairs, jo),
                       self._ghost_block(pairs, np.flatnonzero(ghost), petsc_index, n_global)]
        self.pairs = pairs
        self._cut_blocks: tuple | None = None  # (subset, its blocks): see _blocks_of

    @staticmethod
    def _local_block(pairs: PairList, jo: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row pointer, local columns and sources of the diagonal block, placed
        without a sort: as i < j in every pair, row a is its (j, i) entries (the
        pairs (b, a), b ascending), the diagonal, then its (i, j) entries with an
        owned j (the pairs (a, b), b ascending; they come first among row a's
        pairs since ghosts are numbered after the owned particles)."""
        n, i, j = pairs.n_owned, pairs.i, pairs.j
        n_jo = len(jo)
        forward = np.bincount(i[jo], minlength=n)  # (i, j) entries per row
        # The owned-j pairs ordered by j, then i: a CSR-to-CSC conversion (stable counting sort).
        by_j = sp.csr_matrix((np.arange(n_jo), j[jo], np.concatenate([[0], np.cumsum(forward)])),
                             shape=(n, n)).tocsc()
        backward = np.diff(by_j.indptr)  # (j, i) entries per row
        indptr = np.concatenate([[0], np.cumsum(backward + 1 + forward)])
        cols = np.empty(indptr[-1], dtype=PETSc.IntType)
        sources = np.empty(indptr[-1], dtype=np.intp)
        pos = np.arange(n_jo) + (indptr[:-1] - by_j.indptr[:-1])[np.repeat(np.arange(n), backward)]
        cols[pos], sources[pos] = by_j.indices, n + jo[by_j.data]  # the pair's own value
        diag = indptr[:-1] + backward
        cols[diag], sources[diag] = np.arange(n), np.arange(n)
        pos = jo + (diag + 1 - pairs.row_start[:-1])[i[jo]]
        cols[pos], sources[pos] = j[jo], n + jo
        return indptr, cols, sources

    @staticmethod
    def _ghost_block(pairs: PairList, jg: np.ndarray, petsc_index: np.ndarray,
                     n_global: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row pointer, global columns and sources of the off-diagonal block:
        the (i, j) entries of the pairs ``jg`` with a ghost j, sorted by global column."""
        n = pairs.n_owned
        indptr, cols, order = row_major_order(pairs.i[jg], petsc_index[pairs.j[jg]], (n, n_global))
        return indptr.astype(np.int64), cols.astype(PETSc.IntType), n + jg[order]

    def _fresh_solver(self, n: int, n_global: int) -> None:
        """Vectors of the new sizes and a KSP without a preconditioner."""
        if self.mat is not None:  # local sizes may change: start the KSP afresh
            self.ksp.reset()
            for m in (self.mat, self.pmat):
                if m is not None:
                    m.destroy()
            self.mat = self.pmat = None
        self.x = PETSc.Vec().createMPI((n, n_global), comm=self.comm)
        self.b = self.x.duplicate()
        self.ksp.setFromOptions()  # always last: every -ppe_* (-dinv_*) flag applies
        self.pc_reuse = pc_reuse(self.prefix)
        self.near_radius = near_radius(self.prefix)
        self.solves_since_setup = 0

    def solve(self, w: np.ndarray, dirichlet: np.ndarray, rhs: np.ndarray,
              guess: np.ndarray, pairs: PairList | None = None,
              full_index: np.ndarray | None = None,
              near: Callable[[float], np.ndarray] | None = None,
              diagonal: np.ndarray | None = None,
              boundary: np.ndarray | None = None) -> np.ndarray:
        """Pressure [Pa] of the owned particles.

        ``w`` the pair weights on ``pairs``: the pattern's pair list by default,
        or a subset of it (``PairGeometry`` cut to the support) whose left-out
        pairs have w = 0, with ``full_index`` the positions of its pairs in the
        pattern's list (increasing). ``dirichlet`` (n_total,) bool (ghosts
        included), ``rhs`` (n_owned,) the scaled right-hand side
        m_a (rho~ - rho0)/(rho0 dt^2), ``guess`` (n_owned,) the previous pressure.
        ``near(c)``: which of those pairs are closer than c h_ab (bool), for
        the preconditioner's near operator (``-ppe_pc_near_radius``; without
        it the preconditioner is built on the operator itself).
        ``diagonal`` (n_owned,) [-]: the compressible PPE's term c_a >= 0 added
        to the diagonal of the rows that are not Dirichlet ones (E27); None
        for E20. ``boundary`` (n_total,) [Pa]: the Dirichlet rows' pressures
        (ghosts included; None: P = 0 there).
        """
        fresh = self.solves_since_setup % self.pc_reuse == 0
        with event("PPE assemble"):
            self.assemble(w, dirichlet, rhs, guess, pairs, full_index, near, fresh, diagonal, boundary)
        try:
            self._set_up(fresh)
            self.solves_since_setup += 1
            with event("PPE solve"):
                self.ksp.solve(self.b, self.x)
            self.iterations = self.ksp.getIterationNumber()
            self.reason = self.ksp.getConvergedReason()
            if self.reason < 0 and self.pmat is not None:
                self._solve_on_operator(guess, dirichlet)
        except PETSc.Error as exc:  # inside PETSc or hypre, maybe on this rank only
            raise LibraryError(f"the {self.name} solver failed inside PETSc "
                               f"({error_message(exc)}); try other -{self.prefix}ksp_*/-{self.prefix}pc_* "
                               "options") from None
        if self.reason < 0:
            raise SimulationError(
                f"{self.name} solve did not converge (KSP reason {self._reason_name()}, "
                f"{self.iterations} iterations); try -{self.prefix}ksp_monitor or a smaller dt")
        return self.x.array.copy()

    def _set_up(self, fresh: bool) -> None:
        """The KSP for the next solve; with ``fresh`` a new preconditioner (AMG
        hierarchy) of the current operators, else the last one kept."""
        with event("PPE setup"):
            self.ksp.getPC().setReusePreconditioner(not fresh)
            self.ksp.setUp()
            if fresh:
                self.ksp.getPC().setUp()
                self.setups += 1

    def _solve_on_operator(self, guess: np.ndarray, dirichlet: np.ndarray) -> None:
        """The solve again from the same guess with a preconditioner built on
        the operator itself: the near operator can be singular where it cuts
        a cluster of particles off from the rest (the lumping keeps the
        constant in its null space there), and its preconditioner fail."""
        self.fallbacks += 1
        self.pmat.destroy()
        self.pmat = None
        self.ksp.setOperators(self.mat, self.mat)
        self._set_up(True)
        self.solves_since_setup = 1  # the next solves reuse this preconditioner
        self._set_guess(guess, dirichlet, self.boundary)
        with event("PPE solve"):
            self.ksp.solve(self.b, self.x)
        self.iterations += self.ksp.getIterationNumber()
        self.reason = self.ksp.getConvergedReason()

    def assemble(self, w: np.ndarray, dirichlet: np.ndarray, rhs: np.ndarray,
                 guess: np.ndarray, pairs: PairList | None = None,
                 full_index: np.ndarray | None = None,
                 near: Callable[[float], np.ndarray] | None = None, fresh: bool = True,
                 diagonal: np.ndarray | None = None, boundary: np.ndarray | None = None) -> None:
        """The matrix, right-hand side and initial guess of one solve (the
        arguments of :meth:`solve`), without solving; with ``fresh`` (the
        preconditioner is built for this solve) and ``near`` also the near
        operator of ``-ppe_pc_near_radius`` (kept for the solves that reuse
        the preconditioner)."""
        pairs = self.pairs if pairs is None else pairs
        self.last_system = (w, dirichlet, pairs, full_index, diagonal, near) if self.keep_last else None
        self.boundary = boundary
        mat = self._matrix(w, dirichlet, pairs, full_index, diagonal=diagonal)
        use_near = near is not None and self.near_radius > 0.0
        pmat = self.pmat if use_near else None  # (None after a fallback: see _solve_on_operator)
        if use_near and fresh:
            pmat = self._matrix(w, dirichlet, pairs, full_index, near(self.near_radius), diagonal)
        # A preconditioner kept for reuse (-ppe_pc_reuse) stays valid for the new matrix.
        self.ksp.setOperators(mat, mat if pmat is None else pmat)
        for old, new in ((self.mat, mat), (self.pmat, pmat)):
            if old is not None and old is not new:
                old.destroy()
        self.mat, self.pmat = mat, pmat
        if boundary is None:
            self.b.array[:] = np.where(dirichlet[: self.n], 0.0, rhs)
        else:  # P = boundary on the Dirichlet rows, and their couplings moved to the free rows' right-hand side
            known = np.where(dirichlet, boundary, 0.0)
            moved = pairs.pair_sum(w, known, 1.0)  # sum_b w_ab P_b over the Dirichlet b
            self.b.array[:] = np.where(dirichlet[: self.n], mat.getDiagonal().array * boundary[: self.n],
                                       rhs + moved)
        self._set_guess(guess, dirichlet, boundary)

    def _set_guess(self, guess: np.ndarray, dirichlet: np.ndarray, boundary: np.ndarray | None = None) -> None:
        """The initial guess: ``guess`` [Pa], the boundary pressure (0 by
        default) on the Dirichlet rows."""
        self.x.array[:] = np.where(dirichlet[: self.n], 0.0 if boundary is None else boundary[: self.n], guess)

    def near_operator(self, radius: float) -> PETSc.Mat:
        """The near operator of radius ``radius`` [h_ab] of the last system
        assembled with ``keep_last`` set (a new Mat)."""
        if self.last_system is None or self.last_system[-1] is None:
            raise ValueError("no system kept with its pair distances (set keep_last and pass near to solve)")
        w, dirichlet, pairs, full_index, diagonal, near = self.last_system
        return self._matrix(w, dirichlet, pairs, full_index, near(radius), diagonal)

    def _matrix(self, w: np.ndarray, dirichlet: np.ndarray, pairs: PairList,
                full_index: np.ndarray | None,
                near: np.ndarray | None = None, diagonal: np.ndarray | None = None) -> PETSc.Mat:
        """The PPE matrix of the weights ``w`` on ``pairs`` and the
        ``diagonal`` term (the arguments of :meth:`solve`); with ``near``
        (bool per pair) its near operator: the couplings of the other pairs
        dropped from their rows' diagonals too, except those with a Dirichlet
        end, which are the boundary condition."""
        n = self.n
        # Entry (i, j): -w, or zero (-0.0) if an end is a Dirichlet particle (as
        # products: faster than a gather of booleans and np.where on their pattern).
        coupled = np.where(dirichlet, 0.0, 1.0)
        both = np.take(coupled, pairs.i) * np.take(coupled, pairs.j)
        if near is not None:  # far couplings between two free ends: out, off the diagonal too
            w = w * (1.0 - both * ~near)
        # On the pairs given (the sums skip exact zeros: bitwise those over the full list).
        diag = pairs.pair_sum(w)  # sum_b w_ab
        if diagonal is not None:  # the compressible PPE's c_a (E27), off the Dirichlet rows
            diag = diag + np.where(dirichlet[:n], 0.0, diagonal)
        diag = np.where(diag > 0, diag, 1.0)
        sources = np.concatenate([diag, -w * both])
        blocks = []
        for indptr, cols, source in self._blocks_of(full_index):
            vals = np.take(sources, source)
            blocks.append(_entries(indptr, cols, vals, vals != 0.0))  # every row keeps its (non-zero) diagonal
        # Serial: one SeqAIJ; parallel: the diagonal and off-diagonal (global
        # columns) blocks of an MPIAIJ. PETSc keeps these arrays without a copy.
        csr = blocks[0] if self.comm.size == 1 else tuple(blocks)
        return PETSc.Mat().createAIJWithArrays(((n, self.n_global), (n, self.n_global)), csr,
                                               comm=self.comm)

    def _blocks_of(self, full_index: np.ndarray | None) -> list[tuple]:
        """The pattern's blocks for pair values on the subset ``full_index`` of
        its pair list (None: the whole list): the candidate entries of the
        pairs left out (whose values would be zeros, dropped anyway) taken
        out and the sources renumbered into (diagonal, subset's pairs). Made
        once per subset: a step's support cut lasts for several steps."""
        if full_index is None:
            return self.blocks
        if self._cut_blocks is None or self._cut_blocks[0] is not full_index:
            n = self.n
            at = np.full(n + len(self.pairs), -1, dtype=np.intp)  # source -> the subset's source
            at[:n] = np.arange(n)
            at[n + full_index] = n + np.arange(len(full_index))
            blocks = []
            for indptr, cols, source in self.blocks:
                new = np.take(at, source)
                blocks.append(_entries(indptr, cols, new, new >= 0))
            self._cut_blocks = (full_index, blocks)  # (the reference keeps the identity unique)
        return self._cut_blocks[1]

    def _reason_name(self) -> str:
        names = {v: k for k, v in vars(PETSc.KSP.ConvergedReason).items() if isinstance(v, int)}
        return f"{self.reason} {names.get(self.reason, '')}".strip()
