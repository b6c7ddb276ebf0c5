"""Polynomial basis families for the flat outputs of Chen 2020 (12)-(13).

A basis object in the style of python-control's ``flatsys.BasisFamily``:
``basis.eval_deriv(i, j, t)`` is the j-th time derivative of the i-th basis
function at time t, and :meth:`BasisFamily.matrix` stacks them for many
times at once. A flat output is ``y(t) = sum_i c_i phi_i(t)``.

Two families:

* :class:`LegendreBasis` (the default of the stance QP): Legendre polynomials
  ``P_i(2 t / T - 1)`` on the normalised time ``s = t / T`` of the horizon
  ``[0, T]``. Their Gram matrix on ``[0, T]`` is diagonal
  (``T / (2 i + 1)``), so the QP's Hessian is as well conditioned as the
  weights make it.
* :class:`MonomialBasis`: the seed's ``phi_0(t) = [1, t, ..., t^N]`` in raw
  time. Kept for output (the seed's coefficients ``alpha``, ``beta``) and as
  the baseline's basis; its Gram matrix on a stance of ~0.25 s has a
  condition number ~1e14 at N = 6 (tests/test_flat_basis.py measures it), so
  the QP is not built on it.

:meth:`LegendreBasis.to_monomial` converts coefficients to the seed's
monomials in t for reporting.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numpy.polynomial import legendre as _leg
from numpy.polynomial import polynomial as _poly

from ..errors import InvalidParameterError

if TYPE_CHECKING:
    import casadi as ca

__all__ = ["BasisFamily", "LegendreBasis", "MonomialBasis", "gauss_nodes"]

#: casadi expressions ``[phi, phi', phi'']`` of a basis (:meth:`BasisFamily.symbolic`).
SymbolicBasis = list[list["ca.SX"]]


def gauss_nodes(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]`` (weights sum to 1).

    Exact for polynomials of degree ``2 n - 1``.
    """
    x, w = _leg.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


class BasisFamily:
    """A family of ``N + 1`` polynomials of degree <= N on the horizon ``[0, T]``.

    Subclasses implement :meth:`normalised`, the derivatives with respect to
    the normalised time ``s = t / T`` (``None`` T means the raw time is used).
    """

    #: True if the functions are defined on the normalised time ``s = t / T``.
    normalised_time = True

    def __init__(self, degree: int) -> None:
        if not isinstance(degree, int) or isinstance(degree, bool) or not 2 <= degree <= 30:
            raise InvalidParameterError("degree", degree, "an integer in [2, 30]")
        self.degree = degree
        self.size = degree + 1

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.degree})"

    def normalised(self, s: npt.ArrayLike, order: int) -> np.ndarray:
        """``d^order phi_i / ds^order`` at the points ``s``: shape ``(len(s), N + 1)``."""
        raise NotImplementedError

    def matrix(self, t: npt.ArrayLike, order: int, T: float = 1.0) -> np.ndarray:
        """``d^order phi_i / dt^order`` at the times ``t`` of a horizon ``T`` [s]."""
        t = np.atleast_1d(np.asarray(t, float))
        if not self.normalised_time:
            return self.normalised(t, order)
        return self.normalised(t / T, order) / T**order

    def eval_deriv(self, i: int, j: int, t: float, T: float = 1.0) -> float:
        """The j-th time derivative of basis function i at time t (python-control's API)."""
        return float(self.matrix([t], j, T)[0, i])

    def __call__(
        self, coefs: npt.ArrayLike, t: npt.ArrayLike, order: int = 0, T: float = 1.0
    ) -> np.ndarray:
        """The order-th derivative of ``sum_i coefs[i] phi_i`` at ``t``."""
        return self.matrix(t, order, T) @ np.asarray(coefs, float)

    def gram(self, T: float, order: int = 0) -> np.ndarray:
        """``int_0^T phi^(order) phi^(order)^T dt``, exact (Gauss-Legendre)."""
        s, w = gauss_nodes(self.size + 1)
        B = self.matrix(s * T, order, T)
        return T * (B.T * w) @ B

    def to_monomial(self, coefs: npt.ArrayLike, T: float) -> np.ndarray:
        """Ascending coefficients in raw time t of ``sum_i coefs[i] phi_i(t)``."""
        raise NotImplementedError

    def symbolic(self, t: ca.SX, T: ca.SX | float) -> SymbolicBasis:
        """casadi expressions ``[phi(t), phi'(t), phi''(t)]`` (lists of N + 1), for laws."""
        raise NotImplementedError


class LegendreBasis(BasisFamily):
    """Legendre polynomials on the normalised horizon: ``phi_i(t) = P_i(2 t / T - 1)``.

    Examples
    --------
    >>> b = LegendreBasis(4)
    >>> round(b.eval_deriv(2, 1, 0.25, T=0.5), 12)   # d/dt P_2(2t/T - 1) = 3 x (2/T)
    0.0
    >>> np.round(np.diag(b.gram(2.0)), 12).tolist()  # T / (2 i + 1)
    [2.0, 0.666666666667, 0.4, 0.285714285714, 0.222222222222]
    """

    def __init__(self, degree: int) -> None:
        super().__init__(degree)
        eye = np.eye(self.size)
        # Derivative series of each P_i in the variable x = 2 s - 1, per order.
        self._series = {0: eye}

    def _coef(self, order: int) -> np.ndarray:
        if order not in self._series:
            self._series[order] = np.array(
                [np.pad(_leg.legder(e, order), (0, order)) for e in np.eye(self.size)]
            ).T
        return self._series[order]

    def normalised(self, s: npt.ArrayLike, order: int) -> np.ndarray:
        x = 2.0 * np.atleast_1d(np.asarray(s, float)) - 1.0
        if order > self.degree:
            return np.zeros((x.size, self.size))
        # legval with a 2-D coefficient array evaluates every column at once.
        return _leg.legval(x, self._coef(order)).T * 2.0**order

    def symbolic(self, t: ca.SX, T: ca.SX | float) -> SymbolicBasis:
        # Three-term recurrences (stable on [-1, 1]): P_{k+1} = ((2k+1) x P_k - k P_{k-1})/(k+1),
        # P'_{k+1} = P'_{k-1} + (2k+1) P_k, P''_{k+1} = P''_{k-1} + (2k+1) P'_k.
        x = 2 * t / T - 1
        P, D1, D2 = [1 + 0 * x, x], [0 * x, 1 + 0 * x], [0 * x, 0 * x]
        for k in range(1, self.degree):
            P.append(((2 * k + 1) * x * P[k] - k * P[k - 1]) / (k + 1))
            D1.append(D1[k - 1] + (2 * k + 1) * P[k])
            D2.append(D2[k - 1] + (2 * k + 1) * D1[k])
        n = self.size
        return [P[:n], [d * (2 / T) for d in D1[:n]], [d * (2 / T) ** 2 for d in D2[:n]]]

    def to_monomial(self, coefs: npt.ArrayLike, T: float) -> np.ndarray:
        series = _leg.Legendre(np.asarray(coefs, float), domain=[0.0, T])
        c = series.convert(kind=np.polynomial.Polynomial).coef
        return np.pad(c, (0, self.size - c.size))


class MonomialBasis(BasisFamily):
    """The seed's monomials in raw time, ``phi_i(t) = t^i`` (Chen 2020 (12)).

    Examples
    --------
    >>> MonomialBasis(3).matrix([2.0], 1).tolist()   # [0, 1, 2t, 3t^2]
    [[0.0, 1.0, 4.0, 12.0]]
    """

    normalised_time = False

    def normalised(self, t: npt.ArrayLike, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        out = np.zeros((t.size, self.size))
        for i in range(order, self.size):
            out[:, i] = math.perm(i, order) * t ** (i - order)
        return out

    def symbolic(self, t: ca.SX, T: ca.SX | float) -> SymbolicBasis:
        return [
            [math.perm(i, j) * t ** (i - j) if i >= j else 0 * t for i in range(self.size)]
            for j in range(3)
        ]

    def to_monomial(self, coefs: npt.ArrayLike, T: float) -> np.ndarray:
        return np.asarray(coefs, float).copy()


def monomial_derivative(coefs: npt.ArrayLike, order: int) -> np.ndarray:
    """Ascending coefficients of the order-th derivative of a power series."""
    return _poly.polyder(np.asarray(coefs, float), order)
