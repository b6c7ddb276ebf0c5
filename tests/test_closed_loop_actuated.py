"""Chen 2020's flat-QP controller and its actuated SLIP on the one closed-loop API.

run_closed_loop(ActuatedSLIP, FlatQP(...)) must repeat FlatController.run stride for
stride (every apex, every plan, the trajectory: the same floats), with the paper's
measurement noise (both speeds at every plan) drawn as the controller's own noise, the
disturbance after the apex (Fig. 4b) as its planning state; pushes, a parameter
mismatch and bad input are checked against what they must do to the plant.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from slipoc.actuated_slip import ActuatedSLIP, FlightState
from slipoc.closed_loop import (
    ActuatedDecision,
    ApexPush,
    Decision,
    FlatQP,
    MeasurementNoise,
    ParameterMismatch,
    PushAfterDecision,
    TerrainPreview,
    run_closed_loop,
)
from slipoc.closed_loop.flat_comparison import deadbeat_closed_loop
from slipoc.control.flat import CHEN2020, FlatController, FlatControlOptions
from slipoc.control.linearized_deadbeat import LinearizedDeadbeat
from slipoc.errors import InvalidParameterError

LEG = ActuatedSLIP(CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"])
TARGET = CHEN2020["target_apex"]
START = (1.3, 4.0)

#: Plan-log keys that are wall times (the only ones allowed to differ between two runs).
TIMES = ("time_", "wall")


def _apexes(apex) -> np.ndarray:
    return np.array([[a["t"], a["x"], a["y"], a["dx"], a["dy"]] for a in apex])


def _plans(plans) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith(TIMES)} for r in plans]


def _same_run(direct, closed) -> None:
    assert closed.status == direct.status
    np.testing.assert_array_equal(_apexes(closed.apex), _apexes(direct.apex))
    assert _plans(closed.plans) == _plans(direct.plans)


@pytest.mark.parametrize(
    "mode, sim_mode, noise, after",
    [
        ("event", "exact", 0.0, False),
        ("event", "exact", 0.0, True),
        ("event", "zoh", 0.3, False),
        pytest.param("receding", "zoh", 0.3, False, marks=pytest.mark.slow),
    ],
)
def test_the_closed_loop_repeats_the_controllers_own_run(mode, sim_mode, noise, after):
    o = FlatControlOptions(mode=mode, sim_mode=sim_mode)
    direct = FlatController(LEG, replace(o, noise=noise, seed=7)).run(
        FlightState.apex(*START), 3, planning_state=FlightState.apex(*TARGET) if after else None
    )
    dist = [MeasurementNoise(speed=noise, seed=7)] if noise else []
    if after:
        dist.append(PushAfterDecision(TARGET))
    adapter = FlatQP(FlatController(LEG, o))
    cl = run_closed_loop(LEG, adapter, START, TARGET, 3, disturbances=dist)
    _same_run(direct, adapter.flat_run(cl.plant_result))
    # the loop's view of the same run: three strides, apex to apex, decided at each apex
    assert cl.ok and cl.run.n_completed == 3 and len(cl.decisions) == 3
    ys = [e.y for e in cl.run.events]
    assert ys == [a["y"] for a in direct.apex]
    law = adapter.controller
    assert all(isinstance(d, ActuatedDecision) and d.law is law for d in cl.decisions)
    # each decision's swing is the flight plan in force at its apex: the first from the
    # start apex (or the undisturbed apex it saw), later ones from the last (re-)plan
    flights = [r for r in direct.plans if r["phase"] == "flight"]
    for d, e in zip(cl.decisions, cl.run.events, strict=False):
        assert d.inputs["swing_speed"] == [r for r in flights if r["t"] <= e.t][-1]["w"]
    td = [e for e in cl.plant_result.events if e.kind == "touchdown"]
    for u, e in zip(cl.run.inputs, td, strict=True):
        assert u["touchdown_angle"] == e.extra["theta"]
    if after:
        assert cl.observations[0].state == TARGET and cl.true_starts[0].y == START[0]


def test_the_dense_trajectory_is_the_direct_one():
    o = FlatControlOptions()
    direct = FlatController(LEG, o).run(FlightState.apex(*START), 2, dense=True)
    adapter = FlatQP(FlatController(LEG, o))
    cl = run_closed_loop(LEG, adapter, START, TARGET, 2, dense=True)
    a, b = direct.result.trajectory, cl.plant_result.trajectory
    for name in ("t", "x", "y", "u1", "u2", "w"):
        np.testing.assert_array_equal(a[name], b[name])


def test_the_baseline_in_the_loop_repeats_its_own_run():
    m, k, l0, g = LEG.params
    own = LinearizedDeadbeat(m, k, l0, TARGET, g)
    for start, seen in (((1.3, 4.0), None), ((1.3, 4.0), TARGET), ((2.8, 7.0), None)):
        direct = own.run(start, 4, planning_apex=seen)
        closed = deadbeat_closed_loop(LEG.params, TARGET, start, 4, seen=seen)
        assert (closed.status, closed.reason) == (direct.status, direct.reason)
        assert closed.inputs == direct.inputs
        np.testing.assert_array_equal(_apexes(closed.apex), _apexes(direct.apex))


def test_a_push_at_an_apex_changes_the_flight_that_follows_by_the_push():
    dv = 0.4
    cl = run_closed_loop(LEG, FlatQP(LEG), TARGET, TARGET, 4, disturbances=[ApexPush({1: dv})])
    assert cl.ok
    events = cl.plant_result.events
    apex1 = [e for e in events if e.kind == "apex"][0]
    td = [e for e in events if e.kind == "touchdown" and e.t > apex1.t][0]
    # flight is ballistic: the horizontal speed after the push is the apex's plus dv
    assert td.dx == pytest.approx(apex1.dx + dv, abs=1e-12)
    assert cl.run.events[1].dx == apex1.dx  # the run records the true apex before the push
    assert cl.observations[1].apex.dx == pytest.approx(apex1.dx + dv, abs=1e-15)
    # the stance QP plans from the pushed touchdown to the take-off target, so the stride
    # ends near the target all the same (the flight plan of the last take-off stands)
    assert np.abs(cl.errors()).max() < 0.05 * dv


def test_a_mismatched_plant_is_the_scaled_leg_under_the_nominal_plan():
    ctl = FlatController(LEG)
    mismatch = [ParameterMismatch(k=1.1)]
    cl = run_closed_loop(LEG, FlatQP(ctl), START, TARGET, 3, disturbances=mismatch)
    heavy = ActuatedSLIP(LEG.m, 1.1 * LEG.k, LEG.l0)
    own = FlatController(LEG)
    own.reset()
    direct = own.summarise(own.simulate(heavy, FlightState.apex(*START), 3))
    _same_run(direct, FlatQP(ctl).flat_run(cl.plant_result))
    nominal = run_closed_loop(LEG, FlatQP(LEG), START, TARGET, 3)
    assert abs(cl.errors()[-1, 1] - nominal.errors()[-1, 1]) > 1e-3


def test_noise_on_the_speeds_is_reproducible_and_normal_noise_differs():
    def run(**kw):
        return run_closed_loop(
            LEG, FlatQP(LEG), TARGET, TARGET, 2, disturbances=[MeasurementNoise(**kw)]
        )

    a, b = run(speed=0.2, seed=3), run(speed=0.2, seed=3)
    assert [e.y for e in a.run.events] == [e.y for e in b.run.events]
    c = run(speed=0.2, seed=3, distribution="normal")
    assert [e.y for e in c.run.events] != [e.y for e in a.run.events]
    # the apex the controller is given holds the true speeds; the noise is at its plans
    assert a.observations[0].apex.dx == TARGET[1] and a.observations[0].sensor is not None


class _Plain:
    name = "plain"

    def reset(self):
        return None

    def decide(self, state, target):
        return Decision({"touchdown_angle": 0.3, "decompression_stiffness": 1e4}, "ok")


def test_bad_input_is_a_named_error_or_a_failed_run():
    with pytest.raises(InvalidParameterError, match="TerrainPreview"):
        run_closed_loop(LEG, FlatQP(LEG), START, TARGET, 2, disturbances=[TerrainPreview(0.0, 1)])
    with pytest.raises(InvalidParameterError, match="height"):
        run_closed_loop(
            LEG, FlatQP(LEG), START, TARGET, 2, disturbances=[MeasurementNoise(height=0.01)]
        )
    with pytest.raises(InvalidParameterError, match="b factor"):
        run_closed_loop(LEG, FlatQP(LEG), START, TARGET, 2, disturbances=[ParameterMismatch(b=2)])
    with pytest.raises(InvalidParameterError, match="start"):
        run_closed_loop(LEG, FlatQP(LEG), (1.3, 4.0, 0.0, 1.0), TARGET, 2)
    with pytest.raises(InvalidParameterError, match="controller"):
        FlatQP("not a controller")
    with pytest.raises(InvalidParameterError, match="noise"):
        FlatQP(FlatController(LEG, FlatControlOptions(noise=0.1)))
    with pytest.raises(InvalidParameterError, match="options"):
        FlatQP(FlatController(LEG), FlatControlOptions())
    with pytest.raises(InvalidParameterError, match="seen"):
        PushAfterDecision((1.0,))
    # a target the controller was not built for, a decision without a law: failed runs
    off = run_closed_loop(LEG, FlatQP(LEG), START, (1.1, 4.0), 2)
    assert off.status == "control_failed" and "target_apex" in off.run.reason
    assert off.plant_result is None and off.run.n_completed == 0
    plain = run_closed_loop(LEG, _Plain(), START, TARGET, 2)
    assert plain.status == "control_failed" and "ActuatedDecision" in plain.run.reason


def test_a_target_change_mid_run_stops_at_that_apex_with_the_strides_before_kept():
    targets = [TARGET, TARGET, (1.1, 4.0)]
    cl = run_closed_loop(LEG, FlatQP(LEG), START, targets, 3)
    assert cl.status == "control_failed" and cl.run.reason.startswith("stride 2")
    assert cl.run.n_completed == 2 and len(cl.run.events) == 3
    assert math.isfinite(cl.run.events[-1].y)


def test_the_apex_hook_pushes_the_flight_it_continues():
    # A rising flight with the leg swinging at a constant rate: after the push at its apex
    # the flight is ballistic, so the touchdown's x is the apex's plus (dx + dv) times the
    # time since the apex.
    dv, seen = 0.25, []

    def hook(event):
        seen.append(event)
        return dv

    res = LEG.simulate(
        FlightState(0.0, 1.0, 4.0, 1.0, -0.3), {"flight": 1.5}, 3.0, stop_at="touchdown",
        on_apex=hook,
    )  # fmt: skip
    assert res.ok and len(seen) == 1 and seen[0].kind == "apex"
    td = [e for e in res.events if e.kind == "touchdown"][0]
    apex = res.apexes[0]
    assert td.dx == pytest.approx(apex.dx + dv, abs=1e-12)
    assert td.x == pytest.approx(apex.x + (apex.dx + dv) * (td.t - apex.t), abs=1e-9)
    # an ApexStop from the hook ends the run there, as a failed control
    from slipoc.sim.actuated import ApexStop

    def stop(event):
        raise ApexStop("enough")

    res = LEG.simulate(
        FlightState(0.0, 1.0, 4.0, 1.0, -0.3), {"flight": 1.5}, 3.0, stop_at="touchdown",
        on_apex=stop,
    )  # fmt: skip
    assert res.status == "control_failed" and res.reason == "enough"
    assert isinstance(res.error, ApexStop) and res.events[-1].kind == "control_failed"
    # a NaN speed change is refused the same way, never integrated
    res = LEG.simulate(
        FlightState(0.0, 1.0, 4.0, 1.0, -0.3), {"flight": 1.5}, 3.0, stop_at="touchdown",
        on_apex=lambda event: math.nan,
    )  # fmt: skip
    assert res.status == "control_failed" and "speed change of nan" in res.reason


@pytest.mark.parametrize("stride", [0, 1])
def test_a_push_below_zero_speed_ends_the_actuated_run_as_control_failed(stride):
    # ApexPush's contract, as on the SLIP: the strides before the push are kept, the run
    # does not integrate a backward apex.
    cl = run_closed_loop(
        LEG, FlatQP(LEG), (1.02, 4.5), (1.02, 4.5), 3, disturbances=[ApexPush({stride: -9.0})]
    )
    assert cl.status == "control_failed" and "below 0" in cl.run.reason
    assert len(cl.run.events) == stride + 1
    assert all(e.dx > 0 for e in cl.run.events)


def test_the_flat_controller_refuses_a_leg_it_would_run_differently():
    # It plans and runs the vertical-force take-off, and bounds its swing by options.w_max:
    # a leg with another take-off or swing bound would be run as if it had the defaults.
    other = ActuatedSLIP(CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], takeoff="axial_force")
    with pytest.raises(InvalidParameterError, match="leg.takeoff"):
        FlatController(other)
    slow = ActuatedSLIP(CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], w_max=1.0)
    with pytest.raises(InvalidParameterError, match="leg.w_max"):
        FlatController(slow)
    assert FlatController(slow, FlatControlOptions(w_max=1.0)).o.w_max == 1.0
    with pytest.raises(InvalidParameterError, match="plant.takeoff"):
        FlatController(LEG).simulate(other, FlightState.apex(1.02, 4.5), 1)


def test_a_reset_stance_qp_forgets_both_solvers():
    # The cvxpy path warm-starts from its last solution: a reset must drop it as it drops
    # Clarabel's scaling, so that a run's plans are its own on either solver.
    ctl = FlatController(
        LEG, FlatControlOptions(qp=replace(FlatControlOptions().qp, solver="cvxpy"))
    )
    ctl.run(FlightState.apex(1.3, 4.0), 1)
    assert ctl.qp._cvx is not None
    ctl.reset()
    assert ctl.qp._cvx is None and ctl.qp._solver is None
