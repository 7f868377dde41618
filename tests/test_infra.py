"""The MPI safety net: a failure on one rank must end the whole job quickly.

The subprocess tests launch their own ``mpirun -n 2`` and so are marked
``skip_in_parallel``; the in-process tests run on any number of ranks.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sphpetsc.mpiutil import install_abort_hook, root_print
from sph_setup import mpi_env as _mpi_env

REPO = Path(__file__).resolve().parents[1]
CONFTEST = Path(__file__).resolve().parent / "conftest.py"

#: a healthy job of this size starts in a few seconds; a hang is stopped at 60 s
QUICK = 30.0
BACKSTOP = 60.0


def _mpirun(nproc: int, *args: str, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    mpirun = shutil.which("mpirun")
    assert mpirun is not None, "mpirun not found (Debian package openmpi-bin)"
    cmd = [mpirun, "-n", str(nproc), "--oversubscribe", *args]
    start = time.monotonic()
    try:
        proc = subprocess.run(
            cmd, cwd=cwd, env=_mpi_env(), stdin=subprocess.DEVNULL,
            capture_output=True, text=True, timeout=BACKSTOP,
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{' '.join(cmd)} hung for {BACKSTOP:.0f} s\nstdout:\n{exc.stdout}\nstderr:\n{exc.stderr}")
    return proc, time.monotonic() - start


def _describe(proc: subprocess.CompletedProcess) -> str:
    return f"exit status {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"


# --- install_abort_hook ------------------------------------------------------

ABORT_SCRIPT = """\
from mpi4py import MPI
from sphpetsc.mpiutil import install_abort_hook

install_abort_hook()
install_abort_hook()  # idempotent
comm = MPI.COMM_WORLD
if comm.Get_rank() == {bad_rank}:
    raise RuntimeError("deliberate error on rank {bad_rank}")
comm.Barrier()  # without the hook the healthy ranks wait here forever
print("rank", comm.Get_rank(), "passed the barrier", flush=True)
"""


@pytest.mark.skip_in_parallel
def test_abort_hook_ends_two_rank_job_when_one_rank_raises(tmp_path):
    script = tmp_path / "raise_on_rank1.py"
    script.write_text(ABORT_SCRIPT.format(bad_rank=1))
    proc, elapsed = _mpirun(2, sys.executable, str(script), cwd=tmp_path)
    assert proc.returncode != 0, _describe(proc)
    assert elapsed < QUICK, f"took {elapsed:.1f} s\n" + _describe(proc)
    assert "deliberate error on rank 1" in proc.stderr, _describe(proc)
    assert "[rank 1/2]" in proc.stderr, _describe(proc)
    assert "passed the barrier" not in proc.stdout, _describe(proc)


@pytest.mark.skip_in_parallel
@pytest.mark.slow
def test_abort_hook_single_process_exits_1_with_traceback(tmp_path):
    script = tmp_path / "raise_on_rank0.py"
    script.write_text(ABORT_SCRIPT.format(bad_rank=0))
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=_mpi_env(),
        stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=BACKSTOP,
    )
    assert proc.returncode == 1, _describe(proc)
    assert "Traceback" in proc.stderr and "deliberate error on rank 0" in proc.stderr
    assert "[rank" not in proc.stderr, "no rank prefix on one process"


def test_install_abort_hook_is_idempotent():
    saved = sys.excepthook
    try:
        install_abort_hook()
        first = sys.excepthook
        install_abort_hook()
        assert sys.excepthook is first
        assert first is not sys.__excepthook__
    finally:
        sys.excepthook = saved


def test_root_print_only_on_rank_zero(comm, capsys):
    root_print("hello from", "root", sep="-", comm=comm)
    out = capsys.readouterr().out
    assert out == ("hello from-root\n" if comm.Get_rank() == 0 else "")


# --- the conftest safety net -------------------------------------------------

PYTEST_INI = """\
[pytest]
addopts = --strict-markers -ra -p no:cacheprovider
markers =
    skip_in_parallel: test runs only on one MPI rank
    slow: longer test
"""

FAILING_TESTS = """\
def test_fails_on_rank1(comm):
    assert comm.Get_rank() != 1, "deliberate failure on rank 1"


def test_collective_after(comm):
    assert comm.allreduce(1) == comm.Get_size()
"""

PASSING_TESTS = """\
import pytest


def test_allreduce(comm):
    assert comm.allreduce(comm.Get_rank()) == sum(range(comm.Get_size()))


def test_shared_tmp(comm, mpi_tmp_path):
    assert comm.allgather(str(mpi_tmp_path)) == [str(mpi_tmp_path)] * comm.Get_size()


@pytest.mark.skip_in_parallel
def test_serial_only(comm):
    assert comm.Get_size() == 1
"""


def _pytest_project(tmp_path: Path, tests: str) -> Path:
    proj = tmp_path / "proj"
    proj.mkdir()
    shutil.copy(CONFTEST, proj / "conftest.py")
    (proj / "pytest.ini").write_text(PYTEST_INI)
    (proj / "test_tiny.py").write_text(textwrap.dedent(tests))
    return proj


@pytest.mark.skip_in_parallel
@pytest.mark.slow
def test_two_rank_pytest_with_failure_on_rank1_ends_quickly(tmp_path):
    proj = _pytest_project(tmp_path, FAILING_TESTS)
    proc, elapsed = _mpirun(2, sys.executable, "-m", "pytest", "-q", "--color=no", str(proj), cwd=proj)
    assert proc.returncode != 0, _describe(proc)
    assert elapsed < QUICK, f"took {elapsed:.1f} s\n" + _describe(proc)
    assert "deliberate failure on rank 1" in proc.stderr, _describe(proc)
    assert "[rank 1/2] FAILED" in proc.stderr, _describe(proc)


@pytest.mark.skip_in_parallel
@pytest.mark.slow
def test_two_rank_pytest_passing_prints_one_summary(tmp_path):
    proj = _pytest_project(tmp_path, PASSING_TESTS)
    proc, elapsed = _mpirun(2, sys.executable, "-m", "pytest", "--color=no", str(proj), cwd=proj)
    assert proc.returncode == 0, _describe(proc)
    summaries = [line for line in proc.stdout.splitlines() if " passed" in line]
    assert len(summaries) == 1, _describe(proc)
    assert "2 passed, 1 skipped" in summaries[0], _describe(proc)
    assert proc.stdout.count("test session starts") == 1, _describe(proc)
