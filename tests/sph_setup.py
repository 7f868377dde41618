"""Shared set-up for the tests: values of particles distributed over a
communicator gathered by global id (the lattice patches and their
distribution by the real decomposition, migration and halo code are
:mod:`sphpetsc.setup.blocks`', which drivers/bench_operators.py times the
operators on), the environment of a nested mpirun and the PPE's options."""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
from mpi4py import MPI

from sphpetsc.core.particles import Particles

REPO = Path(__file__).resolve().parents[1]


def load_driver(name: str):
    """The module of drivers/``name``.py, imported (a driver's functions in a test)."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(name, REPO / "drivers" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def assert_aluminium_shock(metrics: dict, what: str) -> None:
    """A planar impact of aluminium on aluminium at 1 km/s (u_p = 500 m/s):
    the run's ``metrics`` (analysis.shock) take the Howell-Ball aluminium's
    Hugoniot, U_s = c0 + s u_p and P = rho0 U_s u_p (computed here), as
    their reference, and the plateau and the shock speed are within 5 % of
    it; prints them with ``what`` the run."""
    import pytest

    u_p, c0, s, rho0 = 500.0, 5328.0, 1.338, 2785.0
    speed = c0 + s * u_p
    pressure = rho0 * speed * u_p / 1e9
    assert metrics["shock_speed_hugoniot_m_s"] == pytest.approx(speed, rel=1e-12)
    assert metrics["p_hugoniot_GPa"] == pytest.approx(pressure, rel=1e-12)
    assert metrics["p_plateau_GPa"] == pytest.approx(pressure, rel=0.05)
    assert metrics["shock_speed_m_s"] == pytest.approx(speed, rel=0.05)
    print(f"{what}: plateau {metrics['p_plateau_GPa']:.3f} GPa (Hugoniot {pressure:.3f}, "
          f"{metrics['p_plateau_GPa'] / pressure - 1:+.2%}), speed {metrics['shock_speed_m_s']:.0f} m/s "
          f"(Hugoniot {speed:.0f}, {metrics['shock_speed_m_s'] / speed - 1:+.2%})")


def shared_dir(comm: MPI.Comm, factory, name: str) -> Path:
    """A new directory of ``factory`` (pytest's tmp_path_factory) for all ranks (rank 0's)."""
    path = factory.mktemp(name) if comm.rank == 0 else None
    return type(factory.getbasetemp())(comm.bcast(str(path) if path else None))


#: the planar runs of this session, by their overrides (:func:`planar_run`)
_PLANAR_RUNS: dict = {}


def planar_run(comm: MPI.Comm, factory, sets: Sequence[str]) -> tuple[dict, Path]:
    """cases/planar_impact.toml with the overrides ``sets``, run once per test
    session (tests/test_shock.py and tests/test_shock_viscosity.py share the
    compressible projection's Al-Al run at 1 km/s): its metrics and its
    output directory (:func:`shared_dir`). Collective."""
    from sphpetsc.run.simulation import Simulation
    from sphpetsc.setup.case import load_case

    key = tuple(sets)
    if key not in _PLANAR_RUNS:
        outdir = shared_dir(comm, factory, "planar")
        case = load_case(REPO / "cases" / "planar_impact.toml", [*sets, f"output.directory={outdir}"])
        _PLANAR_RUNS[key] = (Simulation(comm, case, outdir).run(), outdir)
    return _PLANAR_RUNS[key]


def check_verney_collapse(comm, outdir, geometry: str, speed: float, share: float, dx: float) -> None:
    """The Verney shell's run in ``geometry`` at ``speed`` [m/s] and ``dx``
    [m] (drivers/verney_report.py): its kinetic energy at the start G7's
    times ``share`` (the part of the whole shell the run holds) to 2 %, at
    rest (below 5 %) at the end, and the inner radius there G9's to 5 %."""
    import pytest

    from sphpetsc.analysis import collapse

    verney = load_driver("verney_report")
    got = verney.collapse_run(comm, geometry, speed, dx, outdir)
    rho0, y0, inner0, outer0 = verney.BERYLLIUM["rho0"], verney.BERYLLIUM["Y0"], verney.INNER, verney.OUTER
    assert got["kinetic0_J"] == pytest.approx(collapse.spherical_kinetic_energy(rho0, speed, inner0, outer0) * share,
                                              rel=0.02)
    assert got["least_kinetic_over_start"] < 0.05 and got["inner_radius_m"] is not None
    closed = collapse.spherical_final_inner_radius(rho0, y0, speed, inner0, outer0)
    assert closed == pytest.approx({300.0: 0.07106, 500.0: 0.05503}[speed], abs=1e-5)
    inner = got["inner_radius_m"]
    print(f"inner radius {inner:.5f} m, closed form {closed:.5f} m, {inner / closed - 1:+.2%}")
    assert inner == pytest.approx(closed, rel=0.05)


def on_full_list(g, values: np.ndarray, n_full: int) -> np.ndarray:
    """Per-pair ``values`` of a PairGeometry ``g`` as values on the full pair
    list (``n_full`` pairs) it was cut from (zeros on the pairs its margin left out)."""
    if g.full_index is None:
        return values
    out = np.zeros(n_full)
    out[g.full_index] = values
    return out


def by_gid(p: Particles, values: np.ndarray, n_global: int) -> np.ndarray:
    """Owned ``values`` of every rank, placed at their global id (other slots NaN)."""
    out = np.full((n_global, *values.shape[1:]), np.nan)
    out[p.gid[: p.n_owned]] = values
    return out


def gather_by_gid(comm: MPI.Comm, p: Particles, values: np.ndarray, n_global: int) -> np.ndarray:
    """Owned ``values`` of all ranks assembled at their global ids, on every rank."""
    local = by_gid(p, values, n_global)
    local = np.nan_to_num(local, nan=0.0) * 1.0
    mask = np.zeros(n_global)
    mask[p.gid[: p.n_owned]] = 1.0
    total = np.empty_like(local)
    comm.Allreduce(local, total, op=MPI.SUM)
    count = np.empty_like(mask)
    comm.Allreduce(mask, count, op=MPI.SUM)
    assert np.all(count == 1.0), "every global id must be owned by exactly one rank"
    return total


#: a process started without mpirun is its own one-rank job without starting
#: OpenMPI's daemon (nothing here spawns or connects ranks): 0.2-0.4 s less of
#: every serial subprocess that imports mpi4py (tests/conftest.py sets it for
#: the test process, whose environment the subprocesses inherit)
SINGLETON_ISOLATED = {"OMPI_MCA_ess_singleton_isolated": "1"}


def mpi_env() -> dict[str, str]:
    """os.environ without the variables of an enclosing MPI launch, plus the
    settings OpenMPI needs here (root, oversubscription, container btl), no
    wait before it kills the other ranks of a job one rank of which exited
    non-zero (OpenMPI's default waits 1 s: a second of every test of a bad
    input's exit 2), ranks that wait yield their core (on a machine shared
    with other work a spinning rank holds the core the rank it waits for
    needs) and a process started without mpirun initialises MPI alone
    (SINGLETON_ISOLATED)."""
    nested = "OMPI_COMM_WORLD_SIZE" in os.environ or any(k.startswith("PMIX_") for k in os.environ)
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PMIX_", "ORTE_", "OPAL_"))
        and not (k.startswith("OMPI_") and (nested or not k.startswith("OMPI_MCA_")))
    }
    env.update(
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_rmaps_base_oversubscribe="1",
        OMPI_MCA_btl_vader_single_copy_mechanism="none",
        OMPI_MCA_odls_base_sigkill_timeout="0",
        OMPI_MCA_mpi_yield_when_idle="1",
        **SINGLETON_ISOLATED,
        OMP_NUM_THREADS="1",
        PYTHONPATH=os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p),
        PYTHONUNBUFFERED="1",
    )
    return env


@contextmanager
def ppe_options(pinned: Sequence[tuple[str, str]] = (), prefixes: Sequence[str] | None = None) -> Iterator:
    """The PETSc options database with ``pinned`` (name, value) pairs set over
    whatever it holds and the code defaults of every solver under them (each
    options prefix of ``ppe.SOLVERS``, as a run's ``ppe.apply_options`` puts
    them; ``prefixes``: only these); afterwards it is as it was (options
    added removed, values changed or removed reset)."""
    from petsc4py import PETSc

    from sphpetsc.petsc_setup import apply_defaults
    from sphpetsc.solvers.ppe import SOLVERS, default_options

    opts = PETSc.Options()
    before = opts.getAll()
    for name, value in pinned:
        opts.setValue(name, value)
    for prefix in SOLVERS if prefixes is None else prefixes:
        apply_defaults(default_options(prefix))
    try:
        yield opts
    finally:
        after = opts.getAll()
        for name in after:
            if name not in before:
                opts.delValue("-" + name)
        for name, value in before.items():
            if after.get(name) != value:
                opts.setValue(name, value)
