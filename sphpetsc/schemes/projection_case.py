"""What the case gives the SPH-projection scheme (sphpetsc.schemes.projection):
its name, the materials' pressure-density relation of the compressible
projection, what it asks of the materials and its planar shock's reference.

:class:`ProjectionCase` is the first base of
:class:`~sphpetsc.schemes.projection.ProjectionScheme`: the scheme's
classmethods of :class:`~sphpetsc.schemes.base.Scheme` that read the case,
kept beside the step's module while that is restructured.
"""
from __future__ import annotations

from typing import Any, Mapping

from sphpetsc.materials.pressure_density import RELATIONS, PressureDensity


def pressure_density(case) -> PressureDensity | None:
    """The materials' pressure-density relation of a compressible projection
    (``numerics.pressure_density``, :data:`RELATIONS`), None for the
    incompressible one."""
    num = case.numerics
    if num.projection == "incompressible":
        return None
    return RELATIONS.get(num.pressure_density).from_materials(case.materials)


class ProjectionCase:
    """The projection's ``numerics.scheme`` name and its case-reading classmethods."""

    name = "projection"

    @classmethod
    def case_arguments(cls, case) -> dict[str, Any]:
        """The relation of the compressible projection (:func:`pressure_density`)."""
        return {"relation": pressure_density(case)}

    @classmethod
    def check_materials(cls, numerics, materials_by_body: Mapping[str, Any]) -> None:
        """The compressible projection's relation needs every material's
        sound speed c0 > 0; the incompressible projection needs nothing."""
        if numerics.projection == "incompressible":
            return
        relation = RELATIONS.get(numerics.pressure_density)
        for mat in materials_by_body.values():
            relation.check_material(mat, f"numerics.projection = {numerics.projection!r}",
                                    "use projection = 'incompressible'")

    @classmethod
    def shock_relation(cls, numerics) -> str:
        """``numerics.pressure_density``: the compressible projection's
        relation, and the incompressible one's reference."""
        return numerics.pressure_density
