"""One object that keeps the distributed particle layout valid: rebalance (RCB),
migration, ghost layer and pair list, rebuilt together only when particles
have moved more than the skin allows."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np
from mpi4py import MPI

from sphpetsc.core.neighbours import PairList, excursion, overrun
from sphpetsc.core.particles import Particles, sum_of_squares
from sphpetsc.profiling import event
from sphpetsc.settings import Setting, declare
from sphpetsc.core.walls import FIELD, POSITION, PRESSURE, STRESS, Wall, WallImages, keep_in_front
from sphpetsc.parallel.decomposition import Boxes, rcb
from sphpetsc.parallel.halo import Halo
from sphpetsc.parallel.migration import migrate


declare("numerics", Setting("skin_over_dx", "float", "the Verlet skin of the pair list in units of dx", default=0.5,
                            low=0.0, high=2.0, low_open=True, example="0.5"))

#: a list built with each particle's own allowance (SpeedReach) has room for
#: the coming step's reach and this many more steps at each particle's speed
#: at the build, beyond its share of the skin
LIST_STEPS = 8.0


@dataclass(frozen=True)
class SpeedReach:
    """The reach of a step of ``dt`` [s] particle by particle: on the way to
    the step's provisional positions particle a moves at most ``share`` dt
    |u_a| [m] (an explicit midpoint step: half a step at u^n)."""

    dt: float
    share: float = 0.5

    def of(self, u: np.ndarray) -> np.ndarray:
        """Each particle's reach [m] at the velocities ``u`` [m/s] (n, dim)."""
        return self._travel(u, self.share)

    def room(self, u: np.ndarray) -> np.ndarray:
        """Each particle's room [m] in a list built at ``u``: its reach and
        LIST_STEPS steps of dt |u_a|."""
        return self._travel(u, self.share + LIST_STEPS)

    def _travel(self, u: np.ndarray, steps: float) -> np.ndarray:
        """steps dt |u_a| [m] of each particle at the velocities ``u`` [m/s]."""
        return steps * self.dt * np.sqrt(sum_of_squares(u))


def room_state(room: float | SpeedReach) -> float | dict:
    """A manager's ``room`` as a checkpoint keeps it (JSON): the number [m],
    or a SpeedReach's fields (:func:`room_of` reads it back)."""
    return asdict(room) if isinstance(room, SpeedReach) else room


def room_of(state: float | dict) -> float | SpeedReach:
    """A manager's ``room`` from a checkpoint's (:func:`room_state`)."""
    return SpeedReach(**state) if isinstance(state, dict) else float(state)


class ParticleManager:
    """Decomposition + halo + Verlet pair list with skin ``skin`` [m]. Collective.

    A pair list built with search radius 2 h_max + skin + room holds every
    pair within the kernel support while 2 * (largest displacement) + 2 *
    (growth of h_max) <= skin + room; ``room`` [m] is the reach of a step
    (how much closer two particles come on the way to the step's provisional
    positions, ``Scheme.reach``) when the list was built, so that the
    list also holds at those positions however long the step.

    With a :class:`SpeedReach` for the step's reach each particle has its
    own allowance instead: A_a = skin / 2 + its SpeedReach.room at the
    build, the list holds the pairs closer than h_a + h_b + A_a + A_b (its
    own h, not the largest), and it is rebuilt when a particle's
    displacement, growth of h and reach exceed its A_a
    (neighbours.overrun): a fast particle gets the room it needs without
    widening every slow particle's neighbourhood, and the list outlives
    several steps however long they are (the explicit schemes' E37 step).

    With rigid ``walls`` the layout also holds their mirror images (after the
    ghosts, :class:`sphpetsc.core.walls.WallImages`; ``gravity`` [m/s^2] gives
    their pressure's hydrostatic offset), kept up to date with every ghost
    update.
    """

    def __init__(self, comm: MPI.Comm, skin: float, imbalance: float = 1.1,
                 walls: Sequence[Wall] = (), gravity: Sequence[float] = (0.0, 0.0)) -> None:
        self.comm = comm
        self.skin = float(skin)
        self.imbalance = float(imbalance)
        self.halo = Halo(comm)
        self.walls = tuple(walls)
        self.images = WallImages(self.walls, gravity) if self.walls else None
        self.boxes: Boxes | None = None
        self.pairs: PairList | None = None
        self.rows_kept = False  # the last rebuild left every rank's owned particles as they were
        self.room: float | SpeedReach = 0.0  # [m] the search radius beyond 2 h_max + skin (a step's reach)
        self.h_ref = self.allowance = np.zeros(0)  # per owned particle [m], with a SpeedReach room
        self.excursion = 0.0  # [m] the largest excursion since the last rebuild, at the last check
        self.rebuilds = 0
        self.rebalances = 0

    def rebuild(self, particles: Particles, rebalance: bool = True,
                reach: float | None = None) -> Particles:
        """Rebalance (if allowed and needed), migrate, rebuild ghosts and pairs;
        returns the new set. ``reach`` [m]: this rank's bound on how much
        closer two particles come in the coming step (the list's ``room`` is
        its largest over the ranks; None keeps the last room)."""
        comm = self.comm
        if reach is not None:
            self.room = reach if isinstance(reach, SpeedReach) else comm.allreduce(float(reach), op=MPI.MAX)
        x = particles.arrays["x"][: particles.n_owned]
        counts = comm.allgather(particles.n_owned)
        if self.boxes is None or rebalance and max(counts) > self.imbalance * np.mean(counts):
            self.boxes = rcb(comm, x)
            self.rebalances += 1
        with event("SPH migrate"):
            before = particles.arrays["gid"][: particles.n_owned]
            owned = migrate(comm, particles, self.boxes)
            # The same owned particles in the same order on every rank: the
            # global numbering of the owned rows is unchanged.
            same = np.array_equal(before, owned.arrays["gid"][: owned.n_owned])
            self.rows_kept = bool(comm.allreduce(int(same), op=MPI.MIN))
            self.h_max = comm.allreduce(float(owned.arrays["h"].max(initial=0.0)), op=MPI.MAX)
            own = isinstance(self.room, SpeedReach)
            if own:  # each particle's extent h + A: a ghost is sent where it can pair with any extent
                extent = owned.arrays["h"] + self._allowance(owned)
                largest = comm.allreduce(float(extent.max(initial=0.0)), op=MPI.MAX)
                radius, cutoff = 2.0 * largest, extent + largest
            else:
                radius = cutoff = 2.0 * self.h_max + self.skin + self.room
            full = self.halo.build(owned, self.boxes, cutoff)
        self.petsc_index = np.concatenate([self.halo.rstart + np.arange(full.n_owned),
                                           self.halo.ghost_global]).astype(np.int64)
        self.n_local = full.n_total  # owned + ghosts; the wall images follow
        if own:
            allowance = self._allowance(full)
            extent = full.arrays["h"] + allowance
        if self.images is not None:
            full, self.petsc_index = self.images.add(full, radius, self.petsc_index)
            if own:  # an image moves as its source does: its source's extent
                extent = np.concatenate([extent, extent[self.images.root]])
        with event("SPH pair search"):
            self.pairs = PairList(full.arrays["x"], full.n_owned, radius, extent if own else None)
        self.x_ref = full.arrays["x"][: full.n_owned].copy()
        if own:
            self.h_ref, self.allowance = full.arrays["h"][: full.n_owned].copy(), allowance[: full.n_owned]
        self.n_global = comm.allreduce(full.n_owned, op=MPI.SUM)
        self.excursion = 0.0
        self.rebuilds += 1
        return full

    def needs_rebuild(self, particles: Particles, reach: float = 0.0) -> bool:
        """True on every rank when the pair list may miss a pair within the
        kernel support now or after pairs came closer by ``reach`` [m] (this
        rank's bound for the coming step), or, with a :class:`SpeedReach`,
        when a particle may have used up its own allowance (a list built
        with the other kind of reach is rebuilt)."""
        n = particles.n_owned
        x, h = particles.arrays["x"][:n], particles.arrays["h"][:n]
        if isinstance(reach, SpeedReach) or isinstance(self.room, SpeedReach):
            if not (isinstance(reach, SpeedReach) and isinstance(self.room, SpeedReach)):
                return True
            used = overrun(x, self.x_ref, h, self.h_ref, self.allowance, reach.of(particles.arrays["u"][:n]))
            return self.comm.allreduce(used, op=MPI.MAX) > 0.0
        local = np.array([excursion(x, self.x_ref, h, self.h_max), float(reach)])
        worst = np.empty_like(local)
        self.comm.Allreduce(local, worst, op=MPI.MAX)
        self.excursion = float(worst[0])
        return float(worst.sum()) > self.skin + self.room

    def _allowance(self, particles: Particles) -> np.ndarray:
        """A_a = skin / 2 + its room [m] (the list's SpeedReach at its velocity)
        of every particle of ``particles``."""
        return 0.5 * self.skin + self.room.room(particles.arrays["u"])

    def holds(self, reach: float) -> bool:
        """Whether the pair list has every pair that can come within the kernel
        support when pairs come closer by ``reach`` [m] than at the last check
        (:meth:`needs_rebuild`). Local: no communication."""
        return self.excursion + reach <= self.skin + self.room

    def update_ghosts(self, particles: Particles, names: Sequence[str]) -> None:
        """Owner -> ghost copy of the named particle fields, then their wall
        images (x reflected as positions, P with its hydrostatic offset, S in
        its geometry mode's layout)."""
        arrays = [particles.arrays[k] for k in names]
        with event("SPH ghost update"):
            self.halo.update(arrays, particles.n_owned)
            if self.images is not None:
                kinds = [{"x": POSITION, "P": PRESSURE, "S": STRESS}.get(k, FIELD) for k in names]
                self.images.refresh(arrays, kinds, particles.x, particles.rho)

    def update_arrays(self, arrays: Sequence[np.ndarray], n_owned: int) -> None:
        """Owner -> ghost copy of per-particle arrays laid out like the
        particles, then their wall images (sphpetsc.core.walls.reflect_fields, by
        trailing size)."""
        with event("SPH ghost update"):
            self.halo.update(arrays, n_owned)
            if self.images is not None:
                self.images.refresh(arrays, [FIELD] * len(arrays))

    def update_velocity(self, v: np.ndarray, n_owned: int, body_force: Sequence[float]) -> None:
        """Owner -> ghost copy of a provisional velocity ``v`` [m/s] holding the
        step's uniform body-force increment ``body_force`` [m/s]; its wall
        images keep that increment unreflected (WallImages.share_body_force)."""
        self.update_arrays([v], n_owned)
        if self.images is not None:
            self.images.share_body_force(v, body_force)

    def fold_walls(self, w: np.ndarray, pairs) -> np.ndarray:
        """The PPE's pair weights ``w`` on ``pairs`` with the wall images'
        couplings moved onto their sources (WallImages.fold); ``w`` without walls."""
        return w if self.images is None else self.images.fold(w, pairs)

    def wall_pressure_rhs(self, w: np.ndarray, pairs, x: np.ndarray, rho: np.ndarray) -> np.ndarray | float:
        """The PPE right-hand side's share (n_owned,) of the wall images'
        hydrostatic pressure offsets at ``x``, ``rho`` (WallImages.pressure_rhs);
        0 without walls."""
        return 0.0 if self.images is None else self.images.pressure_rhs(w, pairs, x, rho)

    def keep_in_front(self, particles: Particles) -> int:
        """Reflect owned particles found behind a wall back (walls.keep_in_front)
        and update the ghosts and images of x and u if any rank did; returns
        how many were reflected over all ranks. Collective (none without walls)."""
        if not self.walls:
            return 0
        moved = self.comm.allreduce(keep_in_front(particles, self.walls), op=MPI.SUM)
        if moved:
            self.update_ghosts(particles, ["x", "u"])
        return moved
