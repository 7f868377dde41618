"""The Mie-Grueneisen equation of state of the explicit schemes (E33-E34).

The reference curve is the shock Hugoniot of the linear U_s = c0 + s u_p
fit (E25, :func:`sphpetsc.materials.pressure_density.hugoniot_pressure`: the
compressible projection's "hugoniot" relation, linear in eta on expansion),
and the Grueneisen parameter falls with the volume, rho Gamma = rho0 Gamma0:

    P(rho, e) = P_H(eta) (1 - Gamma0 eta / 2) + Gamma0 rho0 e              (E33)

with eta = 1 - rho0/rho and e the specific internal energy [J/kg] (on the
Hugoniot e_H = P_H eta / (2 rho0), so that P(rho, e_H) = P_H). The
isentropic sound speed is

    c^2 = dP/drho|_e + (P / rho^2) dP/de|_rho
        = (rho0 / rho^2) [P_H' (1 - Gamma0 eta / 2) - Gamma0 P_H / 2 + Gamma0 P]   (E34)

with P_H' = dP_H/d(eta); at rest (eta = e = 0) c = c0.

Each equation of state is a class of :data:`EQUATIONS_OF_STATE`, chosen per
material by its ``materials.NAME.eos`` name; :func:`equation_of_state`
makes the one of the case's materials.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from sphpetsc.errors import fail
from sphpetsc.materials.pressure_density import compression, hugoniot_pressure
from sphpetsc.registry import Registry

#: the equations of state by their ``materials.NAME.eos`` name (the first registered is the default)
EQUATIONS_OF_STATE: Registry = Registry("equation of state", "materials.NAME.eos")

#: the smallest sound speed the explicit schemes use, over c0 (E34 can reach
#: zero in a strongly expanded, cold particle; the time step and the shock
#: terms need a positive speed)
MIN_SOUND_SPEED = 0.1


class EquationOfState:
    """P(rho, e) and the sound speed of materials indexed by material id.

    A subclass has a ``name``, is registered in :data:`EQUATIONS_OF_STATE`
    and gives :meth:`from_materials`, :meth:`pressure` and, when it needs
    some constant to be positive, :meth:`check_material`."""

    name = ""

    @classmethod
    def from_materials(cls, materials: Sequence[Any]) -> "EquationOfState":
        """The equation of state of ``materials`` (Material records, by material id)."""
        raise NotImplementedError

    @classmethod
    def check_material(cls, material: Any, user: str, otherwise: str) -> None:
        """CaseError ``materials.NAME.FIELD: ...`` unless ``material`` has what
        the equation of state needs; ``user`` names who needs it
        ("numerics.scheme = 'sav1'"), ``otherwise`` the way out (nothing here)."""

    def pressure(self, rho: np.ndarray, e: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P [Pa] and the sound speed c [m/s] of particles of density ``rho``
        [kg/m^3], specific internal energy ``e`` [J/kg] and material ids ``mat``."""
        raise NotImplementedError


@EQUATIONS_OF_STATE.register
@dataclass(frozen=True)
class MieGrueneisen(EquationOfState):
    """E33-E34 of each material (indexed by material id): reference density
    rho0 [kg/m^3], sound speed c0 [m/s], Hugoniot slope s [-] and Grueneisen
    parameter Gamma0 [-]."""

    rho0: np.ndarray
    c0: np.ndarray
    slope: np.ndarray
    gamma0: np.ndarray

    name = "mie_grueneisen"

    @classmethod
    def of_materials(cls, rho0: Sequence[float], c0: Sequence[float], s: Sequence[float],
                     gamma0: Sequence[float]) -> "MieGrueneisen":
        """The equation of state of materials with these constants."""
        return cls(*(np.asarray(v, dtype=float) for v in (rho0, c0, s, gamma0)))

    @classmethod
    def from_materials(cls, materials: Sequence[Any]) -> "MieGrueneisen":
        return cls.of_materials([m.rho0 for m in materials], [m.c0 for m in materials], [m.s for m in materials],
                                [m.gamma0 for m in materials])

    @classmethod
    def check_material(cls, material: Any, user: str, otherwise: str) -> None:
        """The sound speed c0 > 0 (with s and gamma0 the Hugoniot and E33)."""
        if not material.c0 > 0:
            raise fail(f"materials.{material.name}.c0", f"is 0, and {user} needs it for its equation of state "
                                                        f"(with s and gamma0); give c0 in m/s in "
                                                        f"[materials.{material.name}] or {otherwise}")

    def pressure(self, rho: np.ndarray, e: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P [Pa] (E33) and the sound speed c [m/s] (E34, at least
        MIN_SOUND_SPEED c0) of particles of density ``rho`` [kg/m^3],
        specific internal energy ``e`` [J/kg] and material ids ``mat``."""
        rho0, c0, gamma = self.rho0[mat], self.c0[mat], self.gamma0[mat]
        eta = compression(rho, rho0)
        p_h, slope = hugoniot_pressure(eta, rho0 * c0 * c0, self.slope[mat])
        volume_factor = 1.0 - 0.5 * gamma * eta
        p = p_h * volume_factor + gamma * rho0 * e
        c2 = rho0 / (rho * rho) * (slope * volume_factor - 0.5 * gamma * p_h + gamma * p)
        c_min = MIN_SOUND_SPEED * c0
        return p, np.sqrt(np.maximum(c2, c_min * c_min))


class ByMaterial(EquationOfState):
    """The equations of state of materials with different ``eos``: each on
    the particles of its own materials. ``parts``: (equation of state,
    material ids) pairs."""

    name = ""

    def __init__(self, parts: Sequence[tuple[EquationOfState, Sequence[int]]]) -> None:
        self.parts = [(eos, np.asarray(ids, dtype=int)) for eos, ids in parts]

    def pressure(self, rho: np.ndarray, e: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, c = np.empty(len(rho)), np.empty(len(rho))
        for eos, ids in self.parts:
            sel = np.isin(mat, ids)
            p[sel], c[sel] = eos.pressure(rho[sel], e[sel], mat[sel])
        return p, c


def equation_of_state(materials: Sequence[Any]) -> EquationOfState:
    """The equation of state of ``materials`` (Material records, by material
    id), each by its ``eos`` (:data:`EQUATIONS_OF_STATE`): the one model when
    they share it, else :class:`ByMaterial`."""
    names = [m.eos for m in materials]
    models = {n: EQUATIONS_OF_STATE.get(n, f"materials.{m.name}.eos") for n, m in zip(names, materials)}
    if len(models) == 1:
        return next(iter(models.values())).from_materials(materials)
    return ByMaterial([(model.from_materials(materials), [k for k, n in enumerate(names) if n == name])
                       for name, model in models.items()])
