"""The actuated, differentially flat SLIP of Chen 2020: maps, dynamics, hybrid simulation.

Oracles here are written independently of slipoc (DESIGN.md): the seed's
printed formulas typed in numpy, and a Cartesian point-mass integration with
scipy's solve_ivp whose forces are derived from first principles.
"""

import math
import types

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.interpolate import PPoly
from scipy.optimize import brentq

import slipoc
from slipoc.actuated_slip import ActuatedSLIP, FlatOutputs, FlightState, PolynomialLaw, StanceState
from slipoc.errors import InvalidParameterError
from slipoc.models import actuated as M

# Chen 2020 s.IV: 80 kg, l0 = 1 m, 11 kN/m.
m, k, l0, g = 80.0, 11000.0, 1.0, 9.81
P = np.array([m, k, l0, g])
TIGHT = dict(method="DOP853", rtol=1e-12, atol=1e-13)


def _leg(**kw):
    return ActuatedSLIP(m, k, l0, g, **kw)


def _random_stance(rng, n):
    """Stance states (theta_s, thetadot, l, ldot) and inputs in a plausible range."""
    xs = np.column_stack(
        [
            np.pi / 2 + rng.uniform(-0.9, 0.9, n),
            rng.uniform(-5, 5, n),
            rng.uniform(0.6, 1.1, n),
            rng.uniform(-3, 3, n),
        ]
    )
    u = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-400, 400, n)])
    return xs, u


# -- maps -------------------------------------------------------------------
def test_flat_maps_round_trip_and_match_the_printed_formulas():
    rng = np.random.default_rng(3)
    n = 400
    xs, u = _random_stance(rng, n)
    f = M.functions()
    fwd, inv = f["flat_from_state"].map(n), f["state_from_flat"].map(n)
    y, yd, ydd = (np.asarray(a) for a in fwd(xs.T, u.T, np.tile(P, (n, 1)).T))
    xs2, u2 = (np.asarray(a).T for a in inv(y, yd, ydd, np.tile(P, (n, 1)).T))
    assert np.max(np.abs(xs2 - xs)) < 1e-10
    assert np.max(np.abs(u2[:, 0] - u[:, 0])) < 1e-10
    assert np.max(np.abs(u2[:, 1] - u[:, 1])) < 1e-10 * 400
    # Chen 2020 (6) as printed (its second derivatives), typed independently.
    th, l, u1, u2_ = xs[:, 0], xs[:, 2], u[:, 0], u[:, 1]
    a1 = k / m * np.cos(th) * (l0 - l + u1) - np.sin(th) / (m * l) * u2_
    a2 = k / m * np.sin(th) * (l0 - l + u1) + np.cos(th) / (m * l) * u2_ - g
    assert np.max(np.abs(ydd - np.vstack([a1, a2]))) < 1e-10
    # Chen 2020 (8) as printed and (7) with the square root restored.
    y1, y2, d1, d2 = y[0], y[1], yd[0], yd[1]
    r = np.hypot(y1, y2)
    assert np.allclose(xs[:, 3], (y1 * d1 + y2 * d2) / r, atol=1e-12)
    assert np.allclose(
        u1, r + (m * y1 * ydd[0] + m * y2 * ydd[1] + m * g * y2) / (k * r) - l0, atol=1e-11
    )
    assert np.allclose(u2_, m * g * y1 + m * y1 * ydd[1] - m * y2 * ydd[0], atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1.2, 1.2),
    st.floats(-6, 6),
    st.floats(0.5, 1.2),
    st.floats(-4, 4),
    st.floats(-0.1, 0.1),
    st.floats(-400, 400),
)
def test_flat_round_trip_through_the_facade(theta, thetadot, l, ldot, u1, u2):
    leg = _leg()
    s = StanceState(theta, thetadot, l, ldot, foot_x=0.3)
    flat = leg.flat_from_state(s, (u1, u2))
    assert isinstance(flat, FlatOutputs)
    back = leg.state_from_flat(flat, foot_x=0.3)
    for a, b in zip(
        (back.state.theta, back.state.thetadot, back.state.l, back.state.ldot),
        (theta, thetadot, l, ldot),
        strict=True,
    ):
        assert a == pytest.approx(b, abs=1e-10)
    assert back.input.u1 == pytest.approx(u1, abs=1e-10)
    assert back.input.u2 == pytest.approx(u2, abs=1e-10 * 400)


def test_gamma_maps_invert_each_other():
    rng = np.random.default_rng(5)
    f = M.functions()
    for _ in range(200):
        xs, _ = _random_stance(rng, 1)
        yf = rng.uniform(-3, 3)
        xf = np.asarray(f["to_flight"](xs[0], yf)).ravel()
        back = np.asarray(f["to_stance"](xf, yf)).ravel()
        assert np.max(np.abs(back - xs[0])) < 1e-12
        # Independent polar coordinates of the mass about the foot.
        X, Z, dX, dZ = xf[0] - yf, xf[2], xf[1], xf[3]
        r = math.hypot(X, Z)
        ref = [math.atan2(Z, X), (X * dZ - Z * dX) / r**2, r, (X * dX + Z * dZ) / r]
        assert np.max(np.abs(back - ref)) < 1e-12
        assert np.asarray(f["to_flight"](back, yf)).ravel() == pytest.approx(xf, abs=1e-12)
    leg = _leg()
    fs = FlightState(1.0, l0 * math.cos(0.3), 3.0, -1.0, theta=0.3)  # foot on the ground
    st_ = leg.to_stance(fs)
    assert st_.l == pytest.approx(l0, abs=1e-14) and st_.theta == pytest.approx(0.3, abs=1e-14)
    assert st_.foot_x == pytest.approx(1.0 + l0 * math.sin(0.3), abs=1e-14)
    back = leg.to_flight(st_)
    assert (back.x, back.y, back.dx, back.dy, back.theta) == pytest.approx(
        (fs.x, fs.y, fs.dx, fs.dy, fs.theta), abs=1e-12
    )


# -- stance dynamics against an independent Cartesian integration -----------
def _law(t, s):
    """A nonzero law of time and state, written with casadi operations."""
    return (
        0.02 + 0.015 * ca.sin(9.0 * t) - 0.1 * (s.l - l0),
        60.0 * ca.cos(7.0 * t) - 25.0 * s.thetadot + 40.0 * (s.theta - 0.1),
    )


def _cartesian_run(law, s0, t_end, t_eval, breaks=()):
    """Integrate piece by piece (landing on ``breaks``), sampling at ``t_eval``."""

    def rhs(t, s):
        X, Z, dX, dZ = s
        r = math.hypot(X, Z)
        er, en = np.array([X, Z]) / r, np.array([-Z, X]) / r
        view = types.SimpleNamespace(
            l=r,
            thetadot=(X * dZ - Z * dX) / r**2,
            theta=math.atan2(-X, Z),
            ldot=(X * dX + Z * dZ) / r,
            t_phase=t,
        )
        u1, u2 = (float(v) for v in law(t, view))
        a = (k * (l0 - r + u1) * er + u2 / r * en) / m - np.array([0.0, g])
        return [dX, dZ, a[0], a[1]]

    edges = [0.0, *sorted(b for b in breaks if 0 < b < t_end), t_end]
    times, states, s = [], [], np.asarray(s0, float)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        te = [t for t in t_eval if a <= t < b]
        sol = solve_ivp(rhs, (a, b), s, t_eval=te + [b], **TIGHT)
        times += list(sol.t[:-1])
        states += list(sol.y.T[:-1])
        s = sol.y[:, -1]
    return np.array(times + [t_end]), np.array(states + [s])


def _compare_with_oracle(res, law, xs0, foot, t_end, breaks=()):
    tr = res.trajectory
    t = tr["t"]
    X0 = np.asarray(M.functions()["to_flight"](xs0, foot)).ravel()
    s0 = [X0[0] - foot, X0[2], X0[1], X0[3]]
    sel = np.unique(np.round(np.linspace(0, len(t) - 1, 25)).astype(int))
    tt, ss = _cartesian_run(law, s0, t_end, list(t[sel][:-1]), breaks)
    ours = np.column_stack([tr["x"] - foot, tr["y"], tr["dx"], tr["dy"]])
    for ti, si in zip(tt, ss, strict=True):
        j = int(np.argmin(np.abs(t - ti)))
        assert abs(t[j] - ti) < 1e-15
        assert np.max(np.abs(ours[j] - si)) < 1e-8, ti


def test_stance_matches_independent_cartesian_integration():
    leg = _leg(takeoff="planned")
    s0 = StanceState(theta=0.35, thetadot=-3.2, l=0.98, ldot=-1.2, foot_x=0.4)
    t_end = 0.2
    res = leg.simulate(s0, {"stance": _law}, t_end, stance_time=1.0, dense=True)
    assert res.status == "ok" and res.final.kind == "t_final"
    assert np.nanmax(np.abs(res.trajectory["u2"])) > 50  # the law really acts
    _compare_with_oracle(res, _law, s0.seed(), 0.4, t_end)


def test_piecewise_polynomial_breakpoints_are_landed_on():
    t_b = 0.0731
    pp1 = PPoly(np.array([[0.0, 0.3], [0.01, 0.04]]), [0.0, t_b, 1.0])  # jump in u1 at t_b
    pp2 = PPoly(np.array([[400.0, 0.0], [-20.0, 30.0]]), [0.0, t_b, 1.0])
    law = PolynomialLaw((pp1, pp2))

    def oracle_law(t, s):
        return law(t)

    leg = _leg(takeoff="planned")
    s0 = StanceState(theta=0.35, thetadot=-3.2, l=0.98, ldot=-1.2)
    res = leg.simulate(s0, {"stance": law}, 0.15, stance_time=1.0, dense=True)
    assert res.status == "ok"
    t = res.trajectory["t"]
    i = int(np.flatnonzero(t == t_b)[0])  # the breakpoint is a sample, exactly
    assert res.trajectory["u1"][i] == pytest.approx(0.04, abs=1e-15)
    assert res.trajectory["u1"][i - 1] == pytest.approx(0.01, abs=1e-15)
    assert res.trajectory["u2"][i - 1] == pytest.approx(400 * t[i - 1] - 20, abs=1e-12)
    _compare_with_oracle(res, oracle_law, s0.seed(), 0.0, 0.15, breaks=[t_b])


def test_zero_input_is_the_passive_slip():
    ya, va, th = 1.02, 4.5, 0.52
    ref = slipoc.SLIP(m, k, l0, 0.0, g).stride(ya, va, th)
    assert ref.ok
    for takeoff in ("axial_force", "vertical_force"):
        res = _leg(takeoff=takeoff).simulate(
            FlightState.apex(ya, va, theta=th), None, 2.0, stop_at="apex", stop_count=1, dense=True
        )
        assert res.status == "ok", res.reason
        td, to, ap = res.touchdowns[0], res.takeoffs[0], res.apexes[0]
        for ours, theirs in ((td, ref.touchdown), (to, ref.liftoff), (ap, ref.apex)):
            for a in ("t", "x", "y", "dx", "dy"):
                assert getattr(ours, a) == pytest.approx(getattr(theirs, a), abs=1e-8), a
        assert res.foot_positions == [pytest.approx(ref.foot_x, abs=1e-12)]
        assert to.l == pytest.approx(l0, abs=1e-9) and td.theta == pytest.approx(th, abs=1e-14)
        tr = res.trajectory
        stance = tr["phase"] == "stance"
        E = tr["E"][stance]
        assert stance.sum() > 100
        assert np.max(np.abs(E - E[0])) / E[0] < 1e-9
        assert np.max(np.abs(tr["E"] - td.E)) / td.E < 1e-9  # and through the flights


def test_flat_plan_is_tracked_by_the_exact_model():
    leg = _leg(takeoff="planned")
    s0 = StanceState(theta=0.4, thetadot=-3.0, l=1.0, ldot=-1.4, foot_x=0.0)
    u0 = (0.0, 0.0)
    f0 = leg.flat_from_state(s0, u0)
    T = 0.22

    # Quartic flat outputs from the touchdown state (y, ydot, yddot match) to a
    # mirrored take-off: y1 -> -y1 at the same speed, y2 back up with -y2dot.
    def quartic(y, yd, ydd, yT, ydT):
        A = np.array([[T**3, T**4], [3 * T**2, 4 * T**3]])
        b = np.array([yT - (y + yd * T + ydd / 2 * T**2), ydT - (yd + ydd * T)])
        return [y, yd, ydd / 2, *np.linalg.solve(A, b)]

    c1 = quartic(f0.y1, f0.y1dot, f0.y1ddot, -f0.y1, f0.y1dot)
    c2 = quartic(f0.y2, f0.y2dot, f0.y2ddot, f0.y2, -f0.y2dot)
    res = leg.simulate(
        s0, {"stance": leg.flat_plan(c1, c2)}, 1.0, stance_time=T, stop_at="takeoff", dense=True
    )
    assert res.status == "ok", res.reason
    assert res.takeoffs[0].t == pytest.approx(T, abs=1e-14)
    tr = res.trajectory
    sel = tr["phase"] == "stance"
    tau = tr["t"][sel]
    pv = np.polynomial.polynomial.polyval
    err = max(
        np.max(np.abs(tr["x"][sel] - pv(tau, c1))), np.max(np.abs(tr["y"][sel] - pv(tau, c2)))
    )
    assert err < 1e-7
    # The applied inputs are Chen 2020 (8) of the plan, typed independently.
    d = np.polynomial.polynomial.polyder
    y1, y2, a1, a2 = pv(tau, c1), pv(tau, c2), pv(tau, d(c1, 2)), pv(tau, d(c2, 2))
    r = np.hypot(y1, y2)
    u1_ref = r + m * (y1 * a1 + y2 * a2 + g * y2) / (k * r) - l0
    assert np.max(np.abs(tr["u1"][sel] - u1_ref)) < 1e-9
    assert np.max(np.abs(tr["u2"][sel] - (m * g * y1 + m * y1 * a2 - m * y2 * a1))) < 1e-7
    # Sample-and-hold at 1 kHz follows the plan only to the hold's accuracy.
    zoh = leg.simulate(
        s0,
        {"stance": leg.flat_plan(c1, c2)},
        1.0,
        stance_time=T,
        stop_at="takeoff",
        mode="zoh",
        control_period=1e-3,
    )
    to = zoh.takeoffs[0]
    gap = abs(to.x - pv(T, c1)) + abs(to.y - pv(T, c2))
    assert 1e-7 < gap < 1e-2


# -- hybrid events ------------------------------------------------------------
def test_early_swing_strike_is_the_first_crossing():
    # Chen 2020 (19): constant w reaching theta_f at the T_F of Xi; the leg passes the
    # vertical on the way, where the foot is lowest, and strikes the ground earlier.
    z0, th0, th_f = 1.02, -0.6, 0.35
    ths0, thsf = th0 + math.pi / 2, th_f + math.pi / 2
    T_F = (0.0 + math.sqrt(0.0 - 2 * g * (l0 * math.sin(thsf) - z0))) / g
    w = (thsf - ths0) / T_F
    leg = _leg(w_max=20.0)
    res = leg.simulate(
        FlightState.apex(z0, 3.0, theta=th0), {"flight": w}, 1.0, stop_at="touchdown"
    )
    assert res.status == "ok"

    def foot(t):  # independent: the foot height of the ballistic mass and rotating leg
        return z0 - 0.5 * g * t**2 - l0 * math.sin(ths0 + w * t)

    assert abs(foot(T_F)) < 1e-12  # Xi's contact is a root ...
    grid = np.linspace(0.0, T_F, 2001)
    vals = [foot(t) for t in grid]
    i = next(j for j in range(len(grid)) if vals[j] > 0 >= vals[j + 1])
    t_first = brentq(foot, grid[i], grid[i + 1], xtol=1e-15)
    assert t_first < 0.8 * T_F  # ... but not the first one
    td = res.touchdowns[0]
    assert td.t == pytest.approx(t_first, abs=1e-10)
    assert td.theta == pytest.approx(th0 + w * t_first, abs=1e-9)
    assert td.dy < 0 and td.l == pytest.approx(l0, abs=1e-12)
    assert res.foot_positions[0] == pytest.approx(3.0 * t_first + l0 * math.sin(td.theta), abs=1e-9)


def test_crossing_while_rising_is_not_a_touchdown():
    # Fast swing (8 rad/s for 0.15 s, then held): the foot dips below the ground
    # while the mass still rises, which is not on Chen 2020 S_TD; it comes back up,
    # and the touchdown is the later crossing with the mass descending.
    leg = _leg(w_max=20.0)
    law = PolynomialLaw(PPoly([[8.0, 0.0]], [0.0, 0.15, 10.0]))
    res = leg.simulate(
        FlightState(0.0, 0.96, 2.0, 0.3, theta=-0.4), {"flight": law}, 1.0, stop_at="touchdown"
    )
    assert res.status == "ok" and len(res.warnings) == 1 and "S_TD" in res.warnings[0]
    t_skip = float(res.warnings[0].split()[2])
    assert 0.0 < t_skip < 0.3 / g  # before the apex
    td = res.touchdowns[0]
    assert td.dy < 0 and td.theta == pytest.approx(-0.4 + 8.0 * 0.15, abs=1e-12)
    # Independent: the ballistic mass reaches y = l0 cos(0.8) (descending) then.
    t_td = (0.3 + math.sqrt(0.3**2 + 2 * g * (0.96 - l0 * math.cos(0.8)))) / g
    assert td.t == pytest.approx(t_td, abs=1e-10)


def test_swing_speed_is_saturated():
    leg = _leg(w_max=1.5)
    res = leg.simulate(
        FlightState.apex(1.1, 3.0, theta=-0.2),
        {"flight": 10.0},
        1.0,
        stop_at="touchdown",
        dense=True,
    )
    assert res.status == "ok"
    td, tr = res.touchdowns[0], res.trajectory
    fl = tr["phase"] == "flight"
    assert np.all(tr["w"][fl] == 1.5) and td.w_cmd == 10.0
    assert td.theta == pytest.approx(-0.2 + 1.5 * td.t, abs=1e-12)
    assert td.y == pytest.approx(l0 * math.cos(td.theta), abs=1e-12)


@pytest.mark.parametrize("takeoff", ["axial_force", "vertical_force", "planned"])
def test_each_takeoff_condition_fires_where_it_holds(takeoff):
    leg = _leg(takeoff=takeoff)
    s0 = StanceState(theta=0.45, thetadot=-3.0, l=1.0, ldot=-1.6)
    u1, u2 = 0.03, 35.0
    T_S = 0.24
    res = leg.simulate(s0, {"stance": (u1, u2)}, 2.0, stance_time=T_S, stop_at="takeoff")
    assert res.status == "ok", res.reason
    to = res.takeoffs[0]
    th, l = to.theta_s, to.l
    zdot = math.cos(th) * to.thetadot * l + math.sin(th) * to.ldot
    assert zdot > 0 and to.dy == pytest.approx(zdot, abs=1e-12)
    axial = k * (l0 - l + u1)
    vertical = k / m * math.sin(th) * (l0 - l + u1) + math.cos(th) / (m * l) * u2
    if takeoff == "axial_force":
        assert abs(axial) < 1e-7 and abs(vertical) > 1e-3
    elif takeoff == "vertical_force":
        assert abs(vertical) < 1e-10 and abs(axial) > 1e-1
        assert to.grf_y == pytest.approx(0.0, abs=1e-8)
    else:
        assert to.t == pytest.approx(T_S, abs=1e-14)
        assert abs(axial) > 1e-1 and abs(vertical) > 1e-3


def test_an_input_jump_across_the_takeoff_condition_fires_at_the_jump():
    # At t = 0.15 s the mass rises and the leg is compressed by less than 0.2 m:
    # u1 = -0.2 from then on makes the axial force negative at once.
    leg = _leg(takeoff="axial_force")
    s0 = StanceState(theta=0.45, thetadot=-3.0, l=1.0, ldot=-1.6)
    zoh = leg.simulate(
        s0,
        {"stance": lambda t, s: (-0.2 if s.t_phase > 0.1499 else 0.0, 0.0)},
        1.0,
        mode="zoh",
        control_period=0.01,
        stop_at="takeoff",
    )
    ex = leg.simulate(
        s0, {"stance": (PPoly([[0.0, -0.2]], [0.0, 0.15, 1.0]), 0.0)}, 1.0, stop_at="takeoff"
    )
    passive = leg.simulate(s0, None, 1.0, stop_at="takeoff")
    for r in (zoh, ex):
        to = r.takeoffs[0]
        assert to.t == pytest.approx(0.15, abs=1e-14) and to.leg_force < 0 and to.dy > 0
        assert to.u1 == -0.2
    assert passive.takeoffs[0].t > 0.2
    assert ex.takeoffs[0].x == pytest.approx(zoh.takeoffs[0].x, abs=1e-10)


def test_zoh_holds_inputs_and_matches_piecewise_constant_exact():
    def law(t, s):
        return 0.03 * ca.sin(20.0 * t), 300.0 * t - 20.0 * s.thetadot

    leg = _leg(takeoff="planned")
    s0 = StanceState(theta=0.35, thetadot=-3.2, l=0.98, ldot=-1.2)
    T, t_end = 0.01, 0.15
    zoh = leg.simulate(
        s0, {"stance": law}, t_end, mode="zoh", control_period=T, stance_time=1.0, dense=True
    )
    assert zoh.status == "ok" and zoh.stats["control_samples"] == 15
    tr = zoh.trajectory
    k_of = np.floor(tr["t"] / T + 1e-9).astype(int)
    for kk in range(15):  # constant over each hold interval
        sel = k_of == kk
        assert np.ptp(tr["u1"][sel]) == 0.0 and np.ptp(tr["u2"][sel]) == 0.0
    # The same held values as a piecewise-constant PPoly, integrated in exact mode.
    i0 = [int(np.flatnonzero(np.abs(tr["t"] - kk * T) < 1e-12)[0]) for kk in range(15)]
    edges = np.arange(16) * T
    pp = PolynomialLaw((PPoly(tr["u1"][i0][None, :], edges), PPoly(tr["u2"][i0][None, :], edges)))
    ex = leg.simulate(s0, {"stance": pp}, t_end, stance_time=1.0)
    a, b = zoh.final, ex.final
    assert max(abs(a.x - b.x), abs(a.y - b.y), abs(a.dx - b.dx), abs(a.dy - b.dy)) < 1e-10
    cont = leg.simulate(s0, {"stance": law}, t_end, stance_time=1.0)
    assert abs(cont.final.y - a.y) > 1e-6  # holding really differs from the exact law


def test_exact_mode_rejects_python_branching_but_zoh_accepts_it():
    def branchy(t, s):
        return (0.02 if s.l < 0.95 else 0.0), 0.0

    leg = _leg(takeoff="axial_force")
    s0 = StanceState(theta=0.45, thetadot=-3.0, l=1.0, ldot=-1.6)
    with pytest.raises(InvalidParameterError, match="zoh"):
        leg.simulate(s0, {"stance": branchy}, 1.0)
    res = leg.simulate(s0, {"stance": branchy}, 1.0, mode="zoh", stop_at="takeoff")
    assert res.status == "ok" and res.takeoffs[0].u1 in (0.0, 0.02)


def test_failures_are_statuses():
    leg = _leg()
    fell = leg.simulate(FlightState.apex(1.5, 2.0, theta=-1.2), None, 5.0)
    assert (
        fell.status == "fell"
        and fell.final.kind == "fell"
        and fell.final.y == pytest.approx(0.0, abs=1e-12)
    )
    col = leg.simulate(StanceState(0.0, 0.0, 0.5, -3.0), {"stance": (-0.6, 0.0)}, 5.0)
    assert col.status in ("leg_collapsed", "fell")
    nolift = _leg(takeoff="planned").simulate(
        StanceState(0.3, -3.0, 1.0, -1.5), None, 5.0, stance_time=0.05
    )
    assert nolift.status == "no_liftoff"
    with pytest.raises(slipoc.SolveError):
        nolift.raise_for_status()
    short = leg.simulate(
        StanceState(0.45, -3.0, 1.0, -1.6),
        {"stance": (PPoly([[0.01]], [0.0, 0.05], extrapolate=False), 0.0)},
        1.0,
    )
    assert short.status == "control_failed" and short.final.t == pytest.approx(0.05, abs=1e-15)
    low = leg.simulate(FlightState.apex(0.9, 3.0), None, 1.0)
    assert low.status == "fell" and "below the ground" in low.warnings[0]


def test_hopping_under_a_feedback_swing_law_conserves_energy():
    class Hop:  # passive stance; the swing leg servoes to a fixed touchdown angle
        def flight(self, t, f):
            return 30.0 * (0.52 - f.theta)

    leg = _leg()
    res = leg.simulate(
        FlightState.apex(1.02, 4.5, theta=0.52),
        Hop(),
        5.0,
        stop_at="apex",
        stop_count=3,
        dense=True,
    )
    assert res.status == "ok" and not res.warnings
    assert [e.kind for e in res.events] == ["start"] + ["touchdown", "takeoff", "apex"] * 3
    assert len(res.foot_positions) == 3 and np.all(np.diff(res.foot_positions) > 1.0)
    for td in res.touchdowns:
        assert td.foot_height == pytest.approx(0.0, abs=1e-12) and td.eta == 1.0
        assert td.x + l0 * math.sin(td.theta) == pytest.approx(td.foot_x, abs=1e-12)
    E = res.trajectory["E"]
    assert np.ptp(E) / E[0] < 1e-9
    d = res.apexes[-1].as_dict()
    assert d["dy"] == 0.0 and d["eta"] == 0.0 and isinstance(d["E"], float)


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(m=-1.0), "m"),
        (dict(k=0.0), "k"),
        (dict(l0=math.nan), "l0"),
        (dict(g=math.inf), "g"),
        (dict(w_max=0.0), "w_max"),
        (dict(takeoff="horizontal"), "takeoff"),
        (dict(collapse_length=2.0), "collapse_length"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter(kw, name):
    args = dict(m=m, k=k, l0=l0)
    args.update({a: kw.pop(a) for a in list(kw) if a in args})
    with pytest.raises(InvalidParameterError) as e:
        ActuatedSLIP(**args, **kw)
    assert e.value.name == name and name in str(e.value) and "must be" in str(e.value)
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(t_final=-1.0), "t_final"),
        (dict(mode="rk4"), "mode"),
        (dict(control_period=0.0), "control_period"),
        (dict(takeoff="planned"), "stance_time"),
        (dict(stop_at="bottom"), "stop_at"),
    ],
)
def test_bad_simulate_arguments(kw, name):
    leg = _leg()
    args = dict(t_final=1.0)
    args.update(kw)
    with pytest.raises(InvalidParameterError) as e:
        leg.simulate(FlightState.apex(1.1, 3.0), None, **args)
    assert e.value.name == name


def test_package_exports_the_facade():
    assert slipoc.ActuatedSLIP is ActuatedSLIP
    assert "ActuatedSLIP" in slipoc.__all__
