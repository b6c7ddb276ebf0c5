"""The walker's exact simulator with each foot on its own ground (Shahbazi 2017 (1)).

The oracle is written here, independent of slipoc's model and engine: scipy's adaptive
DOP853 (rtol 1e-12) on the bipedal SLIP with each leg's length measured from its own
foot point ``(x_i, y_i)``, with its own event detection for the swing leg's tip
reaching the fore foot's ground, the closest approach to the feet's midpoint (the
virtual bottom), the hind leg's force vanishing (liftoff) and the mass passing over
the fore foot (the next VLO).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import slipoc

WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=40.0)
EVENTS = ("touchdown", "virtual_bottom", "liftoff", "vlo_next")


def _force(s, foot, k, w):
    X, Y = s[0] - foot[0], s[1] - foot[1]
    length = math.hypot(X, Y)
    return k * (w.l0 - length) - w.b * (X * s[2] + Y * s[3]) / length


def _rhs(feet, k, w):
    def f(_t, s):
        ax, ay = 0.0, -w.g
        for foot in feet:
            X, Y = s[0] - foot[0], s[1] - foot[1]
            length = math.hypot(X, Y)
            F = _force(s, foot, k, w)
            ax, ay = ax + F * X / length / w.m, ay + F * Y / length / w.m
        return [s[2], s[3], ax, ay]

    return f


def reference(y, v, th, hind, ground, k_after=None, w=WALKER):
    """One step from the VLO (0, y, v, 0), hind foot at (0, hind), world frame.

    ``ground`` is the fore foot's ground height (a number) or a callable h(x).
    Returns the event states (t, x, y, dx, dy) and the fore foot (x, y).
    """
    k_after = w.k if k_after is None else k_after
    h = ground if callable(ground) else (lambda _x: ground)
    c, sn = w.l0 * math.cos(th), w.l0 * math.sin(th)
    opts = dict(method="DOP853", rtol=1e-12, atol=1e-13)

    def run(f, s, t, ev, direction):
        ev.terminal, ev.direction = True, direction
        r = solve_ivp(f, (t, t + 5.0), s, events=ev, **opts)
        assert r.status == 1, r.message
        return r.t_events[0][0], r.y_events[0][0]

    hf = (0.0, hind)
    t1, s1 = run(_rhs([hf], w.k, w), [0.0, y, v, 0.0], 0.0,
                 lambda _t, s: s[1] - c - h(s[0] + sn), -1)  # fmt: skip
    ff = (s1[0] + sn, s1[1] - c)  # the tip is on the ground at touchdown
    mid = (0.5 * ff[0], 0.5 * (hind + ff[1]))
    t2, s2 = run(_rhs([hf, ff], w.k, w), s1, t1,
                 lambda _t, s: (s[0] - mid[0]) * s[2] + (s[1] - mid[1]) * s[3], 1)  # fmt: skip
    t3, s3 = run(_rhs([hf, ff], k_after, w), s2, t2, lambda _t, s: _force(s, hf, k_after, w), -1)
    t4, s4 = run(_rhs([ff], k_after, w), s3, t3, lambda _t, s: s[0] - ff[0], 1)
    states = [np.r_[t, s] for t, s in zip((t1, t2, t3, t4), (s1, s2, s3, s4), strict=True)]
    return dict(zip(EVENTS, states, strict=True)), ff


def vector(e):
    return np.array([e.t, e.x, e.y, e.dx, e.dy])


@pytest.mark.parametrize(
    ("hind", "fore", "k_after"),
    [(0.0, 0.03, None), (0.0, -0.04, 18000.0), (0.2, 0.17, None), (-0.1, -0.1, 15000.0)],
    ids=["step_up", "step_down_with_update", "raised_down", "level_below_zero"],
)
def test_step_with_feet_on_their_own_grounds_is_the_reference(hind, fore, k_after):
    y, v, th = hind + 0.98, 1.05, 0.33
    res = WALKER.step(y, v, th, ground_height=fore, stance_ground_height=hind,
                      stiffness_update=k_after)  # fmt: skip
    assert res.ok, res.reason
    ref, ff = reference(y, v, th, hind, fore, k_after)
    for name in EVENTS:
        assert vector(getattr(res, name)) == pytest.approx(ref[name], abs=1e-8), name
    assert (res.x_fore, res.y_hind, res.y_fore) == pytest.approx((ff[0], hind, ff[1]), abs=1e-9)
    td = res.touchdown  # each leg from its own foot: the fore leg lands at rest length
    assert td.extra["l_f"] == pytest.approx(WALKER.l0, abs=1e-12)
    assert td.extra["l_h"] == pytest.approx(math.hypot(td.x, td.y - hind), abs=1e-12)
    vb = res.virtual_bottom  # the closest approach to the feet's midpoint (docs/simulation.md)
    xm, ym = 0.5 * res.x_fore, 0.5 * (hind + fore)
    assert (vb.x - xm) * vb.dx + (vb.y - ym) * vb.dy == pytest.approx(0.0, abs=1e-10)
    # World potential energy: the VLO's E is Shahbazi 2017 s.6.2's E_v with y from y = 0.
    assert res.vlo.E == pytest.approx(WALKER.vlo_energy(y - hind, v) + WALKER.m * WALKER.g * hind)


def test_level_ground_is_bit_identical_and_a_raised_level_is_a_shift():
    y, v, th = 0.98, 1.0, 0.22
    flat = WALKER.step(y, v, th, dense=True)
    same = WALKER.step(y, v, th, ground_height=0.0, stance_ground_height=0.0, dense=True)
    for name in ("vlo", *EVENTS, "midpoint"):
        a, b = getattr(flat, name), getattr(same, name)
        assert (vector(a) == vector(b)).all() and a.extra == b.extra, name
    assert flat.energy == same.energy
    assert (flat.trajectory["y"] == same.trajectory["y"]).all()
    c = 0.37  # both feet on a level 0.37 m up: the same step, y and E shifted
    up = WALKER.step(y + c, v, th, ground_height=c, stance_ground_height=c, dense=True)
    for name in EVENTS:
        a, b = vector(getattr(flat, name)), vector(getattr(up, name))
        assert b == pytest.approx(a + [0, 0, c, 0, 0], abs=1e-11), name
    assert up.vlo_next.E == pytest.approx(flat.vlo_next.E + WALKER.m * WALKER.g * c, rel=1e-12)
    assert up.trajectory["y"] == pytest.approx(flat.trajectory["y"] + c, abs=1e-11)


def test_dense_trajectory_measures_each_leg_from_its_own_foot():
    res = WALKER.step(0.98, 1.05, 0.33, ground_height=0.03, dense=True)
    assert res.ok, res.reason
    tr = res.trajectory
    ds = np.asarray(tr["phase"]) == "double_stance"
    assert ds.any()
    x, y = tr["x"][ds], tr["y"][ds]
    assert tr["l_f"][ds] == pytest.approx(np.hypot(x - res.x_fore, y - 0.03), abs=1e-12)
    assert tr["l_h"][ds] == pytest.approx(np.hypot(x, y), abs=1e-12)
    i = np.flatnonzero(ds)[0]  # the dense samples lie on the events' solution
    assert tr["y"][i] == pytest.approx(res.touchdown.y, abs=1e-12)


def test_simulate_over_a_slope_lands_each_fore_foot_on_the_terrain_and_matches_the_reference():
    def slope(x):
        return 0.02 * x + 0.01

    w = WALKER
    ctl = [{"touchdown_angle": 0.28, "stiffness_update": 19000.0}] * 3
    run = w.simulate(3, 0.99, 1.05, ctl, terrain=slope)
    assert run.ok, run.reason
    for i, s in enumerate(run.results):
        x0 = run.offsets[i][1]
        assert s.y_fore == pytest.approx(slope(x0 + s.x_fore), abs=1e-10)
        assert s.y_hind == (0.01 if i == 0 else run.results[i - 1].y_fore)
        assert run.inputs[i]["ground_height"] == s.y_fore
    s0 = run.results[0]  # the first step against the oracle, which finds the contact itself
    ref, ff = reference(0.99, 1.05, 0.28, 0.01, slope, 19000.0)
    for name in EVENTS:
        assert vector(getattr(s0, name)) == pytest.approx(ref[name], abs=1e-8), name
    assert s0.x_fore == pytest.approx(ff[0], abs=1e-9)
    # The same grounds as one height per step: with the first stance foot on y = 0, the
    # run 0.01 m down, to round-off.
    heights = [s.y_fore - 0.01 for s in run.results]
    seq = w.simulate(3, 0.98, 1.05, ctl, terrain=heights)
    assert seq.ok, seq.reason
    for a, b in zip(run.events, seq.events, strict=True):
        assert vector(b) == pytest.approx(vector(a) - [0, 0, 0.01, 0, 0], abs=1e-9)


def test_a_riser_face_stops_the_foot_on_the_face():
    def riser(x):
        return 0.0 if x < 0.35 else 0.05

    # The tip starts 0.324 m ahead and 0.036 m up: it meets the riser's face below its top.
    run = WALKER.simulate(1, 0.98, 1.05, 0.33, terrain=riser)
    assert run.ok, run.reason
    s = run.results[0]
    assert s.x_fore == pytest.approx(0.35, abs=1e-9)
    assert 0.0 < s.y_fore < 0.05
    again = WALKER.step(0.98, 1.05, 0.33, ground_height=s.y_fore)  # the step on that ground
    assert vector(again.vlo_next).tolist() == vector(s.vlo_next).tolist()


def test_bad_ground_is_a_named_error_or_a_failed_status():
    w = WALKER
    for kw in ({"ground_height": math.nan}, {"stance_ground_height": math.inf},
               {"ground_height": "0.1"}):  # fmt: skip
        with pytest.raises(slipoc.InvalidParameterError):
            w.step(0.98, 1.0, 0.25, **kw)
    with pytest.raises(slipoc.InvalidParameterError):  # the stance leg longer than l0
        w.step(0.98, 1.0, 0.25, stance_ground_height=-0.1)
    with pytest.raises(slipoc.InvalidParameterError):  # the maps walk on level ground at 0
        w.step(0.98, 1.0, 0.25, "um", ground_height=0.01)
    high = w.step(0.98, 1.0, 0.25, ground_height=0.2)  # above the swing leg's tip
    assert high.status == "no_touchdown" and "below the fore foot's ground" in high.reason
    low = w.step(0.98, 1.0, 0.25, ground_height=-2.0)  # a leg cannot reach 2 m down
    assert not low.ok and low.status in ("fell", "leg_collapsed", "airborne", "backward")
    for terrain in ([0.0, math.nan], [0.0], "flat", np.zeros((2, 2))):
        with pytest.raises(slipoc.InvalidParameterError):
            w.simulate(2, 0.98, 1.0, 0.25, terrain=terrain)
    with pytest.raises(slipoc.InvalidParameterError):  # raises at the start's stance foot
        w.simulate(2, 0.98, 1.0, 0.25, terrain=lambda x: 1 / (x - x))
    with pytest.raises(slipoc.InvalidParameterError):
        w.simulate(2, 0.98, 1.0, 0.25, terrain=lambda x: math.nan)
    with pytest.raises(slipoc.InvalidParameterError):
        w.simulate(2, 0.98, 1.0, 0.25, terrain=lambda x: 0.0, method="um")

    def bad(x):
        if x > 0.1:
            raise RuntimeError("off the map")
        return 0.0

    for terrain, words in ((bad, "raised RuntimeError: off the map"),
                           (lambda x: math.nan if x > 0.1 else 0.0, "not a finite height"),
                           (lambda x: 0.5 if x > 0.1 else 0.0, "starts below the terrain"),
                           (lambda x: -5.0 if x > 0.1 else 0.0, "never reaches")):  # fmt: skip
        run = w.simulate(2, 0.98, 1.0, 0.25, terrain=terrain)
        assert run.status == "no_touchdown" and words in run.reason, run.reason


def test_exact_vlo_jacobian_on_two_ground_heights_matches_central_differences():
    from slipoc.sim.walking import step
    from slipoc.sim.walking_jacobian import WRT, step_jacobian

    w, grounds = WALKER, (0.05, 0.08)
    z0 = {"vlo_height": 1.03, "vlo_speed": 1.05, "vlo_vertical_speed": 0.0,
          "touchdown_angle": 0.33, "stiffness_update": 18000.0, "m": w.m, "k": w.k,
          "l0": w.l0, "b": w.b, "g": w.g, "collapse_length": w.collapse_length}  # fmt: skip

    def vlo(z):
        r = step(z["m"], z["k"], z["l0"], z["b"], z["g"], z["vlo_height"], z["vlo_speed"],
                 z["touchdown_angle"], vlo_vertical_speed=z["vlo_vertical_speed"],
                 stiffness_update=z["stiffness_update"], collapse_length=z["collapse_length"],
                 ground_heights=grounds)  # fmt: skip
        e = r.vlo_next
        return np.array([e.y, e.dx, e.dy, e.x, e.t])

    params = slipoc.models.walking.WalkingParams(w.m, w.k, w.l0, w.b, w.g, w.collapse_length)
    sj = step_jacobian(params, 1.03, 1.05, 0.33, stiffness_update=18000.0, ground_heights=grounds)
    assert sj.result.ok and sj.result.y_fore == 0.08
    for j, name in enumerate(WRT):
        h = 1e-6 * max(1.0, abs(z0[name]))
        up, dn = dict(z0), dict(z0)
        up[name] += h
        dn[name] -= h
        fd = (vlo(up) - vlo(dn)) / (2 * h)
        assert sj.J[:, j] == pytest.approx(fd, rel=1e-5, abs=1e-6 * max(1.0, np.abs(fd).max())), (
            name
        )
