"""Shahbazi 2017's analytic walking maps against numerics of what defines each closed form.

Oracles here are independent numpy/scipy re-derivations (Table A.3's
coefficients, ODE integrations, quadratures, dense scans + brentq): DESIGN.md's
exception to "one symbolic source".
"""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

import slipoc
from slipoc.maps import at_slip
from slipoc.maps import walking as WM
from slipoc.maps import walking_pb as PB
from slipoc.maps import walking_um as UM

M, G = 80.0, 9.81
TIGHT = dict(method="DOP853", rtol=1e-12, atol=1e-13)


def num(x):
    return float(ca.evalf(x))


def table_a3(r0, P, k_a, b_a, r_rest):
    """Table A.3's radial coefficients (an independent copy, on purpose)."""
    w = P / (M * r_rest**2)
    wn = math.sqrt(k_a / M + 3 * w**2)
    return wn, b_a / (2 * M * wn), -G + r_rest * k_a / M + 4 * r_rest * w**2


def um(
    r0=0.95, rd0=-0.3, th0=0.12, P=-70.0, k_a=35000.0, b_a=400.0, k_t=900.0, b_t=12.0, r_rest=0.97
):
    return UM.UMPolar(r0, rd0, th0, P, M, G, r_rest, k_a, b_a, k_t, b_t)


def integrate_um(sol_args, t_end):
    """(19) for r and (22) with (24) for thetadot, integrated together."""
    r0, rd0, th0, P, k_a, b_a, b_t, r_rest = sol_args
    wn, xi, F = table_a3(r0, P, k_a, b_a, r_rest)

    def f(t, y):
        r, rd, thd = y
        return [
            rd,
            F - 2 * xi * wn * rd - wn**2 * r,
            thd * (-2 * rd / r - b_t / M * (3 * r_rest - 2 * r) / r_rest**3),
        ]

    return solve_ivp(f, (0, t_end), [r0, rd0, P / (M * r0**2)], dense_output=True, **TIGHT)


CASES_UM = [
    dict(),
    dict(b_a=0.0, b_t=0.0, k_t=0.0),
    dict(rd0=0.2, th0=-0.1, P=-40.0),
    dict(b_a=1500.0, b_t=60.0, r0=0.9, r_rest=0.95),
]


@pytest.mark.parametrize("kw", CASES_UM)
def test_um_radius_and_rate_match_integration_of_19_and_22(kw):
    sol = um(**kw)
    d = dict(r0=0.95, rd0=-0.3, th0=0.12, P=-70.0, k_a=35000.0, b_a=400.0, b_t=12.0, r_rest=0.97)
    d.update({k: v for k, v in kw.items() if k in d})
    ref = integrate_um(
        (d["r0"], d["rd0"], d["th0"], d["P"], d["k_a"], d["b_a"], d["b_t"], d["r_rest"]), 0.4
    )
    for t in (0.0, 0.05, 0.13, 0.27, 0.4):
        r, rd, thd = ref.sol(t)
        assert num(sol.r(t)) == pytest.approx(r, abs=1e-10)
        assert num(sol.rdot(t)) == pytest.approx(rd, abs=1e-8)
        assert num(sol.thetadot(t)) == pytest.approx(thd, rel=1e-9)  # (25)


@pytest.mark.parametrize("kw", CASES_UM)
def test_um_theta_28_and_its_integral_are_quadratures_of_27(kw):
    sol = um(**kw)
    d = dict(r0=0.95, th0=0.12, P=-70.0, b_t=12.0, r_rest=0.97)
    d.update({k: v for k, v in kw.items() if k in d})
    z5 = d["b_t"] * (3 * d["r_rest"] - 2 * d["r0"]) / (M * d["r_rest"] ** 3)

    def thd27(t):  # (27) with (24), from its definition
        return (
            d["P"]
            / (M * d["r_rest"] ** 3)
            * math.exp(-z5 * t)
            * (3 * d["r_rest"] - 2 * num(sol.r(t)))
        )

    for t in (0.07, 0.21, 0.35):
        assert num(sol.thetadot_27(t)) == pytest.approx(thd27(t), rel=1e-12)
        ref, _ = quad(thd27, 0, t, epsabs=1e-14, epsrel=1e-13)
        assert num(sol.theta(t)) - d["th0"] == pytest.approx(ref, rel=1e-9, abs=1e-13)
        ref2, _ = quad(lambda s: num(sol.theta(s)), 0, t, epsabs=1e-14, epsrel=1e-12)
        assert num(sol.theta_integral(t)) == pytest.approx(ref2, rel=1e-9, abs=1e-13)


def test_footnote6_small_torsional_damping_is_continuous_with_bt_zero():
    base = um(b_t=0.0)
    for bt in (1e-12, 1e-9, 1e-6):
        s = um(b_t=bt)
        for t in (0.1, 0.3):
            assert num(s.theta(t)) == pytest.approx(num(base.theta(t)), abs=1e-3 * bt + 1e-12)
            assert num(s.theta_integral(t)) == pytest.approx(
                num(base.theta_integral(t)), abs=1e-3 * bt + 1e-12
            )


@pytest.mark.parametrize("kw", CASES_UM[:1] + CASES_UM[2:])
def test_losses_34_35_match_quadrature(kw):
    sol = um(**kw)
    d = dict(r0=0.95, rd0=-0.3, P=-70.0, k_a=35000.0, b_a=400.0, b_t=12.0, r_rest=0.97)
    d.update({k: v for k, v in kw.items() if k in d})
    wn, xi, F = table_a3(d["r0"], d["P"], d["k_a"], d["b_a"], d["r_rest"])
    wd = wn * math.sqrt(1 - xi**2)
    A = d["r0"] - F / wn**2
    B = (d["rd0"] + xi * wn * A) / wd
    Mm, phi = math.hypot(A, B), math.atan2(-B, A)
    phi2 = math.atan(-math.sqrt(1 - xi**2) / xi)
    ba = d["b_a"]
    z13 = Mm**2 * wd**2 * ba / (4 * xi * wn)
    z14, z15 = Mm**2 * xi * wn * ba / 2, Mm**2 * wd * ba / 4
    z16 = z13 + z14 * math.cos(phi + phi2) ** 2 - z15 * math.sin(2 * phi + 2 * phi2)
    for te in (0.05, 0.2, 0.38):
        e_br, e_bt = (num(e) for e in sol.losses(te))
        ref_br, _ = quad(lambda s: ba * num(sol.rdot(s)) ** 2, 0, te, epsabs=1e-12, epsrel=1e-12)
        ref_bt, _ = quad(
            lambda s: d["b_t"] * num(sol.thetadot_27(s)) ** 2, 0, te, epsabs=1e-14, epsrel=1e-12
        )
        assert e_br == pytest.approx(ref_br, rel=1e-9)
        assert e_bt == pytest.approx(ref_bt, rel=1e-9)
        # Shahbazi 2017 (34) as printed, with README's fix: the cos^2 term at t_e.
        u = wd * te + phi + phi2
        p34 = (
            math.exp(-2 * xi * wn * te) * (-z13 - z14 * math.cos(u) ** 2 + z15 * math.sin(2 * u))
            + z16
        )
        assert p34 == pytest.approx(ref_br, rel=1e-9)


def test_at_slip_force_matches_the_bipedal_springs_near_the_symmetric_point():
    f_at = at_slip.functions()["force"]
    from slipoc.models import walking as W

    rhs = W.functions()["rhs"]
    k, l0, c = 20000.0, 1.0, 0.5
    r_rest = math.sqrt(l0**2 - c**2 / 4)
    eq = at_slip.functions()["equivalent"](c, [M, k, l0, 0, G, 0.05])
    assert float(eq[1]) == pytest.approx(r_rest)
    assert float(eq[2]) == pytest.approx(2 * (r_rest / l0) ** 2 * k)  # (8)
    assert float(eq[3]) == pytest.approx(c**2 / 2 * (r_rest / l0) ** 2 * k)  # (9)
    rel = []
    for d in (1e-2, 1e-3, 1e-4):
        worst = 0.0
        for ux, uy in ((1, 0), (0, 1), (1, 1), (-1, 0.5)):
            s = [c / 2 + d * ux, r_rest + d * uy, 0.0, 0.0]
            fb = np.array(rhs(s, [M, k, l0, 0, G, 0, c, 1, 1, 0, 0.05])).ravel()[2:] * M
            fb[1] += M * G
            fa = np.array(f_at(s, [0, c], [M, k, l0, 0, G, 0.05])).ravel()
            worst = max(worst, np.linalg.norm(fa - fb) / np.linalg.norm(fb))
        rel.append(worst)
    assert rel[0] < 1e-2 and rel[1] < 1e-3 and rel[2] < 1e-4  # the difference is second order


# --- PB ------------------------------------------------------------------------------------
def integrate_50_51(u0, v0, mu, delta, eps, wn, phi, t_end):
    def f(t, y):
        a, ad, b, bd = y
        return [ad, mu * a, bd, mu * b - delta * a * math.cos(wn * t + phi)]

    sol = solve_ivp(f, (0, t_end), [u0, v0, 0, 0], dense_output=True, **TIGHT)
    return lambda t: (sol.sol(t)[0] + eps * sol.sol(t)[2], sol.sol(t)[1] + eps * sol.sol(t)[3])


def pb():
    return PB.PBPolar(0.95, -0.35, 0.15, -1.0, M, G, 0.97, 35000.0, 900.0)


@pytest.mark.parametrize("mu", ["paper", 35.0, -35.0, 0.0, 1e-9, -1e-9, "res", "res+", "res-"])
def test_pb_first_order_solution_matches_integration_of_50_51(mu):
    sol = pb()
    wn = num(sol.wn)
    res = -(wn**2) / 4
    mu = {"paper": num(sol.mu), "res": res, "res+": res * (1 + 3e-6), "res-": res * (1 - 3e-6)}.get(
        mu, mu
    )
    sol.mu = ca.SX(mu)  # symbolic constant: the resonant branch divides by zero
    o = sol.osc
    A, B, R = num(o.A), num(o.B), num(sol.R)
    ref = integrate_50_51(
        num(sol.u0),
        num(sol.v0),
        mu,
        num(sol.delta),
        math.hypot(A, B) / R,
        wn,
        math.atan2(-B, A),
        0.4,
    )
    for t in (0.03, 0.17, 0.4):
        u, ud = (num(x) for x in sol._u_robust(ca.SX(t)))
        ur, udr = ref(t)
        scale = abs(num(sol.u0)) + abs(num(sol.v0))
        assert u == pytest.approx(ur, abs=1e-8 * scale)
        assert ud == pytest.approx(udr, abs=1e-7 * scale * wn)
    r = num(o.r(0.2))
    assert num(sol.theta(0.2)) == pytest.approx(num(sol._u_robust(0.2)[0]) / r)  # (55)


def test_pb_is_lossless_only():
    with pytest.raises(slipoc.InvalidParameterError, match="^b must be 0 for method 'pb'"):
        slipoc.BSLIP(M, 20000.0, 1.0, 50.0).step(0.98, 1.0, 0.25, method="pb")
    with pytest.raises(slipoc.InvalidParameterError, match="^b must be 0"):
        slipoc.BSLIP(M, 20000.0, 1.0, 50.0).double_stance(
            (0.05, 0.97, 1.0, -0.2), (0, 0.25), method="pb"
        )


def test_underdamping_is_enforced_with_a_clear_error():
    k = 20000.0
    b = 0.75 * 2 * math.sqrt(M * k)  # xi0 = 0.75: sqrt(2) xi0 > 1
    with pytest.raises(slipoc.InvalidParameterError, match=r"sqrt\(2\) \* xi0.*< 1"):
        slipoc.BSLIP(M, k, 1.0, b).step(0.98, 1.0, 0.25, method="um")
    with pytest.raises(slipoc.InvalidParameterError, match=r"sqrt\(2\) \* xi0"):
        slipoc.BSLIP(M, k, 1.0, 0.6 * 2 * math.sqrt(M * k)).step(
            0.98, 1.0, 0.25, method="um", stiffness_update=0.6 * k
        )


# --- maps against the exact double stance ------------------------------------------------
@pytest.fixture(scope="module")
def domain_cases():
    """Shahbazi 2017-domain steps: neutral angles of a few (y_v, v, k), alpha_rel, xi0."""
    out = []
    for y_v, v, k in (
        (0.992, 0.97, 22700.0),
        (0.979, 1.6, 28100.0),
        (0.948, 1.41, 11000.0),
        (0.963, 0.77, 34700.0),
        (0.98, 1.0, 20000.0),
    ):
        th_n = slipoc.BSLIP(M, k, 1.0).neutral_angle(y_v, v)
        for ar in (-0.1, 0.0, 0.1):
            for xi in (0.0, 0.2):
                b = 2 * xi * math.sqrt(M * k)
                s = slipoc.BSLIP(M, k, 1.0, b).step(y_v, v, th_n - ar)
                if s.ok:
                    out.append((y_v, v, k, b, th_n - ar, s))
    assert len(out) >= 12
    return out


def _errors(ex, ap, speed_range=1.5):
    ep = 100 * math.hypot(ex.x - ap.x, ex.y - ap.y) / math.hypot(ex.x, ex.y)
    ev = 100 * math.hypot(ex.dx - ap.dx, ex.dy - ap.dy) / speed_range
    return ep, ev


@pytest.mark.parametrize("method", ["um", "pb"])
def test_liftoff_close_to_the_exact_double_stance(domain_cases, method):
    # Bounds from benchmarks/accuracy_walking.py's full run (README of the benchmark JSON):
    # means well below 1 %, single runs of this moderate set below a few %.
    eps, evs = [], []
    for _y_v, _v, k, b, _th, s in domain_cases:
        if method == "pb" and b > 0:
            continue
        w = slipoc.BSLIP(M, k, 1.0, b)
        ex = w.double_stance(s.touchdown, (0.0, s.x_fore), method="exact")
        ap = w.double_stance(s.touchdown, (0.0, s.x_fore), method=method)
        assert ap.ok, ap.reason
        ep, ev = _errors(ex.liftoff, ap.liftoff)
        eps.append(ep)
        evs.append(ev)
        assert ap.liftoff.t == pytest.approx(ex.liftoff.t, abs=0.02)
    assert np.mean(eps) < 0.5 and max(eps) < 3.0
    assert np.mean(evs) < 1.5 and max(evs) < 6.0


def test_step_map_chains_and_is_close_to_exact(domain_cases):
    # The whole step inherits the single-stance approximation's errors, which grow with
    # the length of slow single stances (benchmarks/accuracy_walking.py, step_um column).
    eps, evs, ok = [], [], 0
    for y_v, v, k, b, th, s in domain_cases:
        a = slipoc.BSLIP(M, k, 1.0, b).step(y_v, v, th, method="um")
        assert a.method == "um" and a.status in slipoc.STATUSES
        if not a.ok:
            continue
        ok += 1
        ep, ev = _errors(s.vlo_next, a.vlo_next)
        eps.append(ep)
        evs.append(ev)
        assert a.energy["E_v_next"] == pytest.approx(s.energy["E_v_next"], rel=0.05)
    assert ok >= 0.8 * len(domain_cases)
    assert np.mean(eps) < 1.0 and max(eps) < 3.0
    assert np.mean(evs) < 5.0 and max(evs) < 40.0
    y_v, v = 0.98, 1.0
    w = slipoc.BSLIP(M, 20000.0, 1.0)
    run = w.simulate(3, y_v, v, w.neutral_angle(y_v, v), method="um")
    assert run.ok and len(run.events) == 4
    assert all(b_.x > a_.x for a_, b_ in zip(run.events[:-1], run.events[1:], strict=True))
    assert all(abs(e.y - y_v) < 0.01 for e in run.events)


def test_failures_are_statuses():
    w = slipoc.BSLIP(M, 20000.0, 1.0)
    s = w.step(0.9, 1.0, 0.3, method="um")  # the compressed leg throws the mass up
    assert w.step(0.9, 1.0, 0.3).status == "airborne"
    assert s.status == "airborne" and s.reason and s.failure_phase == "single_stance_1"
    assert s.touchdown is None and s.vlo_next is None
    s = w.step(0.99, 0.5, 0.6, method="pb")
    assert s.status in slipoc.STATUSES


def test_stiffness_update_restarts_at_the_virtual_bottom():
    w = slipoc.BSLIP(M, 16500.0, 1.0, 150.0)
    base = w.step(0.97, 1.1, 0.3, method="um")
    up = w.step(0.97, 1.1, 0.3, method="um", stiffness_update=18000.0)
    ex = w.step(0.97, 1.1, 0.3, stiffness_update=18000.0)
    assert up.ok and up.stiffness_after_bottom == 18000.0
    assert up.virtual_bottom.t == pytest.approx(base.virtual_bottom.t, abs=1e-12)
    assert up.energy["E_v_next"] > base.energy["E_v_next"]
    assert up.energy["E_v_next"] == pytest.approx(ex.energy["E_v_next"], rel=5e-3)


def test_jacobian_matches_finite_differences():
    J = WM.return_map_jacobian("um")
    F = WM.return_map_function("um")
    x = np.array([0.975, 1.1, 0.0, 0.27, 19000.0])
    p = [M, 18000.0, 1.0, 120.0, G, 0.05]

    def f(z):
        return np.array(F(z[:3], p, z[3:])[7]).ravel()[1:]

    nxt, jac = (np.array(v) for v in J(x[:3], p, x[3:]))
    assert np.allclose(nxt.ravel(), f(x), atol=1e-14)
    h = np.array([1e-6, 1e-6, 1e-6, 1e-7, 1e-2])
    fd = np.column_stack(
        [(f(x + h[i] * np.eye(5)[i]) - f(x - h[i] * np.eye(5)[i])) / (2 * h[i]) for i in range(5)]
    )
    assert np.allclose(jac, fd, rtol=1e-4, atol=1e-6)


# --- event times: Newton counts, first roots, over the whole domain --------------------------
def _first_root(fun, args, horizon, n=3000):
    ts = np.linspace(0.0, horizon, n + 1)
    vals = np.array(fun.map(ts.size)(ts[None, :], *args)[0]).ravel()
    cross = np.flatnonzero((vals[:-1] > 0) & (vals[1:] <= 0))
    if cross.size == 0:
        return None
    j = cross[0]
    return brentq(lambda t: float(fun(t, *args)[0]), ts[j], ts[j + 1], xtol=1e-15)


@pytest.fixture(scope="module")
def step_internals():
    vlo, th, ku, p = ca.SX.sym("vlo", 3), ca.SX.sym("th"), ca.SX.sym("ku"), ca.SX.sym("p", 5)
    out = {}
    for method in ("um", "pb"):
        e = WM.step_expressions(method, vlo, th, ku, p)
        keys = (
            "t_td",
            "t_lo",
            "t_vlo",
            "x_f",
            "s_td",
            "s_lo",
            "s_vlo",
            "touchdown_found",
            "liftoff_found",
            "vlo_found",
            "_ss1_args",
            "_ss1_horizon",
            "_y_td",
            "_ss2_args",
            "_ss2_horizon",
        )
        out[method] = (
            ca.Function("f", [vlo, th, ku, p], [e[k] for k in keys], {"cse": True}),
            keys,
        )
    s, f, q, u = ca.SX.sym("s", 4), ca.SX.sym("f", 2), ca.SX.sym("q", 5), ca.SX.sym("u")
    for method in ("um", "pb"):
        e = UM.double_stance_expressions(WM.METHODS[method], s, f, q, u)
        keys = ("t_lo", "_lo_t0", "_lo_horizon", "_lo_args", "_lo_par", "_x_mid", "residual")
        out["ds_" + method] = (ca.Function("g", [s, f, q, u], [e[k] for k in keys]), keys)
    return out


@pytest.mark.slow
@settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    y_v=st.floats(0.86, 1.0),
    v=st.floats(0.5, 2.0),
    k=st.floats(10e3, 40e3),
    dth=st.floats(0.02, 0.4),
    xi=st.floats(0.0, 0.4),
    method=st.sampled_from(["um", "pb"]),
)
def test_event_roots_are_first_roots_and_ordered_over_the_domain(
    step_internals, y_v, v, k, dth, xi, method
):
    th = math.acos(y_v) + dth
    b = 0.0 if method == "pb" else 2 * xi * math.sqrt(M * k)
    p = [M, k, 1.0, b, G]
    F, keys = step_internals[method]
    o = dict(zip(keys, (np.array(x).ravel() for x in F([y_v, v, 0.0], th, k, p)), strict=True))
    UMP = UM.UMPolar
    if o["touchdown_found"][0]:
        assert np.all(np.isfinite(o["s_td"])) and o["t_td"][0] > 0
        fun = UM.residual_function(UMP, WM._above, 1)
        ref = _first_root(fun, [0.0, o["_ss1_args"], o["_y_td"]], o["_ss1_horizon"][0])
        assert ref is not None and o["t_td"][0] == pytest.approx(ref, abs=1e-7)
    if not (o["touchdown_found"][0] and o["liftoff_found"][0]):
        return
    G_, gk = step_internals["ds_" + method]
    d = dict(
        zip(gk, (np.array(x).ravel() for x in G_(o["s_td"], [0.0, o["x_f"][0]], p, k)), strict=True)
    )
    fun = UM.residual_function(WM.METHODS[method], UM.hind_force, 4)
    ref = _first_root(fun, [d["_x_mid"], d["_lo_args"], d["_lo_par"]], d["_lo_horizon"][0])
    assert ref is not None
    assert d["t_lo"][0] - d["_lo_t0"][0] == pytest.approx(ref, abs=1e-7)  # the first root
    assert abs(d["residual"][0]) < 1e-6  # (57) [N]: Newton converged
    assert o["t_lo"][0] == pytest.approx(o["t_td"][0] + d["t_lo"][0], abs=1e-12)
    assert o["t_lo"][0] > o["t_td"][0] and np.all(np.isfinite(o["s_lo"]))
    if o["vlo_found"][0]:
        assert o["t_vlo"][0] >= o["t_lo"][0] and np.all(np.isfinite(o["s_vlo"]))
        fun = UM.residual_function(UMP, WM._behind, 1)
        ref = _first_root(fun, [o["x_f"][0], o["_ss2_args"], o["x_f"]], o["_ss2_horizon"][0])
        assert ref is not None
        assert o["t_vlo"][0] - o["t_lo"][0] == pytest.approx(ref, abs=1e-7)


def test_virtual_bottom_is_the_at_slip_radial_bottom():
    w = slipoc.BSLIP(M, 20000.0, 1.0, 100.0)
    s = w.step(0.97, 1.0, 0.3)
    for method in ("um",):
        d = w.double_stance(s.touchdown, (0.0, s.x_fore), method=method)
        vb = d.virtual_bottom
        x_mid = 0.5 * s.x_fore
        assert abs((vb.x - x_mid) * vb.dx + vb.y * vb.dy) < 1e-12  # rdot about the midpoint
        assert vb.t == pytest.approx(s.virtual_bottom.t - s.touchdown.t, abs=5e-3)
        assert 0 < vb.t < d.liftoff.t


def test_maps_are_cached_functions_with_named_io():
    F = UM.double_stance_function()
    assert F is UM.double_stance_function()
    assert F.name_in() == ["s_td", "feet", "params", "stiffness_update"]
    assert F.name_out()[:4] == ["s_lo", "t_lo", "s_vb", "t_vb"]
    S = WM.return_map_function("pb")
    assert S.name_in() == ["vlo", "params", "inputs"] and "s_vlo" in S.name_out()
