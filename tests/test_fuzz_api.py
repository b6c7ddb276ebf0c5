"""Property-based fuzz tests of slipoc's public Python API (issue 9, section 6).

What every test asserts, over valid draws of the seeds' domains mixed with
hostile values (tests/fuzz_strategies.py):

1. only documented errors reach the user: anything raised is a
   ``slipoc.SlipocError`` (``InvalidParameterError`` for bad input, which is
   raised exactly when an argument is not what the docstring allows: NaN and
   infinities are always rejected), never IndexError, TypeError, KeyError,
   OverflowError, ZeroDivisionError, a bare ValueError, ...;
2. a status is always a key of ``slipoc.STATUSES``, and no ``ok`` result holds a
   NaN or breaks the invariants of docs/conventions.md, re-derived here from the
   event states (not from ``result.violations``); ``invalid_result`` (the
   library catching its own broken ``ok``) counts as a failure;
3. a ``Run`` from ``simulate`` keeps the strides finished before a failure;
4. a sweep that raises leaves its output folder as it was.

Budgets keep the file at about 30 s on a loaded 2-core machine;
``SLIPOC_FUZZ=long`` (or a number) multiplies them for a bug hunt, and
``--hypothesis-seed=N`` varies the draws.
"""

from __future__ import annotations

import math
import pathlib
import signal
import tempfile
import warnings

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, example, given, note
from hypothesis import strategies as st

import slipoc
from slipoc.actuated_slip import FlatOutputs, FlightState, PolynomialLaw, StanceState
from slipoc.results import STATUSES, EventState
from slipoc.sim import sweep as sw
from slipoc.sim.actuated import MAX_CONTROL_SAMPLES

try:  # the ready-made rows moved out of the sweep machinery
    from slipoc.rows import stride_row
except ImportError:  # pragma: no cover - older layout
    stride_row = sw.stride_row

from fuzz_strategies import (
    HUGE_INT,
    WRONG_TYPES,
    as_real,
    budget,
    call,
    check_status,
    check_step,
    check_step_trajectory,
    check_stride,
    check_stride_trajectory,
    expect,
    floats,
    hostile_scalars,
    is_int_ge1,
    maybe_hostile,
    nonnegative,
    positive,
    running_legs,
    running_strides,
    verdict,
    walkers,
    walking_steps,
)

PI2 = math.pi / 2
#: The documented bound on ZOH samples per actuated run (ActuatedSLIP.simulate).
MAX_SAMPLES = MAX_CONTROL_SAMPLES
#: The numerical domain of the spring-leg models (docs/conventions.md): dimensional inputs
#: of magnitude at most 1e9 (SI), positive parameters m, k, l0, g at least 1e-9.
BIG = 1e9
TINY = 1e-9


def parameter(v) -> bool:
    """A positive model parameter in the numerical domain, [1e-9, 1e9]."""
    return verdict(v, TINY, BIG)


def bounded(v, low=-BIG, high=BIG, low_open=False, high_open=False) -> bool:
    """A finite real number in the interval and in the numerical domain [-1e9, 1e9]."""
    return verdict(v, max(low, -BIG), min(high, BIG), low_open, high_open)


BAD_METHODS = [
    None,
    "",
    "Exact",
    "exact ",
    "EXACT",
    "um ",
    3,
    0.0,
    ["exact"],
    ("exact",),
    {"exact": 1},
    b"exact",
    np.array(["exact", "geyer"]),
    np.array(["exact"]),
    True,
]


def method_strategy(valid):
    return st.one_of(
        st.sampled_from(valid),
        st.sampled_from(valid),
        st.sampled_from(valid),
        st.sampled_from(BAD_METHODS),
    )


def method_ok(method, valid) -> bool:
    return isinstance(method, str) and method in valid


def zeta(b, m, k):
    """b / (2 sqrt(m k)), or None where it is not a number (m k under- or overflows)."""
    try:
        z = b / (2.0 * math.sqrt(m * k))
    except (ZeroDivisionError, OverflowError):
        return None
    return z if math.isfinite(z) else None


# =====================================================================================
# 1. Constructors
# =====================================================================================


@pytest.mark.parametrize("cls", [slipoc.SLIP, slipoc.BSLIP])
@budget(120)
@given(
    m=maybe_hostile(floats(0.5, 100.0)),
    k=maybe_hostile(floats(250.0, 30000.0)),
    l0=maybe_hostile(floats(0.5, 1.5)),
    b=maybe_hostile(floats(0.0, 50.0)),
    g=maybe_hostile(st.just(9.81)),
    collapse=st.one_of(st.none(), st.none(), maybe_hostile(floats(0.01, 0.3))),
    rtol=st.one_of(st.just(1e-10), maybe_hostile(floats(1e-12, 1e-6))),
    atol=st.one_of(st.just(1e-12), maybe_hostile(floats(1e-14, 1e-9))),
)
def test_spring_leg_constructors_refuse_exactly_the_invalid_parameters(
    cls, m, k, l0, b, g, collapse, rtol, atol
):
    bad = not (
        parameter(m)
        and parameter(k)
        and parameter(l0)
        and nonnegative(b)
        and parameter(g)
        and verdict(rtol, 1e-14, 1e-2)
        and verdict(atol, 1e-16, 1e-2)
    )
    if not bad and collapse is not None:
        bad = not verdict(collapse, 0.0, float(l0), low_open=True, high_open=True)
    leg = expect(cls, bad, m, k, l0, b, g, collapse_length=collapse, rtol=rtol, atol=atol)
    if leg is None:
        return
    assert (leg.m, leg.k, leg.l0, leg.b, leg.g) == tuple(map(as_real, (m, k, l0, b, g)))
    repr(leg)
    # A valid (if extreme) leg gives a result or a named refusal, never a crash.
    z = zeta(leg.b, leg.m, leg.k)
    if cls is slipoc.SLIP:
        res, err = call(leg.stride, 1.3 * leg.l0, 2.0, 0.2)
        if 1.3 * leg.l0 > BIG:  # the start apex is outside the numerical domain
            assert isinstance(err, slipoc.InvalidParameterError), err
            return
        if z is not None and z <= leg.MAX_EXACT_DAMPING_RATIO:
            assert err is None, f"a valid leg's stride refused: {err}"
        if res is not None:
            check_stride(res, leg, 1.3 * leg.l0, 2.0, 0.2, precise=False)
        res, err = call(leg.stride, 1.3 * leg.l0, 2.0, 0.2, "damped")
        if z is not None and z < 1.0:
            assert err is None, f"a valid underdamped leg's damped stride refused: {err}"
        if res is not None:
            check_stride(res, leg, 1.3 * leg.l0, 2.0, 0.2, precise=False)
    else:
        res, err = call(leg.step, 0.97 * leg.l0, 1.0, 0.25)
        if z is not None and z <= leg.MAX_EXACT_DAMPING_RATIO:
            assert err is None, f"a valid walker's step refused: {err}"
        if res is not None:
            check_step(res, leg, 0.97 * leg.l0, 1.0, 0.25, precise=False)


@pytest.mark.parametrize("cls", [slipoc.SLIP, slipoc.BSLIP])
@budget(80)
@given(
    changes=st.dictionaries(
        st.sampled_from(["m", "k", "l0", "b", "g", "collapse_length", "foo"]),
        maybe_hostile(floats(0.01, 3.0)),
        max_size=3,
    )
)
@example(changes={"l0": 0.04}).via("a shorter leg than the old collapse length")
def test_replace_gives_a_leg_the_constructor_would_give(cls, changes):
    leg = cls(m=1.0, k=1000.0, l0=1.0, b=1.0)
    checks = {"m": parameter, "k": parameter, "l0": parameter, "b": nonnegative, "g": parameter}
    bad = not all(name in checks and checks[name](v) for name, v in changes.items())
    new = expect(leg.replace, bad, **changes)
    if new is None:
        return
    for name in checks:
        assert getattr(new, name) == as_real(changes.get(name, getattr(leg, name)))
    assert 0.0 < new.collapse_length < new.l0, (
        f"replace({changes}) kept collapse_length = {new.collapse_length} with l0 = {new.l0}"
    )
    assert (leg.m, leg.k, leg.l0, leg.b, leg.g) == (1.0, 1000.0, 1.0, 1.0, 9.81)  # a copy


# =====================================================================================
# 2. SLIP.stride: refusals and invariants
# =====================================================================================


@budget(300)
@given(
    leg=running_legs(),
    ya=maybe_hostile(floats(1.15, 1.75)),
    va=maybe_hostile(floats(1.0, 5.0)),
    th=maybe_hostile(floats(-0.3, 0.8)),
    method=method_strategy(slipoc.SLIP.METHODS),
    kd=st.one_of(st.none(), st.none(), maybe_hostile(floats(250.0, 4000.0))),
    rlo=st.one_of(st.none(), st.none(), maybe_hostile(floats(0.8, 1.0))),
    hg=st.one_of(st.just(0.0), maybe_hostile(floats(-0.2, 0.2))),
    mst=st.one_of(st.none(), st.none(), maybe_hostile(floats(0.05, 1.0))),
)
def test_stride_refuses_exactly_the_invalid_arguments(leg, ya, va, th, method, kd, rlo, hg, mst):
    bad = not (
        method_ok(method, leg.METHODS)
        and bounded(ya, 0.0, low_open=True)
        and bounded(va, 0.0)
        and verdict(th, -PI2, PI2, True, True)
        and (kd is None or parameter(kd))
        and (rlo is None or verdict(rlo, leg.collapse_length, leg.l0, low_open=True))
        and bounded(hg)
        and (mst is None or bounded(mst, 0.0, low_open=True))
    )
    if not bad:  # the damping limits of docs/conventions.md
        ks = [leg.k] + ([as_real(kd)] if kd is not None else [])
        zs = [zeta(leg.b, leg.m, k) for k in ks]
        bad = (
            any(z > leg.MAX_EXACT_DAMPING_RATIO for z in zs)
            if method == "exact"
            else any(z >= 1.0 for z in zs)
        )
    s = expect(
        leg.stride,
        bad,
        ya,
        va,
        th,
        method,
        decompression_stiffness=kd,
        liftoff_length=rlo,
        ground_height=hg,
        max_stance_time=mst,
    )
    if s is not None:
        assert isinstance(s, slipoc.StrideResult)
        check_stride(s, leg, as_real(ya), as_real(va), as_real(th), precise=False)


@budget(300)
@given(case=running_strides(), dense=st.booleans())
@example(
    case=(
        slipoc.SLIP(m=1, k=713.9709331482912, l0=1),
        1.293430146635396,
        1.4049756054640943,
        0.25683024135915256,
        "exact",
        {},
    ),
    dense=True,
)
@example(case=(slipoc.SLIP(m=1, k=1000, l0=1, b=2), 1.3, 0.0, 0.25, "exact", {}), dense=False)
@example(case=(slipoc.SLIP(m=1, k=1000, l0=1, b=2), 1.3, 0.0, 0.0, "exact", {}), dense=True)
def test_ok_strides_keep_their_invariants(case, dense):
    leg, ya, va, th, method, opt = case
    s = expect(leg.stride, False, ya, va, th, method, dense=dense and method == "exact", **opt)
    note(f"status={s.status} reason={s.reason}")
    check_stride(s, leg, ya, va, th, opt, precise=True)
    if s.ok and dense and method == "exact":
        check_stride_trajectory(s, leg, va, th)
    # The inputs are reported as applied.
    assert s.inputs["touchdown_angle"] == th and s.inputs["apex_speed"] == va


@budget(100)
@given(case=running_strides())
def test_the_casadi_maps_agree_with_stride(case):
    leg, ya, va, th, method, opt = case
    assume(method != "exact" and "liftoff_length" not in opt)
    s = leg.stride(ya, va, th, method, **opt)
    check_stride(s, leg, ya, va, th, opt)
    if not s.ok:
        return
    kd = opt.get("decompression_stiffness", leg.k)
    hg = opt.get("ground_height", 0.0)
    p, u = leg.parameters.vector(), leg.stride_inputs(th, kd, None, hg).vector()
    nxt = np.asarray(leg.return_map(method)([ya, va], p, u)[0]).ravel()
    assert np.allclose(nxt, [s.apex.y, s.apex.dx], rtol=1e-9, atol=1e-12), (nxt, s.apex)
    td, lo = s.touchdown, s.liftoff
    out = leg.stance_map(method)(ca.DM([td.r, td.theta, td.rdot, td.thetadot]), p, u)
    assert math.isclose(float(out[2]), s.stance_time, rel_tol=1e-9, abs_tol=1e-12)
    assert np.allclose(
        np.asarray(out[3]).ravel(), [lo.r, lo.theta, lo.rdot, lo.thetadot], rtol=1e-9, atol=1e-9
    )


@budget(40)
@given(
    method=st.one_of(
        st.sampled_from(BAD_METHODS), st.sampled_from(["exact", "geyer", "damped", "improved"])
    ),
    getter=st.sampled_from(["stance_map", "return_map", "apex_map"]),
)
def test_function_getters_refuse_unknown_methods(method, getter):
    leg = slipoc.SLIP(m=1, k=1000, l0=1, b=1)
    f = expect(getattr(leg, getter), not method_ok(method, slipoc.SLIP.METHODS[1:]), method)
    if f is not None:
        assert isinstance(f, ca.Function)


# =====================================================================================
# 3. SLIP.neutral_angle and SLIP.periodic_gait
# =====================================================================================


@budget(40)
@given(
    leg=running_legs(),
    ya=floats(1.15, 1.75),
    va=floats(0.0, 5.0),
    hg=st.one_of(st.just(0.0), floats(-0.2, 0.2)),
    all_roots=st.booleans(),
)
def test_the_neutral_angle_gives_a_symmetric_lossless_stride(leg, ya, va, hg, all_roots):
    roots = expect(leg.neutral_angle, False, ya, va, hg, all_roots=True, n_scan=8)
    assert isinstance(roots, list) and roots == sorted(roots)
    if not all_roots:  # the default is the root closest to the vertical
        one = leg.neutral_angle(ya, va, hg, n_scan=8)
        assert (math.isnan(one) and roots == []) or one == min(roots, key=abs), (one, roots)
    lossless = leg.lossless()
    for th in roots:
        assert -PI2 < th < PI2
        s = lossless.stride(ya, va, th, ground_height=hg)
        check_stride(s, lossless, ya, va, th, {"ground_height": hg})
        assert s.ok, f"the neutral angle {th} gives {s.status}: {s.reason}"
        assert abs(s.bottom.theta) < 1e-8, "not symmetric: the leg is not vertical at bottom"
        assert math.isclose(s.apex.y, ya, rel_tol=1e-8) and math.isclose(
            s.apex.dx, va, rel_tol=1e-8
        )


@budget(120)
@given(
    ya=maybe_hostile(floats(1.15, 1.75)),
    va=maybe_hostile(floats(1.0, 5.0)),
    hg=st.one_of(st.just(0.0), maybe_hostile(floats(-0.2, 0.2))),
    n_scan=st.one_of(
        st.just(8),
        st.integers(-3, 12),
        st.sampled_from(WRONG_TYPES),
        st.sampled_from([2.5, 8.0, math.nan, HUGE_INT]),
    ),
)
def test_neutral_angle_refuses_exactly_the_invalid_arguments(ya, va, hg, n_scan):
    leg = slipoc.SLIP(m=1, k=1000, l0=1, b=1)
    bad = not (
        bounded(ya, 0.0, low_open=True)
        and bounded(va, 0.0)
        and bounded(hg)
        and is_int_ge1(n_scan)
        and n_scan >= 2
    )
    if not bad and n_scan > 64:
        return
    out = expect(leg.neutral_angle, bad, ya, va, hg, n_scan=n_scan)
    if out is not None:
        assert isinstance(out, float) and (math.isnan(out) or -PI2 < out < PI2)


@budget(12)
@given(
    leg=running_legs(zeta_max=0.3),
    ya=floats(1.2, 1.6),
    va=floats(2.0, 4.0),
    method=st.sampled_from(slipoc.SLIP.METHODS),
)
def test_an_ok_periodic_gait_is_periodic(leg, ya, va, method):
    g = expect(leg.periodic_gait, False, ya, va, method)
    assert g.status in ("ok", "not_converged", "failed") and isinstance(g.reason, str)
    if not g.ok:
        return
    th, kd = g.inputs["touchdown_angle"], g.inputs["decompression_stiffness"]
    assert -PI2 < th < PI2 and kd > 0 and math.isfinite(kd)
    s = leg.stride(ya, va, th, method, decompression_stiffness=kd)
    check_stride(s, leg, ya, va, th, {"decompression_stiffness": kd})
    assert s.ok, f"an ok periodic gait whose stride is {s.status}: {s.reason}"
    assert abs(s.apex.y - ya) < 1e-7 and abs(s.apex.dx - va) < 1e-7, (s.apex, ya, va)
    assert np.all(np.isfinite(g.A)) and np.all(np.isfinite(g.B))


@budget(60)
@given(
    th=st.one_of(st.none(), maybe_hostile(floats(0.1, 0.4))),
    kd=st.one_of(st.none(), maybe_hostile(floats(800.0, 1500.0))),
    solve_for=st.one_of(
        st.none(),
        st.sampled_from(
            [
                ("touchdown_angle",),
                ("touchdown_angle", "decompression_stiffness"),
                ("decompression_stiffness",),
                ["touchdown_angle"],
                (),
                ("foo",),
                "touchdown_angle",
                5,
                None,
                ("touchdown_angle", "touchdown_angle"),
            ]
        ),
    ),
    tol=st.one_of(st.just(1e-10), maybe_hostile(floats(1e-12, 1e-6))),
    max_iter=st.one_of(st.just(20), st.integers(-2, 30), st.sampled_from(WRONG_TYPES)),
)
def test_periodic_gait_refuses_exactly_the_invalid_arguments(th, kd, solve_for, tol, max_iter):
    leg = slipoc.SLIP(m=1, k=1000, l0=1, b=1)
    names = ("touchdown_angle", "decompression_stiffness")
    sf_ok = solve_for is None or (
        isinstance(solve_for, (tuple, list))
        and 0 < len(solve_for) == len(set(solve_for))
        and all(isinstance(n, str) and n in names for n in solve_for)
    )
    bad = not (
        (th is None or verdict(th, -PI2, PI2, True, True))
        and (kd is None or parameter(kd))
        and sf_ok
        and positive(tol)
        and (
            is_int_ge1(max_iter)
            or (isinstance(max_iter, int) and not isinstance(max_iter, bool) and max_iter == 0)
        )
    )
    g = expect(
        leg.periodic_gait,
        bad,
        1.3,
        3.0,
        "damped",
        touchdown_angle=th,
        decompression_stiffness=kd,
        solve_for=solve_for,
        tol=tol,
        max_iter=max_iter,
    )
    if g is not None:
        assert g.status in ("ok", "not_converged", "failed")


# =====================================================================================
# 4. SLIP.simulate: runs keep what they finished
# =====================================================================================


class UserBug(Exception):
    """Raised by a user's control in these tests."""


FAILURES = ["raise", "nan", "inf", "str", "none", "list", "bool", "bad_kd", "no_angle"]


def _failing_value(kind):
    if kind == "raise":
        raise UserBug("the user's control failed")
    return {
        "nan": math.nan,
        "inf": math.inf,
        "str": "0.2",
        "none": None,
        "list": [0.2],
        "bool": True,
        "bad_kd": {"touchdown_angle": 0.2, "decompression_stiffness": -5.0},
        "no_angle": {"decompression_stiffness": 1000.0},
    }[kind]


def check_run(run, n, plan, label, stop_on_failure, check_one):
    """A Run's results, statuses, events and inputs against the per-stride ``plan``.

    ``plan[i]`` is the angle given for stride i or a failure kind of
    :data:`FAILURES`; the control fails at the first failure kind.
    """
    assert run.status in STATUSES and isinstance(run.reason, str)
    j = next((i for i, p in enumerate(plan[:n]) if isinstance(p, str)), n)  # control failure
    res = run.results
    for r in res:
        check_one(r)
    first_bad = next((i for i, r in enumerate(res) if not r.ok), None)
    if stop_on_failure and first_bad is not None:
        assert len(res) == first_bad + 1, (
            f"{len(res)} results, but the run stopped at {label} {first_bad}"
        )
        assert first_bad < j
        assert run.status == res[first_bad].status, (run.status, res[first_bad].status)
    elif j < n:
        assert len(res) == j, f"{len(res)} results kept; the control failed at {label} {j}"
        first = first_bad if first_bad is not None else j
        expected = res[first].status if first < j else "control_failed"
        assert run.status == expected, (run.status, expected, run.reason)
        assert run.error is not None
    else:
        assert len(res) == n
        assert run.status == ("ok" if first_bad is None else res[first_bad].status)
    assert run.ok == (run.status == "ok")
    assert run.ok == (len(res) == n and all(r.ok for r in res))
    assert len(run.inputs) == len(res)
    for i, (u, p) in enumerate(zip(run.inputs, plan, strict=False)):
        assert u["touchdown_angle"] == float(p), (i, u, p)
    # The start events chain in the world frame.
    n_ok = sum(r.ok for r in res)
    assert len(run.events) == 1 + n_ok
    ok_results = [r for r in res if r.ok]
    for e0, r, e1 in zip(run.events[:-1], ok_results, run.events[1:], strict=True):
        end = getattr(r, "apex", None) or r.vlo_next
        assert math.isclose(e1.t, e0.t + end.t, rel_tol=1e-12, abs_tol=1e-12)
        assert math.isclose(e1.x, e0.x + end.x, rel_tol=1e-12, abs_tol=1e-12)
        assert (e1.y, e1.dx, e1.dy) == (end.y, end.dx, end.dy)


@st.composite
def control_plans(draw, n, angle):
    plan = [draw(angle) for _ in range(n)]
    if draw(st.booleans()):
        plan[draw(st.integers(0, n - 1))] = draw(st.sampled_from(FAILURES))
    return plan


@budget(60)
@given(
    data=st.data(),
    leg=running_legs(),
    n=st.integers(1, 6),
    ya=floats(1.15, 1.75),
    va=floats(1.0, 5.0),
    kind=st.sampled_from(["callable", "number", "list", "tuple", "array", "dict"]),
    stop_on_failure=st.booleans(),
)
def test_slip_simulate_keeps_the_strides_finished_before_a_failure(
    data, leg, n, ya, va, kind, stop_on_failure
):
    if kind == "callable":
        plan = data.draw(control_plans(n, floats(-0.1, 0.6)))
        calls = []

        def control(i, apex):
            calls.append((i, apex))
            p = plan[i]
            return _failing_value(p) if isinstance(p, str) else p

        ctl = control
    elif kind == "number":
        plan = [data.draw(floats(-0.1, 0.6))] * n
        ctl = plan[0]
    elif kind == "dict":
        plan = [data.draw(floats(-0.1, 0.6))] * n
        ctl = {"touchdown_angle": plan[0]}
        if data.draw(st.booleans()):
            ctl["decompression_stiffness"] = leg.k * data.draw(floats(0.8, 1.3))
    else:
        plan = [data.draw(floats(-0.1, 0.6)) for _ in range(n + data.draw(st.integers(0, 2)))]
        ctl = {"list": list, "tuple": tuple, "array": np.array}[kind](plan)
    run, err = call(leg.simulate, n, ya, va, ctl, stop_on_failure=stop_on_failure)
    assert err is None, f"a valid simulate raised {type(err).__name__}: {err}"
    check_run(
        run,
        n,
        plan,
        "stride",
        stop_on_failure,
        lambda r: check_stride(
            r,
            leg,
            r.inputs["apex_height"],
            r.inputs["apex_speed"],
            r.inputs["touchdown_angle"],
            {
                k: v
                for k, v in r.inputs.items()
                if k in ("ground_height", "decompression_stiffness", "liftoff_length")
            },
        ),
    )
    if kind == "callable":  # the control sees the start event of its stride
        assert [i for i, _ in calls] == list(range(len(calls)))
        for i, apex in calls:
            n_ok_before = sum(r.ok for r in run.results[:i])
            assert apex == run.events[n_ok_before], (i, apex)


@budget(200)
@given(
    n=st.one_of(
        st.integers(1, 4),
        st.sampled_from([0, -1, 2.0, "3", None, True, np.int64(3), np.int32(2), [3]]),
    ),
    ya=maybe_hostile(floats(1.15, 1.75)),
    va=maybe_hostile(floats(1.0, 5.0)),
    control=st.one_of(
        maybe_hostile(floats(0.0, 0.5)),
        st.lists(floats(0.0, 0.5), max_size=5),
        st.lists(maybe_hostile(floats(0.0, 0.5)), max_size=5),
        st.sampled_from(
            [
                np.array(0.2),
                np.zeros((4, 2)),
                np.full(4, 0.2),
                {},
                {"touchdown_angle": 0.2, "foo": 1.0},
                {"touchdown_angle": "x"},
            ]
        ),
    ),
    terrain=st.one_of(
        st.none(),
        st.none(),
        st.lists(maybe_hostile(floats(-0.1, 0.1)), max_size=5),
        st.sampled_from([5, "abc", np.zeros(4), [None] * 4]),
    ),
    method=method_strategy(slipoc.SLIP.METHODS),
)
def test_slip_simulate_refuses_invalid_arguments_before_running(
    n, ya, va, control, terrain, method
):
    """Only SlipocErrors; arguments that are not the control's are refused up front.

    ``InvalidParameterError`` for a bad ``n_strides``, start apex, ``method`` or
    ``terrain`` (not a run that says ``control_failed``); a control that cannot
    supply its inputs may be refused or end the run as ``control_failed``.
    """
    leg = slipoc.SLIP(m=1, k=1000, l0=1, b=1)
    n_ok = is_int_ge1(n)
    terrain_ok = terrain is None or (
        isinstance(terrain, (list, tuple, np.ndarray))
        and (not isinstance(terrain, np.ndarray) or terrain.ndim == 1)
        and n_ok
        and len(terrain) >= n
        and all(bounded(h) for h in list(terrain)[:n])
    )
    args_bad = not (
        n_ok
        and bounded(ya, 0.0, low_open=True)
        and bounded(va, 0.0)
        and terrain_ok
        and method_ok(method, leg.METHODS)
    )
    run, err = call(leg.simulate, n, ya, va, control, terrain=terrain, method=method)
    if args_bad:
        assert isinstance(err, slipoc.InvalidParameterError), (
            f"bad arguments n={n!r} ya={ya!r} va={va!r} terrain={terrain!r} method={method!r}"
            f" gave {'a run: ' + run.status + ' ' + run.reason if err is None else err!r}"
        )
        return
    if err is not None:
        assert isinstance(err, slipoc.InvalidParameterError)
        return
    assert run.status in STATUSES
    assert len(run.results) <= int(n)
    if run.status == "control_failed":
        assert run.error is not None
    for r in run.results:
        check_stride(
            r,
            leg,
            r.inputs["apex_height"],
            r.inputs["apex_speed"],
            r.inputs["touchdown_angle"],
            precise=False,
        )


# =====================================================================================
# 5. BSLIP: step, double_stance, neutral_angle, simulate
# =====================================================================================


#: The numerical domain of the spring-leg models (docs/conventions.md): every dimensional
#: input of magnitude at most 1e9 (SI), a positive parameter (a stiffness) at least 1e-9.
DOMAIN_MAX, DOMAIN_MIN = 1e9, 1e-9


def in_domain(v, low=-DOMAIN_MAX, high=DOMAIN_MAX, low_open=False) -> bool:
    """A finite real number in the interval intersected with [-1e9, 1e9]."""
    return verdict(v, max(low, -DOMAIN_MAX), min(high, DOMAIN_MAX), low_open)


@budget(250)
@given(
    w=walkers(),
    y=maybe_hostile(floats(0.9, 1.0)),
    v=maybe_hostile(floats(0.5, 1.5)),
    th=maybe_hostile(floats(0.1, 0.5)),
    vy=st.one_of(st.just(0.0), maybe_hostile(floats(-0.1, 0.1))),
    method=method_strategy(slipoc.BSLIP.METHODS),
    su=st.one_of(st.none(), st.none(), maybe_hostile(floats(10000.0, 30000.0))),
    mpt=st.one_of(st.none(), st.none(), maybe_hostile(floats(0.2, 2.0))),
)
def test_step_refuses_exactly_the_invalid_arguments(w, y, v, th, vy, method, su, mpt):
    bad = not (
        method_ok(method, w.METHODS)
        and verdict(y, w.collapse_length, w.l0, True)
        and in_domain(v, 0.0, low_open=True)
        and verdict(th, 0.0, PI2, True, True)
        and in_domain(vy)
        and (su is None or in_domain(su, DOMAIN_MIN))
        and (mpt is None or in_domain(mpt, 0.0, low_open=True))
    )
    if not bad:
        bad = _walking_refuses(w, method, su)
    s = expect(w.step, bad, y, v, th, vy, method, stiffness_update=su, max_phase_time=mpt)
    if s is not None:
        assert isinstance(s, slipoc.StepResult)
        check_step(s, w, as_real(y), as_real(v), as_real(th), as_real(vy), precise=False)


@budget(300)
@given(case=walking_steps(), dense=st.booleans())
def test_ok_steps_keep_their_invariants(case, dense):
    w, y, v, th, vy, method, opt = case
    refused = _walking_refuses(w, method, opt.get("stiffness_update"))
    s = expect(w.step, refused, y, v, th, vy, method, dense=dense and method == "exact", **opt)
    if s is None:
        return
    note(f"status={s.status} reason={s.reason}")
    check_step(s, w, y, v, th, vy, opt, precise=True)
    if s.ok and dense and method == "exact":
        check_step_trajectory(s, w)


@budget(60)
@given(
    w=walkers(),
    method=st.sampled_from(slipoc.BSLIP.METHODS),
    outcome=st.sampled_from(
        ["raise", "nan", "negative", "zero", "str", "none", "list", "huge", "tiny", "ok"]
    ),
)
def test_a_stiffness_update_callable_gives_a_status_not_a_crash(w, method, outcome):
    y, v = 0.97, 1.0
    th = 0.27

    def update(state):
        if outcome == "raise":
            raise UserBug("user code")
        return {
            "nan": math.nan,
            "negative": -w.k,
            "zero": 0.0,
            "str": "1e4",
            "none": None,
            "list": [w.k],
            "huge": 1e300,
            "tiny": 1e-300,
            "ok": 1.05 * w.k,
        }[outcome]

    try:
        s, err = call(w.step, y, v, th, 0.0, method, stiffness_update=update)
    except AssertionError as e:
        if outcome == "raise" and isinstance(e.__cause__, UserBug):
            return  # the user's own exception may propagate from step() itself
        raise
    if s is not None:
        check_step(s, w, y, v, th, precise=False)
        if outcome in ("nan", "negative", "zero", "str", "none", "list") and s.virtual_bottom:
            assert not s.ok, f"an unusable stiffness update {outcome!r} gave an ok step"
    # In simulate the update is part of the control: a failure ends the run, kept.
    run, err = call(
        w.simulate, 2, y, v, {"touchdown_angle": th, "stiffness_update": update}, method=method
    )
    assert err is None or isinstance(err, slipoc.InvalidParameterError)
    if run is not None:
        assert run.status in STATUSES
        if outcome == "raise" and run.results == [] and run.status != "ok":
            assert run.status == "control_failed"


def _walking_refuses(w, method, su):
    """The documented refusals of valid-looking walking inputs (damping limits)."""
    ks = [w.k] + ([as_real(su)] if su is not None and not callable(su) else [])
    if method == "exact":
        return any(zeta(w.b, w.m, k) > w.MAX_EXACT_DAMPING_RATIO for k in ks)
    return (
        (method == "pb" and w.b > 0.0)
        or callable(su)
        or any(math.sqrt(2.0) * zeta(w.b, w.m, k) >= 1.0 for k in ks)
    )


@st.composite
def double_stance_inputs(draw):
    """State and feet around valid touchdowns, with hostile entries sometimes."""
    x_f = draw(floats(0.2, 0.9))
    xs = draw(floats(-0.2, 1.1))
    y = draw(floats(0.3, 1.05))
    state = [xs, y, draw(floats(0.3, 1.5)), draw(floats(-0.5, 0.3))]
    feet = [0.0, x_f]
    if draw(st.integers(0, 2)) == 0:
        i = draw(st.integers(0, 3))
        state[i] = draw(hostile_scalars())
    if draw(st.integers(0, 3)) == 0:
        feet[draw(st.integers(0, 1))] = draw(hostile_scalars())
    shape = draw(
        st.sampled_from(["tuple", "list", "array", "event", "short", "long", "none", "dict", "str"])
    )
    if shape == "list":
        state = list(state)
    elif shape == "array":
        state = (
            np.array(state, dtype=object)
            if any(as_real(v) is None for v in state)
            else np.array(state, dtype=float)
        )
    elif shape == "event" and all(as_real(v) is not None for v in state):
        state = EventState(0.0, *map(float, state))
    elif shape == "short":
        state = tuple(state[:3])
    elif shape == "long":
        state = tuple(state) + (0.0,)
    elif shape == "none":
        state = None
    elif shape == "dict":
        state = dict(zip("abcd", state, strict=False))
    elif shape == "str":
        state = "0.1,0.9,1,0"
    else:
        state = tuple(state)
    feet = draw(
        st.sampled_from(
            [
                tuple(feet),
                list(feet),
                None,
                (feet[0],),
                "ab",
                tuple(feet) + (1.0,),
                tuple(feet),
                tuple(feet),
            ]
        )
    )
    return state, feet


@budget(300)
@given(w=walkers(), io=double_stance_inputs(), method=st.sampled_from(slipoc.BSLIP.METHODS))
@example(
    w=slipoc.BSLIP(80, 20000, 1), io=((0.2, 0.95, 1.0, -0.1), (0.0, 10.0)), method="exact"
).via("issue 9: feet 10 m apart")
def test_double_stance_refuses_exactly_the_invalid_touchdowns(w, io, method):
    state, feet = io
    if isinstance(state, EventState):
        vals = [state.x, state.y, state.dx, state.dy]
    elif (
        isinstance(state, (tuple, list, np.ndarray))
        and len(state) == 4
        and (not isinstance(state, np.ndarray) or state.ndim == 1)
    ):
        vals = list(state)
    else:
        vals = None
    fv = list(feet) if isinstance(feet, (tuple, list)) and len(feet) == 2 else None
    bad = vals is None or fv is None or not all(in_domain(v) for v in vals + fv)
    if not bad:
        xs, ys = float(vals[0]), float(vals[1])
        xh, xf = map(float, fv)
        lengths = [math.hypot(xs - xh, ys), math.hypot(xs - xf, ys)]
        bad = not (
            xh < xf and ys > 0 and all(w.collapse_length < L <= w.l0 * (1 + 1e-9) for L in lengths)
        ) or _walking_refuses(w, method, None)
        if any(
            abs(L - w.l0 * (1 + 1e-9)) < 1e-12 or abs(L - w.collapse_length) < 1e-12
            for L in lengths
        ):
            return  # on the boundary, to round-off
    s = expect(w.double_stance, bad, state, feet, method)
    if s is None:
        return
    check_status(s)
    if s.ok:
        for name, ev in s.events().items():
            for key, val in {
                "t": ev.t,
                "x": ev.x,
                "y": ev.y,
                "dx": ev.dx,
                "dy": ev.dy,
                **dict(ev.extra),
            }.items():
                assert math.isfinite(float(val)), f"{name}.{key} = {val!r} in an ok DS"
            if name == "touchdown":  # the given state: dx = 0 may start a valid stance
                assert ev.dx >= 0.0, f"ok double stance with dx = {ev.dx!r} at touchdown"
            else:
                assert ev.dx > 0.0, f"ok double stance with dx = {ev.dx!r} at {name}"
        assert s.liftoff is not None and s.liftoff.t > s.touchdown.t
        assert s.x_hind < s.x_fore


@budget(10)
@given(w=walkers(damped=True), y=floats(0.93, 1.0), v=floats(0.7, 1.3))
def test_the_walking_neutral_angle_gives_a_symmetric_lossless_step(w, y, v):
    th = expect(w.neutral_angle, False, y, v, n_scan=24)
    assert isinstance(th, float)
    if math.isnan(th):
        return
    lossless = w.lossless()
    s = lossless.step(y, v, th)
    check_step(s, lossless, y, v, th)
    assert s.ok, f"the neutral angle {th} gives {s.status}: {s.reason}"
    assert abs(s.midpoint.dy) < 1e-7 and abs(s.vlo_next.y - y) < 1e-7


@budget(100)
@given(
    y=maybe_hostile(floats(0.9, 1.0)),
    v=maybe_hostile(floats(0.5, 1.5)),
    n_scan=st.one_of(st.just(8), st.integers(-2, 10), st.sampled_from(WRONG_TYPES)),
    theta_max=st.one_of(st.just(1.2), maybe_hostile(floats(0.3, 1.4))),
)
def test_walking_neutral_angle_refuses_exactly_the_invalid_arguments(y, v, n_scan, theta_max):
    w = slipoc.BSLIP(m=80, k=20000, l0=1)
    bad = not (
        verdict(y, w.collapse_length, w.l0, True)
        and in_domain(v, 0.0, low_open=True)
        and is_int_ge1(n_scan)
        and n_scan >= 2
        and verdict(theta_max, 0.0, PI2, True, True)
    )
    out = expect(w.neutral_angle, bad, y, v, n_scan=n_scan, theta_max=theta_max)
    if out is not None:
        assert isinstance(out, float) and (math.isnan(out) or 0 < out < PI2)


@budget(30)
@given(
    data=st.data(),
    w=walkers(),
    n=st.integers(1, 5),
    y=floats(0.95, 1.0),
    v=floats(0.8, 1.2),
    kind=st.sampled_from(["callable", "number", "list", "dict"]),
    stop_on_failure=st.booleans(),
)
def test_bslip_simulate_keeps_the_steps_finished_before_a_failure(
    data, w, n, y, v, kind, stop_on_failure
):
    angle = floats(0.2, 0.35)
    if kind == "callable":
        plan = data.draw(control_plans(n, angle))

        def ctl(i, vlo):
            p = plan[i]
            if p == "bad_kd":
                return {"touchdown_angle": 0.25, "stiffness_update": "stiff"}
            return _failing_value(p) if isinstance(p, str) else p
    elif kind == "number":
        plan = [data.draw(angle)] * n
        ctl = plan[0]
    elif kind == "dict":
        plan = [data.draw(angle)] * n
        ctl = {"touchdown_angle": plan[0]}
    else:
        plan = [data.draw(angle) for _ in range(n)]
        ctl = plan
    run, err = call(w.simulate, n, y, v, ctl, stop_on_failure=stop_on_failure)
    assert err is None, f"a valid simulate raised {type(err).__name__}: {err}"
    check_run(
        run,
        n,
        plan,
        "step",
        stop_on_failure,
        lambda r: check_step(
            r,
            w,
            r.inputs.get("vlo_height", math.nan),
            r.inputs.get("vlo_speed", math.nan),
            r.inputs.get("touchdown_angle", math.nan),
            precise=False,
        ),
    )


@budget(100)
@given(
    n=st.one_of(st.integers(1, 3), st.sampled_from([0, -1, 2.0, "3", None, True, np.int64(3)])),
    y=maybe_hostile(floats(0.9, 1.0)),
    v=maybe_hostile(floats(0.5, 1.5)),
    vy=st.one_of(st.just(0.0), maybe_hostile(floats(-0.1, 0.1))),
    control=st.one_of(maybe_hostile(floats(0.2, 0.3)), st.lists(floats(0.2, 0.3), max_size=4)),
    method=method_strategy(slipoc.BSLIP.METHODS),
)
def test_bslip_simulate_refuses_invalid_arguments_before_running(n, y, v, vy, control, method):
    w = slipoc.BSLIP(m=80, k=20000, l0=1)
    args_bad = not (
        is_int_ge1(n)
        and verdict(y, w.collapse_length, w.l0, True)
        and in_domain(v, 0.0, low_open=True)
        and in_domain(vy)
        and method_ok(method, w.METHODS)
    )
    run, err = call(w.simulate, n, y, v, control, vlo_vertical_speed=vy, method=method)
    if args_bad:
        assert isinstance(err, slipoc.InvalidParameterError), (
            f"bad arguments n={n!r} y={y!r} v={v!r} vy={vy!r} method={method!r} gave "
            f"{'a run: ' + run.status + ' ' + run.reason if err is None else repr(err)}"
        )
        return
    if err is None:
        assert run.status in STATUSES and len(run.results) <= int(n)


# =====================================================================================
# 6. ActuatedSLIP
# =====================================================================================


@budget(100)
@given(
    m=maybe_hostile(floats(50.0, 100.0)),
    k=maybe_hostile(floats(5000.0, 20000.0)),
    l0=maybe_hostile(floats(0.8, 1.2)),
    g=maybe_hostile(st.just(9.81)),
    w_max=st.one_of(st.just(2 * math.pi), maybe_hostile(floats(1.0, 20.0))),
    takeoff=method_strategy(["vertical_force", "axial_force", "planned"]),
    collapse=st.one_of(st.none(), maybe_hostile(floats(0.01, 0.3))),
)
def test_actuated_constructor_refuses_exactly_the_invalid_parameters(
    m, k, l0, g, w_max, takeoff, collapse
):
    bad = not (
        positive(m)
        and positive(k)
        and positive(l0)
        and positive(g)
        and positive(w_max)
        and method_ok(takeoff, ("vertical_force", "axial_force", "planned"))
    )
    if not bad and collapse is not None:
        bad = not verdict(collapse, 0.0, float(l0), True, True)
    a = expect(slipoc.ActuatedSLIP, bad, m, k, l0, g, w_max, takeoff, collapse_length=collapse)
    if a is not None:
        assert np.allclose(a.params, [as_real(v) for v in (m, k, l0, g)])


def _law(kind):
    """Stance / flight laws of every documented form, and broken ones."""
    return {
        "none": None,
        "zero_pair": (0.0, 0.0),
        "poly": PolynomialLaw((0.0, 0.0)),
        "const_flight": 1.0,
        "callable_flight": (lambda t, f: 0.5),
        "callable_stance": (lambda t, s: (0.0, 0.0)),
        "raise": (lambda t, s: (_ for _ in ()).throw(UserBug("law"))),
        "nan": (lambda t, s: (math.nan, 0.0)),
        "str": (lambda t, s: "ab"),
        "triple": (lambda t, s: (0.0, 0.0, 0.0)),
        "scalar_stance": (lambda t, s: 0.0),
        "none_out": (lambda t, s: None),
        "bad_pair": ("a", None),
        "np2d": np.zeros((2, 2)),
        "nan_number": math.nan,
    }[kind]


LAW_KINDS = [
    "none",
    "zero_pair",
    "poly",
    "const_flight",
    "callable_flight",
    "callable_stance",
    "raise",
    "nan",
    "str",
    "triple",
    "scalar_stance",
    "none_out",
    "bad_pair",
    "np2d",
    "nan_number",
]


@st.composite
def actuated_initial_states(draw):
    kind = draw(
        st.sampled_from(
            [
                "apex",
                "flight",
                "stance",
                "dict_apex",
                "dict_flight",
                "dict_stance",
                "dict_missing",
                "dict_unknown",
                "none",
                "tuple",
                "str",
            ]
        )
    )
    y, v, th = (
        draw(maybe_hostile(floats(0.95, 1.3))),
        draw(maybe_hostile(floats(1.0, 5.0))),
        draw(maybe_hostile(floats(-0.2, 0.6))),
    )
    if kind == "apex":
        return FlightState.apex(y, v, th)
    if kind == "flight":
        return FlightState(0.0, y, v, draw(maybe_hostile(floats(-1.0, 1.0))), th)
    if kind == "stance":
        return StanceState(
            th,
            draw(maybe_hostile(floats(-3.0, 0.0))),
            draw(maybe_hostile(floats(0.8, 1.0))),
            draw(maybe_hostile(floats(-1.0, 0.0))),
        )
    if kind == "dict_apex":
        return {"apex_height": y, "apex_speed": v, "theta": th}
    if kind == "dict_flight":
        return {"x": 0.0, "y": y, "dx": v, "dy": 0.0, "theta": th}
    if kind == "dict_stance":
        return {"theta": th, "thetadot": -2.0, "l": 0.95, "ldot": -0.5}
    if kind == "dict_missing":
        return draw(st.sampled_from([{"apex_height": y}, {"l": 0.9}, {"y": y}, {}]))
    if kind == "dict_unknown":
        return (
            {"apex_height": y, "apex_speed": v, "foo": 1.0}
            if draw(st.booleans())
            else {"height": y}
        )
    return {"none": None, "tuple": (0.0, y, v, 0.0, th), "str": "apex"}[kind]


def _initial_bad(s, a):
    """True if ``s`` is not a valid initial state (independently of slipoc's checks)."""
    if isinstance(s, dict):
        keys = set(s)
        if "apex_height" in keys:
            if not keys <= {"apex_height", "apex_speed", "theta"} or "apex_speed" not in keys:
                return True
            s = FlightState.apex(s["apex_height"], s["apex_speed"], s.get("theta", 0.0))
        elif "l" in keys:
            if keys != {"theta", "thetadot", "l", "ldot"} and keys != {
                "theta",
                "thetadot",
                "l",
                "ldot",
                "foot_x",
            }:
                return True
            s = StanceState(**s)
        else:
            if not {"x", "y", "dx", "dy"} <= keys <= {"x", "y", "dx", "dy", "theta"}:
                return True
            s = FlightState(**s)
    if isinstance(s, FlightState):
        return not (
            all(bounded(getattr(s, n)) for n in ("x", "dx", "dy", "theta")) and positive(s.y)
        )
    if isinstance(s, StanceState):
        return not (
            all(bounded(getattr(s, n)) for n in ("thetadot", "ldot", "foot_x"))
            and bounded(s.theta, -PI2, PI2, True, True)
            and bounded(s.l, a.collapse_length, low_open=True)
        )
    return True


@budget(120)
@given(
    s0=actuated_initial_states(),
    stance=st.sampled_from(LAW_KINDS),
    flight=st.sampled_from(LAW_KINDS),
    form=st.sampled_from(["dict", "pair", "object", "none", "bad_dict", "triple", "number"]),
    t_final=st.one_of(st.just(0.5), maybe_hostile(floats(0.05, 0.6))),
    mode=method_strategy(["exact", "zoh"]),
    period=st.one_of(st.just(1e-3), maybe_hostile(floats(2e-4, 0.05))),
    takeoff=st.one_of(st.none(), method_strategy(["vertical_force", "axial_force", "planned"])),
    stance_time=st.one_of(
        st.none(),
        maybe_hostile(floats(0.05, 0.5)),
        st.sampled_from(["raise", "str", "nan", "neg", "ok"]),
    ),
    stop_at=st.one_of(st.none(), method_strategy(["touchdown", "takeoff", "apex"])),
    stop_count=st.one_of(st.just(1), st.integers(-1, 3), st.sampled_from(WRONG_TYPES)),
    max_events=st.one_of(st.just(10_000), st.integers(-1, 6), st.sampled_from(WRONG_TYPES)),
)
def test_actuated_simulate_raises_only_slipoc_errors(
    s0,
    stance,
    flight,
    form,
    t_final,
    mode,
    period,
    takeoff,
    stance_time,
    stop_at,
    stop_count,
    max_events,
):
    a = slipoc.ActuatedSLIP(m=80, k=11000, l0=1)
    st_fn = {
        "raise": lambda t, s: (_ for _ in ()).throw(UserBug("T_S")),
        "str": lambda t, s: "0.2",
        "nan": lambda t, s: math.nan,
        "neg": lambda t, s: -0.1,
        "ok": lambda t, s: 0.25,
    }
    ts = st_fn.get(stance_time, stance_time) if isinstance(stance_time, str) else stance_time
    laws = (_law(stance), _law(flight))
    control = {
        "dict": {"stance": laws[0], "flight": laws[1]},
        "pair": laws,
        "object": type(
            "Ctl",
            (),
            {
                "stance": staticmethod(laws[0]) if callable(laws[0]) else laws[0],
                "flight": staticmethod(laws[1]) if callable(laws[1]) else laws[1],
            },
        )(),
        "none": None,
        "bad_dict": {"stance": laws[0], "swing": laws[1]},
        "triple": (laws[0], laws[1], None),
        "number": 0.5,
    }[form]
    zoh = isinstance(mode, str) and mode == "zoh"
    tf, per = as_real(t_final), as_real(period)
    # ZOH needs t_final / control_period samples: more than MAX_CONTROL_SAMPLES is refused
    # (test_a_tiny_control_period_does_not_hang); a valid but slow count is cut to 1e4.
    too_many = zoh and positive(t_final) and positive(period) and tf / per > MAX_SAMPLES
    if zoh and positive(t_final) and positive(period) and 1e4 < tf / per <= MAX_SAMPLES:
        period = tf / 1e4
    if tf is not None and tf > 2.0 and is_int_ge1(max_events):
        max_events = min(int(max_events), 12)  # a periodic hop would run to 10,000 events
    args_bad = not (
        positive(t_final)
        and method_ok(mode, ["exact", "zoh"])
        and positive(period)
        and not too_many
        and (takeoff is None or method_ok(takeoff, ["vertical_force", "axial_force", "planned"]))
        and (stop_at is None or method_ok(stop_at, ["touchdown", "takeoff", "apex"]))
        and is_int_ge1(stop_count)
        and is_int_ge1(max_events)
        and not _initial_bad(s0, a)
        and form not in ("bad_dict", "triple", "number")
    )
    r, err = call(
        a.simulate,
        s0,
        control,
        t_final,
        mode=mode,
        control_period=period,
        stance_time=ts,
        takeoff=takeoff,
        stop_at=stop_at,
        stop_count=stop_count,
        max_events=max_events,
    )
    if args_bad:
        assert isinstance(err, slipoc.InvalidParameterError), (
            f"invalid arguments accepted: {r.status if r else r}"
        )
        return
    if r is None:
        return  # a law or stance time refused with a named error
    check_actuated_run(r, a, as_real(t_final))


def check_actuated_run(r, a, t_final, *, conservative=False):
    check_status(r)
    ev = r.events
    assert ev and ev[0].kind == "start" and ev[0].t == 0.0
    ts = [e.t for e in ev]
    assert all(t1 >= t0 for t0, t1 in zip(ts, ts[1:], strict=False)), "events out of time order"
    assert ts[-1] <= t_final * (1 + 1e-12)
    if r.ok:
        for e in ev:
            for key, val in {
                "t": e.t,
                "x": e.x,
                "y": e.y,
                "dx": e.dx,
                "dy": e.dy,
                **dict(e.extra),
            }.items():
                assert math.isfinite(float(val)), f"{e.kind}.{key} = {val!r} in an ok run"
    for e in r.of_kind("touchdown"):
        assert e.dy < 0.0, "touchdown with the mass rising"
        assert abs(e.y - a.l0 * math.cos(e.theta)) < 1e-8, "touchdown with the foot off the ground"
    for e in r.of_kind("takeoff"):
        assert e.dy > 0.0, "take-off with the mass descending"
    for e in r.of_kind("apex"):
        assert abs(e.dy) < 1e-8
    n_td = len(r.of_kind("touchdown"))
    assert len(r.foot_positions) in (n_td, n_td + 1)
    if conservative:
        e0 = ev[0].E
        for e in ev:
            assert math.isclose(e.E, e0, rel_tol=1e-7), f"energy {e.E} != {e0} at {e.kind}"


@budget(40)
@given(
    y=floats(0.95, 1.3),
    v=floats(1.0, 5.0),
    th=floats(-0.2, 0.6),
    w=st.one_of(st.none(), floats(-3.0, 3.0)),
    t_final=floats(0.2, 1.5),
    mode=st.sampled_from(["exact", "zoh"]),
    takeoff=st.sampled_from(["vertical_force", "axial_force"]),
    stop_at=st.sampled_from([None, "touchdown", "takeoff", "apex"]),
)
def test_passive_actuated_runs_conserve_energy_and_keep_their_events(
    y, v, th, w, t_final, mode, takeoff, stop_at
):
    a = slipoc.ActuatedSLIP(m=80, k=11000, l0=1)
    control = None if w is None else {"flight": w}
    r = expect(
        a.simulate,
        False,
        FlightState.apex(y, v, th),
        control,
        t_final,
        mode=mode,
        takeoff=takeoff,
        stop_at=stop_at,
    )
    check_actuated_run(r, a, t_final, conservative=True)
    if r.ok and stop_at is not None and r.final.t < t_final:
        assert len(r.of_kind(stop_at)) == 1


@budget(150)
@given(
    th=floats(-1.0, 1.0),
    thd=floats(-5.0, 5.0),
    l=floats(0.3, 1.2),
    ld=floats(-3.0, 3.0),
    foot=floats(-2.0, 2.0),
    u1=floats(-0.1, 0.1),
    u2=floats(-50.0, 50.0),
)
def test_actuated_maps_round_trip(th, thd, l, ld, foot, u1, u2):
    a = slipoc.ActuatedSLIP(m=80, k=11000, l0=1)
    s = StanceState(th, thd, l, ld, foot)
    flat = a.flat_from_state(s, (u1, u2))
    assert all(math.isfinite(v) for v in flat.__dict__.values())
    inv = a.state_from_flat(flat, foot)
    got = [inv.state.theta, inv.state.thetadot, inv.state.l, inv.state.ldot, *inv.input]
    assert np.allclose(got, [th, thd, l, ld, u1, u2], rtol=1e-8, atol=1e-8), (got, s)
    back = a.to_stance(a.to_flight(s), foot_x=foot)
    assert np.allclose(
        [back.theta, back.thetadot, back.l, back.ldot], [th, thd, l, ld], rtol=1e-9, atol=1e-9
    )
    for e in (a.energy(s, (u1, u2)), a.energy(a.to_flight(s))):
        assert math.isfinite(e)


@budget(150)
@given(
    method=st.sampled_from(
        ["flat_from_state", "state_from_flat", "to_stance", "to_flight", "energy", "flat_plan"]
    ),
    arg=st.one_of(
        st.sampled_from(WRONG_TYPES),
        hostile_scalars(),
        st.sampled_from(
            [
                StanceState(0.1, 0.0, 0.9, 0.0),
                StanceState(math.nan, 0.0, 0.9, 0.0),
                StanceState("a", 0.0, 0.9, 0.0),
                FlightState(0.0, 1.0, 2.0, 0.0, 0.1),
                FlightState(None, 1.0, 2.0, 0.0, 0.1),
                FlatOutputs(0.0, 0.9, 1.0, 0.0, 0.0, -9.81),
                FlatOutputs(0.0, math.inf, 1.0, 0.0, 0.0, -9.81),
                (0.0, 0.9, 0.0, 0.0),
                [0.9, 0.0, 1.0],
            ]
        ),
    ),
    extra=st.one_of(
        st.none(), hostile_scalars(), st.sampled_from([(0.0, 0.0), "ab", [1.0, 2.0, 3.0]])
    ),
)
def test_actuated_maps_raise_only_slipoc_errors(method, arg, extra):
    a = slipoc.ActuatedSLIP(m=80, k=11000, l0=1)
    f = getattr(a, method)
    if method == "to_flight":
        args = (arg,)
    elif method == "flat_plan":
        args = (arg, extra)
    else:
        args = (arg,) if extra is None else (arg, extra)
    out, err = call(f, *args)
    if err is None and method != "flat_plan":
        # Whatever came back is finite numbers: a NaN or inf input is refused, not mapped.
        fields = (
            [out]
            if isinstance(out, float)
            else [
                v
                for part in (
                    out if isinstance(out, tuple) and not hasattr(out, "__dict__") else (out,)
                )
                for v in np.ravel(
                    list(vars(part).values()) if hasattr(part, "__dict__") else list(part)
                )
            ]
        )
        for v in fields:
            assert as_real(v) is not None, f"{method}{args!r} returned {out!r}"


def test_a_tiny_control_period_does_not_hang():
    """ZOH with control_period = 1e-300 would need 1e299 samples: refuse or bound it."""
    a = slipoc.ActuatedSLIP(m=80, k=11000, l0=1)

    def alarm(*_):
        raise TimeoutError(
            "ActuatedSLIP.simulate(mode='zoh', control_period=1e-300) still running after 5 s"
        )

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(5)
    try:
        r, err = call(
            a.simulate,
            FlightState.apex(1.02, 4.5, 0.3),
            None,
            0.5,
            mode="zoh",
            control_period=1e-300,
        )
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert err is not None or r.status in STATUSES


# =====================================================================================
# 7. Sweeps: an error leaves the output folder as it was
# =====================================================================================


def snapshot(folder: pathlib.Path):
    """Every path under ``folder`` with its bytes (None if the folder does not exist)."""
    if not folder.exists():
        return None
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else "<dir>")
        for p in sorted(folder.rglob("*"))
    }


def tiny_cases(k=1000.0, n_h=2, n_v=1, n_th=2):
    return sw.grid(
        m=[1.0],
        k=[k],
        l0=[1.0],
        b=[0.5],
        apex_height=np.linspace(1.2, 1.5, n_h),
        apex_speed=np.linspace(2.0, 3.0, n_v),
        touchdown_angle=np.linspace(0.1, 0.3, n_th),
    )


def user_failing_row(case):
    """A module-level row function with a bug of its own (the user's exception)."""
    raise UserBug(f"the user's row function failed on {case['apex_height']}")


FOLDER_STATES = ["absent", "empty", "foreign", "same_complete", "other_complete", "file"]
SWEEP_BREAKS = [
    "none",
    "workers",
    "chunk_size",
    "lambda",
    "not_callable",
    "missing_key",
    "nan_case",
    "negative_k",
    "unequal",
    "empty",
    "strings",
    "not_mapping",
    "empty_out",
    "ragged",
    "user_error",
    "out_not_a_path",
]


def _prepare(folder: pathlib.Path, state: str):
    base = tiny_cases()
    if state == "empty":
        folder.mkdir()
    elif state == "foreign":
        folder.mkdir()
        (folder / "notes.txt").write_text("the user's own file\n")
    elif state == "same_complete":
        sw.sweep(stride_row, base, out=folder, workers=1, chunk_size=2, progress=False)
    elif state == "other_complete":
        sw.sweep(
            stride_row, tiny_cases(k=1500.0), out=folder, workers=1, chunk_size=2, progress=False
        )
    elif state == "file":
        folder.write_text("not a folder")
    return base


@budget(60)
@given(
    state=st.sampled_from(FOLDER_STATES),
    brk=st.sampled_from(SWEEP_BREAKS),
    workers=st.sampled_from([0, -1, "two", 1.5, True, np.float64(1.0), [1]]),
    chunk=st.sampled_from([0, -2, "a", 2.5, True, None, np.float64(2.0)]),
)
def test_a_sweep_that_raises_leaves_the_folder_as_it_was(state, brk, workers, chunk):
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp) / "out"
        cases = _prepare(folder, state)
        kw = {"workers": 1, "chunk_size": 2, "progress": False, "out": folder}
        row = stride_row
        if brk == "workers":
            kw["workers"] = workers
        elif brk == "chunk_size":
            kw["chunk_size"] = chunk
        elif brk == "lambda":
            row = lambda case: stride_row(case)  # noqa: E731 - refused on purpose
        elif brk == "not_callable":
            row = "stride_row"
        elif brk == "missing_key":
            cases = {k: v for k, v in cases.items() if k != "b"}
        elif brk == "nan_case":
            cases = {**cases, "k": np.full(len(cases["k"]), math.nan)}
        elif brk == "negative_k":
            cases = {**cases, "k": np.full(len(cases["k"]), -1.0)}
        elif brk == "unequal":
            cases = {**cases, "b": np.zeros(len(cases["k"]) + 1)}
        elif brk == "empty":
            cases = {k: np.array([]) for k in cases}
        elif brk == "strings":
            cases = {**cases, "k": np.array(["stiff"] * len(cases["k"]))}
        elif brk == "not_mapping":
            cases = list(cases.values())
        elif brk == "ragged":
            cases = {**cases, "k": [[1.0, 2.0], [3.0]]}
        elif brk == "empty_out":
            kw["out"] = ""
        elif brk == "user_error":
            row = user_failing_row
        elif brk == "out_not_a_path":
            kw["out"] = 5
        before = (
            snapshot(folder)
            if folder.is_dir()
            else ("file", folder.read_bytes())
            if folder.exists()
            else None
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                res, err = call(sw.sweep, row, cases, **kw)
            except AssertionError as e:  # the user's own exception may come back as itself
                if not (brk == "user_error" and isinstance(e.__cause__, UserBug)):
                    raise
                res, err = None, e.__cause__
        after = (
            snapshot(folder)
            if folder.is_dir()
            else ("file", folder.read_bytes())
            if folder.exists()
            else None
        )
        must_fail = brk != "none" or state in ("foreign", "other_complete", "file")
        if must_fail:
            assert err is not None, f"sweep accepted {brk} into a {state} folder"
            if brk not in ("none", "empty_out", "user_error", "out_not_a_path") and state in (
                "absent",
                "empty",
            ):
                assert isinstance(err, slipoc.InvalidParameterError), repr(err)
            assert after == before, (
                f"{type(err).__name__} ({brk}, {state} folder) changed the folder: "
                f"{sorted(set(after or {}) ^ set(before or {}))}"
            )
            return
        assert err is None, f"a valid sweep into a {state} folder raised {err!r}"
        n = len(cases["k"])
        assert all(len(v) == n for v in res.values())
        assert set(res["status"]) <= set(STATUSES)
        for i in range(n):  # the rows are the API's strides
            s = slipoc.SLIP(cases["m"][i], cases["k"][i], cases["l0"][i], cases["b"][i]).stride(
                cases["apex_height"][i], cases["apex_speed"][i], cases["touchdown_angle"][i]
            )
            assert res["status"][i] == s.status
            assert np.array_equal(
                res["apex_y"][i], s.apex.y if s.apex else math.nan, equal_nan=True
            )
        again = sw.sweep(row, cases, **kw)  # resumes from the checkpoints
        for key in res:
            a, b = np.asarray(res[key]), np.asarray(again[key])
            assert a.dtype == b.dtype and (np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))


@budget(20)
@given(n_th=st.integers(2, 4), chunk=st.integers(1, 3), bad_at=st.integers(1, 7))
def test_a_sweep_failing_in_a_later_chunk_keeps_only_its_own_files(n_th, chunk, bad_at):
    cases = tiny_cases(n_th=n_th)
    n = len(cases["k"])
    assume(bad_at < n and bad_at >= chunk)  # not in the first chunk (checked before any work)
    cases["k"] = cases["k"].copy()
    cases["k"][bad_at] = -1.0
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp) / "out"
        for _attempt in range(2):  # the second run meets the first one's checkpoints
            _, err = call(
                sw.sweep, stride_row, cases, out=folder, workers=1, chunk_size=chunk, progress=False
            )
            assert isinstance(err, slipoc.InvalidParameterError), repr(err)
            listing = snapshot(folder) or {}
            outside = [
                p
                for p in listing
                if not (
                    p.startswith(".slipoc-partial")
                    or p.startswith("chunk_")
                    or p.startswith("manifest")
                )
            ]
            assert outside == [], f"files left by a failed sweep: {outside}"
            chunks = sorted(p for p in listing if p.startswith("chunk_"))
            assert len(chunks) <= bad_at // chunk, chunks


@budget(60)
@given(
    axes=st.dictionaries(
        st.sampled_from(["a", "b", "c"]),
        st.one_of(
            st.lists(floats(-1, 1), max_size=3), st.sampled_from(WRONG_TYPES), hostile_scalars()
        ),
        max_size=3,
    )
)
def test_grid_and_case_helpers_raise_only_slipoc_errors(axes):
    g, err = call(sw.grid, **axes)
    if g is None:
        assert isinstance(err, slipoc.InvalidParameterError)
        return
    finite = all(isinstance(v, list) for v in axes.values())
    if finite:
        assert len(g) == len(axes)
        assert sw.product_size(**axes) == (len(next(iter(g.values()))) if g else 1)
    call(sw.n_cases, g)


# =====================================================================================
# 8. Integers no float can hold
# =====================================================================================

HUGE_CASES = {
    "SLIP(m)": lambda: slipoc.SLIP(m=HUGE_INT, k=1000, l0=1),
    "SLIP(b)": lambda: slipoc.SLIP(m=1, k=1000, l0=1, b=HUGE_INT),
    "SLIP.stride(apex_speed)": lambda: slipoc.SLIP(1, 1000, 1).stride(1.3, HUGE_INT, 0.2),
    "SLIP.stride(ground_height)": lambda: slipoc.SLIP(1, 1000, 1).stride(
        1.3, 3.0, 0.2, ground_height=-HUGE_INT
    ),
    "SLIP.neutral_angle": lambda: slipoc.SLIP(1, 1000, 1).neutral_angle(HUGE_INT, 3.0),
    "SLIP.simulate": lambda: slipoc.SLIP(1, 1000, 1).simulate(2, 1.3, 3.0, HUGE_INT),
    "BSLIP(k)": lambda: slipoc.BSLIP(m=80, k=HUGE_INT, l0=1),
    "BSLIP.step(vlo_vertical_speed)": lambda: slipoc.BSLIP(80, 20000, 1).step(
        0.98, 1.0, 0.23, HUGE_INT
    ),
    "BSLIP.step(max_phase_time)": lambda: slipoc.BSLIP(80, 20000, 1).step(
        0.98, 1.0, 0.23, max_phase_time=HUGE_INT
    ),
    "ActuatedSLIP(g)": lambda: slipoc.ActuatedSLIP(80, 11000, 1, g=HUGE_INT),
    "ActuatedSLIP.simulate(t_final)": lambda: slipoc.ActuatedSLIP(80, 11000, 1).simulate(
        FlightState.apex(1.02, 4.5, 0.3), None, HUGE_INT
    ),
}


@pytest.mark.parametrize("where", sorted(HUGE_CASES))
def test_integers_too_large_for_a_float_are_refused(where):
    """10**400 is a Python int but no float: InvalidParameterError, not OverflowError."""
    expect(HUGE_CASES[where], True)


# =====================================================================================
# 9. Reproducers the fuzzing found (minimal; the fuzz tests above find them too)
# =====================================================================================


def test_a_vertical_hop_lifting_off_at_bottom_has_no_flight():
    """The commanded liftoff length is longer than the bottom length of a vertical hop.

    The leg lifts off at bottom, where dy = 0: no flight follows. The maps say
    ``no_flight``; the exact stride must not call round-off (dy = 6e-17) a flight.
    """
    leg = slipoc.SLIP(m=1, k=250, l0=1)
    statuses = {m: leg.stride(1.25, 0.0, 0.0, m, liftoff_length=0.8125).status for m in leg.METHODS}
    assert statuses == dict.fromkeys(leg.METHODS, "no_flight"), statuses


def test_a_walking_step_from_a_vlo_at_rest_length_rising_is_airborne():
    """At the VLO the stance leg is vertical with length y = l0 and the mass rises.

    The leg would have to pull (force -2.2 N, length 1.0002 m) to keep contact:
    the walker is airborne, as the maps say, not ``ok``.
    """
    w = slipoc.BSLIP(m=80, k=10000, l0=1)
    statuses = {m: w.step(1.0, 1.0, 0.5, 0.0625, m).status for m in w.METHODS}
    assert statuses == dict.fromkeys(w.METHODS, "airborne"), statuses


def test_a_stride_from_standstill_is_not_an_invalid_result():
    """apex_speed = 0 with the foot behind: the flight keeps dx = 0 exactly.

    The touchdown state comes out with dx = -1.1e-16 (round-off), which the
    invariant check turns into ``invalid_result``; 8 of 143 points of this grid.
    """
    leg = slipoc.SLIP(m=1, k=250, l0=1)
    bad = [
        (ya, th, s.reason)
        for ya in np.linspace(1.2, 1.7, 11)
        for th in np.linspace(-0.3, 0.3, 13)
        if (s := leg.stride(float(ya), 0.0, float(th))).status == "invalid_result"
    ]
    assert bad == [], bad[:3]


def test_the_walking_neutral_angle_is_a_root_not_a_jump():
    """The residual (midpoint dy) jumps where the midpoint leaves double stance.

    neutral_angle reports the jump at theta = 0.3972238 as a root; the step there
    crosses the midpoint with dy = 0.147 m/s, not 0.
    """
    w = slipoc.BSLIP(m=80, k=18308, l0=1)
    for th in w.neutral_angle(0.98046875, 0.75, all_roots=True):
        s = w.step(0.98046875, 0.75, th)
        assert s.ok and abs(s.midpoint.dy) < 1e-7, (th, s.status, s.midpoint.dy)


@pytest.mark.parametrize("va", [1e-38, 1e-20, 1e-16])
def test_a_tiny_forward_speed_with_the_foot_ahead_is_backward(va):
    """The leg pushes the mass back at once: ``backward``, as the maps say.

    The exact touchdown state has dx = -1.1e-16 (round-off of va), so the
    ``dx`` + to - watch never fires and the stride ends ``invalid_result``
    with dx = -3.05 m/s at the apex.
    """
    leg = slipoc.SLIP(m=1, k=250, l0=1)
    statuses = {m: leg.stride(1.5, va, 0.25, m).status for m in leg.METHODS}
    assert statuses == dict.fromkeys(leg.METHODS, "backward"), statuses


@pytest.mark.parametrize("cls", ["SLIP", "BSLIP"])
def test_a_run_that_goes_on_after_a_failure_reports_the_first_failure(cls):
    """``stop_on_failure=False``: ``run.status`` is the first failure's (Run's docstring).

    A control that fails later overwrites it with ``control_failed``.
    """
    if cls == "SLIP":
        model, start, bad_angle = slipoc.SLIP(m=1, k=1000, l0=1), (1.3, 3.0), 1.2
    else:
        model, start, bad_angle = slipoc.BSLIP(m=80, k=20000, l0=1), (1.0, 1.0), 0.25

    def control(i, state):
        if i == 0:
            return bad_angle
        raise UserBug("the user's control broke")

    run = model.simulate(2, *start, control, stop_on_failure=False)
    first = run.results[0].status
    assert first != "ok" and len(run.results) == 1
    assert run.status == first, (run.status, first, run.reason)


@pytest.mark.parametrize("form", ["callable", "dict", "sequence"])
def test_a_string_is_not_a_touchdown_angle(form):
    """A constant "0.25" is refused; the same string from a callable, dict or list is not."""
    leg = slipoc.SLIP(m=1, k=1000, l0=1)
    with pytest.raises(slipoc.InvalidParameterError):
        leg.simulate(2, 1.3, 3.0, "0.25")
    control = {
        "callable": lambda i, apex: "0.25",
        "dict": {"touchdown_angle": "0.25"},
        "sequence": ["0.25", "0.25"],
    }[form]
    run, err = call(leg.simulate, 2, 1.3, 3.0, control)
    assert err is not None or (run.status == "control_failed" and run.results == []), (
        f"{form} control '0.25' gave {run.status} with inputs {run.inputs}"
    )


@budget(100)
@given(
    h=maybe_hostile(floats(0.5, 2.0)),
    v=maybe_hostile(floats(0.0, 5.0)),
    vy=st.one_of(st.just(0.0), maybe_hostile(floats(-3.0, 3.0))),
    which=st.sampled_from(["SLIP.energy", "BSLIP.vlo_energy"]),
)
def test_the_energy_helpers_refuse_bad_states_and_match_the_definition(h, v, vy, which):
    """docs/conventions.md, Energies: flight E = m (dx^2 + dy^2)/2 + m g y; the VLO adds
    the stance spring k (l0 - y)^2 / 2. NaN, infinities and wrong types are refused."""
    leg = (
        slipoc.SLIP(m=1.5, k=1000, l0=1)
        if which == "SLIP.energy"
        else slipoc.BSLIP(m=80, k=20000, l0=1)
    )
    f = leg.energy if which == "SLIP.energy" else leg.vlo_energy
    ok = bounded if which == "SLIP.energy" else in_domain  # both: the numerical domain
    e = expect(f, not (ok(h) and ok(v) and ok(vy)), h, v, vy)
    if e is None:
        return
    h, v, vy = as_real(h), as_real(v), as_real(vy)
    expected = leg.m * (v**2 + vy**2) / 2 + leg.m * leg.g * h
    if which == "BSLIP.vlo_energy":
        expected += leg.k * (leg.l0 - h) ** 2 / 2
    assert math.isfinite(e) and math.isclose(e, expected, rel_tol=1e-12, abs_tol=1e-12)


@pytest.mark.parametrize("cls", ["SLIP", "BSLIP"])
def test_a_misspelt_control_key_is_not_ignored(cls):
    """{"decompresion_stiffness": ...} silently runs with the default stiffness."""
    if cls == "SLIP":
        model, start, u = (
            slipoc.SLIP(m=1, k=1000, l0=1),
            (1.3, 3.0),
            {"touchdown_angle": 0.2, "decompresion_stiffness": 1200.0},
        )
    else:
        model, start, u = (
            slipoc.BSLIP(m=80, k=20000, l0=1),
            (0.98, 1.0),
            {"touchdown_angle": 0.23, "stiffnes_update": 21000.0},
        )
    run, err = call(model.simulate, 2, *start, u)
    assert err is not None or (run.status == "control_failed" and run.results == []), (
        f"unknown control key accepted: {run.status}, inputs {run.inputs[0]}"
    )


@pytest.mark.parametrize(
    "state", [(0.125, 0.5, 0.0, -0.5), (0.125, 0.5, -1.0, 0.0)], ids=["from_rest", "backward"]
)
@pytest.mark.parametrize("method", ["exact", "um", "pb"])
def test_an_ok_double_stance_moves_forward(state, method):
    """The "um" map calls a double stance ok in which the mass moves backward
    (dx = -0.18 m/s at the virtual bottom, or -1 m/s at touchdown) and lifts off at
    9-12 m/s; the exact model says fore_liftoff. double_stance results are not
    passed through the invariant check that step() applies."""
    w = slipoc.BSLIP(m=80, k=10000, l0=1)
    s, err = call(w.double_stance, state, (0.0, 0.875), method)
    if s is None or not s.ok:
        return
    bad = {n: e.dx for n, e in s.events().items() if not (e.dx > 0 or n == "touchdown")}
    assert bad == {} and s.touchdown.dx >= 0, (s.status, {n: e.dx for n, e in s.events().items()})


def test_the_statuses_are_one_table():
    """slipoc.STATUSES is slipoc.results.STATUSES, every entry a non-empty text."""
    assert slipoc.STATUSES is STATUSES
    assert "ok" in STATUSES and all(isinstance(v, str) and v for v in STATUSES.values())
