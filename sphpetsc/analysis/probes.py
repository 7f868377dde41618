"""The pressure probe: the projectile particle whose pressure the run
records (probe.csv, ``p_center_1us_GPa``); and the pressure of the
projectile's core, the mass-weighted mean over its material that started
within CORE_FRACTION of its radius of its centre (``p_core_1us_GPa``)."""
from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from sphpetsc.errors import CaseError

if TYPE_CHECKING:
    from mpi4py import MPI

__all__ = ["CORE_FRACTION", "core_pressure", "pressure_probe_gid"]

#: the projectile's core: its particles that started within this fraction of
#: its radius of its centre (1 mm of the 10 mm sphere)
CORE_FRACTION = 0.2


def pressure_probe_gid(
    x: np.ndarray,
    body: np.ndarray,
    projectile_centre: Sequence[float],
    projectile_body_id: int,
    gid: np.ndarray | None = None,
    comm: MPI.Comm | None = None,
) -> int:
    """Global id of the projectile particle nearest the projectile's initial centre.

    Call it at t = 0. Serial form: whole-problem arrays, ``gid`` defaults to
    the array index. With ``comm`` (collective over comm): each rank passes
    its owned arrays and ``gid``, and every rank gets the same answer. Ties
    (a lattice offset by half a spacing) go to the smallest gid, so the
    answer does not depend on the decomposition. Raises CaseError if the
    projectile has no particles.
    """
    x = np.asarray(x, float)
    body = np.asarray(body).reshape(-1)
    gid = np.arange(x.shape[0], dtype=np.int64) if gid is None else np.asarray(gid).reshape(-1)
    sel = body == projectile_body_id
    r2 = np.sum((x[sel] - np.asarray(projectile_centre, float).reshape(-1)) ** 2, axis=1)
    g = gid[sel]
    r2min = float(r2.min()) if r2.size else np.inf
    if comm is not None:
        r2min = min(comm.allgather(r2min))
    if not np.isfinite(r2min):
        raise CaseError(f"pressure probe: body {projectile_body_id} has no particles")
    # equidistant candidates differ by round-off only: a relative tolerance, then the smallest gid
    cand = g[r2 <= r2min * (1.0 + 1e-6)]
    best = int(cand.min()) if cand.size else np.iinfo(np.int64).max
    if comm is not None:
        best = min(comm.allgather(best))
    return best


def core_pressure(x0: np.ndarray, m: np.ndarray, pressure: np.ndarray, centre: Sequence[float],
                  radius: float) -> float | None:
    """The mass-weighted mean pressure [Pa] of the particles whose initial
    positions ``x0`` (n, dim) [m] lie within CORE_FRACTION ``radius`` [m] of
    ``centre`` [m]: sum m P / sum m over them, with the masses ``m`` (n,) of
    the geometry mode (kg/m, kg/rad or kg: in RZ the per-radian mass weighs
    each ring by its material, so the rows by the axis count as little as
    they hold). ``pressure`` (n,) [Pa] in the same particle order; None when
    no particle started in the core. Serial, on whole-run arrays."""
    d = np.linalg.norm(np.asarray(x0, float) - np.asarray(centre, float).reshape(-1), axis=1)
    core = d < CORE_FRACTION * radius
    if not np.any(core):
        return None
    return float(np.sum(m[core] * pressure[core]) / np.sum(m[core]))
