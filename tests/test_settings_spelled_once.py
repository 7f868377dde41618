"""Each case-file setting's name is spelled as a key of case data in at most
two places of the package: its declaration and at most one reader (issue 32).

For every declared setting (sphpetsc.settings.DECLARED, all of them once
sphpetsc.setup.reference is imported) the places in sphpetsc/ (read with
ast) that spell its name as a key: the first argument of a ``Setting(...)``
call (or of a subclass's, ``TableSetting(...)``), a subscript ``x["name"]``,
a ``.get("name", ...)`` and a dict literal's key ``{"name": ...}``. Other
strings (messages, docstrings, ``dict(name=...)``) are not keys and do not
count. The analysis reads a stored case by attribute
(sphpetsc.analysis.casedict.CaseView), which spells nothing.

The names that are spelled more often today are in ALLOWED, each with the
most spellings it may have and why; an entry that is no longer needed, or a
name that gains a spelling, fails.
"""
from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import sphpetsc.setup.reference  # noqa: F401  (imports every module that declares settings)
from sphpetsc.settings import DECLARED

PACKAGE = Path(__file__).resolve().parents[1] / "sphpetsc"
LIMIT = 2

#: name -> (the most places it may be spelled, why it is spelled more than twice)
ALLOWED: dict[str, tuple[int, str]] = {
    # -- the same name for more than one thing ------------------------------------------------
    "name": (10, "two settings (case.name, bodies.name) and the key of every named table: setup/bodies.py's "
                 "to_dict, JSON Schema and read, setup/case.py's case name, to_dict and the --set path's body "
                 "lookup, and the body's label in casedict's messages"),
    "file": (9, "also the snapshot index entries' file (io/snapshots.py, 6 places) beside the mesh shape's setting "
                "(setup/shapes.py: its declaration and its path resolved against the case file's folder)"),
    "rho0": (5, "also the particle field rho0 (core/particles.py FIELDS, setup/blocks.py, setup/lattice.py) beside "
                "the material's setting"),
    "m": (6, "also the particle field m (core/particles.py FIELDS, setup/blocks.py, setup/lattice.py, "
             "core/geometry/axisymmetric.py's mass per radian, and run/simulation.py's fragment table reading the "
             "snapshot's masses) beside Johnson-Cook's "
             "thermal-softening exponent (materials/johnson_cook.py)"),
    "n": (4, "also the snapshot index entries' particle count n (io/snapshots.py, 3 places) beside Johnson-Cook's "
             "strain-hardening exponent (materials/johnson_cook.py)"),
    "lower": (5, "three settings (domain.lower, the rectangle's and the box's lower) and the checks of their upper "
                 "corners (setup/case.py, setup/shapes.py, setup/solids.py) that read them from the section's values"),
    "centre": (6, "two settings (bodies.rotation.centre, bodies.radial.centre) and setup/bodies.py's to_dict and "
                  "read of those tables"),
    "projection": (3, "the projection scheme's check of the constraint (schemes/projection.py, twice) and the "
                      "label of a kept run's projection (analysis/tables.py), which reads a stored case that may "
                      "predate the setting"),
    # -- cross-field checks: settings.Check reads the section's values by name ----------------
    "geometry": (3, "also a body's shape record (setup/bodies.py) beside numerics.geometry, whose mode the dim "
                    "check and default read from the section's values (core/geometry/__init__.py)"),
    "t_end": (7, "the checks of output times (io/schedule.py), dt (schemes/timestep.py) and measure.shock_times "
                 "(setup/measure.py) read it from the values, and setup passes it to them as context "
                 "(setup/case.py, setup/measure.py)"),
    "dt": (3, "schemes/timestep.py: t_end's check reads it from the values (in the test and in the message)"),
    "flyer": (4, "setup/measure.py: shock_times' check reads it from the values (twice); analysis/measures.flyer "
                 "is the analysis's one reader (the resolved case leaves an unset flyer out)"),
    "projectile": (3, "setup/measure.py's table of defaults (the first moving disk); analysis/plot.py reads it "
                      "(None when unset) to draw the projectile grey"),
    # -- the case parser's tables: read from the raw table, written by to_dict ----------------
    "shape": (5, "setup/bodies.py: the body's to_dict, its JSON Schema (the enum, an if/then per shape) and the "
                 "shape registry's lookup of the raw table"),
    "material": (3, "setup/bodies.py: the body's to_dict and the raw table's read (the material is resolved before "
                    "the body's other settings)"),
    "velocity": (4, "setup/bodies.py: the body's to_dict and BODY_SETTINGS lookup; analysis/motion.py reads it of "
                    "body dicts and parsed bodies alike (at rest without one)"),
    "rotation": (5, "setup/bodies.py: the rotation's to_dict (a spin table or a lattice angle), BODY_SETTINGS "
                    "lookup and read"),
    "radial": (4, "setup/bodies.py: the radial field's to_dict, BODY_SETTINGS lookup and read"),
    "omega": (3, "setup/bodies.py: the rotation table's to_dict and read"),
    "speed": (3, "setup/bodies.py: the radial table's to_dict and read"),
    "radius": (3, "setup/bodies.py: the radial table's to_dict and read"),
    "point": (3, "core/walls.py's Wall.to_dict and setup/case.py's read of the wall table (the normal normalised)"),
    "normal": (3, "core/walls.py's Wall.to_dict and setup/case.py's read of the wall table (normalised)"),
}


def _text(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _keys(node: ast.AST) -> list[str]:
    """The strings ``node`` spells as keys of case data (the module docstring)."""
    if isinstance(node, ast.Call):
        func = node.func
        called = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
        first = _text(node.args[0]) if node.args else None
        if first is not None and (called.endswith("Setting") or called == "get" and isinstance(func, ast.Attribute)):
            return [first]
    elif isinstance(node, ast.Subscript) and _text(node.slice) is not None:
        return [_text(node.slice)]
    elif isinstance(node, ast.Dict):
        return [_text(k) for k in node.keys if k is not None and _text(k) is not None]
    return []


def spellings() -> dict[str, list[str]]:
    """Declared setting name -> the places (file:line) that spell it as a key."""
    names = {name for settings in DECLARED.values() for name in settings}
    found = defaultdict(list)
    for path in sorted(PACKAGE.rglob("*.py")):
        where = path.relative_to(PACKAGE.parent)
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            for key in _keys(node):
                if key in names:
                    found[key].append(f"{where}:{node.lineno}")
    return {name: sorted(found[name]) for name in sorted(names)}


def test_the_declarations_are_found():
    found = spellings()
    assert len(found) > 50  # every section's settings are declared
    # (the shapes declare theirs through helpers, setup/shapes.py's _length, _vector, ...)
    by_helper = {name for section, settings in DECLARED.items() if section.startswith("bodies[shape=")
                 for name in settings}
    unseen = [name for name, places in found.items() if not places and name not in by_helper]
    assert not unseen, f"settings whose declaration the scan does not see: {unseen}"


def test_each_setting_is_spelled_as_a_key_at_most_twice():
    found = spellings()
    over = {name: places for name, places in found.items()
            if len(places) > ALLOWED.get(name, (LIMIT, ""))[0]}
    assert not over, "settings spelled as keys in more places than allowed:\n" + "\n".join(
        f"  {name} ({len(places)}, at most {ALLOWED.get(name, (LIMIT, ''))[0]}): {', '.join(places)}"
        for name, places in over.items())


def test_the_allow_list_is_needed_and_names_settings():
    found = spellings()
    unknown = sorted(set(ALLOWED) - set(found))
    assert not unknown, f"ALLOWED names no declared setting: {unknown}"
    stale = {name: len(found[name]) for name in ALLOWED if len(found[name]) <= LIMIT}
    assert not stale, f"spelled at most {LIMIT} times now, remove them from ALLOWED: {stale}"
    assert all(reason for _, reason in ALLOWED.values())
