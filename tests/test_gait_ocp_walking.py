"""GaitOCP for the bipedal SLIP walker: today's WalkingOCP restated, replay, refusals."""

from __future__ import annotations

import math

import pytest

import slipoc
from slipoc.ocp import OCPBounds
from slipoc.ocp.gait import GaitOCP, UnavailableQuantityError
from slipoc.ocp.walking import WalkingOCP

WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
TARGET = [(0.98, 1.01), (0.98, 1.02)]
W = (1.0, 1.0, 1e-4, 1e-4, 0.01)  # WalkingOCP's default weights


def walking_ocp_problem() -> GaitOCP:
    """WalkingOCP's problem (its module docstring) stated with the builder's handles."""
    ocp = GaitOCP(
        WALKER,
        2,
        transcription="exact",
        steps_per_phase=8,
        phase_time=(1e-4, 3.0),
        bounds=OCPBounds(touchdown_angle=(0.05, 0.7), stiffness=(15000.0, 25000.0)),
    )
    ocp.set_start(y=0.98, dx=1.0)
    k = WALKER.k
    for i, (y_ref, v_ref) in enumerate(TARGET):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective(W[0] * (a.y - y_ref) ** 2 + W[1] * (a.dx - v_ref) ** 2)
        ocp.add_objective(W[2] * ((u.stiffness_update - k) / k) ** 2 + W[4] * a.dy**2)
        if i:
            ocp.add_objective(W[3] * (u.touchdown_angle - ocp.inputs[i - 1].touchdown_angle) ** 2)
    return ocp


def test_walking_steps_reproduce_walking_ocp_and_replay():
    ref = WalkingOCP(WALKER, 2, steps_per_phase=8).solve(
        (0.98, 1.0), TARGET, stiffness_bounds=(15000.0, 25000.0)
    )
    ocp = walking_ocp_problem()
    sol = ocp.solve()
    assert ref.ok and sol.ok, sol.reason
    for u, r in zip(sol.inputs, ref.inputs, strict=True):
        assert u["touchdown_angle"] == pytest.approx(r["touchdown_angle"], abs=1e-6)
        assert u["stiffness_update"] == pytest.approx(r["stiffness_update"], rel=1e-6)
    for a, b in zip(sol.apex, ref.apex, strict=True):
        for k in ("t", "x", "y", "dx", "dy"):
            assert getattr(a, k) == pytest.approx(getattr(b, k), abs=1e-6), k
    run = sol.replay()
    assert run.ok, run.reason
    for e, a in zip(run.events, sol.apex, strict=True):
        for k in ("t", "x", "y", "dx", "dy"):
            assert getattr(e, k) == pytest.approx(getattr(a, k), abs=1e-6), k
    for i, s in enumerate(run.results):  # the free phase durations are the exact ones
        assert s.liftoff.t - s.touchdown.t == pytest.approx(
            float(sol.value(ocp.duration(i, "double_stance"))), abs=1e-6
        )
        assert s.stiffness_after_bottom == pytest.approx(sol.inputs[i]["stiffness_update"])
    assert sol.sample("foot.x") == pytest.approx(
        [
            r.touchdown.x + off[1] + WALKER.l0 * math.sin(u["touchdown_angle"])
            for r, off, u in zip(run.results, run.offsets, sol.inputs, strict=True)
        ],
        abs=1e-6,
    )


def test_um_map_steps_are_the_facades_map_with_the_carried_stiffness():
    ocp = GaitOCP(
        WALKER,
        ["exact", "um", "um"],
        steps_per_phase=8,
        phase_time=(1e-4, 3.0),
        bounds=OCPBounds(touchdown_angle=(0.05, 0.7), stiffness=(15000.0, 25000.0)),
    )
    assert ocp.kinds == ["exact_walking", "map:um", "map:um"]
    ocp.set_start(y=0.98, dx=1.0)
    for i in range(3):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective(
            (a.y - 0.98) ** 2
            + (a.dx - 1.02) ** 2
            + 0.01 * a.dy**2
            + 1e-4 * ((u.stiffness_update - WALKER.k) / WALKER.k) ** 2
        )
    sol = ocp.solve()
    assert sol.ok, sol.reason
    for i in (1, 2):  # an independent evaluation through BSLIP.step (Shahbazi 2017 (63) carry-over)
        a, u = sol.apex[i], sol.inputs[i]
        before = WALKER.replace(k=sol.inputs[i - 1]["stiffness_update"])
        s = before.step(
            a.y, a.dx, u["touchdown_angle"], a.dy, "um", stiffness_update=u["stiffness_update"]
        )
        assert s.ok
        nxt = sol.apex[i + 1]
        assert (s.vlo_next.y, s.vlo_next.dx, s.vlo_next.dy) == pytest.approx(
            (nxt.y, nxt.dx, nxt.dy), abs=1e-9
        )
    run = sol.replay()  # exact first step as planned; the map steps approximately
    assert run.ok and run.events[1].dx == pytest.approx(sol.apex[1].dx, abs=1e-6)
    assert abs(run.events[3].dx - sol.apex[3].dx) < 0.02


def test_walker_refusals():
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(WALKER, ["damped"])  # no running map for a walker
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(WALKER.replace(b=50.0), ["pb"])  # the PB map is lossless only
    with pytest.raises(slipoc.InvalidParameterError):  # the maps walk on flat ground at 0
        GaitOCP(WALKER, ["exact", "um"], terrain=0.1)
    ocp = GaitOCP(WALKER, ["exact", "um"], steps_per_phase=4)
    with pytest.raises(UnavailableQuantityError):
        ocp.leg_force(1)
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(object(), 1)


def test_shared_phase_calls_of_the_walker_reach_the_inlined_optimum():
    sols = []
    for shared in (False, True):
        ocp = GaitOCP(
            WALKER,
            1,
            transcription="exact",
            steps_per_phase=4,
            shared_phases=shared,
            phase_time=(1e-4, 3.0),
            bounds=OCPBounds(touchdown_angle=(0.05, 0.7)),
        )
        ocp.set_start(y=0.98, dx=1.0)
        ocp.add_objective((ocp.apex[1].dx - 1.02) ** 2 + 0.01 * ocp.apex[1].dy ** 2)
        sols.append(ocp.solve())
    assert all(s.ok for s in sols), [s.reason for s in sols]
    assert sols[1].x == pytest.approx(sols[0].x, rel=1e-7, abs=1e-8)
