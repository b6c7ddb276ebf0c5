"""Failure paths of the Python API that once answered wrongly or lost results (issue 9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.results import EventState, StrideResult, checked

METHODS = ("exact", "geyer", "damped", "improved")


def test_a_backward_dip_inside_one_step_is_backward():
    # dx crosses zero at t = 0.381406 s and the leg lifts off at 0.384562 s with dx < 0; the
    # end of that integration step had dx > 0 again (the leg in tension pulls forward).
    s = slipoc.SLIP(m=1, k=713.9709331482912, l0=1).stride(
        1.293430146635396, 1.4049756054640943, 0.25683024135915256
    )
    assert s.status == "backward"
    assert s.failure_state.t == pytest.approx(0.381406, abs=2e-6)
    assert abs(s.failure_state.dx) < 1e-12


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("b", [0.0, 2.0])
def test_standstill_touchdown_with_the_foot_ahead_is_backward(method, b):
    s = slipoc.SLIP(m=1, k=1000, l0=1, b=b).stride(1.3, 0.0, 0.25, method=method)
    assert s.status == "backward" and s.apex is None
    assert s.failure_state.t == pytest.approx(s.touchdown.t)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("b", [0.0, 2.0])
def test_a_vertical_hop_is_valid(method, b):
    s = slipoc.SLIP(m=1, k=1000, l0=1, b=b).stride(1.3, 0.0, 0.0, method=method)
    assert s.status == "ok", s.reason
    assert s.apex.dx == 0.0 and s.apex.x == 0.0 and s.liftoff.dy > 0


def test_standstill_with_the_foot_behind_moves_forward():
    s = slipoc.SLIP(m=1, k=1000, l0=1, b=2.0).stride(1.3, 0.0, -0.1)
    assert s.status == "ok" and s.apex.dx > 0 and s.bottom.dx > 0


def test_damped_stride_from_rest_moving_back_is_not_ok():
    # It returned "ok" with apex dx = -1.61 m/s; the maps said "backward".
    for method in METHODS:
        s = slipoc.SLIP(m=1, k=1000, l0=1, b=2).stride(1.3, 0.0, 0.25, method=method)
        assert s.status == "backward"


def test_simulate_keeps_the_finished_strides_when_the_control_fails():
    leg = slipoc.SLIP(m=1.0, k=1000.0, l0=1.0, b=2.0)
    run = leg.simulate(30, 1.3, 3.0, control=lambda i, apex: leg.neutral_angle(apex.y, apex.dx))
    assert run.status == "control_failed"
    assert "nan" in run.reason and run.reason.startswith(f"stride {len(run.results)}:")
    assert len(run.results) >= 10 and all(r.ok for r in run.results)
    assert len(run.events) == len(run.results) + 1
    with pytest.raises(slipoc.SolveError, match="control_failed"):
        run.raise_for_status()


def test_a_control_that_raises_ends_the_run_with_its_reason():
    leg = slipoc.SLIP(m=1.0, k=1000.0, l0=1.0)

    def control(i, apex):
        if i == 2:
            raise RuntimeError("sensor lost")
        return 0.25

    run = leg.simulate(5, 1.3, 3.0, control=control)
    assert run.status == "control_failed" and "sensor lost" in run.reason
    assert len(run.results) == 2 and isinstance(run.error.__cause__, RuntimeError)
    for bad in ({"angle": 0.2}, {"touchdown_angle": "steep"}, None, True):
        r = leg.simulate(2, 1.3, 3.0, control=lambda i, a, bad=bad: bad)
        assert r.status == "control_failed" and r.results == []


@pytest.mark.parametrize("control", [[0.25], (0.2, 0.2), np.array([0.25])])
def test_a_control_sequence_shorter_than_the_run_is_refused(control):
    with pytest.raises(slipoc.InvalidParameterError, match="at least n_strides = 3"):
        slipoc.SLIP(m=1, k=1000, l0=1).simulate(3, 1.3, 3.0, control=control)
    with pytest.raises(slipoc.InvalidParameterError, match="at least n_steps = 3"):
        slipoc.BSLIP(m=80, k=16500, l0=1).simulate(3, 0.98, 1.0, control=control)


@pytest.mark.parametrize("bad", [math.nan, "0.25", None])
def test_a_constant_control_is_checked_before_the_run(bad):
    with pytest.raises(slipoc.InvalidParameterError):
        slipoc.SLIP(m=1, k=1000, l0=1).simulate(3, 1.3, 3.0, control=bad)


@pytest.mark.parametrize(
    "state,feet,match",
    [
        ((0.0, 0.9, 1.0, 0.0), (-5.0, 5.0), "hind leg length"),  # a 10 m stance
        ((0.0, 0.9, 1.0, 0.0), (-0.1, 5.0), "fore leg length"),
        ((0.0, 0.9, 1.0, 0.0), (0.3, -0.3), r"feet\[1\]"),  # feet in the wrong order
        (None, (0.0, 0.3), "state"),
        ((0.0, 0.9, 1.0), (0.0, 0.3), "state"),
        ((0.0, 0.9, 1.0, 0.0), None, "feet"),
        ((0.0, 0.9, 1.0, 0.0), (0.1,), "feet"),
        ((0.0, -0.9, 1.0, 0.0), (-0.3, 0.3), "state.y"),
        ((0.0, 0.9, math.nan, 0.0), (-0.3, 0.3), "state.dx"),
    ],
)
def test_double_stance_refuses_invalid_touchdown_states(state, feet, match):
    with pytest.raises(slipoc.InvalidParameterError, match=match):
        slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0).double_stance(state, feet)


def test_extreme_damping_is_refused_by_the_exact_simulators():
    with pytest.raises(slipoc.InvalidParameterError, match="damping ratio.*rigid strut"):
        slipoc.SLIP(m=1, k=1000, l0=1, b=1e12).stride(1.3, 3.0, 0.25)
    with pytest.raises(slipoc.InvalidParameterError, match="damping ratio"):
        slipoc.BSLIP(m=80, k=16500, l0=1, b=1e12).step(0.98, 1.0, 0.3)
    # A damping ratio of ~1,600 is heavy but integrable: classified, not failed.
    s = slipoc.SLIP(m=1, k=1000, l0=1, b=1e5).stride(1.3, 3.0, 0.25)
    assert s.status == "no_flight"


def test_an_ok_result_that_breaks_an_invariant_is_not_reported_ok():
    good = slipoc.SLIP(m=1, k=1000, l0=1).stride(1.3, 3.0, 0.25)
    assert good.violations(1.0) == []
    bad = StrideResult(**{**good.__dict__})
    bad.apex = EventState(good.apex.t, good.apex.x, math.nan, good.apex.dx, 0.0)
    out = checked(bad, 1.0)
    assert out.status == "invalid_result" and "apex: non-finite y" in out.reason
    lo = good.liftoff
    bad = StrideResult(**{**good.__dict__})
    bad.liftoff = EventState(lo.t, lo.x, lo.y, lo.dx, -1.0, lo.extra)
    assert "dy = -1 m/s <= 0 at liftoff" in checked(bad, 1.0).reason
    assert "invalid_result" in slipoc.results.STATUSES


def test_the_conventions_table_lists_every_status_and_no_other():
    import pathlib
    import re

    doc = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "conventions.md").read_text()
    section = doc[doc.index("## Statuses") :]
    section = section[: section.index("\n## ", 3)]
    listed = set(re.findall(r"^\| `([a-z_]+)` \|", section, flags=re.M))
    assert listed == set(slipoc.STATUSES)
