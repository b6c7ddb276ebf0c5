"""GaitOCP: today's RunningOCP restated with the builder; replay, terrain, stones, obstacles,
solvers."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import slipoc
from slipoc.ocp import OCPBounds, RunningOCP
from slipoc.ocp.gait import (
    Box,
    GaitOCP,
    PiecewiseLinear,
    Steps,
    StrideHeights,
    UnavailableQuantityError,
    UnknownQuantityError,
    foot_positions,
)

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=2 * 0.1 * math.sqrt(1500.0))
RAMP = [(1.6, 3.0 + 0.25 * i) for i in (1, 2, 3, 4)]
W = (1.0, 1.0, 1e-4, 1e-4, 1e-4)  # OCPWeights' defaults: height, speed, k_d, angle rate, r_lo


def running_ocp_problem(strides, target, heights, *, free=False, **settings) -> GaitOCP:
    """RunningOCP's problem (its module docstring) stated with the builder's handles."""
    ocp = GaitOCP(
        LEG, strides, terrain=StrideHeights(heights), free_liftoff_length=free, **settings
    )
    ocp.set_start(y=1.6, dx=3.0)
    for i, (y_ref, v_ref) in enumerate(target):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective(W[0] * (a.y - y_ref) ** 2 + W[1] * (a.dx - v_ref) ** 2)
        ocp.add_objective(W[2] * ((u.decompression_stiffness - LEG.k) / LEG.k) ** 2)
        if i:
            ocp.add_objective(W[3] * (u.touchdown_angle - ocp.inputs[i - 1].touchdown_angle) ** 2)
        if free:
            ocp.add_objective(W[4] * ((LEG.l0 - u.liftoff_length) / LEG.l0) ** 2)
    return ocp


def assert_same_optimum(sol, ref, tol=1e-6):
    keys = ("touchdown_angle", "decompression_stiffness", "liftoff_length")
    for u, r in zip(sol.inputs, ref.inputs, strict=True):
        for k in keys:  # k_d in N/m: relative
            assert u[k] == pytest.approx(r[k], rel=tol, abs=tol), k
    for a, b in zip(sol.apex, ref.apex, strict=True):
        for k in ("t", "x", "y", "dx"):
            assert getattr(a, k) == pytest.approx(getattr(b, k), abs=tol), k


def track(ocp, y=1.6, v=3.0):
    for i in range(ocp.N):
        a = ocp.apex[i + 1]
        ocp.add_least_squares(ca.vertcat(a.y - y, a.dx - v), name=f"track[{i}]")
        ocp.add_least_squares(
            1e-2 * (ocp.inputs[i].decompression_stiffness / LEG.k - 1), name=f"effort[{i}]"
        )


@pytest.fixture(scope="module")
def exact_pair():
    tg, hg = [(1.6, 3.2), (1.65, 3.4), (1.6, 3.5)], [0.0, 0.05, 0.0]
    ref = RunningOCP(LEG, 3, "exact", steps_per_phase=12).solve((1.6, 3.0), tg, terrain=hg)
    ocp = running_ocp_problem(["exact"] * 3, tg, hg, steps_per_phase=12)
    return ocp, ocp.solve(), ref


@pytest.fixture(scope="module")
def flat_exact():
    """Four exact strides holding 3 m/s on flat ground: the default gait."""
    ocp = GaitOCP(LEG, ["exact"] * 4, steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp)
    return ocp.solve().raise_for_status()


def test_map_strides_reproduce_running_ocp():
    ref = RunningOCP(LEG, 4, "damped").solve((1.6, 3.0), RAMP)
    sol = running_ocp_problem(4, RAMP, [0.0] * 4).solve()
    assert ref.ok and sol.ok, sol.reason
    assert_same_optimum(sol, ref)
    assert sol.cost == pytest.approx(ref.cost, rel=1e-8)


def test_free_liftoff_length_and_stride_terrain_reproduce_running_ocp():
    tg, hg = [(1.7, 3.0), (1.7, 3.0), (1.6, 3.0)], [0.0, 0.1, 0.1]
    b = OCPBounds(liftoff_length=(0.9, 1.0))
    ref = RunningOCP(LEG, 3, "damped", free_liftoff_length=True).solve(
        (1.6, 3.0), tg, terrain=hg, bounds=b
    )
    sol = running_ocp_problem(3, tg, hg, free=True, bounds=b).solve()
    assert ref.ok and sol.ok, sol.reason
    assert_same_optimum(sol, ref)
    assert sol.replay().ok


def test_exact_phases_reproduce_running_ocp(exact_pair):
    _, sol, ref = exact_pair
    assert ref.ok and sol.ok, sol.reason
    assert_same_optimum(sol, ref)
    comp = sol.sample("duration.compression")
    assert comp == pytest.approx([s["compression_time"] for s in ref.stance], abs=1e-6)


def test_map_solution_seeds_the_exact_ocp(exact_pair):
    _, cold, ref = exact_pair
    tg, hg = [(1.6, 3.2), (1.65, 3.4), (1.6, 3.5)], [0.0, 0.05, 0.0]
    seed = running_ocp_problem(3, tg, hg).solve()  # the damped map
    ocp = running_ocp_problem(["exact"] * 3, tg, hg, steps_per_phase=12)
    ocp.set_initial_from(seed)  # RunningOCP's map-to-exact continuation
    sol = ocp.solve()
    assert sol.ok, sol.reason
    assert_same_optimum(sol, ref)
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 2).set_initial_from(seed)


def test_shared_phase_calls_reach_the_inlined_optimum(exact_pair):
    ocp, inline, _ = exact_pair
    tg, hg = [(1.6, 3.2), (1.65, 3.4), (1.6, 3.5)], [0.0, 0.05, 0.0]
    shared = running_ocp_problem(["exact"] * 3, tg, hg, steps_per_phase=12, shared_phases=True)
    assert shared.nlp.calls and not ocp.nlp.calls  # six phase calls kept, none inlined
    sol = shared.solve()
    assert sol.ok, sol.reason
    assert_same_optimum(sol, inline, 1e-8)
    t, F = sol.sample("leg_force", stride=1)  # handles through the kept calls evaluate too
    t0, F0 = inline.sample("leg_force", stride=1)
    assert F == pytest.approx(F0, rel=1e-7) and t == pytest.approx(t0, abs=1e-9)
    assert sol.replay().ok


def test_exact_plan_replays_on_the_exact_model(exact_pair):
    ocp, sol, _ = exact_pair
    run = sol.replay()
    assert run.ok, run.reason
    for e, a in zip(run.events, sol.apex, strict=True):  # DOP853, 12 steps: well inside 1e-6
        for k in ("t", "x", "y", "dx"):
            assert getattr(e, k) == pytest.approx(getattr(a, k), abs=1e-6), k
    assert foot_positions(run) == pytest.approx(sol.sample("foot.x"), abs=1e-6)
    table = sol.sample(ocp.apex)  # a handle list: one row per apex, its fields as columns
    assert table.shape == (4, 5) and table[:, ocp.apex[0].fields.index("y")] == pytest.approx(
        sol.sample("apex.y")
    )
    for i, s in enumerate(run.results):  # the free durations are the exact phase times
        assert s.bottom.t - s.touchdown.t == pytest.approx(
            float(sol.value(ocp.duration(i, "compression"))), abs=1e-6
        )
        assert s.liftoff.theta == pytest.approx(float(sol.value(ocp.liftoff[i].theta)), abs=1e-6)
    # every named constraint group is reported with its multiplier
    rep = sol.constraints["stride[1].liftoff_guard"]
    assert rep.violation < 1e-8 and rep.multiplier.shape == rep.value.shape == (1,)


def test_mixed_sequence_exact_then_map():
    ocp = GaitOCP(LEG, ["exact", "damped", "damped"], steps_per_phase=12)
    assert ocp.kinds == ["exact", "map:damped", "map:damped"]
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp, v=3.3)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    assert sol.sample("leg_force", stride=0)[1].size == 25
    with pytest.raises(UnavailableQuantityError, match="stride 1"):
        ocp.leg_force(1)
    with pytest.raises(UnavailableQuantityError):
        sol.sample("leg_force")
    run = sol.replay()  # the exact first stride is planned exactly; the map strides approximately
    assert run.events[1].dx == pytest.approx(sol.apex[1].dx, abs=1e-6)
    assert run.ok and abs(run.events[3].dx - sol.apex[3].dx) < 0.05


def test_stepping_stones_keep_every_replayed_foot_on_its_stone(flat_exact):
    feet = flat_exact.sample("foot.x")
    # Gaps of 0.3 m centred on where the default gait steps (strides 1..3).
    edges = (
        [(-1.0, feet[1] - 0.15)]
        + [(feet[j] + 0.15, feet[j + 1] - 0.15) for j in range(1, 3)]
        + [(feet[3] + 0.15, 30.0)]
    )
    terrain = Steps([(a, b, 0.0) for a, b in edges])
    assert all(terrain.numeric(f) < -0.5 for f in feet[1:])  # the default gait steps into them
    ocp = GaitOCP(
        LEG,
        ["exact"] * 4,
        terrain=terrain,
        stones=[0, 1, 2, 3],
        stone_margin=0.01,
        steps_per_phase=12,
    )
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    run = sol.replay()
    assert run.ok, run.reason
    x = foot_positions(run)
    for xf, (a, b) in zip(x, edges, strict=True):
        assert a + 1e-3 <= xf <= b - 1e-3
    assert [u["ground_height"] for u in run.inputs] == pytest.approx([0.0] * 4, abs=1e-9)


def test_stone_assignment_by_heuristic_is_a_parameter(flat_exact):
    from slipoc.ocp.gait.stones import best_assignments

    feet = flat_exact.sample("foot.x")
    edges = [(-1.0, feet[1] - 0.15), (feet[1] + 0.15, feet[2] - 0.15), (feet[2] + 0.15, 30.0)]
    ocp = GaitOCP(
        LEG,
        ["exact"] * 4,
        terrain=Steps([(a, b, 0.0) for a, b in edges]),
        stones="auto",
        stone_margin=0.01,
        steps_per_phase=12,
    )
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp)
    n_vars = ocp.nlp.x.numel()
    sol = ocp.solve_footholds(k=3)
    assert sol.ok, sol.reason
    assert ocp.nlp.x.numel() == n_vars  # assignments are parameter values: no rebuild
    assert sol.stones == sorted(sol.stones) and len(sol.stones) == 4
    run = sol.replay()
    assert run.ok
    for xf, j in zip(foot_positions(run), sol.stones, strict=True):
        assert edges[j][0] + 1e-3 <= xf <= edges[j][1] - 1e-3
    # the heuristic's enumeration: non-decreasing, cheapest first, exact on a small case
    best = best_assignments([0.0, 1.0, 2.0], [(-0.5, 0.5), (1.5, 2.5)], k=4)
    assert [b[1] for b in best[:2]] == [[0, 0, 1], [0, 1, 1]]
    assert [b[0] for b in best] == sorted(b[0] for b in best)
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.assign_stones([0, 1, 2, 3])  # there are three stones


def test_ground_under_the_foot_follows_a_sloped_terrain():
    terrain = PiecewiseLinear([(0.0, 0.0), (2.0, 0.0), (6.0, 0.3), (9.0, 0.3)])
    ocp = GaitOCP(LEG, ["exact"] * 3, terrain=terrain, steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp, y=1.75)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    feet, ground = sol.sample("foot.x"), sol.sample("ground")
    assert ground == pytest.approx([terrain.numeric(f) for f in feet], abs=1e-8)
    assert ground[1] > 0.01  # a foot on the slope: the ground is where the foot is
    run = sol.replay()
    assert run.ok
    assert [u["ground_height"] for u in run.inputs] == pytest.approx(list(ground), abs=1e-6)
    assert run.events[-1].y == pytest.approx(sol.apex[-1].y, abs=1e-6)


def test_obstacle_box_is_cleared_in_the_replay(flat_exact):
    lo, td = flat_exact.sample("liftoff.x"), flat_exact.sample("touchdown.x")
    mid = 0.5 * (lo[1] + td[2])
    top = float(np.max(flat_exact.sample("apex.y"))) + 0.1  # above the default arc
    box = Box(mid - 0.1, mid + 0.1, top, margin=0.005)
    ocp = GaitOCP(LEG, ["exact"] * 4, steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp)
    ocp.avoid(box, after=1)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    run = sol.replay(dense=True)
    assert run.ok
    lowest = np.inf
    for res, (_, x0) in zip(run.results, run.offsets, strict=True):
        tr = res.trajectory
        inside = (tr["x"] + x0 >= box.x_min) & (tr["x"] + x0 <= box.x_max)
        if inside.any():
            lowest = min(lowest, float(tr["y"][inside].min()))
    assert top <= lowest < np.inf


def test_leg_force_limit_holds_along_the_replay():
    ocp = GaitOCP(LEG, ["exact"] * 2, steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp, v=3.5)
    free = ocp.solve()
    f_max = 0.9 * float(free.sample("leg_force")[1].max())
    for i in range(2):
        ocp.subject_to(ocp.leg_force(i) <= f_max, name=f"force_limit[{i}]")
    sol = ocp.solve()
    assert sol.ok, sol.reason
    assert max(sol.constraints[f"force_limit[{i}]"].multiplier.max() for i in range(2)) > 0
    run = sol.replay(dense=True)
    assert run.ok
    peak = max(np.nanmax(r.trajectory["leg_force"]) for r in run.results)
    assert f_max * 0.999 < peak <= f_max * (1 + 1e-3)  # active; between grid points <0.1%
    # the ground reaction at the grid samples is the simulator's at the same times
    grf = ocp.ground_reaction(0)
    gx, gy = sol.value(grf.x), sol.value(grf.y)
    t = sol.value(ocp.stance_times(0))
    tr = run.results[0].trajectory
    inside = ~np.isnan(tr["grf_y"])
    keep = np.arange(t.size) != 12  # not the bottom, where k switches to k_d (a force jump)
    for sim, plan in (("grf_x", gx), ("grf_y", gy)):
        got = np.interp(t, tr["t"][inside], tr[sim][inside])[keep]
        assert got == pytest.approx(plan[keep], abs=0.5)  # 1 ms samples of a ~200 N force


def test_sqp_gauss_newton_warm_resolve_and_parametric_function():
    ocp = GaitOCP(LEG, 6, hessian="gauss-newton")
    ocp.set_start(y=1.6, dx=3.0)
    v_ref = ocp.parameter(6, name="v_ref", value=[3.0 + 0.1 * i for i in range(1, 7)])
    for i in range(6):
        ocp.add_least_squares(ca.vertcat(ocp.apex[i + 1].y - 1.6, ocp.apex[i + 1].dx - v_ref[i]))
        ocp.add_least_squares(1e-2 * (ocp.inputs[i].decompression_stiffness / LEG.k - 1))
    first = ocp.solve()
    new = [3.0 + 0.1 * i + 0.02 for i in range(1, 7)]
    ocp.set_value(v_ref, new)
    sqp = ocp.solve(solver="sqp")
    assert sqp.ok and sqp.iterations <= 5, sqp.reason
    ocp._last = None
    cold = ocp.solve(solver="ipopt")
    assert sqp.x == pytest.approx(cold.x, rel=1e-7, abs=1e-7)
    F = ocp.to_function("mpc", [ocp.start, v_ref], [ocp.inputs[0].touchdown_angle], solver="sqp")
    out = F([0.0, 1.6, 3.0], new, first.x, first.lam_x, first.lam_g)
    assert float(out[0]) == pytest.approx(
        float(cold.value(ocp.inputs[0].touchdown_angle)), abs=1e-7
    )
    assert float(out[-1]) < 1e-8  # the returned point's violation, for a caller without stats


def test_sqp_exact_hessian_and_a_stone_assignment_as_function_input(flat_exact):
    feet = flat_exact.sample("foot.x")
    stones = [(-1.0, feet[1] - 0.15, 0.0), (feet[1] + 0.15, 30.0, 0.0)]
    ocp = GaitOCP(
        LEG, ["damped"] * 4, terrain=Steps(stones), stones=[0, 0, 1, 1], stone_margin=0.01
    )
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp)
    ipopt = ocp.solve()
    assert ipopt.ok, ipopt.reason
    sqp = ocp.solve(solver="sqp")  # exact Hessian, eigen-reflected for qrqp, warm
    assert sqp.ok, sqp.reason
    assert sqp.x == pytest.approx(ipopt.x, rel=1e-6, abs=1e-6)
    F = ocp.to_function("stones", [ocp._assignment], [ca.vertcat(*(f.x for f in ocp.foot))])
    from slipoc.ocp.gait.stones import one_hot

    out = F(one_hot([0, 1, 1, 1], 4, 2), ipopt.x, ipopt.lam_x, ipopt.lam_g)
    x = np.array(out[0]).ravel()
    assert x[1] >= feet[1] + 0.15 + 0.01 - 1e-6  # the new assignment moved foot 1 across the gap
    assert float(out[-1]) < 1e-6
    ocp.assign_stones([0, 1, 1, 1])
    again = ocp.solve(warm_start=False)
    assert again.ok and again.sample("foot.x") == pytest.approx(x, abs=1e-6)


def test_unknown_and_unavailable_quantities_are_named_errors():
    ocp = GaitOCP(LEG, ["damped", "damped"])
    with pytest.raises(UnknownQuantityError):
        _ = ocp.apex[1].z
    with pytest.raises(UnknownQuantityError):
        ocp.apex[3]
    with pytest.raises(UnknownQuantityError):
        ocp.duration(0, "swing")
    with pytest.raises(UnknownQuantityError):
        ocp.duration(5, "stance")
    with pytest.raises(UnavailableQuantityError):
        ocp.leg_force(0)
    with pytest.raises(UnknownQuantityError):  # a symbol of another problem
        ocp.subject_to(ca.SX.sym("q") <= 1.0)
    ocp.set_start(y=1.6, dx=3.0)
    ocp.add_objective((ocp.apex[2].dx - 3.2) ** 2)
    sol = ocp.solve()
    with pytest.raises(UnknownQuantityError):
        sol.sample("apex.q")
    with pytest.raises(UnknownQuantityError):
        sol.sample("swing")
    with pytest.raises(UnknownQuantityError):
        sol.value(ca.SX.sym("elsewhere") + ocp.apex[1].y)


def test_bad_shapes_and_values():
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 0)
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, ["spline"])
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 2, terrain=StrideHeights([0.0] * 3))
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 2, terrain=Steps([(0, 5, 0)]), stones=[0])
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 2, stones=[0, 0])  # stones need a Steps terrain
    with pytest.raises(slipoc.InvalidParameterError):
        Steps([(0, 2, 0), (1, 3, 0)])  # overlapping stones
    with pytest.raises(slipoc.InvalidParameterError):
        GaitOCP(LEG, 2, spline=True)
    with pytest.raises(slipoc.InvalidParameterError, match="underdamped"):
        GaitOCP(LEG.replace(b=2.5 * math.sqrt(1500.0)), 2)  # the maps need b < 2 sqrt(m k)
    with pytest.raises(slipoc.InvalidParameterError, match="bounds.stiffness"):
        GaitOCP(LEG, 2, bounds=OCPBounds(stiffness=(1.0, 2000.0)))  # overdamped at k_d = 1
    ocp = GaitOCP(LEG, 2)
    p = ocp.parameter(3, name="p")
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.set_value(p, [1.0, 2.0])
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.set_initial(ocp.apex[1].x, 1.0)  # an expression, not a variable
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.subject_to(ocp.apex[1].y + 1.0)  # not a comparison
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.subject_to(p[0] <= 1.0)  # no decision variable in it
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.set_start(y=-1.0, dx=3.0)


def test_infeasible_problem_names_its_most_violated_constraints():
    ocp = GaitOCP(LEG, 2, bounds=OCPBounds(stiffness=(1000.0, 1600.0)), max_iter=100)
    ocp.set_start(y=1.6, dx=3.0)
    ocp.subject_to(ocp.apex[2].dx >= 6.0, name="too_fast")
    sol = ocp.solve()
    assert not sol.ok and sol.status in ("infeasible", "max_iter", "solver_failed")
    names = [n for n, _ in sol.most_violated()]
    assert names and "most violated" in sol.reason and names[0] in sol.reason
    assert "too_fast" in names or any("continuity" in n for n in names)
    with pytest.raises(slipoc.SolveError, match="gait OCP"):
        sol.raise_for_status()


def test_a_user_casadi_function_terrain_decides_where_the_ground_is():
    x = ca.SX.sym("x")
    bumps = ca.Function("bumps", [x], [0.05 * ca.sin(2.0 * x) + 0.02 * x])
    ocp = GaitOCP(LEG, ["exact"] * 3, terrain=bumps, steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    track(ocp, y=1.65)
    ocp.subject_to(ocp.bounded(None, ocp.inputs[0].touchdown_angle, 0.6), name="one_sided")
    sol = ocp.solve()
    assert sol.ok, sol.reason
    feet, ground = sol.sample("foot.x"), sol.sample("ground")
    assert ground == pytest.approx([float(bumps(f)) for f in feet], abs=1e-9)
    run = sol.replay()
    assert run.ok
    assert [u["ground_height"] for u in run.inputs] == pytest.approx(list(ground), abs=1e-6)
    assert foot_positions(run) == pytest.approx(feet, abs=1e-6)
    with pytest.raises(slipoc.InvalidParameterError):
        ocp.subject_to(ocp.bounded(None, ocp.apex[1].y, None))
