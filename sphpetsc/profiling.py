"""PETSc.Log events for the phases of a step, so ``-log_view`` is the profiler.

Events are created on first use, after the driver has initialised petsc4py
with the command line (creating one earlier would initialise PETSc without it).
``drivers/bench_step.py`` groups them into the phases of its table.
"""
from __future__ import annotations

_EVENTS: dict = {}


def event(name: str):
    """The PETSc.Log.Event called ``name`` (a context manager: ``with event(...):``)."""
    ev = _EVENTS.get(name)
    if ev is None:
        from petsc4py import PETSc

        ev = _EVENTS[name] = PETSc.Log.Event(name)
    return ev
