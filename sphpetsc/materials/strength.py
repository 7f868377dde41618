"""Strength models: the yield test and the return of a trial deviatoric
stress to the yield surface, with the plastic strain it makes.

A model is a class of :data:`STRENGTH_MODELS`, chosen per material by its
``materials.NAME.strength`` name; :func:`strength_model` makes the one of
the case's materials. The stress step of every scheme
(:meth:`sphpetsc.schemes.base.Scheme.update_stress`) adds the elastic rate
(Hooke + Jaumann, E4, sphpetsc.core.stress) and hands the trial stress to
the model's :meth:`StrengthModel.return_map`.

- ``"elastic_perfectly_plastic"``: von Mises with the constant yield stress
  Y0 and the radial return (E5-E6), the method's model.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from sphpetsc.core.stress import j2_norm2
from sphpetsc.registry import Registry

#: the strength models by their ``materials.NAME.strength`` name (the first registered is the default)
STRENGTH_MODELS: Registry = Registry("strength model", "materials.NAME.strength")


def radial_return(s: np.ndarray, y0: np.ndarray, mu: np.ndarray,
                  include_szz: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """E5-E6: scale S back onto the yield surface where S:S > (2/3) Y0^2.

    Returns (S on or inside the surface, increment of equivalent plastic
    strain (sigma_eq_trial - Y0) / (3 mu) where the return was applied).
    """
    q = j2_norm2(s, include_szz)
    limit = (2.0 / 3.0) * y0 * y0
    over = q > limit
    f = np.ones_like(q)
    f[over] = np.sqrt(limit[over] / q[over])  # E6
    deps = np.zeros_like(q)
    deps[over] = (np.sqrt(1.5 * q[over]) - y0[over]) / (3.0 * mu[over])
    return s * f[:, None], deps


class StrengthModel:
    """The yield and return of materials indexed by material id.

    A subclass has a ``name``, is registered in :data:`STRENGTH_MODELS` and
    gives :meth:`from_materials` and :meth:`return_map`."""

    name = ""

    @classmethod
    def from_materials(cls, materials: Sequence[Any], include_szz: bool = False) -> "StrengthModel":
        """The model of ``materials`` (Material records, by material id);
        ``include_szz``: S_zz enters the yield test (``numerics.szz_in_yield``)."""
        raise NotImplementedError

    def return_map(self, s: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The trial deviatoric stress ``s`` (Voigt, (n, 3)) [Pa] of particles
        of material ids ``mat`` returned onto or inside the yield surface, and
        the increment of equivalent plastic strain [-] (n,)."""
        raise NotImplementedError


@STRENGTH_MODELS.register
class ElasticPerfectlyPlastic(StrengthModel):
    """Von Mises with a constant yield stress: E5-E6 (:func:`radial_return`)
    with each material's Y0 and shear modulus mu [Pa] (tables by material id)."""

    name = "elastic_perfectly_plastic"

    def __init__(self, y0: Sequence[float], mu: Sequence[float], include_szz: bool = False) -> None:
        self.y0 = np.asarray(y0, dtype=float)
        self.mu = np.asarray(mu, dtype=float)
        self.include_szz = bool(include_szz)

    @classmethod
    def from_materials(cls, materials: Sequence[Any], include_szz: bool = False) -> "ElasticPerfectlyPlastic":
        return cls([m.Y0 for m in materials], [m.mu for m in materials], include_szz)

    def return_map(self, s: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return radial_return(s, self.y0[mat], self.mu[mat], self.include_szz)


class ByMaterial(StrengthModel):
    """The models of materials with different ``strength``: each on the
    particles of its own materials. ``parts``: (model, material ids) pairs."""

    def __init__(self, parts: Sequence[tuple[StrengthModel, Sequence[int]]]) -> None:
        self.parts = [(model, np.asarray(ids, dtype=int)) for model, ids in parts]

    def return_map(self, s: np.ndarray, mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out, deps = np.empty_like(s), np.empty(len(s))
        for model, ids in self.parts:
            sel = np.isin(mat, ids)
            out[sel], deps[sel] = model.return_map(s[sel], mat[sel])
        return out, deps


def strength_model(materials: Sequence[Any], include_szz: bool = False) -> StrengthModel:
    """The strength model of ``materials`` (Material records, by material id),
    each by its ``strength`` (:data:`STRENGTH_MODELS`): the one model when they
    share it, else :class:`ByMaterial`."""
    names = [m.strength for m in materials]
    models = {n: STRENGTH_MODELS.get(n, f"materials.{m.name}.strength") for n, m in zip(names, materials)}
    if len(models) == 1:
        return next(iter(models.values())).from_materials(materials, include_szz)
    return ByMaterial([(model.from_materials(materials, include_szz), [k for k, n in enumerate(names) if n == name])
                       for name, model in models.items()])
