"""SPH sums over a pair list, vectorised (no Python loop over particles or pairs).

Each pair term is computed once and summed to both ends (antisymmetric terms
with opposite signs) by the pair list's sparse products
(:meth:`PairList.pair_sum`), so symmetric forms conserve momentum to
round-off. Per-pair quantities are contiguous 1-D arrays, one per vector or
tensor component: numpy broadcasts over a short trailing axis (a (pairs, 2)
array times a (pairs, 1) column) several times slower than it multiplies two
1-D arrays; a vector is a list of dim components (``PairGeometry.rc``,
``gc``), so every sum runs the same code in 2D and 3D. Results are valid
for owned particles only.
"""
from __future__ import annotations

import copy
from functools import cached_property, reduce

import numpy as np

from sphpetsc.core import kernel
from sphpetsc.core.geometry import mode_of_stress
from sphpetsc.core.neighbours import PairList, SupportCut, columns, dot


def magnitude(components: list[np.ndarray]) -> np.ndarray:
    """The Euclidean norm of a vector given by its components (hypot over
    them: |c| for one component, hypot(c_x, c_y) for two)."""
    return reduce(np.hypot, components, 0.0)


class PairGeometry:
    """Kernel quantities of the pairs at positions ``x`` with smoothing
    lengths ``h`` (h_ab = (h_a + h_b) / 2, E13): r_ab = x_a - x_b [m] as
    its dim components ``rc``, |r_ab| and grad_a W_ab (E9) as ``gc`` of the
    kernel ``smoothing`` (:data:`kernel.KERNELS`; the cubic spline, E7, by default).

    With a ``margin`` [m], only the pairs that can be closer than the kernel
    support 2 h_ab plus the margin (:class:`SupportCut`; ``cut``: the
    support cut of ``pairs`` that earlier steps used, reused while it
    holds): every pair left out contributes an exact zero to every sum at
    these positions, and at positions moved by less than the margin per
    pair (:meth:`moved`), so sums over the subset are bitwise those over
    all pairs; a quarter of a Verlet list lies in its skin. ``full_index``
    then maps the subset's pairs into the full list."""

    def __init__(self, pairs: PairList, x: np.ndarray, h: np.ndarray, dim: int = 2,
                 margin: float | None = None, cut: SupportCut | None = None,
                 smoothing: kernel.Kernel = kernel.CUBIC_SPLINE) -> None:
        self.dim = dim
        self.kernel = smoothing
        self.full_index: np.ndarray | None = None
        fresh = None
        if margin is not None:  # the cut before the kernel gradient, which the skin does not need
            if cut is None:
                cut = SupportCut(pairs)
            elif cut.pairs is not pairs:
                raise ValueError("the support cut belongs to another pair list")
            pairs, self.full_index, fresh = cut.within(x, h, margin)
        self.pairs, self.i, self.j = pairs, pairs.i, pairs.j
        self._kept: tuple | None = None  # the last differences: (the field, a copy of it, its differences)
        hsum, *rc = fresh or [self.sum_ends(h), *pairs.differences(x)]
        self.hij = 0.5 * hsum
        self.n = pairs.n_owned
        self.scale = smoothing.grad_scale(self.hij, dim)  # shared with the moved geometry (same h_ab)
        self._place(rc)

    def _place(self, rc: list[np.ndarray]) -> None:
        self.__dict__.pop("rdotg", None)  # of the positions before (a moved copy)
        self.rc = rc
        self.r = np.sqrt(dot(rc, rc))
        f = self.kernel.grad_factor(self.r, self.hij, self.dim, self.scale)
        self.gc = [c * f for c in rc]  # E9: grad_a W_ab

    def moved(self, du: list[np.ndarray], dt: float) -> PairGeometry:
        """The geometry after every particle moved by dt u [m] (u [m/s]), the
        smoothing lengths unchanged; ``du`` = :meth:`differences` of u."""
        g = copy.copy(self)  # shares the pairs and h_ab
        g._place([c + dt * d for c, d in zip(self.rc, du)])
        return g

    def within(self, group: np.ndarray) -> PairGeometry:
        """The same pairs with grad_a W_ab zero where the ends' ``group``
        (n,) differs (another body): every sum over this geometry runs over
        one body's pairs, as if the other bodies were not there."""
        g = copy.copy(self)
        g.__dict__.pop("rdotg", None)
        a, b = self.pairs.ends(group)
        g.gc = [np.where(a == b, c, 0.0) for c in self.gc]
        return g

    @property
    def gradw(self) -> np.ndarray:
        """grad_a W_ab as a (pairs, dim) array."""
        return np.stack(self.gc, axis=1)

    @property
    def rij(self) -> np.ndarray:
        """r_ab as a (pairs, dim) array."""
        return np.stack(self.rc, axis=1)

    def ends(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a_i, a_j) of every pair for a per-particle scalar ``a`` (n,)."""
        return self.pairs.ends(a)

    def sum_ends(self, a: np.ndarray) -> np.ndarray:
        """a_i + a_j of every pair for a per-particle scalar ``a`` (n,)."""
        return self.pairs.sum_ends(a)

    @cached_property
    def rdotg(self) -> np.ndarray:
        """r_ab . grad_a W_ab [1/m^dim] (the free-surface test and the E12
        weights of a step both use it)."""
        return self.dot_grad(self.rc)

    def dot_grad(self, v: list[np.ndarray]) -> np.ndarray:
        """v_ab . grad_a W_ab for the per-pair components ``v`` of a vector."""
        return dot(v, self.gc)

    def differences(self, u: np.ndarray) -> list[np.ndarray]:
        """Components of u_a - u_b for a per-particle vector field u (n, k),
        read-only: those of the last call again when ``u`` is the same array
        with the same values (the stress step's velocity gradient and the
        explicit step's pair forces both take the differences of u)."""
        kept = self._kept
        if kept is not None and kept[0] is u and np.array_equal(kept[1], u):
            return kept[2]
        d = self.pairs.differences(u)
        for c in d:
            c.flags.writeable = False
        self._kept = (u, u.copy(), d)
        return d

    def weighted_sum(self, t: np.ndarray, w: np.ndarray | None = None,
                     sign_j: float = 1.0) -> np.ndarray:
        """(n_owned,) sum_b of the pair term ``t`` weighted by the other end's
        value of the per-particle ``w`` (1 if None): t w_j summed into i and
        sign_j t w_i into j (1 for a term even in the pair, -1 for an odd one)."""
        return self.pairs.pair_sum(t, w, sign_j)


def _difference_gradient(g: PairGeometry, du: list[np.ndarray], vol: np.ndarray) -> np.ndarray:
    """-sum_b V_b du_ab^i d_j W_ab (n_owned, k, dim) for the pair differences
    ``du`` = (du^1, ..., du^k) of a field's k components; V = m / rho [m^dim]."""
    # grad_b W_ba = -grad_a W_ab and u_b - u_a = -(u_a - u_b): the same sign at b.
    ngrad = [-c for c in g.gc]  # du (-g) = -(du g) exactly: dim negations instead of k dim
    cols = [g.weighted_sum(d * gk, vol) for d in du for gk in ngrad]
    return np.stack(cols, axis=1).reshape(g.n, len(du), g.dim)


# The correction is applied where det M >= this in 2D, and in dim dimensions
# where det M >= CORRECTION_MIN_DET^(dim/2) (the same geometric mean of M's
# eigenvalues, sqrt(0.02) = 0.14). In the bulk M = I (det 1); det M is about
# 1/2 in a flat surface's outer layer, 1/4 on a disk's rim and 0.12 in a
# lattice's square corner (0.08 with positions jittered by 0.2 dx,
# tests/test_operators.py); 0.014 in a cubic lattice's corner (0.0074 jittered
# by 0.2 dx; the 3D bound 0.0028, tests/test_three_d.py). Below it (debris of
# a few particles, particles on a line) M is nearly singular and the
# difference form is kept.
CORRECTION_MIN_DET = 0.02


def moment_matrix(g: PairGeometry, vol: np.ndarray) -> np.ndarray:
    """M^{kj}_a = -sum_b V_b r_ab^k d_j W_ab (n_owned, dim, dim), the
    difference-form gradient of the position: I with a full support, its
    trace the position divergence; about diag(1, 1/2) in a flat surface's
    outer layer, the small eigenvalue along the surface normal."""
    return _difference_gradient(g, g.rc, vol)


def surface_normal(g: PairGeometry, vol: np.ndarray, moment: np.ndarray | None = None) -> np.ndarray:
    """(n_owned, dim) unit vectors along the eigenvector of the smallest
    eigenvalue of sym(M) (:func:`moment_matrix`, or ``moment`` when already
    at hand): the direction in which the kernel support is cut, a free
    surface's normal (of either sign). A close pair hardly changes M (its
    r_ab (x) grad W_ab -> 0), so it does not turn the normal as it turns grad C."""
    m = moment_matrix(g, vol) if moment is None else moment
    return np.linalg.eigh(0.5 * (m + np.swapaxes(m, 1, 2)))[1][:, :, 0]


def gradient_correction(g: PairGeometry, vol: np.ndarray) -> np.ndarray:
    """The kernel-gradient correction (Randles & Libersky 1996; Bonet & Lok
    1999) of the difference form, (n_owned, dim, dim): M^-1 for the moment matrix
    (:func:`moment_matrix`), so that (grad u) M^-1 is exact for every linear
    u; the identity where det M < CORRECTION_MIN_DET (in 3D its 3/2 power)."""
    m = moment_matrix(g, vol)
    inv = np.broadcast_to(np.eye(g.dim), m.shape).copy()
    if g.dim == 2:  # the adjugate over the determinant (cheaper than numpy's LU for 2 x 2)
        a, b, c, d = m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1]
        det = a * d - b * c
        ok = det >= CORRECTION_MIN_DET
        inv[ok] = np.stack([d[ok], -b[ok], -c[ok], a[ok]], axis=1).reshape(-1, 2, 2) / det[ok, None, None]
    else:
        ok = np.linalg.det(m) >= CORRECTION_MIN_DET ** (0.5 * g.dim)
        inv[ok] = np.linalg.inv(m[ok])
    return inv


def field_gradient(g: PairGeometry, a: np.ndarray, vol: np.ndarray,
                   correction: np.ndarray | None = None) -> np.ndarray:
    """Difference form (d_j a^i)_a = -sum_b V_b (a_a - a_b)^i d_j W_ab of a
    field's k components a (n, k), (n_owned, k, dim); V = m / rho [m^dim]. Zero
    for a uniform field; times ``correction`` (:func:`gradient_correction`,
    (n_owned, dim, dim)) exact for a linear field at every particle whose
    neighbours span the space (surfaces and corners too)."""
    grad = _difference_gradient(g, g.differences(a), vol)
    return grad if correction is None else grad @ correction[: g.n]


def velocity_gradient(g: PairGeometry, u: np.ndarray, vol: np.ndarray,
                      correction: np.ndarray | None = None) -> np.ndarray:
    """(du^i/dx^j)_a [1/s] (n_owned, dim, dim) of the velocity u [m/s] (n, dim):
    :func:`field_gradient`, the difference form of step 2 (docs/METHOD.md)."""
    return field_gradient(g, u, vol, correction)


def continuity(g: PairGeometry, u: np.ndarray, rho: np.ndarray, vol: np.ndarray,
               du: list[np.ndarray] | None = None) -> np.ndarray:
    """E14: (drho/dt)_a = rho_a sum_b V_b (u_a - u_b) . grad_a W_ab [kg/m^3/s];
    ``du`` the pair differences of u (``g.differences(u)``) when already at hand."""
    return rho[: g.n] * g.weighted_sum(g.dot_grad(du or g.differences(u)), vol)


def position_divergence(g: PairGeometry, vol: np.ndarray) -> np.ndarray:
    """div r = -sum_b V_b r_ab . grad_a W_ab: ``dim`` with full kernel support,
    smaller near a free surface (the free-surface criterion)."""
    return g.weighted_sum(-g.rdotg, vol)


def sparse_support(divr: np.ndarray, dim: int) -> np.ndarray:
    """The particles with less than half a full neighbourhood, div r < dim / 2
    (``divr``: :func:`position_divergence`; corners, debris, a jet's tip)."""
    return divr < 0.5 * dim


def kernel_sum(g: PairGeometry, vol: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Gamma_a = sum_b V_b W_ab + V_a W_aa [-] (n_owned,), the self term with
    h_a: about 1 with a full kernel support (1.003 on a square lattice at
    h = 1.5 dx with the cubic spline), short of 1 where the support is cut by
    a free surface (0.73 on a flat surface layer, 0.975 beneath), and above 1
    where the particles crowd closer than their volumes (a close pair)."""
    n = g.n
    w = g.kernel.w(g.r, g.hij, g.dim)
    return g.weighted_sum(w, vol) + vol[:n] * g.kernel.w(np.zeros(n), h[:n], g.dim)


def concentration_gradient(g: PairGeometry, vol: np.ndarray, pair_weight: np.ndarray | None = None) -> np.ndarray:
    """grad C_a = sum_b V_b grad_a W_ab [1/m] (n_owned, dim) of the particle
    concentration C = sum_b V_b W_ab: zero on a regular lattice, pointing
    into the body at a free surface (minus the outward normal there); each
    pair's term times ``pair_weight`` (per pair, even in the pair) if given."""
    if pair_weight is None:
        return antisymmetric_sum(g, g.gc, vol)
    return antisymmetric_sum(g, [pair_weight * c for c in g.gc], vol)


def closeness(g: PairGeometry, spacing: float, n: int = 1) -> np.ndarray:
    """f_ab^n per pair, f_ab = W(r_ab, h_ab) / W(``spacing``, h_ab): 1 at the
    lattice's spacing [m], larger for closer pairs (E31, the shifting's
    repulsion). The power ``n`` >= 1 by squarings and products: numpy's
    f ** 4 calls pow per element, several times the cost of f^2 f^2."""
    f = g.kernel.shape(g.r / g.hij) / g.kernel.shape(spacing / g.hij)  # W's kappa / h_ab^dim cancels
    out = None
    while n:
        if n & 1:
            out = f if out is None else out * f
        n >>= 1
        if n:
            f = f * f
    return out


def symmetric_pair_terms(g: PairGeometry, a: np.ndarray, rho: np.ndarray,
                         pair_weight: np.ndarray | None = None) -> list[np.ndarray]:
    """The pair vector t_ab = (A_a/rho_a^2 + A_b/rho_b^2) . grad_a W_ab (odd in
    the pair) as its dim components, for a scalar A (n,) or a symmetric
    tensor in a geometry mode's Voigt layout (n, n_stress; plane strain
    (xx, yy, xy), 3D (xx, yy, zz, xy, yz, zx)) contracted over its second
    index (E17); times ``pair_weight`` (per pair) if given (E31's f_ab^n)."""
    rho2 = rho * rho
    comps = [a] if a.ndim == 1 else columns(a)
    qs = [g.sum_ends(c / rho2) for c in comps]  # A_a/rho_a^2 + A_b/rho_b^2 per component
    if a.ndim == 1:
        t = qs[0] if pair_weight is None else qs[0] * pair_weight
        return [t * c for c in g.gc]
    index = mode_of_stress(a).voigt_index
    t = [dot([qs[k] for k in row], g.gc) for row in index]
    # the weight on the dim components, not on the n_stress ones (6 in 3D)
    return t if pair_weight is None else [c * pair_weight for c in t]


def symmetric_sum(g: PairGeometry, a: np.ndarray, rho: np.ndarray, m: np.ndarray,
                  pair_weight: np.ndarray | None = None) -> np.ndarray:
    """sum_b m_b (A_a/rho_a^2 + A_b/rho_b^2) . grad_a W_ab -> (n_owned, dim)
    (:func:`symmetric_pair_terms`)."""
    return antisymmetric_sum(g, symmetric_pair_terms(g, a, rho, pair_weight), m)


def antisymmetric_sum(g: PairGeometry, t: list[np.ndarray], m: np.ndarray) -> np.ndarray:
    """sum_b m_b t_ab for a pair vector t_ab odd in the pair (grad_b W_ba =
    -grad_a W_ab), given by its components ``t``, as (n_owned, dim): equal
    and opposite pair terms m_a m_b t_ab."""
    return np.stack([g.weighted_sum(c, m, -1.0) for c in t], axis=1)


def gradient(g: PairGeometry, a: np.ndarray, rho: np.ndarray, m: np.ndarray) -> np.ndarray:
    """E10: (grad A)_a = rho_a sum_b m_b (A_a/rho_a^2 + A_b/rho_b^2) grad_a W_ab."""
    return rho[: g.n, None] * symmetric_sum(g, a, rho, m)


def divergence(g: PairGeometry, u: np.ndarray, rho: np.ndarray, m: np.ndarray) -> np.ndarray:
    """E11: (div u)_a = rho_a sum_b m_b (u_a/rho_a^2 + u_b/rho_b^2) . grad_a W_ab."""
    rho2 = rho * rho
    q = [g.sum_ends(c / rho2) for c in columns(u)]
    return rho[: g.n] * g.weighted_sum(g.dot_grad(q), m, -1.0)


def stress_pair_terms(g: PairGeometry, s: np.ndarray, rho: np.ndarray,
                      correction: np.ndarray | None = None) -> list[np.ndarray]:
    """E17's pair vector (its dim components) of the deviatoric stress S (n,
    n_stress), odd in the pair: :func:`symmetric_pair_terms`, or with
    ``correction`` (n, dim, dim), the kernel-gradient correction C of every
    particle (ghosts included), (S_a C_a^T / rho_a^2 + S_b C_b^T / rho_b^2) grad_a W_ab."""
    if correction is None:
        return symmetric_pair_terms(g, s, rho)
    rho2 = rho * rho
    comps = [c / rho2 for c in columns(s)]
    index, c, dims = mode_of_stress(s).voigt_index, correction, range(g.dim)
    # Q = S C^T / rho^2 per particle: Q_ik = sum_j S_ij C_kj, summed to the pair's ends
    q = [[g.sum_ends(np.ascontiguousarray(dot([comps[index[i][j]] for j in dims], [c[:, k, j] for j in dims])))
          for k in dims] for i in dims]
    return [dot(row, g.gc) for row in q]


def stress_divergence(g: PairGeometry, s: np.ndarray, rho: np.ndarray, m: np.ndarray,
                      correction: np.ndarray | None = None) -> np.ndarray:
    """E17: T_a = (1/rho div S)_a [m/s^2] from the deviatoric stress S (n, n_stress):
    sum_b m_b t_ab with the pair vectors of :func:`stress_pair_terms`.

    With ``correction`` the pair vector is the partner of the corrected
    difference form (the work the stress does on the particles is the
    stress power sum_a V_a S_a : (grad u)_a the stress rate sees, to the
    same order as E17's with the uncorrected one). Equal and opposite pair
    terms either way (momentum to round-off)."""
    return antisymmetric_sum(g, stress_pair_terms(g, s, rho, correction), m)


#: the exponent n of E31's f_ab^n (Gray, Monaghan & Swift 2001)
ARTIFICIAL_STRESS_EXPONENT = 4


def artificial_stress_acceleration(g: PairGeometry, a: np.ndarray, rho: np.ndarray, m: np.ndarray,
                                   spacing: float) -> np.ndarray:
    """E31: sum_b m_b f_ab^n (A_a/rho_a^2 + A_b/rho_b^2) . grad_a W_ab [m/s^2]
    (n_owned, dim) for the artificial stresses A (stress.artificial_stress, (n, n_stress)
    [Pa]), f_ab = W(r_ab, h_ab) / W(``spacing``, h_ab) with the initial
    particle spacing [m] and n = ARTIFICIAL_STRESS_EXPONENT: a repulsion of
    particles under tension that grows as they close in (f_ab = 1 at the
    lattice's spacing, 5.8 at half of it with the cubic spline at h = 1.5 dx),
    with equal and opposite pair terms."""
    return symmetric_sum(g, a, rho, m, closeness(g, spacing, ARTIFICIAL_STRESS_EXPONENT))


PRESSURE_GRADIENTS = ("consistent", "symmetric")


def pressure_velocity(g: PairGeometry, p: np.ndarray, rho: np.ndarray, m: np.ndarray,
                      dt: float, form: str = "consistent", *, rho_sum: np.ndarray | None = None,
                      p_ends: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The projection's velocity correction u^_a [m/s] (E21) from the pressure P [Pa].

    ``form="symmetric"``: E21 as written, -dt sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab.
    ``form="consistent"``: -dt sum_b m_b 4 (P_a + P_b) / (rho_a + rho_b)^2 grad_a W_ab,
    the pair density average of the PPE's E12 weights. The two agree when
    rho_a = rho_b; across a density jump E21's pair coefficient is
    (1/rho_a^2 + 1/rho_b^2) (rho_a + rho_b)^2 / 8 times the one the PPE solved
    with (2.07 at steel/aluminium), which over-corrects colliding particles
    and creates kinetic energy (docs/METHOD.md). Both conserve momentum.
    ``rho_sum`` (rho_a + rho_b, ``g.sum_ends(rho)``) and ``p_ends``
    (``g.ends(p)``) when already at hand (the E12 weights and the density
    update gather the same).
    """
    if form == "symmetric":
        return -dt * symmetric_sum(g, p, rho, m)
    if form != "consistent":
        raise ValueError(f"pressure gradient form must be one of {PRESSURE_GRADIENTS} (got {form!r})")
    rs = g.sum_ends(rho) if rho_sum is None else rho_sum
    pi, pj = g.ends(p) if p_ends is None else p_ends
    t = (-4.0 * dt) * (pi + pj) / (rs * rs)
    return antisymmetric_sum(g, [t * c for c in g.gc], m)


def laplacian_weights(g: PairGeometry, m: np.ndarray, rho: np.ndarray, *,
                      rho_sum: np.ndarray | None = None) -> np.ndarray:
    """Symmetric pair weights w_ab = -8 m_a m_b (r_ab . grad_a W_ab) /
    ((rho_a + rho_b)^2 (r_ab^2 + eta^2)) >= 0, eta = 0.1 h_ab (E12);
    ``rho_sum`` = rho_a + rho_b (``g.sum_ends(rho)``) when already at hand.

    E12 row a is sum_b c_ab (A_a - A_b) with c_ab = -w_ab / m_a.
    """
    eta2 = 0.01 * g.hij * g.hij
    rs = g.sum_ends(rho) if rho_sum is None else rho_sum
    mi, mj = g.ends(m)
    return -8.0 * mi * mj * g.rdotg / (rs * rs * (g.r * g.r + eta2))


def laplacian(g: PairGeometry, a: np.ndarray, m: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """E12: div((1/rho) grad A)_a = sum_b 8 m_b A_ab (r_ab . grad W) /
    ((rho_a + rho_b)^2 (r_ab^2 + eta^2)) [units of A / (kg/m^3 m^2)]."""
    return weighted_laplacian(g, laplacian_weights(g, m, rho), a, m)


def weighted_laplacian(g: PairGeometry, w: np.ndarray, a: np.ndarray, m: np.ndarray, *,
                       a_ends: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """E12 from precomputed weights: -sum_b w_ab (A_a - A_b) / m_a;
    ``a_ends`` = ``g.ends(a)`` when already at hand."""
    ai, aj = g.ends(a) if a_ends is None else a_ends
    return -g.weighted_sum(w * (ai - aj), None, -1.0) / m[: g.n]
