"""The oscillator closed forms against integration and quadrature."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from slipoc.maps.oscillator import Oscillator, first_phase_root


def _num(expr):
    return float(ca.evalf(expr))


@settings(max_examples=40, deadline=None)
@given(
    r0=st.floats(0.8, 1.2),
    rd0=st.floats(-4, 4),
    wn=st.floats(5, 60),
    zeta=st.floats(0, 0.95),
    F=st.floats(-10, 3000),
    t=st.floats(0.0, 0.5),
)
def test_closed_forms_match_integration(r0, rd0, wn, zeta, F, t):
    osc = Oscillator(r0, rd0, wn, zeta, F)
    sol = solve_ivp(
        lambda s, y: [y[1], F - 2 * zeta * wn * y[1] - wn**2 * y[0], y[0] - F / wn**2],
        (0, t if t > 0 else 1e-12),
        [r0, rd0, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    scale = 1.0 + abs(r0) + abs(F / wn**2) + abs(rd0) / wn
    assert _num(osc.r(t)) == pytest.approx(sol.y[0, -1], abs=1e-9 * scale)
    assert _num(osc.rdot(t)) == pytest.approx(sol.y[1, -1], abs=1e-8 * scale * wn)
    assert _num(osc.r_integral(t)) == pytest.approx(sol.y[2, -1], abs=1e-9 * scale)


@settings(max_examples=30, deadline=None)
@given(
    rd0=st.floats(-4, 4),
    wn=st.floats(5, 60),
    zeta=st.floats(0, 0.95),
    t=st.floats(0.01, 0.4),
    b=st.floats(0.1, 50),
)
def test_dissipation_and_double_integral_match_quadrature(rd0, wn, zeta, t, b):
    osc = Oscillator(0.95, rd0, wn, zeta, 900.0)

    def rdot(s):
        return _num(osc.rdot(s))

    ref, _ = quad(lambda s: b * rdot(s) ** 2, 0, t, epsabs=1e-13, epsrel=1e-12, limit=200)
    assert _num(osc.dissipation(b, t)) == pytest.approx(ref, rel=1e-8, abs=1e-12)
    ref2, _ = quad(lambda s: _num(osc.r_integral(s)), 0, t, epsabs=1e-14, epsrel=1e-12)
    assert _num(osc.r_double_integral(t)) == pytest.approx(ref2, rel=1e-8, abs=1e-13)


@settings(max_examples=60, deadline=None)
@given(
    r0=st.floats(0.9, 1.0), rd0=st.floats(-5, -0.01), wn=st.floats(5, 60), zeta=st.floats(0, 0.95)
)
def test_bottom_is_the_first_rdot_zero(r0, rd0, wn, zeta):
    osc = Oscillator(r0, rd0, wn, zeta, 0.9 * wn**2)
    tb = _num(osc.first_rdot_zero())
    assert tb > 0
    assert abs(_num(osc.rdot(tb))) < 1e-9 * abs(rd0) + 1e-12
    ts = np.linspace(0, tb, 200)[:-1]
    assert all(_num(osc.rdot(s)) < 0 for s in ts)  # no earlier root
    assert _num(osc.rdot(tb * 1.01)) > 0  # - to + crossing


def test_first_phase_root():
    assert _num(first_phase_root(0.5, 0.2, 2.0)) == pytest.approx(0.15)
    assert _num(first_phase_root(0.2, 0.5, 2.0)) == pytest.approx((2 * math.pi - 0.3) / 2)
    assert _num(first_phase_root(0.2 - 4 * math.pi, 0.2, 1.0)) == pytest.approx(0.0, abs=1e-12)
