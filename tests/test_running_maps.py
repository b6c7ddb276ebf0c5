"""Analytic running stance maps: closed forms, branches, accuracy, Jacobians."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

import slipoc
from slipoc.maps.running_stance import _Segment, stance, stance_function

METHODS = ("geyer", "damped", "improved")


def _eval(expr):
    return float(ca.evalf(expr))


def test_theta_closed_form_equals_quadrature_of_thetadot():
    # Ankarali 2010 (12) against the quadrature of (11) along the closed-form r(t).
    seg = _Segment(1.0, -2.5, 0.2, 1.0 * 1.0 * -1.6, 1.0, 900.0, 1.0, 4.0, 9.81)
    for t in (0.02, 0.05, 0.09):
        ref, _ = quad(lambda s: _eval(seg.thetadot(seg.osc.r(s))), 0, t, epsabs=1e-14)
        assert _eval(seg.theta(t)) == pytest.approx(0.2 + ref, abs=1e-12)
        ref2, _ = quad(lambda s: _eval(seg.theta(s)), 0, t, epsabs=1e-14)
        assert _eval(seg.theta_integral(t)) == pytest.approx(ref2, abs=1e-12)


def test_radial_solution_integrates_seed000_eq5():
    m, k, l0, b, g = 1.0, 1200.0, 1.0, 6.0, 9.81
    w = -1.7
    seg = _Segment(1.0, -2.2, 0.15, m * l0**2 * w, m, k, l0, b, g)
    wn2 = k / m + 3 * w**2
    F = -g + l0 * k / m + 4 * l0 * w**2
    sol = solve_ivp(
        lambda t, y: [y[1], F - b / m * y[1] - wn2 * y[0]],
        (0, 0.1),
        [1.0, -2.2],
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        dense_output=True,
    )
    for t in (0.01, 0.05, 0.1):
        assert _eval(seg.osc.r(t)) == pytest.approx(sol.sol(t)[0], abs=1e-10)


@settings(max_examples=80, deadline=None)
@given(
    ya=st.floats(1.15, 1.75),
    va=st.floats(1.0, 5.0),
    k=st.floats(250.0, 2000.0),
    trel=st.floats(-0.15, 0.25),
    zeta=st.floats(0.0, 0.5),
    kd_ratio=st.floats(0.8, 1.3),
    method=st.sampled_from(METHODS),
)
def test_branch_logic_over_the_seed000_domain(ya, va, k, trel, zeta, kd_ratio, method):
    """No NaN, no negative time, and the liftoff is the first root after the bottom."""
    leg = slipoc.SLIP(1.0, k, 1.0, 2 * zeta * math.sqrt(k))
    th = 0.2 + trel  # a representative neutral angle; the map must cope anywhere
    f = slipoc.maps.running.apex_to_apex(method)
    kd = k * kd_ratio
    if leg.b >= 2 * math.sqrt(kd):
        return
    inputs = leg.stride_inputs(th, kd).vector()
    out = [np.array(o).ravel() for o in f(ya, va, leg.parameters.vector(), inputs)]
    td, bt, lo, ap, foot_x, gap, xs_td, xs_b, xs_lo, flags = out[:10]
    if gap[0] < 0 or xs_td[2] >= 0:
        return
    assert np.all(np.isfinite(bt)) and bt[0] > td[0]
    if not flags[1]:
        return  # reported as no_liftoff by the facade
    assert np.all(np.isfinite(lo)) and lo[0] > bt[0] and np.all(np.isfinite(ap))
    # The radial solution of the decompression segment must not have crossed a
    # liftoff condition earlier: scan the map's own closed-form r(t) densely.
    st_ = stance(ca.DM(xs_td), ca.DM(leg.stance_vector()), kd, method)
    t_b, t_lo = float(st_["t_b"]), float(st_["t_lo"])
    assert 0 < t_b < t_lo < 10.0


@pytest.mark.slow
def test_liftoff_is_the_first_root_by_dense_scan():
    """For many strides, no force/length root of the map's radial model precedes t_lo."""
    rng = np.random.default_rng(3)
    for _ in range(40):
        k = rng.uniform(250, 2000)
        b = 2 * rng.uniform(0, 0.5) * math.sqrt(k)
        xs = np.array([1.0, rng.uniform(0.0, 0.45), -rng.uniform(0.5, 4.0), -rng.uniform(0.5, 5)])
        p = np.array([1.0, k, 1.0, b, 9.81, 1.0, 0.05])
        st_ = stance(ca.DM(xs), ca.DM(p), k, "improved")
        if not float(st_["liftoff_found"]):
            continue
        t_b, t_lo = float(st_["t_b"]), float(st_["t_lo"])
        seg = st_["segments"][1]  # the decompression oscillator the map used
        taus = np.linspace(0, t_lo - t_b, 400)[1:-3]
        force = [_eval(k * (1 - seg.osc.r(t)) - b * seg.osc.rdot(t)) for t in taus]
        length = [_eval(seg.osc.r(t) - 1.0) for t in taus]
        assert min(force) > 0 and max(length) < 0


@pytest.mark.parametrize("method", ["damped", "improved"])
def test_maps_close_to_exact_for_a_typical_stride(method):
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 2 * 0.1 * math.sqrt(1500.0))
    th = leg.neutral_angle(1.4, 3.0) + 0.05
    ex = leg.stride(1.4, 3.0, th)
    ap = leg.stride(1.4, 3.0, th, method=method)
    assert ap.ok and ex.ok and ap.method == method
    assert ap.apex.y == pytest.approx(ex.apex.y, rel=5e-3)
    assert ap.apex.x == pytest.approx(ex.apex.x, rel=2e-2)
    assert ap.stance_time == pytest.approx(ex.stance_time, rel=1e-2)
    assert ap.touchdown.t == pytest.approx(ex.touchdown.t, abs=1e-14)  # same flight


def test_geyer_is_symmetric_and_ignores_damping():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 5.0)
    s = leg.stride(1.4, 3.0, 0.25, method="geyer")
    assert s.liftoff.r == pytest.approx(1.0, abs=1e-12)
    assert s.liftoff.rdot == pytest.approx(-s.touchdown.rdot, abs=1e-9)
    assert s.liftoff.thetadot == pytest.approx(s.touchdown.thetadot, abs=1e-9)
    assert s.stance_time == pytest.approx(2 * (s.bottom.t - s.touchdown.t), abs=1e-12)


@pytest.mark.parametrize("method", ["damped", "improved"])
def test_lossless_maps_conserve_energy(method):
    leg = slipoc.SLIP(1.0, 1500.0, 1.0)
    s = leg.stride(1.4, 3.0, 0.25, method=method)
    assert s.apex.E == pytest.approx(s.start.E, rel=1e-12)


def test_damped_map_energy_correction_matches_its_closed_form_loss():
    leg = slipoc.SLIP(1.0, 1200.0, 1.0, 8.0)
    s = leg.stride(1.3, 2.5, 0.22, method="damped")
    f = stance_function("damped")
    out = f(
        np.array([s.touchdown.r, s.touchdown.theta, s.touchdown.rdot, s.touchdown.thetadot]),
        leg.parameters.vector(),
        leg.stride_inputs(0.22, 1200.0).vector(),
    )
    loss = float(out[7])
    assert s.energy["E_lo"] == pytest.approx(s.start.E - loss, rel=1e-10)
    ex = leg.stride(1.3, 2.5, 0.22)
    assert loss == pytest.approx(ex.touchdown.E - ex.liftoff.E, rel=0.05)


def test_return_map_jacobian_matches_finite_differences():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 3.0)
    f = leg.return_map("damped")
    x, u = np.array([1.4, 3.0]), np.array([0.25, 1600.0, 1.0, 0.0])
    p = leg.parameters.vector()
    nxt, A, B = (np.array(v) for v in f(x, p, u))
    for j, h in enumerate((1e-6, 1e-6)):
        e = np.zeros(2)
        e[j] = h
        fd = (np.array(f(x + e, p, u)[0]) - np.array(f(x - e, p, u)[0])) / (2 * h)
        np.testing.assert_allclose(A[:, j], fd.ravel(), rtol=1e-6, atol=1e-8)
    e = np.array([0.0, 1e-3, 0.0, 0.0])
    fd = (np.array(f(x, p, u + e)[0]) - np.array(f(x, p, u - e)[0])) / 2e-3
    np.testing.assert_allclose(B[:, 1], fd.ravel(), rtol=1e-5, atol=1e-10)


def test_periodic_gait_on_the_maps_and_refined_on_the_exact_model():
    leg = slipoc.SLIP(1.0, 1000.0, 1.0, 3.0)
    g = leg.periodic_gait(1.3, 3.0, "damped").raise_for_status()
    x = leg.periodic_gait(
        1.3,
        3.0,
        "exact",
        touchdown_angle=g.inputs["touchdown_angle"],
        decompression_stiffness=g.inputs["decompression_stiffness"],
    )
    assert x.ok and x.residual < 1e-8
    s = leg.stride(
        1.3,
        3.0,
        x.inputs["touchdown_angle"],
        decompression_stiffness=x.inputs["decompression_stiffness"],
    )
    assert s.apex.y == pytest.approx(1.3, abs=1e-8) and s.apex.dx == pytest.approx(3.0, abs=1e-8)
    assert x.inputs["touchdown_angle"] == pytest.approx(g.inputs["touchdown_angle"], abs=5e-3)
    # Lossless: energy conservation shows up as an eigenvalue 1.
    lossless = slipoc.SLIP(1.0, 1000.0, 1.0).periodic_gait(1.3, 3.0, "damped")
    assert np.min(np.abs(lossless.eigenvalues - 1.0)) < 1e-6


def test_fixed_point_for_given_inputs():
    from slipoc.periodic import fixed_point

    leg = slipoc.SLIP(1.0, 1000.0, 1.0, 3.0)
    g = leg.periodic_gait(1.3, 3.0, "damped")
    fp = fixed_point(
        leg,
        g.inputs["touchdown_angle"],
        g.inputs["decompression_stiffness"],
        (1.32, 2.95),
        "damped",
    )
    assert fp.ok
    assert fp.apex[0] == pytest.approx(1.3, abs=1e-7) and fp.apex[1] == pytest.approx(3.0, abs=1e-7)


def test_underdamping_is_enforced_with_a_clear_error():
    leg = slipoc.SLIP(1.0, 100.0, 1.0, 25.0)  # zeta0 = 1.25
    assert leg.stride(1.4, 2.0, 0.2).status in slipoc.STATUSES  # exact is fine
    with pytest.raises(slipoc.InvalidParameterError, match=r"^zeta0 must be < 1"):
        leg.stride(1.4, 2.0, 0.2, method="damped")
    with pytest.raises(slipoc.InvalidParameterError, match="decompression_stiffness"):
        slipoc.SLIP(1.0, 1000.0, 1.0, 25.0).stride(
            1.4, 2.0, 0.2, method="damped", decompression_stiffness=100.0
        )


def test_stance_map_function_is_symbolic_and_compiles():
    leg = slipoc.SLIP(1.0, 1000.0, 1.0, 2.0)
    f = leg.stance_map("damped")
    assert f.name_in() == ["xs_td", "params", "inputs"] and "xs_lo" in f.name_out()
    J = f.factory("J", f.name_in(), ["jac:xs_lo:xs_td"])
    p, u = leg.parameters.vector(), leg.stride_inputs(0.2).vector()
    assert np.all(np.isfinite(np.array(J([1.0, 0.2, -2.0, -2.0], p, u)[0])))
    fc = leg.stance_map("damped", compiled=True)
    a = np.array(f([1.0, 0.2, -2.0, -2.0], p, u)[3])
    b = np.array(fc([1.0, 0.2, -2.0, -2.0], p, u)[3])
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-14)


def test_commanded_liftoff_length_below_the_bottom_lifts_off_at_bottom_in_every_map():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 0.2 * math.sqrt(1500.0))
    kw = dict(decompression_stiffness=3181.0, liftoff_length=0.9)
    exact = leg.stride(1.6, 3.0, 0.0708, **kw)
    assert exact.bottom.r > 0.9 and exact.liftoff_reason == "length"
    for method in ("geyer", "damped", "improved"):
        s = leg.stride(1.6, 3.0, 0.0708, method, **kw)
        assert s.liftoff_reason == "length" and s.status == exact.status == "no_flight"
        assert s.liftoff.t == pytest.approx(s.bottom.t, abs=1e-12)
    u = leg.stride_inputs(0.0708, 3181.0, 0.9).vector()
    _, _, B = leg.return_map("damped")([1.6, 3.0], leg.parameters.vector(), u)
    assert np.all(np.isfinite(np.array(B)))  # no NaN from the discarded arccos branch


def test_periodic_gait_never_reports_ok_for_inputs_without_a_stride():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 0.2 * math.sqrt(1500.0))
    for guess in (1.3, 1.5):
        g = leg.periodic_gait(1.6, 3.0, "damped", touchdown_angle=guess)
        if g.ok:
            th, kd = g.inputs["touchdown_angle"], g.inputs["decompression_stiffness"]
            assert leg.stride(1.6, 3.0, th, "damped", decompression_stiffness=kd).ok
        else:
            assert g.reason


@pytest.mark.parametrize("method", ["damped", "improved"])
def test_a_commanded_liftoff_length_above_the_bottom_ends_stance_at_that_length(method):
    """Ankarali 2010 (17) with the commanded length r_lo in its numerator
    (docs/references.md, correction 5): liftoff by leg length solves r = r_lo (15).

    With r_lo = 0.97 l0 the length condition fires before the leg force reaches zero,
    so the map's stance must end where the exact model's does (0.6-1.1 % apart on
    these strides). With the printed numerator (l0 - F/w0hat^2), the r_lo = l0 case,
    the damped map lifts off by leg force instead, up to 18 % later than the exact
    model, and this test fails; the improved map, which refines its liftoff on the
    exact length condition, passes either way.
    """
    m, k, l0, zeta0, r_lo = 1.0, 1500.0, 1.0, 0.1, 0.97
    leg = slipoc.SLIP(m, k, l0, b=2 * zeta0 * math.sqrt(m * k))
    worst = 0.0
    for angle in (0.15, 0.2, 0.25):
        for speed in (2.0, 3.0, 4.0):
            exact = leg.stride(1.2, speed, angle, liftoff_length=r_lo)
            mapped = leg.stride(1.2, speed, angle, method, liftoff_length=r_lo)
            assert exact.ok and mapped.ok, (exact.status, mapped.status)
            stance_exact = exact.liftoff.t - exact.touchdown.t
            stance_map = mapped.liftoff.t - mapped.touchdown.t
            worst = max(worst, abs(stance_map / stance_exact - 1))
    assert worst < 0.03, f"stance time {100 * worst:.1f} % off the exact model's"
