"""The touchdown-angle policy's local search (Shahbazi 2017 (61), search="local",
slipoc.control.walking_local): its Python path against its graph, its decisions against
the scan policy's and against an independent tight minimisation of the same cost, the
fallback to the scan, and the options' checks.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import slipoc
from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.control.walking import TouchdownPolicy, TouchdownPolicyOptions, walk
from slipoc.control.walking_function import touchdown_policy_function
from slipoc.errors import InvalidParameterError

NAMES = {code: name for name, code in STATUS_CODES.items()}
PY = {"ok": "ok", "at_bound": "saturated", "failed": "infeasible"}
WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
LOCAL = TouchdownPolicyOptions(search="local")


@pytest.fixture(scope="module")
def walked():
    """(VLO, target) of three controlled walks (the scan policy on the exact plant) from
    perturbed starts: the nearby states a control loop decides on."""
    cases = []
    for y0, dx0, tgt in (
        (0.96, 1.2185, (0.96, 1.2185, 0.0)),
        (0.975, 1.0, (0.96, 1.25, 0.0)),
        (0.955, 0.9, (0.96, 1.0, 0.0)),
    ):
        run = walk(WALKER, 8, y0, dx0, target=tgt)
        assert run.status == "ok"
        cases.append([((e.y, e.dx, e.dy), tgt) for e in run.run.events[:-1]])
    return cases


def graph_decide(f, pol, vlo, target, previous):
    args = [vlo, target, WALKER.parameters.vector(), pol.w, pol.options.touchdown_angle_bounds]
    out = f(*args, previous, pol.options.xtol)
    return [np.asarray(v, dtype=float).ravel() for v in out]


def tight_minimiser(pol, vlo, target, around, half=0.02):
    """An independent minimiser of (61)'s cost near ``around``: scipy's bounded search to
    1e-11 rad on the map's prediction (the scan policy's own cost function)."""

    def cost(th):
        nxt, _ = pol.predict(vlo, th)
        c = float(np.linalg.norm(pol.w * (nxt - np.asarray(target))))
        return c if math.isfinite(c) else 1e3

    lo, hi = max(pol.lower, around - half), min(pol.upper, around + half)
    return minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-11}).x


def test_the_local_search_makes_the_scan_decision_with_a_few_map_calls(walked):
    """On each walk, warm from its own previous decision: after the first (cold) decision
    the search converges in at most 8 calls, to the scan's angle within xtol and to an
    independent tight minimiser within xtol / 2; statuses equal."""
    scan = TouchdownPolicy(WALKER)
    xtol = scan.options.xtol
    fast = []
    for walk_cases in walked:
        pol = TouchdownPolicy(WALKER, LOCAL)
        for i, (vlo, target) in enumerate(walk_cases):
            d, e = scan.decide(vlo, target), pol.decide(vlo, target)
            assert e.status == d.status
            assert abs(e.touchdown_angle - d.touchdown_angle) <= xtol, (vlo, target)
            if i > 0:
                assert e.evaluations <= 8, (vlo, e)
                fast.append(e.evaluations)
                truth = tight_minimiser(pol, vlo, target, e.touchdown_angle)
                assert abs(e.touchdown_angle - truth) <= 0.5 * xtol
                nxt, _ = pol.predict(vlo, e.touchdown_angle)
                assert np.allclose(e.predicted, nxt, atol=1e-12)
    assert np.median(fast) <= 4


def test_the_local_graph_decides_as_the_python_local_search(walked):
    """Same status and evaluations, the angle to 1e-9 rad, along a walk (warm) and on
    random VLOs (cold: fallbacks to the scan included)."""
    f = touchdown_policy_function("pb", search="local")
    pol = TouchdownPolicy(WALKER, LOCAL)
    rng = np.random.default_rng(7)
    random_cases = [
        ((rng.uniform(0.93, 0.995), rng.uniform(0.6, 1.8), 0.0), (0.96, rng.uniform(0.8, 1.6), 0.0))
        for _ in range(6)
    ]
    fell_back = 0
    for vlo, target in walked[1] + random_cases:
        prev = pol._last if pol._last is not None else -1.0  # -1: no previous decision
        e = pol.decide(vlo, target)
        th, code, res, pred, nev = graph_decide(f, pol, vlo, target, prev)
        assert NAMES[int(code[0])] == PY[e.status]
        assert abs(th[0] - e.touchdown_angle) < 1e-9
        assert int(nev[0]) == e.evaluations
        assert abs(res[0] - e.cost) < 1e-9 and np.allclose(pred, e.predicted, atol=1e-9)
        fell_back += e.evaluations > LOCAL.local_steps + 1
    assert fell_back >= 1  # the cold cases exercise the scan branch


def test_a_failed_start_falls_back_to_the_scan():
    """A warm start where the map predicts a failed step: the scan decides, with the same
    angle as the scan policy and the search's one call counted."""
    vlo, target = (0.96, 1.2, 0.0), (0.96, 1.25, 0.0)  # no step at the steep angles
    scan = TouchdownPolicy(WALKER)
    pol = TouchdownPolicy(WALKER, LOCAL)
    d = scan.decide(vlo, target)
    th, code, _, _, nev = graph_decide(
        touchdown_policy_function("pb", search="local"), pol, vlo, target, pol.lower
    )
    pol._last = pol.lower
    e = pol.decide(vlo, target)
    assert e.touchdown_angle == d.touchdown_angle and e.status == d.status
    assert e.evaluations == d.evaluations + 1 and int(nev[0]) == e.evaluations
    assert abs(th[0] - d.touchdown_angle) < 1e-9


def test_a_minimiser_above_an_earlier_iterate_is_left_to_the_scan():
    """Warm from 0.4142 rad the search starts in the basin of the scan's minimiser (0.4149,
    cost 0.462) but steps over it and converges at another local minimiser (0.4165, cost
    0.469) above the cost it started at: no decision of the search, the scan's (graph
    too)."""
    vlo, target, previous = (0.9767, 0.7889, 0.0265), (0.9477, 1.3236, 0.0), 0.4142
    d = TouchdownPolicy(WALKER).decide(vlo, target)
    pol = TouchdownPolicy(WALKER, LOCAL)
    pol._last = previous
    e = pol.decide(vlo, target)
    assert e.evaluations > LOCAL.local_steps + 1  # the search gave up
    assert e.touchdown_angle == d.touchdown_angle and e.cost == d.cost
    f = touchdown_policy_function("pb", search="local")
    th, code, _, _, nev = graph_decide(f, pol, vlo, target, previous)
    assert abs(th[0] - d.touchdown_angle) < 1e-9 and int(nev[0]) == e.evaluations


def test_a_bound_minimiser_is_left_to_the_scan():
    """A decision at a bound (the scan's at_bound) is the scan's, also in the local search."""
    scan = TouchdownPolicy(WALKER)
    pol = TouchdownPolicy(WALKER, LOCAL)
    rng = np.random.default_rng(5)
    seen = 0
    for _ in range(20):
        vlo = (rng.uniform(0.93, 0.995), rng.uniform(0.6, 1.8), rng.uniform(-0.05, 0.05))
        target = (rng.uniform(0.94, 0.99), rng.uniform(0.8, 1.6), 0.0)
        d, e = scan.decide(vlo, target), pol.decide(vlo, target)
        if d.status == "at_bound":
            seen += 1
            assert e.status == "at_bound" and e.touchdown_angle == d.touchdown_angle
    assert seen >= 1


def test_local_search_options_are_checked():
    with pytest.raises(InvalidParameterError):
        TouchdownPolicyOptions(search="newton")
    with pytest.raises(InvalidParameterError):
        TouchdownPolicyOptions(search="local", local_steps=0)
    with pytest.raises(InvalidParameterError):
        TouchdownPolicyOptions(search="local", map="um_regulated")
    damped = slipoc.BSLIP(80.0, 16500.0, 1.0, b=2 * 0.1 * (80.0 * 16500.0) ** 0.5)
    with pytest.raises(InvalidParameterError):
        TouchdownPolicy(damped, LOCAL)  # its default map is "um_regulated"
    with pytest.raises(InvalidParameterError):
        touchdown_policy_function("pb", search="brent")
    with pytest.raises(InvalidParameterError):
        touchdown_policy_function("pb", search="local", local_steps=0)


@pytest.mark.parametrize("index,value", [(0, (math.nan, 1.2, 0.0)), (5, math.nan), (6, 0.0)])
def test_bad_input_to_the_local_graph_gives_the_bad_input_code(index, value):
    pol = TouchdownPolicy(WALKER, LOCAL)
    args = [
        (0.96, 1.2, 0.0),
        (0.96, 1.2, 0.0),
        WALKER.parameters.vector(),
        pol.w,
        pol.options.touchdown_angle_bounds,
        0.2,
        1e-6,
    ]
    args[index] = value
    out = [
        np.asarray(v, dtype=float).ravel()
        for v in touchdown_policy_function("pb", search="local")(*args)
    ]
    assert NAMES[int(out[1][0])] == "bad_input"
    assert all(np.all(np.isfinite(v)) for v in out) and out[4][0] == 0


def test_the_um_map_local_search_graph_follows_its_python_path(walked):
    """The UM map (Shahbazi 2017 (12)-(38)) with other weights and bounds: graph and Python
    path agree (interpreted map: no compilation), and the decision is the UM scan's."""
    opts = dict(
        map="um", weights=(1.0, 2.0, 0.5), touchdown_angle_bounds=(0.1, 0.4), compiled=False
    )
    pol = TouchdownPolicy(WALKER, TouchdownPolicyOptions(search="local", **opts))
    scan = TouchdownPolicy(WALKER, TouchdownPolicyOptions(**opts))
    f = touchdown_policy_function("um", search="local")
    alone = 0
    for vlo, target in walked[0][:4]:
        prev = pol._last if pol._last is not None else -1.0
        e, d = pol.decide(vlo, target), scan.decide(vlo, target)
        th, code, _, _, nev = graph_decide(f, pol, vlo, target, prev)
        assert NAMES[int(code[0])] == PY[e.status] and int(nev[0]) == e.evaluations
        assert abs(th[0] - e.touchdown_angle) < 1e-9
        assert e.status == d.status and abs(e.touchdown_angle - d.touchdown_angle) <= 1e-6
        alone += e.evaluations <= pol.options.local_steps + 1
    assert alone >= 2
