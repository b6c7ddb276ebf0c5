"""Exact damped-SLIP strides: reference cases, an independent oracle, physics."""

import math

import numpy as np
import pytest
from oracles import cartesian_stride
from scipy.integrate import simpson

import slipoc

EVENTS = ("touchdown", "bottom", "liftoff", "apex")


def _leg(inp):
    return slipoc.SLIP(inp["m"], inp["k"], inp["l0"], inp["b"], inp["g"])


def test_reference_strides_agree(reference_strides):
    assert len(reference_strides) >= 30
    worst = 0.0
    for case in reference_strides:
        inp, ref = case["inputs"], case["exact"]
        s = _leg(inp).stride(inp["y_a"], inp["xdot_a"], inp["theta_td"])
        assert s.status == ref["status"]
        assert s.liftoff_reason == ref["reason"]
        for name in EVENTS:
            ours, theirs = getattr(s, name), ref[name]
            for a, b_ in (("t", "t"), ("x", "x"), ("y", "y"), ("dx", "xdot")):
                worst = max(worst, abs(getattr(ours, a) - theirs[b_]))
                assert getattr(ours, a) == pytest.approx(theirs[b_], abs=1e-8), (
                    case["id"],
                    name,
                    a,
                )
        for name in ("touchdown", "bottom", "liftoff"):
            for a in ("r", "theta", "rdot", "thetadot"):
                assert getattr(s, name).extra[a] == pytest.approx(ref[name][a], abs=1e-8)
        assert s.foot_x == pytest.approx(ref["x_foot"], abs=1e-9)
        assert s.stance_time == pytest.approx(ref["stance_time"], abs=1e-9)
        assert s.energy["E_lo"] == pytest.approx(ref["E_lo"], rel=1e-9)
        assert s.energy["E_lo_body"] == pytest.approx(ref["E_lo_body"], rel=1e-9)
        assert s.energy["E_spring_lo"] == pytest.approx(ref["E_spring_lo"], abs=1e-9)
    assert worst < 1e-8
    # Event times to 1e-10 s against the independent implementation (measured 3e-11).
    for case in reference_strides:
        inp, ref = case["inputs"], case["exact"]
        s = _leg(inp).stride(inp["y_a"], inp["xdot_a"], inp["theta_td"])
        for name in EVENTS:
            assert abs(getattr(s, name).t - ref[name]["t"]) < 1e-10, (case["id"], name)


def test_reference_neutral_angles(reference_strides):
    for case in reference_strides[:12]:
        inp = case["inputs"]
        th = _leg(inp).neutral_angle(inp["y_a"], inp["xdot_a"])
        assert th == pytest.approx(inp["theta_neutral"], abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_agrees_with_independent_cartesian_integration(seed):
    rng = np.random.default_rng(seed)
    k = rng.uniform(300, 2000)
    zeta = rng.uniform(0, 0.4)
    b = 2 * zeta * math.sqrt(k)
    ya, va = rng.uniform(1.15, 1.75), rng.uniform(1, 5)
    leg = slipoc.SLIP(1.0, k, 1.0, b)
    th = leg.neutral_angle(ya, va) + rng.uniform(-0.1, 0.15)
    k_d = k * rng.uniform(0.9, 1.3) if seed % 2 else None
    r_lo = rng.uniform(0.95, 1.0) if seed % 3 == 0 else None
    ground = rng.uniform(-0.1, 0.1) if seed >= 3 else 0.0
    s = leg.stride(
        ya, va, th, decompression_stiffness=k_d, liftoff_length=r_lo, ground_height=ground
    )
    ref = cartesian_stride(1.0, k, 1.0, b, 9.81, ya, va, th, k_d=k_d, r_lo=r_lo, ground=ground)
    assert s.ok, s.reason
    for name in EVENTS:
        for a in ("t", "x", "y", "dx", "dy"):
            assert getattr(getattr(s, name), a) == pytest.approx(ref[name][a], abs=1e-8)
    assert s.foot_x == pytest.approx(ref["foot_x"], abs=1e-12)


def test_lossless_stride_conserves_energy():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0)
    s = leg.stride(1.4, 3.0, 0.3, dense=True)
    assert s.ok
    e0 = s.energy["E_apex0"]
    for name in ("touchdown", "bottom", "liftoff"):
        assert getattr(s, name).E == pytest.approx(e0, rel=1e-9)
    assert s.energy["E_apex"] == pytest.approx(e0, rel=1e-9)
    # Dense output: energy along the stance samples too.
    tr = s.trajectory
    st = tr["phase"] == "stance"
    kin = 0.5 * (tr["dx"][st] ** 2 + tr["dy"][st] ** 2) + 9.81 * tr["y"][st]
    spring = 0.5 * 1500.0 * (1.0 - tr["leg_length"][st]) ** 2
    assert np.max(np.abs(kin + spring - e0)) / e0 < 1e-9


def test_damping_only_dissipates_and_equals_quadrature():
    m, k, b = 1.0, 1200.0, 8.0
    leg = slipoc.SLIP(m, k, 1.0, b)
    s = leg.stride(1.3, 2.5, 0.22)
    assert s.ok
    assert s.bottom.E < s.touchdown.E and s.liftoff.E < s.bottom.E
    # Loss = quadrature of b rdot^2 over the stance, with rdot from the dense output:
    # rdot = (X dx + Y dy) / r with the foot at (foot_x, 0).
    from slipoc.sim.running import Tolerances, stride

    fine = Tolerances(dense_dt=2e-5)
    d = stride(leg.parameters, leg.stride_inputs(0.22), 1.3, 2.5, dense=True, tolerances=fine)
    tr = d.trajectory
    st = tr["phase"] == "stance"
    X, Y = tr["x"][st] - d.foot_x, tr["y"][st]
    rdot = (X * tr["dx"][st] + Y * tr["dy"][st]) / np.hypot(X, Y)
    # Two stance phases share the bottom sample: integrate each separately.
    t = tr["t"][st]
    split = int(np.argmin(np.abs(t - d.bottom.t))) + 1
    loss = simpson(b * rdot[:split] ** 2, x=t[:split]) + simpson(b * rdot[split:] ** 2, x=t[split:])
    assert s.touchdown.E - s.liftoff.E == pytest.approx(loss, rel=1e-8)
    ref = cartesian_stride(m, k, 1.0, b, 9.81, 1.3, 2.5, 0.22)
    assert s.touchdown.E - s.liftoff.E == pytest.approx(ref["dissipated"], rel=1e-9)


def test_decompression_stiffness_injects_the_switch_energy():
    leg = slipoc.SLIP(1.0, 1000.0, 1.0)
    base = leg.stride(1.3, 3.0, 0.25)
    up = leg.stride(1.3, 3.0, 0.25, decompression_stiffness=1200.0)
    jump = 0.5 * (1200.0 - 1000.0) * (1.0 - up.bottom.r) ** 2
    assert up.energy["E_lo"] == pytest.approx(base.energy["E_lo"] + jump, rel=1e-9)
    assert up.apex.y > base.apex.y


def test_symmetric_stance_at_the_neutral_angle():
    leg = slipoc.SLIP(1.0, 1800.0, 1.0)
    th = leg.neutral_angle(1.5, 4.0)
    s = leg.stride(1.5, 4.0, th)
    assert s.liftoff.theta == pytest.approx(-th, abs=1e-9)
    assert s.liftoff.dy == pytest.approx(-s.touchdown.dy, abs=1e-8)
    assert s.apex.y == pytest.approx(1.5, abs=1e-9)
    assert s.apex.dx == pytest.approx(4.0, abs=1e-9)
    assert s.bottom.x == pytest.approx(s.foot_x, abs=1e-9)


def test_events_are_located_precisely():
    leg = slipoc.SLIP(1.0, 900.0, 1.0, 6.0)
    s = leg.stride(1.4, 2.0, 0.2)
    assert abs(s.bottom.rdot) < 1e-10
    assert abs(s.liftoff.leg_force) < 1e-8  # N, with k (l0 - r) ~ 20 N
    # Event *time* precision: a step of 1e-10 s changes the force by ~|dF/dt| 1e-10.
    s2 = leg.stride(1.4, 2.0, 0.2, liftoff_length=0.97)
    assert s2.liftoff_reason == "length" and s2.liftoff.r == pytest.approx(0.97, abs=1e-12)


def test_negative_touchdown_angles_are_strides():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 2.0)
    s = leg.stride(1.5, 4.0, -0.05)
    assert s.ok and s.foot_x < s.touchdown.x
    ref = cartesian_stride(1.0, 1500.0, 1.0, 2.0, 9.81, 1.5, 4.0, -0.05)
    assert s.apex.x == pytest.approx(ref["apex"]["x"], abs=1e-8)


FAILURES = {
    "no_touchdown": (dict(k=800.0, b=18.0), (0.6, 0.1, 0.88)),
    "fell": (dict(k=12.16, b=1.04), (2.18, 3.88, 0.323)),
    "leg_collapsed": (dict(k=10.0, b=0.0), (3.0, 0.1, 0.01)),
    "backward": (dict(k=14.3, b=3.67), (0.996, 0.545, 0.225)),
    "no_liftoff": (dict(k=825.5, b=39.66), (1.645, 0.537, 0.0533)),
    "no_flight": (dict(k=1545.0, b=16.57), (2.658, 3.249, -0.561)),
}


@pytest.mark.parametrize("status", sorted(FAILURES))
def test_every_failure_status_is_reached(status):
    par, (ya, va, th) = FAILURES[status]
    s = slipoc.SLIP(1.0, par["k"], 1.0, par["b"]).stride(ya, va, th)
    assert s.status == status, s.reason
    assert s.reason and s.status in slipoc.STATUSES
    assert s.failure_state is not None


def test_no_touchdown_when_the_leg_would_extend_at_touchdown():
    s = slipoc.SLIP(1.0, 1543.0, 1.0, 51.0).stride(2.84, 4.9, -1.39)
    assert s.status == "no_touchdown" and "rdot" in s.reason


def test_stance_time_limit_gives_no_liftoff():
    s = slipoc.SLIP(1.0, 1000.0, 1.0).stride(1.3, 3.0, 0.25, max_stance_time=0.01)
    assert s.status == "no_liftoff" and "time limit" in s.reason


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(m=-1.0, k=1.0, l0=1.0), "m"),
        (dict(m=1.0, k=0.0, l0=1.0), "k"),
        (dict(m=1.0, k=1.0, l0=float("nan")), "l0"),
        (dict(m=1.0, k=1.0, l0=1.0, b=-0.1), "b"),
        (dict(m=1.0, k=1.0, l0=1.0, g=float("inf")), "g"),
    ],
)
def test_bad_parameters_raise_named_error(kwargs, name):
    with pytest.raises(slipoc.InvalidParameterError, match=rf"^{name} must be") as e:
        slipoc.SLIP(**kwargs)
    assert isinstance(e.value, ValueError) and isinstance(e.value, slipoc.SlipocError)
    assert e.value.name == name


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(apex_height=-1.0, apex_speed=1.0, touchdown_angle=0.1), "apex_height"),
        (dict(apex_height=1.2, apex_speed=float("nan"), touchdown_angle=0.1), "apex_speed"),
        (dict(apex_height=1.2, apex_speed=1.0, touchdown_angle=1.6), "touchdown_angle"),
        (
            dict(apex_height=1.2, apex_speed=1.0, touchdown_angle=0.1, liftoff_length=1.2),
            "liftoff_length",
        ),
        (dict(apex_height=1.2, apex_speed=1.0, touchdown_angle=0.1, method="magic"), "method"),
    ],
)
def test_bad_stride_inputs_raise_named_error(kwargs, name):
    with pytest.raises(slipoc.InvalidParameterError, match=rf"^{name} must be"):
        slipoc.SLIP(1.0, 1000.0, 1.0).stride(**kwargs)


def test_simulate_chains_strides_with_a_control_callback():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0)
    seen = []

    def control(i, apex):
        seen.append((i, apex.y))
        return {"touchdown_angle": leg.neutral_angle(apex.y, apex.dx)}

    run = leg.simulate(4, 1.4, 3.0, control)
    assert run.ok and len(run.events) == 5 and [i for i, _ in seen] == [0, 1, 2, 3]
    for a, b_ in zip(run.events[:-1], run.events[1:], strict=True):
        assert b_.t > a.t and b_.x > a.x
        assert b_.y == pytest.approx(1.4, abs=1e-8)
    # Chained positions equal the sum of the per-stride advances.
    assert run.events[-1].x == pytest.approx(sum(r.apex.x for r in run.results), abs=1e-12)


def test_simulate_stops_at_the_first_failure_and_uses_terrain():
    leg = slipoc.SLIP(1.0, 1500.0, 1.0)
    run = leg.simulate(3, 1.4, 3.0, 0.3, terrain=[0.0, 0.5, 0.0])
    assert run.results[0].foot_y == 0.0
    assert len(run.results) >= 2 and run.results[1].foot_y == 0.5
    with pytest.raises(slipoc.InvalidParameterError, match="terrain"):
        leg.simulate(3, 1.4, 3.0, 0.3, terrain=[0.0])
