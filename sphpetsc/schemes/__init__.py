"""The time-stepping schemes, behind one interface (:class:`base.Scheme`).

- :mod:`.base`: what every scheme shares (constants, pair-list cut, the
  stress step E4-E6, what a step reports), the registry :data:`SCHEMES`;
- :mod:`.projection`: the SPH-projection method (E16-E23), incompressible
  or compressible, with the settings beside the method (docs/METHOD.md 6)
  and what it reads from the case; its free surface's rows and conditions
  in :mod:`.surface`;
- :mod:`.explicit`: what the explicit equation-of-state schemes share
  (E33-E37: the materials' equation of state, energy equation, midpoint
  rule, CFL step), and their families :mod:`.viscosity` (SAV1, SAV2, BAL,
  MON) and :mod:`.contact` (CON).

Each scheme is a class registered in :data:`SCHEMES` under its
``numerics.scheme`` name by its own module (imported here in the order of
the names: the projection first, the default); :func:`make_scheme` builds
the case's scheme for the run loop.
"""
from __future__ import annotations

from sphpetsc.parallel.manager import ParticleManager
from sphpetsc.schemes.base import SCHEMES, Scheme, StepInfo, StepParams, step_params
from sphpetsc.schemes.projection import ProjectionScheme, pressure_density  # (registered first: the default)
from sphpetsc.schemes.explicit import ExplicitScheme
from sphpetsc.schemes.viscosity import ViscosityScheme
from sphpetsc.schemes.contact import ContactScheme
from sphpetsc.settings import Setting, declare

__all__ = ["Scheme", "StepInfo", "StepParams", "ProjectionScheme", "ExplicitScheme", "ViscosityScheme",
           "ContactScheme", "make_scheme", "pressure_density", "step_params", "SCHEMES"]

declare("numerics", Setting("scheme", "choice", "the time-stepping scheme: the SPH-projection method or an "
                            "explicit equation-of-state scheme of the comparison (docs/SCHEMES.md 1)",
                            default=SCHEMES.default, choices=SCHEMES))


def make_scheme(comm, manager: ParticleManager, case) -> Scheme:
    """The case's scheme (``numerics.scheme``: :data:`SCHEMES`, built by its
    ``from_case``) on the particles of ``manager``, its pair list cut
    (``structure_changed`` called once). Collective."""
    scheme = SCHEMES.get(case.numerics.scheme).from_case(comm, manager, case)
    scheme.structure_changed()
    return scheme
