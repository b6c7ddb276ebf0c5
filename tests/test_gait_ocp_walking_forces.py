"""The walker's leg forces as handles, and walking on terrain other than flat ground.

The oracle here is independent of the OCP's graph: scipy's adaptive DOP853 (rtol 1e-12)
on Shahbazi 2017 (1) written out below, each foot at its own ground height, with its
own event detection for touchdown, virtual bottom, hind liftoff and the next VLO.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import slipoc
from slipoc.ocp import OCPBounds
from slipoc.ocp.gait import GaitOCP, PiecewiseLinear, UnavailableQuantityError
from slipoc.ocp.gait.catalog import apply_catalog

WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=60.0)
BOUNDS = OCPBounds(touchdown_angle=(0.05, 0.7), stiffness=(15000.0, 25000.0))


def walking(n: int = 2, **kw) -> GaitOCP:
    ocp = GaitOCP(WALKER, n, transcription="exact", steps_per_phase=8, phase_time=(1e-4, 3.0),
                  bounds=BOUNDS, **kw)  # fmt: skip
    return ocp


def track(ocp: GaitOCP, speed: float = 1.02, y: float | None = None) -> None:
    for i in range(ocp.N):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective((a.dx - speed) ** 2 + 0.01 * a.dy**2)
        ocp.add_objective(1e-4 * ((u.stiffness_update - WALKER.k) / WALKER.k) ** 2)
        if y is not None:
            ocp.add_objective((a.y - ocp.foot[i].y - y) ** 2)


def force(s, foot, k, w=WALKER):
    """A leg's axial force k (l0 - l) - b ldot from its foot (x, y) [N]."""
    X, Y = s[0] - foot[0], s[1] - foot[1]
    length = math.hypot(X, Y)
    return k * (w.l0 - length) - w.b * (X * s[2] + Y * s[3]) / length


def rhs(feet, k, w=WALKER):
    def f(_t, s):
        acc = np.array([0.0, -w.g])
        for foot in feet:
            X, Y = s[0] - foot[0], s[1] - foot[1]
            acc += force(s, foot, k, w) * np.array([X, Y]) / math.hypot(X, Y) / w.m
        return [s[2], s[3], acc[0], acc[1]]

    return f


def oracle_step(s, t0, feet_y, th, k_before, k_after, foot_x0, terrain=None):
    """One step from a VLO state s (world frame) at t0: the phases' dense solutions and events.

    ``feet_y``: (hind ground, fore ground or None to take it from ``terrain`` at the foot).
    """
    hind = (foot_x0, feet_y[0])
    opts = dict(method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)

    def run(f, s, t, ev, direction):
        ev.terminal, ev.direction = True, direction
        r = solve_ivp(f, (t, t + 5.0), s, events=ev, **opts)
        assert r.status == 1, r.message
        return r.sol, r.t_events[0][0], r.y_events[0][0]

    # SS1 until the swing leg's tip (l0 at theta ahead) reaches the fore foot's ground.
    def ground_at(x):
        return feet_y[1] if terrain is None else terrain(x)

    def td(_t, s):
        return s[1] - l0c - ground_at(s[0] + WALKER.l0 * math.sin(th))

    l0c = WALKER.l0 * math.cos(th)
    ss1, t1, s1 = run(rhs([hind], k_before), s, t0, td, -1)
    fore = (s1[0] + WALKER.l0 * math.sin(th), ground_at(s1[0] + WALKER.l0 * math.sin(th)))
    mid = (0.5 * (hind[0] + fore[0]), 0.5 * (hind[1] + fore[1]))

    def vb(_t, s):
        return (s[0] - mid[0]) * s[2] + (s[1] - mid[1]) * s[3]

    ds1, t2, s2 = run(rhs([hind, fore], k_before), s1, t1, vb, 1)
    ds2, t3, s3 = run(rhs([hind, fore], k_after), s2, t2,
                      lambda _t, s: force(s, hind, k_after), -1)  # fmt: skip
    ss2, t4, s4 = run(rhs([fore], k_after), s3, t3, lambda _t, s: s[0] - fore[0], 1)
    return dict(sols=(ss1, ds1, ds2, ss2), times=(t0, t1, t2, t3, t4), end=s4, hind=hind,
                fore=fore, states=(s1, s2, s3))  # fmt: skip


def forces_at(o, t, leg, k_before, k_after):
    """The oracle's force of ``leg`` at times t (the virtual bottom's with k_after)."""
    times, out = o["times"], []
    for tj in t:
        j = min(max(int(np.searchsorted(times, tj, side="right")) - 1, 0), 3)
        k = k_before if j < 2 else k_after
        out.append(force(o["sols"][j](tj), o[leg], k))
    return np.array(out)


def test_walker_leg_force_handles_are_the_legs_forces_along_the_replay():
    ocp = walking(2)
    ocp.set_start(y=0.98, dx=1.0)
    track(ocp)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    run = sol.replay()  # the exact simulator (sim/walking.py)
    assert run.ok, run.reason
    for i, s in enumerate(run.results):
        u = sol.inputs[i]
        k_before = WALKER.k if i == 0 else sol.inputs[i - 1]["stiffness_update"]
        e = run.events[i]
        o = oracle_step([e.x, e.y, e.dx, e.dy], e.t, (0.0, 0.0), u["touchdown_angle"],
                        k_before, u["stiffness_update"], e.x)  # fmt: skip
        assert o["times"][1:] == pytest.approx(
            [s.touchdown.t + e.t - s.vlo.t, s.virtual_bottom.t + e.t - s.vlo.t,
             s.liftoff.t + e.t - s.vlo.t, run.events[i + 1].t], abs=1e-8)  # fmt: skip
        for leg in ("hind", "fore"):
            t, F = sol.sample(f"leg_force.{leg}", stride=i)
            assert t.size == F.size == 3 * 8 + 1
            ref = forces_at(o, t, leg, k_before, u["stiffness_update"])
            assert F == pytest.approx(ref, abs=1e-5 * WALKER.m * WALKER.g), leg
        both = sol.value(ocp.leg_force(i))
        assert both.size == 2 * (3 * 8 + 1)
        assert both[3 * 8] == pytest.approx(0.0, abs=1e-8)  # the hind leg at its liftoff (57)


def test_max_leg_force_binds_on_the_walkers_legs_and_maps_refuse_it():
    ocp = walking(1)
    ocp.set_start(y=0.98, dx=1.0)
    track(ocp, speed=1.1)
    free = ocp.solve()
    assert free.ok, free.reason
    peak = float(np.max(free.value(ocp.leg_force(0))))
    bound = 0.97 * peak
    apply_catalog(ocp, constraints=[{"type": "max_leg_force", "force": bound}])
    ocp.set_initial_from(free)  # (the same gait family, not another local optimum)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    F = sol.value(ocp.leg_force(0))
    assert float(np.max(F)) == pytest.approx(bound, abs=1e-5)  # active at its bound [N]
    rep = sol.constraints["constraint[0].max_leg_force.stride[0]"]
    assert np.max(rep.multiplier) > 1e-7
    assert float(sol.value(ocp.apex[1].dx)) < float(free.value(ocp.apex[1].dx))  # it costs
    maps = GaitOCP(WALKER.replace(b=0.0), ["exact", "um"], steps_per_phase=4, bounds=BOUNDS)
    with pytest.raises(UnavailableQuantityError):
        maps.leg_force(1)
    with pytest.raises(slipoc.InvalidParameterError):  # named OptionError, stride 1 a map
        apply_catalog(maps, constraints=[{"type": "max_leg_force", "force": 2000.0}])
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.leg_force(0, "middle")


@pytest.mark.parametrize(
    "terrain",
    [
        PiecewiseLinear([(-1.0, -0.03), (5.0, 0.15)]),  # a 3 % slope up
        PiecewiseLinear([(0.0, 0.0), (0.40, 0.0), (0.45, 0.04), (5.0, 0.04)]),  # a 4 cm step
    ],
    ids=["slope", "step"],
)
def test_walking_over_terrain_replays_on_the_model_with_each_foot_on_its_ground(terrain):
    ocp = walking(3, terrain=terrain)
    ocp.set_start(y=0.98, dx=1.0)
    track(ocp, speed=1.0, y=0.98)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    feet_x, feet_y = sol.sample("foot.x"), sol.sample("foot.y")
    assert feet_y == pytest.approx([terrain.numeric(x) for x in feet_x], abs=1e-9)
    a0 = sol.apex[0]
    s, t, x_hind = np.array([a0.x, a0.y, a0.dx, a0.dy]), a0.t, a0.x
    h_hind = terrain.numeric(a0.x)
    levels = []
    for i in range(ocp.N):  # open loop: the planned inputs, the replayed states
        u = sol.inputs[i]
        k_before = WALKER.k if i == 0 else sol.inputs[i - 1]["stiffness_update"]
        o = oracle_step(s, t, (h_hind, None), u["touchdown_angle"], k_before,
                        u["stiffness_update"], x_hind, terrain.numeric)  # fmt: skip
        levels.append(o["fore"][1] - o["hind"][1])
        td, vb, lo = (sol.value(h.vector) for h in
                      (ocp.touchdown[i], ocp.bottom[i], ocp.liftoff[i]))  # fmt: skip
        for planned, (tj, sj) in zip((td, vb, lo), zip(o["times"][1:4], o["states"], strict=True),
                                     strict=True):  # fmt: skip
            assert planned[:5] == pytest.approx([tj, *sj], abs=1e-6)
        s, t = o["end"], o["times"][4]
        x_hind, h_hind = o["fore"]
        assert x_hind == pytest.approx(feet_x[i], abs=1e-6)
        nxt = sol.apex[i + 1]
        assert [t, *s] == pytest.approx([nxt.t, nxt.x, nxt.y, nxt.dx, nxt.dy], abs=1e-6)
    assert max(abs(v) for v in levels) > 0.005  # a double stance on two ground heights [m]


def test_walker_terrain_refusals():
    with pytest.raises(slipoc.InvalidParameterError):  # a map step walks on flat ground at 0
        GaitOCP(WALKER.replace(b=0.0), ["exact", "pb"], terrain=PiecewiseLinear([(0, 0), (1, 0.1)]))
    with pytest.raises(slipoc.InvalidParameterError):  # no ground under the first hind foot
        GaitOCP(WALKER, 2, transcription="exact", terrain=slipoc.ocp.gait.StrideHeights([0, 0]))
    ocp = walking(1, terrain=PiecewiseLinear([(0.0, 0.0), (1.0, 0.1)]))
    ocp.set_start(y=0.98, dx=1.0)
    track(ocp)
    sol = ocp.solve()
    run = sol.replay()  # (no refusal: the simulator puts each foot on its own ground)
    assert run.ok, run.reason
    s = run.results[0]
    assert s.y_fore == pytest.approx(0.1 * s.x_fore, abs=1e-12) and s.y_fore > 0.0
    running = GaitOCP(slipoc.SLIP(m=1.0, k=1500.0, l0=1.0), ["exact"], steps_per_phase=4)
    with pytest.raises(slipoc.InvalidParameterError):  # one leg: no hind or fore
        running.leg_force(0, "hind")
    with pytest.raises(slipoc.InvalidParameterError):
        sol.sample("leg_force.middle")
