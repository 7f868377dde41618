#!/usr/bin/env python3
"""Modelled wall time per step at 1 to 1024 ranks, from a measured step and the case's decomposition.

    python drivers/scaling_model.py --bench BENCH.json --log-view LOGVIEW.txt [CASE] [--ranks 1,2,8,...]
                                    [--latency 2e-6] [--bandwidth 5e9] [--weak 1e5]

The machine this project is developed on has 2 cores, so beyond 2 ranks the
step can only be modelled. Three inputs:

* BENCH.json, what ``drivers/bench_step.py --json`` prints for a window of
  the case on 1 or 2 ranks: the seconds per step of each phase, the owned
  particles and pairs of each rank, the PPE iterations and set-ups per step;
* the case's particles (built serially, in 2D or 3D, at the bench's dx)
  split by the project's own recursive coordinate bisection into P boxes,
  and per box the ghosts (the halo's criterion, ``Boxes.distance`` < 2 h +
  skin), the neighbour ranks (messages per ghost update) and the pairs;
* LOGVIEW.txt, PETSc's ``-log_view`` of the same window (``-log_view
  :FILE``): the messages, their length and the global reductions of the
  PPE solve per CG iteration (a window of an explicit scheme has no PPE:
  its log gives the rebuilds alone).

Each phase is scaled to P ranks: the pair phases by the pairs per rank, the
per-particle phases and the PPE's work by the particles per rank, the ghost
copies by the ghosts per rank, and every message and reduction costs the
latency and bandwidth given (defaults: a typical InfiniBand network). The
table is Markdown; the assumptions follow it, one a line. No MPI job and no
PETSc: it runs on one process in seconds. ``--weak N`` adds a weak-scaling
table at N particles per rank (the case at a smaller dx).

    python drivers/scaling_model.py --bench docs/data/scaling/bench_3d_2rank.json \
                                    --log-view docs/data/scaling/logview_3d_2rank.txt --weak 1e5
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from sphpetsc.cli import driver_parser

RANKS = (1, 2, 8, 32, 128, 512, 1024)

# Phases of drivers/bench_step.py by what their cost scales with on P ranks.
PAIR_PHASES = ("pair search", "PPE pattern", "pair geometry", "stress step", "continuity", "PPE assembly",
               "pressure velocity")
PARTICLE_PHASES = ("checks", "rest of the step")
HALO_PHASES = ("ghost updates",)
PPE_SETUP, PPE_SOLVE = "PPE setup", "PPE solve"
LEFT_OUT = ("output",)  # one snapshot per window: the output schedule's, not the step's

#: float64 columns of each ghost update of ``ProjectionScheme.step`` in 2D
#: (S; u~~; rho~ and the free-surface flags; P; u and rho): a bench JSON
#: without the halo's own counts (``ghost_updates_per_step``) is of the projection
GHOST_UPDATE_COLUMNS = (3, 2, 2, 1, 3)
#: mpi4py reductions per step, which PETSc's log does not count:
#: ``ParticleManager.needs_rebuild``, the step's Dirichlet/short-pair counts
#: (an explicit scheme: E37's stable step), ``Simulation.check_health``
PY_REDUCTIONS_PER_STEP = 3
#: "SPH checks" events per step: ``Simulation.advance``'s reach check and
#: health check (the steps of a log without a PPE solve per step)
CHECKS_PER_STEP = 2
#: per rebuild: Alltoall of the migration's and of the halo's row counts
ALLTOALLS_PER_REBUILD = 2
#: per rebuild: the allgather of the counts and the allreduces of the
#: migration's totals, rows kept, h_max, room and the global count
REDUCTIONS_PER_REBUILD = 7


# --- the decomposition, serially -------------------------------------------------------------


class SerialParts:
    """A communicator-like stand-in of ``size`` ranks for
    :func:`sphpetsc.parallel.decomposition.rcb` when this one process holds
    every particle: the global reduction of its data is the data itself."""

    def __init__(self, size: int) -> None:
        self.size, self.rank = int(size), 0

    def Allreduce(self, sendbuf: np.ndarray, recvbuf: np.ndarray, op=None) -> None:  # noqa: N802 (MPI's name)
        recvbuf[...] = sendbuf


@dataclass(frozen=True)
class Layout:
    """Per rank of a decomposition into P boxes: owned particles, ghosts,
    neighbour ranks (sent to or received from in a ghost update) and pairs
    of the ``PairList`` within the search radius, owned-owned (``inner``) and
    owned-ghost (``across``), of a lattice in ``dim`` dimensions."""

    owned: np.ndarray
    ghosts: np.ndarray
    neighbours: np.ndarray
    inner: np.ndarray
    across: np.ndarray
    dim: int = 2

    @property
    def ranks(self) -> int:
        return len(self.owned)

    @property
    def pairs(self) -> np.ndarray:
        return self.inner + self.across

    def scaled(self, volume: float) -> "Layout":
        """The layout of the same boxes with ``volume`` times the particles
        (a finer lattice): owned counts and owned-owned pairs times
        ``volume``, ghosts and owned-ghost pairs times volume^((dim - 1) /
        dim), the square root in 2D and the 2/3 power in 3D (a band of
        fixed width in dx along the same faces)."""
        surface = per_axis(volume, self.dim) ** (self.dim - 1)
        return Layout(self.owned * volume, self.ghosts * surface, self.neighbours, self.inner * volume,
                      self.across * surface, self.dim)


def per_axis(ratio: float, dim: int) -> float:
    """ratio^(1 / dim): the ratio of lengths of two lattices in ``dim``
    dimensions whose particle counts are in the ratio ``ratio`` (2D: the
    square root, exactly)."""
    return math.sqrt(ratio) if dim == 2 else ratio ** (1.0 / dim)


class FirstAxis:
    """The points ``x`` (N, dim) [m] in order of their first coordinate: the
    points of a slab along it are found without testing every point."""

    def __init__(self, x: np.ndarray) -> None:
        self.order = np.argsort(x[:, 0], kind="stable")
        self.sorted = x[self.order, 0]

    def slab(self, a: float, b: float) -> np.ndarray:
        """Indices (unordered) of the points with a <= x_0 <= b [m]."""
        return self.order[np.searchsorted(self.sorted, a, "left"):np.searchsorted(self.sorted, b, "right")]


def owners(boxes, x: np.ndarray, axis: FirstAxis) -> np.ndarray:
    """``boxes.owner(x)``: each box tests only the points of its slab along
    the first axis; the lowest box that holds a point owns it (0 if none),
    as ``Boxes.owner``'s first match."""
    owner = np.zeros(len(x), np.int32)
    for rank in range(len(boxes.lower) - 1, -1, -1):
        near = axis.slab(boxes.lower[rank, 0], boxes.upper[rank, 0])
        owner[near[np.all((x[near] >= boxes.lower[rank]) & (x[near] < boxes.upper[rank]), axis=1)]] = rank
    return owner


def ghosts_of(boxes, x: np.ndarray, owner: np.ndarray, rank: int, cutoff: float, axis: FirstAxis) -> np.ndarray:
    """Indices (ascending) of the ghosts of ``rank``: the particles of other
    ranks within ``cutoff`` [m] of its box, the criterion of ``Halo.build``
    (``Boxes.distance(x, rank) < cutoff``), tested only on the particles in
    the box grown by ``cutoff`` (all others are farther), found in its slab
    along the first axis."""
    lower, upper = boxes.lower[rank] - cutoff, boxes.upper[rank] + cutoff
    near = axis.slab(lower[0], upper[0])
    near = np.sort(near[np.all((x[near] > lower) & (x[near] < upper), axis=1) & (owner[near] != rank)])
    return near[boxes.distance(x[near], rank) < cutoff]


def pair_counts(x_owned: np.ndarray, x_ghost: np.ndarray, radius: float) -> tuple[int, int]:
    """Pairs of a rank's ``PairList`` (i < j, i owned, no ghost-ghost pair)
    within ``radius`` [m]: owned-owned and owned-ghost ones."""
    from scipy.spatial import cKDTree

    if not len(x_owned):
        return 0, 0
    owned = cKDTree(x_owned)
    inner = (int(owned.count_neighbors(owned, radius)) - len(x_owned)) // 2
    return inner, (int(owned.count_neighbors(cKDTree(x_ghost), radius)) if len(x_ghost) else 0)


def decompose(x: np.ndarray, ranks: int, cutoff: float) -> Layout:
    """RCB of the particles ``x`` (N, dim) [m] into ``ranks`` boxes and, per
    box, its owned particles, ghosts within ``cutoff`` [m], neighbour ranks
    and pairs within ``cutoff`` (the search radius is the halo's cutoff)."""
    from sphpetsc.parallel.decomposition import rcb

    boxes, axis = rcb(SerialParts(ranks), x), FirstAxis(x)
    owner = owners(boxes, x, axis)
    ghosts = [ghosts_of(boxes, x, owner, r, cutoff, axis) for r in range(ranks)]
    sources = [set(np.unique(owner[g]).tolist()) for g in ghosts]  # ranks each one receives from
    targets = [set() for _ in range(ranks)]  # ranks each one sends to
    for r, s in enumerate(sources):
        for q in s:
            targets[q].add(r)
    neighbours = np.array([len(s | t) for s, t in zip(sources, targets)])
    owned = np.bincount(owner, minlength=ranks)
    by_rank = np.split(np.argsort(owner, kind="stable"), np.cumsum(owned)[:-1])  # each rank's, ascending
    pairs = np.array([pair_counts(x[mine], x[g], cutoff) for mine, g in zip(by_rank, ghosts)]).reshape(-1, 2)
    return Layout(owned, np.array([len(g) for g in ghosts]), neighbours,
                  pairs[:, 0], pairs[:, 1], x.shape[1])


def search_radius(case) -> float:
    """The halo cutoff and pair-list radius of ``ParticleManager.rebuild`` at
    the start [m]: 2 h_max + skin (h_max = h0; the room of a step's reach,
    0.02 dx at the benchmark's dt, left out)."""
    return 2.0 * case.numerics.h0 + case.numerics.skin_over_dx * case.numerics.dx


# --- PETSc's -log_view ------------------------------------------------------------------------


@dataclass(frozen=True)
class EventStats:
    """One row of -log_view's event table. ``count`` calls and ``time_s``
    [s] are the maximum over ranks, ``messages`` the total over ranks,
    ``avg_length`` [bytes] per message, ``reductions`` per rank."""

    count: int
    time_s: float
    messages: float
    avg_length: float
    reductions: float


@dataclass(frozen=True)
class LogView:
    ranks: int
    events: dict[str, EventStats]
    zero_send_s: float | None  # PETSc's "Average time for zero size MPI_Send()"


_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_EVENT_COLUMNS = 20  # Count (max, ratio), Time, Flop (max, ratio each), Mess, AvgLen, Reduct, 2 x 5 %, Mflop/s


def parse_log_view(text: str) -> LogView:
    """The event table of PETSc's ``-log_view`` text (every stage; an event
    logged in several stages is summed) and the rank count."""
    ranks = re.search(r"with (\d+) process(?:or)?e?s?\b", text)
    if ranks is None:
        raise ValueError("not a -log_view text: no 'with N processors' line")
    events: dict[str, EventStats] = {}
    for line in text.splitlines():
        words = line.split()
        if (len(words) <= _EVENT_COLUMNS or _NUMBER.match(words[0])
                or not all(_NUMBER.match(w) for w in words[-_EVENT_COLUMNS:])):
            continue  # not an event row: an event's name comes first, then its 20 numbers
        name = " ".join(words[:-_EVENT_COLUMNS])
        v = [float(w) for w in words[-_EVENT_COLUMNS:]]
        row = EventStats(int(v[0]), v[2], v[6], v[7], v[8])
        if name in events:
            old = events[name]
            length = (old.messages * old.avg_length + row.messages * row.avg_length) / max(
                old.messages + row.messages, 1.0)
            row = EventStats(old.count + row.count, old.time_s + row.time_s, old.messages + row.messages,
                             length, old.reductions + row.reductions)
        events[name] = row
    send = re.search(r"Average time for zero size MPI_Send\(\):\s+(\S+)", text)
    return LogView(int(ranks.group(1)), events, float(send.group(1)) if send else None)


@dataclass(frozen=True)
class SolverTraffic:
    """Communication PETSc counted in the PPE, per rank: per CG iteration
    (the matrix-vector products' scatters and the CG's reductions), per step
    outside the solve (assembly, set-up), and the rebuilds per step."""

    iterations: int  # CG iterations in the log
    messages_per_iteration: float
    bytes_per_message: float
    reductions_per_iteration: float
    reductions_per_step: float
    rebuilds_per_step: float


def solver_traffic(log: LogView) -> SolverTraffic:
    """The PPE's traffic from a -log_view of sphpetsc steps. From a warm
    start CG multiplies by the matrix once per iteration and once for the
    initial residual, so the iterations are MatMult's calls less KSPSolve's.
    A log without a PPE solve (an explicit scheme) has no iterations, and
    its steps are its "SPH checks" over CHECKS_PER_STEP."""
    ev = log.events
    try:
        if PPE_SOLVE not in ev:
            return SolverTraffic(0, 0.0, 0.0, 0.0, *sph_traffic(ev, ev["SPH checks"].count / CHECKS_PER_STEP))
        ksp, steps = ev["KSPSolve"], ev[PPE_SOLVE].count
        iterations = ev["MatMult"].count - ksp.count
    except KeyError as missing:
        raise ValueError(f"the -log_view text has no event {missing}: not a log of sphpetsc steps") from None
    return SolverTraffic(iterations, ksp.messages / log.ranks / iterations, ksp.avg_length,
                         ksp.reductions / iterations, *sph_traffic(ev, steps))


def sph_traffic(ev: dict[str, EventStats], steps: float) -> tuple[float, float]:
    """(reductions, rebuilds) per step of the log's ``steps`` steps:
    sphpetsc's own events but the solve (the assembly's and the set-up's
    MatAssembly, MatConvert) and the pair searches."""
    others = sum(e.reductions for name, e in ev.items() if name.startswith(("SPH ", "PPE ")) and name != PPE_SOLVE)
    rebuilds = ev["SPH pair search"].count if "SPH pair search" in ev else 0
    return others / steps, rebuilds / steps


# --- the model -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Network:
    """alpha-beta costs: ``latency`` [s] per message, ``bandwidth`` [B/s]."""

    latency: float
    bandwidth: float

    def exchange(self, messages: float, nbytes: float) -> float:
        """A neighbour exchange of ``messages`` messages (not overlapped) of ``nbytes`` in all [s]."""
        return messages * self.latency + nbytes / self.bandwidth

    def allreduce(self, ranks: int) -> float:
        """A small allreduce on ``ranks`` ranks: a tree, ceil(log2 P) latencies [s]."""
        return self.latency * math.ceil(math.log2(ranks)) if ranks > 1 else 0.0

    def alltoall(self, ranks: int) -> float:
        """An Alltoall of one count per rank: P - 1 messages [s]."""
        return self.latency * (ranks - 1)


@dataclass(frozen=True)
class Amg:
    """BoomerAMG's hierarchy and messages, which PETSc does not log (hypre's
    own MPI calls are not counted): levels from the coarsening ratio down
    to hypre's coarse size; per level and V-cycle ``cycle_exchanges``
    neighbour exchanges (two CF sweeps down, two up, residual, restriction,
    interpolation), per level and set-up ``setup_exchanges`` exchanges and
    ``setup_reductions`` reductions; the coarsest level's Gaussian
    elimination one allgather per cycle."""

    coarsening: float = 4.0  # rows per coarse row (measured 3.5 to 4.6 at the benchmark)
    coarsest: int = 9  # hypre's max_coarse_size
    cycle_exchanges: int = 7
    setup_exchanges: int = 12
    setup_reductions: int = 2

    def levels(self, rows: float) -> int:
        """Levels of the hierarchy for ``rows`` rows (7 at 17860: as hypre's statistics show)."""
        return 1 + max(0, math.ceil(math.log(rows / self.coarsest) / math.log(self.coarsening)))

    def exchanges(self, net: Network, neighbours: int, nbytes: float, levels: int, dim: int) -> float:
        """[s] One neighbour exchange on every level but the coarsest, of
        ``nbytes`` per rank on the finest level: a level's halo shrinks as
        its rows to the power (dim - 1) / dim (the square root in 2D), its
        neighbours stay the finest level's."""
        return sum(net.exchange(neighbours, nbytes * self.coarsening ** (-k * (dim - 1) / dim))
                   for k in range(levels - 1))


@dataclass(frozen=True)
class Bench:
    """What the model takes from a ``bench_step.py --json`` window."""

    ranks: int
    n_particles: int
    phases: dict[str, float]  # s per step, the maximum over ranks
    iterations: float  # PPE iterations per step
    setups: float  # AMG set-ups per step
    owned: int  # the largest owned count of a rank
    pairs: int  # the largest pair count of a rank
    case: str
    wall_s: float
    scheme: str | None = None  # None: a bench JSON from before bench_step.py recorded it
    dx: float | None = None  # [m] None: the case's
    ghost_updates: float | None = None  # per step (None: not recorded, the projection's GHOST_UPDATE_COLUMNS)
    ghost_columns: float | None = None  # float64 per ghost of a step's updates in all

    @property
    def has_ppe(self) -> bool:
        """Whether the window solved a PPE (an explicit scheme's has no iterations)."""
        return self.iterations > 0

    def ghost_traffic(self) -> tuple[float, float]:
        """(ghost updates, float64 columns per ghost in all) per step: the
        halo's counts in the bench, else the projection's GHOST_UPDATE_COLUMNS."""
        if self.ghost_updates is not None:
            return self.ghost_updates, self.ghost_columns
        return len(GHOST_UPDATE_COLUMNS), sum(GHOST_UPDATE_COLUMNS)


def load_bench(path: Path) -> Bench:
    """The bench JSON of ``drivers/bench_step.py --json``."""
    data = json.loads(Path(path).read_text())
    known = set(PAIR_PHASES + PARTICLE_PHASES + HALO_PHASES + LEFT_OUT + (PPE_SETUP, PPE_SOLVE))
    unknown = sorted(set(data["phases"]) - known)
    if unknown:
        raise ValueError(f"{path}: phases {unknown} are not in the model (drivers/scaling_model.py)")
    if "ghost_updates_per_step" not in data and not data["ppe_iterations_per_step"]:
        raise ValueError(f"{path}: a window without a PPE (an explicit scheme) and without the halo's counts "
                         "(ghost_updates_per_step): measure it again with drivers/bench_step.py --json")
    ranks = data["per_rank"]
    return Bench(ranks=data["ranks"], n_particles=data["n_particles"], phases=data["phases"],
                 iterations=data["ppe_iterations_per_step"], setups=data["ppe_setups_per_step"],
                 owned=max(r["n_owned"] for r in ranks), pairs=max(r["pairs"] for r in ranks),
                 case=data["case"], wall_s=data["wall_s_per_step"], scheme=data.get("scheme"),
                 dx=data.get("dx_m"), ghost_updates=data.get("ghost_updates_per_step"),
                 ghost_columns=data.get("ghost_columns_per_step"))


@dataclass(frozen=True)
class Model:
    """Everything the cost of a step on P ranks is scaled from."""

    bench: Bench
    reference: Layout  # the decomposition at the bench's rank count
    traffic: SolverTraffic
    net: Network
    amg: Amg
    iteration_growth: float = 0.0  # relative growth of the PPE iterations per doubling of P
    ghost_cost: float | None = None  # [s] per ghost per step; None: the bench's ghost updates per ghost

    def iterations(self, ranks: int) -> float:
        """PPE iterations per step on ``ranks`` ranks (flat with P unless a growth is given)."""
        doublings = max(0.0, math.log2(ranks / self.bench.ranks))
        return self.bench.iterations * (1.0 + self.iteration_growth * doublings)

    def compute(self, lay: Layout) -> float:
        """[s/step] The pair phases by pairs per rank, the per-particle phases
        by particles per rank, plus the step's small global reductions."""
        ref, ph = self.reference, self.bench.phases
        pairs = sum(ph[k] for k in PAIR_PHASES if k in ph) * lay.pairs.max() / ref.pairs.max()
        particles = sum(ph[k] for k in PARTICLE_PHASES if k in ph) * lay.owned.max() / ref.owned.max()
        reductions = self.traffic.reductions_per_step + PY_REDUCTIONS_PER_STEP
        return pairs + particles + reductions * self.net.allreduce(lay.ranks)

    def copy_cost(self) -> float:
        """[s] per ghost per step of the ghost updates' own work: given, or
        the bench's ghost-update time over its ghosts (0 on 1 rank: no ghosts)."""
        if self.ghost_cost is not None:
            return self.ghost_cost
        measured = sum(self.bench.phases.get(k, 0.0) for k in HALO_PHASES)
        return measured / self.reference.ghosts.max() if self.reference.ghosts.max() > 0 else 0.0

    def halo(self, lay: Layout) -> float:
        """[s/step] Ghost copies by ghosts per rank (the bench's measured cost
        per ghost), the ghost updates' messages and bytes, and the rebuilds'
        collectives (amortised)."""
        net, ranks = self.net, lay.ranks
        ghosts, neighbours = lay.ghosts.max(), lay.neighbours.max()
        copies = ghosts * self.copy_cost()
        count, columns = self.bench.ghost_traffic()
        updates = net.exchange(count * neighbours, 8.0 * columns * ghosts)
        rebuild = (ALLTOALLS_PER_REBUILD * net.alltoall(ranks) + REDUCTIONS_PER_REBUILD * net.allreduce(ranks)
                   + net.exchange(2 * neighbours, 0.0)) * self.traffic.rebuilds_per_step
        return copies + (updates + rebuild if ranks > 1 else 0.0)

    def ppe(self, lay: Layout, rows: float) -> float:
        """[s/step] The PPE of ``rows`` global rows: set-up and solve work by
        particles per rank (the solve's also by iterations); per CG iteration
        the logged scatters and reductions plus one V-cycle's messages, per
        set-up the hierarchy's."""
        ref, net, amg, tr, b = self.reference, self.net, self.amg, self.traffic, self.bench
        if not b.has_ppe:
            return 0.0
        its = self.iterations(lay.ranks)
        work = (b.phases[PPE_SETUP] + b.phases[PPE_SOLVE] * its / b.iterations) * lay.owned.max() / ref.owned.max()
        if lay.ranks == 1:
            return work
        # The bench's messages per iteration scale with the neighbours, their
        # bytes with the ghosts (the matrix's off-rank columns are the halo's particles).
        neighbours = lay.neighbours.max()
        messages = tr.messages_per_iteration * neighbours / max(ref.neighbours.max(), 1)
        nbytes = tr.messages_per_iteration * tr.bytes_per_message * lay.ghosts.max() / max(ref.ghosts.max(), 1)
        levels, dim = amg.levels(rows), lay.dim
        cg = net.exchange(messages, nbytes) + tr.reductions_per_iteration * net.allreduce(lay.ranks)
        cycle = amg.cycle_exchanges * amg.exchanges(net, neighbours, nbytes, levels, dim) + net.allreduce(lay.ranks)
        setup = (amg.setup_exchanges * amg.exchanges(net, neighbours, nbytes, levels, dim)
                 + amg.setup_reductions * levels * net.allreduce(lay.ranks))
        return work + its * (cg + cycle) + b.setups * setup


@dataclass(frozen=True)
class Row:
    ranks: int
    layout: Layout
    compute: float  # s/step
    halo: float
    ppe: float

    @property
    def total(self) -> float:
        return self.compute + self.halo + self.ppe


def model_row(model: Model, lay: Layout, rows: float) -> Row:
    """The modelled step on the layout ``lay`` of a problem of ``rows`` particles."""
    return Row(lay.ranks, lay, model.compute(lay), model.halo(lay), model.ppe(lay, rows))


def table(rows: Sequence[Row], weak: bool = False) -> list[str]:
    """Markdown rows; efficiency against the first row (P = 1): T1 / (P T_P)
    for strong scaling, T1 / T_P for weak scaling."""
    out = ["| P | particles/rank | ghosts/rank max | ghosts/rank mean | neighbour ranks max "
           "| compute ms | halo ms | PPE ms | total ms/step | efficiency |",
           "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    base = rows[0]
    for r in rows:
        eff = base.total / (r.total if weak else r.ranks / base.ranks * r.total)
        lay = r.layout
        out.append(f"| {r.ranks} | {lay.owned.mean():.0f} | {lay.ghosts.max():.0f} | {lay.ghosts.mean():.0f} "
                   f"| {lay.neighbours.max()} | {1e3 * r.compute:.2f} | {1e3 * r.halo:.2f} | {1e3 * r.ppe:.2f} "
                   f"| {1e3 * r.total:.2f} | {100 * eff:.{0 if eff >= 0.1 else 1}f} % |")
    return out


def assumptions(model: Model, args: argparse.Namespace) -> list[str]:
    """The model's assumptions with this run's numbers, one Markdown list item each."""
    tr, b = model.traffic, model.bench
    copies = ("given" if model.ghost_cost is not None else
              "the bench's ghost-update time per ghost, which includes the wait for the slower rank")
    updates, columns = b.ghost_traffic()
    counted = " (the halo's counts in the bench)" if b.ghost_updates is not None else ""
    logged = f"{tr.reductions_per_step:.1f} PETSc-logged (assembly, set-up) and " if b.has_ppe else ""
    ppe_work = " and the PPE's set-up and solve work" if b.has_ppe else ""
    return [
        f"- Costs are the bench window's ({b.ranks} rank(s), {b.wall_s * 1e3:.1f} ms/step measured), per unit of "
        "work; the output phase is left out (it is the output schedule's).",
        "- Pair phases (pair search, PPE pattern, pair geometry, stress step, continuity, PPE assembly, pressure "
        "velocity) scale with the largest pair count of a rank, owned-owned plus owned-ghost pairs.",
        f"- Per-particle phases (checks, rest of the step){ppe_work} scale with the largest owned count of a rank.",
        "- Boxes are the project's RCB of the case's start lattice; ghosts are particles of other ranks within "
        "2 h0 + skin of a box (the halo's criterion), neighbour ranks those a rank sends to or receives from.",
        f"- Ghost updates: {1e6 * model.copy_cost():.2f} us per ghost per step ({copies}), plus "
        f"{updates:g} updates per step of {columns:g} float64 per ghost in all{counted}, one message per neighbour "
        "rank, not overlapped.",
        f"- Messages cost {args.latency:g} s latency each and bytes / {args.bandwidth:g} B/s (typical "
        "InfiniBand); an allreduce ceil(log2 P) latencies; an Alltoall P - 1 latencies.",
        *(ppe_assumptions(model) if b.has_ppe else [
            f"- No PPE: the bench's scheme ({b.scheme}) is explicit, its window has no PPE time or iterations, so "
            "the PPE column is 0 and -log_view gives the rebuilds alone."]),
        f"- Other reductions per step: {logged}{PY_REDUCTIONS_PER_STEP} by mpi4py; per rebuild "
        f"({tr.rebuilds_per_step:.3f} per step) {ALLTOALLS_PER_REBUILD} Alltoalls and {REDUCTIONS_PER_REBUILD} "
        "reductions.",
        "- Load balance is RCB's (the largest rank counts); no overlap of communication with work; "
        "the particles stay where the lattice put them (no crater, no debris).",
    ] + (["- The bench ran on 1 rank: it measured no ghost copies, so the halo term is the network's alone."]
         if model.copy_cost() == 0 else [])


def ppe_assumptions(model: Model) -> list[str]:
    """The assumptions of the PPE's term (a bench that solved one)."""
    tr, amg, b = model.traffic, model.amg, model.bench
    growth = (f"grow by {100 * model.iteration_growth:.0f} % per doubling of P" if model.iteration_growth
              else "stay flat with P (AMG: mesh- and partition-independent to first order)")
    return [
        f"- Per CG iteration, from -log_view: {tr.messages_per_iteration:.2f} messages per rank of "
        f"{tr.bytes_per_message:.0f} B (more neighbours: more messages; more ghosts: more bytes) and "
        f"{tr.reductions_per_iteration:.2f} reductions.",
        f"- PPE iterations ({b.iterations:.1f} per step measured) {growth}.",
        f"- BoomerAMG (not in PETSc's log): {amg.levels(b.n_particles)} levels at {b.n_particles} rows (coarsening "
        f"{amg.coarsening:g}, coarsest <= {amg.coarsest}); per level {amg.cycle_exchanges} neighbour exchanges per "
        f"V-cycle and {amg.setup_exchanges} per set-up ({b.setups:.2f} set-ups per step), the coarsest level's "
        "allgather once per cycle; a coarse level has the finest level's neighbours.",
    ]


# --- driver ----------------------------------------------------------------------------------


def build_case(case_path: Path, overrides: Sequence[str], dx: float | None = None):
    """The case, optionally at another dx, and its lattice positions [m]."""
    from sphpetsc.setup import lattice as geometry
    from sphpetsc.setup.case import load_case

    sets = list(overrides) + ([f"numerics.dx={dx!r}"] if dx else [])
    case = load_case(case_path, sets)
    return case, geometry.lattice(case)["x"]


def strong_rows(model: Model, x: np.ndarray, cutoff: float, ranks: Sequence[int]) -> list[Row]:
    return [model_row(model, decompose(x, p, cutoff), len(x)) for p in ranks]


def weak_rows(model: Model, args: argparse.Namespace, case, ranks: Sequence[int]) -> list[Row]:
    """At ``args.weak`` particles per rank: the case at dx (N / (P N_rank))^(1 / dim);
    a lattice above ``args.max_build`` particles is decomposed at the dx of
    ``max_build`` particles and its counts scaled (:meth:`Layout.scaled`)."""
    from sphpetsc.setup import lattice as geometry

    n_case = sum(geometry.lattice_count(body, case.numerics.dx) for body in case.bodies)
    dim, out = case.numerics.mode.dim, []
    for p in ranks:
        want = args.weak * p
        dx = case.numerics.dx * per_axis(n_case / min(want, args.max_build), dim)
        sample, x = build_case(args.case, args.set, dx)
        lay = decompose(x, p, search_radius(sample))
        out.append(model_row(model, lay.scaled(want / len(x)) if want > len(x) else lay, max(want, len(x))))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("case", nargs="?", type=Path,
                    help="case file (default: cases/<the bench's case>.toml), built at the bench's dx")
    ap.add_argument("--bench", type=Path, required=True, metavar="FILE",
                    help="JSON of drivers/bench_step.py --json on 1 or 2 ranks")
    ap.add_argument("--log-view", type=Path, required=True, metavar="FILE",
                    help="PETSc -log_view text of the same window (bench_step.py ... -log_view :FILE)")
    default_ranks = ",".join(map(str, RANKS))
    ap.add_argument("--ranks", default=default_ranks,
                    help=f"rank counts, comma-separated, the first the efficiency's base (default {default_ranks})")
    ap.add_argument("--latency", type=float, default=2e-6, help="[s] per message (default 2e-6, InfiniBand)")
    ap.add_argument("--bandwidth", type=float, default=5e9, help="[B/s] per rank (default 5e9, InfiniBand)")
    ap.add_argument("--iteration-growth", type=float, default=0.0,
                    help="relative growth of the PPE iterations per doubling of P (default 0: flat)")
    ap.add_argument("--ghost-cost", type=float, metavar="S",
                    help="[s] per ghost per step of the ghost updates' own work (default: the bench's "
                    "ghost-update time over its ghosts, which on a shared machine includes waiting)")
    ap.add_argument("--weak", type=float, metavar="N",
                    help="also a weak-scaling table at N particles per rank (e.g. 1e5)")
    ap.add_argument("--max-build", type=int, default=200_000,
                    help="largest lattice the weak series builds; larger ones are scaled from it (default 2e5)")
    ap.add_argument("--set", action="append", default=[], help="case override section.key=value")
    args = ap.parse_args(argv)

    try:
        ranks = [int(r) for r in args.ranks.split(",")]
        bench, log = load_bench(args.bench), parse_log_view(args.log_view.read_text())
        traffic = solver_traffic(log)
    except (ValueError, KeyError, OSError) as exc:
        ap.error(str(exc))
    if min(ranks) < 1:
        ap.error("--ranks: positive integers, e.g. 1,2,8")
    if log.ranks != bench.ranks:
        ap.error(f"--log-view is of {log.ranks} ranks, --bench of {bench.ranks}: use one window's files")
    args.case = args.case or Path("cases") / f"{bench.case}.toml"
    case, x = build_case(args.case, args.set, bench.dx)
    bench = dataclasses.replace(bench, scheme=bench.scheme or case.numerics.scheme)
    cutoff = search_radius(case)
    reference = decompose(x, bench.ranks, cutoff)
    model = Model(bench, reference, traffic, Network(args.latency, args.bandwidth), Amg(),
                  args.iteration_growth, args.ghost_cost)

    print(f"Modelled wall time per step of {case.name} ({len(x)} particles, dx = {case.numerics.dx:g} m, "
          f"2 h0 + skin = {cutoff:g} m) from {args.bench.name} and {args.log_view.name} ({bench.ranks} rank(s)).")
    print(f"The decomposition at {bench.ranks} rank(s): {reference.owned.max()} particles and "
          f"{reference.pairs.max()} pairs on the largest rank (the bench: {bench.owned} and {bench.pairs}).")
    print()
    print("Strong scaling:")
    print()
    print("\n".join(table(strong_rows(model, x, cutoff, ranks))))
    if args.weak:
        print()
        print(f"Weak scaling at {args.weak:g} particles per rank (the case at a smaller dx):")
        print()
        print("\n".join(table(weak_rows(model, args, case, ranks), weak=True)))
    print()
    print("Assumptions:")
    print("\n".join(assumptions(model, args)))
    if args.weak:
        dim = case.numerics.mode.dim
        power = "square root" if dim == 2 else f"{dim - 1}/{dim} power"
        print(f"- Weak scaling: above {args.max_build} particles the boxes are those of a {args.max_build}-particle "
              f"lattice, owned and pair counts scaled by the particle ratio, ghosts by its {power}.")
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
