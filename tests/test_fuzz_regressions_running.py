"""Deterministic regressions of what the fuzz suite found in the running SLIP (issue 9).

One plain test per falsifying example of tests/test_fuzz_api.py that was fixed, so a
regression fails here whatever hypothesis draws: the numerical domain of the inputs,
the argument checks of ``simulate``, ``neutral_angle`` and ``periodic_gait``, ``replace``,
the one definition of "backward" at touchdown, liftoff at the bottom, the energy helper,
user callables in a control, and the bounded dense sampling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.sim.engine import MAX_DENSE_SAMPLES, DenseSampler, DenseSamplingError, Tolerances

LEG = dict(m=1.0, k=1000.0, l0=1.0, b=1.0)


def leg(**kw):
    return slipoc.SLIP(**{**LEG, **kw})


# -- the numerical domain (docs/conventions.md) ------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"apex_height": 2**63},  # was ok-with-zero-stance-time -> invalid_result
        {"apex_speed": 1e300},  # was OverflowError in mechanical_energy
        {"apex_speed": 1.0000001e9},
        {"ground_height": -2e10},  # a 67000 s fall
        {"max_stance_time": 1e300},
        {"decompression_stiffness": 1e300},
        {"decompression_stiffness": 1e-300},
    ],
)
def test_stride_inputs_outside_the_numerical_domain_are_refused(kwargs):
    args = {"apex_height": 1.3, "apex_speed": 3.0, "touchdown_angle": 0.2, **kwargs}
    for method in ("exact", "damped"):
        with pytest.raises(slipoc.InvalidParameterError, match=next(iter(kwargs))):
            leg().stride(method=method, **args)


def test_the_edge_of_the_numerical_domain_is_accepted():
    s = leg().stride(1.3, 1e9, 0.2)
    assert s.status in slipoc.STATUSES and s.status != "invalid_result", s.reason
    s = leg().stride(1e9, 3.0, 0.2)
    assert s.status in slipoc.STATUSES and s.status != "invalid_result", s.reason


@pytest.mark.parametrize(
    "kwargs",
    [
        {"l0": 1e300},
        {"m": 1.7976931348623157e308},
        {"m": 5e-324, "k": 1e-300},  # m k underflows: ZeroDivisionError in damping_ratio
        {"k": 5e-324},
        {"g": 1e-10},
    ],
)
@pytest.mark.parametrize("cls", [slipoc.SLIP, slipoc.BSLIP])
def test_parameters_outside_the_numerical_domain_are_refused(cls, kwargs):
    with pytest.raises(slipoc.InvalidParameterError, match=next(iter(kwargs))):
        cls(**{**LEG, **kwargs})


def test_the_damping_is_still_bounded_by_its_ratio_not_the_domain():
    with pytest.raises(slipoc.InvalidParameterError, match="damping ratio"):
        leg(b=1e12).stride(1.3, 3.0, 0.25)


# -- replace --------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [slipoc.SLIP, slipoc.BSLIP])
def test_replace_gives_what_the_constructor_gives(cls):
    old = cls(**LEG)
    new = old.replace(l0=0.04)  # was: the old collapse length 0.05 > l0 kept
    ref = cls(**{**LEG, "l0": 0.04})
    assert new.collapse_length == ref.collapse_length == pytest.approx(0.002)
    assert (new.m, new.k, new.l0, new.b, new.g) == (ref.m, ref.k, ref.l0, ref.b, ref.g)
    assert old.l0 == 1.0 and old.collapse_length == 0.05  # a copy
    explicit = cls(**LEG, collapse_length=0.1)
    assert explicit.replace(k=2000.0).collapse_length == 0.1
    with pytest.raises(slipoc.InvalidParameterError, match="collapse_length"):
        explicit.replace(l0=0.05)
    with pytest.raises(slipoc.InvalidParameterError, match="l0"):
        old.replace(l0=1e300)
    with pytest.raises(slipoc.InvalidParameterError, match="collapse_length"):
        old.replace(collapse_length=0.1)  # not one of m, k, l0, b, g


# -- simulate: everything but the control is checked before running --------------------


@pytest.mark.parametrize(
    "args, kwargs, name",
    [
        ((1, 1.5, 1.0, 0.0), {"method": None}, "method"),  # was control_failed
        ((2, 1.3, 3.0, 0.2), {"terrain": "abc"}, "terrain"),
        ((2, 1.3, 3.0, 0.2), {"terrain": 5}, "terrain"),
        ((2, 1.3, 3.0, 0.2), {"terrain": [None] * 4}, "terrain"),  # was TypeError
        ((2, 1.3, 3.0, 0.2), {"terrain": np.zeros((2, 2))}, "terrain"),
        ((3, 1.3, 3.0, 0.2), {"terrain": [0.0, 0.1]}, "terrain"),
        ((2, 1.3, 3.0, 0.2), {"terrain": [0.0, math.nan]}, "terrain"),
        ((2, 1.3, 3.0, 0.2), {"terrain": [0.0, -2e10]}, "terrain"),
        ((2, None, 3.0, 0.2), {}, "apex_height"),  # was TypeError
        ((2, 1.3, 1e300, 0.2), {}, "apex_speed"),
        ((0, 1.3, 3.0, 0.2), {}, "n_strides"),
        ((2.0, 1.3, 3.0, 0.2), {}, "n_strides"),
        ((True, 1.3, 3.0, 0.2), {}, "n_strides"),
    ],
)
def test_simulate_refuses_bad_arguments_before_running(args, kwargs, name):
    with pytest.raises(slipoc.InvalidParameterError, match=name):
        leg().simulate(*args, **kwargs)


def test_simulate_takes_numpy_integers_and_a_0d_array_control():
    # np.int64 skipped the terrain and control checks; np.array(0.2) raised TypeError.
    run = leg().simulate(np.int64(2), 1.3, 3.0, np.array(0.2), terrain=np.zeros(2))
    assert len(run.results) == 2 and [u["touchdown_angle"] for u in run.inputs] == [0.2, 0.2]
    ref = leg().simulate(2, 1.3, 3.0, 0.2)
    assert run.status == ref.status and run.events[-1] == ref.events[-1]


def test_a_control_failing_at_stride_19_keeps_the_18_finished_strides():
    model = slipoc.SLIP(m=1, k=1000, l0=1)
    th = model.neutral_angle(1.3, 3.0)

    def control(i, apex):
        if i == 18:
            return "0.2"
        return th

    run = model.simulate(25, 1.3, 3.0, control)
    assert run.status == "control_failed" and run.error is not None
    assert len(run.results) == 18 and all(r.ok for r in run.results)


# -- neutral_angle and periodic_gait ------------------------------------------------------


@pytest.mark.parametrize("n_scan", [0, -1, 1, "8", 8.0, None, True])
def test_neutral_angle_refuses_a_bad_n_scan(n_scan):
    with pytest.raises(slipoc.InvalidParameterError, match="n_scan"):
        leg().neutral_angle(1.3, 3.0, n_scan=n_scan)


def test_neutral_angle_takes_a_numpy_n_scan():
    a = leg().neutral_angle(1.3, 3.0, n_scan=np.int64(8))
    assert a == leg().neutral_angle(1.3, 3.0, n_scan=8) and 0 < a < math.pi / 2


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"solve_for": "touchdown_angle"}, "solve_for"),
        ({"solve_for": ()}, "solve_for"),
        ({"solve_for": ("foo",)}, "solve_for"),
        ({"solve_for": 5}, "solve_for"),
        ({"solve_for": ("touchdown_angle", "touchdown_angle")}, "solve_for"),
        ({"tol": 0.0}, "tol"),
        ({"tol": math.nan}, "tol"),
        ({"tol": "1e-10"}, "tol"),
        ({"max_iter": None}, "max_iter"),  # was TypeError
        ({"max_iter": -1}, "max_iter"),
        ({"max_iter": 2.5}, "max_iter"),
        ({"touchdown_angle": 2.0}, "touchdown_angle"),
        ({"decompression_stiffness": -5.0}, "decompression_stiffness"),
    ],
)
def test_periodic_gait_refuses_bad_arguments(kwargs, name):
    with pytest.raises(slipoc.InvalidParameterError, match=name):
        leg().periodic_gait(1.3, 3.0, "damped", **kwargs)


def test_periodic_gait_with_no_iterations_reports_where_it_started():
    g = leg().periodic_gait(1.3, 3.0, "damped", max_iter=0)
    assert g.status in ("ok", "not_converged", "failed") and g.iterations == 0
    g = leg().periodic_gait(1.3, 3.0, "damped", solve_for=["decompression_stiffness"])
    assert g.status in ("ok", "not_converged", "failed")


# -- the one definition of "backward", and liftoff at the bottom ----------------------------


def test_a_stride_from_standstill_with_the_foot_behind_is_never_invalid():
    model = slipoc.SLIP(m=1, k=250, l0=1)
    for ya in np.linspace(1.2, 1.7, 11):
        for th in np.linspace(-0.3, 0.3, 13):
            s = model.stride(float(ya), 0.0, float(th))
            assert s.status != "invalid_result", (ya, th, s.reason)
            if s.touchdown is not None:
                assert s.touchdown.dx == 0.0  # the flight's dx, not -1e-16 of round-off
            if th > 0:
                assert s.status in ("backward", "no_touchdown"), (ya, th, s.status)


@pytest.mark.parametrize("va", [5e-324, 1e-38, 1e-20, 1e-16])
def test_a_tiny_forward_speed_with_the_foot_ahead_is_backward_for_every_method(va):
    model = slipoc.SLIP(m=1, k=250, l0=1)
    statuses = {m: model.stride(1.5, va, 0.25, m).status for m in model.METHODS}
    assert statuses == dict.fromkeys(model.METHODS, "backward"), statuses


@pytest.mark.parametrize("va", [1e-38, 1e-16])
def test_a_tiny_forward_speed_with_the_foot_behind_is_not_backward(va):
    s = slipoc.SLIP(m=1, k=250, l0=1).stride(1.5, va, -0.2)
    assert s.status not in ("backward", "invalid_result"), (s.status, s.reason)
    assert s.touchdown.dx == va


def test_a_vertical_hop_lifting_off_at_bottom_has_no_flight_for_every_method():
    model = slipoc.SLIP(m=1, k=250, l0=1)
    for method in model.METHODS:
        s = model.stride(1.25, 0.0, 0.0, method, liftoff_length=0.8125)
        assert s.status == "no_flight", (method, s.status, s.liftoff and s.liftoff.dy)
        assert s.liftoff.dy == 0.0 and s.liftoff.r >= 0.8125  # the bottom, already past r_lo


def test_a_vertical_hop_stays_valid():
    s = slipoc.SLIP(m=1, k=1000, l0=1, b=2).stride(1.3, 0.0, 0.0, dense=True)
    assert s.ok and s.apex.dx == 0.0 and s.bottom.dx == 0.0


def test_a_running_liftoff_at_bottom_keeps_its_vertical_speed():
    """Lifting off at bottom with the foot still ahead is a flight (dy = -r thetadot sin)."""
    model = slipoc.SLIP(m=1, k=1000, l0=1)
    r_b = model.stride(1.3, 3.0, 0.3).bottom.r
    s = model.stride(1.3, 3.0, 0.3, liftoff_length=r_b - 0.01)
    assert s.liftoff.t == s.bottom.t and s.liftoff.rdot == 0.0 and s.bottom.theta > 0
    expected = -s.liftoff.r * s.liftoff.thetadot * math.sin(s.liftoff.theta)
    assert s.liftoff.dy == pytest.approx(expected, rel=1e-12)


# -- the energy helper -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, name",
    [
        ((1.0, math.nan, 0.0), "speed"),  # was nan returned
        ((1.0, 2.0, math.inf), "vertical_speed"),
        (("1.0", 2.0, 0.0), "height"),
        ((1.0, 1e300, 0.0), "speed"),  # its square overflows
        ((1.0, None, 0.0), "speed"),
    ],
)
def test_slip_energy_refuses_bad_states(args, name):
    with pytest.raises(slipoc.InvalidParameterError, match=name):
        slipoc.SLIP(m=1.5, k=1000, l0=1).energy(*args)


def test_slip_energy_is_the_definition():
    e = slipoc.SLIP(m=1.5, k=1000, l0=1).energy(1.2, 3.0, -0.5)
    assert isinstance(e, float) and e == pytest.approx(1.5 * (9.0 + 0.25) / 2 + 1.5 * 9.81 * 1.2)


# -- user callables in a control ---------------------------------------------------------------


@pytest.mark.parametrize("value", ["1e4", None, [20000.0], math.nan, -1.0, 10**400])
def test_a_stiffness_update_returning_no_stiffness_is_a_status(value):
    w = slipoc.BSLIP(m=80, k=10000, l0=1)
    s = w.step(0.97, 1.0, 0.27, 0.0, stiffness_update=lambda state: value)
    assert s.virtual_bottom is not None and s.status == "no_liftoff", (s.status, s.reason)
    assert "stiffness update" in s.reason
    run = w.simulate(2, 0.97, 1.0, {"touchdown_angle": 0.27, "stiffness_update": lambda e: value})
    assert run.status == "no_liftoff" and len(run.results) == 1


def test_a_stiffness_update_that_raises_ends_a_run_as_control_failed():
    class Broken(Exception):
        pass

    def update(state):
        raise Broken("user code")

    w = slipoc.BSLIP(m=80, k=10000, l0=1)
    run = w.simulate(2, 0.97, 1.0, {"touchdown_angle": 0.27, "stiffness_update": update})
    assert run.status == "control_failed" and run.results == []
    assert isinstance(run.error.__cause__, Broken) and "stiffness_update" in run.reason


def test_a_control_returning_an_integer_no_float_holds_is_control_failed():
    run = leg().simulate(2, 1.3, 3.0, lambda i, apex: 10**400)  # was OverflowError
    assert run.status == "control_failed" and run.results == []


# -- bounded dense sampling ----------------------------------------------------------------------


def test_the_dense_sampler_counts_as_before_and_refuses_past_its_budget():
    s = DenseSampler(1e-3)
    assert s.count(0.0) == 2 and s.count(1.0) == 1001 and s.count(0.0105) == 12
    assert np.array_equal(s.times(0.5, 0.6), np.linspace(0.5, 0.6, 101))
    small = DenseSampler(1e-3, max_samples=1000)
    small.count(0.5)
    with pytest.raises(DenseSamplingError, match="1000 dense samples"):
        small.count(0.5)  # 501 more than the 499 left
    for bad in (math.nan, math.inf, 1e300):
        with pytest.raises(DenseSamplingError):
            DenseSampler(1e-3).count(bad)
    with pytest.raises(DenseSamplingError):
        DenseSampler(0.0)
    assert issubclass(DenseSamplingError, slipoc.SlipocError)


def test_a_stride_with_too_many_dense_samples_keeps_its_events():
    model = leg()
    model.tolerances = Tolerances(dense_dt=1e-12)  # 1.4e12 samples for this stride
    s = model.stride(1.3, 3.0, 0.25, dense=True)
    ref = leg().stride(1.3, 3.0, 0.25)
    assert s.status == "too_many_samples" and s.trajectory is None
    assert "MAX_DENSE_SAMPLES" in s.reason and "too_many_samples" in slipoc.STATUSES
    assert s.apex == ref.apex and s.liftoff == ref.liftoff


def test_a_long_fall_is_not_sampled_past_the_cap():
    # A fall of 1e6 m takes 452 s: 452,000 samples at 1e-3 s, more than the cap.
    fall = slipoc.SLIP(m=1, k=1000, l0=1).stride(1.3, 3.0, 0.2, ground_height=-1e6, dense=True)
    assert fall.status != "ok" and fall.trajectory is None, fall.status
    assert fall.touchdown is not None
    assert math.sqrt(2 * 1e6 / 9.81) / 1e-3 > MAX_DENSE_SAMPLES
    # A run keeps the strides finished before it.
    run = slipoc.SLIP(m=1, k=1000, l0=1).simulate(
        3, 1.3, 3.0, 0.2, terrain=[0.0, 0.0, -1e6], dense=True
    )
    assert len(run.results) == 3 and run.results[2].trajectory is None
    assert all(r.trajectory is not None for r in run.results[:2])


def test_dense_samples_of_a_valid_stride_are_unchanged_by_the_cap():
    s = slipoc.SLIP(m=1, k=1000, l0=1).stride(1.3, 3.0, 0.25, dense=True)
    t = np.asarray(s.trajectory["t"])
    assert s.ok and len(t) < MAX_DENSE_SAMPLES and np.all(np.diff(t) <= 1e-3 + 1e-12)
    assert t[0] == 0.0 and t[-1] == s.apex.t
