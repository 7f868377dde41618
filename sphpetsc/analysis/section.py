"""The plane a figure of a run shows (sphpetsc/analysis/plot.py), by the
run's geometry mode (``numerics.geometry``, docs/GEOMETRY.md):

- plane strain: the (x, y) plane, every particle;
- axisymmetric: the meridian plane (r, z): every particle at r >= 0 and
  its mirror image at -r (the body's whole section, as a 3D run's cut
  shows it); the axis r = 0 is drawn (a mirror of the run, not a wall of
  the case);
- 3D: a cut through the impact axis: the particles within one dx of the
  plane through the impact body's centre that contains its impact
  direction. The impact body is the case's ``measure.projectile``, else
  the first body with a non-zero ``velocity``, else the first body; its
  centre is its shape's ``centre`` (a sphere's, a cylinder's, a shell's),
  else the mean of its particles in the snapshot (a box, a mesh); the
  impact direction is its ``velocity``, z when it has none (a ``radial``
  field). The figure's vertical axis is that direction, turned to point
  along its largest component's positive axis (up = +z for a sphere
  falling along -z), its horizontal axis the coordinate axis least aligned
  with it (x first of equals), made normal to it: the sphere on a plate's
  cut is y = the sphere's centre, drawn in (x, z). A lattice offset by half
  a spacing from the plane (a sphere's) puts its two nearest layers in the
  cut, at -dx/2 and +dx/2.

Positions on the figure are absolute: x . across and x . up [m] (x, z of
the sphere's cut).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.errors import CaseError

__all__ = ["Section", "section_of", "projectile"]

AXES = "xyz"


@dataclass(frozen=True)
class Section:
    """The plane of a figure: its ``origin`` [m], the unit vectors ``across``
    and ``up`` (dim components; a 2D run's are the section's own axes) and
    the cut's ``half_width`` [m] (None: every particle, a 2D run), the two
    axes' ``labels`` and whether the axis r = 0 is drawn (``axis``)."""

    origin: np.ndarray
    across: np.ndarray
    up: np.ndarray
    half_width: float | None
    labels: tuple[str, str]
    axis: bool = False

    @property
    def normal(self) -> np.ndarray:
        """The cut's unit normal, across x up (3D)."""
        return np.cross(self.across, self.up)

    def select(self, x: np.ndarray) -> np.ndarray:
        """The particles of the figure: a bool mask of the (n, dim) positions ``x`` [m]."""
        if self.half_width is None:
            return np.ones(len(x), dtype=bool)
        return np.abs((x - self.origin) @ self.normal) < self.half_width

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """The (n, 2) positions on the figure [x's unit] of the positions ``x`` (n, dim)."""
        if self.half_width is None:
            return x
        return np.column_stack([x @ self.across, x @ self.up])

    def wall_line(self, point, normal) -> tuple[np.ndarray, np.ndarray] | None:
        """A wall (plane through ``point`` [m] with ``normal``) on the figure:
        a point [m] of its line and the line's unit normal in the figure's
        coordinates; None for a wall parallel to a 3D cut."""
        p, n = np.asarray(point, float), np.asarray(normal, float)
        if self.half_width is None:
            return p, n
        along = np.array([self.across @ n, self.up @ n])
        size = float(np.hypot(*along))
        if size < 1e-9 * float(np.linalg.norm(n)):
            return None
        # the cut's point c + s a + t u on the wall: s (a.n) + t (u.n) = (p - c).n
        offset = along * (float((p - self.origin) @ n) / size ** 2)
        return np.array([self.origin @ self.across, self.origin @ self.up]) + offset, along / size


def _label(direction: np.ndarray) -> str:
    """A figure axis's name: a coordinate axis's letter, else its direction."""
    k = int(np.argmax(np.abs(direction)))
    if abs(direction[k]) > 1.0 - 1e-12:
        return AXES[k]
    return "along (" + ", ".join(f"{c:.2f}" for c in direction) + ")"


def projectile(view: CaseView) -> str | None:
    """The case's ``measure.projectile`` (None when it names none)."""
    return (view.get("measure") or {}).get("projectile")


def _impact_body(view: CaseView) -> tuple[int, CaseView | None]:
    """The impact body's index and its table (None: no bodies stored)."""
    bodies = view.get("bodies") or ()
    proj = projectile(view)
    named = [k for k, b in enumerate(bodies) if isinstance(b, CaseView) and b.name == proj]
    moving = [k for k, b in enumerate(bodies)
              if isinstance(b, CaseView) and "velocity" in b and np.any(np.asarray(b.velocity, float) != 0.0)]
    k = (named or moving or [0])[0]
    return k, (bodies[k] if k < len(bodies) and isinstance(bodies[k], CaseView) else None)


def _geometry(view: CaseView, dim: int) -> str:
    if dim == 3:
        return "3d"
    try:
        return str(view.numerics.geometry)
    except CaseError:
        return "plane_strain"


def section_of(case: Mapping | None, fields: Mapping[str, np.ndarray], dx: float) -> Section:
    """The figure's plane (the module's rules) of a snapshot's ``fields`` (its
    positions ``x`` [m], ``body`` ids) and stored ``case``; ``dx`` [m]: the
    3D cut's half-width."""
    x = np.asarray(fields["x"], float)
    dim = x.shape[1]
    view = CaseView(case or {})
    geometry = _geometry(view, dim)
    if dim == 2:
        eye = np.eye(2)
        labels = ("r", "z") if geometry == "axisymmetric" else ("x", "y")
        return Section(np.zeros(2), eye[0], eye[1], None, labels, axis=geometry == "axisymmetric")
    k, body = _impact_body(view)
    velocity = np.asarray(body.velocity, float) if body is not None and "velocity" in body else np.zeros(3)
    up = velocity / np.linalg.norm(velocity) if np.any(velocity != 0.0) else np.array([0.0, 0.0, 1.0])
    up = up * np.sign(up[int(np.argmax(np.abs(up)))])
    across = np.eye(3)[int(np.argmin(np.abs(up)))]
    across = across - (across @ up) * up
    across /= np.linalg.norm(across)
    if body is not None and "centre" in body:
        origin = np.asarray(body.centre, float)
    else:
        ids = np.asarray(fields.get("body", np.zeros(len(x), int)))
        mine = x[ids == k]
        origin = mine.mean(axis=0) if len(mine) else x.mean(axis=0)
    return Section(origin, across, up, float(dx), (_label(across), _label(up)))
