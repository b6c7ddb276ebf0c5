"""Plain regression tests of the walking bugs the fuzz suite found (issue 9).

One test per falsifying example of tests/test_fuzz_api.py (BSLIP, the walking
simulator and maps) and tests/test_fuzz_cli.py (a vanishing walker stiffness),
deterministic, so that each bug class stays fixed whatever hypothesis draws.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.models import walking as W
from slipoc.results import STATUSES, EventState
from slipoc.sim import walking as exact
from slipoc.sim.walking import checked_double_stance

METHODS = slipoc.BSLIP.METHODS


def walker(**kw) -> slipoc.BSLIP:
    return slipoc.BSLIP(**{"m": 80.0, "k": 20000.0, "l0": 1.0, **kw})


# -- phase starts: a watched condition that already holds --------------------------------


def test_a_vlo_at_rest_length_rising_is_airborne():
    """Falsifying example: y = l0, dy = 0.0625 > 0. The stance leg's force is 0 at the VLO
    and falls as the mass rises; the + to - watch never saw it and the step was ok."""
    w = walker(k=10000.0)
    for method in METHODS:
        s = w.step(1.0, 1.0, 0.5, 0.0625, method)
        assert s.status == "airborne", (method, s.status, s.reason)
    assert w.step(1.0, 1.0, 0.5, 0.0625).failure_phase == "vlo"


def test_a_vlo_at_rest_length_at_rest_vertically_is_not_airborne():
    """dy = 0 at y = l0: the force is 0 but gravity compresses the leg (dF/dt >= 0)."""
    s = walker().step(1.0, 1.0, 0.3)
    assert not (s.status == "airborne" and s.failure_phase == "vlo"), s.reason


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dx", [-1e-300, -1.0])
def test_a_touchdown_moving_backward_is_backward(method, dx):
    """Falsifying examples: dx = -1e-300 (exact ok with dx < 0 at touchdown) and
    dx = -1 m/s (the UM map ok, lifting off at 11.6 m/s)."""
    s = walker(k=10000.0).double_stance((0.125, 0.5, dx, 0.0), (0.0, 0.875), method)
    assert s.status == "backward", (s.status, s.reason)
    assert s.failure_phase == "double_stance" and s.liftoff is None


@pytest.mark.parametrize("method", METHODS)
def test_a_double_stance_from_rest_is_not_ok(method):
    """Falsifying example: dx = 0 at touchdown; the UM map called it ok although its
    virtual bottom has dx = -0.18 m/s (the exact model: fore_liftoff)."""
    s = walker(k=10000.0).double_stance((0.125, 0.5, 0.0, -0.5), (0.0, 0.875), method)
    assert s.status in ("backward", "fore_liftoff"), (s.status, s.reason)
    if method != "exact":
        assert s.status == "backward" and "virtual bottom" in s.reason


def test_dx_zero_with_a_forward_net_force_is_not_backward_at_touchdown():
    """dx = 0 at touchdown with the mass ahead of the feet's midpoint: the legs push it
    forward (d dx/dt > 0), so the start is not backward (docs/conventions.md)."""
    s = walker().double_stance((0.45, 0.8, 0.0, 0.0), (0.0, 0.6))
    assert not (s.status == "backward" and s.liftoff is None and "touchdown" in s.reason)


@pytest.mark.parametrize("method", ["exact", "um"])
def test_a_leg_that_pulls_at_touchdown_fails_at_once(method):
    """A damped leg at rest length whose length grows pulls (F = -b ldot < 0): the hind
    leg gives no double stance ("airborne"), the fore leg lifts off ("fore_liftoff")."""
    w = walker(b=200.0)
    # Hind leg exactly at rest length, the mass moving away from the hind foot.
    x = 0.3
    y = math.sqrt(1.0 - x * x)
    s = w.double_stance((x, y, 1.0, 0.2), (0.0, 0.5), method)
    assert s.status == "airborne", (s.status, s.reason)
    # Fore leg at rest length (the hind leg shorter), the mass rising away from the fore foot.
    s = w.double_stance((0.2, y, 0.1, 0.5), (0.0, 0.5), method)
    assert s.status == "fore_liftoff", (s.status, s.reason)


def test_start_failure_allows_the_round_off_of_a_stretched_leg():
    """A leg up to 1e-9 l0 longer than l0 (round-off of a stretched landing) that is being
    compressed is no failure; one beyond that slack pulls."""
    model = W.WalkingParams(80.0, 20000.0, 1.0, 0.0, 9.81, collapse_length=0.0)
    p = W.phase_vector(model, W.ContactInputs(0.0, 0.6, 1.0, 1.0))
    y = math.sqrt(1.0 - 0.3**2)
    # The hind leg at rest length (+ round-off) and shortening: the mass moves down.
    s_ok = [0.3, y * (1 + 1e-12), 1.0, -0.5]
    assert W.start_failure(s_ok, p, W.DS_START) is None
    # Beyond the slack the leg pulls, whatever its rate.
    s_pull = [0.3, y * (1 + 1e-6), 1.0, -0.5]
    assert W.start_failure(s_pull, p, W.DS_START)[0] == "airborne"


# -- the invariant check of the double-stance map ---------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_an_ok_double_stance_passes_its_invariant_check(method):
    """The double-stance map's ok results go through checked_double_stance (they were
    not checked at all; StepResult.violations asks for VLOs the map does not have)."""
    w = walker()
    step = w.step(0.98, 1.0, 0.2305)
    assert step.ok
    td = step.touchdown
    s = w.double_stance(td, (0.0, step.x_fore), method)
    assert s.ok, (s.status, s.reason)
    assert s.liftoff.t > 0.0 and all(e.dx > 0.0 for e in s.events().values())


def test_checked_double_stance_catches_a_broken_ok():
    s = walker().double_stance((0.1, 0.95, 1.0, -0.1), (0.0, 0.4))
    assert s.ok, s.reason
    liftoff = s.liftoff
    s.liftoff = EventState(liftoff.t, liftoff.x, liftoff.y, -0.5, liftoff.dy, liftoff.extra)
    assert checked_double_stance(s, 1.0).status == "invalid_result"
    s.status, s.liftoff = "ok", liftoff
    s.energy["E_lo"] = math.nan
    out = checked_double_stance(s, 1.0)
    assert out.status == "invalid_result" and "E_lo" in out.reason


# -- argument checks ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"vlo_speed": math.nan},
        {"vlo_speed": -1.0},
        {"vlo_speed": 1e10},  # outside the numerical domain
        {"vlo_height": 1.5},
        {"vlo_height": "0.98"},
        {"vlo_vertical_speed": math.inf},
        {"method": "Exact"},
        {"method": None},
    ],
)
def test_simulate_refuses_bad_arguments_before_running(kwargs):
    """Falsifying example: vlo_speed = nan gave a control_failed run, not a refusal."""
    args = {"vlo_height": 0.98, "vlo_speed": 1.0, "vlo_vertical_speed": 0.0, "method": "exact"}
    args.update(kwargs)
    with pytest.raises(slipoc.InvalidParameterError):
        walker().simulate(
            2,
            args["vlo_height"],
            args["vlo_speed"],
            0.23,
            vlo_vertical_speed=args["vlo_vertical_speed"],
            method=args["method"],
        )


def test_simulate_takes_a_0d_array_as_a_number():
    """Falsifying example: control = np.array(0.219) raised TypeError (len of 0-d)."""
    run = walker().simulate(1, 0.9, 1.44, np.array(0.219), method="um")
    assert run.status in STATUSES and len(run.results) == 1


@pytest.mark.parametrize("n_scan", [0, -1, 1, "8", 8.0, True, None])
def test_neutral_angle_refuses_a_bad_n_scan(n_scan):
    with pytest.raises(slipoc.InvalidParameterError):
        walker().neutral_angle(0.98, 1.0, n_scan=n_scan)


@pytest.mark.parametrize("theta_max", [math.nan, math.inf, 0.0, -0.1, math.pi / 2, "1.2"])
def test_neutral_angle_refuses_a_bad_theta_max(theta_max):
    with pytest.raises(slipoc.InvalidParameterError):
        walker().neutral_angle(0.98, 1.0, theta_max=theta_max)


def test_neutral_angle_takes_numpy_integers_and_an_empty_scan_range():
    w = walker()
    assert w.neutral_angle(0.98, 1.0, n_scan=np.int64(24)) == pytest.approx(0.2305, abs=1e-3)
    # theta_max below acos(y / l0): nothing to scan.
    assert w.neutral_angle(0.98, 1.0, theta_max=0.1, all_roots=True) == []
    assert math.isnan(w.neutral_angle(0.98, 1.0, theta_max=0.1))


@pytest.mark.parametrize(
    "args",
    [(math.nan, 1.0), (0.98, "1"), (None, 1.0), (0.98, 1.0, math.inf), (0.98, 1e10)],
)
def test_vlo_energy_refuses_bad_states(args):
    with pytest.raises(slipoc.InvalidParameterError):
        walker().vlo_energy(*args)


def test_vlo_energy_is_the_definition():
    w = walker()
    e = 0.5 * 80 * (1.1**2 + 0.2**2) + 0.5 * 20000 * (1 - 0.97) ** 2 + 80 * 9.81 * 0.97
    assert w.vlo_energy(0.97, 1.1, 0.2) == pytest.approx(e, rel=1e-14)


@pytest.mark.parametrize("answer", ["1e4", None, [20000.0], math.nan, -1.0, 0.0])
def test_an_unusable_stiffness_update_ends_the_step_no_liftoff(answer):
    """A callable's answer "1e4" raised TypeError in math.isfinite."""
    s = walker().step(0.97, 1.0, 0.27, stiffness_update=lambda state: answer)
    assert s.virtual_bottom is not None
    assert s.status == "no_liftoff" and "stiffness update" in s.reason


# -- the neutral angle is a root, not a jump ----------------------------------------------


def test_the_walking_neutral_angle_skips_a_jump_of_the_residual():
    """Falsifying example: k = 18308, y = 0.98046875, v = 0.75. The midpoint's dy jumps
    from +0.21 to -0.22 m/s near theta = 0.3972 and has no root; it was reported."""
    w = walker(k=18308.0)
    assert w.neutral_angle(0.98046875, 0.75, all_roots=True) == []


def test_a_root_next_to_failing_steps_is_kept():
    """Shahbazi 2017 reference case 539: the second root (theta = 0.6116) lies in a scan cell
    whose right end is an airborne step; it is a root (ok, |dy| ~ 1e-10)."""
    w = slipoc.BSLIP(80.0, 10666.38353850299, 1.0)
    roots = w.neutral_angle(0.9964093166565908, 0.913624605948957, all_roots=True)
    assert roots == pytest.approx([0.3090691675739712, 0.611580294024339], abs=1e-9)


# -- parameter combinations whose derived quantities leave the float range ---------------


def test_time_scale_survives_an_underflowing_spring_rate():
    """k = 5e-324: sqrt(2 k / m) = 0 and 20 pi / omega raised ZeroDivisionError."""
    assert exact.time_scale(80.0, 5e-324, 1.0, 9.81) == pytest.approx(math.sqrt(9.81))
    assert exact.time_scale(80.0, 20000.0, 1.0, 9.81) == math.sqrt(2 * 20000.0 / 80.0)
    assert exact.time_scale(1e300, 5e-324, 1e300, 5e-324) is None
    assert exact.time_scale(1e-300, 1e300, 1.0, 9.81) is None  # omega = inf


def test_a_step_without_a_time_scale_is_integration_failed():
    s = exact.step(1e300, 5e-324, 1e300, 0.0, 5e-324, 0.97e300, 1.0, 0.25)
    assert s.status == "integration_failed" and "float range" in s.reason
    s = exact.double_stance_map(
        1e300, 5e-324, 1e300, 0.0, 5e-324, (0.1, 0.97, 1.0, -0.1), (0.0, 0.45)
    )
    assert s.status == "integration_failed" and "float range" in s.reason


def _walker_or_refusal(**kw):
    try:
        return walker(**kw)
    except slipoc.InvalidParameterError:  # the numerical domain (docs/conventions.md)
        return None


@pytest.mark.parametrize("method", METHODS)
def test_a_vanishing_stiffness_is_a_status_or_a_refusal(method):
    """BSLIP(k=5e-324).step raised ZeroDivisionError; now a documented status (or the
    constructor refuses k outside the numerical domain)."""
    w = _walker_or_refusal(k=5e-324)
    if w is None:
        return
    s = w.step(0.97, 1.0, 0.25, method=method)
    assert s.status in STATUSES and s.status != "invalid_result", s.reason


@pytest.mark.parametrize("method", METHODS)
def test_an_underflowing_m_times_k_is_a_status_or_a_refusal(method):
    """m k = 1e-400 underflows to 0: sqrt(m k) divided by zero in the damping checks."""
    assert W.damping_ratio(0.0, 1e-200, 1e-200) == 0.0
    assert W.damping_ratio(1.0, 1e-200, 1e-200) == pytest.approx(5e199)
    w = _walker_or_refusal(m=1e-200, k=1e-200)
    if w is None:
        return
    assert w.xi0 == 0.0
    s = w.step(0.97, 1.0, 0.25, method=method)
    assert s.status in STATUSES and s.status != "invalid_result", s.reason


def test_energies_overflow_to_inf_not_to_an_exception():
    """l0 = 1e300: (l0 - y) ** 2 raised OverflowError (a Python float's power)."""
    assert W.vlo_energy(0.97e300, 1.0, 0.0, 80.0, 20000.0, 1e300, 9.81) == math.inf
    assert W.min_vlo_energy(0.25, 80.0, 20000.0, 1e300, 9.81) == math.inf
    w = _walker_or_refusal(l0=1e300)
    if w is None:
        return
    for method in METHODS:
        s = w.step(0.97e300, 1.0, 0.25, method=method)
        assert s.status in STATUSES and s.status != "invalid_result", s.reason


def test_every_map_step_result_is_checked():
    """maps.walking.step_result (BSLIP.step and the walking controllers' predict_step)
    turns an ok that holds a NaN into invalid_result itself, not only in BSLIP.step."""
    from slipoc.maps import walking as MW

    p = [80.0, 20000.0, 1.0, 0.0, 9.81]
    out = MW.return_map_function("um")(
        vlo=[0.98, 1.0, 0.0], params=[*p, 0.05], inputs=[0.2305, 2e4]
    )
    out = dict(out)
    assert MW.step_result("um", out, (0.98, 1.0, 0.0), 0.2305, p, 2e4).ok
    out["E_v_next"] = math.nan
    s = MW.step_result("um", out, (0.98, 1.0, 0.0), 0.2305, p, 2e4)
    assert s.status == "invalid_result" and "E_v_next" in s.reason


@pytest.mark.parametrize("method", METHODS)
def test_a_touchdown_past_the_fore_foot_is_no_vlo(method):
    """x > x_fore at touchdown: the mass has passed over the fore foot (the - to + watch
    of x - x_fore starts past zero); the double stance was integrated to an ok liftoff."""
    s = walker().double_stance((0.35, 0.9, 1.0, -0.1), (0.0, 0.3), method)
    assert s.status == "no_vlo", (s.status, s.reason)


@pytest.mark.parametrize("method", ["um", "pb"])
def test_a_map_touchdown_that_is_nan_is_not_airborne(method):
    """k = 1e-9 N/m (in the numerical domain): the maps' single stance gives a NaN
    touchdown, and the NaN comparisons of the "hind leg loaded" flag read as airborne
    (the exact model: leg_collapsed). A NaN touchdown is no_touchdown."""
    s = walker(k=1e-9).step(0.97, 1e-9, 0.25, method=method)
    assert s.status == "no_touchdown" and "finite" in s.reason, (s.status, s.reason)


def test_a_map_touchdown_is_at_its_defined_height_and_the_fore_leg_not_stretched():
    """Found by the fuzz suite: the UM map's single-stance root met y = l0 cos(theta)
    (Shahbazi 2017 (56)) to 6e-9 m only, and the fore leg landed 6.4e-9 longer than l0."""
    import math

    w = slipoc.BSLIP(m=80, k=23408, l0=1, b=0, g=9.81)
    th = 0.32421875
    for method in ("um", "pb"):
        s = w.step(0.98046875, 0.5, th, method=method)
        assert s.ok, s.reason
        assert s.touchdown.y == pytest.approx(math.cos(th), rel=1e-12)
        assert math.hypot(s.touchdown.x - s.x_fore, s.touchdown.y) <= 1.0 + 1e-12
