"""The 3D shapes of bodies (``numerics.geometry = "3d"``), registered in
:data:`sphpetsc.setup.shapes.SHAPES` beside the 2D ones:

- ``sphere`` (centre, radius);
- ``cylinder`` (centre of its axis, axis direction, radius, length);
- ``box`` (lower, upper corners; turned by ``angle`` degrees about
  ``axis`` through its centre);
- ``spherical_shell`` (centre, inner and outer radius) and
  ``shell_octant``, its octant x, y, z > centre (the whole shell's
  eighth between three mirror walls through the centre: the Verney
  problem's set-up, docs/GEOMETRY.md).

Each is filled with the cubic lattice anchored at its anchor (a sphere's
or cylinder's centre, a box's lower corner), keeping the points inside
(:func:`sphpetsc.setup.lattice.cubic_points`): a sphere's or shell's lattice is
symmetric about the three planes through its centre (an octant's first
layers at dx / 2 from them), an unturned 2 x 40 x
40 mm box at dx = 1 mm has exactly 2 x 40 x 40 points. A shape's
``volume`` [m^3] stands where a 2D shape's area does (the bounding box,
the size of the round-off allowed in an overlap). Overlaps of 3D shapes
are checked on their lattice points.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Optional

import numpy as np

from sphpetsc.settings import Setting
from sphpetsc.setup.lattice import cubic_points
from sphpetsc.setup.shapes import SHAPES, Shape, inner_below_outer, shape_record

__all__ = ["Solid", "Sphere", "Cylinder", "Box", "SphericalShell", "ShellOctant", "turn_matrix"]

Vec3 = tuple[float, float, float]


def _point(name: str, help: str, **kw: Any) -> Setting:
    return Setting(name, "vector", help, unit="m", length=3, **kw)


def _length(name: str, help: str, **kw: Any) -> Setting:
    return Setting(name, "float", help, unit="m", low=0.0, low_open=True, **kw)


def _direction(axis: Vec3, values: Mapping[str, Any]) -> Optional[str]:
    if not sum(c * c for c in axis) > 0:
        return "must not be zero; give a direction [ax, ay, az]"
    return None


def _above_lower(upper: Vec3, values: Mapping[str, Any]) -> Optional[str]:
    lower = values["lower"]
    for c, axis in enumerate("xyz"):
        if not upper[c] > lower[c]:
            return f"must exceed lower in {axis} (got lower={list(lower)}, upper={list(upper)}); fix the corners"
    return None


def unit(v: Vec3) -> np.ndarray:
    """``v`` over its length."""
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def turn_matrix(axis: Vec3, angle: float) -> np.ndarray:
    """The rotation (3, 3) by ``angle`` degrees about ``axis`` (right-handed;
    Rodrigues' formula R = I + sin t K + (1 - cos t) K^2, K the cross-product
    matrix of the unit axis)."""
    a, t = unit(axis), math.radians(angle)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * (k @ k)


class Solid(Shape):
    """A 3D shape: its ``volume``, ``bbox`` ((x, y, z) lower, upper), anchor
    and inside test; the lattice is the cubic one inside it."""

    dim = 3

    @property
    def volume(self) -> float:
        """Volume [m^3]."""
        raise NotImplementedError

    @property
    def area(self) -> float:
        """A 3D shape's measure is its volume [m^3]."""
        return self.volume

    @property
    def size(self) -> float:
        lo, hi = self.bbox()
        return min(h - l for l, h in zip(lo, hi))

    def lattice_points(self, dx: float) -> np.ndarray:
        return cubic_points(self, dx)


@SHAPES.register
class Sphere(shape_record("sphere", _point("centre", "the sphere's centre [x, y, z]"),
                          _length("radius", "the sphere's radius"), base=Solid)):
    """A ball: the points closer to ``centre`` than ``radius``."""

    def bbox(self) -> tuple[Vec3, Vec3]:
        c, r = self.centre, self.radius
        return tuple(v - r for v in c), tuple(v + r for v in c)

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius ** 3

    def anchor(self) -> np.ndarray:
        return np.asarray(self.centre, dtype=np.float64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        return np.sum(np.square(points - np.asarray(self.centre)), axis=1) < self.radius ** 2


@SHAPES.register
class Cylinder(shape_record("cylinder", _point("centre", "the centre of the cylinder's axis [x, y, z]"),
                            Setting("axis", "vector", "the direction of the axis [ax, ay, az]", length=3,
                                    check=_direction),
                            _length("radius", "the cylinder's radius"),
                            _length("length", "the cylinder's length along its axis"), base=Solid)):
    """A solid circular cylinder of ``radius`` and ``length``, its axis
    along ``axis`` through ``centre`` (the middle of the axis)."""

    def bbox(self) -> tuple[Vec3, Vec3]:
        a = unit(self.axis)
        half = 0.5 * self.length * np.abs(a) + self.radius * np.sqrt(np.maximum(1.0 - a * a, 0.0))
        c = np.asarray(self.centre)
        return tuple(map(float, c - half)), tuple(map(float, c + half))

    @property
    def volume(self) -> float:
        return math.pi * self.radius ** 2 * self.length

    def anchor(self) -> np.ndarray:
        return np.asarray(self.centre, dtype=np.float64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        d = points - np.asarray(self.centre)
        along = d @ unit(self.axis)
        across = np.sum(d * d, axis=1) - along * along
        return (np.abs(along) < 0.5 * self.length) & (across < self.radius ** 2)


@SHAPES.register
class Box(shape_record("box", _point("lower", "the lower corner [x, y, z] (before the turn)"),
                       _point("upper", "the upper corner [x, y, z] (before the turn)", check=_above_lower),
                       Setting("axis", "vector", "the axis [ax, ay, az] the box is turned about (through its "
                               "centre)", default=(0.0, 0.0, 1.0), length=3, check=_direction),
                       Setting("angle", "float", "the angle the box is turned by about its axis",
                               default=0.0, unit="degrees"), base=Solid)):
    """A box between ``lower`` and ``upper``, turned by ``angle`` about
    ``axis`` through its centre; its lattice anchored at ``lower`` (not
    turned: the lattice stays the case's)."""

    def _centre(self) -> np.ndarray:
        return 0.5 * (np.asarray(self.lower) + np.asarray(self.upper))

    def bbox(self) -> tuple[Vec3, Vec3]:
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        corners = np.array([[(lo, hi)[b >> k & 1][k] for k in range(3)] for b in range(8)])
        turned = (corners - self._centre()) @ turn_matrix(self.axis, self.angle).T + self._centre()
        return tuple(map(float, turned.min(axis=0))), tuple(map(float, turned.max(axis=0)))

    @property
    def volume(self) -> float:
        return float(np.prod(np.asarray(self.upper) - np.asarray(self.lower)))

    def anchor(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=np.float64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        c = self._centre()
        back = (points - c) @ turn_matrix(self.axis, self.angle) + c  # R^T (p - c) + c, row by row
        return np.all((back > np.asarray(self.lower)) & (back < np.asarray(self.upper)), axis=1)


@SHAPES.register
class SphericalShell(shape_record("spherical_shell", _point("centre", "the shell's centre [x, y, z]"),
                                  _length("inner_radius", "the inner radius", check=inner_below_outer),
                                  _length("outer_radius", "the outer radius"), base=Solid)):
    """A spherical shell: the points at distance r from ``centre`` with
    inner_radius <= r < outer_radius."""

    def bbox(self) -> tuple[Vec3, Vec3]:
        c, r = self.centre, self.outer_radius
        return tuple(v - r for v in c), tuple(v + r for v in c)

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * (self.outer_radius ** 3 - self.inner_radius ** 3)

    def anchor(self) -> np.ndarray:
        return np.asarray(self.centre, dtype=np.float64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        r2 = np.sum(np.square(points - np.asarray(self.centre)), axis=1)
        return (r2 >= self.inner_radius ** 2) & (r2 < self.outer_radius ** 2)


@SHAPES.register
class ShellOctant(shape_record("shell_octant", _point("centre", "the centre [x, y, z] of the shell it is an "
                                                                "eighth of"),
                               _length("inner_radius", "the inner radius", check=inner_below_outer),
                               _length("outer_radius", "the outer radius"), base=SphericalShell)):
    """The octant x, y, z > centre of a spherical shell: between mirror walls
    through the centre with normals +x, +y and +z, the whole shell (its
    lattice the shell's points in that octant, first layers at dx / 2 from
    the walls)."""

    def bbox(self) -> tuple[Vec3, Vec3]:
        c, r = self.centre, self.outer_radius
        return tuple(c), tuple(v + r for v in c)

    @property
    def volume(self) -> float:
        return super().volume / 8.0

    def contains(self, points: np.ndarray) -> np.ndarray:
        return super().contains(points) & np.all(points > np.asarray(self.centre), axis=1)
