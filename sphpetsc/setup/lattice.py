"""Lattice generation of bodies into particles (a square lattice in 2D, cubic in 3D).

A 3D shape's lattice is :func:`cubic_points`: the cubic lattice of spacing
dx anchored at the shape's anchor, offset by half a spacing, its points
inside the shape. In 2D a body is filled with the points of a square lattice of spacing dx whose
cells are aligned with the body's *anchor* (its shape's reference point)
and offset by half a spacing; each shape of :data:`sphpetsc.setup.shapes.SHAPES`
says which points are its own:

* disk: ``centre + ((i + 0.5) dx, (j + 0.5) dx)`` with distance from the
  centre ``< radius`` (the lattice is symmetric about both axes through
  the centre);
* rectangle: ``lower + ((i + 0.5) dx, (j + 0.5) dx)`` strictly inside
  ``upper`` (a 2 mm x 50 mm plate at dx = 0.1 mm gives exactly 20 x 500);
* annulus: the disk lattice of ``outer_radius`` without its points closer
  to the centre than ``inner_radius``;
* polygon and mesh: the lattice anchored at the polygon's first vertex
  (the mesh's lower-left bounding-box corner), keeping the points inside
  the outline (the shape's ``contains``).

A body's ``lattice_angle`` (``rotation = <degrees>`` in the case file)
turns its lattice about the same anchor (a disk's or annulus's centre, a
rectangle's ``lower``): the points are anchor + R(angle) ((i + 0.5) dx,
(j + 0.5) dx) inside the shape, in rows of increasing j
(:func:`turned_points`). An unturned disk, annulus or rectangle is counted
row by row in closed form (the shape's ``lattice_count`` and
``lattice_points``, built from :func:`axis_count`, :func:`disk_half_rows`,
:func:`disk_points`, :func:`box_counts`, :func:`box_points`); every other
body is counted by building its points in blocks of rows.

A body's velocity is its uniform ``velocity`` plus, when given, the rigid
spin omega x (x - centre) of ``rotation`` and the radial field
u = -speed radius (x - centre) / r^2 of ``radial`` (:func:`initial_velocity`).

Two bodies that touch (e.g. a disk resting on a plate) therefore get
particles exactly dx apart across the contact, never closer.

Particle order is deterministic: body order, then row-major (rows of
increasing y, x increasing within a row; in the lattice's own axes when it
is turned). Counting (:func:`lattice_count`,
:func:`check_body`) is done row by row without building the points, so the
case validation (:func:`sphpetsc.setup.bodies.parse_bodies`) can use the same code cheaply.

This module reads a body's ``name``, ``geometry`` (a shape of
:mod:`sphpetsc.setup.shapes`), ``lattice_angle``, ``velocity``, ``rotation``,
``radial`` and ``material``, and ``numerics``, ``bodies``, ``materials``
and ``material_id`` of a case; it imports neither the shapes (which import
it) nor the case parser.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from sphpetsc.errors import CaseError
from sphpetsc.settings import Setting, declare


__all__ = ["MAX_PARTICLES_PER_BODY", "TooMany", "lattice", "lattice_count", "check_body", "body_points",
           "lattice_anchor", "initial_velocity", "turned_points", "axis_count", "disk_half_rows", "disk_points",
           "box_counts", "box_points"]

#: a body with more lattice points than this is refused (a typo in dx)
MAX_PARTICLES_PER_BODY = 10**9
#: beyond this many points along one axis the count is not attempted
_MAX_AXIS = 10**12
#: lattice candidates tested at once when a body's points are built in blocks of rows
_BLOCK = 1 << 20


declare("numerics", Setting("dx", "float", "the particle spacing of the bodies' square lattices", unit="m",
                            low=0.0, low_open=True))


class TooMany(Exception):
    """A lattice of about ``estimate`` points, more than MAX_PARTICLES_PER_BODY
    (raised by the counting code; :func:`lattice_count` turns it into a CaseError
    naming the body)."""

    def __init__(self, estimate: float):
        super().__init__(estimate)
        self.estimate = estimate


def axis_count(lo: float, hi: float, dx: float) -> int:
    """How many i >= 0 have ``lo + (i + 0.5) dx < hi`` (the exact predicate)."""
    q = (hi - lo) / dx
    if not math.isfinite(q) or q > _MAX_AXIS:
        raise TooMany(q)
    n = max(0, math.ceil(q - 0.5))
    while n > 0 and not (lo + (n - 1 + 0.5) * dx < hi):
        n -= 1
    while lo + (n + 0.5) * dx < hi:
        n += 1
    return n


def box_counts(lower: Sequence[float], upper: Sequence[float], dx: float) -> tuple[int, int]:
    """(nx, ny): the columns and rows of the lattice ``lower + ((i + 0.5) dx,
    (j + 0.5) dx)`` strictly below ``upper``; TooMany beyond the limit."""
    (x0, y0), (x1, y1) = lower, upper
    ny = axis_count(y0, y1, dx)
    if ny == 0:
        return 0, 0
    nx = axis_count(x0, x1, dx)
    if nx * ny > MAX_PARTICLES_PER_BODY:
        raise TooMany(float(nx * ny))
    return nx, ny


def box_points(lower: Sequence[float], upper: Sequence[float], dx: float) -> np.ndarray:
    """The (nx ny, 2) points of :func:`box_counts`' lattice, row-major."""
    nx, ny = box_counts(lower, upper, dx)
    (x0, y0) = lower
    ox = x0 + (np.arange(nx, dtype=np.float64) + 0.5) * dx
    oy = y0 + (np.arange(ny, dtype=np.float64) + 0.5) * dx
    pts = np.empty((ny, nx, 2), dtype=np.float64)
    pts[:, :, 0] = ox[None, :]
    pts[:, :, 1] = oy[:, None]
    return pts.reshape(-1, 2)


def disk_half_rows(radius: float, dx: float) -> np.ndarray:
    """For rows k = 0, 1, ... at |offset y| = (k + 0.5) dx, the number c_k of
    i >= 0 with ((i + 0.5) dx)^2 + ((k + 0.5) dx)^2 < radius^2. A row at
    that |y| holds 2 c_k points (i = -c_k .. c_k - 1)."""
    q = radius / dx
    estimate = math.pi * q * q if math.isfinite(q) else math.inf
    if not math.isfinite(estimate) or estimate > 1.01 * MAX_PARTICLES_PER_BODY + 100:
        raise TooMany(estimate)
    r2 = radius * radius
    nrow = axis_count(0.0, radius, dx)
    oy = (np.arange(nrow, dtype=np.float64) + 0.5) * dx
    oy2 = oy * oy
    w = np.sqrt(np.maximum(r2 - oy2, 0.0))
    c = np.maximum(np.ceil(w / dx - 0.5), 0.0).astype(np.int64)

    def inside(i: np.ndarray) -> np.ndarray:
        ox = (i + 0.5) * dx
        return ox * ox + oy2 < r2

    # the analytic guess is off by at most one point at the edge (round-off)
    down = (c > 0) & ~inside(c - 1)
    c = c - down
    c = c + inside(c)
    return c


def disk_points(centre: Sequence[float], radius: float, dx: float) -> np.ndarray:
    """The (N, 2) lattice points of a disk, row-major."""
    # rows of increasing y: k = nrow-1 .. 0 below the centre, 0 .. nrow-1 above
    c = disk_half_rows(radius, dx)
    k = np.arange(c.size, dtype=np.int64)
    row_j = np.concatenate([-(k[::-1] + 1), k])          # j with offset (j + 0.5) dx
    row_c = np.concatenate([c[::-1], c])
    counts = 2 * row_c
    total = int(counts.sum())
    starts = np.cumsum(counts) - counts
    local = np.arange(total, dtype=np.int64) - np.repeat(starts, counts)
    i = local - np.repeat(row_c, counts)                  # -c .. c-1
    j = np.repeat(row_j, counts)
    cx, cy = centre
    pts = np.empty((total, 2), dtype=np.float64)
    pts[:, 0] = cx + (i + 0.5) * dx
    pts[:, 1] = cy + (j + 0.5) * dx
    return pts


def turned_points(shape: Any, angle: float, dx: float) -> np.ndarray:
    """The (N, 2) points [m] of the lattice anchor + R ((i + 0.5) dx, (j + 0.5) dx)
    (R: ``angle`` degrees about the shape's ``anchor()``) inside ``shape``
    (its ``contains``), rows of increasing j; TooMany when the shape's area
    holds more than MAX_PARTICLES_PER_BODY cells. Any shape's lattice, and an
    outlined shape's even unturned."""
    estimate = shape.area / (dx * dx)
    if not math.isfinite(estimate) or estimate > 1.01 * MAX_PARTICLES_PER_BODY + 100:
        raise TooMany(estimate)
    angle = math.radians(angle)
    turn = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    anchor = shape.anchor()
    (x0, y0), (x1, y1) = shape.bbox()
    corners = (np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]]) - anchor) @ turn  # in the lattice's axes
    lo = np.floor(corners.min(axis=0) / dx - 0.5).astype(np.int64)
    hi = np.ceil(corners.max(axis=0) / dx - 0.5).astype(np.int64)
    i = np.arange(lo[0], hi[0] + 1)
    if (hi - lo + 1).prod() > _MAX_AXIS:
        raise TooMany(estimate)
    rows = max(1, _BLOCK // len(i))
    blocks = []
    for j0 in range(int(lo[1]), int(hi[1]) + 1, rows):
        j = np.arange(j0, min(j0 + rows, int(hi[1]) + 1))
        offsets = np.empty((len(j), len(i), 2))
        offsets[:, :, 0] = (i[None, :] + 0.5) * dx
        offsets[:, :, 1] = (j[:, None] + 0.5) * dx
        pts = anchor + offsets.reshape(-1, 2) @ turn.T
        blocks.append(pts[shape.contains(pts)])
    return np.concatenate(blocks)


def cubic_points(shape: Any, dx: float) -> np.ndarray:
    """The (N, 3) points [m] of the cubic lattice anchor + ((i + 0.5) dx,
    (j + 0.5) dx, (k + 0.5) dx) (the shape's ``anchor()``) inside ``shape``
    (its ``contains``), in layers of increasing k, rows of increasing j, x
    fastest; TooMany when the shape's volume holds more than
    MAX_PARTICLES_PER_BODY cells. A 3D shape's lattice."""
    estimate = shape.volume / (dx * dx * dx)
    if not math.isfinite(estimate) or estimate > 1.01 * MAX_PARTICLES_PER_BODY + 100:
        raise TooMany(estimate)
    anchor = shape.anchor()
    lo_box, hi_box = (np.asarray(c, dtype=np.float64) for c in shape.bbox())
    lo = np.floor((lo_box - anchor) / dx - 0.5).astype(np.int64)
    hi = np.ceil((hi_box - anchor) / dx - 0.5).astype(np.int64)
    if (hi - lo + 1).prod() > _MAX_AXIS:
        raise TooMany(estimate)
    i, j = np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1)
    layer = np.empty((len(j), len(i), 3))
    layer[:, :, 0] = anchor[0] + (i[None, :] + 0.5) * dx
    layer[:, :, 1] = anchor[1] + (j[:, None] + 0.5) * dx
    layer = layer.reshape(-1, 3)
    layers = max(1, _BLOCK // len(layer))
    blocks = []
    for k0 in range(int(lo[2]), int(hi[2]) + 1, layers):
        k = np.arange(k0, min(k0 + layers, int(hi[2]) + 1))
        pts = np.tile(layer, (len(k), 1))
        pts[:, 2] = anchor[2] + np.repeat((k + 0.5) * dx, len(layer))
        blocks.append(pts[shape.contains(pts)])
    return np.concatenate(blocks)


def _lattice(body: Any, dx: float, count: bool):
    geometry, angle = body.geometry, body.lattice_angle
    if angle:
        pts = turned_points(geometry, angle, dx)
        return len(pts) if count else pts
    return geometry.lattice_count(dx) if count else geometry.lattice_points(dx)


def lattice_count(body: Any, dx: float) -> int:
    """Number of lattice particles of ``body`` at spacing ``dx`` (no points are
    built for an unturned disk, annulus or rectangle). Raises CaseError if the
    body would have more than MAX_PARTICLES_PER_BODY particles."""
    try:
        return _lattice(body, dx, count=True)
    except TooMany as e:
        raise CaseError(
            f"bodies.{body.name}: about {e.estimate:.3g} particles at dx={dx!r}, more than the "
            f"limit of {MAX_PARTICLES_PER_BODY:.0e} per body; increase numerics.dx or make the body smaller"
        ) from None


def check_body(body: Any, dx: float) -> int:
    """The particle count of ``body`` at ``dx``; CaseError if it has none (or
    too many). The one check used by both the case validation and
    :func:`lattice`."""
    n = lattice_count(body, dx)
    if n == 0:
        raise CaseError(
            f"bodies.{body.name}: no particles at dx={dx!r}; "
            f"make it larger than dx or decrease numerics.dx"
        )
    return n


def body_points(body: Any, dx: float) -> np.ndarray:
    """The (N, 2) float64 lattice positions (m) of one body, row-major."""
    check_body(body, dx)
    return _lattice(body, dx, count=False)


def lattice_anchor(body: Any) -> np.ndarray:
    """The point [m] a body's lattice is aligned with and turned about."""
    return body.geometry.anchor()


def initial_velocity(body: Any, x: np.ndarray, power: int = 1) -> np.ndarray:
    """The (N, dim) initial velocity [m/s] of ``body`` at its points ``x`` [m]:
    ``velocity`` + omega x (x - c) (``rotation``) + u_r = -speed (radius /
    r)^power (``radial``: the incompressible collapse field, div u = 0, of a
    cylinder with power 1, of a sphere with 2: the geometry mode's radial_power)."""
    u = np.tile(np.asarray(body.velocity, dtype=np.float64), (len(x), 1))
    if body.rotation is not None:
        (cx, cy), omega = body.rotation
        u[:, 0] -= omega * (x[:, 1] - cy)
        u[:, 1] += omega * (x[:, 0] - cx)
    if body.radial is not None:
        centre, speed, radius = body.radial
        d = x - np.array(centre)
        r2 = np.einsum("ij,ij->i", d, d)
        if np.any(r2 == 0.0):
            raise CaseError(f"bodies.{body.name}.radial: a particle sits on the centre, where u_r = -speed "
                            f"radius / r is infinite; move the centre off the lattice or use an annulus")
        u -= (speed * radius ** power / r2 ** (0.5 * (power + 1)))[:, None] * d
    return u


def lattice(case: Any) -> dict[str, np.ndarray]:
    """Particles of all bodies of ``case``.

    Keys: ``x`` (N, dim) m, ``u`` (N, dim) m/s (:func:`initial_velocity`), ``m`` (N,)
    = rho0 dx^dim (the geometry mode's particle_mass: kg per unit thickness in
    2D; rho0 r dx^2 per radian axisymmetric), ``rho0`` (N,) kg/m^3, ``h0`` (N,) m =
    case.numerics.h0, ``mat`` (N,) int32 material id (index into
    case.materials), ``body`` (N,) int32 body index, ``gid`` (N,) int64 =
    arange(N). Order: body order, then row-major within a body.
    """
    dx = float(case.numerics.dx)
    xs, us, rhos, mats, bids = [], [], [], [], []
    for b, body in enumerate(case.bodies):
        pts = body_points(body, dx)
        n = pts.shape[0]
        mid = case.material_id(body.material)
        xs.append(pts)
        us.append(initial_velocity(body, pts, case.numerics.mode.radial_power))
        rhos.append(np.full(n, case.materials[mid].rho0, dtype=np.float64))
        mats.append(np.full(n, mid, dtype=np.int32))
        bids.append(np.full(n, b, dtype=np.int32))
    dim = case.numerics.mode.dim
    x = np.concatenate(xs) if xs else np.empty((0, dim))
    u = np.ascontiguousarray(np.concatenate(us)) if us else np.empty((0, dim))
    rho0 = np.concatenate(rhos) if rhos else np.empty(0)
    n = x.shape[0]
    return {
        "x": x,
        "u": u,
        "m": case.numerics.mode.particle_mass(rho0, dx, x),
        "rho0": rho0,
        "h0": np.full(n, case.numerics.h0, dtype=np.float64),
        "mat": np.concatenate(mats) if mats else np.empty(0, np.int32),
        "body": np.concatenate(bids) if bids else np.empty(0, np.int32),
        "gid": np.arange(n, dtype=np.int64),
    }
