"""The one status classifier of the running stride (issue 10, item 2).

``slipoc.models.running.stride_status`` (of a ``StrideSeen`` record) is the ladder both
the exact simulator and the analytic maps end a stride through; these tests pin its
precedence (docs/conventions.md, "Statuses") and check that both paths, fed the same
stride, report what the reference integration recorded (tests/data/strides.json) and the
same failure statuses.
"""

from __future__ import annotations

import math

import pytest

import slipoc
from slipoc.models.running import StrideSeen, stride_status

START, TD, FAIL, LO = "start", "touchdown", "failure", "liftoff"
STANCE = ("leg_collapsed", "r <= collapse_length", FAIL)


def _verdict(**changes):
    """The verdict of a stride that passes every check, with ``changes`` applied."""
    seen = dict(
        start=START,
        gap=0.1,
        touchdown=TD,
        touchdown_rdot=-1.0,
        motion="monitor",
        stance_failure=None,
        liftoff=LO,
        liftoff_dy=1.0,
    )
    seen.update(changes)
    return stride_status(StrideSeen(**seen))


def test_a_stride_that_passes_every_check_is_ok():
    assert _verdict() == ("ok", "", None)
    assert _verdict(motion="hop") == ("ok", "", None)


@pytest.mark.parametrize(
    ("changes", "status", "state"),
    [
        (dict(gap=-0.25), "no_touchdown", START),
        (dict(touchdown_rdot=0.0), "no_touchdown", TD),
        (dict(motion="backward"), "backward", TD),
        (dict(stance_failure=STANCE), "leg_collapsed", FAIL),
        (dict(liftoff_dy=0.0), "no_flight", LO),
    ],
)
def test_each_status_is_reached_at_its_state(changes, status, state):
    got, reason, at = _verdict(**changes)
    assert (got, at) == (status, state)
    assert reason  # every failure says why


def test_the_precedence_is_the_documented_order():
    # Every later failure present too: the earliest in the ladder wins.
    later = dict(touchdown_rdot=1.0, motion="backward", stance_failure=STANCE, liftoff_dy=-1.0)
    assert _verdict(gap=-1.0, **later)[0::2] == ("no_touchdown", START)
    later.pop("touchdown_rdot")
    assert _verdict(touchdown_rdot=1.0, **later)[0::2] == ("no_touchdown", TD)
    later.pop("motion")
    assert _verdict(motion="backward", **later)[0::2] == ("backward", TD)
    later.pop("stance_failure")
    assert _verdict(stance_failure=STANCE, **later)[0::2] == ("leg_collapsed", FAIL)
    assert _verdict(**later)[0::2] == ("no_flight", LO)


def test_a_stage_not_reached_is_undecided_unless_an_earlier_check_failed():
    assert _verdict(touchdown=None) is None
    assert _verdict(liftoff=None) is None
    assert _verdict(touchdown=None, gap=-1.0)[0] == "no_touchdown"
    assert _verdict(liftoff=None, stance_failure=STANCE)[0] == "leg_collapsed"


def test_the_reasons_give_the_numbers():
    assert "0.25 m below" in _verdict(gap=-0.25)[1]
    assert "-0.5 m/s <= 0" in _verdict(liftoff_dy=-0.5)[1]


def test_a_nan_is_no_failure_of_its_own():
    # The result invariants (slipoc.results.checked) report NaN as invalid_result.
    assert _verdict(gap=math.nan, touchdown_rdot=math.nan, liftoff_dy=math.nan)[0] == "ok"


def test_exact_and_map_paths_agree_on_the_reference_strides(reference_strides):
    # The improved map (the most accurate) completes all 37; the damped map predicts
    # dx <= 0 at liftoff on cases 30 and 210 (slow strides), an error of the map's
    # stance solution, not of the classifier (benchmarks/confusion.py counts these).
    for case in reference_strides:
        c = case["inputs"]
        leg = slipoc.SLIP(c["m"], c["k"], c["l0"], c["b"], c["g"])
        args = (c["y_a"], c["xdot_a"], c["theta_td"])
        exact = leg.stride(*args)
        mapped = leg.stride(*args, method="improved")
        assert exact.status == mapped.status == case["exact"]["status"], case["id"]
        assert math.isclose(exact.apex.y, case["exact"]["apex"]["y"], rel_tol=1e-8)


@pytest.mark.parametrize(
    ("leg", "apex", "status"),
    [
        # The apex is below the touchdown height.
        (dict(k=1000.0), (0.5, 1.0, 0.2), "no_touchdown"),
        # Standstill with the foot ahead: backward at touchdown, for both paths.
        (dict(k=1000.0), (1.2, 0.0, 0.2), "backward"),
        # A soft leg collapses at the bottom.
        (dict(k=10.0), (3.0, 0.1, 0.01), "leg_collapsed"),
    ],
)
def test_exact_and_map_paths_report_the_same_failure(leg, apex, status):
    model = slipoc.SLIP(m=1.0, l0=1.0, **leg)
    exact = model.stride(*apex)
    mapped = model.stride(*apex, method="geyer")
    assert exact.status == mapped.status == status
    assert exact.failure_state is not None and mapped.failure_state is not None


def test_the_seen_record_defaults_mean_not_reached():
    assert stride_status(StrideSeen(START, 0.1)) is None
    assert stride_status(StrideSeen(START, -0.1))[0::2] == ("no_touchdown", START)
