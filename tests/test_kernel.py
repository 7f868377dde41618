"""Cubic-spline kernel (E7, E9): normalisation, support, derivative."""
import numpy as np
import pytest

from sphpetsc import kernel


def _lattice_r(dim: int, n: int = 8) -> np.ndarray:
    g = np.arange(-n, n + 1, dtype=float)
    grids = np.meshgrid(*([g] * dim), indexing="ij")
    return np.sqrt(sum(a * a for a in grids)).ravel()


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("h_over_dx", [2.0, 2.5])
def test_lattice_sum_is_one(dim, h_over_dx):
    # sum_b W(r_ab) dx^nu over a unit lattice (dx = 1) around an interior point.
    total = kernel.w(_lattice_r(dim), h_over_dx, dim).sum()
    assert abs(total - 1.0) < 1e-3


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lattice_sum_at_benchmark_ratio(dim):
    # At h = 1.5 dx (the benchmark) the lattice error of the cubic spline is a few 1e-3.
    total = kernel.w(_lattice_r(dim), 1.5, dim).sum()
    assert abs(total - 1.0) < 5e-3


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_continuum_normalisation(dim):
    # integral of W over R^dim = 1 (radial quadrature).
    h = 0.7
    r = np.linspace(0.0, 2 * h, 200001)
    shell = {1: 2.0, 2: 2 * np.pi * r, 3: 4 * np.pi * r**2}[dim]
    assert np.trapz(kernel.w(r, h, dim) * shell, r) == pytest.approx(1.0, rel=1e-8)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_zero_outside_support(dim):
    h = 0.3
    r = np.array([2 * h, 2 * h * (1 + 1e-12), 3 * h, 10 * h])
    assert np.all(kernel.w(r, h, dim) == 0.0)
    assert np.all(kernel.dwdr(r, h, dim) == 0.0)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_derivative_matches_finite_difference(dim):
    h = 1.3e-4
    r = np.linspace(0.01 * h, 1.99 * h, 397)
    eps = 1e-7 * h
    fd = (kernel.w(r + eps, h, dim) - kernel.w(r - eps, h, dim)) / (2 * eps)
    scale = np.abs(kernel.dwdr(r, h, dim)).max()
    assert np.abs(kernel.dwdr(r, h, dim) - fd).max() < 1e-6 * scale
    assert np.all(kernel.dwdr(r, h, dim) <= 0.0)


def test_grad_factor_with_a_shared_scale_is_bitwise_the_same():
    # Pairs whose h_ab did not change share kappa / h^(dim+2) (the geometry at x~).
    rng = np.random.default_rng(3)
    h = rng.uniform(1e-4, 2e-4, 500)
    r = rng.uniform(0.0, 2.2, 500) * h
    for dim in (1, 2, 3):
        assert np.array_equal(kernel.grad_factor(r, h, dim, kernel.grad_scale(h, dim)),
                              kernel.grad_factor(r, h, dim))
