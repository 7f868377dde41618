"""Small MPI helpers: a crash on one rank must end the whole job, and
messages meant for the user are printed once.

A Python exception on one rank of an MPI job normally leaves the other ranks
waiting forever in their next collective. :func:`install_abort_hook` turns
such an exception into ``MPI.COMM_WORLD.Abort(1)`` after printing the
traceback, so the job ends with a non-zero status.
"""
from __future__ import annotations

import sys
import traceback
from types import TracebackType
from typing import Any, NoReturn, Optional

__all__ = ["abort", "install_abort_hook", "root_print"]

_HOOK_ATTR = "_sphpetsc_abort_hook"


def _abort_excepthook(
    exc_type: type[BaseException],
    exc: BaseException,
    tb: Optional[TracebackType],
) -> None:
    """sys.excepthook: print the traceback (rank-prefixed under MPI), then
    abort the MPI job when it has more than one rank, else exit 1."""
    try:
        from mpi4py import MPI

        usable = MPI.Is_initialized() and not MPI.Is_finalized()
    except Exception:  # no MPI at all: behave like the default hook
        usable = False
    if not usable:
        sys.__excepthook__(exc_type, exc, tb)
        return
    _write_and_abort("".join(traceback.format_exception(exc_type, exc, tb)), 1)
    # One rank: exit 1 the normal way (Python does so after the hook returns;
    # SystemExit/KeyboardInterrupt keep their usual status handling).


def _write_and_abort(text: str, status: int) -> None:
    """Write ``text`` to stderr (each line prefixed ``[rank r/size]`` when the
    job has more than one rank), flush, and abort the job with ``status``
    when it has more than one rank; on one rank return."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    if size > 1:
        prefix = f"[rank {comm.Get_rank()}/{size}] "
        text = "".join(prefix + line for line in text.splitlines(keepends=True))
    try:
        sys.stderr.write(text)
        if not text.endswith("\n"):
            sys.stderr.write("\n")
        sys.stderr.flush()
        sys.stdout.flush()
    except Exception:  # a closed stream must not stop the abort
        pass
    if size > 1:
        comm.Abort(status)


def abort(message: str, status: int) -> NoReturn:
    """End the job from one rank with a one-line ``message`` and ``status``
    (for an error the other ranks may not share: they may be waiting in a
    collective): ``MPI.COMM_WORLD.Abort(status)`` on several ranks, else
    SystemExit(status)."""
    _write_and_abort(message, status)
    raise SystemExit(status)


setattr(_abort_excepthook, _HOOK_ATTR, True)


def install_abort_hook() -> None:
    """Install :func:`_abort_excepthook` as ``sys.excepthook``.

    An uncaught exception then prints its traceback to stderr (each line
    prefixed with ``[rank r/size]`` when the job has more than one rank),
    flushes, and calls ``MPI.COMM_WORLD.Abort(1)`` when size > 1 so no
    rank hangs; on one rank the process exits with status 1 as usual.
    Calling it again is a no-op.
    """
    if getattr(sys.excepthook, _HOOK_ATTR, False):
        return
    sys.excepthook = _abort_excepthook


def root_print(*args: Any, comm: Any = None, **kw: Any) -> None:
    """``print(*args, **kw)`` on rank 0 of ``comm`` (default COMM_WORLD) only,
    always with ``flush=True``."""
    if comm is None:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    if comm.Get_rank() == 0:
        kw["flush"] = True
        print(*args, **kw)
