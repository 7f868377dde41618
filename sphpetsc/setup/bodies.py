"""The bodies of a case: :class:`Body` and the ``[[bodies]]`` tables.

A body is a name, a material (by name), a geometry (an instance of one of
the shapes of :data:`sphpetsc.setup.shapes.SHAPES`, whose own settings it
was read from) and its initial velocity: a uniform ``velocity`` plus,
optionally, a rigid spin ``rotation = {centre, omega}`` and the radial field
``radial = {centre, speed, radius}`` (u_r = -speed radius / r). A number
``rotation = <degrees>`` instead turns the body's lattice
(``lattice_angle``, :mod:`sphpetsc.setup.lattice`).

The settings every body has are declared once here (section ``bodies``,
with the tables ``bodies.rotation`` and ``bodies.radial``); each shape
declares its own (:func:`sphpetsc.setup.shapes.shape_record`). From them come
:func:`parse_bodies` (the case parser's ``[[bodies]]``), its one-line
errors, :func:`reference` (the reference tables) and
:func:`bodies_json_schema` (one ``[[bodies]]`` entry's JSON Schema).
:func:`check_overlaps` refuses bodies that overlap, on :class:`BodyPoints`
(each body's lattice points, built once).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from sphpetsc.errors import describe, fail, quote
from sphpetsc.settings import Setting, as_float, check_name, declare, key_path, read_section, table
from sphpetsc.setup import shapes
from sphpetsc.setup import solids  # noqa: F401  (registers the 3D shapes)
from sphpetsc.setup.lattice import body_points, check_body
from sphpetsc.setup.shapes import Shape

__all__ = ["Body", "TableSetting", "BodyPoints", "parse_bodies", "check_overlaps", "body_settings", "body_keys",
           "bodies_json_schema", "reference", "BODY_SETTINGS"]

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class TableSetting(Setting):
    """A setting whose value is a table of its own settings ``keys`` (absent:
    None; read with :func:`~sphpetsc.settings.read_section`, so an unknown or
    missing key is named), or, when ``number`` says what one means, a number
    instead (in ``number_unit``). ``form`` shows how to write it."""

    keys: tuple[Setting, ...] = ()
    form: str = ""
    number: str = ""
    number_unit: str = ""

    def __post_init__(self) -> None:
        if self.kind != "table":
            raise TypeError(f"setting {self.name}: a TableSetting's kind is 'table', not {self.kind!r}")

    @property
    def settings(self) -> dict[str, Setting]:
        return {s.name: s for s in self.keys}

    def read(self, tbl: Mapping, path: str) -> Any:
        """None when absent; a float when ``number`` and a number is given; the
        table's values (name -> value) otherwise."""
        field = f"{path}.{self.name}"
        if self.name not in tbl:
            return None
        value = tbl[self.name]
        if self.number and isinstance(value, (int, float)) and not isinstance(value, bool):
            return as_float(value, field)
        return read_section(table(value, field, f"write {self.name} = {self.form}"), field, self.settings)

    def json_schema(self) -> dict:
        obj = {"type": "object", "description": self.help, "additionalProperties": False,
               "properties": {s.name: s.json_schema() for s in self.keys},
               "required": [s.name for s in self.keys if s.required]}
        if not self.number:
            return obj
        return {"description": f"{self.number} [{self.number_unit}], or {self.help}",
                "oneOf": [{"type": "number", "description": f"{self.number} [{self.number_unit}]"}, obj]}

    def reference_row(self) -> tuple[str, ...]:
        keys = "{" + ", ".join(s.name for s in self.keys) + "}"
        what = f"{self.number} [{self.number_unit}], or {self.help} (table below)" if self.number else \
            f"{self.help} (table below)"
        return (f"`{self.name}`", "number or table" if self.number else "table", self.number_unit, keys,
                "none", ", ".join(self.used_by) or "all", what)


_ROTATION_KEYS = declare(
    "bodies.rotation",
    Setting("centre", "vector", "the spin centre [x, y]", unit="m", length=2),
    Setting("omega", "float", "the angular velocity (counter-clockwise > 0)", unit="rad/s"))
_RADIAL_KEYS = declare(
    "bodies.radial",
    Setting("centre", "vector", "the collapse centre [x, y(, z)]", unit="m"),
    Setting("speed", "float", "the inward speed at the radius (outward < 0)", unit="m/s"),
    Setting("radius", "float", "the reference radius (where the inward speed is speed)", unit="m", low=0.0,
            low_open=True))

#: the settings of every body (section ``bodies``), in the order they are read
BODY_SETTINGS: dict[str, Setting] = {s.name: s for s in declare(
    "bodies",
    Setting("name", "str", "the body's name, unique in the case (letters, digits, '_' and '-')"),
    Setting("shape", "choice", "the body's shape", choices=shapes.SHAPES),
    Setting("material", "str", "the body's material: a built-in one or a [materials.NAME] table"),
    Setting("velocity", "vector", "the initial velocity [ux, uy(, uz)]", default="zero", unit="m/s"),
    TableSetting("rotation", "table", "a rigid spin {centre, omega} added to the initial velocity", default=None,
                 keys=_ROTATION_KEYS, number="the angle that turns the body's lattice about its anchor",
                 number_unit="degrees",
                 form="{centre = [x, y], omega = rad/s} (a rigid spin) or a number of degrees (turns the lattice)"),
    TableSetting("radial", "table", "the incompressible radial field u_r = -speed radius / r (axisymmetric and 3D: "
                 "a sphere's, -speed (radius / r)^2) added to the initial velocity", default=None, keys=_RADIAL_KEYS,
                 form="{centre = [x, y(, z)], speed = m/s, radius = m}"))}


@dataclass(frozen=True, init=False)
class Body:
    """A body: ``name``, ``material`` (by name), ``geometry`` (a shape of
    :data:`~sphpetsc.setup.shapes.SHAPES`; ``shape`` is its name) and the
    initial velocity [m/s]: ``velocity`` plus, optionally, a rigid spin
    ``rotation`` = (centre, omega [rad/s]) and the incompressible radial field
    ``radial`` = (centre, speed, radius): u_r = -speed radius / r.
    ``lattice_angle`` [degrees] turns the body's lattice (``rotation =
    <degrees>`` in the case file).

    The shape's settings read as the body's own attributes (``body.radius``
    of a disk, ``body.vertices`` of a polygon, ...); another shape's
    (``body.radius`` of a rectangle) are None. ``Body(name=, material=,
    shape="disk", centre=..., radius=...)`` builds the geometry from the
    shape's settings (unchecked: :func:`parse_bodies` checks them)."""

    name: str
    material: str
    geometry: Shape
    velocity: Vec2 = (0.0, 0.0)
    lattice_angle: float = 0.0
    rotation: Optional[tuple[Vec2, float]] = None
    radial: Optional[tuple[tuple[float, ...], float, float]] = None

    def __init__(self, *, name: str, material: str, geometry: Optional[Shape] = None, shape: Optional[str] = None,
                 velocity: Vec2 = (0.0, 0.0), lattice_angle: float = 0.0,
                 rotation: Optional[tuple[Vec2, float]] = None,
                 radial: Optional[tuple[tuple[float, ...], float, float]] = None, **settings: Any) -> None:
        if geometry is None:
            if shape is None:
                raise TypeError("Body: give a geometry, or a shape name and its settings")
            geometry = shapes.SHAPES.get(shape, f"bodies.{name}.shape")(**settings)._at(f"bodies.{name}")
        elif settings or shape not in (None, geometry.name):
            raise TypeError(f"Body: give a geometry or a shape name and its settings, not both "
                            f"(shape={shape!r}, settings {sorted(settings)})")
        for key, value in (("name", name), ("material", material), ("geometry", geometry), ("velocity", velocity),
                           ("lattice_angle", lattice_angle), ("rotation", rotation), ("radial", radial)):
            object.__setattr__(self, key, value)

    def __getattr__(self, key: str) -> Any:
        # only called for what the class lacks: the settings of the shape
        geometry = self.__dict__.get("geometry") if not key.startswith("_") else None
        if geometry is not None:
            if key in geometry.SETTINGS:
                return getattr(geometry, key)
            if any(key in cls.SETTINGS for _, cls in shapes.SHAPES.items()):
                return None
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")

    @property
    def shape(self) -> str:
        """The name of the body's shape ("disk", "rectangle", ...)."""
        return self.geometry.name

    @property
    def reach(self) -> Optional[float]:
        """The radius of a round body (a disk's, an annulus's outer one), None otherwise."""
        return self.geometry.reach

    @property
    def round(self) -> bool:
        """Whether the body is round (a disk or an annulus)."""
        return self.geometry.round

    def bbox(self) -> tuple[Vec2, Vec2]:
        """Bounding box ((xmin, ymin), (xmax, ymax)) of the geometric shape."""
        return self.geometry.bbox()

    @property
    def area(self) -> float:
        """Geometric area (m^2, per unit thickness)."""
        return self.geometry.area

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean (N,): which (N, 2) points [m] lie in the body's shape."""
        return self.geometry.contains(points)

    def to_dict(self) -> dict[str, Any]:
        """The body as the case file writes it (every output stores it)."""
        d: dict[str, Any] = {"name": self.name, "shape": self.shape, "material": self.material,
                             "velocity": list(self.velocity), **self.geometry.to_dict()}
        if self.lattice_angle:
            d["rotation"] = self.lattice_angle
        if self.rotation is not None:
            d["rotation"] = {"centre": list(self.rotation[0]), "omega": self.rotation[1]}
        if self.radial is not None:
            d["radial"] = {"centre": list(self.radial[0]), "speed": self.radial[1], "radius": self.radial[2]}
        return d


# ----------------------------------------------------------------------------
# the settings


def body_settings(shape: Optional[str] = None) -> dict[str, Setting]:
    """The settings of every body, then (given its name) those of ``shape``."""
    own = shapes.SHAPES.get(shape).SETTINGS if shape is not None else {}
    return {**BODY_SETTINGS, **own}


def body_keys() -> tuple[str, ...]:
    """Every key a ``[[bodies]]`` table may have with some shape: the common
    ones, then each shape's (for ``--set bodies.NAME.KEY=...``)."""
    keys = list(BODY_SETTINGS)
    for _, cls in shapes.SHAPES.items():
        keys += [k for k in cls.SETTINGS if k not in keys]
    return tuple(keys)


def reference() -> list[tuple[str, tuple[Setting, ...]]]:
    """(title, settings) of the reference tables of ``[[bodies]]``: the settings
    every body has, its rotation and radial tables, then each shape's."""
    rotation, radial = BODY_SETTINGS["rotation"], BODY_SETTINGS["radial"]
    out = [("(every shape)", tuple(BODY_SETTINGS.values())),
           ("rotation = {" + ", ".join(s.name for s in rotation.keys) + "}", rotation.keys),
           ("radial = {" + ", ".join(s.name for s in radial.keys) + "}", radial.keys)]
    return out + [(f'shape = "{name}"', tuple(cls.SETTINGS.values())) for name, cls in shapes.SHAPES.items()]


def bodies_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one ``[[bodies]]`` entry: the
    common properties, ``shape`` one of the registered names, and per shape
    ``if shape is it then its properties (and the required ones)``; a key of
    no setting of the chosen shape is refused (``unevaluatedProperties``)."""
    props = {name: s.json_schema() for name, s in BODY_SETTINGS.items()}
    props["shape"]["enum"] = list(shapes.SHAPES.names())
    props["name"]["pattern"] = "^[A-Za-z0-9_][A-Za-z0-9_-]*$"
    cases = [{"if": {"properties": {"shape": {"const": name}}, "required": ["shape"]},
              "then": {"properties": {k: s.json_schema() for k, s in cls.SETTINGS.items()},
                       "required": [k for k, s in cls.SETTINGS.items() if s.required]}}
             for name, cls in shapes.SHAPES.items()]
    return {"type": "object", "description": "a body: the settings every body has, then its shape's",
            "properties": props, "required": [k for k, s in BODY_SETTINGS.items() if s.required],
            "allOf": cases, "unevaluatedProperties": False}


# ----------------------------------------------------------------------------
# the parser


def _shape(t: Mapping, p: str) -> type:
    """The shape class that ``p.shape`` names (the registry's one-line error otherwise)."""
    registry = shapes.SHAPES
    if "shape" not in t:
        raise fail(f"{p}.shape", f"required; give one of {', '.join(map(repr, registry.names()))}")
    return registry.get(t["shape"], f"{p}.shape")


def _material(t: Mapping, p: str, materials: Mapping[str, Any]) -> str:
    names = ", ".join(materials)
    if "material" not in t:
        raise fail(f"{p}.material", f"required; name a material ({names})")
    material = t["material"]
    if not isinstance(material, str):
        raise fail(f"{p}.material", f"expected a string, got {describe(material)}; name a material ({names})")
    if material not in materials:
        raise fail(f"{p}.material", f"unknown material {quote(material)}; known: {names}; "
                                    f"use one of those or define it in a [materials.NAME] table")
    return material


def _velocity(t: Mapping, p: str, dim: int) -> tuple[float, ...]:
    """The body's uniform initial velocity: dim components (zero when absent)."""
    setting = BODY_SETTINGS["velocity"]
    if setting.name not in t:
        return (0.0,) * dim
    velocity = setting.read(t, p)
    if len(velocity) != dim:
        raise fail(f"{p}.{setting.name}", f"expected {dim} numbers for a {dim}D case (got {len(velocity)}); "
                                          f"give {setting.help}")
    return velocity


def parse_bodies(raw: Any, materials: Mapping[str, Any], dx: float, base: Path = Path("."),
                 mode: Any = None) -> tuple[Body, ...]:
    """The bodies of the case's ``[[bodies]]`` array ``raw``, each checked
    (its settings, its material one of ``materials``, a shape of the
    geometry ``mode``'s dimension (default: 2D), a finite extent and a
    lattice of 1 .. MAX_PARTICLES_PER_BODY particles at ``dx``,
    :func:`~sphpetsc.setup.lattice.check_body`); a mesh ``file`` is read
    relative to ``base`` (the case file's folder). CaseError with one line
    naming the field otherwise. Overlaps are :func:`check_overlaps`'."""
    dim = 2 if mode is None else mode.dim
    if raw is None:
        raise fail("bodies", "at least one body is required; add a [[bodies]] table")
    if not isinstance(raw, (list, tuple)):
        raise fail("bodies", f"expected an array of tables, got {describe(raw)}; "
                             f"write each body as a [[bodies]] table with a name key")
    if not raw:
        raise fail("bodies", "at least one body is required; add a [[bodies]] table")
    every_key = body_keys()
    bodies: list[Body] = []
    seen: dict[str, int] = {}
    for k, entry in enumerate(raw):
        p0 = f"bodies[{k}]"
        t = table(entry, p0, "write each body as a [[bodies]] table")
        if "name" not in t:
            raise fail(f"{p0}.name", "required; give each body a unique name")
        name = check_name(t["name"], f"{p0}.name", "body")
        if name in seen:
            raise fail(f"{p0}.name", f"duplicate body name {quote(name)} (also bodies[{seen[name]}]); "
                                     f"give each body a unique name")
        seen[name] = k
        p = f"bodies.{name}"
        cls = _shape(t, p)
        if cls.dim not in (None, dim):
            fits = ", ".join(repr(n) for n, c in shapes.SHAPES.items() if c.dim in (None, dim))
            raise fail(f"{p}.shape", f"{cls.name!r} is a {cls.dim}D shape, this is a {dim}D case "
                                     f"(numerics.geometry); give one of {fits}")
        known = (*BODY_SETTINGS, *cls.SETTINGS)
        for key in t:
            if key not in known:
                if key in every_key:
                    raise fail(f"{p}.{key}", f"not a key of a {cls.name} (its keys: {', '.join(known)}); remove it")
                raise fail(key_path(p, key), f"unknown key; known keys for a {cls.name}: {', '.join(known)}")
        material = _material(t, p, materials)
        velocity = _velocity(t, p, dim)
        rotation = BODY_SETTINGS["rotation"].read(t, p)
        radial = BODY_SETTINGS["radial"].read(t, p)
        if dim != 2 and rotation is not None:
            raise fail(f"{p}.rotation", f"a 2D setting, this is a {dim}D case; remove it (turn a 3D box "
                                        f"with its own axis and angle)")
        if radial is not None:
            radial = (radial["centre"], radial["speed"], radial["radius"])
            if len(radial[0]) != dim:
                raise fail(f"{p}.radial.centre", f"expected {dim} numbers for a {dim}D case (got {len(radial[0])}); "
                                                 f"give [{', '.join('xyz'[:dim])}]")
        geometry = cls.read({key: t[key] for key in cls.SETTINGS if key in t}, p, base)
        if geometry.space != dim:  # a shape of its file's dimension (a mesh)
            raise fail(f"{p}.file", f"is a {geometry.space}D mesh, this is a {dim}D case (numerics.geometry); "
                                    f"give a {dim}D mesh")
        turned = isinstance(rotation, float)
        body = Body(name=name, material=material, geometry=geometry, velocity=velocity,
                    lattice_angle=rotation if turned else 0.0,
                    rotation=None if turned or rotation is None else (rotation["centre"], rotation["omega"]),
                    radial=radial)
        for lo, hi in zip(*body.bbox()):
            if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo)):
                raise fail(p, "extent too large to represent; give coordinates in metres")
        check_body(body, dx)
        bodies.append(body)
    return tuple(bodies)


class BodyPoints:
    """Each body's lattice points (:func:`~sphpetsc.setup.lattice.body_points`
    at ``dx``), built once for the checks that need them (overlaps of bodies
    whose shapes do not know their overlap, walls)."""

    def __init__(self, dx: float) -> None:
        self.dx, self.points = dx, {}

    def __call__(self, b: Body) -> np.ndarray:
        if b.name not in self.points:
            self.points[b.name] = body_points(b, self.dx)
        return self.points[b.name]


def check_overlaps(bodies: Sequence[Body], points: BodyPoints) -> None:
    """CaseError if two bodies overlap: by their exact geometry when one of
    their shapes knows the pair (disks, annuli, rectangles: touching allowed,
    round-off of 1e-9 of the smaller body's size too), otherwise when a lattice
    point of one lies inside the other's shape (an overlap deeper than about dx/2)."""
    for i, a in enumerate(bodies):
        for b in bodies[i + 1:]:
            ga, gb = a.geometry, b.geometry
            depth = ga.overlap_depth(gb)
            if depth is None:
                depth = gb.overlap_depth(ga)
            if depth is None:
                pa, pb = points(a), points(b)
                n = int(ga.contains(pb).sum() + gb.contains(pa).sum())
                if n:
                    raise fail(f"bodies.{b.name}", f"overlaps bodies.{a.name} ({n} lattice points of one lie "
                                                   f"inside the other); move one of them (touching is allowed)")
                continue
            # touching (depth 0) is allowed; allow round-off in the coordinates
            if depth > 1e-9 * min(ga.size, gb.size):
                raise fail(f"bodies.{b.name}", f"overlaps bodies.{a.name} by {depth:.3g} m; "
                                               f"move one of them (touching is allowed)")
