"""Deadbeat control in the one closed loop (slipoc.closed_loop.tracking_error, GroundHeights).

The runs are checked against the controller's own loop (DeadbeatController.run: the same
strides bit for bit, on every map and on uneven ground), the ground against the geometry
of the touchdown (the leg tip of length l0 at the touchdown angle meets it), and the old
import path against the new one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.closed_loop import Decision, GroundHeights, TerrainPreview, run_closed_loop
from slipoc.closed_loop.tracking_error import (
    damping_row,
    decision_rows,
    decision_statistics,
    run_deadbeat,
    tracking_summary,
)
from slipoc.control import METHODS, DeadbeatController, DeadbeatOptions
from slipoc.errors import InvalidParameterError
from slipoc.models.inputs import InputBounds
from slipoc.ocp.gait import Flat

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0**0.5)
START = (1.6, 3.0)
TARGETS = [(1.7, 3.5), (1.65, 3.2), (1.6, 3.0), (1.7, 3.3), (1.6, 3.0), (1.6, 3.0)]
GROUND = [0.0, 0.05, 0.1, 0.05, -0.05, 0.02]


def _events(run):
    return np.array([[e.t, e.x, e.y, e.dx, e.dy] for e in run.events])


@pytest.mark.parametrize("method", METHODS)
def test_run_deadbeat_is_the_controllers_own_run_stride_for_stride(method):
    own = DeadbeatController(LEG, method).run(6, *START, TARGETS, terrain=GROUND)
    cl = run_deadbeat(LEG, method, None, START, TARGETS, 6, terrain=GROUND)
    assert own.ok and cl.ok
    assert np.array_equal(_events(cl.run), _events(own.run))  # bit for bit
    assert cl.run.inputs == own.run.inputs
    assert [s.apex for s in cl.run.results] == [s.apex for s in own.run.results]
    assert cl.targets == own.targets
    for d, s in zip(cl.decisions, own.steps, strict=True):
        assert (d.status, d.reason, d.inputs) == (s.status, s.reason, s.inputs)
        assert (d.info["predicted"], d.info["iterations"]) == (s.predicted, s.iterations)
    assert np.array_equal(cl.errors(), own.errors())
    assert decision_statistics(cl)["iterations"] == [s.iterations for s in own.steps]


def test_the_reports_read_a_closed_loop_run_as_the_controllers_own():
    opts = DeadbeatOptions(bounds=InputBounds(stiffness=(900.0, 2000.0)))  # saturates
    own = DeadbeatController(LEG, "damped", opts).run(6, *START, TARGETS, terrain=GROUND)
    cl = run_deadbeat(LEG, "damped", opts, START, TARGETS, 6, terrain=GROUND)
    assert "saturated" in {s.status for s in own.steps}

    def untimed(rows):
        return [{k: v for k, v in r.items() if k != "solve_time_s"} for r in rows]

    assert untimed(decision_rows(cl)) == untimed(decision_rows(own))
    assert tracking_summary(cl) == tracking_summary(own)
    a, b = decision_statistics(cl), decision_statistics(own)
    assert a["step_statuses"] == b["step_statuses"] and a["iterations"] == b["iterations"]
    assert sum(a["step_statuses"].values()) == 6
    assert a["step_time_max_s"] >= a["step_time_median_s"] > 0
    # The tracking error is each apex minus its target, from the events themselves.
    want = [(e.y - t[0], e.dx - t[1]) for e, t in zip(cl.run.events[1:], TARGETS, strict=True)]
    got = [(r["y"], r["dx"]) for r in tracking_summary(cl)["tracking_error"]]
    assert got == pytest.approx(want, abs=1e-15)


def test_ground_heights_land_each_foot_on_its_height_and_show_the_heights_ahead():
    seen = []

    class Recording(slipoc.closed_loop.Deadbeat):
        def decide(self, state, target):
            seen.append(state.ground_ahead)
            return super().decide(state, target)

    ground = [GroundHeights(GROUND)]
    cl = run_closed_loop(LEG, Recording(LEG), START, START, 6, disturbances=ground, lookahead=3)
    assert cl.ok
    assert seen == [tuple(GROUND[min(j, 5)] for j in range(i, i + 3)) for i in range(6)]
    for s, u, h in zip(cl.run.results, cl.run.inputs, GROUND, strict=True):
        # The leg tip, l0 below the hip at the touchdown angle, is on the ground there.
        assert s.touchdown.y - LEG.l0 * math.cos(u["touchdown_angle"]) == pytest.approx(h, 1e-9)
        assert u["ground_height"] == h


def test_ground_heights_refuse_bad_input_by_name():
    for bad in ("0.1", 0.1, [], [0.0, math.nan], [[0.0, 0.1]], [0.0, 2e9], None):
        with pytest.raises(InvalidParameterError, match="heights"):
            GroundHeights(bad)
    db = slipoc.closed_loop.Deadbeat(LEG)
    short = [GroundHeights([0.0, 0.0, 0.0])]
    with pytest.raises(InvalidParameterError, match="at least n = 4"):
        run_closed_loop(LEG, db, START, START, 4, disturbances=short)
    two = [GroundHeights([0.0, 0.0]), TerrainPreview(Flat(0.0), 1.0)]
    with pytest.raises(InvalidParameterError, match="at most one ground"):
        run_closed_loop(LEG, db, START, START, 2, disturbances=two)
    walker = slipoc.BSLIP(80.0, 16000.0, 1.0)
    with pytest.raises(InvalidParameterError, match="SLIP plant only"):
        run_closed_loop(walker, db, (0.97, 1.0), (0.97, 1.0), 2, disturbances=short)


def test_damping_row_is_the_controllers_own_run_of_its_case():
    case = {"m": 1.0, "k": 1200.0, "l0": 1.0, "g": 9.81, "zeta0": 0.2, "map": 0.0}
    case.update(apex_height=1.6, apex_speed=2.0, target_height=1.7, target_speed=3.0)
    case.update(n_strides=8, steady_strides=3, stiffness_max=5.0)
    row = damping_row(case)
    leg = slipoc.SLIP(1.0, 1200.0, 1.0, 2 * 0.2 * math.sqrt(1200.0))
    bounds = InputBounds(stiffness=(0.5 * 1200.0, 5.0 * 1200.0))  # the declared [0.5 k, 5 k]
    own = DeadbeatController(leg, "geyer", DeadbeatOptions(bounds=bounds)).run(
        8, 1.6, 2.0, (1.7, 3.0)
    )
    ey, ev = own.steady_state_error(3)
    assert (row["status"], row["err_height"], row["err_speed"]) == (own.status, ey, ev)
    assert row["rel_err_speed"] == 100 * ev / 3.0
    assert row["saturated_steady"] == sum(s.status != "ok" for s in own.steps[-3:])
    assert row["step_time_median"] > 0


def test_the_old_import_path_warns_and_gives_the_moved_objects():
    import slipoc.closed_loop.tracking_error as new
    import slipoc.control.tracking_error as old

    for name in ("damping_row", "summarise_damping", "decision_rows", "tracking_summary"):
        with pytest.warns(DeprecationWarning, match=f"import {name} from slipoc.closed_loop"):
            assert getattr(old, name) is getattr(new, name)
    with pytest.raises(AttributeError):
        old.no_such_name  # noqa: B018 - the attribute access is the test


def test_a_decision_of_the_run_is_a_closed_loop_decision():
    cl = run_deadbeat(LEG, "damped", None, START, (1.7, 3.5), 2)
    assert all(isinstance(d, Decision) for d in cl.decisions)
    assert all(d.time_s >= d.info["solve_time_s"] > 0 for d in cl.decisions)


def test_the_adapter_wraps_a_built_controller_and_keeps_its_settings():
    opts = DeadbeatOptions(bounds=InputBounds(stiffness=(900.0, 2000.0)))
    built = DeadbeatController(LEG, "geyer", opts)
    db = slipoc.closed_loop.Deadbeat(built)
    assert db.controller is built and (db.method, db.leg) == ("geyer", LEG)
    own = DeadbeatController(LEG, "geyer", opts).run(4, *START, TARGETS)
    for _ in range(2):  # the loop resets the wrapped controller's warm start every run
        cl = run_closed_loop(LEG, db, START, TARGETS, 4)
        assert np.array_equal(_events(cl.run), _events(own.run))
    assert slipoc.closed_loop.Deadbeat(built, "geyer").controller is built
    with pytest.raises(InvalidParameterError, match="method"):
        slipoc.closed_loop.Deadbeat(built, "damped")
    with pytest.raises(InvalidParameterError, match="options"):
        slipoc.closed_loop.Deadbeat(built, options=opts)
