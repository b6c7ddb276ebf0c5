"""Multiple-shooting running OCP: map and exact phases, replay, bounds, statuses, warm start."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import slipoc
from slipoc.maps.running import legacy_apex_to_apex
from slipoc.ocp import OCPBounds, RunningOCP

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=2 * 0.1 * math.sqrt(1500.0))
RAMP = [(1.6, 3.0 + 0.25 * i) for i in (1, 2, 3, 4)]


@pytest.fixture(scope="module")
def exact_ocp():
    ocp = RunningOCP(LEG, 3, "exact", steps_per_phase=12)
    sol = ocp.solve((1.6, 3.0), [(1.6, 3.2), (1.65, 3.4), (1.6, 3.5)], terrain=[0.0, 0.05, 0.0])
    return ocp, sol


def test_map_ocp_nodes_are_chained_strides_of_the_facades_map():
    ocp = RunningOCP(LEG, 4, "damped")
    sol = ocp.solve((1.6, 3.0), RAMP)
    assert sol.ok, sol.reason
    for i, u in enumerate(sol.inputs):  # an independent evaluation through SLIP.stride
        a = sol.apex[i]
        s = LEG.stride(
            a.y,
            a.dx,
            u["touchdown_angle"],
            "damped",
            decompression_stiffness=u["decompression_stiffness"],
        )
        assert s.ok
        nxt = sol.apex[i + 1]
        assert (s.apex.y, s.apex.dx) == pytest.approx((nxt.y, nxt.dx), abs=1e-8)
        assert nxt.t - a.t == pytest.approx(s.apex.t, abs=1e-8)
        assert nxt.x - a.x == pytest.approx(s.apex.x, abs=1e-8)
    # A reachable ramp is tracked (the effort term costs little).
    assert (
        np.max(np.abs([[a.y - t[0], a.dx - t[1]] for a, t in zip(sol.apex[1:], RAMP, strict=True)]))
        < 1e-3
    )


def test_exact_phase_solution_replays_on_the_exact_model(exact_ocp):
    ocp, sol = exact_ocp
    assert sol.ok, sol.reason
    run = ocp.replay(sol)
    assert run.ok
    for e, a in zip(run.events, sol.apex, strict=True):
        for key in ("y", "dx", "t", "x"):
            assert getattr(e, key) == pytest.approx(getattr(a, key), abs=1e-6), key
    for s, st in zip(
        run.results, sol.stance, strict=True
    ):  # the free phase durations are the exact ones
        assert s.bottom.t - s.touchdown.t == pytest.approx(st["compression_time"], abs=1e-6)
        assert s.liftoff.t - s.bottom.t == pytest.approx(st["decompression_time"], abs=1e-6)


def test_solution_respects_bounds():
    b = OCPBounds(touchdown_angle=(0.05, 0.5), stiffness=(1400.0, 1800.0))
    sol = RunningOCP(LEG, 4, "damped").solve((1.6, 3.0), (1.6, 4.0), bounds=b)
    assert sol.ok
    for u in sol.inputs:
        assert 0.05 - 1e-9 <= u["touchdown_angle"] <= 0.5 + 1e-9
        assert 1400.0 - 1e-6 <= u["decompression_stiffness"] <= 1800.0 + 1e-6
    # 4 m/s is out of reach with k_d <= 1800: the soft OCP gets as close as it can.
    assert sol.apex[-1].dx < 3.9


def test_infeasible_problem_reports_its_status():
    ocp = RunningOCP(LEG, 2, "damped", terminal="hard", ipopt={"max_iter": 100})
    sol = ocp.solve((1.6, 3.0), (1.9, 6.0), bounds=OCPBounds(stiffness=(1000.0, 1600.0)))
    assert not sol.ok
    assert sol.status in ("infeasible", "max_iter", "solver_failed")
    assert "IPOPT" in sol.reason and sol.stats["success"] is False
    assert sol.iterate["w"]  # the last iterate is kept
    with pytest.raises(slipoc.SolveError, match="running OCP"):
        sol.raise_for_status()


def test_warm_start_reuses_the_last_solution():
    ocp = RunningOCP(LEG, 6, "damped")
    tg = [(1.6, 3.0 + 0.1 * i) for i in range(1, 7)]
    cold = ocp.solve((1.6, 3.0), tg, warm_start=False)
    warm = ocp.solve((1.6, 3.0), [(y, v + 0.01) for y, v in tg])
    assert cold.ok and warm.ok
    assert warm.iterations < cold.iterations
    assert warm.timings["build_s"] == 0.0


def test_terrain_and_free_liftoff_length():
    ocp = RunningOCP(LEG, 3, "damped", free_liftoff_length=True)
    sol = ocp.solve(
        (1.6, 3.0),
        [(1.7, 3.0), (1.7, 3.0), (1.6, 3.0)],
        terrain=[0.0, 0.1, 0.1],
        bounds=OCPBounds(liftoff_length=(0.9, 1.0)),
    )
    assert sol.ok
    assert [u["ground_height"] for u in sol.inputs] == [0.0, 0.1, 0.1]
    assert all(0.9 - 1e-9 <= u["liftoff_length"] <= 1.0 + 1e-9 for u in sol.inputs)
    assert ocp.replay(sol).ok


def test_bad_arguments():
    with pytest.raises(ValueError):
        RunningOCP(LEG, 0)
    with pytest.raises(ValueError):
        RunningOCP(LEG, 2, "spline")
    with pytest.raises(ValueError):
        RunningOCP(LEG, 2).solve((1.6, 3.0), [(1.6, 3.0)] * 3)


@pytest.mark.slow
def test_walking_ocp_on_exact_bslip_phases_replays():
    from slipoc.ocp.walking import WalkingOCP

    w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    ocp = WalkingOCP(w, 2, steps_per_phase=8)
    sol = ocp.solve((0.98, 1.0), [(0.98, 1.01), (0.98, 1.02)], stiffness_bounds=(15000.0, 25000.0))
    assert sol.ok, sol.reason
    run = ocp.replay(sol)
    assert run.ok
    for e, a in zip(run.events, sol.apex, strict=True):
        for key in ("y", "dx", "dy", "t", "x"):
            assert getattr(e, key) == pytest.approx(getattr(a, key), abs=1e-6), key
    for u, s in zip(
        sol.inputs, run.results, strict=True
    ):  # the energy input is the stiffness update
        assert 15000.0 - 1e-6 <= u["stiffness_update"] <= 25000.0 + 1e-6
        assert s.stiffness_after_bottom == pytest.approx(u["stiffness_update"])
    assert sol.apex[-1].dx > 1.01  # it speeds up (two steps do not reach 1.02 exactly)


def test_free_liftoff_length_with_default_bounds_solves():
    import math

    import slipoc
    from slipoc.ocp import RunningOCP

    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 0.2 * math.sqrt(1500.0))
    sol = RunningOCP(leg, N=3, dynamics="damped", free_liftoff_length=True).solve(
        apex=(1.6, 3.0), target=[(1.7, 3.3), (1.5, 3.5), (1.6, 3.2)]
    )
    assert sol.status == "ok", sol.reason


# -- the preset on the builder against the formulation it replaced --------------------------
def frozen_running_ocp():
    """The hand-packed RunningOCP of before issue 11 (benchmarks/baselines, a frozen copy)."""
    import importlib.util
    import sys
    from pathlib import Path

    path = (
        Path(__file__).resolve().parents[1] / "benchmarks" / "baselines" / "running_ocp_2026_12.py"
    )
    spec = importlib.util.spec_from_file_location("frozen_running_ocp", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    # It calls the stride map in its layout of the time (before issue 10's params/inputs).
    mod.R = SimpleNamespace(apex_to_apex=legacy_apex_to_apex)
    return mod.RunningOCP


def assert_same(sol, ref, tol=1e-8):
    assert sol.status == ref.status == "ok", sol.reason
    for u, r in zip(sol.inputs, ref.inputs, strict=True):
        assert set(u) == set(r)
        for k in r:
            assert u[k] == pytest.approx(r[k], rel=tol, abs=tol), k
    for a, b in zip(sol.apex, ref.apex, strict=True):
        for k in ("t", "x", "y", "dx", "dy"):
            assert getattr(a, k) == pytest.approx(getattr(b, k), abs=tol), k
    assert sol.cost == pytest.approx(ref.cost, rel=1e-7, abs=1e-12)
    assert sol.stats["return_status"] == ref.stats["return_status"]


def test_map_preset_reproduces_the_former_formulation_and_rebounds_without_a_rebuild():
    Frozen = frozen_running_ocp()
    tg, hg = [(1.7, 3.0), (1.7, 3.1), (1.6, 3.2)], [0.0, 0.1, 0.1]
    b1 = OCPBounds(liftoff_length=(0.9, 1.0))
    b2 = OCPBounds(liftoff_length=(0.9, 1.0), stiffness=(1400.0, 2600.0))  # k_d bound active
    ocp = RunningOCP(LEG, 3, "damped", free_liftoff_length=True)
    ref = Frozen(LEG, 3, "damped", free_liftoff_length=True)
    kw = dict(terrain=hg, previous_angle=0.1)
    assert_same(
        ocp.solve((1.6, 3.0), tg, bounds=b1, **kw), ref.solve((1.6, 3.0), tg, bounds=b1, **kw)
    )
    again = ocp.solve((1.6, 3.0), tg, bounds=b2, **kw)  # the new box: the same built solver
    assert again.timings["build_s"] == 0.0
    assert_same(
        again,
        Frozen(LEG, 3, "damped", free_liftoff_length=True).solve(
            (1.6, 3.0), tg, bounds=b2, warm_start=False, **kw
        ),
    )
    assert max(u["decompression_stiffness"] for u in again.inputs) == pytest.approx(2600.0)


def test_hard_terminal_preset_reproduces_the_former_formulation():
    Frozen = frozen_running_ocp()
    args = ((1.6, 3.0), RAMP)
    assert_same(
        RunningOCP(LEG, 4, "improved", terminal="hard").solve(*args),
        Frozen(LEG, 4, "improved", terminal="hard").solve(*args),
    )
