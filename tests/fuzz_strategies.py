"""Hypothesis strategies and independent checks for the API fuzz tests (tests/test_fuzz_api.py).

Two kinds of values:

* **valid** draws from the domains of the seeds (Ankarali 2010 running: m = 1, l0 = 1,
  k in [250, 2000], damping ratio in [0, 0.5], apex height 1.15-1.75 m, speed
  1-5 m/s, touchdown angle -0.3..0.8 rad; Shahbazi 2017 walking: m = 80 kg, k in
  [10000, 30000] N/m, l0 = 1 m, VLO height 0.9-1.0 m, speed 0.5-1.5 m/s,
  angle 0.1-0.5 rad);
* **hostile** values for one scalar parameter: NaN, infinities, zero, signed
  tiny and huge numbers, integers too large for a float, wrong types (None,
  strings, lists, dicts, bools, complex, numpy arrays of the wrong shape).

:func:`verdict` decides, independently of slipoc's validation code, whether a
scalar is a finite real number inside an interval, so a test can say which
calls must be refused with :class:`slipoc.InvalidParameterError` and which must
return a result.

The invariant checks (:func:`check_stride`, :func:`check_step`, ...) re-derive
what docs/conventions.md promises of an ``ok`` result from its event states;
they do not call ``result.violations``.
"""

from __future__ import annotations

import math
import numbers
import os
import pickle

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import slipoc
from slipoc.results import STATUSES

# -- budgets ---------------------------------------------------------------------------

#: ``SLIPOC_FUZZ=long`` multiplies every example budget by 20 (a bug hunt);
#: ``SLIPOC_FUZZ=<number>`` by that number.
_FUZZ = os.environ.get("SLIPOC_FUZZ", "")
SCALE = 20.0 if _FUZZ == "long" else (float(_FUZZ) if _FUZZ.replace(".", "", 1).isdigit() else 1.0)


def budget(n: int) -> settings:
    """``settings`` with ``n`` examples (times :data:`SCALE`) and no deadline."""
    # One bug per test by default (shrinking several distinct bugs takes minutes on a
    # loaded machine); every distinct bug in a hunt.
    return settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        report_multiple_bugs=SCALE > 1,
        suppress_health_check=list(HealthCheck),
    )


# -- scalars ---------------------------------------------------------------------------

HUGE_INT = 10**400  # a Real that no float can hold

SPECIAL_NUMBERS = [
    math.nan,
    math.inf,
    -math.inf,
    0.0,
    -0.0,
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    5e-324,
    -5e-324,
    1.7976931348623157e308,
    -1.0,
    1,
    0,
    2**63,
    np.float64(math.nan),
    np.float32(1e30),
    np.int64(2**62),
]

WRONG_TYPES = [
    None,
    "1.0",
    "abc",
    "",
    b"1",
    [1.0],
    (1.0,),
    [],
    {"value": 1.0},
    {},
    True,
    False,
    1 + 1j,
    np.array([1.0, 2.0]),
    np.zeros((2, 2)),
    np.array([1.0]),
    np.array([]),
    np.array("1.0"),
    object(),
]


def hostile_scalars() -> st.SearchStrategy:
    """Any number (NaN, inf, 1e300, 5e-324, ...) or a wrong type.

    Integers too large for a float (:data:`HUGE_INT`) have their own test, so
    that this one bug does not hide the others from the shrinker.
    """
    return st.one_of(
        st.sampled_from(SPECIAL_NUMBERS),
        st.floats(),
        st.integers(-(2**64), 2**64),
        st.sampled_from(WRONG_TYPES),
    )


def maybe_hostile(valid: st.SearchStrategy, weight: int = 3) -> st.SearchStrategy:
    """``valid`` most of the time, else a hostile value (or ``valid`` wrapped by numpy)."""
    wrapped = valid.flatmap(
        lambda v: (
            st.sampled_from([np.float64(v), np.array(v)]) if isinstance(v, float) else st.just(v)
        )
    )
    return st.one_of(*([valid] * weight), wrapped, hostile_scalars())


def as_real(v):
    """``float(v)`` if ``v`` is a finite real number (a 0-d array of one counts), else None.

    Independent of slipoc.validation: bools, strings, sequences, complex numbers,
    arrays of another shape, NaN, infinities and integers no float can hold are
    not finite real numbers.
    """
    if isinstance(v, (bool, np.bool_)):
        return None
    if isinstance(v, np.ndarray):
        if v.shape != () or v.dtype.kind not in "iuf":
            return None
        v = v.item()
    if not isinstance(v, numbers.Real) or isinstance(v, bool):
        return None
    try:
        f = float(v)
    except (OverflowError, ValueError, TypeError):
        return None
    return f if math.isfinite(f) else None


def verdict(v, low=-math.inf, high=math.inf, low_open=False, high_open=False) -> bool:
    """True if ``v`` is a finite real number in the interval."""
    f = as_real(v)
    if f is None:
        return False
    if f < low or (low_open and f == low):
        return False
    if f > high or (high_open and f == high):
        return False
    return True


def positive(v) -> bool:
    return verdict(v, 0.0, low_open=True)


def nonnegative(v) -> bool:
    return verdict(v, 0.0)


def is_int_ge1(v) -> bool:
    """An integer >= 1 (Python or numpy integer, not a bool)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 1


# -- the error contract ----------------------------------------------------------------


class Refused(Exception):
    """Raised by :func:`call` to hand back the SlipocError a call raised."""


def call(f, *args, **kwargs):
    """``(result, None)`` or ``(None, error)`` for a SlipocError; anything else fails.

    Every SlipocError must also survive a pickle round trip (a sweep worker's
    error reaches the caller as itself) and carry a message.
    """
    try:
        return f(*args, **kwargs), None
    except slipoc.SlipocError as e:
        assert str(e), f"{type(e).__name__} without a message"
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e), "the error does not unpickle"
        return None, e
    except Exception as e:  # noqa: BLE001 - the property under test
        raise AssertionError(
            f"{getattr(f, '__qualname__', f)!s} raised {type(e).__name__} (not a "
            f"slipoc.SlipocError): {e}\n  args={args!r}\n  kwargs={kwargs!r}"
        ) from e


def expect(f, must_refuse: bool, *args, **kwargs):
    """Call ``f``: an InvalidParameterError iff ``must_refuse``; returns the result or None."""
    res, err = call(f, *args, **kwargs)
    if must_refuse:
        assert isinstance(err, slipoc.InvalidParameterError), (
            f"invalid input accepted by {getattr(f, '__qualname__', f)}: args={args!r} "
            f"kwargs={kwargs!r} -> {getattr(res, 'status', res)!r}"
            if err is None
            else f"expected InvalidParameterError, got {type(err).__name__}: {err}"
        )
        assert isinstance(err, ValueError)
        return None
    assert err is None, (
        f"valid input refused by {getattr(f, '__qualname__', f)}: "
        f"args={args!r} kwargs={kwargs!r}: {type(err).__name__}: {err}"
    )
    return res


# -- valid domains -----------------------------------------------------------------------


def floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def running_legs(draw, zeta_max=0.5):
    """A Ankarali 2010 leg: m = 1, l0 = 1, k in [250, 2000] N/m, damping ratio in [0, zeta_max]."""
    k = draw(floats(250.0, 2000.0))
    zeta = draw(st.one_of(st.just(0.0), floats(0.0, zeta_max)))
    return slipoc.SLIP(m=1.0, k=k, l0=1.0, b=2.0 * zeta * math.sqrt(k))


@st.composite
def running_strides(draw):
    """``(leg, apex_height, apex_speed, touchdown_angle, method, options)`` on Ankarali 2010's
    domain."""
    leg = draw(running_legs())
    ya = draw(floats(1.15, 1.75))
    va, th = draw(
        st.one_of(
            st.tuples(floats(1.0, 5.0), floats(-0.3, 0.8)),
            st.tuples(floats(1.0, 5.0), floats(-0.3, 0.8)),
            st.tuples(floats(1.0, 5.0), floats(-0.3, 0.8)),
            st.just((0.0, 0.0)),  # a vertical hop
            st.tuples(st.just(0.0), floats(-0.3, 0.8)),  # from standstill
            st.tuples(floats(0.0, 0.2), floats(-0.3, 0.8)),
        )
    )
    method = draw(st.sampled_from(slipoc.SLIP.METHODS))
    opt = {}
    if draw(st.booleans()):
        opt["decompression_stiffness"] = leg.k * draw(floats(0.5, 2.0))
    if draw(st.integers(0, 3)) == 0:
        opt["liftoff_length"] = draw(floats(0.8, 1.0))
    if draw(st.integers(0, 3)) == 0:
        opt["ground_height"] = draw(floats(-0.2, 0.2))
    return leg, ya, va, th, method, opt


@st.composite
def walkers(draw, damped=True):
    """A Shahbazi 2017 walker: m = 80 kg, l0 = 1 m, k in [10000, 30000] N/m, xi0 in [0, 0.2]."""
    k = draw(floats(10000.0, 30000.0))
    xi = draw(st.one_of(st.just(0.0), st.just(0.0), floats(0.0, 0.2))) if damped else 0.0
    return slipoc.BSLIP(m=80.0, k=k, l0=1.0, b=2.0 * xi * math.sqrt(80.0 * k))


@st.composite
def walking_steps(draw):
    """``(walker, vlo_height, vlo_speed, touchdown_angle, vlo_vertical_speed, method, opt)``."""
    w = draw(walkers())
    y = draw(floats(0.9, 1.0))
    v = draw(floats(0.5, 1.5))
    th = draw(floats(0.1, 0.5))
    vy = draw(st.one_of(st.just(0.0), st.just(0.0), floats(-0.1, 0.1)))
    method = draw(st.sampled_from(slipoc.BSLIP.METHODS))
    opt = {}
    if draw(st.integers(0, 3)) == 0:
        opt["stiffness_update"] = w.k * draw(floats(0.8, 1.25))
    return w, y, v, th, vy, method, opt


# -- independent checks of results -----------------------------------------------------------


def _finite_state(name, ev):
    values = {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy, **dict(ev.extra)}
    for key, val in values.items():
        if isinstance(val, (numbers.Real, np.floating, np.integer)):
            assert math.isfinite(float(val)), f"{name}.{key} = {val!r} in an ok result"


def check_status(res, kinds=STATUSES):
    """A documented status; never invalid_result (the library caught its own bug)."""
    assert isinstance(res.status, str) and res.status in kinds, f"unknown status {res.status!r}"
    assert res.status != "invalid_result", (
        f"invalid_result (an ok that broke an invariant, 'please report it'): {res.reason}"
    )
    assert isinstance(res.reason, str)
    if res.status != "ok":
        assert res.reason, f"a {res.status!r} result without a reason"


def check_stride(s, leg, ya, va, th, opt=None, *, precise=True):
    """docs/conventions.md's invariants of a stride, re-derived from its event states.

    ``precise`` adds the closed forms (flight, touchdown geometry, energy balance of
    the exact model) with tolerances for the default integrator tolerances.
    """
    check_status(s)
    if not s.ok:
        return
    opt = opt or {}
    assert s.violations(leg.l0) == [], s.violations(leg.l0)
    td, b, lo, ap = s.touchdown, s.bottom, s.liftoff, s.apex
    assert None not in (td, b, lo, ap), "an ok stride without all its events"
    for name, ev in (("touchdown", td), ("bottom", b), ("liftoff", lo), ("apex", ap)):
        _finite_state(name, ev)
    assert 0.0 <= td.t < b.t <= lo.t <= ap.t, (td.t, b.t, lo.t, ap.t)
    hop = float(va) == 0.0 and float(th) == 0.0
    assert td.dx >= 0.0
    for name, ev in (("bottom", b), ("liftoff", lo), ("apex", ap)):
        if hop:
            assert abs(ev.dx) <= 1e-12, f"vertical hop with dx = {ev.dx} at {name}"
        else:
            assert ev.dx > 0.0, f"ok stride with dx = {ev.dx!r} <= 0 at {name}"
    assert lo.dy > 0.0, f"ok stride with dy = {lo.dy!r} <= 0 at liftoff"
    assert td.r <= leg.l0 * (1 + 1e-9), f"leg {td.r!r} > l0 at touchdown"
    assert leg.collapse_length <= lo.r <= leg.l0 * (1 + 1e-9), f"liftoff leg length {lo.r!r}"
    assert s.stance_time > 0.0 and math.isfinite(s.stance_time)
    for k, v in s.energy.items():
        assert math.isfinite(v), f"energy {k} = {v!r}"
    if not precise:
        return
    m, g, l0 = leg.m, leg.g, leg.l0
    hg = opt.get("ground_height", 0.0)
    kd = opt.get("decompression_stiffness") or leg.k
    close = math.isclose
    assert close(td.dx, va, rel_tol=1e-12, abs_tol=1e-12), (td.dx, va)
    assert close(td.y, hg + l0 * math.cos(th), rel_tol=1e-9, abs_tol=1e-12), "touchdown height"
    assert close(td.r, l0, rel_tol=1e-9), f"the leg lands stretched: r = {td.r!r}"
    assert close(td.t, math.sqrt(max(0.0, 2 * (ya - td.y) / g)), rel_tol=1e-9, abs_tol=1e-12)
    assert close(s.foot_x, td.x + l0 * math.sin(th), abs_tol=1e-9), "foot position"
    assert s.foot_y == hg
    assert close(s.stance_time, lo.t - td.t, abs_tol=1e-12)
    assert abs(b.rdot) <= 1e-6 * (1 + abs(td.rdot)), f"rdot = {b.rdot!r} at bottom"
    assert abs(ap.dy) <= 1e-9 * (1 + abs(lo.dy)), f"dy = {ap.dy!r} at the apex"
    # A liftoff vertical speed that is round-off of zero is no flight ("no_flight").
    assert lo.dy > 1e-10 * (1 + abs(td.dy)), (
        f"ok stride with liftoff dy = {lo.dy!r} (round-off of 0: the maps say no_flight)"
    )
    assert close(ap.y, lo.y + lo.dy**2 / (2 * g), rel_tol=1e-9), "apex height (ballistic)"
    assert close(ap.x, lo.x + lo.dx * lo.dy / g, rel_tol=1e-9, abs_tol=1e-9), "apex x"
    e_scale = m * g * l0 + m * (va**2 + 2 * g * ya)
    assert close(s.energy["E_apex0"], m * g * ya + m * va**2 / 2, rel_tol=1e-9)
    if s.method == "exact":
        tol = 1e-7 * e_scale
        e_td = m * (td.dx**2 + td.dy**2) / 2 + m * g * td.y
        e_lo = m * (lo.dx**2 + lo.dy**2) / 2 + m * g * lo.y + kd * (l0 - lo.r) ** 2 / 2
        e_ap = m * ap.dx**2 / 2 + m * g * ap.y
        e_in = (kd - leg.k) * (l0 - b.r) ** 2 / 2  # the stiffness switch at bottom
        assert abs(e_td - s.energy["E_td"]) <= tol and abs(e_lo - s.energy["E_lo"]) <= tol
        assert abs(e_ap - s.energy["E_apex"]) <= tol
        assert e_lo <= e_td + e_in + tol, "the damper gave energy"
        if leg.b == 0.0:
            assert abs(e_lo - (e_td + e_in)) <= tol, "a lossless stance lost energy"
        assert abs(e_ap - (e_lo - kd * (l0 - lo.r) ** 2 / 2)) <= tol, "apex energy"


def check_stride_trajectory(s, leg, va, th):
    """An ok exact stride's dense samples: finite, dx > 0 in stance, leg <= l0, above ground."""
    tr = s.trajectory
    assert tr is not None and len(tr) >= 2
    t = np.asarray(tr["t"], float)
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0.0)
    stance = np.asarray(tr["phase"]) == "stance"
    assert stance.any()
    for col in ("x", "y", "dx", "dy"):
        assert np.all(np.isfinite(np.asarray(tr[col], float))), f"non-finite {col} sample"
    dx = np.asarray(tr["dx"], float)[stance]
    if float(va) == 0.0 and float(th) == 0.0:
        assert np.all(np.abs(dx) <= 1e-12)
    elif float(va) == 0.0:  # from standstill (foot behind): dx = 0 at touchdown, then > 0
        assert np.all(dx >= 0.0) and dx[-1] > 0.0, f"a stance sample dx = {dx.min()!r}"
    else:
        assert np.all(dx > 0.0), f"an ok stride with a stance sample dx = {dx.min()!r}"
    force = np.asarray(tr["leg_force"], float)[stance]
    assert np.all(force >= -1e-6 * leg.m * leg.g), f"the leg pulls: force {force.min()!r} N"
    r = np.asarray(tr["leg_length"], float)[stance]
    assert np.all(r <= leg.l0 * (1 + 1e-9)) and np.all(r >= leg.collapse_length)
    assert np.all(np.asarray(tr["y"], float)[stance] > s.foot_y)


def check_step(s, w, y, v, th, vy=0.0, opt=None, *, precise=True):
    """docs/conventions.md's invariants of a walking step, re-derived."""
    check_status(s)
    if not s.ok:
        return
    opt = opt or {}
    assert s.violations(w.l0) == [], s.violations(w.l0)
    ev = s.events()
    for n in ("vlo", "touchdown", "liftoff", "vlo_next"):
        assert n in ev, f"an ok step without {n}"
    for name, e in ev.items():
        _finite_state(name, e)
        assert e.dx > 0.0, f"ok step with dx = {e.dx!r} <= 0 at {name}"
    td, lo, nx = s.touchdown, s.liftoff, s.vlo_next
    assert 0.0 <= td.t <= lo.t < nx.t, (td.t, lo.t, nx.t)
    for n in ("virtual_bottom", "midpoint"):
        if n in ev:
            assert td.t <= ev[n].t <= nx.t, f"{n} outside the step"
    assert math.isfinite(s.x_hind) and math.isfinite(s.x_fore) and s.x_hind < s.x_fore
    # Leg lengths at touchdown from the feet and the mass (not the result's extras).
    for leg, foot in (("l_h", s.x_hind), ("l_f", s.x_fore)):
        length = math.hypot(td.x - foot, td.y)
        assert length <= w.l0 * (1 + 1e-9), f"{leg} = {length!r} > l0 = {w.l0} at touchdown"
        if leg in td.extra:
            assert math.isclose(td.extra[leg], length, rel_tol=1e-9), (leg, td.extra[leg])
    for k, val in s.energy.items():
        assert math.isfinite(float(val)), f"energy {k} = {val!r}"
    assert nx.y <= w.l0 * (1 + 1e-9)
    if not precise:
        return
    close = math.isclose
    assert s.x_hind == 0.0
    assert close(td.y, w.l0 * math.cos(th), rel_tol=1e-9), "touchdown height y = l0 cos(theta)"
    assert td.dy <= 0.0, "touchdown while rising"
    assert close(math.hypot(td.x - s.x_fore, td.y), w.l0, rel_tol=1e-9), (
        "the fore leg lands stretched"
    )
    assert close(s.x_fore, td.x + w.l0 * math.sin(th), abs_tol=1e-9), "fore foot position"
    assert close(nx.x, s.x_fore, abs_tol=1e-7), "the next VLO is above the fore foot"
    if "F_h" in lo.extra:
        assert abs(lo.F_h) <= 1e-6 * w.m * w.g, f"hind leg force {lo.F_h!r} at liftoff"
    e_v = w.m * (v**2 + vy**2) / 2 + w.k * (w.l0 - y) ** 2 / 2 + w.m * w.g * y
    assert close(s.energy["E_v"], e_v, rel_tol=1e-9)
    if s.method == "exact" and w.b == 0.0 and "stiffness_update" not in opt:
        assert close(s.energy["E_v_next"], e_v, rel_tol=1e-7), "a lossless step lost energy"


def check_step_trajectory(s, w):
    tr = s.trajectory
    assert tr is not None and len(tr) >= 2
    t = np.asarray(tr["t"], float)
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0.0)
    dx = np.asarray(tr["dx"], float)
    assert np.all(np.isfinite(dx)) and np.all(dx > 0.0), "an ok step moving backward"
    for leg in ("l_h", "l_f"):
        ll = np.asarray(tr[leg], float)
        ll = ll[np.isfinite(ll)]
        assert np.all(ll <= w.l0 * (1 + 1e-9)), f"{leg} longer than l0 in stance: {ll.max()!r}"
    for force in ("F_h", "F_f"):
        f = np.asarray(tr[force], float)
        f = f[np.isfinite(f)]
        assert np.all(f >= -1e-6 * w.m * w.g), f"a leg pulls in stance: {force} = {f.min()!r} N"
