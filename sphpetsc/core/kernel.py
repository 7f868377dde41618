"""Smoothing kernels W(r, h) with support 2h and their radial derivatives (E7, E9).

``numerics.kernel`` picks one of :data:`KERNELS`, a registry of the kernel
classes by name (``KERNELS.get(name)()`` makes one):

- ``"cubic_spline"``: the method's M4 cubic spline (E7), the default;
- ``"wendland_c2"``, ``"wendland_c4"``: Wendland's C2 and C4 functions
  (Dehnen & Aly 2012), whose Fourier transforms are non-negative, so they
  have no pairing mode: two particles closer than their neighbours feel no
  force that pulls them together (docs/METHOD.md, section 6).

Each kernel is W = norm(h) f(q), q = r/h in [0, 2]; lengths in metres, W in
1/m^dim, dW/dr in 1/m^(dim+1).
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from sphpetsc.registry import Registry
from sphpetsc.settings import Setting, declare

#: the kernels by their ``numerics.kernel`` name (the first registered is the default)
KERNELS: Registry = Registry("kernel", "numerics.kernel")


class Kernel:
    """W(r, h) = kappa_dim / h^dim f(r/h) with f = 0 for q >= 2 (subclasses
    give kappa and f)."""

    name = ""
    #: kappa per dimension (the dimensions the kernel supports)
    KAPPA: dict[int, float] = {}

    def _norm(self, h: np.ndarray | float, dim: int) -> np.ndarray:
        if dim not in self.KAPPA:
            raise ValueError(f"the {self.name} kernel supports dimensions {sorted(self.KAPPA)} (got {dim})")
        h = np.asarray(h, dtype=float)
        # h^dim as products: numpy's h ** 3 calls pow per element (19 times
        # slower than h * h * h on a 3D rank's pairs); h ** 2 was h * h already
        return self.KAPPA[dim] / (h if dim == 1 else h * h if dim == 2 else h * h * h)

    def shape(self, q: np.ndarray) -> np.ndarray:
        """f(q) for q >= 0 (zero from q = 2 on)."""
        raise NotImplementedError

    def grad_shape(self, q: np.ndarray) -> np.ndarray:
        """f'(q) / q, finite at q = 0, zero from q = 2 on."""
        raise NotImplementedError

    def w(self, r: np.ndarray, h: np.ndarray | float, dim: int = 2) -> np.ndarray:
        """Kernel value W(r, h) for distances r >= 0 [m], smoothing length h [m]."""
        return self._norm(h, dim) * self.shape(np.asarray(r, dtype=float) / h)

    def grad_scale(self, h: np.ndarray | float, dim: int = 2) -> np.ndarray:
        """kappa / h^(dim+2) [1/m^(dim+2)]: the factor of :meth:`grad_factor`
        that depends on h only (pairs whose h_ab did not change can share it)."""
        return self._norm(h, dim) / np.square(h)

    def grad_factor(self, r: np.ndarray, h: np.ndarray | float, dim: int = 2,
                    scale: np.ndarray | None = None) -> np.ndarray:
        """(dW/dr) / r [1/m^(dim+2)], so that grad_a W_ab = grad_factor * r_ab (E9);
        finite at r = 0 (where r_ab = 0 makes the gradient zero), zero for r >= 2h.
        ``scale`` = ``grad_scale(h, dim)`` when already at hand."""
        s = np.asarray(r, dtype=float) / h
        return (self.grad_scale(h, dim) if scale is None else scale) * self.grad_shape(s)

    def dwdr(self, r: np.ndarray, h: np.ndarray | float, dim: int = 2) -> np.ndarray:
        """Radial derivative dW/dr (grad_a W_ab = dW/dr * r_ab / |r_ab|, E9):
        non-positive everywhere, zero at r = 0 and for r >= 2h."""
        return np.asarray(r, dtype=float) * self.grad_factor(r, h, dim)

    def lattice_sum(self, h_over_dx: float, dim: int = 2) -> float:
        """sum_b V_b W_ab [-] at a particle of an infinite square lattice of
        spacing dx (V = dx^dim) with h = ``h_over_dx`` dx, itself included:
        the kernel sum (operators.kernel_sum) a full support gives there
        (1.0034 for the 2D cubic spline at h = 1.5 dx)."""
        reach = int(np.ceil(2.0 * h_over_dx))
        axis = np.arange(-reach, reach + 1, dtype=float)
        r = np.sqrt(sum(c * c for c in np.meshgrid(*[axis] * dim, indexing="ij")))
        return float(np.sum(self.w(r, h_over_dx, dim)))

    def surface_depth(self, gamma: np.ndarray, dim: int = 2) -> np.ndarray:
        """Depth q = d / h [-] below a flat free surface at which the ``dim``-D
        kernel's integral over the material's half-space is ``gamma`` (the
        kernel sum over a lattice's, operators.kernel_sum): 1/2 on the
        surface, in 2D 0.72 at q = 1/3 (a lattice's outer row at h = 1.5 dx),
        0.96 at q = 1, one from q = 2 on. Clipped to [0, 2]."""
        q, integral = self._half_plane if dim == 2 else self._half_space(dim)
        return np.clip(np.interp(gamma, integral, q), 0.0, 2.0)

    @cached_property
    def _half_plane(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, the 2D kernel's integral over y < q h) on a grid of q in [-2, 2]."""
        q = np.linspace(-2.0, 2.0, 801)
        t, s = np.meshgrid(q, q, indexing="ij")
        line = np.trapz(self.w(np.hypot(t, s), 1.0, 2), q, axis=0)  # the kernel integrated along the surface
        return q, np.concatenate([[0.0], np.cumsum(0.5 * (line[1:] + line[:-1]) * np.diff(q))])

    def _half_space(self, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """(q, the ``dim``-D kernel's integral over z < q h) on a grid of q in
        [-2, 2], its integral over each plane z = const by rings: 2 pi
        int W(sqrt(z^2 + rho^2)) rho d rho (3D)."""
        q = np.linspace(-2.0, 2.0, 801)
        rho = np.linspace(0.0, 2.0, 401)
        z, r = np.meshgrid(q, rho, indexing="ij")
        plane = 2.0 * np.pi * np.trapz(self.w(np.hypot(z, r), 1.0, dim) * r, rho, axis=1)
        return q, np.concatenate([[0.0], np.cumsum(0.5 * (plane[1:] + plane[:-1]) * np.diff(q))])


@KERNELS.register
class CubicSpline(Kernel):
    """E7: f = 1 - 3/2 q^2 + 3/4 q^3 (q < 1), 1/4 (2 - q)^3 (1 <= q < 2)."""

    name = "cubic_spline"
    KAPPA = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * np.pi), 3: 1.0 / np.pi}

    def shape(self, q: np.ndarray) -> np.ndarray:
        # cubes as products (numpy's ** 3 calls pow per element)
        q2 = q * q
        inner = 1.0 - 1.5 * q2 + 0.75 * (q2 * q)
        t = np.clip(2.0 - q, 0.0, None)
        outer = 0.25 * (t * t * t)
        return np.where(q < 1.0, inner, outer)

    def grad_shape(self, q: np.ndarray) -> np.ndarray:
        inner = -3.0 + 2.25 * q
        outer = -0.75 * np.square(np.maximum(2.0 - q, 0.0)) / np.maximum(q, 1.0)
        # + 0.0: zero from q = 2 on is +0.0, not outer's -0.0 (2.3x faster than
        # the branch as arithmetic, inner * near + outer * ~near, and bitwise it)
        return np.where(q < 1.0, inner, outer) + 0.0


@KERNELS.register
class WendlandC2(Kernel):
    """f = (1 - q/2)^4 (1 + 2q): Wendland's C2 function of support 2h."""

    name = "wendland_c2"
    KAPPA = {2: 7.0 / (4.0 * np.pi), 3: 21.0 / (16.0 * np.pi)}

    def shape(self, q: np.ndarray) -> np.ndarray:
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        t2 = t * t  # powers as products, as in CubicSpline.shape
        return (t2 * t2) * (1.0 + 2.0 * q)

    def grad_shape(self, q: np.ndarray) -> np.ndarray:
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        return -5.0 * (t * t * t)


@KERNELS.register
class WendlandC4(Kernel):
    """f = (1 - q/2)^6 (1 + 3q + 35/12 q^2): Wendland's C4 function of support 2h."""

    name = "wendland_c4"
    KAPPA = {2: 9.0 / (4.0 * np.pi), 3: 495.0 / (256.0 * np.pi)}

    def shape(self, q: np.ndarray) -> np.ndarray:
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        t3 = t * t * t
        return (t3 * t3) * (1.0 + 3.0 * q + (35.0 / 12.0) * q * q)

    def grad_shape(self, q: np.ndarray) -> np.ndarray:
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        t2 = t * t
        return (-14.0 / 3.0) * (t2 * t2 * t) * (1.0 + 2.5 * q)


#: the default kernel, E7 (operators.PairGeometry's default)
CUBIC_SPLINE = CubicSpline()


declare(
    "numerics",
    Setting("h_over_dx", "float", "the smoothing length in units of dx (h0 = h_over_dx dx)", default=1.5,
            low=1.0, high=3.0, example="1.5"),
    Setting("kernel", "choice", "the smoothing kernel: the method's cubic spline (E7) or a Wendland function "
            "(which has no pairing mode)", default=KERNELS.default, choices=KERNELS, group="method"),
)
