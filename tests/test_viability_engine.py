"""The region-of-attraction engine (slipoc.viability.region_of_attraction) against direct runs.

Every grid point's verdict is checked against the run it stands for, made outside the sweep:
:func:`slipoc.closed_loop.run_closed_loop` from that point (with the same controller and
disturbances), and, where slipoc has an older loop of its own, that loop too
(:meth:`slipoc.BSLIP.simulate` for constant angles, :func:`slipoc.control.walking.walk` and the
rows of :mod:`slipoc.control.walking_evaluation` for Shahbazi 2017 Figs. 9-10).
"""

from __future__ import annotations

import functools
import math
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import slipoc
from slipoc.closed_loop import ApexPush, Deadbeat, MeasurementNoise, WalkingPolicy, run_closed_loop
from slipoc.control.walking import (
    EnergyRegulator,
    EnergyRegulatorOptions,
    TouchdownPolicy,
    TouchdownPolicyOptions,
    walk,
)
from slipoc.control.walking_evaluation import fig9_row, fig10_row
from slipoc.errors import CheckpointWarning, InvalidParameterError, OutputConflictError
from slipoc.ocp.gait.terrain import PiecewiseLinear
from slipoc.sim.sweep import _fingerprint, grid
from slipoc.viability import (
    DeadbeatFactory,
    FixedInputs,
    WalkingPolicyFactory,
    region_of_attraction,
)
from slipoc.viability.attraction import Stable, roa_row
from slipoc.viability.walking_roa import fig9, fig10

DAMPED = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
TARGET = (1.7, 3.5)
LOSSLESS = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
WALKER = slipoc.BSLIP(80.0, 16500.0, 1.0)
PB = TouchdownPolicyOptions(map="pb")


def disturbances():
    return [ApexPush({1: 0.2}), MeasurementNoise(height=0.002, speed=0.002, seed=3)]


def test_each_verdict_is_the_closed_loop_run_from_its_grid_point():
    ys, vs = [1.0, 1.7, 2.2], [2.0, 3.5, 5.0]
    roa = region_of_attraction(
        DAMPED, ys, vs, n_strides=5, controller=DeadbeatFactory("damped"), target=TARGET,
        tolerance=(0.01, 0.01), disturbances=disturbances(), workers=1, progress=False,
    )  # fmt: skip
    assert roa.inside.shape == (3, 3) and 0 < roa.inside.sum() < 9
    status = roa.grid_of("status")
    for i, y in enumerate(ys):
        for j, v in enumerate(vs):
            cl = run_closed_loop(
                DAMPED, Deadbeat(DAMPED, "damped"), (y, v), TARGET, 5, disturbances=disturbances()
            )
            last = cl.run.events[-1]
            assert status[i, j] == cl.status
            assert roa.grid_of("strides")[i, j] == cl.run.n_completed
            assert roa.grid_of("final_height")[i, j] == last.y
            assert roa.grid_of("final_speed")[i, j] == last.dx
            e = cl.errors()
            inside = cl.run.ok and len(e) == 5 and bool(np.all(np.abs(e[-1]) <= 0.01))
            assert roa.inside[i, j] == inside


def test_the_map_name_is_the_deadbeat_factory():
    kw = dict(n_strides=3, target=TARGET, workers=1, progress=False)
    a = region_of_attraction(DAMPED, [1.2, 1.7], [3.0, 4.0], controller="damped", **kw)
    b = region_of_attraction(DAMPED, [1.2, 1.7], [3.0, 4.0], controller=DeadbeatFactory(), **kw)
    assert np.array_equal(a.columns["final_speed"], b.columns["final_speed"])


def test_a_plant_axis_runs_the_plant_with_that_parameter():
    th = LOSSLESS.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    ratios = [0.0, 0.05, 0.2]
    roa = region_of_attraction(
        LOSSLESS, [1.0], [5.0], n_strides=6, criterion="survive", touchdown_angle=th,
        parameters={"damping_ratio": ratios}, workers=1, progress=False,
    )  # fmt: skip
    assert roa.inside.shape == (1, 1, 3)
    for j, xi in enumerate(ratios):
        leg = slipoc.SLIP(80.0, 8200.0, 1.0, b=2 * xi * math.sqrt(80.0 * 8200.0))
        run = leg.simulate(6, 1.0, 5.0, th)
        assert roa.grid_of("strides")[0, 0, j] == run.n_completed
        assert roa.grid_of("final_speed")[0, 0, j] == run.events[-1].dx
        assert roa.inside[0, 0, j] == (run.ok and run.n_completed == 6)
    assert roa.inside[0, 0, 0] and not roa.inside[0, 0, -1]  # damping stops the fixed gait


def test_constant_angles_as_an_axis_walk_as_bslip_simulate():
    thetas = np.linspace(0.2, 0.4, 5)
    roa = region_of_attraction(
        WALKER, [0.95, 1.0], energies=[826.0], n_strides=8, criterion="survive",
        touchdown_angle=thetas, workers=1, progress=False,
    )  # fmt: skip
    assert roa.inside.shape == (1, 2, 5)
    for i, y in enumerate([0.95, 1.0]):
        v = WALKER.level_speed(826.0, y)
        for j, th in enumerate(thetas):
            run = WALKER.simulate(8, y, v, float(th))
            assert roa.grid_of("strides")[0, i, j] == len(run.events) - 1
            assert roa.grid_of("status")[0, i, j] == run.status


def test_the_walking_policy_grid_walks_as_control_walk():
    ys = [0.95, 1.0]
    roa = region_of_attraction(
        WALKER, ys, energies=[826.0], n_strides=6, controller=WalkingPolicyFactory(PB),
        target="start", criterion="survive", workers=1, progress=False,
    )  # fmt: skip
    for i, y in enumerate(ys):
        v = WALKER.level_speed(826.0, y)
        r = walk(WALKER, 6, y, v, policy=TouchdownPolicy(WALKER, PB))
        cl = run_closed_loop(WALKER, WalkingPolicy(WALKER, PB), (y, v, 0.0), (y, v, 0.0), 6)
        assert roa.grid_of("strides")[0, i] == r.n_steps == cl.run.n_completed
        assert roa.grid_of("final_height")[0, i] == r.run.events[-1].y == cl.run.events[-1].y
        assert roa.grid_of("error_height")[0, i] == r.run.events[-1].y - y


def test_unreachable_starts_are_rows_outside_the_region():
    # 780 J is below m g l0 = 784.8 J: the level holds no VLO at y = l0 (Shahbazi 2017 s.6).
    assert not math.isfinite(WALKER.level_speed(780.0, 1.0))
    roa = region_of_attraction(
        WALKER, [1.0], energies=[780.0], n_strides=3, touchdown_angle=0.3, criterion="survive",
        workers=1, progress=False,
    )  # fmt: skip
    assert roa.columns["status"][0] == "unreachable" and roa.columns["strides"][0] == 0
    assert not roa.inside.any()


def test_the_criteria_read_the_columns():
    th = LOSSLESS.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    kw = dict(n_strides=4, touchdown_angle=th, workers=1, progress=False)
    ys, vs = [0.95, 1.0, 1.05], [4.8, 5.0, 5.2]
    survive = region_of_attraction(LOSSLESS, ys, vs, criterion="survive", **kw)
    near = region_of_attraction(
        LOSSLESS, ys, vs, criterion="target", target=(1.0, 5.0), tolerance=(1e-6, 1e-6), **kw
    )
    home = region_of_attraction(
        LOSSLESS, ys, vs, criterion="target", target="start", tolerance=(1e-6, 1e-6), **kw
    )
    c = near.columns
    by_hand = (
        (c["status"] == "ok")
        & (c["strides"] == 4)
        & (np.abs(c["error_height"]) <= 1e-6)
        & (np.abs(c["error_speed"]) <= 1e-6)
    )
    assert np.array_equal(near.inside.ravel(), by_hand)
    assert np.all(survive.inside[near.inside]) and survive.inside.sum() > near.inside.sum()
    # The periodic gait's apex returns onto itself: the only point on target, and home.
    assert near.inside[1, 1] and near.inside.sum() == 1 and home.inside[1, 1]


def test_a_resumed_sweep_reads_its_chunks_and_redoes_a_lost_one(tmp_path):
    th = LOSSLESS.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    kw = dict(n_strides=3, criterion="survive", touchdown_angle=th, workers=1, progress=False)
    kw.update(out=tmp_path / "s", chunk_size=3, disturbances=[ApexPush({1: 0.1})])
    ys, vs = [0.9, 1.0, 1.1], [4.0, 5.0, 6.0]
    first = region_of_attraction(LOSSLESS, ys, vs, **kw)
    chunks = sorted((tmp_path / "s").glob("*.parquet"))
    assert len(chunks) == 3
    chunks[1].unlink()
    with pytest.warns(CheckpointWarning, match="recomputing"):
        again = region_of_attraction(LOSSLESS, ys, vs, **kw)
    for k, col in first.columns.items():
        if k != "wall_s":
            nan = col.dtype.kind == "f"
            assert np.array_equal(col, again.columns[k], equal_nan=nan), k
    # The kept chunks were read back (their measured times with them), the lost one redone.
    w1, w2 = first.columns["wall_s"], again.columns["wall_s"]
    assert np.array_equal(w1[[0, 1, 2, 6, 7, 8]], w2[[0, 1, 2, 6, 7, 8]])
    assert not np.array_equal(w1[3:6], w2[3:6])


def test_the_row_arguments_are_the_same_in_every_process():
    # The sweep's fingerprint reads the row's arguments by repr: no addresses in it.
    for value in (DAMPED, disturbances(), FixedInputs(0.3), WalkingPolicyFactory(PB), fig9):
        text = repr(Stable(value))
        assert "0x" not in text
        assert repr(Stable(pickle.loads(pickle.dumps(value)))) == text
    assert repr(Stable(DAMPED)) != repr(Stable(DAMPED.replace(b=DAMPED.b * (1 + 1e-12))))


def _make(plant, angle):  # a module-level factory, bound by functools.partial
    return FixedInputs(angle)(plant)


def _outer(angle):  # a closure: its name does not say which angle it holds
    def inner(plant):
        return FixedInputs(angle)(plant)

    return inner


class _Slotted:  # an instance without a __dict__: its settings are its slots
    __slots__ = ("angle",)

    def __init__(self, angle):
        self.angle = angle

    def __call__(self, plant):
        return FixedInputs(self.angle)(plant)


def _terrain(bump):
    xs = np.linspace(0.0, 100.0, 1200)
    hs = np.zeros(1200)
    hs[700] = bump  # repr elides an array of over 1000 numbers, this one among them
    return PiecewiseLinear(np.column_stack([xs, hs]))


@pytest.mark.parametrize(
    "make",
    [
        lambda x: functools.partial(_make, angle=x),
        _Slotted,
        _terrain,
        lambda x: np.where(np.arange(1200) == 700, x, 0.0),
    ],
    ids=["partial", "slots", "terrain", "array"],
)
def test_settings_that_differ_anywhere_have_different_fingerprints(make):
    # The reviewer's collisions: each pair had one fingerprint, so a resumed sweep (out=)
    # returned the other setting's rows.
    a, b = make(0.3), make(0.35)
    assert repr(Stable(a)) != repr(Stable(b))
    assert repr(Stable(make(0.3))) == repr(Stable(a))  # and the same for the same setting
    cases = grid(apex_height=[1.0], apex_speed=[4.0])
    rows = [functools.partial(roa_row, controller=Stable(x)) for x in (a, b)]
    fps = [_fingerprint(r, cases, 50) for r in rows]
    assert fps[0] != fps[1]


def test_an_array_is_described_by_its_dtype_too():
    assert repr(Stable(np.zeros(3))) != repr(Stable(np.zeros(3, dtype=np.float32)))


@pytest.mark.parametrize("factory", [_outer(0.3), lambda plant: FixedInputs(0.3)(plant)])
def test_a_closure_or_lambda_is_refused_before_anything_is_written(tmp_path, factory):
    with pytest.raises(InvalidParameterError, match="module-level class or function"):
        region_of_attraction(
            LOSSLESS, [1.0], [4.5], n_strides=2, criterion="survive", target=(1.0, 4.5),
            controller=factory, workers=1, progress=False, out=tmp_path / "s",
        )  # fmt: skip
    assert not (tmp_path / "s").exists()


def test_a_resume_with_another_setting_refuses_the_folder_instead_of_reusing_it(tmp_path):
    kw = dict(n_strides=2, criterion="survive", target=(1.0, 4.5), workers=1, progress=False)
    ys, vs = [1.0, 1.1], [4.0, 4.5]
    runs = {
        a: region_of_attraction(
            LOSSLESS, ys, vs, controller=functools.partial(_make, angle=a), **kw
        ).columns["final_speed"]
        for a in (0.50, 0.55)
    }
    assert not np.allclose(runs[0.50], runs[0.55], equal_nan=True)  # the settings matter
    region_of_attraction(
        LOSSLESS, ys, vs, controller=functools.partial(_make, angle=0.50), out=tmp_path, **kw
    )
    with pytest.raises(OutputConflictError, match="different sweep"):
        region_of_attraction(
            LOSSLESS, ys, vs, controller=functools.partial(_make, angle=0.55), out=tmp_path, **kw
        )


def test_each_thread_gets_its_own_cached_controller():
    # A controller is mutable (reset and decided on by one run at a time), and a Dask worker
    # runs rows in several threads: one shared controller gave "Already borrowed" verdicts.
    f = DeadbeatFactory("damped")
    here = f(DAMPED)
    assert f(DAMPED) is here  # built once per thread
    with ThreadPoolExecutor(1) as ex:
        there = ex.submit(f, DAMPED).result()
        assert ex.submit(f, DAMPED).result() is there
    assert there is not here


def test_an_array_target_and_a_numpy_count_are_accepted():
    kw = dict(controller="damped", tolerance=(0.01, 0.01), workers=1, progress=False)
    ref = region_of_attraction(DAMPED, [1.5], [3.0], n_strides=2, target=TARGET, **kw)
    alt = region_of_attraction(
        DAMPED, [1.5], [3.0], n_strides=np.int64(2), target=np.array(TARGET), **kw
    )
    assert alt.n_strides == 2 and type(alt.n_strides) is int
    for k in ("status", "strides", "final_height", "final_speed", "error_height"):
        assert np.array_equal(ref.columns[k], alt.columns[k]), k


@pytest.mark.parametrize(
    "kwargs",
    [
        {"model": "slip"},
        {"n_strides": 0},
        {"criterion": "stable"},
        {"controller": 3},
        {"controller": "damped", "touchdown_angle": 0.3},
        {"controller": "damped", "target": None, "criterion": "survive"},
        {"target": (1.7,)},
        {"target": (1.7, math.nan)},
        {"tolerance": (0.01, -0.1)},
        {"tolerance": 0.01},  # a scalar: one number per target component
        {"tolerance": ("a", 0.1)},
        {"target": np.array([[1.7, 3.5]])},
        {"target": ("a", 3.5)},
        {"n_strides": 2.0},
        {"heights": [1.5, 1.0]},
        {"energies": [806.0]},  # a running plant starts at an apex, not on a VLO level
        {"parameters": {"zeta": [0.1]}},
        {"parameters": {"damping_ratio": []}},
        {"plant": "improved"},  # a map plant takes fixed inputs only
        {"decompression_stiffness": 2000.0},  # an input beside a controller
        {"plant": "nonsense", "controller": None, "touchdown_angle": 0.3},
    ],
)
def test_bad_engine_calls_are_named_errors_and_write_nothing(tmp_path, kwargs):
    call = dict(model=DAMPED, heights=[1.5], speeds=[3.0], n_strides=2, controller="damped")
    call.update(target=TARGET, workers=1, out=tmp_path / "s", progress=False)
    call.update(kwargs)
    with pytest.raises(InvalidParameterError):
        region_of_attraction(**call)
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"speeds": [1.0], "energies": [826.0]},  # one or the other
        {"speeds": None},
        {"energies": [826.0], "decompression_stiffness": 2000.0},  # the walker's input: its angle
        {"energies": [826.0], "tolerance": (0.01, 0.01, 0.01, 0.01)},
        # 3 tolerances on a 2-number target: the third compares with NaN, every point outside
        {"energies": [826.0], "target": (1.0, 1.2), "tolerance": (0.01, 0.01, 0.01)},
    ],
)
def test_bad_walking_engine_calls_are_named_errors(kwargs):
    call = dict(n_strides=2, touchdown_angle=0.3, criterion="survive", workers=1, speeds=None)
    call.update(kwargs)
    with pytest.raises(InvalidParameterError):
        region_of_attraction(WALKER, [1.0], **call)


# -- Shahbazi 2017 Figs. 9-10 on the engine, against the rows of control.walking_evaluation --

TIMES = {"decision_time_median_s", "controlled_wall_s"}


def _case(e, y, n):
    return {"m": 80.0, "k": 16500.0, "l0": 1.0, "g": 9.81, "energy": e, "y": y, "n_steps": n}


def test_fig9_on_the_engine_is_fig9_row():
    thetas = np.linspace(0.2, 0.3, 5)
    res = fig9(WALKER, [826.0], [0.9, 1.0], thetas, n_steps=8, policy=PB, workers=1)
    # An airborne start, and a start that walks under the policy and at some angles.
    assert [r["controlled_status"] for r in res.rows] == ["airborne", "ok"]
    assert res.rows[1]["n_stable_angles"] > 0
    for row in res.rows:
        scan = {"scan_lo": 0.2, "scan_hi": 0.3, "scan_n": 5}
        old = fig9_row(PB, {**_case(row["energy"], row["y"], 8), **scan})
        for k, v in old.items():
            if k not in TIMES:
                assert row[k] == v or (math.isnan(v) and math.isnan(row[k])), k


def test_fig10_on_the_engine_is_fig10_row():
    policy = TouchdownPolicyOptions(map="um_regulated")
    reg = EnergyRegulatorOptions()
    res = fig10(
        WALKER, [826.0], [0.95], [0.05, 0.2], n_steps=6, policy=policy, regulator=reg, workers=1
    )
    assert [r["xi0"] for r in res.rows] == [0.05, 0.2]
    for row in res.rows:
        case = {**_case(826.0, 0.95, 6), "xi0": row["xi0"], "stiffness_reset": 1.0}
        old = fig10_row(policy, reg, case)
        for k, v in old.items():
            assert row[k] == v or (math.isnan(v) and math.isnan(row[k])), k


def test_the_regulated_walk_regulates_its_first_vlo_energy():
    w = WALKER.replace(b=2 * 0.1 * math.sqrt(80.0 * 16500.0))
    y, v = 0.95, w.level_speed(826.0, 0.95)
    c = WalkingPolicyFactory(TouchdownPolicyOptions(map="um_regulated"), EnergyRegulatorOptions())
    ctrl = c(w)
    cl = run_closed_loop(w, ctrl, (y, v, 0.0), (y, v, 0.0), 4)
    assert ctrl.inner.regulator.target_energy == w.vlo_energy(y, v)
    reg = EnergyRegulator(w, w.vlo_energy(y, v))
    r = walk(w, 4, y, v, policy=TouchdownPolicy(w, c.policy), regulator=reg)
    assert [d.stiffness for d in ctrl.stiffness_decisions] == [d.stiffness for d in r.stiffness]
    assert cl.run.events[-1].dx == r.run.events[-1].dx


def test_a_carried_stiffness_grid_equals_control_walk_row_for_row():
    """stiffness_reset=False on a grid of levels, heights and damping ratios: every row
    equals fig10_row's (control.walking.walk with the stiffness carried over)."""
    policy, reg = TouchdownPolicyOptions(map="um_regulated"), EnergyRegulatorOptions()
    kw = dict(n_steps=6, policy=policy, regulator=reg, workers=1, progress=False)
    carried = fig10(WALKER, [806.0, 826.0], [0.94, 0.97], [0.05, 0.2], stiffness_reset=False, **kw)
    assert len(carried.rows) == 8
    for row in carried.rows:
        case = {**_case(row["energy"], row["y"], 6), "xi0": row["xi0"], "stiffness_reset": 0.0}
        old = fig10_row(policy, reg, case)
        assert all(row[k] == v for k, v in old.items() if k != "energy_error_last"), row
        # The last energy is taken at the carried stiffness, as walk() does.
        assert row["energy_error_last"] == old["energy_error_last"] or (
            math.isnan(row["energy_error_last"]) and math.isnan(old["energy_error_last"])
        )
    assert {r["status"] for r in carried.rows} >= {"ok"}


def test_fig10_with_the_stiffness_carried_over_equals_control_walk():
    # Carried over, each step starts at the stiffness the one before set: the engine runs
    # run_closed_loop(stiffness_reset=False), which must equal the rows walk() gives.
    policy, reg = TouchdownPolicyOptions(map="um_regulated"), EnergyRegulatorOptions()
    kw = dict(n_steps=3, policy=policy, regulator=reg, workers=1, progress=False)
    kw.update(example_point=(806.0, 0.96, 0.05))
    carried = fig10(WALKER, [806.0], [0.96], [0.05], stiffness_reset=False, **kw)
    reset = fig10(WALKER, [806.0], [0.96], [0.05], **kw)
    assert carried.region is not None and reset.region is not None
    old = fig10_row(policy, reg, {**_case(806.0, 0.96, 3), "xi0": 0.05, "stiffness_reset": 0.0})
    assert all(carried.rows[0][k] == v for k, v in old.items())
    ks = [u["stiffness"] for u in carried.example.run.inputs]
    assert ks[0] == WALKER.k and all(b > a for a, b in zip(ks, ks[1:], strict=False))  # ratchet
    assert all(u["stiffness"] == WALKER.k for u in reset.example.run.inputs)
    assert carried.summary()["example"]["xi0"] == 0.05
