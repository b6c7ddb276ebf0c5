"""The walking SLIP on the one closed-loop API (Shahbazi 2017 s.6 controllers).

run_closed_loop(BSLIP, WalkingPolicy(...)) must walk exactly as the controllers'
own loop (slipoc.control.walking.walk, checked against the paper's figures in
tests/test_walking_control.py), and the disturbances must act on a walker as
they do on a runner; on a terrain it must walk as BSLIP.simulate(terrain=h).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import slipoc
from slipoc.closed_loop import (
    ApexPush,
    Decision,
    MeasurementNoise,
    ParameterMismatch,
    TerrainPreview,
    WalkingPolicy,
    run_closed_loop,
)
from slipoc.control.walking import EnergyRegulator, TouchdownPolicy, walk
from slipoc.errors import InvalidParameterError
from slipoc.ocp.gait.terrain import Steps

M, K, L0 = 80.0, 16500.0, 1.0  # Shahbazi 2017 s.6


def damped(xi0: float) -> slipoc.BSLIP:
    return slipoc.BSLIP(M, K, L0, b=2 * xi0 * math.sqrt(M * K))


def speed_on_level(w: slipoc.BSLIP, energy: float, y: float) -> float:
    """The VLO speed [m/s] at height ``y`` on the energy level ``energy`` [J]."""
    return brentq(lambda v: w.vlo_energy(y, v) - energy, 0.05, 5.0, xtol=1e-14)


def vlo_array(events) -> np.ndarray:
    return np.array([[e.t, e.x, e.y, e.dx, e.dy] for e in events])


@pytest.mark.parametrize("regulated", [False, True])
def test_the_closed_loop_walks_as_the_controllers_own_loop(regulated):
    w = damped(0.05)
    y = 0.96
    v = speed_on_level(w, 806.0, y)
    e0 = w.vlo_energy(y, v)
    n = 6
    reg = EnergyRegulator(w, e0) if regulated else None
    own = walk(w, n, y, v, policy=TouchdownPolicy(w), regulator=reg)
    ctl = WalkingPolicy(w, target_energy=e0 if regulated else None)
    cl = run_closed_loop(w, ctl, (y, v), (y, v, 0.0), n)
    assert cl.status == own.status == "ok"
    assert len(cl.run.events) == len(own.run.events)
    np.testing.assert_allclose(vlo_array(cl.run.events), vlo_array(own.run.events), rtol=0, atol=0)
    assert [u["touchdown_angle"] for u in cl.run.inputs] == own.touchdown_angles
    if regulated:
        ks = [d.stiffness for d in ctl.stiffness_decisions]
        assert ks == [d.stiffness for d in own.stiffness] and len(ks) == n
        assert all(u["stiffness_after_bottom"] == k for u, k in zip(cl.run.inputs, ks, strict=True))


def test_a_carried_over_stiffness_walks_as_the_controllers_own_loop():
    """stiffness_reset=False: each step starts at the stiffness (63) set in the step before,
    as walk(stiffness_reset=False) and BSLIP.simulate do (Shahbazi 2017 Fig. 10's option)."""
    w = damped(0.1)
    y = 0.96
    v = speed_on_level(w, 806.0, y)
    e0 = w.vlo_energy(y, v)
    n = 6
    own = walk(
        w, n, y, v, policy=TouchdownPolicy(w), regulator=EnergyRegulator(w, e0),
        stiffness_reset=False,
    )  # fmt: skip
    ctl = WalkingPolicy(w, target_energy=e0)
    cl = run_closed_loop(w, ctl, (y, v), (y, v, 0.0), n, stiffness_reset=False)
    assert cl.status == own.status
    np.testing.assert_allclose(vlo_array(cl.run.events), vlo_array(own.run.events), rtol=0, atol=0)
    started = [u["stiffness"] for u in cl.run.inputs]
    assert started == [u["stiffness"] for u in own.run.inputs]
    # The stiffness really is carried: every step after the first starts where the one
    # before it ended, and that is not the nominal k (else this test would not test it).
    after = [u["stiffness_after_bottom"] for u in cl.run.inputs]
    assert started[1:] == after[:-1] and started[0] == w.k and any(k != w.k for k in started)
    reset = run_closed_loop(w, WalkingPolicy(w, target_energy=e0), (y, v), (y, v, 0.0), n)
    assert [u["stiffness"] for u in reset.run.inputs] == [w.k] * len(reset.run.inputs)
    assert not np.array_equal(vlo_array(reset.run.events), vlo_array(cl.run.events))


def test_the_regulated_walker_holds_its_energy_and_the_free_one_loses_it():
    """(63) puts back what the damper takes (Shahbazi 2017 Fig. 10): VLO energies within 2.5 %."""
    w = damped(0.1)
    y = 0.96
    v = speed_on_level(w, 806.0, y)
    e0 = w.vlo_energy(y, v)
    n = 8
    reg = run_closed_loop(w, WalkingPolicy(w, target_energy=e0), (y, v), (y, v), n)
    assert reg.status == "ok" and reg.run.n_completed == n
    energies = np.array([w.vlo_energy(e.y, e.dx, e.dy) for e in reg.run.events])
    assert np.max(np.abs(energies - e0)) / e0 < 0.025
    free = run_closed_loop(w, WalkingPolicy(w), (y, v), (y, v), n)
    if free.run.ok:
        last = free.run.events[-1]
        assert abs(w.vlo_energy(last.y, last.dx, last.dy) - e0) / e0 > 0.025


@pytest.mark.parametrize("dv", [0.05, -0.05])
def test_a_push_moves_the_true_vlo_and_the_walk_returns_to_the_unpushed_one(dv):
    """Shahbazi 2017's controllers stabilise the gait (they do not track the speed exactly:
    the regulated walker's energy drifts within (63)'s tolerance), so a pushed walk must
    come back to the walk without the push."""
    w = damped(0.05)
    y = 0.96
    v = speed_on_level(w, 806.0, y)
    e0 = w.vlo_energy(y, v)
    n = 12

    def run(disturbances):
        ctl = WalkingPolicy(w, target_energy=e0)
        return run_closed_loop(w, ctl, (y, v), (y, v), n, disturbances=disturbances)

    calm, pushed = run([]), run([ApexPush({3: dv})])
    assert calm.status == pushed.status == "ok"
    ev, starts = pushed.run.events, pushed.true_starts
    assert starts[3].dx == pytest.approx(ev[3].dx + dv, abs=1e-15)
    assert all(starts[i].dx == ev[i].dx for i in range(n) if i != 3)
    gap = np.abs(pushed.errors()[:, 1] - calm.errors()[:, 1])
    assert gap[3] > 0.5 * abs(dv)  # the push shows in the next VLO
    assert gap[-1] < 0.3 * abs(dv)  # and has decayed twelve steps on


def test_noise_and_mismatch_reach_a_walker():
    w = damped(0.05)
    y = 0.96
    v = speed_on_level(w, 806.0, y)
    noisy = run_closed_loop(
        w,
        WalkingPolicy(w),
        (y, v),
        (y, v),
        3,
        disturbances=[MeasurementNoise(height=0.002, speed=0.01, seed=1)],
    )
    assert any(o.apex.y != e.y for o, e in zip(noisy.observations, noisy.run.events, strict=False))
    stiff = ParameterMismatch(k=1.05).plant(w)
    assert isinstance(stiff, slipoc.BSLIP) and stiff.k == pytest.approx(1.05 * w.k)


class _Fixed:
    """A constant-angle walker controller: the uncontrolled walker of Shahbazi 2017 Fig. 9."""

    name = "fixed"

    def __init__(self, inputs):
        self.inputs = inputs

    def reset(self):
        return None

    def decide(self, state, target):
        return Decision(dict(self.inputs), "ok")


def test_a_constant_angle_controller_equals_bslip_simulate():
    w = damped(0.0)
    y = 0.98
    v = speed_on_level(w, 806.0, y)
    th = w.neutral_angle(y, v)
    cl = run_closed_loop(w, _Fixed({"touchdown_angle": th}), (y, v), (y, v), 3)
    own = walk(w, 3, y, v, touchdown_angle=th)
    np.testing.assert_array_equal(vlo_array(cl.run.events), vlo_array(own.run.events))


def test_the_walker_on_a_terrain_walks_as_bslip_simulate_with_it():
    # A 2 cm step down at x = 1.3 m, between the fifth VLO (x ~ 1.13 m) and its fore foot.
    w = damped(0.0)
    y = 0.98
    v = speed_on_level(w, 806.0, y)
    th = w.neutral_angle(y, v)
    steps = Steps([(-1.0, 1.3, 0.0), (1.3, 60.0, -0.02)])
    tp = TerrainPreview(steps, 0.5)
    cl = run_closed_loop(w, _Fixed({"touchdown_angle": th}), (y, v), (y, v), 6, disturbances=[tp])
    own = w.simulate(6, y, v, th, terrain=tp.height)
    assert cl.status == own.status == "ok"
    np.testing.assert_array_equal(vlo_array(cl.run.events), vlo_array(own.events))
    for mine, theirs in zip(cl.run.inputs, own.inputs, strict=True):
        assert mine["ground_height"] == theirs["ground_height"]
        assert mine["stance_ground_height"] == theirs["stance_ground_height"]
    # the fifth step lands on the lower ground, and the sixth stands on it
    lands = [u["ground_height"] for u in cl.run.inputs]
    assert lands[4] == pytest.approx(-0.02, abs=1e-12) and max(map(abs, lands[:4])) < 1e-12
    assert cl.run.inputs[5]["stance_ground_height"] == pytest.approx(-0.02, abs=1e-12)
    # the step lies within the preview of the fifth VLO only (0.5 m ahead: x <= 1.63 m)
    seen = [o.ground_height for o in cl.observations]
    assert seen[:4] == [0.0] * 4 and seen[4] == pytest.approx(-0.02)
    assert cl.observations[4].terrain(2.0) == pytest.approx(-0.02)
    blind = run_closed_loop(
        w, _Fixed({"touchdown_angle": th}), (y, v), (y, v), 6,
        disturbances=[TerrainPreview(steps, 0.0)],
    )  # fmt: skip
    assert [o.ground_height for o in blind.observations][4] == 0.0
    np.testing.assert_array_equal(vlo_array(blind.run.events), vlo_array(own.events))


def test_a_walker_that_never_meets_the_terrain_ends_no_touchdown():
    w = damped(0.0)
    y = 0.98
    v = speed_on_level(w, 806.0, y)
    pit = TerrainPreview(Steps([(-1.0, 0.1, 0.0), (0.1, 60.0, -5.0)]), 1.0)
    cl = run_closed_loop(w, _Fixed({"touchdown_angle": 0.3}), (y, v), (y, v), 3, disturbances=[pit])
    own = w.simulate(3, y, v, 0.3, terrain=pit.height)
    assert cl.status == own.status == "no_touchdown"
    assert cl.run.reason == own.reason


def test_walking_inputs_and_arguments_are_checked():
    w = damped(0.05)
    y, v = 0.96, 1.2
    bad = run_closed_loop(
        w, _Fixed({"touchdown_angle": 0.3, "decompression_stiffness": 1e4}), (y, v), (y, v), 2
    )
    assert bad.status == "control_failed" and "touchdown_angle" in bad.run.reason
    with pytest.raises(InvalidParameterError, match="targets"):
        run_closed_loop(w, WalkingPolicy(w), (y, v), [(y, v, 0.0, 1.0)], 2)
    with pytest.raises(InvalidParameterError, match="start"):
        run_closed_loop(w, WalkingPolicy(w), (y, v, 0.0, 1.0), (y, v), 2)
    with pytest.raises(InvalidParameterError, match="BSLIP"):
        WalkingPolicy(slipoc.SLIP(1.0, 1000.0, 1.0))
    with pytest.raises(InvalidParameterError, match="stiffness_reset"):
        run_closed_loop(w, WalkingPolicy(w), (y, v), (y, v), 2, stiffness_reset="no")
    runner = slipoc.SLIP(80.0, 20000.0, 1.0)
    with pytest.raises(InvalidParameterError, match="stiffness_reset"):
        run_closed_loop(runner, _Fixed({"touchdown_angle": 0.3}), (1.0, 3.0), (1.0, 3.0), 2,
                        stiffness_reset=False)  # fmt: skip
    with pytest.raises(InvalidParameterError, match="regulator_options"):
        from slipoc.control.walking import EnergyRegulatorOptions

        WalkingPolicy(w, regulator_options=EnergyRegulatorOptions())
