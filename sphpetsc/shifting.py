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

The fields a particle carries are moved with it to first order,
f(x + dr) = f(x) + dr . grad f, with the corrected difference-form gradient
(operators.field_gradient): u, S, eps_p and rho. Mass stays exact; momentum
and energy change by the shift's interpolation error (docs/METHOD.md, section 6).
"""
from __future__ import annotations

import numpy as np

from . import operators as op

#: the largest shift of a step, in units of the particle's smoothing length
MAX_SHIFT_OVER_H = 0.05

#: the fields moved with a shifted particle (its first-order Taylor expansion)
SHIFTED_FIELDS = ("u", "S", "eps_p", "rho")


#: the values of ``numerics.shifting_form`` (the first is the default)
FORMS = ("fickian", "delta_plus")
#: the delta-plus form's repulsion R and exponent n (Sun et al. 2017)
REPULSION, REPULSION_EXPONENT = 0.2, 4


def shift_vectors(g: op.PairGeometry, vol: np.ndarray, h: np.ndarray, diffusivity: np.ndarray,
                  surface: np.ndarray, form: str = "fickian", spacing: float = 0.0,
                  moment: np.ndarray | None = None) -> np.ndarray:
    """dr_a = -D_a grad C_a [m] (n_owned, 2) for the diffusivities ``diffusivity``
    [m^2] of the owned particles, capped at MAX_SHIFT_OVER_H h_a. ``form``
    "fickian": zero on the ``surface`` particles. "delta_plus" (Sun et al.
    2017): each pair's term of grad C times 1 + R f_ab^n (operators.closeness
    with the lattice ``spacing`` [m]), which pushes close pairs apart much
    harder than their neighbours, and on the surface particles only the
    part along the surface (the normal of operators.surface_normal removed);
    none on particles with less than half a full neighbourhood (div r <
    dim / 2: debris, a jet's tip). ``moment``: operators.moment_matrix of
    ``g`` when already at hand (the normal and div r are its eigenvector and trace)."""
    weight = None
    if form == "delta_plus":
        weight = 1.0 + REPULSION * op.closeness(g, spacing) ** REPULSION_EXPONENT
    dr = capped(-diffusivity[:, None] * op.concentration_gradient(g, vol, weight), h)
    if form == "delta_plus":
        m = op.moment_matrix(g, vol) if moment is None else moment
        normal = op.surface_normal(g, vol, m)[surface]
        dr[surface] -= np.sum(dr[surface] * normal, axis=1)[:, None] * normal
        # Debris and a jet's tip (less than half a full neighbourhood) stay: their
        # grad C points back into the cluster, the shift along it would carry the
        # fields beyond the particles they are interpolated from.
        dr[np.trace(m, axis1=1, axis2=2) < 0.5 * g.dim] = 0.0  # div r = tr M
    else:
        dr[surface] = 0.0
    return dr


def capped(dr: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The shifts ``dr`` [m] (n, 2) of particles of smoothing length ``h``
    [m] (n or more), each cut to at most MAX_SHIFT_OVER_H h_a (in place)."""
    size = np.hypot(dr[:, 0], dr[:, 1])
    cap = MAX_SHIFT_OVER_H * h[: len(dr)]
    over = size > cap
    dr[over] *= (cap[over] / size[over])[:, None]
    return dr


def shifted_fields(g: op.PairGeometry, fields: dict[str, np.ndarray], vol: np.ndarray,
                   dr: np.ndarray, moment: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The owned particles' ``fields`` (ghosts current) at x + dr:
    f + dr . grad f with the corrected difference-form gradient (``moment``:
    operators.moment_matrix of ``g`` when already at hand)."""
    correction = op.gradient_correction(g, vol, moment)
    out = {}
    for name, f in fields.items():
        column = f.reshape(len(f), -1)
        grad = op.field_gradient(g, column, vol, correction)  # (n, k, 2)
        moved = column[: g.n] + np.einsum("akj,aj->ak", grad, dr)
        out[name] = moved.reshape(f[: g.n].shape)
    return out
