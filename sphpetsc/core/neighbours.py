"""Neighbour pairs over owned + ghost particles (scipy cKDTree), kept as a
Verlet list with a skin and rebuilt only when particles moved too far."""
from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from sphpetsc.core.particles import largest_norm, sum_of_squares


def take(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Rows ``index`` of ``a`` (np.take is several times faster than a[index] for 2-D a)."""
    return np.take(a, index, axis=0)


def dot(a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
    """sum_k a_k b_k of two vectors given by their components (per pair or
    per particle), summed in order: a_x b_x + a_y b_y (+ a_z b_z)."""
    out = a[0] * b[0]
    for ak, bk in zip(a[1:], b[1:]):
        out = out + ak * bk
    return out


def columns(a: np.ndarray) -> list[np.ndarray]:
    """The columns of a per-particle (n, k) array as contiguous 1-D arrays."""
    return [np.ascontiguousarray(a[:, c]) for c in range(a.shape[1])]


def excursion(x: np.ndarray, x_ref: np.ndarray, h: np.ndarray, h_ref: np.ndarray | float) -> float:
    """2 (largest displacement) + 2 (largest growth of h) [m] since positions
    ``x_ref`` and smoothing lengths ``h_ref`` (per particle, or the largest
    h of a list's search radius): how much closer than at the reference a
    pair can have come, relative to its kernel support h_a + h_b."""
    grown = float(np.max(h - h_ref, initial=0.0))  # >= 0: shrinking frees no room
    return 2.0 * largest_norm(x - x_ref) + 2.0 * grown


def overrun(x: np.ndarray, x_ref: np.ndarray, h: np.ndarray, h_ref: np.ndarray,
            allowance: np.ndarray, reach: np.ndarray | float = 0.0) -> float:
    """max_a (|x_a - x_ref_a| + max(h_a - h_ref_a, 0) + reach_a - allowance_a)
    [m] over the particles (-inf for none): at most 0 while no particle has
    moved (and grown) more than its own allowance since the positions
    ``x_ref`` and smoothing lengths ``h_ref``, with its ``reach`` (how much
    farther it goes before the list is used again) counted. A list that
    leaves a pair out only where |x_a - x_b| >= h_a + h_b + allowance_a +
    allowance_b at the reference then holds every pair within the support."""
    used = np.sqrt(sum_of_squares(x - x_ref)) + np.maximum(h - h_ref, 0.0) + reach - allowance
    return float(np.max(used, initial=-np.inf))


#: the share of the particles whose extents bound the one search radius of
#: :func:`close_pairs`; the few with larger extents (the fastest, with the
#: largest allowances) are searched around one by one
SEARCH_SHARE = 0.98


def close_pairs(x: np.ndarray, n_owned: int, radius: float, extent: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs (i, j), i < j, i < ``n_owned``, of the points ``x``
    closer than ``radius`` [m], or with per-point ``extent`` [m] closer than
    extent_i + extent_j: one search within twice the extent most points have
    (SEARCH_SHARE), then a search around each point of a larger extent, and
    the distance test of each pair found (their union is exact)."""
    if extent is None:
        pairs = cKDTree(x).query_pairs(radius, output_type="ndarray").reshape(-1, 2)
        pairs = np.compress(pairs[:, 0] < n_owned, pairs, axis=0)  # 3x a boolean index
        return pairs[:, 0], pairs[:, 1]
    tree = cKDTree(x, balanced_tree=False, compact_nodes=False)  # built faster; the test below is exact
    split = float(np.quantile(extent, SEARCH_SHARE)) if len(extent) else 0.0
    near = tree.query_pairs(2.0 * split, output_type="ndarray").reshape(-1, 2)
    wide = np.flatnonzero(extent > split)
    found = tree.query_ball_point(x[wide], extent[wide] + extent.max()) if len(wide) else []
    a = np.repeat(wide, [len(f) for f in found])
    b = np.concatenate([np.asarray(f, dtype=np.intp) for f in found]) if len(wide) else a
    # the pairs near holds already are left out; a pair of two wide points is found from both: once
    new = (sum_of_squares(x[a] - x[b]) >= (2.0 * split) ** 2) & ((extent[b] <= split) | (a < b))
    a, b = a[new], b[new]
    i, j = np.concatenate([near[:, 0], np.minimum(a, b)]), np.concatenate([near[:, 1], np.maximum(a, b)])
    if n_owned < len(x):
        owned = np.flatnonzero(i < n_owned)
        i, j = take(i, owned), take(j, owned)
    reach = take(extent, i) + take(extent, j)
    rc = [take(c, i) - take(c, j) for c in columns(x)]
    keep = np.flatnonzero(dot(rc, rc) < reach * reach)
    return take(i, keep), take(j, keep)


def row_major_order(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sort distinct entries (rows, cols) by row, then column: returns the CSR
    row pointer, the sorted columns and the permutation. A sparse conversion
    (a counting sort by row, then short per-row sorts) is faster than lexsort;
    with at most 2^16 columns (a rank's particles) the entries are first put
    in column order by a radix sort (numpy's stable sort of 16-bit keys), which
    the conversion keeps within each row, so no row needs a sort of its own."""
    if shape[1] <= 1 << 16:
        by_col = np.argsort(cols.astype(np.uint16), kind="stable")
        m = sp.csr_matrix((by_col, (np.take(rows, by_col), np.take(cols, by_col))), shape=shape)
    else:
        m = sp.coo_matrix((np.arange(len(rows)), (rows, cols)), shape=shape).tocsr()
    return m.indptr, m.indices.astype(np.intp), m.data


class PairList:
    """Pairs (i, j), i < j, i owned, within ``radius`` [m] at build time, or
    with per-particle ``extent`` [m] (n_total,) those closer than extent_i +
    extent_j (``radius`` then bounds twice the largest extent).

    Pairs of two ghosts are left out: their terms belong to other ranks.
    Sorted by (i, j) so that sums are reproducible.
    """

    def __init__(self, x: np.ndarray, n_owned: int, radius: float, extent: np.ndarray | None = None) -> None:
        self.radius = float(radius)
        self.n_owned = n_owned
        self.n_total = len(x)
        indptr, j, _ = row_major_order(*close_pairs(x, n_owned, self.radius, extent), (n_owned, self.n_total))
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

    def ends(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a_i, a_j) of every pair for a per-particle scalar ``a`` (n_total,)."""
        return take(a, self.i), take(a, self.j)

    def sum_ends(self, a: np.ndarray) -> np.ndarray:
        """a_i + a_j of every pair for a per-particle scalar ``a`` (n_total,)."""
        return take(a, self.i) + take(a, self.j)

    def differences(self, u: np.ndarray) -> list[np.ndarray]:
        """Components of u_a - u_b for a per-particle vector field u (n_total, k)."""
        return [take(c, self.i) - take(c, self.j) for c in columns(u)]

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


class SupportCut:
    """The pairs of a Verlet list that can lie within the kernel support,
    |r_ab| < h_a + h_b = 2 h_ab (E13), plus a margin [m]: a second, tighter
    Verlet level. The list is cut with ``reserve`` [m] beyond the margin
    asked for and the cut is kept while no pair left out can have come
    within the support plus a later call's margin (:func:`excursion` +
    margin <= the cut's width). With a per-particle ``room`` [m] (n_total,;
    set before a call, e.g. from each particle's speed) the width is each
    particle's own, w_a = margin / 2 + max(reserve / 2, room_a): a pair is
    left out where |r_ab| >= h_a + h_b + w_a + w_b, and the cut is kept while
    no particle moved more than its own width allows (:func:`overrun`), so a
    slow particle's neighbourhood is not widened for a fast one's. E9's
    gradient vanishes beyond the support, so the pairs left out add exact
    zeros to every SPH sum at positions moved by less than the margin: sums
    over the cut are bitwise those over the whole list. No communication:
    ghosts are local copies."""

    def __init__(self, pairs: PairList, reserve: float = 0.0) -> None:
        if not reserve >= 0.0:
            raise ValueError(f"the cut's reserve must be >= 0 (got {reserve!r})")
        self.pairs, self.reserve = pairs, float(reserve)
        self.room: np.ndarray | None = None  # per particle [m] (None: one width for all)
        self.cut: PairList | None = None  # none yet: the first call cuts
        self.index = np.zeros(0, dtype=np.intp)
        self.x_ref, self.h_ref, self.width = None, np.zeros(0), 0.0  # of the last cut (width per particle with room)
        self.cuts = 0  # how often the list was cut (the rest of the calls reused a cut)

    def within(self, x: np.ndarray, h: np.ndarray, margin: float
               ) -> tuple[PairList, np.ndarray, list[np.ndarray] | None]:
        """The pairs that can be closer than h_a + h_b + ``margin`` at positions
        ``x`` [m] with smoothing lengths ``h`` [m] (all local particles, ghosts
        included), in the list's order; their index in the list; and, when the
        list was cut in this call, h_a + h_b and the dim components of x_a - x_b [m]
        on them (else None: compute them on the cut)."""
        if self.room is not None:
            return self._within_own_widths(x, h, margin)
        if self.cut is not None and excursion(x, self.x_ref, h, self.h_ref) + margin <= self.width:
            return self.cut, self.index, None
        self.width = margin + self.reserve
        hsum = self.pairs.sum_ends(h)
        rc = self.pairs.differences(x)
        reach = hsum + self.width
        # The squares compare as the distances do, or keep a pair more (a superset).
        index = np.flatnonzero(dot(rc, rc) < reach * reach)
        return self._cut(index, x, h), index, [take(a, index) for a in (hsum, *rc)]

    def _within_own_widths(self, x: np.ndarray, h: np.ndarray, margin: float
                           ) -> tuple[PairList, np.ndarray, list[np.ndarray] | None]:
        """:meth:`within` with each particle's own width (``room``)."""
        if self.cut is not None and np.shape(self.width) == h.shape and \
                overrun(x, self.x_ref, h, self.h_ref, self.width, 0.5 * margin) <= 0.0:
            return self.cut, self.index, None
        self.width = 0.5 * margin + np.maximum(0.5 * self.reserve, self.room)
        rc = self.pairs.differences(x)
        reach = self.pairs.sum_ends(h + self.width)
        index = np.flatnonzero(dot(rc, rc) < reach * reach)
        cut = self._cut(index, x, h)
        return cut, index, [cut.sum_ends(h), *(take(a, index) for a in rc)]

    def _cut(self, index: np.ndarray, x: np.ndarray, h: np.ndarray) -> PairList:
        """The pairs ``index`` of the list kept as the cut made at ``x``, ``h``."""
        self.index = index
        self.cut = self.pairs.subset(index)
        self.x_ref, self.h_ref = x.copy(), h.copy()
        self.cuts += 1
        return self.cut
