"""Error types: bad user input (exit status 2) and a diverging run; the
one-line messages of bad input (:func:`fail`, :func:`quote`, :func:`describe`)."""
from __future__ import annotations

import json
from typing import Any, Mapping


class CaseError(Exception):
    """Bad input: a malformed case file, an unknown material, a bad option.

    The message is one line that names the field and what is wrong; the CLI
    prints it on every rank and exits with status 2.
    """


class SimulationError(Exception):
    """A run that cannot go on (NaN, a particle leaving the domain, a failed
    PPE solve); the message names the reason, step and time."""


class LibraryError(SimulationError):
    """A run stopped by an error inside PETSc or hypre (a preconditioner
    whose set-up fails, an operation the matrix type lacks). It may be raised
    on one rank only while the others wait inside the library, so the CLI
    prints it on the rank that raised it and aborts the communicator."""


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
