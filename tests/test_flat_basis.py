"""Basis families of the flat-output QP: derivatives, Gram matrices, conversions."""

import casadi as ca
import numpy as np
import pytest

from slipoc.ocp.basis import LegendreBasis, MonomialBasis, gauss_nodes

BASES = [LegendreBasis(6), LegendreBasis(12), MonomialBasis(6)]


@pytest.mark.parametrize("basis", BASES, ids=repr)
@pytest.mark.parametrize("order", [1, 2])
def test_derivatives_match_finite_differences(basis, order):
    T, h = 0.27, 1e-5
    t = np.linspace(0.02, 0.25, 7)
    fd = (basis.matrix(t + h, order - 1, T) - basis.matrix(t - h, order - 1, T)) / (2 * h)
    exact = basis.matrix(t, order, T)
    scale = np.abs(exact).max()
    assert np.abs(fd - exact).max() < 1e-6 * scale


@pytest.mark.parametrize("basis", BASES, ids=repr)
def test_eval_deriv_is_the_matrix_entry(basis):
    assert basis.eval_deriv(3, 2, 0.1, T=0.3) == pytest.approx(basis.matrix([0.1], 2, 0.3)[0, 3])


@pytest.mark.parametrize("basis", BASES, ids=repr)
def test_gram_is_exact(basis):
    """Gauss with N + 2 nodes against a 60-node rule (exact far beyond degree 2N)."""
    T = 0.3
    s, w = gauss_nodes(60)
    for order in (0, 1, 2):
        B = basis.matrix(s * T, order, T)
        ref = T * (B.T * w) @ B
        assert np.allclose(basis.gram(T, order), ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_monomials_are_ill_conditioned_legendre_is_not():
    # The stance time of the seed's case is ~0.25 s: raw monomials are hopeless.
    assert np.linalg.cond(MonomialBasis(6).gram(0.25)) > 1e13
    for n in (6, 8, 12):
        assert np.linalg.cond(LegendreBasis(n).gram(0.25)) < 10 * (2 * n + 1)
        np.testing.assert_allclose(
            np.diag(LegendreBasis(n).gram(2.0)), 2.0 / (2 * np.arange(n + 1) + 1), rtol=1e-12
        )


@pytest.mark.parametrize("n", [6, 8, 12])
def test_to_monomial_reproduces_the_polynomial(n):
    rng = np.random.default_rng(n)
    b, T = LegendreBasis(n), 0.24
    c = rng.normal(size=n + 1)
    t = np.linspace(0, T, 9)
    mono = b.to_monomial(c, T)
    for order in (0, 1, 2):
        d = np.polynomial.polynomial.polyder(mono, order)
        got = np.polynomial.polynomial.polyval(t, d)
        ref = b(c, t, order, T)
        assert np.abs(got - ref).max() < 1e-8 * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("basis", BASES, ids=repr)
def test_symbolic_matches_numeric(basis):
    t = ca.SX.sym("t")
    T = 0.31
    ex = basis.symbolic(t, T)
    f = ca.Function("f", [t], [ca.vertcat(*[ca.vertcat(*e) for e in ex])])
    for tv in (0.0, 0.13, T):
        v = np.array(f(tv)).ravel().reshape(3, -1)
        for order in range(3):
            ref = basis.matrix([tv], order, T)[0]
            assert np.abs(v[order] - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
