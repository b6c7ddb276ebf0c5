"""The event-locating integrator on problems with closed-form answers."""

import math

import casadi as ca
import numpy as np
import pytest

from slipoc.sim.engine import Stepper


def _oscillator():
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 1)  # omega
    rhs = ca.Function("rhs", [x, p], [ca.vertcat(x[1], -(p[0] ** 2) * x[0])])
    ev = ca.Function("ev", [x, p], [ca.vertcat(x[0], x[1], x[0] - 0.5)])
    return Stepper(rhs, ev, "osc")


def test_event_times_match_the_closed_form():
    st = _oscillator()
    w = 3.0
    # x = cos(w t): x = 0 at pi/(2w) (+ to -), xdot = 0 at pi/w (- to + of xdot? no: + to -)
    out = st.integrate(
        [1.0, 0.0], [w], 0.0, 10.0, [(0, -1)], h0=0.01, h_max=0.2, rtol=1e-13, atol=1e-15
    )
    assert out.event == 0 and out.t == pytest.approx(math.pi / (2 * w), abs=1e-12)
    # Direction filter: the first - to + crossing of x is at 3 pi / (2 w).
    out = st.integrate(
        [1.0, 0.0], [w], 0.0, 10.0, [(0, +1)], h0=0.01, h_max=0.2, rtol=1e-13, atol=1e-15
    )
    assert out.t == pytest.approx(3 * math.pi / (2 * w), abs=1e-12)
    # Earliest of several: x = 0.5 (+ to -) at acos(0.5)/w comes before x = 0.
    out = st.integrate(
        [1.0, 0.0], [w], 0.0, 10.0, [(0, -1), (2, -1)], h0=0.01, h_max=0.2, rtol=1e-13, atol=1e-15
    )
    assert out.event == 1 and out.t == pytest.approx(math.acos(0.5) / w, abs=1e-12)
    assert out.x[0] == pytest.approx(0.5, abs=1e-13)


def test_t_max_and_dense_output():
    st = _oscillator()
    out = st.integrate([1.0, 0.0], [2.0], 0.0, 1.234, [], h0=0.01, h_max=0.1, record=True)
    assert out.event is None and not out.failed and out.t == pytest.approx(1.234)
    assert out.x[0] == pytest.approx(math.cos(2 * 1.234), abs=1e-10)
    times = np.linspace(0.0, 1.234, 57)
    xs = st.sample(out.steps, [2.0], times)
    assert np.max(np.abs(xs[:, 0] - np.cos(2 * times))) < 1e-10
    assert np.max(np.abs(xs[:, 1] + 2 * np.sin(2 * times))) < 1e-9


def test_tolerance_controls_the_error():
    st = _oscillator()
    errs = []
    for rtol in (1e-6, 1e-9, 1e-12):
        out = st.integrate(
            [1.0, 0.0], [5.0], 0.0, 3.0, [], h0=0.01, h_max=1.0, rtol=rtol, atol=rtol * 1e-2
        )
        errs.append(abs(out.x[0] - math.cos(15.0)))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-10


def _grazing():
    """x = sin(t): the level 1 - eps is crossed up and back down within 2 sqrt(2 eps) s."""
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 1)  # eps
    rhs = ca.Function("rhs", [x, p], [ca.vertcat(x[1], -x[0])])
    ev = ca.Function("ev", [x, p], [ca.vertcat(x[0] - (1 - p[0]), x[1] + 2.0)])
    return Stepper(rhs, ev, "graze")


@pytest.mark.parametrize("direction,expected", [(+1, "up"), (-1, "down"), (0, "up")])
def test_a_crossing_that_comes_back_within_one_step_is_found(direction, expected):
    from slipoc.sim.engine import INNER_POINTS

    st = _grazing()
    eps = 1e-3
    width = 2 * math.sqrt(2 * eps)  # time spent above the level
    t_up = math.asin(1 - eps)
    t_down = math.pi - t_up
    # Free run: the step that spans the excursion must be wider than it, so the ends of
    # that step both lie below the level (what end-of-step checks alone would miss).
    free = st.integrate([0.0, 1.0], [eps], 0.0, 3.0, [], h0=0.5, h_max=0.5, record=True)
    spanning = [(t0, hh) for t0, _, hh in free.steps if t0 < t_up and t0 + hh > t_down]
    assert spanning, "the test needs a step that contains the whole excursion"
    assert width < spanning[0][1] and width > spanning[0][1] / (INNER_POINTS + 1)
    out = st.integrate([0.0, 1.0], [eps], 0.0, 3.0, [(0, direction)], h0=0.5, h_max=0.5)
    assert out.event == 0
    assert out.t == pytest.approx(t_up if expected == "up" else t_down, abs=1e-10)


def test_an_event_is_listed_once():
    st = _grazing()
    with pytest.raises(ValueError, match="twice"):
        st.integrate([0.0, 1.0], [1e-3], 0.0, 1.0, [(0, 1), (0, -1)], h0=0.1, h_max=0.5)


def test_events_at_the_same_instant_are_reported_as_ties():
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 1)
    rhs = ca.Function("rhs", [x, p], [ca.vertcat(x[1], -x[0])])
    # x - 0.5 and 2 x - 1 cross zero at the same instant: one is the event, one a tie.
    ev = ca.Function("ev", [x, p], [ca.vertcat(x[0] - 0.5, 2 * x[0] - 1.0, x[0] + 0.9)])
    st = Stepper(rhs, ev, "ties")
    out = st.integrate([0.0, 1.0], [0.0], 0.0, 3.0, [(0, 1), (1, 1), (2, -1)], h0=0.3, h_max=0.5)
    assert {out.event, *out.ties} == {0, 1} and len(out.ties) == 1
    assert out.t == pytest.approx(math.asin(0.5), abs=1e-9)  # the solution's own accuracy
    out = st.integrate([0.0, 1.0], [0.0], 0.0, 3.0, [(0, 1), (2, -1)], h0=0.3, h_max=0.5)
    assert out.event == 0 and out.ties == ()


def test_a_symmetric_walking_step_keeps_its_midpoint_and_virtual_bottom():
    import slipoc

    w = slipoc.BSLIP(80.0, 22700.0, 1.0)
    roots = w.neutral_angle(0.992, 0.97, all_roots=True)
    assert len(roots) == 2  # the steeper root was lost when the two marks tied
    s = w.step(0.992, 0.97, roots[0])
    assert s.midpoint is not None and s.virtual_bottom is not None
    assert s.midpoint.t == pytest.approx(s.virtual_bottom.t, abs=1e-9)
