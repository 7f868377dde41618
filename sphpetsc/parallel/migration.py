"""Moving owned particles whose position left this rank's box to their new owner."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

from sphpetsc.errors import SimulationError
from sphpetsc.core.particles import Particles
from sphpetsc.parallel.decomposition import Boxes
from sphpetsc.parallel.exchange import exchange_rows, pack, unpack


def migrate(comm: MPI.Comm, particles: Particles, boxes: Boxes) -> Particles:
    """Owned particles only (ghosts dropped), each on the rank whose box holds it,
    sorted by global id. The global particle count is checked. Collective."""
    n = particles.n_owned
    names = list(particles.arrays)
    owned = [particles.arrays[k][:n] for k in names]
    before = comm.allreduce(n, op=MPI.SUM)
    if comm.size == 1:
        arrays = {k: a.copy() for k, a in zip(names, owned)}
    else:
        dest = boxes.owner(particles.arrays["x"][:n])
        order = np.argsort(dest, kind="stable")
        counts = np.bincount(dest, minlength=comm.size)
        recv = exchange_rows(comm, pack(owned, order), counts)
        arrays = {k: np.empty((len(recv), *a.shape[1:]), dtype=a.dtype) for k, a in zip(names, owned)}
        unpack(recv, [arrays[k] for k in names], slice(None))
    order = np.argsort(arrays["gid"], kind="stable")
    arrays = {k: a[order] for k, a in arrays.items()}
    result = Particles(arrays, len(order))
    after = comm.allreduce(result.n_owned, op=MPI.SUM)
    if after != before:
        raise SimulationError(f"migration changed the global particle count from {before} to {after}")
    return result
