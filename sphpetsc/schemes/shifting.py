"""Particle shifting: the Fickian form of Lind et al. (2012), for a solid.

After each step every particle not on a free surface moves down the gradient
of the particle concentration C_a = sum_b V_b W_ab,

    dr_a = -D_a grad C_a,   grad C_a = sum_b V_b grad_a W_ab (operators.concentration_gradient),
    D_a  = A h_a c_s dt,

so particles drift from where they crowd to where they are sparse, and a
pair closer than its neighbours is pushed apart. ``A`` is
``numerics.shifting`` (0: off). The diffusivity scales with the shear-wave
speed c_s = sqrt(mu / rho0) and the step, so the shift per unit time does not
depend on dt, and not with the particle speed (Lind's D = A h |u| dt), which
would shift a translating body; A c_s dt / h <= 1/2 keeps the explicit
diffusion stable. Each shift is capped at ``MAX_SHIFT_OVER_H`` h_a. Free-surface
particles (the Dirichlet rows of the PPE) are not shifted: their concentration
gradient is the surface's normal, and shifting along it would spread the body.
The delta-plus form (``numerics.shifting_form``; Sun et al. 2017) weights
each pair's term by 1 + R (W_ab / W(dx))^n, R = 0.2, n = 4, and shifts the
free-surface particles along the surface only.

The fields a particle carries (u, S, eps_p, w_p, rho) move with it
(``numerics.shift_carry``): "taylor" to first order, f(x + dr) = f(x) +
dr . grad f with the corrected difference-form gradient
(operators.field_gradient), exact for linear fields; mass stays exact,
momentum and energy change by sum_a m_a dr_a . grad u_a. "conservative"
makes each pair's two Taylor terms one exchange, equal and opposite, so
that sum_a m_a f_a stays for every carried field (momentum to round-off),
at the price of first-order accuracy: a pair pushed apart carries its
Taylor term, a shift uniform over a lattice's neighbourhood nothing
(docs/METHOD.md, 6.4).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from sphpetsc.core import operators as op
from sphpetsc.errors import fail
from sphpetsc.settings import Setting, declare

#: the largest shift of a step, in units of the particle's smoothing length
MAX_SHIFT_OVER_H = 0.05

#: the fields moved with a shifted particle (its first-order Taylor expansion)
SHIFTED_FIELDS = ("u", "S", "eps_p", "w_p", "rho")


#: the values of ``numerics.shifting_form`` (the first is the default)
FORMS = ("fickian", "delta_plus")
#: the values of ``numerics.shift_carry`` (the first is the default)
CARRIES = ("taylor", "conservative")
#: the delta-plus form's repulsion R and exponent n (Sun et al. 2017)
REPULSION, REPULSION_EXPONENT = 0.2, 4

declare(
    "numerics",
    Setting("shifting", "float", "particle shifting's coefficient A (0: none; 1 shifts by h c_s dt grad C per "
            "step)", default=0.0, low=0.0, high=10.0, used_by=("projection",), example="1", group="method"),
    Setting("shifting_form", "choice", "the shifting law: 'fickian' frees the surface from shifting, "
            "'delta_plus' repels close pairs and shifts the surface along it", default="fickian", choices=FORMS,
            used_by=("projection",), group="method"),
    Setting("shift_carry", "choice", "how a shift carries the fields: 'taylor' to first order, 'conservative' "
            "by equal and opposite pair exchanges (momentum kept)", default="taylor", choices=CARRIES,
            used_by=("projection",), group="method"),
)


def check_stable_shifting(numerics, materials) -> None:
    """CaseError unless shifting's explicit diffusion is stable at the largest
    fixed step: A c_s dt / h0 <= 1/2 with the shear-wave speed
    c_s = sqrt(mu / rho0) of every material (``materials``: the bodies')."""
    if not numerics.shifting > 0:
        return
    dt = max([numerics.dt, *(dtk for _, dtk in numerics.dt_from)])
    if numerics.adaptive_dt and numerics.dt_max > 0:
        dt = numerics.dt_max
    for mat in materials:
        number = numerics.shifting * math.sqrt(mat.mu / mat.rho0) * dt / numerics.h0
        if number > 0.5:
            raise fail("numerics.shifting", f"A c_s dt / h0 = {number:.3g} for materials.{mat.name} at dt = "
                                            f"{dt:g} s exceeds 1/2 (unstable shifting); decrease "
                                            f"numerics.shifting to {0.5 * numerics.shifting / number:.3g} or less")


def shift_vectors(g: op.PairGeometry, vol: np.ndarray, h: np.ndarray, diffusivity: np.ndarray,
                  surface: np.ndarray, form: str = "fickian", spacing: float = 0.0) -> np.ndarray:
    """dr_a = -D_a grad C_a [m] (n_owned, 2) for the diffusivities ``diffusivity``
    [m^2] of the owned particles, capped at MAX_SHIFT_OVER_H h_a. ``form``
    "fickian": zero on the ``surface`` particles. "delta_plus" (Sun et al.
    2017): each pair's term of grad C times 1 + R f_ab^n (operators.closeness
    with the lattice ``spacing`` [m]), which pushes close pairs apart much
    harder than their neighbours, and on the surface particles only the
    part along the surface (the normal of operators.surface_normal removed);
    none on particles with less than half a full neighbourhood (div r <
    dim / 2: debris, a jet's tip): the normal and div r are the eigenvector
    and the trace of operators.moment_matrix."""
    weight = None
    if form == "delta_plus":
        weight = 1.0 + REPULSION * op.closeness(g, spacing, REPULSION_EXPONENT)
    dr = capped(-diffusivity[:, None] * op.concentration_gradient(g, vol, weight), h)
    if form == "delta_plus":
        m = op.moment_matrix(g, vol)
        normal = op.surface_normal(g, vol, m)[surface]
        dr[surface] -= np.sum(dr[surface] * normal, axis=1)[:, None] * normal
        # Debris and a jet's tip (less than half a full neighbourhood) stay: their
        # grad C points back into the cluster, the shift along it would carry the
        # fields beyond the particles they are interpolated from.
        dr[op.sparse_support(np.trace(m, axis1=1, axis2=2), g.dim)] = 0.0  # div r = tr M
    else:
        dr[surface] = 0.0
    return dr


def capped(dr: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The shifts ``dr`` [m] (n, 2) of particles of smoothing length ``h``
    [m] (n or more), each cut to at most MAX_SHIFT_OVER_H h_a (in place)."""
    size = op.magnitude(list(dr.T))
    cap = MAX_SHIFT_OVER_H * h[: len(dr)]
    over = size > cap
    dr[over] *= (cap[over] / size[over])[:, None]
    return dr


def taylor_carry(g: op.PairGeometry, vol: np.ndarray, dr: np.ndarray,
                 correction: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The increment df_a = dr_a . grad f_a of a field's k components (n, k)
    -> (n_owned, k) for the shifts ``dr`` [m] (n_owned, 2), with the corrected
    difference-form gradient (``correction``: operators.gradient_correction)."""
    return lambda f: np.einsum("akj,aj->ak", op.field_gradient(g, f, vol, correction), dr)


def conservative_carry(g: op.PairGeometry, vol: np.ndarray, m: np.ndarray,
                       s: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The increment of a field's k components (n, k) -> (n_owned, k) by
    each pair's exchange, for the corrected shifts s_a = C_a dr_a [m] of
    every particle (n, 2; ghosts current) and the masses ``m`` [kg]:

        m_a df_a = -c_ab (f_a - f_b) = -m_b df_b,
        c_ab = (m_a k_ab + m_b k_ba) / 2 = (m_a V_b s_a - m_b V_a s_b) . grad_a W_ab / 2,

    with the Taylor coefficients k_ab = V_b grad_a W_ab . s_a of
    :func:`taylor_carry` (f_a - sum_b k_ab (f_a - f_b) = f_a + dr_a . grad f_a):
    sum_a m_a f_a is unchanged, and the pair term of two particles shifted
    equal and opposite is their Taylor term; not exact for linear fields."""
    (m_i, m_j), (v_i, v_j) = g.ends(m), g.ends(vol)
    s_i, s_j = zip(*(g.ends(c) for c in s.T))
    exchange = 0.5 * (m_i * v_j * g.dot_grad(list(s_i)) - m_j * v_i * g.dot_grad(list(s_j)))
    return lambda f: -np.stack([g.weighted_sum(exchange * d, None, -1.0)
                                for d in g.differences(f)], axis=1) / m[: g.n, None]


def shifted_fields(fields: dict[str, np.ndarray], increment: Callable[[np.ndarray], np.ndarray],
                   n: int) -> dict[str, np.ndarray]:
    """The ``n`` owned particles' ``fields`` (ghosts current) plus their
    ``increment`` (:func:`taylor_carry` or :func:`conservative_carry`)."""
    out = {}
    for name, f in fields.items():
        column = f.reshape(len(f), -1)
        out[name] = (column[:n] + increment(column)).reshape(f[:n].shape)
    return out
