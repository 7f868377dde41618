"""Time-step size: the case's fixed dt, or an adaptive CFL-type limit.

Adaptive: dt = cfl * min(h_min / |u|_max, h_min / c_s, Y0 / |dS/dt|_max),
capped by ``dt_max`` (if set): particles move at most a fraction of h, a
shear wave (c_s = sqrt(mu / rho0)) crosses at most that fraction of h, and
the deviatoric stress changes by at most that fraction of the yield stress
per step (measured over the previous step). There is no sound-speed limit:
the projection has no equation of state.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
from mpi4py import MPI

from sphpetsc.settings import Setting, declare

#: The benchmark's validated schedule after 0.25 ns (docs/VALIDATION.md): dt = 4 ns from 5 us on.
VALIDATED_DT_FROM = ((5e-6, 4e-9),)


def _t_end_after_dt(t_end: float, values: Mapping[str, Any]) -> str | None:
    if t_end < values["dt"]:
        return (f"must be >= numerics.dt (got t_end={t_end!r} < dt={values['dt']!r}); "
                f"increase t_end or decrease dt")
    return None


def _schedule_within_run(changes: tuple, values: Mapping[str, Any]) -> str | None:
    """``dt_from``: times ascending in (0, t_end), steps > 0, not with adaptive_dt."""
    t_end = values["t_end"]
    for k, (tk, dtk) in enumerate(changes):
        if not 0 < tk < t_end:
            return f"[{k}]: time {tk!r} is not in (0, numerics.t_end = {t_end!r}); give a change within the run"
        if k and not tk > changes[k - 1][0]:
            return (f"[{k}]: times must be strictly ascending (got {tk!r} after {changes[k - 1][0]!r}); "
                    f"sort the changes and drop duplicates")
        if not dtk > 0:
            return f"[{k}]: dt must be > 0 (got {dtk!r}); give a positive step in seconds"
    if changes and values["adaptive_dt"]:
        return "a fixed-step schedule does not go with adaptive_dt = true; remove one"
    return None


(t_v, dt_v), = VALIDATED_DT_FROM
declare(
    "numerics",
    Setting("dt", "float", "the (initial) time step", unit="s", low=0.0, low_open=True),
    Setting("t_end", "float", "the end time of the run", unit="s", low=0.0, low_open=True, check=_t_end_after_dt),
    Setting("dt_from", "pairs", "the fixed step's schedule: [[t_k, dt_k], ...], dt_k from t_k on", unit="s",
            default=(), example=f"[[{t_v:g}, {dt_v:g}]] (the validated schedule)", check=_schedule_within_run),
    Setting("adaptive_dt", "bool", "whether dt follows the adaptive CFL-type limit", default=False,
            used_by=("projection",)),
    Setting("cfl", "float", "the CFL number of the adaptive step (projection) or of E37 (explicit schemes)",
            default=0.2, low=0.0, high=1.0, low_open=True, example="0.2"),
    Setting("dt_max", "float", "the largest adaptive step (0: no cap)", unit="s", default=0.0, low=0.0,
            used_by=("projection",)),
)
del t_v, dt_v


class StepSchedule:
    """The fixed step's schedule of a ``numerics`` record (``dt``, ``dt_from``)."""

    dt: float
    dt_from: tuple[tuple[float, float], ...]

    def dt_at(self, t: float) -> float:
        """The fixed time step [s] at time ``t`` [s]: ``dt``, or the last
        ``dt_from`` step whose start time is <= t."""
        return next((dtk for tk, dtk in reversed(self.dt_from) if tk <= t), self.dt)

    def next_change(self, t: float) -> float:
        """The first ``dt_from`` time after ``t`` [s] (inf if none): the run lands on it."""
        return next((tk for tk, _ in self.dt_from if tk > t), math.inf)

    def steps_between(self, t0: float, t1: float) -> float:
        """How many fixed steps (a fraction included) take the run from ``t0``
        to ``t1`` [s] at the scheduled dt (:meth:`dt_at`)."""
        edges = [t0] + [tk for tk, _ in self.dt_from if t0 < tk < t1] + [t1]
        return sum((b - a) / self.dt_at(a) for a, b in zip(edges, edges[1:]))


def adaptive_dt(comm: MPI.Comm, h: np.ndarray, u: np.ndarray, c_shear: np.ndarray,
                y0: np.ndarray, stress_rate: float, cfl: float, dt_max: float = 0.0) -> float:
    """The adaptive step [s] from owned-particle arrays (h [m], u [m/s],
    c_shear [m/s], y0 [Pa]) and the last step's largest |dS/dt| [Pa/s]. Collective."""
    speed = np.sqrt(np.einsum("pk,pk->p", u, u)) if len(u) else np.zeros(0)
    local = np.array([
        np.min(h / np.maximum(speed, 1e-300), initial=np.inf),
        np.min(h / c_shear, initial=np.inf),
        np.min(y0, initial=np.inf) / stress_rate if stress_rate > 0 else np.inf,
    ])
    limits = np.empty_like(local)
    comm.Allreduce(local, limits, op=MPI.MIN)
    dt = cfl * float(np.min(limits))
    return min(dt, dt_max) if dt_max > 0 else dt
