"""The closed-loop API (slipoc.closed_loop): adapters, disturbances, the loop, bad input.

Checked against the controllers' own closed loops (DeadbeatController.run,
LinearizedDeadbeat.run) and against what each disturbance states it does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.closed_loop import (
    ApexPush,
    Deadbeat,
    Decision,
    LinearDeadbeat,
    MeasurementNoise,
    ParameterMismatch,
    TerrainPreview,
    run_closed_loop,
    summary,
)
from slipoc.control import DeadbeatController
from slipoc.control.linearized_deadbeat import LinearizedDeadbeat
from slipoc.ocp.gait import Steps

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0**0.5)
START, TARGET = (1.6, 3.0), (1.7, 3.5)


def _events(run):
    return np.array([[e.t, e.x, e.y, e.dx] for e in run.events])


def test_deadbeat_adapter_reproduces_the_controllers_own_run():
    own = DeadbeatController(LEG, "damped").run(6, *START, target=TARGET)
    cl = run_closed_loop(LEG, Deadbeat(LEG, "damped"), START, TARGET, 6)
    assert cl.ok and own.ok
    assert np.array_equal(_events(cl.run), _events(own.run))  # bit for bit
    assert cl.run.inputs == own.run.inputs
    assert [d.status for d in cl.decisions] == [s.status for s in own.steps]
    assert np.array_equal(cl.errors(), own.errors())
    assert np.all(cl.decision_times() > 0)


def test_linear_deadbeat_adapter_reproduces_the_seed003_baseline():
    own = LinearizedDeadbeat(80.0, 11000.0, 1.0, (1.02, 4.5)).run((1.04, 4.45), 3)
    plant = slipoc.SLIP(80.0, 11000.0, 1.0)
    cl = run_closed_loop(plant, LinearDeadbeat(80.0, 11000.0, 1.0), (1.04, 4.45), (1.02, 4.5), 3)
    assert cl.ok and own.ok
    got = [(e.y, e.dx) for e in cl.run.events]
    want = [(a["y"], a["dx"]) for a in own.apex]
    assert got == pytest.approx(want, abs=1e-12)
    assert [d.inputs for d in cl.decisions] == own.inputs


def test_a_push_changes_the_measured_and_the_true_speed_by_exactly_the_push():
    free = run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 4)
    cl = run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 4, disturbances=[ApexPush({2: 0.3})])
    for i in (0, 1):  # before the push: the same run
        assert cl.observations[i].apex.dx == free.observations[i].apex.dx
    reached = cl.run.events[2]  # the apex the plant reached, before the push
    assert cl.observations[2].apex.dx == reached.dx + 0.3
    assert cl.true_starts[2].dx == reached.dx + 0.3
    assert cl.observations[2].apex.y == reached.y
    # the stride after the push starts from the pushed state: the plant's own stride from it
    u = cl.run.inputs[2]
    s = LEG.stride(
        reached.y,
        reached.dx + 0.3,
        u["touchdown_angle"],
        decompression_stiffness=u["decompression_stiffness"],
    )
    assert cl.run.events[3].dx == pytest.approx(s.apex.dx, abs=1e-12)


def test_noise_is_reproducible_by_seed_and_bounded():
    def run(seed):
        noise = MeasurementNoise(height=0.01, speed=0.05, seed=seed)
        return run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 5, disturbances=[noise])

    a, b, c = run(3), run(3), run(4)
    seen = [(o.apex.y, o.apex.dx) for o in a.observations]
    assert seen == [(o.apex.y, o.apex.dx) for o in b.observations]  # same seed, same run
    assert seen != [(o.apex.y, o.apex.dx) for o in c.observations]
    e = np.array(seen) - np.array([(s.y, s.dx) for s in a.true_starts])
    assert np.all(np.abs(e[:, 0]) <= 0.01) and np.all(np.abs(e[:, 1]) <= 0.05)
    assert np.all(np.abs(e) > 0)
    g = MeasurementNoise(speed=0.05, distribution="normal", seed=1)
    draws = [g.measure(0, a.run.events[0]).dx - a.run.events[0].dx for _ in range(4000)]
    assert np.std(draws) == pytest.approx(0.05, rel=0.05)


def test_a_parameter_mismatch_runs_the_scaled_plant():
    cl = run_closed_loop(
        LEG, Deadbeat(LEG), START, TARGET, 4, disturbances=[ParameterMismatch(k=1.1, b=1.5)]
    )
    plant = slipoc.SLIP(LEG.m, 1.1 * LEG.k, LEG.l0, 1.5 * LEG.b)
    own = DeadbeatController(LEG, "damped").run(4, *START, target=TARGET, plant=plant)
    assert np.array_equal(_events(cl.run), _events(own.run))
    nominal = run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 4)
    assert abs(cl.errors()[-1, 0]) > 5 * abs(nominal.errors()[-1, 0])  # the plan is wrong


def test_terrain_is_known_only_a_preview_distance_ahead():
    # a 10 cm step up at x = 3.5 m, between the second apex (x ~ 2.6 m) and its foot (~ 4 m)
    steps = Steps([(-1.0, 3.5, 0.0), (3.5, 60.0, 0.1)])
    short = run_closed_loop(
        LEG, Deadbeat(LEG), START, TARGET, 6, disturbances=[TerrainPreview(steps, 0.0)]
    )
    far = run_closed_loop(
        LEG, Deadbeat(LEG), START, TARGET, 6, disturbances=[TerrainPreview(steps, 30.0)]
    )
    assert short.ok and far.ok
    # where the plant's foot lands, the ground is the true profile (or a face of the step)
    for cl in (short, far):
        for r, off, u in zip(cl.run.results, cl.run.offsets, cl.run.inputs, strict=True):
            h = 0.1 if r.foot_x + off[1] >= 3.5 else 0.0
            assert u["face_contact"] or u["ground_height"] == pytest.approx(h, abs=1e-9)
    # before the step (apex at x < 3.5 m): a long preview sees it under the coming foot ...
    assert any(o.apex.x < 3.5 and o.ground_height == pytest.approx(0.1) for o in far.observations)
    # ... a zero preview never does, though a foot lands on it
    before = [o for o in short.observations if o.apex.x < 3.5]
    assert before and all(o.ground_height == 0.0 for o in before)
    assert any(u["ground_height"] > 0.05 for u in short.run.inputs[: len(before)])


def test_a_failure_keeps_the_finished_strides_and_decisions():
    class Raises(Deadbeat):
        def decide(self, state, target):
            if state.stride == 3:
                raise RuntimeError("sensor lost")
            return super().decide(state, target)

    cl = run_closed_loop(LEG, Raises(LEG), START, TARGET, 6)
    assert cl.status == "control_failed" and "sensor lost" in cl.run.reason
    assert len(cl.run.results) == 3 and len(cl.decisions) == 3 and len(cl.run.events) == 4
    assert cl.fell and summary(cl)["completed"] == 3

    class Nan(Deadbeat):
        def decide(self, state, target):
            d = super().decide(state, target)
            if state.stride == 1:
                d.inputs["touchdown_angle"] = math.nan
            return d

    cl = run_closed_loop(LEG, Nan(LEG), START, TARGET, 4)
    assert cl.status == "control_failed" and len(cl.run.results) == 1
    assert "touchdown_angle" in cl.run.reason

    # a push that makes the speed negative is refused by the stride: the run stops there
    cl = run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 4, disturbances=[ApexPush({1: -9})])
    assert cl.status == "control_failed" and len(cl.run.results) == 1
    # a fall is a gait status, with the strides before it
    lax = run_closed_loop(LEG, Deadbeat(LEG), START, (0.2, 3.0), 4)
    assert not lax.ok or lax.statuses() != {"ok": 4}


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n": 0}, "n"),
        ({"targets": [(1.6, 3.0)] * 2, "n": 3}, "targets"),
        ({"targets": (1.6, math.nan)}, "targets"),
        ({"start": (1.6,)}, "start"),
        ({"start": (-1.0, 3.0)}, "start height"),
        ({"plant": "leg"}, "plant"),
        ({"controller": object()}, "controller"),
        ({"disturbances": ["push"]}, "disturbances"),
        ({"lookahead": 0}, "lookahead"),
        ({"disturbances": [TerrainPreview(0.0, 1.0), TerrainPreview(0.0, 2.0)]}, "disturbances"),
    ],
)
def test_bad_input_is_a_named_error(kwargs, name):
    args = {"plant": LEG, "controller": Deadbeat(LEG), "start": START, "targets": TARGET, "n": 3}
    args.update(kwargs)
    with pytest.raises(slipoc.InvalidParameterError) as err:
        run_closed_loop(
            args.pop("plant"),
            args.pop("controller"),
            args.pop("start"),
            args.pop("targets"),
            args.pop("n"),
            **args,
        )
    assert err.value.name == name


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: ApexPush({-1: 0.2}), "pushes stride"),
        (lambda: ApexPush({}), "pushes"),
        (lambda: ApexPush({1: math.inf}), "pushes[1]"),
        (lambda: ParameterMismatch(k=0.0), "k factor"),
        (lambda: MeasurementNoise(speed=-0.1), "speed noise"),
        (lambda: MeasurementNoise(seed=-1), "seed"),
        (lambda: MeasurementNoise(distribution="cauchy"), "distribution"),
        (lambda: TerrainPreview(0.0, -1.0), "preview"),
        (lambda: Decision({}, "great"), "Decision.status"),
    ],
)
def test_bad_disturbances_are_named_errors(make, name):
    with pytest.raises(slipoc.InvalidParameterError) as err:
        make()
    assert err.value.name == name
