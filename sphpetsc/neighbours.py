"""Neighbour pairs over owned + ghost particles (scipy cKDTree), kept as a
Verlet list with a skin and rebuilt only when particles moved too far."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


def row_major_order(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sort distinct entries (rows, cols) by row, then column: returns the CSR
    row pointer, the sorted columns and the permutation. A sparse conversion
    (a counting sort by row, then short per-row sorts) is faster than lexsort."""
    m = sp.coo_matrix((np.arange(len(rows)), (rows, cols)), shape=shape).tocsr()
    return m.indptr, m.indices.astype(np.intp), m.data


class _Segments:
    """Sums of per-pair values into the owned particle each pair names at one
    end: the pairs are gathered in ``order`` (grouped by particle, pair order
    kept inside a group) and summed group by group (np.add.reduceat), which is
    several times faster than a sparse incidence product and reproducible."""

    def __init__(self, ends: np.ndarray, order: np.ndarray | None, n_owned: int) -> None:
        self.order, self.n = order, n_owned
        grouped = ends if order is None else ends[order]
        counts = np.bincount(grouped, minlength=n_owned)
        self.rows = np.flatnonzero(counts)  # particles with at least one pair here
        self.starts = (np.cumsum(counts) - counts)[self.rows]

    def sum(self, values: np.ndarray) -> np.ndarray:
        """(n_owned, ...) sums of ``values`` (pairs, ...) over each particle's group."""
        out = np.zeros((self.n, *values.shape[1:]))
        if len(self.rows):
            v = values if self.order is None else np.take(values, self.order, axis=0)
            out[self.rows] = np.add.reduceat(v, self.starts, axis=0)
        return out


class PairList:
    """Pairs (i, j), i < j, i owned, within ``radius`` [m] at build time.

    Pairs of two ghosts are left out: their terms belong to other ranks.
    Sorted by (i, j) so that sums are reproducible.
    """

    def __init__(self, x: np.ndarray, n_owned: int, radius: float) -> None:
        self.radius = float(radius)
        self.n_owned = n_owned
        self.n_total = len(x)
        pairs = cKDTree(x).query_pairs(self.radius, output_type="ndarray").reshape(-1, 2)
        pairs = pairs[pairs[:, 0] < n_owned]  # query_pairs gives i < j
        _, self.j, order = row_major_order(pairs[:, 0], pairs[:, 1], (n_owned, self.n_total))
        self.i = np.ascontiguousarray(pairs[order, 0], dtype=np.intp)
        self.j_owned = self.j < n_owned
        jo = np.flatnonzero(self.j_owned)
        self._at_i = _Segments(self.i, None, n_owned)  # i is sorted already
        # The pairs grouped by j, in pair order within a group.
        self._at_j = _Segments(self.j, row_major_order(self.j[jo], jo, (n_owned, len(self.i)))[1], n_owned)

    def __len__(self) -> int:
        return len(self.i)

    def sum_at_i(self, values: np.ndarray) -> np.ndarray:
        """sum over the pairs of each owned particle a as end i of ``values`` (pairs, ...)."""
        return self._at_i.sum(values)

    def sum_at_j(self, values: np.ndarray) -> np.ndarray:
        """sum over the pairs of each owned particle a as end j of ``values`` (pairs, ...)."""
        return self._at_j.sum(values)

    def neighbour_sets(self) -> list[set[int]]:
        """Local neighbour index sets of each owned particle (for tests)."""
        sets: list[set[int]] = [set() for _ in range(self.n_owned)]
        for a, b in zip(self.i.tolist(), self.j.tolist()):
            sets[a].add(b)
            if b < self.n_owned:
                sets[b].add(a)
        return sets
