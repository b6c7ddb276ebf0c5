"""Flat-QP control on the exact actuated model, the flight optimisation and the baseline."""

import math

import numpy as np
import pytest

from slipoc.actuated_slip import ActuatedSLIP, FlightState, StanceState
from slipoc.control.flat import SEED003, FlatController, FlatControlOptions, chen2020_touchdown
from slipoc.control.flight import early_strike, flight_time
from slipoc.control.linearized_deadbeat import LinearizedDeadbeat
from slipoc.models import actuated as M

LEG = ActuatedSLIP(SEED003["m"], SEED003["k"], SEED003["l0"])


@pytest.fixture(scope="module")
def ctl():
    return FlatController(LEG)


@pytest.fixture(scope="module")
def deadbeat():
    return LinearizedDeadbeat(SEED003["m"], SEED003["k"], SEED003["l0"], SEED003["target_apex"])


def test_planned_stance_is_tracked_and_takeoff_is_the_qp_terminal_condition():
    # No saturation: the linearised limits may be exceeded slightly between nodes.
    ctl = FlatController(LEG, FlatControlOptions(saturate=False))
    xs = chen2020_touchdown(1.3, 4.2, 0.03)  # an off-nominal touchdown
    st = StanceState(float(M.theta_to_slipoc(xs[0])), xs[1], xs[2], xs[3], 0.0)
    ctl.run(FlightState.apex(1.02, 4.5), 1)  # resets the laws
    ctl.stance._last = None
    res = LEG.simulate(st, {"stance": ctl.stance}, 1.0, stop_at="takeoff", dense=True)
    assert res.ok
    plan_rec = [r for r in ctl.plans if r["phase"] == "stance"][-1]
    plan = ctl.qp.plan(xs, (0.0, 0.0))
    assert plan_rec["T"] == pytest.approx(plan.T, abs=1e-12)
    to = res.takeoffs[0]
    # Take-off (zero vertical ground force, mass rising) fires at the planned T_S ...
    assert to.t == pytest.approx(plan.T, abs=1e-7)
    # ... in the planned take-off state.
    flat = np.array([to.x - res.foot_positions[0], to.dx, to.y, to.dy])
    np.testing.assert_allclose(flat, plan.takeoff(), atol=1e-6)
    tr = res.trajectory
    sel = tr["phase"] == "stance"
    t = tr["t"][sel]
    y = np.column_stack([tr["x"][sel] - res.foot_positions[0], tr["y"][sel]])
    assert np.abs(y - plan.flat(t)).max() < 1e-6  # the flat trajectory is followed


def test_early_strike_is_rejected_and_matches_the_simulator(ctl):
    # A low, slow flight: swinging the leg through the vertical scrapes the ground.
    xf = np.array([0.0, 3.0, 0.99, 0.6, 1.0])  # theta_s = 1.0: the foot behind the hip
    g, l0 = LEG.g, LEG.l0
    plan = ctl.planner.plan(xf)
    assert plan.rejected_early_strike > 0
    th_bad = [
        th
        for th, why in zip(plan.grid["theta_f"], plan.grid["why"], strict=True)
        if why == "early_strike"
    ][0]
    T = flight_time(xf, th_bad, l0, g)
    w = (th_bad - xf[4]) / T
    assert early_strike(xf, w, T, l0, g)
    # The simulator touches down (or the foot enters the ground) before T_F there.
    state = FlightState(xf[0], xf[2], xf[1], xf[3], float(M.theta_to_slipoc(xf[4])))
    res = LEG.simulate(state, {"flight": w}, T + 0.2, stop_at="touchdown")
    td = res.touchdowns
    assert (td and td[0].t < T - 1e-3) or res.warnings or not res.ok
    if plan.ok:
        assert not early_strike(xf, plan.w, plan.T_F, l0, g)


def test_flight_plan_respects_the_swing_bounds(ctl):
    xf = FlightState.apex(1.3, 4.0, theta=-0.4).seed()
    plan = ctl.planner.plan(xf).raise_for_status()
    assert abs(plan.w) <= ctl.o.w_max + 1e-12
    assert math.pi / 2 < plan.theta_f < math.pi
    assert plan.theta_f == pytest.approx(xf[4] + plan.w * plan.T_F, abs=1e-12)


def test_controller_settles_from_the_fig6_apex(ctl):
    run = ctl.run(FlightState.apex(1.8, 4.0), 5)
    assert run.ok, run.reason
    last = run.apex[4]
    assert abs(last["y"] - 1.02) < 0.01 and abs(last["dx"] - 4.5) < 0.05
    assert run.solver["stance_failed"] == 0


def test_deadbeat_fails_from_the_fig6_apex(deadbeat):
    assert not deadbeat.run((1.8, 4.0), 8).ok  # Chen 2020 Fig. 4/6: outside its RoA


def test_deadbeat_nulls_the_linearised_error(deadbeat):
    x0 = (1.03, 4.45)
    u = deadbeat.inputs(*x0)
    assert np.abs(deadbeat.predicted_error(x0, u)).max() < 1e-12
    run = deadbeat.run(x0, 1)
    e0 = np.hypot(x0[0] - 1.02, x0[1] - 4.5)
    e1 = np.hypot(run.apex[1]["y"] - 1.02, run.apex[1]["dx"] - 4.5)
    assert e1 < 0.05 * e0  # second-order residual only


def test_receding_horizon_holds_the_gait_under_zoh():
    c = FlatController(LEG, FlatControlOptions(mode="receding"))
    run = c.run(FlightState.apex(1.02, 4.5), 2)
    assert run.ok, run.reason
    assert run.result.settings["mode"] == "zoh"
    st = [r for r in run.plans if r["phase"] == "stance"]
    assert len(st) >= 6  # re-planned at 20 Hz within each ~0.24 s stance
    for a in run.apex[1:]:
        assert abs(a["y"] - 1.02) < 0.02 and abs(a["dx"] - 4.5) < 0.1


def test_noise_is_seeded_and_reproducible():
    o = FlatControlOptions(noise=0.2, seed=7, sim_mode="zoh")
    a = FlatController(LEG, o).run(FlightState.apex(1.02, 4.5), 1)
    b = FlatController(LEG, o).run(FlightState.apex(1.02, 4.5), 1)
    assert a.apex == b.apex


def test_swing_clearance_false_touches_down_on_any_zero_of_the_foot_height():
    # The foot starts 5 cm below the ground and swings out of it while the mass descends.
    start = FlightState(0.0, 0.95, 3.0, -0.5, 0.0)
    seed_like = ActuatedSLIP(80.0, 11000.0, 1.0, swing_clearance=False)
    a = seed_like.simulate(start, {"flight": 6.0}, 0.5, stop_at="touchdown")
    b = LEG.simulate(start, {"flight": 6.0}, 0.5, stop_at="touchdown")
    assert a.ok and a.touchdowns and a.touchdowns[0].t < 0.2
    assert not (b.ok and b.touchdowns and b.touchdowns[0].t < 0.2)


def test_flat_tracking_takes_off_at_the_planned_time_despite_noise():
    # Noisy speeds put the plan's initial velocity off; psi(y_measured, yddot_plan) still
    # makes the vertical force vanish at the planned T_S (to the 1 ms ZOH).
    c = FlatController(LEG, FlatControlOptions(noise=0.2, seed=3, sim_mode="zoh"))
    run = c.run(FlightState.apex(1.02, 4.5), 2)
    st = [r for r in run.plans if r["phase"] == "stance"]
    tds, tos = run.result.touchdowns, run.result.takeoffs
    assert len(tos) >= 1
    for r, td, to in zip(st, tds, tos, strict=True):
        assert to.t - td.t == pytest.approx(r["T"], abs=2e-3)


def test_a_run_does_not_depend_on_the_runs_before_it_in_the_process():
    """Clarabel keeps the scaling of the first QP it set up; without a reset at the start of
    a run, the same run gave apexes 5e-9 apart after other runs (a sweep worker, a cached
    controller): the regions and tables of a sweep then depended on its chunk layout."""
    from slipoc.closed_loop.flat_comparison import flat_closed_loop, flat_controller

    params, target = (80.0, 11000.0, 1.0, 9.81), (1.02, 4.5)

    def apexes(start):
        run = flat_closed_loop(flat_controller(params, target, True, {}), start, 4)
        return np.array([[a["y"], a["dx"]] for a in run.apex])

    first = apexes((1.8, 4.0))
    for other in ((1.3, 3.0), (1.6, 2.5)):
        apexes(other)
    again = apexes((1.8, 4.0))
    assert first.shape == again.shape == (5, 2)
    np.testing.assert_array_equal(again, first)
