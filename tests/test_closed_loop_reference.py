"""The passive reference's stance time against the exact passive stance (issue 12, item 3).

The stance QP of Chen 2020 takes the passive SLIP's stance time from the
current stance state as its horizon. The exact one is ``"integrate"`` (scipy
DOP853 at rtol 1e-10 on Chen 2020 (1) with u = 0); ``"fixed_step"`` must be
within 0.5 % of it on Chen 2020's touchdown states and on re-plan states inside
the stance, where today's closed form (Geyer's map) is off by more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slipoc.models import actuated as M
from slipoc.ocp.flat_qp import FlatQPOptions
from slipoc.ocp.passive_reference import ReferenceBuilder

P = (80.0, 11000.0, 1.0, 9.81)  # Chen 2020's leg: m [kg], k [N/m], l0 [m], g
NODES = np.concatenate([0.5 + 0.5 * np.polynomial.legendre.leggauss(9)[0], np.linspace(0, 1, 7)])


def touchdown_states(n=20, seed=0):
    """Touchdown from apexes around Chen 2020's target (1.02 m, 4.5 m/s), angles 0.25-0.5 rad."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ya, v, th = rng.uniform(0.98, 1.15), rng.uniform(3.5, 5.5), rng.uniform(0.25, 0.5)
        if ya <= math.cos(th):
            continue
        vy = -math.sqrt(2 * P[3] * (ya - math.cos(th)))
        ldot = -v * math.sin(th) + vy * math.cos(th)
        thdot = -(v * math.cos(th) + vy * math.sin(th))
        out.append(np.array([th + math.pi / 2, thdot, 1.0, ldot]))
    return out


def replan_states(xs, fractions=(0.3, 0.6)):
    """States along the passive stance from ``xs`` (re-plans before and after the bottom)."""
    f = M.functions()["stance_rhs"]
    sol = solve_ivp(
        lambda t, x: np.array(f(x, [0, 0], P)).ravel(),
        (0, 0.4),
        xs,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        dense_output=True,
    )
    T = ReferenceBuilder(P, NODES, "integrate")(xs).T
    return [sol.sol(fr * T) for fr in fractions]


def stance_time_errors(method, states):
    exact = ReferenceBuilder(P, NODES, "integrate")
    ref = ReferenceBuilder(P, NODES, method)
    out = []
    for xs in states:
        e, r = exact(xs), ref(xs)
        assert e.ok and r.ok
        out.append(r.T / e.T - 1)
    return np.abs(out)


STATES = touchdown_states()
STATES += [x for xs in STATES[:4] for x in replan_states(xs)]


def test_fixed_step_stance_time_is_within_half_a_percent_of_the_exact_one():
    err = stance_time_errors("fixed_step", STATES)
    assert err.max() < 0.005
    assert err.max() < 1e-4  # measured: 1.5e-5


def test_todays_closed_form_is_not():
    err = stance_time_errors("closed_form", STATES)
    assert err.max() > 0.005 and np.median(err) > 0.02  # measured: median 4 %, max 7 %


def test_fixed_step_nodes_follow_the_exact_passive_stance():
    exact, ref = ReferenceBuilder(P, NODES, "integrate"), ReferenceBuilder(P, NODES, "fixed_step")
    for xs in STATES[::7]:
        e, r = exact(xs), ref(xs)
        assert r.y == pytest.approx(e.y, abs=1e-4)  # m
        assert r.ydot == pytest.approx(e.ydot, abs=1e-3)  # m/s
        assert r.yddot == pytest.approx(e.yddot, abs=2e-2)  # m/s^2 (of ~100)
        assert r.end == pytest.approx(e.end, abs=1e-3)
        assert r.rising == e.rising


def test_no_liftoff_is_reported_not_extrapolated():
    # straight down onto a nearly vertical leg, fast: the passive leg bottoms out and the mass
    # reaches the ground before liftoff in the exact model
    xs = np.array([math.pi / 2 + 0.02, 0.0, 1.0, -12.0])
    e = ReferenceBuilder(P, NODES, "integrate")(xs)
    r = ReferenceBuilder(P, NODES, "fixed_step")(xs)
    assert e.status == r.status == "no_liftoff" and math.isnan(e.T)
    # (today's closed form reports a liftoff there: ReferenceBuilder(P, NODES)(xs).ok)


def test_the_re_plan_takes_it_as_an_option():
    assert FlatQPOptions(reference="fixed_step").reference == "fixed_step"
    with pytest.raises(ValueError):
        FlatQPOptions(reference="rk4")
