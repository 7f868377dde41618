"""One object that keeps the distributed particle layout valid: rebalance (RCB),
migration, ghost layer and pair list, rebuilt together only when particles
have moved more than the skin allows."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from mpi4py import MPI

from ..neighbours import PairList, excursion
from ..particles import Particles
from ..profiling import event
from .decomposition import Boxes, rcb
from .halo import Halo
from .migration import migrate


class ParticleManager:
    """Decomposition + halo + Verlet pair list with skin ``skin`` [m]. Collective.

    A pair list built with search radius 2 h_max + skin stays complete while
    2 * (largest displacement) + 2 * (growth of h_max) <= skin.
    """

    def __init__(self, comm: MPI.Comm, skin: float, imbalance: float = 1.1) -> None:
        self.comm = comm
        self.skin = float(skin)
        self.imbalance = float(imbalance)
        self.halo = Halo(comm)
        self.boxes: Boxes | None = None
        self.pairs: PairList | None = None
        self.rows_kept = False  # the last rebuild left every rank's owned particles as they were
        self.rebuilds = 0
        self.rebalances = 0

    def rebuild(self, particles: Particles, rebalance: bool = True) -> Particles:
        """Rebalance (if allowed and needed), migrate, rebuild ghosts and pairs;
        returns the new set."""
        comm = self.comm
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
            radius = 2.0 * self.h_max + self.skin
            full = self.halo.build(owned, self.boxes, radius)
        with event("SPH pair search"):
            self.pairs = PairList(full.arrays["x"], full.n_owned, radius)
        self.x_ref = full.arrays["x"][: full.n_owned].copy()
        self.n_global = comm.allreduce(full.n_owned, op=MPI.SUM)
        self.petsc_index = np.concatenate([self.halo.rstart + np.arange(full.n_owned),
                                           self.halo.ghost_global]).astype(np.int64)
        self.rebuilds += 1
        return full

    def needs_rebuild(self, particles: Particles) -> bool:
        """True on every rank when some particle moved too far for the pair list."""
        n = particles.n_owned
        local = excursion(particles.arrays["x"][:n], self.x_ref, particles.arrays["h"][:n], self.h_max)
        return self.comm.allreduce(local, op=MPI.MAX) > self.skin

    def update_ghosts(self, particles: Particles, names: Sequence[str]) -> None:
        """Owner -> ghost copy of the named particle fields."""
        self.update_arrays([particles.arrays[k] for k in names], particles.n_owned)

    def update_arrays(self, arrays: Sequence[np.ndarray], n_owned: int) -> None:
        """Owner -> ghost copy of per-particle arrays laid out like the particles."""
        with event("SPH ghost update"):
            self.halo.update(arrays, n_owned)
