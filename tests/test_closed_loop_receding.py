"""Receding-horizon control (slipoc.closed_loop.RecedingHorizon) and its study.

The parametric SQP solve is checked against an IPOPT solve of the same OCP
(another solver, the exact Hessian), the warm start against the previous
solution it shifts, the fallback against the previous plan, the closed loop
against the deadbeat controller on the same exact runs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import slipoc
from slipoc import ProblemFileError
from slipoc import problem as P
from slipoc.cli import main
from slipoc.closed_loop import (
    Deadbeat,
    Observation,
    ParameterMismatch,
    RecedingHorizon,
    RecedingHorizonOptions,
    run_closed_loop,
)
from slipoc.results import EventState

ROOT = Path(__file__).resolve().parents[1]
LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0**0.5)
START, TARGET = (1.6, 3.0), (1.7, 3.5)


def _obs(i, y, v, x=0.0, n=3):
    return Observation(i, EventState(0.0, x, y, v, 0.0), (0.0,) * n)


def test_the_parametric_solve_is_the_ocps_optimum():
    rh = RecedingHorizon(LEG, horizon=3)
    target = np.array([(1.65, 3.2), (1.7, 3.4), (1.7, 3.5)])
    d = rh.decide(_obs(0, *START), target)
    assert d.ok and not d.info["warm"] and d.info["violation"] < 1e-8
    ocp = rh.ocp  # the same OCP, solved by IPOPT (exact Hessian) from its forward guess
    ocp.set_start(y=START[0], dx=START[1])
    ocp.set_value(rh._y_ref, target[:, 0])
    ocp.set_value(rh._v_ref, target[:, 1])
    ocp._last = None
    sol = ocp.solve(solver="ipopt")
    assert sol.ok, sol.reason
    u = sol.inputs[0]
    assert d.inputs["touchdown_angle"] == pytest.approx(u["touchdown_angle"], abs=1e-6)
    assert d.inputs["decompression_stiffness"] == pytest.approx(
        u["decompression_stiffness"], rel=1e-6
    )
    planned = np.array([(a.y, a.dx) for a in sol.apex[1:]])
    assert np.max(np.abs(np.array(d.info["plan_apex"]) - planned)) < 1e-6


def test_the_warm_start_is_the_previous_solution_shifted_one_stride():
    rh = RecedingHorizon(LEG, horizon=3)
    rh.decide(_obs(0, *START), np.array([TARGET]))
    x, _, _ = rh._warm
    shifted = x[rh._shift_x]
    pos = {b.name: b.start for b in rh.ocp.nlp.variables}
    for j, src in ((0, 1), (1, 2), (2, 2)):  # the last stride keeps its own values
        for key in ("touchdown_angle", "decompression_stiffness"):
            assert shifted[pos[f"stride[{j}].{key}"]] == x[pos[f"stride[{src}].{key}"]]
        assert shifted[pos[f"apex[{j + 1}].y"]] == x[pos[f"apex[{src + 1}].y"]]
    d = rh.decide(_obs(1, 1.65, 3.2), np.array([TARGET]))
    assert d.ok and d.info["warm"]


def test_a_failed_solve_falls_back_to_the_previous_plan():
    rh = RecedingHorizon(LEG, horizon=3)
    first = rh.decide(_obs(0, *START), np.array([TARGET]))
    plan = rh._plan.copy()
    good = rh.function

    def broken(*args):
        out = list(good(*args))
        out[-1] = np.nan  # a solve whose violation is not finite
        return out

    rh.function = broken
    d = rh.decide(_obs(1, 1.65, 3.2), np.array([TARGET]))
    assert d.status == "fallback" and "plan input 1" in d.reason
    assert d.inputs == {"touchdown_angle": plan[1, 0], "decompression_stiffness": plan[1, 1]}
    d2 = rh.decide(_obs(2, 1.68, 3.4), np.array([TARGET]))
    assert d2.status == "fallback" and d2.inputs["touchdown_angle"] == plan[2, 0]
    rh.function = good
    d3 = rh.decide(_obs(3, 1.7, 3.5), np.array([TARGET]))
    assert d3.ok and d3.info["warm"]
    assert first.ok


def test_closed_loop_on_the_exact_model_against_deadbeat():
    rh = RecedingHorizon(LEG, horizon=3, compare_cold=True)
    cl = run_closed_loop(LEG, rh, START, TARGET, 6, lookahead=3)
    db = run_closed_loop(LEG, Deadbeat(LEG), START, TARGET, 6)
    assert cl.ok and db.ok and cl.statuses() == {"ok": 6}
    assert [d.info["warm"] for d in cl.decisions] == [False] + [True] * 5
    assert all(d.info["cold_status"] == "ok" for d in cl.decisions[1:])
    # both plan on the damped map: the same steady error of the map against the exact model
    e_rh, e_db = np.abs(cl.errors()[-3:]), np.abs(db.errors()[-3:])
    assert np.all(e_rh < 0.02) and np.all(e_rh < 2 * e_db + 1e-3)
    assert all(d.info["comparison_s"] > 0 for d in cl.decisions)  # kept out of time_s


def test_offset_free_tracking_removes_the_steady_error_of_a_mismatched_plant():
    dist = [ParameterMismatch(k=1.05, b=1.5)]
    errs = {}
    for gain in (0.0, 1.0):
        rh = RecedingHorizon(LEG, horizon=3, offset_gain=gain)
        cl = run_closed_loop(LEG, rh, START, TARGET, 10, lookahead=3, disturbances=dist)
        assert cl.ok
        errs[gain] = np.abs(cl.errors()[-3:]).max(axis=0)
    assert errs[0.0][0] > 0.01  # the nominal plan leaves a height offset ...
    assert np.all(errs[1.0] < errs[0.0] / 3)  # ... that the offset estimate removes


@pytest.mark.parametrize(
    "settings, name",
    [
        ({"horizon": 0}, "horizon"),
        ({"map": "exact"}, "map"),
        ({"offset_gain": 1.5}, "offset_gain"),
        ({"weight_speed": -1.0}, "weight_speed"),
    ],
)
def test_bad_settings_are_named_errors(settings, name):
    with pytest.raises(slipoc.InvalidParameterError) as err:
        RecedingHorizon(LEG, RecedingHorizonOptions(**settings))
    assert err.value.name == name


def test_an_overdamped_leg_is_refused():
    with pytest.raises(slipoc.InvalidParameterError):
        RecedingHorizon(slipoc.SLIP(1.0, 1500.0, 1.0, 3 * 2 * 1500.0**0.5))


def test_the_study_runs_from_the_command_line(tmp_path):
    out = tmp_path / "rh"
    problem = ROOT / "problems" / "receding_horizon.toml"
    assert main(["solve", str(problem), "--small", "--out", str(out), "--no-plot", "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok"
    comp = res["extra"]["comparison"]
    assert set(comp) == {"receding_horizon", "deadbeat"}
    for c in comp.values():
        assert c["falls"] == 0 and c["runs"] == 1
        assert math.isfinite(c["rms_error_y_mean"]) and c["decision_time_s"]["p99_s"] > 0
    rh = comp["receding_horizon"]
    assert rh["warm_solve_s"]["p99_s"] > 0 and rh["cold_solve_s"]["p99_s"] > 0
    # offset-free tracking of the mismatched plant: a smaller height error than deadbeat's
    assert rh["rms_error_y_mean"] < comp["deadbeat"]["rms_error_y_mean"]
    assert (out / "runs.csv").exists()
    n = len(res["apex"]) - 1
    decisions = res["extra"]["decisions"]
    assert len([d for d in decisions if d["controller"] == "receding_horizon"]) == n


def _refusal(stem: str, old: str, new: str) -> ProblemFileError:
    """The error that loading problems/<stem>.toml with ``old`` replaced by ``new`` raises."""
    text = (ROOT / "problems" / f"{stem}.toml").read_text()
    bad = text.replace(old, new)
    assert bad != text
    with pytest.raises(ProblemFileError) as err:
        P.loads(bad, file=f"{stem}.toml")
    return err.value


def test_a_bad_study_table_names_its_key_and_line():
    err = _refusal("receding_horizon", "horizon = 3 ", "horizon = 0 ")
    assert err.key_path == "study.horizon" and err.line is not None
    err = _refusal("receding_horizon", "push_speed = 0.4", 'push_speed = "fast"')
    assert err.key_path == "study.disturbances.push_speed"


def test_a_study_without_strides_to_measure_is_refused():
    err = _refusal("receding_horizon", "settle = 3", "settle = 12")
    assert err.key_path == "study.settle"


def test_the_terrain_study_plans_on_the_ground_it_previews(tmp_path):
    """problems/receding_horizon_terrain.toml: steps known 2 m ahead. Each stride's ground is
    the true terrain under the foot (a step's height, or on its face between two), and both
    controllers hold the target apex over the steps without a fall."""
    out = tmp_path / "rht"
    problem = ROOT / "problems" / "receding_horizon_terrain.toml"
    assert main(["solve", str(problem), "--out", str(out), "--no-plot", "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok"
    heights = {0.0, 0.05, 0.1}
    ground = [u["ground_height"] for u in res["inputs"]]
    assert {round(h, 9) for h in ground} & {0.05, 0.1}  # the steps were stepped on
    for u in res["inputs"]:
        h = u["ground_height"]
        assert min(abs(h - v) for v in heights) < 1e-9 or u.get("face_contact")
        assert -1e-9 <= h <= 0.1 + 1e-9
    for c in res["extra"]["comparison"].values():
        assert c["falls"] == 0
        assert c["rms_error_y_mean"] < 0.01 and c["rms_error_dx_mean"] < 0.01  # [m], [m/s]


def test_a_negative_preview_names_its_key():
    err = _refusal("receding_horizon_terrain", "preview = 2.0 ", "preview = -1.0 ")
    assert err.key_path == "study.disturbances.preview" and err.line is not None
