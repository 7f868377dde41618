"""Shared pytest set-up so the same suite runs on 1 and on N MPI ranks.

    python -m pytest                                   # one process
    mpirun -n 2 --oversubscribe python -m pytest       # two ranks

Under mpirun (size > 1):

* the first failed report on any rank (collection, setup, call or teardown)
  is printed to stderr with the rank number and then ``COMM_WORLD.Abort(1)``
  ends the whole job, so the other ranks never wait forever in a collective;
* ranks > 0 have no terminal reporter: rank 0 prints the one summary;
* tests marked ``skip_in_parallel`` are skipped.

Under mpirun, after every test an autouse fixture runs ``gc.collect()`` (so
PETSc objects are destroyed on all ranks at the same point) and
``COMM_WORLD.Barrier()``; one process has no other rank to keep in step
and skips both (they were a third of the quick subset's time there).

Fixtures: ``comm`` (MPI.COMM_WORLD) and ``mpi_tmp_path`` (one directory
shared by all ranks: rank 0's ``tmp_path``).
"""
from __future__ import annotations

import gc
import os
import sys

from sphpetsc.petsc_setup import ensure_petsc_dir

# Before anything imports petsc4py (Debian's .pth reads PETSC_DIR at start-up).
ensure_petsc_dir()
# Before mpi4py starts MPI: a process without mpirun (this one on one process,
# and the serial subprocesses the tests start, which inherit it) is its own
# one-rank job without OpenMPI's daemon (sph_setup.SINGLETON_ISOLATED).
os.environ.setdefault("OMPI_MCA_ess_singleton_isolated", "1")

import pytest  # noqa: E402
from mpi4py import MPI  # noqa: E402

_WORLD = MPI.COMM_WORLD
RANK: int = _WORLD.Get_rank()
SIZE: int = _WORLD.Get_size()


@pytest.hookimpl(trylast=True)
def pytest_configure(config: pytest.Config) -> None:
    """On ranks > 0 drop the terminal reporter: only rank 0 reports."""
    if SIZE > 1 and RANK > 0:
        reporter = config.pluginmanager.getplugin("terminalreporter")
        if reporter is not None:
            config.pluginmanager.unregister(reporter)


def pytest_collection_modifyitems(config: pytest.Config, items: list) -> None:
    """Skip ``skip_in_parallel`` tests when running on more than one rank."""
    if SIZE <= 1:
        return
    skip = pytest.mark.skip(reason=f"skip_in_parallel: runs only on one rank (size={SIZE})")
    for item in items:
        if item.get_closest_marker("skip_in_parallel") is not None:
            item.add_marker(skip)


def _abort_on_failure(report, what: str) -> None:
    """Print a failed report with the rank number, then abort the MPI job."""
    if SIZE <= 1 or not report.failed:
        return
    try:
        text = report.longreprtext
    except Exception:  # pragma: no cover - defensive
        text = str(report.longrepr)
    sys.stdout.flush()
    sys.stderr.write(
        f"\n[rank {RANK}/{SIZE}] FAILED {report.nodeid or '<collection>'} ({what})\n"
        f"{text}\n"
        f"[rank {RANK}/{SIZE}] aborting the MPI job (MPI.COMM_WORLD.Abort(1))\n"
    )
    sys.stderr.flush()
    _WORLD.Abort(1)


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    _abort_on_failure(report, report.when)


def pytest_collectreport(report: pytest.CollectReport) -> None:
    # A module that fails to import on one rank only would otherwise leave
    # the other ranks waiting in the first collective of the next test.
    _abort_on_failure(report, "collection")


@pytest.fixture(autouse=True)
def _mpi_sync_after_test():
    """After each test under mpirun: collect garbage, then wait for all ranks."""
    yield
    if _WORLD.size > 1:
        gc.collect()
        _WORLD.Barrier()


@pytest.fixture(scope="session")
def comm():
    """MPI.COMM_WORLD."""
    return _WORLD


@pytest.fixture
def mpi_tmp_path(tmp_path):
    """A temporary directory that is the same on every rank (rank 0's tmp_path)."""
    return type(tmp_path)(_WORLD.bcast(str(tmp_path), root=0))
