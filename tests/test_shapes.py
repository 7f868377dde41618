"""Bodies of any shape (sphpetsc.setup.shapes, sphpetsc.setup.bodies, sphpetsc.setup.lattice):
polygons, meshes read by meshio, turned lattices, and their checks; the shape registry (each
shape's settings, an unknown shape, another shape's key, a new shape as one class), the body
record, its JSON Schema and reference tables."""
from __future__ import annotations

import math

import meshio
import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.spatial import cKDTree

from sphpetsc.setup.case import case_from_dict
from sphpetsc.errors import CaseError
from sphpetsc.setup.lattice import lattice, lattice_count

DX = 1e-3
NUMERICS = {"dx": DX, "dt": 1e-9, "t_end": 1e-8}
SQUARE = [[0.0, 0.0], [0.02, 0.0], [0.02, 0.01], [0.0, 0.01]]
# a non-convex L: the 2 x 1 cm rectangle without its upper right 1 x 0.5 cm
L_SHAPE = [[0.0, 0.0], [0.02, 0.0], [0.02, 0.005], [0.01, 0.005], [0.01, 0.01], [0.0, 0.01]]


def body(name: str = "b", **shape) -> dict:
    return {"name": name, "material": "aluminium", **shape}


def case(*bodies: dict, source: str = "<dict>"):
    return case_from_dict({"numerics": NUMERICS, "bodies": list(bodies)}, source=source)


def points(*bodies: dict, source: str = "<dict>") -> np.ndarray:
    return lattice(case(*bodies, source=source))["x"]


def test_polygon_rectangle_is_the_rectangle_lattice():
    """A polygon starting at its lower-left corner fills exactly the rectangle's lattice, in its order."""
    rect = points(body(shape="rectangle", lower=[0.0, 0.0], upper=[0.02, 0.01]))
    poly = points(body(shape="polygon", vertices=SQUARE))
    assert len(rect) == 200 and np.array_equal(poly, rect)


def test_non_convex_polygon_against_an_independent_inside_test():
    """The L's particles are the lattice points matplotlib's path test puts inside, and its area is exact."""
    c = case(body(shape="polygon", vertices=L_SHAPE))
    x = lattice(c)["x"]
    grid = np.stack(np.meshgrid((np.arange(20) + 0.5) * DX, (np.arange(10) + 0.5) * DX), -1).reshape(-1, 2)
    expected = grid[MplPath(np.array(L_SHAPE)).contains_points(grid)]
    assert len(x) == 150 == len(expected)
    assert set(map(tuple, np.round(x / DX, 6))) == set(map(tuple, np.round(expected / DX, 6)))
    assert c.bodies[0].area == pytest.approx(1.5e-4, rel=1e-12)


@pytest.mark.parametrize("shape", ["rectangle", "disk", "polygon"])
def test_turned_lattice_keeps_its_spacing_and_turns(shape):
    """rotation = 30 degrees: the particles stay on a square lattice of spacing dx, inside the shape,
    with the lattice's axes at 30 degrees; the count stays the area's within a perimeter's worth."""
    spec = {"rectangle": dict(shape="rectangle", lower=[0.0, 0.0], upper=[0.02, 0.01]),
            "disk": dict(shape="disk", centre=[0.0, 0.0], radius=0.008),
            "polygon": dict(shape="polygon", vertices=L_SHAPE)}[shape]
    c = case(body(**spec, rotation=30.0))
    b = c.bodies[0]
    x = lattice(c)["x"]
    assert b.lattice_angle == 30.0 and lattice_count(b, DX) == len(x)
    d, k = cKDTree(x).query(x, k=2)
    assert np.allclose(d[:, 1], DX, rtol=1e-9)
    step = x[k[:, 1]] - x
    angles = np.degrees(np.arctan2(step[:, 1], step[:, 0])) % 90.0
    assert np.allclose(angles, 30.0, atol=1e-6)
    (x0, y0), (x1, y1) = b.bbox()
    assert np.all((x[:, 0] > x0) & (x[:, 0] < x1) & (x[:, 1] > y0) & (x[:, 1] < y1))
    perimeter_cells = 2 * (x1 - x0 + y1 - y0) / DX
    assert abs(len(x) - b.area / DX ** 2) < perimeter_cells


def test_turned_rectangle_keeps_the_plate_mass_and_velocity():
    """Mass is rho0 dx^2 per particle whatever the angle; velocities are the body's."""
    p = lattice(case(body(shape="rectangle", lower=[0.0, 0.0], upper=[0.02, 0.01], rotation=45.0,
                          velocity=[10.0, -3.0])))
    assert np.allclose(p["m"], 2785.0 * DX ** 2) and np.allclose(p["u"], [10.0, -3.0])


def _square_with_hole_mesh(path, fmt=None):
    """A 2 x 2 cm square of quads with the middle 1 x 1 cm cell left out (a hole), in mm."""
    xy = np.array([[i * 10.0 / 1.5, j * 10.0 / 1.5, 0.0] for j in range(4) for i in range(4)])
    quads = [[j * 4 + i, j * 4 + i + 1, (j + 1) * 4 + i + 1, (j + 1) * 4 + i]
             for j in range(3) for i in range(3) if (i, j) != (1, 1)]
    # the quads of the top row as two triangles each: the reader takes both kinds
    tris = [t for q in quads[-3:] for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    meshio.write(path, meshio.Mesh(xy, [("quad", np.array(quads[:-3])), ("triangle", np.array(tris))]),
                 **({"file_format": fmt} if fmt else {}))


@pytest.mark.parametrize("ext, fmt", [("vtu", None), ("msh", "gmsh22"), ("xdmf", None)])
def test_mesh_body_fills_its_cells_with_the_hole_left_out(tmp_path, ext, fmt):
    """A quad/triangle mesh with a hole: the particles are the lattice points in its cells
    (the square's lattice without the hole's), scaled from mm and offset, with a relative path."""
    _square_with_hole_mesh(tmp_path / f"plate.{ext}", fmt)
    mesh = body(shape="mesh", file=f"plate.{ext}", scale=1e-3, offset=[0.01, 0.0])
    c = case(mesh, source=str(tmp_path / "case.toml"))
    x = lattice(c)["x"]
    square = points(body(shape="rectangle", lower=[0.01, 0.0], upper=[0.03, 0.02]))
    hole = (np.abs(square[:, 0] - 0.02) < 10 / 3 * 1e-3) & (np.abs(square[:, 1] - 0.01) < 10 / 3 * 1e-3)
    assert np.array_equal(x, square[~hole])
    assert c.bodies[0].area == pytest.approx(4e-4 * 8 / 9, rel=1e-12)
    assert c.bodies[0].file == str((tmp_path / f"plate.{ext}").resolve())
    assert case_from_dict(c.to_dict()) == c


def test_overlap_of_outlined_bodies_is_refused_and_touching_is_allowed():
    square = body("poly", shape="polygon", vertices=SQUARE)
    touching = body("plate", shape="rectangle", lower=[0.0, -0.01], upper=[0.02, 0.0])
    assert len(case(square, touching).bodies) == 2
    over = body("disk", shape="disk", centre=[0.02, 0.005], radius=0.004)
    with pytest.raises(CaseError, match=r"^bodies\.disk: overlaps bodies\.poly"):
        case(square, over)


@pytest.mark.parametrize("vertices, says", [
    ([[0.0, 0.0], [0.01, 0.0]], "at least 3 vertices"),
    ([[0.0, 0.0], [0.0, 0.01], [0.01, 0.01], [0.01, 0.0]], "clockwise"),
    ([[0.0, 0.0], [0.01, 0.01], [0.01, 0.0], [0.0, 0.01]], "intersects itself"),
    ([[0.0, 0.0], [0.01, 0.0], [0.01, 0.0], [0.0, 0.01]], "coincide"),
    ([[0.0, 0.0], [0.02, 0.0], [0.01, 0.0], [0.0, 0.01]], "turns back"),
    ([[0.0, 0.0], [0.01, 0.0], "x"], r"\[2\]: expected an array"),
])
def test_bad_polygons_name_the_field(vertices, says):
    with pytest.raises(CaseError, match=r"^bodies\.b\.vertices" + says + r"|^bodies\.b\.vertices: .*" + says) as e:
        case(body(shape="polygon", vertices=vertices))
    assert "\n" not in str(e.value)


def test_bad_meshes_name_the_field(tmp_path):
    (tmp_path / "junk.msh").write_text("not a mesh\n")
    meshio.write(tmp_path / "lines.vtu", meshio.Mesh(np.eye(3)[:, [0, 1, 2]] * [1, 1, 0],
                                                     [("line", np.array([[0, 1], [1, 2]]))]))
    meshio.write(tmp_path / "tilted.vtu", meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))
    src = str(tmp_path / "case.toml")
    for name, says in [("missing.vtu", "cannot read"), ("junk.msh", "cannot read"),
                       ("lines.vtu", "no triangle or quad cells"), ("tilted.vtu", "3D mesh")]:
        with pytest.raises(CaseError, match=r"^bodies\.b\.file: .*" + says) as e:
            case(body(shape="mesh", file=name), source=src)
        assert "\n" not in str(e.value)
    with pytest.raises(CaseError, match=r"^bodies\.b\.scale: must be > 0"):
        case(body(shape="mesh", file="lines.vtu", scale=0.0), source=src)


def test_bad_rotation_and_empty_bodies():
    with pytest.raises(CaseError, match=r"^bodies\.b\.rotation: expected a table.*degrees"):
        case(body(shape="disk", centre=[0.0, 0.0], radius=0.01, rotation="fast"))
    with pytest.raises(CaseError, match=r"^bodies\.b: no particles"):
        case(body(shape="polygon", vertices=[[0.0, 0.0], [1e-4, 0.0], [0.0, 1e-4]]))
    with pytest.raises(CaseError, match=r"^bodies\.b\.inner_radius: must be below outer_radius"):
        case(body(shape="annulus", centre=[0.0, 0.0], inner_radius=0.01, outer_radius=0.01))
    with pytest.raises(CaseError, match=r"^bodies\.b\.vertices: not a key of a disk"):
        case(body(shape="disk", centre=[0.0, 0.0], radius=0.01, vertices=SQUARE))


def test_spin_and_turned_lattice_round_trip():
    """rotation = degrees and rotation = {centre, omega} are kept apart and survive to_dict."""
    turned = case(body(shape="polygon", vertices=L_SHAPE, rotation=-12.5))
    spun = case(body(shape="disk", centre=[0.0, 0.0], radius=0.01, rotation={"centre": [0.0, 0.0], "omega": 5.0}))
    assert turned.bodies[0].rotation is None and spun.bodies[0].lattice_angle == 0.0
    for c in (turned, spun):
        assert case_from_dict(c.to_dict()) == c
    u = lattice(spun)["u"]
    x = lattice(spun)["x"]
    assert np.allclose(u, 5.0 * np.stack([-x[:, 1], x[:, 0]], axis=1))
    assert math.isclose(turned.bodies[0].area, 1.5e-4)


def test_a_polygon_of_too_many_particles_is_refused_without_building_them():
    """The per-body particle limit holds for outlined bodies too (from the area, before any point is made)."""
    big = [[0.0, 0.0], [1e3, 0.0], [1e3, 1e3], [0.0, 1e3]]
    with pytest.raises(CaseError, match=r"^bodies\.b: about 1e\+12 particles .* more than the limit"):
        case(body(shape="polygon", vertices=big, rotation=10.0))


# ----------------------------------------------------------------------------
# the shape registry (sphpetsc.setup.shapes.SHAPES) and the bodies (sphpetsc.setup.bodies)

MATERIALS = {"aluminium": None, "steel": None}


def parse(*bodies: dict, base=None):
    from pathlib import Path

    from sphpetsc.setup.bodies import parse_bodies
    return parse_bodies(list(bodies), MATERIALS, DX, Path(".") if base is None else base)


def test_each_shape_declares_its_settings_once():
    """The ten shapes, in order (the 2D ones, then the 3D ones), each with its own settings (read by it alone)
    and its section."""
    from sphpetsc.settings import section
    from sphpetsc.setup.bodies import BODY_SETTINGS, body_keys
    from sphpetsc.setup.shapes import SHAPES, shape_section
    keys = {"disk": ("centre", "radius"), "rectangle": ("lower", "upper"),
            "annulus": ("centre", "inner_radius", "outer_radius"), "polygon": ("vertices",),
            "mesh": ("file", "scale", "offset"), "half_disk": ("centre", "radius"),
            "half_annulus": ("centre", "inner_radius", "outer_radius"), "sphere": ("centre", "radius"),
            "cylinder": ("centre", "axis", "radius", "length"), "box": ("lower", "upper", "axis", "angle"),
            "spherical_shell": ("centre", "inner_radius", "outer_radius"),
            "shell_octant": ("centre", "inner_radius", "outer_radius")}
    assert SHAPES.names() == tuple(keys)
    for name, cls in SHAPES.items():
        assert cls.name == name and tuple(cls.SETTINGS) == keys[name]
        assert section(shape_section(name)) == dict(cls.SETTINGS)
        assert all(s.used_by == (name,) for s in cls.SETTINGS.values())
    assert SHAPES["disk"].SETTINGS["radius"].unit == "m" and SHAPES["mesh"].SETTINGS["scale"].default == 1.0
    assert tuple(BODY_SETTINGS) == ("name", "shape", "material", "velocity", "rotation", "radial")
    assert body_keys() == ("name", "shape", "material", "velocity", "rotation", "radial", "centre", "radius",
                           "lower", "upper", "inner_radius", "outer_radius", "vertices", "file", "scale", "offset",
                           "axis", "length", "angle")


def test_a_body_reads_as_before():
    """Body keeps the attributes the code reads: the shape's name, its settings (another shape's are None),
    bbox, area, reach, round; Body(shape=..., settings) is the parsed body; to_dict is the case file's."""
    from sphpetsc.setup.bodies import Body
    disk, plate, ring = parse(body("d", shape="disk", centre=[0.0, 0.02], radius=0.01, velocity=[0, -5]),
                              body("p", shape="rectangle", lower=[-0.02, -0.01], upper=[0.02, 0.0]),
                              body("r", shape="annulus", centre=[0.1, 0.0], inner_radius=0.004, outer_radius=0.01,
                                   radial={"centre": [0.1, 0.0], "speed": 2.0, "radius": 0.004}))
    assert disk.shape == "disk" and disk.centre == (0.0, 0.02) and disk.radius == 0.01 and disk.lower is None
    assert disk.reach == 0.01 and disk.round and disk.bbox() == ((-0.01, 0.01), (0.01, 0.03))
    assert disk.area == math.pi * 1e-4 and disk.velocity == (0.0, -5.0)
    assert plate.shape == "rectangle" and plate.lower == (-0.02, -0.01) and plate.radius is None
    assert plate.reach is None and not plate.round and plate.area == pytest.approx(4e-4, rel=1e-12)
    assert ring.reach == ring.outer_radius == 0.01 and ring.radial == ((0.1, 0.0), 2.0, 0.004)
    assert disk == Body(name="d", shape="disk", material="aluminium", centre=(0.0, 0.02), radius=0.01,
                        velocity=(0.0, -5.0))
    assert disk.to_dict() == {"name": "d", "shape": "disk", "material": "aluminium", "velocity": [0.0, -5.0],
                              "centre": [0.0, 0.02], "radius": 0.01}
    assert list(ring.to_dict()) == ["name", "shape", "material", "velocity", "centre", "inner_radius",
                                    "outer_radius", "radial"]
    for b in (disk, plate, ring):
        assert parse(b.to_dict()) == (b,)
    with pytest.raises(AttributeError):
        disk.colour


def test_an_unknown_shape_lists_the_registered_names():
    from sphpetsc.setup.shapes import SHAPES
    for given, shown in [("blob", "'blob'"), (3, "3")]:
        with pytest.raises(CaseError) as e:
            parse(body(shape=given))
        msg = str(e.value)
        assert msg.startswith(f"bodies.b.shape: unknown shape {shown}; give one of ") and "\n" not in msg
        assert all(repr(name) in msg for name in SHAPES.names())
    with pytest.raises(CaseError, match=r"^bodies\.b\.shape: required; give one of 'disk', 'rectangle'"):
        parse(body())


@pytest.mark.parametrize("shape, spec, key, keys", [
    ("disk", dict(centre=[0.0, 0.0], radius=0.01), "vertices", "centre, radius"),
    ("rectangle", dict(lower=[0.0, 0.0], upper=[0.01, 0.01]), "radius", "lower, upper"),
    ("annulus", dict(centre=[0.0, 0.0], inner_radius=0.004, outer_radius=0.01), "radius",
     "centre, inner_radius, outer_radius"),
    ("polygon", dict(vertices=SQUARE), "file", "vertices"),
])
def test_a_key_of_another_shape_is_refused_naming_the_shapes_keys(shape, spec, key, keys):
    with pytest.raises(CaseError) as e:
        parse(body(shape=shape, **spec, **{key: 1.0}))
    assert str(e.value) == (f"bodies.b.{key}: not a key of a {shape} (its keys: name, shape, material, velocity, "
                            f"rotation, radial, {keys}); remove it")
    with pytest.raises(CaseError, match=rf"^bodies\.b\.colour: unknown key; known keys for a {shape}: .*{keys}$"):
        parse(body(shape=shape, **spec, colour="red"))


def test_shape_settings_are_read_and_checked_by_their_declarations():
    """The one-line messages name the field, what was given and what to give."""
    disk = dict(shape="disk", centre=[0.0, 0.0], radius=0.01)
    for spec, says in [
        (dict(disk, radius=-1.0), r"^bodies\.b\.radius: must be > 0 \(got -1\.0\); give the disk's radius in m$"),
        (dict(shape="disk", radius=0.01), r"^bodies\.b\.centre: required; give the disk's centre \[x, y\] in m$"),
        (dict(shape="rectangle", lower=[0.0, 0.0], upper=[0.01, -0.01]),
         r"^bodies\.b\.upper: must exceed lower in y \(got lower=\[0\.0, 0\.0\], upper=\[0\.01, -0\.01\]\); swap"),
        (dict(shape="annulus", centre=[0.0, 0.0], inner_radius=0.02, outer_radius=0.01),
         r"^bodies\.b\.inner_radius: must be below outer_radius \(got 0\.02 >= 0\.01\)"),
        (dict(disk, velocity=[1.0]),
         r"^bodies\.b\.velocity: expected 2 numbers for a 2D case \(got 1\); give the initial velocity \[ux, uy\(, uz\)\]$"),
        (dict(disk, rotation={"centre": [0, 0]}), r"^bodies\.b\.rotation\.omega: required; give the angular velocity"),
        (dict(disk, radial={"centre": [0, 0], "speed": 1, "x": 1}),
         r"^bodies\.b\.radial\.x: unknown key; known keys: centre, radius, speed$"),
        (dict(disk, material="gold"), r'^bodies\.b\.material: unknown material "gold"; known: aluminium, steel'),
    ]:
        with pytest.raises(CaseError, match=says):
            parse(body(**spec))


def test_the_json_schema_of_a_body():
    """One [[bodies]] entry: the common properties, shape an enum of the registry's names, and per shape
    if {shape: const} then its properties and required keys; a key of no setting of the shape is refused."""
    from sphpetsc.setup.bodies import bodies_json_schema
    from sphpetsc.setup.shapes import SHAPES
    schema = bodies_json_schema()
    assert schema["properties"]["shape"]["enum"] == list(SHAPES.names())
    assert schema["required"] == ["name", "shape", "material"] and schema["unevaluatedProperties"] is False
    by_shape = {c["if"]["properties"]["shape"]["const"]: c["then"] for c in schema["allOf"]}
    assert by_shape["annulus"]["required"] == ["centre", "inner_radius", "outer_radius"]
    assert by_shape["mesh"]["required"] == ["file"] and by_shape["mesh"]["properties"]["scale"]["default"] == 1.0
    assert by_shape["disk"]["properties"]["radius"]["exclusiveMinimum"] == 0.0
    assert [s["type"] for s in schema["properties"]["rotation"]["oneOf"]] == ["number", "object"]
    jsonschema = pytest.importorskip("jsonschema")
    check = jsonschema.Draft202012Validator({"$schema": "https://json-schema.org/draft/2020-12/schema",
                                             "type": "array", "items": schema})
    check.check_schema(check.schema)
    good = [body("d", shape="disk", centre=[0, 0], radius=0.01, rotation=30.0),
            body("p", shape="polygon", vertices=SQUARE, rotation={"centre": [0, 0], "omega": 1.0}),
            body("m", shape="mesh", file="plate.vtu"),
            body("r", shape="annulus", centre=[0, 0], inner_radius=0.1, outer_radius=0.2,
                 radial={"centre": [0, 0], "speed": 1.0, "radius": 0.1})]
    assert not list(check.iter_errors(good))
    for wrong in [body(shape="disk", centre=[0, 0], radius=0.01, vertices=SQUARE),  # another shape's key
                  body(shape="disk", centre=[0, 0]), body(shape="blob"), body(shape="disk", centre=[0], radius=1),
                  body(shape="rectangle", lower=[0, 0], upper=[1, 1], rotation={"omega": 1.0, "x": 1})]:
        assert list(check.iter_errors([wrong])), wrong


def test_the_reference_tables_of_bodies():
    from sphpetsc.settings import reference_table
    from sphpetsc.setup.bodies import reference
    tables = reference()
    assert [title for title, _ in tables] == ["(every shape)", "rotation = {centre, omega}",
                                              "radial = {centre, speed, radius}", 'shape = "disk"',
                                              'shape = "rectangle"', 'shape = "annulus"', 'shape = "polygon"',
                                              'shape = "mesh"', 'shape = "half_disk"', 'shape = "half_annulus"',
                                              'shape = "sphere"', 'shape = "cylinder"', 'shape = "box"',
                                              'shape = "spherical_shell"', 'shape = "shell_octant"']
    assert [s.name for s in tables[0][1]] == ["name", "shape", "material", "velocity", "rotation", "radial"]
    text = "\n".join(line for _, settings in tables for line in reference_table(settings))
    assert "`inner_radius`" in text and "| `rotation` | number or table | degrees |" in text


def test_a_new_shape_is_one_class(monkeypatch, tmp_path):
    """A shape registered in a throwaway registry (and its settings in a throwaway declaration table) is a
    body's shape at once: parsed with its one-line errors, its lattice by the inside test, the overlap
    check, its attributes on the body, to_dict, the JSON Schema and the reference."""
    from sphpetsc import settings
    from sphpetsc.registry import Registry
    from sphpetsc.settings import Setting
    from sphpetsc.setup import bodies, shapes
    from sphpetsc.setup.lattice import body_points

    monkeypatch.setattr(settings, "DECLARED", {k: dict(v) for k, v in settings.DECLARED.items()})
    registry = Registry("shape", "bodies.NAME.shape")
    for _, cls in shapes.SHAPES.items():
        registry.register(cls)
    monkeypatch.setattr(shapes, "SHAPES", registry)

    @registry.register
    class Square(shapes.shape_record("square", Setting("corner", "vector", "the lower-left corner [x, y]", unit="m",
                                                       length=2),
                                     Setting("side", "float", "the side", unit="m", low=0.0, low_open=True))):
        def bbox(self):
            (x, y), s = self.corner, self.side
            return (x, y), (x + s, y + s)

        @property
        def area(self):
            return self.side ** 2

        def anchor(self):
            return np.asarray(self.corner, dtype=np.float64)

        def contains(self, points):
            lo, hi = (np.asarray(c) for c in self.bbox())
            return np.all((points > lo) & (points < hi), axis=1)

    sq, = parse(body("sq", shape="square", corner=[0.0, 0.0], side=0.01, velocity=[1.0, 0.0]))
    assert sq.shape == "square" and sq.side == 0.01 and sq.radius is None and sq.area == 1e-4
    rect, = parse(body("sq", shape="rectangle", lower=[0.0, 0.0], upper=[0.01, 0.01]))
    assert np.array_equal(body_points(sq, DX), body_points(rect, DX))
    assert parse(sq.to_dict()) == (sq,)
    with pytest.raises(CaseError, match=r"^bodies\.b\.side: must be > 0 \(got 0\.0\); give the side in m$"):
        parse(body(shape="square", corner=[0.0, 0.0], side=0.0))
    with pytest.raises(CaseError, match=r"^bodies\.b\.radius: not a key of a square \(its keys: .*, corner, side\)"):
        parse(body(shape="square", corner=[0.0, 0.0], side=0.01, radius=1.0))
    with pytest.raises(CaseError, match=r"give one of 'disk', 'rectangle', 'annulus', 'polygon', 'mesh', "
                                        r"'half_disk', 'half_annulus', 'square'$"):
        parse(body(shape="sphere"))
    pair = parse(body("sq", shape="square", corner=[0.0, 0.0], side=0.01),
                 body("d", shape="disk", centre=[0.01, 0.005], radius=0.003))
    with pytest.raises(CaseError, match=r"^bodies\.d: overlaps bodies\.sq \(\d+ lattice points"):
        bodies.check_overlaps(pair, bodies.BodyPoints(DX))
    schema = bodies.bodies_json_schema()
    assert "square" in schema["properties"]["shape"]["enum"]
    assert schema["allOf"][-1]["then"]["required"] == ["corner", "side"]
    assert bodies.reference()[-1][0] == 'shape = "square"'
    assert "side" in bodies.body_keys()


def test_half_shapes_are_the_right_halves_of_their_round_shapes():
    """half_disk and half_annulus: the full shape's lattice right of the centre (rows from
    centre_x + dx / 2), half its area and count, the box cut at the centre; the overlap on the points."""
    from sphpetsc.setup.lattice import lattice_count
    half, ring = parse(body("h", shape="half_disk", centre=[0.0, 0.0], radius=0.01),
                       body("a", shape="half_annulus", centre=[0.0, 0.03], inner_radius=0.004, outer_radius=0.01))
    full = parse(body("f", shape="disk", centre=[0.0, 0.0], radius=0.01))[0]
    pts, whole = half.geometry.lattice_points(DX), full.geometry.lattice_points(DX)
    assert np.array_equal(pts, whole[whole[:, 0] > 0.0]) and pts[:, 0].min() == pytest.approx(0.5 * DX)
    assert lattice_count(half, DX) == len(pts) == lattice_count(full, DX) // 2
    assert half.area == pytest.approx(0.5 * math.pi * 1e-4) and half.bbox() == ((0.0, -0.01), (0.01, 0.01))
    assert not half.round and half.geometry.overlap_depth(ring.geometry) is None
    rpts = ring.geometry.lattice_points(DX)
    assert np.all(rpts[:, 0] > 0.0) and np.all(np.hypot(rpts[:, 0], rpts[:, 1] - 0.03) >= 0.004)
    assert np.array_equal(half.contains(pts), np.ones(len(pts), bool)) and not half.contains(-pts).any()
