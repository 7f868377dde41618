"""The shapes of bodies: a registry of them (:data:`SHAPES`), one class each.

A body's ``shape`` names one of :data:`SHAPES` (``bodies.NAME.shape`` in the
case file); the shape's class declares its settings once (:func:`shape_record`,
a :class:`~sphpetsc.settings.Setting` each: the case-file keys of that shape,
their parser, one-line errors, reference rows and JSON Schema) and owns
everything that depends on the shape: reading and checking its settings
(:meth:`Shape.read`), the bounding box, area, lattice anchor and points
(closed form for a disk, annulus and rectangle; the inside test for the
others, :func:`sphpetsc.setup.lattice.turned_points`), :meth:`Shape.contains`,
whether it is round and its reach, how deep it overlaps another shape, and
``to_dict``. Adding a shape is one new class here (registered with
``@SHAPES.register``) and its test.

The shapes: ``disk`` (centre, radius), ``rectangle`` (lower, upper),
``annulus`` (centre, inner_radius, outer_radius), ``polygon`` (vertices),
``mesh`` (file, scale, offset), and ``half_disk``, ``half_annulus`` (a
disk's, an annulus's half x > centre_x: an axisymmetric sphere's and
spherical shell's section when centred on the axis); the 3D ones are
sphpetsc.setup.solids'. A ``mesh`` is 2D or 3D by its file: with volume
cells (tetrahedra, hexahedra) it is a 3D shape filled with the cubic
lattice, its inside the even-odd test against its boundary faces
(sphpetsc.setup.volume_mesh).

A polygon or a mesh body is described by its *outline*: the (E, 2, 2)
array of its boundary edges [m]. For a polygon these are the sides between
consecutive vertices (closing the last to the first); for a mesh, the cell
edges that belong to one cell only (the union of the cells, holes
included). A point is inside an outline when a ray from it in +x crosses
an odd number of edges (the even-odd rule; an edge counts for the points
whose y lies in [y_lo, y_hi), so a point on a horizontal side is decided
one way consistently).

Checks here raise :class:`~sphpetsc.errors.CaseError` with one line naming
the field:

* an annulus's inner_radius must be below its outer_radius, a rectangle's
  upper corner above and right of its lower one;
* a polygon needs at least three vertices, counter-clockwise (positive
  signed area, shoelace), and no two non-adjacent sides may touch;
* a mesh file must be readable by meshio and either two-dimensional (z
  constant, no volume cells) with triangle or quadrilateral cells (their
  corner nodes are used: triangle6 and quad8/9 cells count as their
  corners), or three-dimensional with tetrahedra or hexahedra (tetra10,
  hexahedron20/27 by their corners); a mesh of the other dimension than the
  case's is refused (setup/bodies.py).
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import math
import os
from pathlib import Path
from typing import Any, ClassVar, Mapping, Optional, Sequence

import numpy as np

from sphpetsc.errors import CaseError
from sphpetsc.registry import Registry
from sphpetsc.settings import Setting, declare, read_section, record_type
from sphpetsc.setup.lattice import box_counts, box_points, cubic_points, disk_half_rows, disk_points, turned_points
from sphpetsc.setup.volume_mesh import CORNER_TYPES, boundary_triangles, inside_surface, mesh_volume

__all__ = ["SHAPES", "Shape", "Outlined", "shape_record", "shape_section", "Disk", "Rectangle", "Annulus",
           "Polygon", "Mesh", "polygon_outline", "check_polygon", "mesh_outline", "polygon_area",
           "inside_outline", "HalfDisk", "HalfAnnulus"]

Vec2 = tuple[float, float]

#: the shapes of bodies by name, in registration order (``bodies.NAME.shape``)
SHAPES: Registry = Registry("shape", "bodies.NAME.shape")

#: meshio cell types read as 2D cells, with their corner-node count
CELL_CORNERS = {"triangle": 3, "triangle6": 3, "triangle7": 3, "quad": 4, "quad8": 4, "quad9": 4}
#: meshio cell types that make a mesh three-dimensional
VOLUME_CELLS = ("tetra", "tetra10", "hexahedron", "hexahedron20", "hexahedron27", "wedge", "wedge15",
                "pyramid", "pyramid13")
#: points tested against all edges at once (bounds the work array)
_CHUNK = 1 << 18


def _sides(corners: np.ndarray) -> np.ndarray:
    """The (.., k, 2, 2) closed sides of (.., k, 2) corner loops."""
    return np.stack([corners, np.roll(corners, -1, axis=-2)], axis=-2)


def _signed_area(corners: np.ndarray) -> np.ndarray:
    """Shoelace signed area [m^2] of (.., k, 2) loops (> 0 counter-clockwise)."""
    x, y = corners[..., 0], corners[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def polygon_outline(vertices: Sequence[Sequence[float]]) -> np.ndarray:
    """The (E, 2, 2) sides [m] of the closed polygon through ``vertices``."""
    return _sides(np.asarray(vertices, dtype=np.float64))


def _segments_touch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether segments a[k] and b[k] (each (K, 2, 2)) share a point (touching counts)."""
    def orient(p, q, r):
        v = (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
        return np.sign(v)

    def on(p, q, r):  # r within the box of segment pq
        return ((np.minimum(p[..., 0], q[..., 0]) <= r[..., 0]) & (r[..., 0] <= np.maximum(p[..., 0], q[..., 0]))
                & (np.minimum(p[..., 1], q[..., 1]) <= r[..., 1]) & (r[..., 1] <= np.maximum(p[..., 1], q[..., 1])))

    p1, q1, p2, q2 = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    o1, o2, o3, o4 = orient(p1, q1, p2), orient(p1, q1, q2), orient(p2, q2, p1), orient(p2, q2, q1)
    proper = (o1 != o2) & (o3 != o4)
    return (proper | ((o1 == 0) & on(p1, q1, p2)) | ((o2 == 0) & on(p1, q1, q2))
            | ((o3 == 0) & on(p2, q2, p1)) | ((o4 == 0) & on(p2, q2, q1)))


def polygon_area(vertices: Sequence[Sequence[float]]) -> float:
    """The signed area [m^2] of the polygon (shoelace; > 0 counter-clockwise)."""
    return float(_signed_area(np.asarray(vertices, dtype=np.float64)))


def check_polygon(vertices: Sequence[Sequence[float]], field: str) -> None:
    """CaseError unless ``vertices`` (m) make a simple counter-clockwise polygon:
    at least 3 vertices, no zero-length side, no side doubling back onto the
    previous one, no two non-adjacent sides touching, positive area."""
    v = np.asarray(vertices, dtype=np.float64)
    n = len(v)
    if n < 3:
        raise CaseError(f"{field}: a polygon needs at least 3 vertices (got {n}); give [[x, y], ...] in metres")
    sides = polygon_outline(v)
    d = sides[:, 1] - sides[:, 0]
    if np.any(np.all(d == 0, axis=1)):
        k = int(np.argmax(np.all(d == 0, axis=1)))
        raise CaseError(f"{field}: vertices {k} and {(k + 1) % n} coincide; remove one of them")
    nxt = np.roll(d, -1, axis=0)
    back = (d[:, 0] * nxt[:, 1] - d[:, 1] * nxt[:, 0] == 0) & (np.einsum("ij,ij->i", d, nxt) < 0)
    if np.any(back):
        raise CaseError(f"{field}: the polygon turns back on itself at vertex {(int(np.argmax(back)) + 1) % n}; "
                        f"remove that vertex")
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the last side is adjacent to the first
    i, j = i[keep], j[keep]
    hit = _segments_touch(sides[i], sides[j])
    if np.any(hit):
        k = int(np.argmax(hit))
        raise CaseError(f"{field}: the polygon intersects itself (side {i[k]}-{i[k] + 1} meets side "
                        f"{j[k]}-{(j[k] + 1) % n}); reorder the vertices so that the sides do not cross")
    area = polygon_area(v)
    if not area > 0:
        raise CaseError(f"{field}: the polygon runs clockwise (signed area {area:.3g} m^2); give the "
                        f"vertices counter-clockwise")


def _read_mesh(path: str, field: str) -> Any:
    """The meshio mesh of ``path``; CaseError naming ``field`` when meshio cannot read it."""
    import meshio

    said = io.StringIO()
    try:  # meshio prints its warnings, and on a file no reader takes it prints and exits
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as e:  # meshio raises many kinds (ReadError, KeyError, ValueError, OSError)
        lines = [line.strip() for line in (said.getvalue() + "\n" + str(e)).splitlines()
                 if line.strip() and not line.strip().isdigit()]
        reason = lines[-1] if lines else type(e).__name__
        raise CaseError(f"{field}: cannot read {path!r} as a mesh ({reason}); give a mesh file meshio "
                        f"reads (.msh, .vtu, .xdmf, ...)") from None
    return mesh


def _mesh_cells(path: str, field: str) -> tuple[np.ndarray, list[np.ndarray]]:
    """The (P, 2) points and the corner-index arrays of a 2D mesh file."""
    mesh = _read_mesh(path, field)
    points = np.asarray(mesh.points, dtype=np.float64)
    volume = sorted({c.type for c in mesh.cells if c.type in VOLUME_CELLS})
    if volume or (points.ndim == 2 and points.shape[1] > 2 and np.ptp(points[:, 2:], axis=0).max(initial=0) > 0):
        what = f"volume cells ({', '.join(volume)})" if volume else "points off one plane z = const"
        raise CaseError(f"{field}: {path!r} is a 3D mesh ({what}); give a 2D mesh in the x-y plane")
    cells = [np.asarray(c.data[:, :CELL_CORNERS[c.type]], dtype=np.int64)
             for c in mesh.cells if c.type in CELL_CORNERS and len(c.data)]
    if not cells:
        raise CaseError(f"{field}: {path!r} has no triangle or quad cells; mesh the body's area "
                        f"(types {', '.join(CELL_CORNERS)})")
    return points[:, :2], cells


@functools.lru_cache(maxsize=16)
def _mesh_geometry(path: str, mtime: float, scale: float, offset: tuple[float, float],
                   field: str) -> tuple[np.ndarray, float]:
    points, cells = _mesh_cells(path, field)
    xy = points * scale + np.asarray(offset)
    edges, area = [], 0.0
    for c in cells:
        area += float(np.abs(_signed_area(xy[c])).sum())
        edges.append(np.stack([c, np.roll(c, -1, axis=1)], axis=-1).reshape(-1, 2))
    pairs = np.concatenate(edges)
    key = np.sort(pairs, axis=1)
    _, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    boundary = pairs[first[count == 1]]
    outline = xy[boundary]
    outline.setflags(write=False)
    return outline, area


def mesh_outline(path: str, scale: float, offset: tuple[float, float], field: str) -> tuple[np.ndarray, float]:
    """The (E, 2, 2) boundary edges [m] and the area [m^2] of the mesh file
    ``path`` with its coordinates times ``scale`` plus ``offset`` (read once
    per file version)."""
    return _mesh_geometry(path, _mtime(path, field), float(scale), tuple(offset), field)


def _mtime(path: str, field: str) -> float:
    try:
        return os.stat(path).st_mtime
    except OSError as e:
        raise CaseError(f"{field}: cannot read {path!r} ({e.strerror or e}); check the path (relative to "
                        f"the case file)") from None


@functools.lru_cache(maxsize=16)
def _mesh_dimension(path: str, mtime: float, field: str) -> int:
    mesh = _read_mesh(path, field)
    return 3 if any(c.type in VOLUME_CELLS for c in mesh.cells) else 2


def mesh_dimension(path: str, field: str) -> int:
    """3 for a mesh file with volume cells, else 2 (read once per file version)."""
    return _mesh_dimension(path, _mtime(path, field), field)


@functools.lru_cache(maxsize=16)
def _volume_geometry(path: str, mtime: float, scale: float, offset: tuple[float, ...],
                     field: str) -> tuple[np.ndarray, float]:
    mesh = _read_mesh(path, field)
    cells = {}
    for c in mesh.cells:
        kind = CORNER_TYPES.get(c.type)
        if kind is not None and len(c.data):
            corners = np.asarray(c.data[:, :4 if kind == "tetra" else 8], dtype=np.int64)
            cells[kind] = np.concatenate([cells[kind], corners]) if kind in cells else corners
    if not cells:
        raise CaseError(f"{field}: {path!r} has volume cells but no tetrahedra or hexahedra; mesh the body's "
                        f"volume with those (types {', '.join(CORNER_TYPES)})")
    points = np.asarray(mesh.points, dtype=np.float64)[:, :3] * scale + np.asarray(offset)
    triangles = boundary_triangles(points, cells)
    triangles.setflags(write=False)
    return triangles, mesh_volume(points, cells)


def volume_mesh_surface(path: str, scale: float, offset: tuple[float, ...], field: str) -> tuple[np.ndarray, float]:
    """The (T, 3, 3) boundary triangles [m] and the volume [m^3] of the 3D
    mesh file ``path``, coordinates times ``scale`` plus ``offset`` (read once
    per file version)."""
    return _volume_geometry(path, _mtime(path, field), float(scale), tuple(offset), field)


def inside_outline(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Boolean (N,): which (N, 2) points [m] lie inside the (E, 2, 2) outline (even-odd)."""
    out = np.zeros(len(points), dtype=bool)
    a, b = outline[:, 0], outline[:, 1]
    lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    slanted = hi > lo
    a, b, lo, hi = a[slanted], b[slanted], lo[slanted], hi[slanted]
    slope = (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    step = max(1, _CHUNK // max(1, len(a)))
    for s in range(0, len(points), step):
        px, py = points[s:s + step, 0:1], points[s:s + step, 1:2]
        spans = (lo <= py) & (py < hi)
        x_cross = a[:, 0] + (py - a[:, 1]) * slope
        out[s:s + step] = (np.count_nonzero(spans & (x_cross > px), axis=1) % 2) == 1
    return out


# ----------------------------------------------------------------------------
# the shapes


class Shape:
    """A body's geometry: a frozen record of its shape's settings (made by
    :func:`shape_record`; equal when the settings are) and what depends on
    the shape. Lengths in m; a point array is (N, 2).

    A shape class gives ``bbox``, ``area``, ``anchor`` and ``contains``; its
    lattice is then the inside test's (:func:`~sphpetsc.setup.lattice.turned_points`)
    unless it counts and builds it in closed form (``lattice_count``,
    ``lattice_points``). A ``round`` shape (``centre``, ``reach``) overlaps
    other round shapes as its circle; ``overlap_depth`` is None for a pair
    the shape does not know, which is then checked on the lattice points."""

    #: the shape's name in the case file (``bodies.NAME.shape``)
    name: ClassVar[str]
    #: the shape's settings: name -> Setting, in declaration order (from :func:`shape_record`)
    SETTINGS: ClassVar[Mapping[str, Setting]] = {}
    #: a disk-like shape: a ``centre`` and a ``reach`` (its outer radius)
    round: ClassVar[bool] = False
    #: the space the shape lives in (2; the 3D shapes of sphpetsc.setup.solids: 3; None: the instance's ``space``)
    dim: ClassVar[Optional[int]] = 2

    @property
    def space(self) -> int:
        """The number of dimensions of the shape's space (its class's ``dim``)."""
        return self.dim
    #: the dotted path of the body in messages (set by :meth:`read`)
    _path: str = "bodies.NAME"

    # -- reading ---------------------------------------------------------------
    @classmethod
    def read(cls, tbl: Mapping[str, Any], path: str, base: Path = Path(".")) -> "Shape":
        """The shape of the keys ``tbl`` (this shape's settings only) of the body
        at ``path`` (``bodies.NAME``), read and checked; a file is found
        relative to ``base`` (the case file's folder). CaseError naming the field otherwise."""
        return cls.build(read_section(tbl, path, cls.SETTINGS), path, base)

    @classmethod
    def build(cls, values: dict[str, Any], path: str, base: Path) -> "Shape":
        """The shape of the read ``values``: the checks beyond one setting's range."""
        return cls(**values)._at(path)

    def _at(self, path: str) -> "Shape":
        object.__setattr__(self, "_path", path)
        return self

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - the record's
        raise NotImplementedError

    # -- geometry ----------------------------------------------------------------
    def bbox(self) -> tuple[Vec2, Vec2]:
        """Bounding box ((xmin, ymin), (xmax, ymax)) [m]."""
        raise NotImplementedError

    @property
    def area(self) -> float:
        """Area [m^2, per unit thickness]."""
        raise NotImplementedError

    def anchor(self) -> np.ndarray:
        """The point [m] the lattice is aligned with and turned about."""
        raise NotImplementedError

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean (N,): which of the (N, 2) ``points`` [m] belong to the shape."""
        raise NotImplementedError

    @property
    def reach(self) -> Optional[float]:
        """The radius of a round shape (a disk's, an annulus's outer one), None otherwise."""
        return None

    @property
    def size(self) -> float:
        """A length of the shape [m] that scales the round-off allowed in an overlap (the box's smaller side)."""
        (x0, y0), (x1, y1) = self.bbox()
        return min(x1 - x0, y1 - y0)

    def overlap_depth(self, other: "Shape") -> Optional[float]:
        """How far this shape and ``other`` interpenetrate [m] (<= 0 when apart
        or touching), or None when it is not known in closed form (the pair is
        then checked on the lattice points)."""
        return None

    # -- lattice -----------------------------------------------------------------
    def lattice_points(self, dx: float) -> np.ndarray:
        """The (N, 2) unturned lattice points [m] at spacing ``dx``, row-major
        (here: the inside test; TooMany past the limit)."""
        return turned_points(self, 0.0, dx)

    def lattice_count(self, dx: float) -> int:
        """How many points :meth:`lattice_points` has (TooMany past the limit)."""
        return len(self.lattice_points(dx))


def shape_section(name: str) -> str:
    """The settings section (:mod:`sphpetsc.settings`) of shape ``name``."""
    return f"bodies[shape={name}]"


def shape_record(name: str, *settings: Setting, base: type = Shape) -> type:
    """The base class of shape ``name``: its ``settings`` declared once (section
    :func:`shape_section`, read by ``name``) and a frozen keyword-only record
    with a field per setting and ``to_dict`` (:func:`~sphpetsc.settings.record_type`),
    a subclass of ``base``. A shape is ``class X(shape_record("x", ...))``."""
    declared = declare(shape_section(name), *(dataclasses.replace(s, used_by=(name,)) for s in settings))
    record = record_type(f"{name.title()}Settings", {s.name: s for s in declared}, base=base)
    record.name = name
    return record


def _corners(upper: Vec2, values: Mapping[str, Any]) -> Optional[str]:
    lower = values["lower"]
    for c, axis in enumerate("xy"):
        if not upper[c] > lower[c]:
            return (f"must exceed lower in {axis} (got lower={list(lower)}, upper={list(upper)}); "
                    f"swap or fix the corners")
    return None


def inner_below_outer(inner: float, values: Mapping[str, Any]) -> Optional[str]:
    outer = values["outer_radius"]
    if not inner < outer:
        return f"must be below outer_radius (got {inner!r} >= {outer!r}); swap them or fix one"
    return None


def _vector(name: str, help: str, **kw: Any) -> Setting:
    return Setting(name, "vector", help, unit="m", length=2, **kw)


def _length(name: str, help: str, **kw: Any) -> Setting:
    return Setting(name, "float", help, unit="m", low=0.0, low_open=True, **kw)


class _Round(Shape):
    """A disk-like shape: its ``centre`` and ``reach``; the lattice anchored at the centre."""

    round = True

    def bbox(self) -> tuple[Vec2, Vec2]:
        (cx, cy), r = self.centre, self.reach
        return (cx - r, cy - r), (cx + r, cy + r)

    def anchor(self) -> np.ndarray:
        return np.asarray(self.centre, dtype=np.float64)

    def _r2(self, points: np.ndarray) -> np.ndarray:
        return np.sum(np.square(points - np.asarray(self.centre)), axis=1)

    def overlap_depth(self, other: Shape) -> Optional[float]:
        if other.round:  # two round shapes, an annulus by its outer circle
            d = math.hypot(self.centre[0] - other.centre[0], self.centre[1] - other.centre[1])
            return self.reach + other.reach - d
        if isinstance(other, Rectangle):
            cx, cy = self.centre
            nx = min(max(cx, other.lower[0]), other.upper[0])
            ny = min(max(cy, other.lower[1]), other.upper[1])
            return self.reach - math.hypot(cx - nx, cy - ny)
        return None


@SHAPES.register
class Disk(shape_record("disk", _vector("centre", "the disk's centre [x, y]"), _length("radius", "the disk's radius"),
                        base=_Round)):
    """A disk: the points closer to ``centre`` than ``radius``."""

    @property
    def reach(self) -> float:
        return self.radius

    @property
    def area(self) -> float:
        return math.pi * self.radius ** 2

    @property
    def size(self) -> float:
        return 2 * self.radius

    def contains(self, points: np.ndarray) -> np.ndarray:
        return self._r2(points) < self.radius ** 2

    def lattice_points(self, dx: float) -> np.ndarray:
        return disk_points(self.centre, self.radius, dx)

    def lattice_count(self, dx: float) -> int:
        return int(2 * 2 * disk_half_rows(self.radius, dx).sum())


@SHAPES.register
class Rectangle(shape_record("rectangle", _vector("lower", "the lower-left corner [x, y]"),
                             _vector("upper", "the upper-right corner [x, y]", check=_corners))):
    """An axis-aligned rectangle: the points strictly between ``lower`` and ``upper``."""

    def bbox(self) -> tuple[Vec2, Vec2]:
        return self.lower, self.upper

    @property
    def area(self) -> float:
        return (self.upper[0] - self.lower[0]) * (self.upper[1] - self.lower[1])

    def anchor(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=np.float64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        return np.all((points > np.asarray(self.lower)) & (points < np.asarray(self.upper)), axis=1)

    def overlap_depth(self, other: Shape) -> Optional[float]:
        if not isinstance(other, Rectangle):
            return None  # a round shape knows its overlap with a rectangle
        ox = min(self.upper[0], other.upper[0]) - max(self.lower[0], other.lower[0])
        oy = min(self.upper[1], other.upper[1]) - max(self.lower[1], other.lower[1])
        return min(ox, oy)

    def lattice_points(self, dx: float) -> np.ndarray:
        return box_points(self.lower, self.upper, dx)

    def lattice_count(self, dx: float) -> int:
        nx, ny = box_counts(self.lower, self.upper, dx)
        return nx * ny


@SHAPES.register
class Annulus(shape_record("annulus", _vector("centre", "the annulus's centre [x, y]"),
                           _length("inner_radius", "the inner radius", check=inner_below_outer),
                           _length("outer_radius", "the outer radius"), base=_Round)):
    """A ring: the points at distance r from ``centre`` with inner_radius <= r < outer_radius."""

    @property
    def reach(self) -> float:
        return self.outer_radius

    @property
    def area(self) -> float:
        return math.pi * (self.outer_radius ** 2 - self.inner_radius ** 2)

    @property
    def size(self) -> float:
        return self.outer_radius - self.inner_radius

    def contains(self, points: np.ndarray) -> np.ndarray:
        r2 = self._r2(points)
        return (r2 >= self.inner_radius ** 2) & (r2 < self.outer_radius ** 2)

    def lattice_points(self, dx: float) -> np.ndarray:
        pts = disk_points(self.centre, self.outer_radius, dx)
        cx, cy = self.centre
        return pts[np.square(pts[:, 0] - cx) + np.square(pts[:, 1] - cy) >= self.inner_radius ** 2]

    def lattice_count(self, dx: float) -> int:
        # the inner disk's points are a subset of the outer's (one lattice)
        return int(2 * 2 * (disk_half_rows(self.outer_radius, dx).sum() - disk_half_rows(self.inner_radius, dx).sum()))


class Outlined(Shape):
    """A shape given by its outline (:meth:`outline`, the (E, 2, 2) boundary
    edges [m]): the points inside it by the even-odd rule; the lattice by the inside test."""

    def outline(self) -> np.ndarray:
        raise NotImplementedError

    def bbox(self) -> tuple[Vec2, Vec2]:
        corners = self.outline().reshape(-1, 2)
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        return (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1]))

    def contains(self, points: np.ndarray) -> np.ndarray:
        return inside_outline(points, self.outline())


@SHAPES.register
class Polygon(shape_record("polygon", Setting("vertices", "pairs", "the counter-clockwise vertices [[x, y], ...]",
                                              unit="m"), base=Outlined)):
    """A simple polygon through ``vertices`` (counter-clockwise); its lattice anchored at the first vertex."""

    @classmethod
    def build(cls, values: dict[str, Any], path: str, base: Path) -> Shape:
        check_polygon(values["vertices"], f"{path}.vertices")
        return super().build(values, path, base)

    def outline(self) -> np.ndarray:
        return polygon_outline(self.vertices)

    @property
    def area(self) -> float:
        return polygon_area(self.vertices)

    def anchor(self) -> np.ndarray:
        return np.asarray(self.vertices[0], dtype=np.float64)


@SHAPES.register
class Mesh(shape_record("mesh", Setting("file", "str", "the mesh file's path (relative to the case file)"),
                        Setting("scale", "float", "the factor to metres of the mesh's coordinates", default=1.0,
                                unit="-", low=0.0, low_open=True),
                        Setting("offset", "vector", "the shift [x, y(, z)] added after scaling (the mesh's "
                                "dimension)", unit="m", default=(0.0, 0.0)),
                        base=Outlined)):
    """The union of the triangle and quad cells of a 2D mesh ``file``, or of
    the tetrahedra and hexahedra of a 3D one (any format meshio reads, held
    as an absolute path) with its coordinates times ``scale`` plus
    ``offset`` (the default: none in either); its lattice anchored at the
    lower corner of its box, square in 2D, cubic in 3D."""

    dim = None  # the file's (``space``)

    @classmethod
    def build(cls, values: dict[str, Any], path: str, base: Path) -> Shape:
        file = str((base / values["file"]).resolve())
        space = mesh_dimension(file, f"{path}.file")  # read the file now: a bad one is an error of the case
        shift = cls.SETTINGS["offset"]
        offset = values[shift.name]
        if offset == shift.default:
            offset = (0.0,) * space
        elif len(offset) != space:
            raise CaseError(f"{path}.{shift.name}: expected {space} numbers for a {space}D mesh (got "
                            f"{len(offset)}); give {shift.help} in m")
        mesh = cls(**{**values, "file": file, shift.name: tuple(offset)})._at(path)
        mesh._geometry()
        return mesh

    @property
    def space(self) -> int:
        return mesh_dimension(self.file, f"{self._path}.file")

    def _geometry(self) -> tuple[np.ndarray, float]:
        field = f"{self._path}.file"
        if self.space == 3:
            return volume_mesh_surface(self.file, self.scale, self.offset, field)
        return mesh_outline(self.file, self.scale, self.offset, field)

    def outline(self) -> np.ndarray:
        return self._geometry()[0]

    @property
    def area(self) -> float:
        """The area [m^2] of a 2D mesh, the volume [m^3] of a 3D one."""
        return self._geometry()[1]

    @property
    def volume(self) -> float:
        return self._geometry()[1]

    def bbox(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        corners = self.outline().reshape(-1, self.space)
        return tuple(map(float, corners.min(axis=0))), tuple(map(float, corners.max(axis=0)))

    def contains(self, points: np.ndarray) -> np.ndarray:
        if self.space == 3:
            return inside_surface(points, self.outline())
        return inside_outline(points, self.outline())

    def lattice_points(self, dx: float) -> np.ndarray:
        return cubic_points(self, dx) if self.space == 3 else turned_points(self, 0.0, dx)

    def anchor(self) -> np.ndarray:
        return np.asarray(self.bbox()[0], dtype=np.float64)


class _RightHalf(Shape):
    """The half x > centre_x of a round shape (the shape's own methods, cut):
    the meridian section of a solid of revolution about the line x =
    centre_x, e.g. a sphere's (a ``half_disk`` centred on the axis of an
    axisymmetric case, docs/GEOMETRY.md). Its lattice is the full shape's
    points right of the centre (rows at x = centre_x + (i + 0.5) dx, i >= 0),
    so a half shape centred on the axis has its first row at r = dx / 2; two
    bodies' overlap is checked on the lattice points."""

    round = False

    def bbox(self) -> tuple[Vec2, Vec2]:
        (x0, y0), (x1, y1) = super().bbox()
        return (self.centre[0], y0), (x1, y1)

    @property
    def area(self) -> float:
        return 0.5 * super().area

    @property
    def size(self) -> float:
        return Shape.size.fget(self)

    def contains(self, points: np.ndarray) -> np.ndarray:
        return super().contains(points) & (points[:, 0] > self.centre[0])

    def overlap_depth(self, other: Shape) -> Optional[float]:
        return None

    def lattice_points(self, dx: float) -> np.ndarray:
        pts = super().lattice_points(dx)
        return pts[pts[:, 0] > self.centre[0]]

    def lattice_count(self, dx: float) -> int:
        return super().lattice_count(dx) // 2  # the full shape's lattice is symmetric about x = centre_x


@SHAPES.register
class HalfDisk(_RightHalf, shape_record("half_disk", _vector("centre", "the centre [x, y] of the disk it is half of"),
                                        _length("radius", "the radius"), base=Disk)):
    """The half x > centre_x of a disk (a sphere's section in (r, z) when centred on the axis)."""


@SHAPES.register
class HalfAnnulus(_RightHalf, shape_record("half_annulus",
                                           _vector("centre", "the centre [x, y] of the annulus it is half of"),
                                           _length("inner_radius", "the inner radius", check=inner_below_outer),
                                           _length("outer_radius", "the outer radius"), base=Annulus)):
    """The half x > centre_x of an annulus (a spherical shell's section in (r, z) when centred on the axis)."""
