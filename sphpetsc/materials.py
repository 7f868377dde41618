"""Material records: the built-in table (aluminium, steel) and the case's
``[materials.NAME]`` tables that extend or override it.

Constants (SI units): density rho0 (kg/m^3), shear modulus mu (Pa) and
yield stress Y0 (Pa) of the elastic-perfectly-plastic model used by the
projection method are the materials of the Howell & Ball (2002) impact
benchmark; the Mie-Grueneisen / shock-Hugoniot constants c0 (m/s), s (-) and
gamma0 (-), which only EOS-based comparison schemes need, are the values
commonly used with that problem. docs/VALIDATION.md lists both tables.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, fields
from typing import Any, Mapping

from .errors import CaseError

__all__ = ["Material", "BUILTIN", "MATERIAL_FIELDS", "resolve_materials"]


@dataclass(frozen=True)
class Material:
    """One material. Units: rho0 kg/m^3, mu Pa, Y0 Pa, c0 m/s; s, gamma0 -."""

    name: str
    rho0: float
    mu: float
    Y0: float
    c0: float = 0.0
    s: float = 0.0
    gamma0: float = 0.0

    def to_dict(self) -> dict[str, float]:
        """The constants (without the name) as a JSON-serialisable table."""
        return {f: getattr(self, f) for f in MATERIAL_FIELDS}


#: the numeric fields of a material table, in schema order
MATERIAL_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Material) if f.name != "name")
#: fields a new (non built-in) material must give
REQUIRED_FIELDS: tuple[str, ...] = ("rho0", "mu", "Y0")
#: fields that must be > 0 (the others must be >= 0)
POSITIVE_FIELDS: frozenset[str] = frozenset(REQUIRED_FIELDS)

BUILTIN: dict[str, Material] = {
    "aluminium": Material("aluminium", rho0=2785.0, mu=27.60e9, Y0=0.300e9,
                          c0=5328.0, s=1.338, gamma0=2.0),
    "steel": Material("steel", rho0=7900.0, mu=85.30e9, Y0=0.979e9,
                      c0=4600.0, s=1.490, gamma0=2.17),
}

#: allowed material (and body) names: they are used in dotted override paths
NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*\Z")


def quote(value: Any, limit: int = 60) -> str:
    """A short one-line ASCII rendering of a user value for error messages."""
    if isinstance(value, str):
        text = json.dumps(value, ensure_ascii=True)
    else:
        try:
            text = json.dumps(value, ensure_ascii=True, default=repr, allow_nan=True)
        except (TypeError, ValueError, RecursionError, OverflowError):
            text = ascii(type(value).__name__)
    text = " ".join(text.splitlines())
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def describe(value: Any) -> str:
    """``string "abc"``, ``boolean true``, ``array [1, 2]``... for messages."""
    if isinstance(value, bool):
        return f"boolean {'true' if value else 'false'}"
    if isinstance(value, str):
        return f"string {quote(value)}"
    if isinstance(value, int):
        return f"integer {quote(value)}"
    if isinstance(value, float):
        return f"float {value!r}"
    if isinstance(value, (list, tuple)):
        return f"array {quote(list(value))}"
    if isinstance(value, Mapping):
        return "table"
    if value is None:
        return "nothing (null)"
    return f"a {ascii(type(value).__name__)}"


def fail(path: str, what: str) -> CaseError:
    """A one-line CaseError ``path: what`` (newlines squashed just in case)."""
    return CaseError(" ".join(f"{path}: {what}".splitlines()))


def as_float(value: Any, path: str) -> float:
    """A finite float from an int or float (bools are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(path, f"expected a number, got {describe(value)}; give a number in SI units")
    try:
        out = float(value)
    except OverflowError:
        raise fail(path, f"number too large (got {quote(value)}); give a finite number in SI units") from None
    if not math.isfinite(out):
        raise fail(path, f"must be finite (got {out!r}); give a finite number in SI units")
    return out


def check_name(name: Any, path: str, what: str) -> str:
    """A non-empty name of letters, digits, '_' and '-' (usable in --set paths)."""
    if not isinstance(name, str):
        raise fail(path, f"expected a string, got {describe(name)}; give the {what} name as a string")
    if not NAME_RE.match(name):
        raise fail(path, f"bad {what} name {quote(name)}; use letters, digits, '_' or '-' "
                         f"(not starting with '-'), non-empty")
    return name


def resolve_materials(table: Any) -> dict[str, Material]:
    """The built-in materials with the case's ``[materials]`` tables applied.

    ``table`` maps a name to a table of fields. A built-in name takes a
    partial table that overrides some of its fields; a new name defines a
    material, for which rho0, mu and Y0 are required and c0, s, gamma0
    default to 0. Returns every known material by name (built-ins first).
    Raises CaseError naming the field on any bad entry.
    """
    if table is None:
        table = {}
    if not isinstance(table, Mapping):
        raise fail("materials", f"expected a table of [materials.NAME] tables, got {describe(table)}")
    out: dict[str, Material] = dict(BUILTIN)
    for name, entry in table.items():
        if not isinstance(name, str) or not NAME_RE.match(name):
            raise fail(f"materials[{quote(name)}]",
                       "bad material name; use letters, digits, '_' or '-' (not starting with '-')")
        path = f"materials.{name}"
        if not isinstance(entry, Mapping):
            raise fail(path, f"expected a table of material constants, got {describe(entry)}; "
                             f"write [materials.{name}] with keys {', '.join(MATERIAL_FIELDS)}")
        for key in entry:
            if key not in MATERIAL_FIELDS:
                raise fail(f"{path}.{key}" if isinstance(key, str) and NAME_RE.match(key)
                           else f"{path}[{quote(key)}]",
                           f"unknown key; known keys: {', '.join(MATERIAL_FIELDS)}")
        values: dict[str, float] = {}
        for key in MATERIAL_FIELDS:
            if key in entry:
                v = as_float(entry[key], f"{path}.{key}")
                if key in POSITIVE_FIELDS and not v > 0:
                    raise fail(f"{path}.{key}", f"must be > 0 (got {v!r}); give it in SI units")
                if key not in POSITIVE_FIELDS and v < 0:
                    raise fail(f"{path}.{key}", f"must be >= 0 (got {v!r}); give it in SI units")
                values[key] = v
        if name in BUILTIN:
            base = BUILTIN[name]
            merged = {k: values.get(k, getattr(base, k)) for k in MATERIAL_FIELDS}
        else:
            for key in REQUIRED_FIELDS:
                if key not in values:
                    raise fail(f"{path}.{key}",
                               f"required for a new material (built-ins: {', '.join(BUILTIN)}); "
                               f"give {', '.join(REQUIRED_FIELDS)} in SI units")
            merged = {k: values.get(k, 0.0) for k in MATERIAL_FIELDS}
        out[name] = Material(name, **merged)
    return out
