"""The actuated SLIP of Chen 2020 in the gait OCP (slipoc.ocp.gait.actuated).

Every plan is replayed on the exact simulator (ActuatedSLIP.simulate with the planned
inputs held over their intervals): the apexes must agree to integration accuracy.
The piecewise-constant stance law is also checked against an independent integration
of Chen 2020 (1) written here with numpy and scipy.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import PPoly

import slipoc
from slipoc.actuated_slip import FlightState, PolynomialLaw
from slipoc.errors import InvalidParameterError
from slipoc.ocp.gait import GaitOCP
from slipoc.ocp.gait.actuated import ActuatedStride, actuator_work, takeoff_spring_energy
from slipoc.ocp.gait.quantities import UnavailableQuantityError

M, K, L0, G = 80.0, 11000.0, 1.0, 9.81  # Chen 2020 s.IV
HOP = slipoc.ActuatedSLIP(M, K, L0, G)


def chen_stance_rhs(x, u1, u2):
    """Chen 2020 (1) (corrected Coriolis term), Chen 2020's angle from the horizontal."""
    th, thd, r, rd = x
    return [
        thd,
        -2 * thd * rd / r - G * math.cos(th) / r + u2 / (M * r * r),
        rd,
        -G * math.sin(th) + thd**2 * r + K / M * (L0 - r) + K / M * u1,
    ]


def test_a_held_stance_law_switches_at_its_breaks():
    """Regression: the law block lagged one piece behind its break when the phase start
    (the touchdown time) made ``(t0 + break) - t0`` fall short of ``break``."""
    n, T = 16, 0.24
    breaks = np.linspace(0.0, T, n + 1)
    u1 = 0.004 * np.sin(np.arange(n))
    u2 = 30.0 * np.cos(np.arange(n))
    law = PolynomialLaw(
        [PPoly(u1.reshape(1, -1), breaks), PPoly(u2.reshape(1, -1), breaks)], time="phase"
    )
    r = HOP.simulate(
        FlightState(0.0, 1.02, 4.5, 0.0, 0.52),
        {"stance": law, "flight": 0.0},
        3.0,
        stance_time=T,
        takeoff="planned",
        stop_at="takeoff",
    )
    td, lo = r.of_kind("touchdown")[0], r.of_kind("takeoff")[0]
    x = [td.extra["theta_s"], td.extra["thetadot"], td.extra["l"], td.extra["ldot"]]
    for j in range(n):
        sol = solve_ivp(
            lambda t, s, j=j: chen_stance_rhs(s, u1[j], u2[j]),
            (0.0, T / n),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        x = sol.y[:, -1]
    assert lo.t - td.t == pytest.approx(T, abs=1e-12)
    got = [lo.extra["theta_s"], lo.extra["thetadot"], lo.extra["l"], lo.extra["ldot"]]
    np.testing.assert_allclose(got, x, rtol=0, atol=1e-8)


def effort(ocp, i):
    u = ocp.inputs[i]
    return ca.sumsqr(u.hip_torque) / 400.0**2 + ca.sumsqr(u.leg_actuator) / 0.1**2


def speed_change(takeoff, friction=None, **options):
    ocp = GaitOCP(HOP, [ActuatedStride(takeoff=takeoff, friction=friction)] * 2, **options)
    ocp.set_start(y=1.02, dx=4.5)
    for i, (y, v) in enumerate([(1.05, 4.8), (1.0, 4.6)]):
        ocp.subject_to(ocp.apex[i + 1].y == y)
        ocp.subject_to(ocp.apex[i + 1].dx == v)
    ocp.add_objective(effort(ocp, 0) + effort(ocp, 1))
    return ocp, ocp.solve()


@pytest.fixture(scope="module")
def vertical():
    return speed_change("vertical_force", friction=0.8)


def test_the_plan_is_the_exact_simulator_under_the_planned_inputs(vertical):
    ocp, sol = vertical
    assert sol.status == "ok"
    runs = sol.replay()
    assert [r.status for r in runs] == ["ok", "ok"]
    for i, run in enumerate(runs):
        apex = run.of_kind("apex")[-1]
        plan = sol.apex[i + 1]
        assert apex.y == pytest.approx(plan.y, abs=1e-9)
        assert apex.dx == pytest.approx(plan.dx, abs=1e-9)
        assert apex.x == pytest.approx(plan.x, abs=1e-9)
        lo = run.of_kind("takeoff")[0]
        assert lo.t == pytest.approx(float(sol.value(ocp.liftoff[i].t - ocp.apex[i].t)), abs=1e-9)


def test_the_take_off_condition_the_stance_limits_and_the_friction_cone_hold(vertical):
    ocp, sol = vertical
    for i in range(2):
        u = sol.inputs[i]
        assert u["leg_actuator"].shape == (ocp._leg.n,) and np.all(np.abs(u["leg_actuator"]) <= 0.1)
        assert np.all(np.abs(u["hip_torque"]) <= 400.0 + 1e-9)
        gr = ocp.ground_reaction(i)
        fx, fy = np.atleast_1d(sol.value(gr.x)), np.atleast_1d(sol.value(gr.y))
        assert fy[-1] == pytest.approx(0.0, abs=1e-6)  # vertical force zero at take-off
        assert np.all(fy[:-1] >= -1e-6)  # the ground only pushes
        assert np.all(np.abs(fx[:-1]) <= 0.8 * fy[:-1] + 1e-6)  # the cone
        assert float(sol.value(ocp.liftoff[i].dy)) > 0.0


@pytest.mark.parametrize("takeoff", ["axial_force", "planned"])
def test_every_take_off_condition_replays(takeoff):
    ocp, sol = speed_change(takeoff)
    assert sol.status == "ok"
    F = np.atleast_1d(sol.value(ocp.leg_force(0)))
    if takeoff == "axial_force":
        assert F[-1] == pytest.approx(0.0, abs=1e-6)
    for i, run in enumerate(sol.replay()):
        assert run.status == "ok"
        assert run.of_kind("apex")[-1].dx == pytest.approx(sol.apex[i + 1].dx, abs=1e-9)


def test_the_actuators_work_is_the_change_of_mechanical_energy(vertical):
    """Net work of u1 (at the hold's switches) and u2, less the spring energy the leg takes
    away at take-off, equals the apex-to-apex change of m g y + m dx^2 / 2."""
    ocp, sol = vertical
    for i in range(2):
        a, b = sol.apex[i], sol.apex[i + 1]
        d_e = M * G * (b.y - a.y) + 0.5 * M * (b.dx**2 - a.dx**2)
        net = float(sol.value(actuator_work(ocp, i, positive=False)))
        lost = float(sol.value(takeoff_spring_energy(ocp, i)))
        assert net - lost == pytest.approx(d_e, abs=1e-6)
        pos = float(sol.value(actuator_work(ocp, i)))
        assert pos >= max(net, 0.0) - 1e-9


@pytest.mark.slow
def test_least_positive_work_puts_in_only_what_the_gait_needs():
    """Minimising positive actuator work: the speed-up stride does about the energy gain, the
    slow-down stride (nearly) none, so the motors brake instead of pushing."""
    ocp = GaitOCP(HOP, 2, max_iter=3000)
    ocp.set_start(y=1.02, dx=4.5)
    for i, (y, v) in enumerate([(1.05, 4.8), (1.0, 4.6)]):
        ocp.subject_to(ocp.apex[i + 1].y == y)
        ocp.subject_to(ocp.apex[i + 1].dx == v)
    ocp.add_objective(sum(actuator_work(ocp, i) / 100.0 for i in range(2)))
    sol = ocp.solve()
    assert sol.status == "ok"
    gain = M * G * 0.03 + 0.5 * M * (4.8**2 - 4.5**2)
    # The positive work itself (the cost's smoothing of 1 J per term taken out).
    first, second = (float(sol.value(actuator_work(ocp, i, smoothing=1e-9))) for i in (0, 1))
    assert gain <= first <= 1.01 * gain + 5.0
    assert second < 1.0


@pytest.mark.slow
def test_the_swing_leg_turns_no_faster_than_w_max():
    """Chen 2020 Remark 1: with w_max = 2 rad/s the periodic 4.5 m/s hop cannot swing the
    leg from take-off to the passive touchdown angle in its flight: the bound is active
    (and at 1.5 rad/s no such gait exists: the solver says so)."""

    def periodic(w_max):
        leg = slipoc.ActuatedSLIP(M, K, L0, G, w_max=w_max)
        ocp = GaitOCP(leg, 2)
        ocp.set_start(y=1.02, dx=4.5)
        for i in (1, 2):
            ocp.subject_to(ocp.apex[i].y == 1.02)
            ocp.subject_to(ocp.apex[i].dx == 4.5)
        ocp.add_objective(effort(ocp, 0) + effort(ocp, 1))
        return ocp, ocp.solve()

    ocp, sol = periodic(2.0)
    assert sol.status == "ok"
    th_lo = float(sol.value(ocp.liftoff[0].theta))
    th_td = float(sol.value(ocp.inputs[1].touchdown_angle))
    flight = float(sol.value(ocp.duration(0, "ascent") + ocp.duration(1, "descent")))
    assert abs(th_td - th_lo) == pytest.approx(2.0 * flight, abs=1e-6)  # the bound is active
    assert all(r.status == "ok" for r in sol.replay())
    assert periodic(1.5)[1].status != "ok"


def test_bad_actuated_problems_are_refused():
    with pytest.raises(InvalidParameterError, match="takeoff"):
        ActuatedStride(takeoff="toe_off")
    with pytest.raises(InvalidParameterError, match="friction"):
        ActuatedStride(friction=0.0)
    with pytest.raises(InvalidParameterError, match="stride"):
        GaitOCP(HOP, ["damped"])
    with pytest.raises(InvalidParameterError, match="flat ground"):
        GaitOCP(HOP, 1, terrain=slipoc.ocp.gait.Steps([(-5.0, 2.0, 0.0), (2.0, 9.0, 0.05)]))
    ocp = GaitOCP(HOP, 1)
    with pytest.raises(InvalidParameterError, match="smoothing"):
        actuator_work(ocp, 0, smoothing=-1.0)
    run = GaitOCP(slipoc.SLIP(1.0, 1500.0, 1.0), 1, transcription="damped")
    with pytest.raises(UnavailableQuantityError):
        actuator_work(run, 0)
