"""Reading the resolved case dict that every snapshot stores (``meta["case"]``).

The measurements take their geometry from it; a missing entry is a
:class:`~sphpetsc.errors.CaseError` naming it.
"""
from __future__ import annotations

from typing import Any

from sphpetsc.errors import CaseError

__all__ = ["required", "named_body"]


def required(d: dict, key: str, where: str) -> Any:
    """``d[key]``; CaseError ``<where>.<key> missing`` without it."""
    if key not in d:
        raise CaseError(f"{where}.{key} missing: needed for the measurements")
    return d[key]


def named_body(case: dict, name: str) -> tuple[int, dict]:
    """(body id, body dict) of the body called ``name`` in the case's
    ``bodies`` list: its index there unless the dict carries an ``"id"``."""
    bodies = case.get("bodies")
    if not isinstance(bodies, list) or not bodies:
        raise CaseError("case has no 'bodies' list")
    for i, b in enumerate(bodies):
        if b.get("name") == name:
            return int(b.get("id", i)), b
    raise CaseError(f"measure: no body named {name!r} (bodies: {[b.get('name') for b in bodies]})")
