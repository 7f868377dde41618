"""Smoothing kernels (E7, E9; Wendland C2/C4): normalisation, support,
derivative, the Fourier-transform sign that decides the pairing mode, and
the registry that chooses one by name."""
import numpy as np
import pytest
from scipy.special import j0

from sphpetsc.core import kernel
from sphpetsc.errors import CaseError
from sphpetsc.registry import Registry
from sphpetsc.settings import section

# Every kernel with every dimension it supports.
KERNEL_DIMS = [(name, dim) for name, k in kernel.KERNELS.items() for dim in sorted(k.KAPPA)]


def _lattice_r(dim: int, n: int = 8) -> np.ndarray:
    g = np.arange(-n, n + 1, dtype=float)
    grids = np.meshgrid(*([g] * dim), indexing="ij")
    return np.sqrt(sum(a * a for a in grids)).ravel()


@pytest.mark.parametrize("name,dim", KERNEL_DIMS)
@pytest.mark.parametrize("h_over_dx", [2.0, 2.5])
def test_lattice_sum_is_one(name, dim, h_over_dx):
    # sum_b W(r_ab) dx^nu over a unit lattice (dx = 1) around an interior point:
    # within 1e-3 for the cubic spline; the Wendland functions' larger central
    # value biases the sum up (Dehnen & Aly 2012: 1.2e-3 for C2 in 2D at h = 2 dx).
    total = kernel.KERNELS.get(name)().w(_lattice_r(dim), h_over_dx, dim).sum()
    assert abs(total - 1.0) < (1e-3 if name == "cubic_spline" else 2e-3)


@pytest.mark.parametrize("name,dim", KERNEL_DIMS)
def test_lattice_sum_at_benchmark_ratio(name, dim):
    # At h = 1.5 dx (the benchmark) the lattice error is a few 1e-3 (C2 in 2D: 5.1e-3).
    total = kernel.KERNELS.get(name)().w(_lattice_r(dim), 1.5, dim).sum()
    assert abs(total - 1.0) < (5e-3 if name == "cubic_spline" else 6e-3)


@pytest.mark.parametrize("name,dim", KERNEL_DIMS)
def test_continuum_normalisation(name, dim):
    # integral of W over R^dim = 1 (radial quadrature).
    h = 0.7
    r = np.linspace(0.0, 2 * h, 200001)
    shell = {1: 2.0, 2: 2 * np.pi * r, 3: 4 * np.pi * r**2}[dim]
    assert np.trapz(kernel.KERNELS.get(name)().w(r, h, dim) * shell, r) == pytest.approx(1.0, rel=1e-8)


@pytest.mark.parametrize("name,dim", KERNEL_DIMS)
def test_zero_outside_support(name, dim):
    k = kernel.KERNELS.get(name)()
    h = 0.3
    r = np.array([2 * h, 2 * h * (1 + 1e-12), 3 * h, 10 * h])
    assert np.all(k.w(r, h, dim) == 0.0)
    assert np.all(k.dwdr(r, h, dim) == 0.0)


@pytest.mark.parametrize("name,dim", KERNEL_DIMS)
def test_derivative_matches_finite_difference(name, dim):
    k = kernel.KERNELS.get(name)()
    h = 1.3e-4
    r = np.linspace(0.01 * h, 1.99 * h, 397)
    eps = 1e-7 * h
    fd = (k.w(r + eps, h, dim) - k.w(r - eps, h, dim)) / (2 * eps)
    scale = np.abs(k.dwdr(r, h, dim)).max()
    assert np.abs(k.dwdr(r, h, dim) - fd).max() < 1e-6 * scale
    assert np.all(k.dwdr(r, h, dim) <= 0.0)


@pytest.mark.parametrize("name", list(kernel.KERNELS))
def test_grad_factor_with_a_shared_scale_is_bitwise_the_same(name):
    # Pairs whose h_ab did not change share kappa / h^(dim+2) (the geometry at x~).
    k = kernel.KERNELS.get(name)()
    rng = np.random.default_rng(3)
    h = rng.uniform(1e-4, 2e-4, 500)
    r = rng.uniform(0.0, 2.2, 500) * h
    for dim in k.KAPPA:
        assert np.array_equal(k.grad_factor(r, h, dim, k.grad_scale(h, dim)), k.grad_factor(r, h, dim))


def test_cubic_spline_gradient_shape_is_e7s_derivative_bit_for_bit():
    # f'(q) / q of E7 branch by branch, at the breakpoints and in random
    # order: -3 + 9/4 q below 1, -3/4 (2 - q)^2 / q to 2, and +0.0 from 2 on
    # (a -0.0 there would change a digest of the sums it enters).
    q = np.concatenate([[0.0, 1e-300, 1.0 - 1e-16, 1.0, 4.0 / 3.0, 2.0 - 4e-16, 2.0, 2.0 + 4e-16, 3.0, 1e300],
                        np.random.default_rng(9).uniform(0.0, 2.5, 10000)])
    want = np.array([-3.0 + 2.25 * v if v < 1.0 else (-0.75 * ((2.0 - v) * (2.0 - v)) / v if v < 2.0 else 0.0)
                     for v in q])
    got = kernel.CUBIC_SPLINE.grad_shape(q)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


SHAPES = {  # f(q) of each kernel, written out with Python's own powers (E7; Wendland C2, C4)
    "cubic_spline": lambda q: 1.0 - 1.5 * q**2 + 0.75 * q**3 if q < 1.0 else 0.25 * max(2.0 - q, 0.0) ** 3,
    "wendland_c2": lambda q: max(1.0 - 0.5 * q, 0.0) ** 4 * (1.0 + 2.0 * q),
    "wendland_c4": lambda q: max(1.0 - 0.5 * q, 0.0) ** 6 * (1.0 + 3.0 * q + 35.0 / 12.0 * q * q),
}


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_each_kernels_shape_and_gradient_are_its_formula(name):
    # The vectorised shape (powers as products) against the formula at the breakpoints and at
    # random q, to round-off; f'(q)/q against the formula's derivative by central differences.
    q = np.concatenate([[0.0, 1.0 - 1e-16, 1.0, 4.0 / 3.0, 2.0 - 4e-16, 2.0, 3.0],
                        np.random.default_rng(4).uniform(0.0, 2.5, 2000)])
    k, f = kernel.KERNELS.get(name)(), SHAPES[name]
    assert k.shape(q) == pytest.approx([f(v) for v in q], rel=1e-14, abs=1e-16)
    inner = q[(q > 1e-3) & (np.abs(q - 1.0) > 1e-3) & (q < 2.0 - 1e-3)]
    d = 1e-6
    slope = [(f(v + d) - f(v - d)) / (2 * d) / v for v in inner]
    assert k.grad_shape(inner) == pytest.approx(slope, rel=1e-6, abs=1e-8)


def test_unsupported_dimension_is_refused():
    with pytest.raises(ValueError, match="wendland_c2 kernel supports dimensions"):
        kernel.KERNELS.get("wendland_c2")().w(np.ones(3), 1.0, 1)


def _fourier_2d(name: str, kh: np.ndarray) -> np.ndarray:
    """The 2D Fourier transform (Hankel transform of order 0) of W(r, h = 1)."""
    r = np.linspace(0.0, 2.0, 20001)
    w = kernel.KERNELS.get(name)().w(r, 1.0, 2)
    return np.array([np.trapz(w * j0(k * r) * 2 * np.pi * r, r) for k in kh])


@pytest.mark.slow
def test_pairing_mode_is_the_cubic_splines_negative_fourier_transform():
    # Dehnen & Aly (2012): a kernel whose Fourier transform goes negative has a
    # pairing mode; Wendland functions are positive definite in their dimension.
    # Independent of the code: the 2D cubic spline dips to about -6.4e-4 near
    # k h = 7.3 (quadrature error ~1e-7 here).
    kh = np.linspace(0.1, 40.0, 800)
    assert _fourier_2d("cubic_spline", kh).min() < -5e-4
    for name in ("wendland_c2", "wendland_c4"):
        assert _fourier_2d(name, kh).min() > -1e-6


def test_kernels_are_a_registry_chosen_by_name():
    assert kernel.KERNELS.names() == ("cubic_spline", "wendland_c2", "wendland_c4")
    assert kernel.KERNELS.default == "cubic_spline" == section("numerics")["kernel"].default
    assert section("numerics")["kernel"].choices is kernel.KERNELS
    assert isinstance(kernel.KERNELS.get("wendland_c4")(), kernel.WendlandC4)
    with pytest.raises(CaseError) as info:
        kernel.KERNELS.get("gaussian")
    assert str(info.value) == ("numerics.kernel: unknown kernel 'gaussian'; give one of 'cubic_spline', "
                               "'wendland_c2', 'wendland_c4'")


def test_a_new_kernel_is_one_registered_class():
    # A kernel class in a registry of its own is found by name with nothing else changed.
    kernels = Registry("kernel", "numerics.kernel")

    @kernels.register
    class Quartic(kernel.Kernel):  # f = (1 - q/2)^4, in 2D only
        name = "quartic"
        KAPPA = {2: 15.0 / (4.0 * np.pi)}

        def shape(self, q):
            return np.maximum(1.0 - 0.5 * q, 0.0) ** 4

        def grad_shape(self, q):
            return -2.0 * np.maximum(1.0 - 0.5 * q, 0.0) ** 3 / np.maximum(q, 1e-300)

    k = kernels.get("quartic")()
    assert k.w(np.array([0.0, 2.0]), 1.0, 2).tolist() == [15.0 / (4.0 * np.pi), 0.0]
    r = np.linspace(0.0, 2.0, 200001)
    assert np.trapz(k.w(r, 1.0, 2) * 2 * np.pi * r, r) == pytest.approx(1.0, rel=1e-8)
    assert kernels.names() == ("quartic",) and "quartic" not in kernel.KERNELS
