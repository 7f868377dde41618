"""Finding and initialising petsc4py: PETSC_DIR on Debian, argv, option tables.

petsc4py is initialised by the driver (never at package import): call
:func:`init_petsc` with the PETSc part of the command line before the first
``from petsc4py import PETSc`` anywhere else.
"""
from __future__ import annotations

import glob
import os
import sys
from typing import Iterable, Sequence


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


def option_pairs(argv: Sequence[str]) -> Iterable[tuple[str, str]]:
    """(name, value) pairs of a PETSc-style flag list; value '' for bare flags."""
    items = list(argv)
    i = 0
    while i < len(items):
        name = items[i].lstrip("-")
        if i + 1 < len(items) and not _is_flag(items[i + 1]):
            yield name, items[i + 1]
            i += 2
        else:
            yield name, ""
            i += 1


def _is_flag(token: str) -> bool:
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
