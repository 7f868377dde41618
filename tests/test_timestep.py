"""The adaptive time step: the smallest of its three limits, collective."""
import numpy as np
import pytest

from sphpetsc.schemes.timestep import adaptive_dt


def test_each_limit_and_the_cap(comm):
    h = np.full(4, 1.5e-4)
    c_s = np.full(4, 3000.0)
    y0 = np.full(4, 3e8)
    u = np.zeros((4, 2))
    # shear wave only: cfl * h / c_s
    assert adaptive_dt(comm, h, u, c_s, y0, 0.0, 0.2) == pytest.approx(0.2 * 1.5e-4 / 3000.0)
    # a fast particle on the last rank only: every rank gets its limit
    if comm.rank == comm.size - 1:
        u[2] = [6000.0, 8000.0]  # |u| = 1e4 m/s
    assert adaptive_dt(comm, h, u, c_s, y0, 0.0, 0.2) == pytest.approx(0.2 * 1.5e-4 / 1e4)
    # stress rate: Y0 / |dS/dt|
    assert adaptive_dt(comm, h, np.zeros((4, 2)), c_s, y0, 3e17, 0.2) == pytest.approx(0.2 * 3e8 / 3e17)
    # the cap
    assert adaptive_dt(comm, h, np.zeros((4, 2)), c_s, y0, 0.0, 0.2, dt_max=1e-9) == 1e-9
