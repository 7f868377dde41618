"""Ghost (halo) particles: which owned particles each other rank needs, and the
owner-to-ghost update ("scatter forward") of any set of fields."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from mpi4py import MPI

from sphpetsc.core.particles import Particles
from sphpetsc.parallel.decomposition import Boxes
from sphpetsc.parallel.exchange import RowExchange, columns, pack, unpack


class Halo:
    """Ghost layer of one rank: owned particles within ``cutoff`` of another
    rank's box are copied there. Collective over ``comm``.

    After :meth:`build`, ``particles`` holds owned particles then ghosts, and
    ``ghost_global`` the global PETSc row (owner's ``rstart`` + local index)
    of each ghost. ``updates`` and ``columns`` count the :meth:`update` calls
    so far and the float64 columns per ghost they asked for in all (on one
    rank too, where nothing is sent): the traffic of a step, which
    ``drivers/bench_step.py`` reports.
    """

    def __init__(self, comm: MPI.Comm) -> None:
        self.comm = comm
        self.send_index = np.empty(0, dtype=np.intp)
        none = np.zeros(comm.size, dtype=np.int64)
        self.rows = RowExchange(comm.rank, none, none)  # who sends how many rows to whom
        self.ghost_global = np.empty(0, dtype=np.int64)
        self.rstart = 0
        self.updates = self.columns = 0

    def build(self, particles: Particles, boxes: Boxes, cutoff: float | np.ndarray) -> Particles:
        """Return ``particles`` (owned only) extended by their ghosts within
        ``cutoff`` [m] (2 h_max + skin; or per owned particle, (n_owned,)) of
        this rank's box."""
        comm, n = self.comm, particles.n_owned
        self.rstart = comm.exscan(n) or 0
        if comm.size == 1:
            return particles
        x = particles.arrays["x"][:n]
        index, counts = [], np.zeros(comm.size, dtype=np.int64)
        for rank in range(comm.size):
            if rank == comm.rank:
                continue
            near = np.flatnonzero(boxes.distance(x, rank) < cutoff)
            index.append(near)
            counts[rank] = len(near)
        self.send_index = np.concatenate(index) if index else np.empty(0, dtype=np.intp)
        self.rows = RowExchange.of_counts(comm, counts)
        names = list(particles.arrays)
        owned = [particles.arrays[k][:n] for k in names]
        global_row = (self.rstart + np.arange(n)).astype(np.int64)
        recv = self.rows.exchange(comm, pack([*owned, global_row], self.send_index))
        n_ghost = len(recv)
        arrays = {k: np.concatenate([a, np.empty((n_ghost, *a.shape[1:]), dtype=a.dtype)])
                  for k, a in zip(names, owned)}
        unpack(recv[:, :-1], [arrays[k] for k in names], slice(n, None))
        self.ghost_global = recv[:, -1].astype(np.int64)
        return Particles(arrays, n)

    def update(self, arrays: Sequence[np.ndarray], n_owned: int) -> None:
        """Copy owned values to the ghost slots of each array (owner -> ghost)."""
        if len(arrays):
            self.updates, self.columns = self.updates + 1, self.columns + sum(columns(arrays))
        if self.comm.size == 1 or not len(arrays):
            return
        recv = self.rows.exchange(self.comm, pack(arrays, self.send_index))
        unpack(recv, arrays, slice(n_owned, n_owned + len(recv)))  # (wall images may follow the ghosts)
