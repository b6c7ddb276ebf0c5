"""Exact bipedal-SLIP walking steps: reference cases, physics, statuses."""

import math

import numpy as np
import pytest
from scipy.integrate import simpson

import slipoc
from slipoc.conventions import alpha_from_theta, theta_from_alpha

REF_EVENTS = ("touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next")


def _walker(inp):
    return slipoc.BSLIP(inp["m"], inp["k0"], inp["l_rest"], inp["b0"], inp["g"])


def test_reference_steps_agree(reference_steps):
    assert len(reference_steps) >= 20
    for case in reference_steps:
        inp, ref = case["inputs"], case["exact"]
        th = theta_from_alpha(inp["alpha"])
        assert th == pytest.approx(inp["theta_td"], abs=1e-15)
        s = _walker(inp).step(inp["y_v"], inp["xdot_v"], th, inp["ydot_v"])
        assert s.status == ref["status"], (case["id"], s.reason)
        for name in REF_EVENTS:
            ours, theirs = getattr(s, name), ref[name]
            assert (ours is None) == (theirs is None), (case["id"], name)
            if ours is None:  # e.g. no closest approach to the midpoint within DS
                continue
            for a, b_ in (("t", "t"), ("x", "x"), ("y", "y"), ("dx", "xdot"), ("dy", "ydot")):
                assert getattr(ours, a) == pytest.approx(theirs[b_], abs=1e-8), (case["id"], name)
            assert abs(ours.t - theirs["t"]) < 1e-10  # event times (measured 4e-12)
            assert ours.E == pytest.approx(theirs["E"], rel=1e-9)
            for leg in ("h", "f"):
                if f"l_{leg}" in theirs and f"l_{leg}" in ours.extra:
                    assert ours.extra[f"l_{leg}"] == pytest.approx(theirs[f"l_{leg}"], abs=1e-8)
                    assert ours.extra[f"theta_{leg}"] == pytest.approx(
                        theirs[f"theta_{leg}"], abs=1e-8
                    )
        assert s.x_fore == pytest.approx(ref["x_fore"], abs=1e-8)
        for key in ("E_v", "E_td", "E_lo", "E_lo_after", "E_v_next", "E_min"):
            assert s.energy[key] == pytest.approx(ref[key], rel=1e-9), key
        assert s.energy["E_spring_hind_lo"] == pytest.approx(ref["E_spring_hind_lo"], abs=1e-8)


def test_reference_neutral_angles(reference_steps):
    for case in reference_steps[:8]:
        inp = case["inputs"]
        roots = _walker(inp).neutral_angle(inp["y_v"], inp["xdot_v"], all_roots=True)
        expected = sorted(theta_from_alpha(a) for a in inp["alpha_n_roots"])
        assert roots == pytest.approx(expected, abs=1e-9)
        steepest = _walker(inp).neutral_angle(inp["y_v"], inp["xdot_v"])
        assert alpha_from_theta(steepest) == pytest.approx(inp["alpha_n"], abs=1e-9)


def test_lossless_step_conserves_energy_and_is_symmetric_at_neutral():
    w = slipoc.BSLIP(80.0, 20000.0, 1.0)
    th = w.neutral_angle(0.98, 1.0)
    s = w.step(0.98, 1.0, th)
    assert s.ok
    e0 = s.energy["E_v"]
    for ev in s.events().values():
        assert ev.E == pytest.approx(e0, rel=1e-9)
    assert s.vlo_next.y == pytest.approx(0.98, abs=1e-9)
    assert s.vlo_next.dx == pytest.approx(1.0, abs=1e-9)
    assert s.vlo_next.dy == pytest.approx(0.0, abs=1e-8)
    assert s.midpoint.x == pytest.approx(0.5 * s.x_fore, abs=1e-12)
    # Liftoff mirrors touchdown about the midpoint.
    assert s.liftoff.x - s.midpoint.x == pytest.approx(s.midpoint.x - s.touchdown.x, abs=1e-8)
    assert s.liftoff.dy == pytest.approx(-s.touchdown.dy, abs=1e-8)


def test_damping_loss_equals_quadrature_over_both_legs():
    m, k, b = 80.0, 18000.0, 300.0
    w = slipoc.BSLIP(m, k, 1.0, b)
    from slipoc.sim.running import Tolerances
    from slipoc.sim.walking import step

    s = step(m, k, 1.0, b, 9.81, 0.97, 1.1, 0.3, dense=True, tolerances=Tolerances(dense_dt=2e-5))
    assert s.ok, s.reason
    tr = s.trajectory
    loss = 0.0
    # Integrate each phase's contiguous samples separately: the integrand jumps at
    # touchdown (the fore leg lands with ldot_f != 0) and at the virtual bottom.
    t = tr["t"]
    rate2 = np.zeros_like(t)
    for foot, lcol in ((s.x_hind, "l_h"), (s.x_fore, "l_f")):
        on = np.isfinite(tr[lcol])
        X = tr["x"] - foot
        ld = (X * tr["dx"] + tr["y"] * tr["dy"]) / np.hypot(X, tr["y"])
        rate2 += np.where(on, ld**2, 0.0)
    cuts = [0] + [i for i in range(1, len(t)) if t[i] <= t[i - 1]] + [len(t)]
    for a, c in zip(cuts[:-1], cuts[1:], strict=True):
        loss += simpson(b * rate2[a:c], x=t[a:c])
    assert s.energy["E_v"] - s.energy["E_v_next"] > 0
    # The hind spring's energy at liftoff leaves with the massless leg: not dissipated.
    assert s.energy["E_v"] - s.energy["E_lo"] + s.energy["E_lo_after"] - s.energy[
        "E_v_next"
    ] == pytest.approx(loss, rel=1e-7)
    assert w.xi0 == pytest.approx(b / (2 * math.sqrt(m * k)))


def test_stiffness_update_at_virtual_bottom_changes_energy_as_63_says():
    w = slipoc.BSLIP(80.0, 16500.0, 1.0)
    base = w.step(0.97, 1.1, 0.3)
    kp = 18000.0
    seen = []

    def update(vb):
        seen.append(vb)
        return kp

    up = w.step(0.97, 1.1, 0.3, stiffness_update=update)
    vb = seen[0]
    assert vb.t == pytest.approx(base.virtual_bottom.t, abs=1e-12)
    assert abs(vb.rdot_mid) < 1e-9  # the closest approach to the feet's midpoint
    jump = 0.5 * (kp - 16500.0) * ((1 - vb.l_h) ** 2 + (1 - vb.l_f) ** 2)
    assert up.energy["E_lo"] == pytest.approx(base.energy["E_td"] + jump, rel=1e-9)
    assert up.stiffness_after_bottom == kp
    same = w.step(0.97, 1.1, 0.3, stiffness_update=kp)
    assert same.vlo_next.y == pytest.approx(up.vlo_next.y, abs=1e-14)


def test_double_stance_map_matches_the_step():
    w = slipoc.BSLIP(80.0, 20000.0, 1.0, 100.0)
    s = w.step(0.97, 1.0, 0.3)
    ds = w.double_stance(s.touchdown, (s.x_hind, s.x_fore))
    assert ds.ok
    for a in ("x", "y", "dx", "dy"):
        assert getattr(ds.liftoff, a) == pytest.approx(getattr(s.liftoff, a), abs=1e-9)
    assert ds.liftoff.t == pytest.approx(s.liftoff.t - s.touchdown.t, abs=1e-9)


FAILURES = {
    "airborne": (dict(k=20000.0, b=0.0), (0.98, 1.0, 0.05)),
    "fore_liftoff": (dict(k=20000.0, b=0.0), (0.99, 0.5, 0.25)),
    "no_vlo": (dict(k=1344.9, b=112.59), (0.9955, 2.8703, 0.1272)),
    "fell": (dict(k=2000.0, b=0.0), (0.9, 0.5, 0.3)),
    "backward": (dict(k=2000.0, b=0.0), (0.99, 0.2, 0.8)),
    "leg_collapsed": (dict(k=331.6, b=84.56), (0.3885, 0.0651, 1.0392)),
}


@pytest.mark.parametrize("status", sorted(FAILURES))
def test_every_walking_failure_status_is_reached(status):
    par, args = FAILURES[status]
    s = slipoc.BSLIP(80.0, par["k"], 1.0, par["b"]).step(*args)
    assert s.status == status, s.reason
    assert s.failure_state is not None and s.failure_phase


def test_no_touchdown_when_the_swing_leg_never_reaches_the_ground():
    w = slipoc.BSLIP(80.0, 20000.0, 1.0)
    y_eq = 1.0 - 80.0 * 9.81 / 20000.0  # static equilibrium on a vertical leg
    s = w.step(y_eq, 1e-6, 0.1, max_phase_time=1.0)
    assert s.status == "no_touchdown"


def test_bad_inputs_raise_named_errors():
    with pytest.raises(slipoc.InvalidParameterError, match="^k must be"):
        slipoc.BSLIP(80.0, -1.0, 1.0)
    w = slipoc.BSLIP(80.0, 20000.0, 1.0)
    with pytest.raises(slipoc.InvalidParameterError, match="^vlo_height must be"):
        w.step(1.2, 1.0, 0.3)
    with pytest.raises(slipoc.InvalidParameterError, match="^touchdown_angle must be"):
        w.step(0.98, 1.0, -0.3)
    with pytest.raises(slipoc.InvalidParameterError, match="^stiffness_update must be"):
        w.step(0.98, 1.0, 0.3, stiffness_update=float("nan"))
    with pytest.raises(slipoc.InvalidParameterError, match=r"^feet\[1\] must be"):
        w.double_stance((0.1, 0.95, 1.0, -0.2), (0.0, -0.5))


def test_simulate_chains_steps():
    w = slipoc.BSLIP(80.0, 20000.0, 1.0)
    th = w.neutral_angle(0.98, 1.0)
    run = w.simulate(5, 0.98, 1.0, th)
    assert run.ok and len(run.events) == 6
    for a, b_ in zip(run.events[:-1], run.events[1:], strict=True):
        assert b_.x > a.x and b_.y == pytest.approx(0.98, abs=1e-7)
