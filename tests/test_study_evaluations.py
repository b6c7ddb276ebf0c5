"""The per-case computations behind the papers' figures, called from Python without a
problem file: slipoc.control.walking_evaluation (Shahbazi 2017 Figs. 9-10),
slipoc.closed_loop.tracking_error (Ankarali 2010 Fig. 3), slipoc.closed_loop.flat_comparison
(Chen 2020 Figs. 4-7). The reductions are checked on hand-made columns with the answers
worked out here; the rows on runs whose outcome the paper or a closed form gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipoc.closed_loop.flat_comparison import (
    LIMITS,
    REFERENCES,
    apex_metrics,
    noise_summary,
    qp_fields,
    roa_summary,
)
from slipoc.closed_loop.tracking_error import (
    damping_row,
    decision_rows,
    summarise_damping,
    tracking_summary,
)
from slipoc.control.walking import TouchdownPolicyOptions
from slipoc.control.walking_evaluation import (
    fig9_row,
    largest_stable_damping,
    stable_per_level,
    walker_of,
)

LEG = {"m": 80.0, "k": 16500.0, "l0": 1.0, "g": 9.81}


# -- walking (Shahbazi 2017) ---------------------------------------------------------------
def test_walker_of_sets_the_damping_ratio():
    w = walker_of(LEG, 0.1)
    assert w.b == pytest.approx(2 * 0.1 * math.sqrt(80.0 * 16500.0))
    assert walker_of(LEG).b == 0.0


def test_fig9_row_of_an_unreachable_height_walks_nothing():
    # E_v = 700 J is below the potential energy m g y + k (l0 - y)^2 / 2 at y = 0.97 (761 J).
    case = {**LEG, "energy": 700.0, "y": 0.97, "n_steps": 5, "scan_lo": 0.1, "scan_hi": 0.4}
    row = fig9_row(TouchdownPolicyOptions(), {**case, "scan_n": 3})
    assert math.isnan(row["dx"]) and row["controlled_status"] == "unreachable"
    assert row["controlled_steps"] == row["best_steps"] == row["uncontrolled_stable"] == 0


def test_stable_per_level_counts_each_level():
    rows = [
        {"energy": 816.0, "a": 1, "b": 0},
        {"energy": 806.0, "a": 1, "b": 1},
        {"energy": 806.0, "a": 0, "b": 1},
    ]
    assert stable_per_level(rows, ("a", "b")) == [
        {"energy": 806.0, "initial_conditions": 2, "a": 1, "b": 2},
        {"energy": 816.0, "initial_conditions": 1, "a": 1, "b": 0},
    ]


def test_largest_stable_damping_per_initial_condition():
    rows = [
        {"energy": 806.0, "y": 0.9, "dx": 1.0, "xi0": 0.05, "stable": 1, "steps": 50},
        {"energy": 806.0, "y": 0.9, "dx": 1.0, "xi0": 0.1, "stable": 1, "steps": 50},
        {"energy": 806.0, "y": 0.9, "dx": 1.0, "xi0": 0.2, "stable": 0, "steps": 7},
        {"energy": 806.0, "y": 0.95, "dx": 0.8, "xi0": 0.05, "stable": 0, "steps": 3},
    ]
    first, second = largest_stable_damping(rows)
    assert first == {
        "energy": 806.0,
        "y": 0.9,
        "dx": 1.0,
        "xi_max": 0.1,
        "steps_xi0.05": 50,
        "steps_xi0.1": 50,
        "steps_xi0.2": 7,
    }
    assert second["y"] == 0.95 and math.isnan(second["xi_max"])


# -- running (Ankarali 2010 Fig. 3) --------------------------------------------------------
def _damping_case(zeta0, map_index):
    case = {"m": 1.0, "k": 1500.0, "l0": 1.0, "g": 9.81, "zeta0": zeta0, "map": map_index}
    case.update(apex_height=1.6, apex_speed=2.0, target_height=1.7, target_speed=3.0)
    return damping_row({**case, "n_strides": 8, "steady_strides": 3, "stiffness_max": 5.0})


def test_damping_row_shows_fig3_the_geyer_map_misses_under_damping():
    # Ankarali 2010 Fig. 3: at zeta0 = 0.3 deadbeat control on Geyer's lossless map misses
    # the target apex by tens of centimetres; on the damped map by about a millimetre.
    geyer, damped = _damping_case(0.3, 0.0), _damping_case(0.3, 1.0)
    assert geyer["status"] == damped["status"] == "ok"
    assert geyer["err_height"] > 0.1 and damped["err_height"] < 0.005
    assert damped["rel_err_height"] == pytest.approx(100 * damped["err_height"] / 1.7)
    assert damped["saturated_steady"] == 0


def test_tracking_summary_is_each_apex_minus_its_target():
    from slipoc import SLIP
    from slipoc.control import DeadbeatController

    leg = SLIP(1.0, 1500.0, 1.0, 2 * 0.1 * math.sqrt(1500.0))
    targets = [(1.7, 3.0), (1.65, 3.2), (1.6, 3.0), (1.6, 3.0)]
    cr = DeadbeatController(leg, "damped").run(4, 1.6, 2.0, targets)
    s = tracking_summary(cr)
    apexes = cr.run.events[1:]
    expected = [(e.y - t[0], e.dx - t[1]) for e, t in zip(apexes, targets, strict=True)]
    assert [(r["y"], r["dx"]) for r in s["tracking_error"]] == pytest.approx(expected)
    last3 = s["mean_abs_error_last3"]
    assert last3["y"] == pytest.approx(sum(abs(y) for y, _ in expected[1:]) / 3)
    rows = decision_rows(cr)
    assert [r["stride"] for r in rows] == [0, 1, 2, 3]
    assert all(r["status"] == s.status for r, s in zip(rows, cr.steps, strict=True))


def test_summarise_damping_means_over_the_ok_runs():
    cols = {
        "map": np.array([0, 0, 0, 1]),
        "zeta0": np.array([0.1, 0.1, 0.1, 0.1]),
        "status": np.array(["ok", "ok", "fell", "ok"]),
        "err_speed": np.array([1.0, 3.0, 100.0, 0.5]),
        "err_height": np.array([2.0, 4.0, 100.0, 0.25]),
        "rel_err_speed": np.array([10.0, 30.0, 0.0, 5.0]),
        "rel_err_height": np.array([20.0, 40.0, 0.0, 2.5]),
        "saturated_steady": np.array([0, 2, 0, 0]),
    }
    geyer, damped = summarise_damping(cols)
    assert (geyer["map"], geyer["n_runs"], geyer["n_ok"]) == ("geyer", 3, 2)
    assert geyer["mean_err_speed"] == 2.0 and geyer["std_err_speed"] == 1.0
    assert geyer["mean_rel_err_height"] == 30.0 and geyer["saturated_share"] == 0.5
    assert (damped["map"], damped["n_ok"], damped["mean_err_height"]) == ("damped", 1, 0.25)


# -- flat (Chen 2020 Figs. 4-7) --------------------------------------------------------------
def _apexes(points):
    return [{"y": y, "dx": v} for y, v in points]


def test_apex_metrics_accumulate_the_squared_error_after_the_start():
    apex = _apexes([(9.0, 9.0), (1.1, 4.0), (1.0, 4.5)])  # the start is not counted
    acc, conv, n = apex_metrics(apex, (1.0, 4.5), 2, (0.01, 0.05))
    assert acc == pytest.approx(0.1**2 + 0.5**2) and conv and n == 2
    acc, conv, n = apex_metrics(apex[:2], (1.0, 4.5), 2, (0.01, 0.05))  # fell after one
    assert acc == math.inf and not conv and n == 1
    assert not apex_metrics(apex[:2], (1.0, 4.5), 1, (0.01, 0.05))[1]  # 0.1 m off at the end


def test_qp_fields_decode_the_case_codes():
    case = {"degree": 7.0, "ref": 1.0, "lim": 2.0}
    assert qp_fields(case) == {"degree": 7, "reference": REFERENCES[1], "limits": LIMITS[2]}


def test_roa_summary_per_controller_and_side():
    cols = {
        "controller": np.array([0, 0, 1, 1, 0]),
        "after": np.array([0, 0, 0, 1, 1]),
        "converged": np.array([1.0, 1.0, 0.0, 1.0, 0.0]),
        "acc_error": np.array([1.0, 3.0, np.inf, 5.0, np.inf]),
    }
    s = roa_summary(cols)
    assert s["flat_before"] == {"converged": 2, "cases": 2, "median_acc_error_converged": 2.0}
    assert s["deadbeat_before"]["median_acc_error_converged"] is None
    assert s["flat_after"]["cases"] == 1 and s["deadbeat_after"]["converged"] == 1


def test_noise_summary_stops_at_the_first_level_with_a_fall():
    levels = np.array([0.1, 0.2, 0.3])
    cols = {
        "receding": np.array([0, 0, 0, 1, 1, 1]),
        "noise": np.array([0.1, 0.2, 0.3, 0.1, 0.2, 0.3]),
        "stable": np.array([1.0, 0.0, 1.0, 1.0, 1.0, 1.0]),
    }
    s = noise_summary(cols, levels)
    assert s["td_to"]["stable_up_to"] == 0.1 and s["td_to"]["stable_levels"] == [0.1]
    assert s["td_to"]["stable_fraction"] == {"0.1": 1.0, "0.2": 0.0, "0.3": 1.0}
    assert s["receding"]["stable_up_to"] == 0.3
