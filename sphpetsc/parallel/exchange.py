"""Packing particle fields into one float64 buffer and sending its rows between ranks."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from mpi4py import MPI

_TAG = 17  # row messages (each exchange completes before the next starts)


def columns(arrays: Sequence[np.ndarray]) -> list[int]:
    """Number of float64 columns each array occupies (its trailing size)."""
    return [int(np.prod(a.shape[1:])) for a in arrays]


def pack(arrays: Sequence[np.ndarray], index: np.ndarray) -> np.ndarray:
    """Rows ``index`` of every array side by side as one (n, sum(columns)) float64 block.

    Integer fields (ids up to 2**53) travel exactly as float64.
    """
    ncols = columns(arrays)
    block = np.empty((len(index), sum(ncols)))
    col = 0
    for a, ncol in zip(arrays, ncols):
        block[:, col : col + ncol] = np.take(a, index, axis=0).reshape(len(index), ncol)
        col += ncol
    return block


def unpack(block: np.ndarray, arrays: Sequence[np.ndarray], out_slice: slice) -> None:
    """Write the columns of ``block`` back into ``arrays[k][out_slice]``."""
    col = 0
    for a, ncol in zip(arrays, columns(arrays)):
        target = a[out_slice]
        target[...] = block[:, col : col + ncol].reshape(target.shape).astype(a.dtype, copy=False)
        col += ncol


class RowExchange:
    """Who sends how many rows to whom, fixed for a layout (a halo between
    rebuilds): rows of a block grouped by destination rank (``send_counts``
    rows each) go to their ranks, and rows from each rank (``recv_counts``)
    arrive grouped by source. The offsets and partners are worked out once;
    each :meth:`exchange` is point to point, only between the ranks that
    exchange rows (a halo's few neighbours): on 2 ranks a third of the cost
    of an Alltoallv with its counts and displacements built anew, half of it
    within a step (docs/BENCHMARKS.md)."""

    def __init__(self, rank: int, send_counts: np.ndarray, recv_counts: np.ndarray) -> None:
        send_at = np.concatenate(([0], np.cumsum(send_counts))).tolist()
        recv_at = np.concatenate(([0], np.cumsum(recv_counts))).tolist()
        self.n_recv = recv_at[-1]
        self.own = (send_at[rank], send_at[rank + 1], recv_at[rank])  # rows a rank keeps
        self.sends = [(r, send_at[r], send_at[r + 1]) for r in range(len(send_counts))
                      if r != rank and send_at[r + 1] > send_at[r]]
        self.recvs = [(r, recv_at[r], recv_at[r + 1]) for r in range(len(recv_counts))
                      if r != rank and recv_at[r + 1] > recv_at[r]]

    @classmethod
    def of_counts(cls, comm: MPI.Comm, send_counts: np.ndarray) -> RowExchange:
        """The plan for ``send_counts`` rows to each rank, the rows to receive
        found by one Alltoall of the counts. Collective."""
        send_counts = np.asarray(send_counts, dtype=np.int64)
        recv_counts = np.empty_like(send_counts)
        comm.Alltoall(send_counts, recv_counts)
        return cls(comm.rank, send_counts, recv_counts)

    def exchange(self, comm: MPI.Comm, block: np.ndarray) -> np.ndarray:
        """The received rows of the float64 (rows, columns) ``block``. Collective
        over the ranks that exchange rows with this one."""
        block = np.ascontiguousarray(block, dtype=np.float64)
        recv = np.empty((self.n_recv, block.shape[1]))
        lo, hi, at = self.own
        recv[at : at + hi - lo] = block[lo:hi]
        requests = [comm.Irecv(recv[a:b], source=r, tag=_TAG) for r, a, b in self.recvs]
        requests += [comm.Isend(block[a:b], dest=r, tag=_TAG) for r, a, b in self.sends]
        MPI.Request.Waitall(requests)
        return recv


def exchange_rows(comm: MPI.Comm, block: np.ndarray, send_counts: np.ndarray) -> np.ndarray:
    """Send rows of ``block`` (grouped by destination rank, ``send_counts`` rows
    each) and return the received rows grouped by source rank, for a layout
    used once (a migration). Collective."""
    return RowExchange.of_counts(comm, send_counts).exchange(comm, block)
