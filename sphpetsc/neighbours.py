"""Neighbour pairs over owned + ghost particles (scipy cKDTree), kept as a
Verlet list with a skin and rebuilt only when particles moved too far."""
from __future__ import annotations

import copy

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
        indptr, j, _ = row_major_order(pairs[:, 0], pairs[:, 1], (n_owned, self.n_total))
        i = np.repeat(np.arange(n_owned), np.diff(indptr))
        self._ones = np.ones(self.n_total)
        self._set_pairs(i, j, indptr)

    def _set_pairs(self, i: np.ndarray, j: np.ndarray, indptr: np.ndarray) -> None:
        self.i, self.j = i, j
        # The pairs as the pattern of an (owned, all) CSR matrix with row i,
        # column j, and of its transpose (CSC, the same arrays); pair_sum puts
        # each pair term in as their values (building a matrix per sum cost as
        # much as a sixth of the sum). 32-bit indices are scipy's own: no copies.
        indptr, cols, none = indptr.astype(np.int32), j.astype(np.int32), np.zeros(len(j))
        self._at_i = sp.csr_matrix((none, cols, indptr), shape=(self.n_owned, self.n_total))
        self._at_j = sp.csc_matrix((none, cols, indptr), shape=(self.n_total, self.n_owned))

    def subset(self, index: np.ndarray) -> PairList:
        """The pairs ``index`` (increasing) of this list, in the same order, so
        that sums over them equal sums over all pairs whose left-out terms are
        exact zeros, bitwise."""
        sub = copy.copy(self)
        sub._set_pairs(self.i[index], self.j[index], np.searchsorted(index, self._at_i.indptr))
        return sub

    @property
    def row_start(self) -> np.ndarray:
        """(n_owned + 1,) the first pair of each owned particle i (CSR row pointer)."""
        return self._at_i.indptr

    @property
    def j_owned(self) -> np.ndarray:
        """Which pairs have an owned end j (the PPE pattern's (j, i) entries;
        computed on demand: the per-step subsets never need it)."""
        return self.j < self.n_owned

    def __len__(self) -> int:
        return len(self.i)

    def pair_sum(self, t: np.ndarray, f: np.ndarray | None = None, sign_j: float = 1.0) -> np.ndarray:
        """(n_owned,) sums over the pairs of each owned particle of the pair
        term ``t`` (pairs,) times the other end's value of ``f`` (n_total,; 1
        if None): t f_j into i and ``sign_j`` t f_i into j (sign_j = -1 for a
        term odd in the pair). Two sparse products with ``t`` as the matrix
        values (compiled loops, no gathered copy of f per pair)."""
        if t.shape != (len(self.i),) or t.dtype != np.float64:
            raise ValueError(f"pair term of shape {t.shape} ({t.dtype}); expected ({len(self.i)},) float64")
        f = self._ones if f is None else f
        self._at_i.data = self._at_j.data = t
        at_j = self._at_j @ f[: self.n_owned]  # (n_total,): pair terms into end j, ghosts dropped below
        at_j = at_j[: self.n_owned]
        return self._at_i @ f + (at_j if sign_j == 1.0 else sign_j * at_j)

    def neighbour_sets(self) -> list[set[int]]:
        """Local neighbour index sets of each owned particle (for tests)."""
        sets: list[set[int]] = [set() for _ in range(self.n_owned)]
        for a, b in zip(self.i.tolist(), self.j.tolist()):
            sets[a].add(b)
            if b < self.n_owned:
                sets[b].add(a)
        return sets
