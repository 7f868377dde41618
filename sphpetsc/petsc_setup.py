"""Finding and initialising petsc4py: PETSC_DIR on Debian, argv, option tables.

petsc4py is initialised by the driver (never at package import): call
:func:`init_petsc` with the PETSc part of the command line before the first
use of PETSc. The package's modules reach PETSc through :data:`PETSc`, which
imports petsc4py at its first use, not at import: the case file's settings
(declared beside the solvers that read them) load without PETSc.
"""
from __future__ import annotations

import ctypes
import glob
import os
import re
import sys
from typing import Any, Iterable, Sequence

from sphpetsc.errors import describe, fail, quote
from sphpetsc.settings import as_float, table


def ensure_petsc_dir() -> None:
    """Make Debian's petsc4py importable when PETSC_DIR is unset and no -dev
    package exists: set PETSC_DIR by glob and put its python path on sys.path
    (Debian's .pth file reads PETSC_DIR only at interpreter start)."""
    if os.path.exists("/usr/lib/petsc"):
        return
    if not os.environ.get("PETSC_DIR"):
        found = sorted(glob.glob("/usr/lib/petscdir/petsc*/x86_64-linux-gnu-real"))
        found = found or sorted(glob.glob("/usr/lib/petscdir/petsc*/*-real"))
        if not found:
            return
        os.environ["PETSC_DIR"] = found[-1]
    site = os.path.join(os.environ["PETSC_DIR"], "lib", "python3", "dist-packages")
    if os.path.isdir(site) and site not in sys.path:
        sys.path.append(site)


def init_petsc(argv: Sequence[str] = ()):
    """Initialise petsc4py with ``argv`` (PETSc flags such as ``-ppe_ksp_type cg``).

    Returns the ``PETSc`` module. Safe to call more than once: later calls
    only insert the flags into the options database.
    """
    ensure_petsc_dir()
    import petsc4py

    if not getattr(init_petsc, "_done", False):
        petsc4py.init([sys.argv[0] if sys.argv else "sphpetsc", *argv])
        init_petsc._done = True
        from petsc4py import PETSc

        return PETSc
    from petsc4py import PETSc

    opts = PETSc.Options()
    for name, value in option_pairs(argv):
        opts.setValue(name, value)
    return PETSc


class _PETScOnFirstUse:
    """``petsc4py.PETSc``, imported at the first attribute access (initialised
    with no flags if :func:`init_petsc` has not run), then kept."""

    _module = None

    def __getattr__(self, name: str):
        if self._module is None:
            type(self)._module = init_petsc()
        return getattr(self._module, name)


#: petsc4py's PETSc module, imported at its first use
PETSc = _PETScOnFirstUse()


def option_pairs(argv: Sequence[str]) -> Iterable[tuple[str, str]]:
    """(name, value) pairs of a PETSc-style flag list; value '' for bare flags."""
    items = list(argv)
    i = 0
    while i < len(items):
        name = items[i].lstrip("-")
        if i + 1 < len(items) and not is_flag(items[i + 1]):
            yield name, items[i + 1]
            i += 2
        else:
            yield name, ""
            i += 1


def is_flag(token: str) -> bool:
    """Whether a command-line token is a flag (``-name``), not a value (a
    negative number such as ``-1e-3`` is a value)."""
    if not token.startswith("-"):
        return False
    try:
        float(token)
    except ValueError:
        return True
    return False


def apply_defaults(defaults: Iterable[tuple[str, str]]) -> None:
    """Put option defaults (code defaults, then a case's ``[petsc]`` table) into
    the database unless the command line already set them: command line wins."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    for name, value in defaults:
        if not opts.hasName(name):
            opts.setValue(name, value)


# A frame of petsc4py's record of PETSc's traceback ("KSPSetUp() at file.c:406"),
# as opposed to the lines of the error itself.
_FRAME = re.compile(r"\(\) at \S+:\d+$")


def error_message(exc: Exception) -> str:
    """PETSc's own words for a ``PETSc.Error``: its code, the kind of error and
    the message of the routine that raised it (the non-frame lines of the
    traceback petsc4py keeps with the exception), e.g. "PETSc error 63:
    Argument out of range: Number of levels 1 must be at least two"."""
    lines = [line.strip() for line in getattr(exc, "_traceback_", None) or [] if not _FRAME.search(line)]
    code = getattr(exc, "ierr", None)
    return f"PETSc error {code}" + "".join(f": {line}" for line in lines if line)


def clear_hypre_errors() -> None:
    """Reset hypre's error flag after a failed hypre call. hypre keeps one
    process-wide flag and every later hypre call reports it again, so one
    failed BoomerAMG set-up would fail every later one (and the destruction of
    its objects); PETSc clears it only for convergence errors. No-op when
    hypre is not loaded (Linux: found among the process's mapped libraries)."""
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "libHYPRE" in line and "/" in line}
    except OSError:
        return
    for path in sorted(paths):
        try:
            ctypes.CDLL(path).HYPRE_ClearAllErrors()
        except (OSError, AttributeError):
            continue
        return


#: a PETSc option's name, without its leading '-'
PETSC_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def options_from_table(raw: Any) -> tuple[tuple[str, str], ...]:
    """The case's ``[petsc]`` table as (name without '-', value string) pairs
    in file order: any PETSc option, its value as PETSc reads it; CaseError
    naming the option otherwise."""
    p = "petsc"
    t = {} if raw is None else table(raw, p, 'write [petsc] with options like ppe_ksp_type = "cg"')
    out: list[tuple[str, str]] = []
    seen: set[str] = set()
    for key, v in t.items():
        name = key[1:] if isinstance(key, str) and key.startswith("-") else key
        if not isinstance(name, str) or not PETSC_NAME_RE.match(name):
            raise fail(f"{p}[{quote(key)}]", "bad PETSc option name; use letters, digits and '_' "
                                             "without the leading '-', e.g. ppe_ksp_type")
        kp = f"{p}.{name}"
        if name in seen:
            raise fail(kp, "given twice (with and without '-'); keep one")
        seen.add(name)
        if isinstance(v, bool):
            s = "true" if v else "false"
        elif isinstance(v, int):
            s = str(v)
        elif isinstance(v, float):
            s = repr(as_float(v, kp))
        elif isinstance(v, str) and all(ch.isprintable() for ch in v):
            s = v
        elif isinstance(v, str):
            raise fail(kp, f"value must be printable text on one line (got {quote(v)})")
        else:
            raise fail(kp, f"expected a string, number or boolean, got {describe(v)}; "
                           f"give the option value as PETSc would read it")
        out.append((name, s))
    return tuple(out)
