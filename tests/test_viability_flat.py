"""Chen 2020 Figs. 4-5 on the region-of-attraction engine (slipoc.viability.flat_roa).

Every grid row of :func:`figs45` is checked against the run it stands for, made outside the
engine with the closed loop's own wrappers of the paper's runs
(:func:`slipoc.closed_loop.flat_comparison.flat_closed_loop` for the flat-QP controller,
``deadbeat_closed_loop`` for the linearised deadbeat baseline, ``seen=`` for the disturbance
after the apex; tests/test_closed_loop_actuated.py checks those against
``FlatController.run`` and ``LinearizedDeadbeat.run``) and Chen 2020's definitions
(:func:`~slipoc.closed_loop.flat_comparison.apex_metrics`). The actuated plant's engine
options (a plant axis, the refusals) are checked against direct runs and named errors.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import replace

import numpy as np
import pytest

import slipoc
from slipoc import closed_loop as loop
from slipoc.closed_loop import ApexPush, FlatQP, PushAfterDecision, run_closed_loop
from slipoc.closed_loop.flat_comparison import (
    apex_metrics,
    deadbeat_closed_loop,
    flat_closed_loop,
    flat_controller,
)
from slipoc.control.flat import FlatControlOptions
from slipoc.errors import InvalidParameterError
from slipoc.viability import (
    FlatQPFactory,
    LinearDeadbeatFactory,
    Variant,
    region_of_attraction,
)
from slipoc.viability.attraction import Stable
from slipoc.viability.flat_roa import figs45, figs45_measure

LEG = slipoc.ActuatedSLIP(80.0, 11000.0, 1.0)
TARGET = (1.02, 4.5)
OPTIONS = replace(FlatControlOptions(), target_apex=TARGET)
QP = {"degree": 8, "reference": "closed_form", "limits": "constraints"}
TOL = (0.01, 0.05)


def close(a: float, b: float) -> bool:
    # The stance QP's solver keeps its first problem's scaling per process, so the same run
    # after another history agrees to ~1e-9 relative (1e-7 on a run that falls), not bitwise.
    return (math.isinf(a) and a == b) or abs(a - b) <= 1e-6 * max(1.0, abs(a), abs(b))


def test_each_row_is_the_direct_run_of_its_controller_before_and_after_the_apex():
    hs, vs = [1.3, 2.2], [3.0, 6.5]
    res = figs45(LEG, hs, vs, target=TARGET, n_strides=3, tolerance=TOL, workers=1)
    assert len(res.rows) == 16 and res.region.inside.shape == (4, 2, 2)
    ctl = flat_controller(LEG.params, TARGET, True, QP, w_max=LEG.w_max)
    seen_converged = set()
    for r in res.rows:
        start, seen = (r["h"], r["v"]), TARGET if r["after"] else None
        if r["controller"] == 0.0:
            run = flat_closed_loop(ctl, start, 3, seen=seen)
            status, apex = run.status, run.apex
            assert r["stance_failed"] == run.solver["stance_failed"]
            assert math.isfinite(r["qp_median_s"]) and r["qp_median_s"] > 0
        else:
            db = deadbeat_closed_loop(LEG.params, TARGET, start, 3, seen=seen)
            status, apex = db.status, db.apex
            assert math.isnan(r["qp_median_s"]) and r["stance_failed"] == 0
        acc, conv, k = apex_metrics(apex, TARGET, 3, TOL)
        assert r["status"] == status and r["n_apex"] == k and r["converged"] == float(conv)
        assert close(r["acc_error"], acc)
        assert close(r["last_y"], apex[-1]["y"]) and close(r["last_v"], apex[-1]["dx"])
        seen_converged.add(conv)
    assert seen_converged == {True, False}  # the grid has both verdicts
    s = res.summary()
    assert sum(v["cases"] for v in s.values()) == 16
    assert s["flat_before"]["converged"] == sum(
        r["converged"] for r in res.rows if r["controller"] == 0.0 and r["after"] == 0.0
    )


def test_the_actuated_plant_runs_on_the_engine_with_a_plant_axis():
    roa = region_of_attraction(
        LEG, [1.5], [4.0], n_strides=2, controller=FlatQPFactory(OPTIONS), target=TARGET,
        tolerance=TOL, parameters={"k": [10500.0, 11500.0]},
        disturbances=[PushAfterDecision(TARGET)], measure=figs45_measure, workers=1,
    )  # fmt: skip
    for i, k in enumerate([10500.0, 11500.0]):
        leg = LEG.replace(k=k)
        ctrl = FlatQP(leg, OPTIONS)
        cl = run_closed_loop(
            leg, ctrl, (1.5, 4.0), TARGET, 2, disturbances=[PushAfterDecision(TARGET)]
        )
        assert roa.columns["status"][i] == cl.status
        assert roa.columns["run_status"][i] == ctrl.flat_run(cl.plant_result).status
        assert close(roa.columns["final_speed"][i], cl.run.events[-1].dx)
    assert roa.columns["final_speed"][0] != roa.columns["final_speed"][1]


def test_actuated_replace_keeps_the_leg_and_follows_l0():
    leg = slipoc.ActuatedSLIP(80.0, 11000.0, 1.0, w_max=5.0, takeoff="axial_force")
    new = leg.replace(l0=1.2, g=9.7)
    assert (new.m, new.k, new.l0, new.g, new.w_max) == (80.0, 11000.0, 1.2, 9.7, 5.0)
    assert new.takeoff == "axial_force" and new.collapse_length == pytest.approx(0.06)
    assert leg.l0 == 1.0
    with pytest.raises(InvalidParameterError, match="b"):
        leg.replace(b=1.0)


def test_the_factories_are_picklable_with_a_stable_representation():
    for f in (FlatQPFactory(OPTIONS), LinearDeadbeatFactory()):
        assert "0x" not in repr(Stable(f))
        assert repr(Stable(pickle.loads(pickle.dumps(f)))) == repr(Stable(f))
    assert FlatQPFactory(OPTIONS)(LEG).controller is FlatQPFactory(OPTIONS)(LEG).controller
    with pytest.raises(InvalidParameterError):
        FlatQPFactory(OPTIONS)(slipoc.SLIP(80.0, 11000.0, 1.0))
    with pytest.raises(InvalidParameterError):
        LinearDeadbeatFactory()(LEG)


def test_the_measure_has_the_same_columns_without_a_run():
    cl = run_closed_loop(LEG, FlatQPFactory(OPTIONS)(LEG), (1.3, 4.0), TARGET, 1)
    assert set(figs45_measure(None, None)) == set(figs45_measure(cl, None))


SLIP = slipoc.SLIP(80.0, 11000.0, 1.0)
FLAT = FlatQPFactory(OPTIONS)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"energies": [806.0], "speeds": None},  # a walker's VLO levels
        {"vertical_speeds": [0.1]},  # a walker's VLO
        {"controller": None, "touchdown_angle": 0.3},  # fixed inputs: the plant runs a law
        {"controller": "damped"},  # the deadbeat shorthand is the running SLIP's
        {"decompression_stiffness": 12000.0},
        {"parameters": {"damping_ratio": [0.1]}},  # the actuated leg has no damper
        {"parameters": {"b": [1.0]}},
        {"disturbances": [loop.TerrainPreview(0.0, 1.0)]},  # flat ground only
        {"disturbances": [loop.MeasurementNoise(height=0.01)]},  # noise on the speeds only
        {"disturbances": [loop.ParameterMismatch(b=2.0)]},
        {"variants": [Variant(), Variant(model=slipoc.BSLIP(80.0, 16500.0, 1.0))]},
        {"variants": [object()]},
        # the flat controller steers to its options' target_apex whatever the loop's is
        {"target": (1.0, 4.0)},
        {"target": "start"},
        {
            "variants": [Variant(model=SLIP, controller=LinearDeadbeatFactory()), Variant()],
            "disturbances": [ApexPush({0: 0.1})],
            "plant": "improved",
        },
    ],
)
def test_bad_actuated_engine_calls_are_named_errors_and_write_nothing(tmp_path, kwargs):
    call = dict(model=LEG, heights=[1.5], speeds=[4.0], n_strides=2, controller=FLAT)
    call.update(target=TARGET, workers=1, out=tmp_path / "s", progress=False)
    call.update(kwargs)
    with pytest.raises(InvalidParameterError):
        region_of_attraction(**call)
    assert not (tmp_path / "s").exists()


def test_a_target_other_than_the_flat_controllers_is_refused_by_name():
    # (it made every row control_failed with 0 strides)
    with pytest.raises(InvalidParameterError, match="target_apex"):
        region_of_attraction(
            LEG, [1.3], [4.0], n_strides=2, controller=FLAT, target=(1.0, 4.0), workers=1,
            progress=False,
        )  # fmt: skip


def test_figs45_refuses_a_leg_that_is_not_actuated():
    with pytest.raises(InvalidParameterError, match="ActuatedSLIP"):
        figs45(SLIP, [1.5], [4.0], target=TARGET, n_strides=2)


def test_variants_share_one_grid_and_each_runs_its_own_loop(tmp_path):
    hs, vs = [1.2, 1.6], [4.0, 5.0]
    lossless = slipoc.SLIP(80.0, 11000.0, 1.0, 0.0)
    variants = [Variant(), Variant(disturbances=[ApexPush({1: 0.3})])]
    kw = dict(n_strides=3, controller=LinearDeadbeatFactory(), target=TARGET, tolerance=TOL)
    kw.update(variants=variants, workers=1, out=tmp_path / "s", chunk_size=3)
    roa = region_of_attraction(lossless, hs, vs, **kw)
    again = region_of_attraction(lossless, hs, vs, **kw)  # resumed: every chunk read back
    assert np.array_equal(again.columns["wall_s"], roa.columns["wall_s"])
    assert roa.inside.shape == (2, 2, 2) and list(roa.axes)[0] == "variant"
    speeds = roa.grid_of("final_speed")
    for v, dist in enumerate(([], [ApexPush({1: 0.3})])):
        for i, y in enumerate(hs):
            for j, s in enumerate(vs):
                ctrl = LinearDeadbeatFactory()(lossless)
                cl = run_closed_loop(lossless, ctrl, (y, s), TARGET, 3, disturbances=dist)
                assert speeds[v, i, j] == cl.run.events[-1].dx
    assert not np.array_equal(speeds[0], speeds[1])


@pytest.mark.parametrize("study", ["flat_run", "flat_roa", "flat_noise"])
def test_a_flat_study_refuses_a_takeoff_its_controller_does_not_plan(study):
    """The flat studies build their leg with Chen 2020's vertical-force take-off (the QP's
    terminal condition); another model.takeoff would be ignored, so the file is refused at
    study.type with its line, and the default and the explicit default load."""
    from slipoc import problem as P
    from slipoc.errors import ProblemFileError

    def text(takeoff):
        line = "" if takeoff is None else f'takeoff = "{takeoff}"\n'
        model = f'[model]\ntype = "actuated"\nm = 80.0\nk = 11000.0\nl0 = 1.0\n{line}'
        return model + f'[study]\ntype = "{study}"\n'

    for ok in (None, "vertical_force"):
        assert P.loads(text(ok)).study.type == study
    with pytest.raises(ProblemFileError, match="axial_force") as e:
        P.loads(text("axial_force"), file="bad.toml")
    assert e.value.key_path == "study.type" and e.value.line == 8
