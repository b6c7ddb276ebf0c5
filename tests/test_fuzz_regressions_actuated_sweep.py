"""Plain regression tests of the fuzz suite's findings in the actuated SLIP and the sweeps.

One deterministic test per falsifying example of tests/test_fuzz_api.py,
tests/test_fuzz_sweep.py and tests/test_fuzz_cli.py (issue 9, "Nothing lost,
nothing silently wrong"): the error is a named slipoc error, never a
TypeError/KeyError/AttributeError/OSError, and a refused run leaves the folder
as it was.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

import slipoc
from slipoc.actuated_slip import FlatOutputs, FlightState, StanceState
from slipoc.errors import (
    CheckpointWarning,
    InvalidParameterError,
    ManifestError,
    OutputConflictError,
    OutputFolderError,
)
from slipoc.rows import step_row, stride_row
from slipoc.sim import actuated as sim_actuated
from slipoc.sim import sweep as sw
from slipoc.sim.sweep import MissingCaseKeyError
from slipoc.transaction import OutputTransaction, Owner, read_manifest

APEX = FlightState.apex(1.02, 4.5, 0.3)


@pytest.fixture(scope="module")
def leg():
    return slipoc.ActuatedSLIP(m=80, k=11000, l0=1)


def snapshot(folder: Path) -> dict | None:
    if not folder.exists():
        return None
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else "<dir>"
        for p in sorted(folder.rglob("*"))
    }


# -- ActuatedSLIP: a tiny control period -------------------------------------------------------
def test_a_control_period_needing_too_many_samples_is_refused_at_once(leg):
    """test_a_tiny_control_period_does_not_hang: 1e-300 s would be 5e299 ZOH samples."""
    t0 = time.perf_counter()
    with pytest.raises(InvalidParameterError, match="1,000,000 control samples") as e:
        leg.simulate(APEX, None, 0.5, mode="zoh", control_period=1e-300)
    assert time.perf_counter() - t0 < 1.0
    assert e.value.name == "control_period"
    # Just above the bound: refused; the exact mode does not sample, so the period is unused.
    with pytest.raises(InvalidParameterError):
        leg.simulate(APEX, None, 1.0, mode="zoh", control_period=0.999e-6)
    assert sim_actuated.MAX_CONTROL_SAMPLES == 1_000_000
    r = leg.simulate(APEX, None, 0.5, mode="exact", control_period=1e-300, stop_at="touchdown")
    assert r.ok and r.final.kind == "touchdown"


# -- ActuatedSLIP maps ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "method, args",
    [
        ("flat_from_state", (None,)),
        ("flat_from_state", (StanceState("a", 0.0, 0.9, 0.0),)),
        ("flat_from_state", (StanceState(math.nan, 0.0, 0.9, 0.0),)),
        ("flat_from_state", (StanceState(0.1, 0.0, 0.9, 0.0), "ab")),
        ("flat_from_state", (StanceState(0.1, 0.0, 0.9, 0.0), [1.0, 2.0, 3.0])),
        ("flat_from_state", (StanceState(0.1, 0.0, 0.9, 0.0), (True, 0.0))),
        ("flat_from_state", (StanceState(0.1, 0.0, -0.9, 0.0),)),  # l <= 0
        ("flat_from_state", (StanceState(2.0, 0.0, 0.9, 0.0),)),  # the mass below the ground
        ("to_flight", (FlightState(0.0, 1.0, 2.0, 0.0, 0.1),)),
        ("to_stance", (FlightState(None, 1.0, 2.0, 0.0, 0.1),)),
        ("to_stance", (FlightState(0.0, 0.0, 2.0, 0.0, 0.1),)),  # y = 0: the mass on the ground
        ("to_stance", (FlightState(0.0, 1.0, 2.0, 0.0, 0.1), math.inf)),
        ("energy", ("apex",)),
        ("energy", ((0.0, 0.9, 0.0, 0.0),)),
        ("state_from_flat", ([0.9, 0.0, 1.0],)),
        ("state_from_flat", (FlatOutputs(0.0, math.inf, 1.0, 0.0, 0.0, -9.81),)),
        ("state_from_flat", (FlatOutputs(0.3, 0.0, 1.0, 0.0, 0.0, -9.81),)),  # y2 = 0
        ("flat_plan", (StanceState(0.1, 0.0, 0.9, 0.0), None)),
        ("flat_plan", ([], [1.0])),
        ("flat_plan", ("ab", [1.0])),
        ("flat_plan", ([0.0, 1.0], [[1.0], [2.0, 3.0]])),
        ("flat_plan", ([0.0], [1.0], math.nan)),
    ],
)
def test_actuated_maps_refuse_what_their_docstrings_exclude(leg, method, args):
    """test_actuated_maps_raise_only_slipoc_errors: AttributeError, TypeError, ValueError."""
    with pytest.raises(InvalidParameterError):
        getattr(leg, method)(*args)


@pytest.mark.parametrize(
    "call",
    [
        lambda a: a.flat_from_state(StanceState(0.1, 1e200, 1e200, 0.0)),
        lambda a: a.to_flight(StanceState(0.1, 1e200, 1e200, 0.0)),
        lambda a: a.energy(StanceState(0.1, 1e200, 1e200, 0.0)),
        lambda a: a.state_from_flat(FlatOutputs(1e-200, 1e-200, 1e200, 1e200, 0.0, 0.0)),
        lambda a: a.simulate(FlightState(0.0, 1.0, 2.1e153, 0.0), None, 0.25),
        lambda a: a.simulate(StanceState(0.1, 0.0, 0.9, 1e10), None, 0.25),
    ],
)
def test_a_state_outside_the_numerical_domain_is_refused(leg, call):
    """test_actuated_simulate_raises_only_slipoc_errors: an apex speed of 2.1e153 ran "ok"
    with an infinite flight energy; every state field is now held to |v| <= 1e9."""
    with pytest.raises(InvalidParameterError, match=r"1e\+09"):
        call(leg)


def test_a_map_that_overflows_inside_the_domain_is_refused_not_returned_as_inf(leg):
    # The mass 1e-200 m from the foot: r^2 underflows to 0 and the angle rate is 1/0.
    flat = FlatOutputs(1e-200, 1e-200, 1e9, 1e9, 0.0, 0.0)
    with pytest.raises(InvalidParameterError, match="overflows"):
        leg.state_from_flat(flat)


def test_the_maps_still_invert_each_other(leg):
    s = StanceState(0.2, -1.5, 0.93, -0.4, foot_x=0.7)
    inv = leg.state_from_flat(leg.flat_from_state(s, (0.01, 5.0)), 0.7)
    assert astuple(inv.state) == pytest.approx(astuple(s), abs=1e-12)
    assert tuple(inv.input) == pytest.approx((0.01, 5.0), abs=1e-10)
    back = leg.to_stance(leg.to_flight(s), foot_x=0.7)
    assert astuple(back) == pytest.approx(astuple(s), abs=1e-12)
    assert math.isfinite(leg.energy(s, np.array([0.01, 5.0])))


# -- ActuatedSLIP.simulate ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "state",
    [
        {"apex_height": 1.0},  # KeyError: 'apex_speed'
        {"l": 0.9},
        {"y": 1.0},
        {},
        {"apex_height": 1.0, "apex_speed": 3.0, "foo": 1.0},  # TypeError from the dataclass
        {"height": 1.0},
        {"theta": 0.1, "thetadot": 0.0, "l": 0.9, "ldot": 0.0, "x": 0.0},
        (0.0, 1.0, 3.0, 0.0, 0.1),
        "apex",
        None,
        FlightState(0.0, -1.0, 3.0, 0.0, 0.1),
        StanceState(0.1, 0.0, 0.01, 0.0),  # shorter than the collapse length
    ],
)
def test_an_invalid_initial_state_is_an_invalid_parameter_error(leg, state):
    """test_actuated_simulate_raises_only_slipoc_errors: {"apex_height": 1.0} gave KeyError."""
    with pytest.raises(InvalidParameterError, match="initial_state"):
        leg.simulate(state, None, 0.5)


def test_every_dict_form_of_the_initial_state_is_accepted(leg):
    for d in (
        {"apex_height": 1.02, "apex_speed": 4.5},
        {"apex_height": 1.02, "apex_speed": 4.5, "theta": 0.3},
        {"x": 0.0, "y": 1.02, "dx": 4.5, "dy": 0.0},
        {"theta": 0.1, "thetadot": -3.0, "l": 0.95, "ldot": -0.5, "foot_x": 0.2},
    ):
        r = leg.simulate(d, None, 0.05)
        assert r.status in slipoc.STATUSES or r.status in sim_actuated.STATUSES


def test_numpy_integers_are_event_counts(leg):
    r = leg.simulate(APEX, None, 2.0, stop_at="touchdown", stop_count=np.int64(1))
    assert r.ok and len(r.touchdowns) == 1
    with pytest.raises(InvalidParameterError, match="stop_count"):
        leg.simulate(APEX, None, 2.0, stop_at="touchdown", stop_count=np.float64(1.0))


class _LawBug(Exception):
    pass


def _raising_law(t, s):
    raise _LawBug("the user's law")


@pytest.mark.parametrize(
    "flight, why",
    [
        (_raising_law, "_LawBug"),
        (lambda t, s: "ab", "returning 1 number"),
        (lambda t, s: None, "returning 1 number"),
        (lambda t, s: (0.0, 1.0), "returning 1 value"),
        (lambda t, s: math.nan, "undefined or non-finite"),
    ],
)
def test_a_zoh_law_that_fails_ends_the_run_with_control_failed(leg, flight, why):
    """A user's law is sampled mid-run under ZOH: its failure is a status (as in
    SLIP.simulate), with what it raised in ``result.error``; nothing is raised."""
    r = leg.simulate(APEX, {"flight": flight}, 0.5, mode="zoh")
    assert r.status == "control_failed" and why in r.reason, r.reason
    assert [e.kind for e in r.events] == ["start", "control_failed"]
    if flight is _raising_law:
        assert isinstance(r.error, _LawBug)
        with pytest.raises(slipoc.SolveError) as e:
            r.raise_for_status()
        assert e.value.__cause__ is r.error


@pytest.mark.parametrize(
    "stance_time, why",
    [
        (lambda t, s: (_ for _ in ()).throw(_LawBug("T_S")), "raised _LawBug"),
        (lambda t, s: "0.2", "not a number"),
        (lambda t, s: True, "not a number"),
        (lambda t, s: -0.1, "not a positive"),
        (lambda t, s: math.nan, "not a positive"),
    ],
)
def test_a_stance_time_callable_that_fails_ends_the_run_with_control_failed(leg, stance_time, why):
    """A string stance time was float()-ed into a number; an exception propagated."""
    r = leg.simulate(APEX, None, 1.0, takeoff="planned", stance_time=stance_time)
    assert r.status == "control_failed" and why in r.reason, r.reason
    assert [e.kind for e in r.events] == ["start", "touchdown", "control_failed"]


# -- grids, cases and rows ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "axis",
    [
        {"value": 1.0},  # TypeError: float() argument must be ... not 'dict'
        {},
        None,
        "1.0",
        b"1",
        True,
        [True, False],
        1 + 1j,
        np.zeros((2, 2)),
        np.array("1.0"),
        [[1.0, 2.0], [3.0]],
        [1.0, 10**400],
        object(),
    ],
)
def test_a_grid_axis_that_is_not_numbers_is_refused(axis):
    for f in (sw.grid, sw.product_size):
        with pytest.raises(InvalidParameterError, match="'a'|a must"):
            f(a=axis, b=[1.0, 2.0])


def test_grid_keeps_its_results_for_valid_axes():
    g = sw.grid(a=[1.0, 2.0], b=np.array([3.0, 4.0, 5.0]), c=7)
    assert list(g) == ["a", "b", "c"] and sw.n_cases(g) == 6
    assert sw.product_size(a=[1, 2], b=[3, 4, 5], c=7) == 6
    assert g["a"].tolist() == [1.0] * 3 + [2.0] * 3 and g["c"].tolist() == [7.0] * 6
    assert np.isnan(sw.grid(a=[math.nan, 1.0])["a"][0])  # NaN: an absent optional input
    assert sw.grid() == {} and sw.product_size() == 1


@pytest.mark.parametrize("cases", [5, {}, [1.0, 2.0], {"a": [1.0], "b": [1.0, 2.0]}, {"a": "x"}])
def test_n_cases_refuses_what_is_not_equal_columns(cases):
    with pytest.raises(InvalidParameterError):
        sw.n_cases(cases)


STRIDE = {
    "m": 1.0,
    "k": 1000.0,
    "l0": 1.0,
    "b": 0.5,
    "apex_height": 1.3,
    "apex_speed": 2.0,
    "touchdown_angle": 0.2,
}


def test_a_row_function_called_with_a_case_missing_a_key_names_it():
    """stride_row({...}) without "b" gave a bare KeyError."""
    case = {k: v for k, v in STRIDE.items() if k != "b"}
    with pytest.raises(MissingCaseKeyError, match="'b'") as e:
        stride_row(case)
    assert isinstance(e.value, InvalidParameterError) and isinstance(e.value, KeyError)
    with pytest.raises(MissingCaseKeyError, match="'vlo_height'"):
        step_row({"m": 80.0, "k": 20000.0, "l0": 1.0, "b": 0.0})
    for bad in (5, None, [1.0]):
        with pytest.raises(InvalidParameterError, match="case"):
            stride_row(bad)
    row = stride_row({**STRIDE, "g": 9.81, "liftoff_length": math.nan, "other": 1.0})
    assert row["status"] == slipoc.SLIP(1.0, 1000.0, 1.0, 0.5).stride(1.3, 2.0, 0.2).status


@pytest.mark.parametrize("out", [5, 1.5, b"out", ["out"], True])
def test_a_sweep_out_that_is_not_a_path_is_refused_before_anything(tmp_path, out):
    """sweep(out=5) gave TypeError from os.fspath."""
    cases = sw.grid(**{k: [v] for k, v in STRIDE.items()})
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        with pytest.raises(InvalidParameterError, match="out must be a folder path"):
            sw.sweep(stride_row, cases, out=out, workers=1, progress=False)
    finally:
        os.chdir(cwd)
    assert list(tmp_path.iterdir()) == []


# -- manifests and the output transaction ------------------------------------------------------
def _cases2():
    return {k: [v, v] for k, v in STRIDE.items()} | {"apex_height": [1.2, 1.3]}


def test_a_manifest_entry_that_is_not_a_table_is_a_manifest_error(tmp_path):
    """A sweep resumed over {"files": {"chunk_000000.parquet": 5}} raised AttributeError."""
    out = tmp_path / "s"
    sw.sweep(stride_row, _cases2(), out=out, workers=1, chunk_size=1, progress=False)
    doc = json.loads((out / "manifest.json").read_text())
    doc["files"]["chunk_000000.parquet"] = 5
    (out / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(ManifestError, match="chunk_000000.parquet is not a table"):
        read_manifest(out, "manifest.json")
    before = snapshot(out)
    with pytest.raises(ManifestError, match="manifest.json"):
        sw.sweep(stride_row, _cases2(), out=out, workers=1, chunk_size=1, progress=False)
    assert snapshot(out) == before
    rows = sw.sweep(
        stride_row, _cases2(), out=out, workers=1, chunk_size=1, progress=False, force=True
    )
    assert rows["apex_height"].tolist() == [1.2, 1.3]


def test_forcing_over_a_manifest_entry_that_is_not_a_table_writes_the_run(tmp_path):
    """--force over {"files": {"results.json": 5}} raised TypeError ({**v, "pending": True})."""
    out = tmp_path / "o"
    owner = Owner("simulate", str(tmp_path / "p.toml"))
    with OutputTransaction(out, owner) as tx:
        tx.write_text("results.json", "{}")
        tx.commit()
    (out / ".slipoc-manifest.json").write_text('{"files": {"results.json": 5}}')
    with pytest.raises(ManifestError):
        OutputTransaction(out, owner).open()
    with OutputTransaction(out, owner, force=True) as tx:
        tx.write_text("results.json", '{"new": 1}')
        tx.commit()
    assert (out / "results.json").read_text() == '{"new": 1}'


def test_a_users_folder_named_like_a_file_the_run_writes_is_refused_before_any_move(tmp_path):
    """With force, o/results.json/ was found while moving: events.csv was left behind."""
    out = tmp_path / "o"
    (out / "results.json").mkdir(parents=True)
    (out / "results.json" / "mine.txt").write_text("keep")
    before = snapshot(out)
    tx = OutputTransaction(out, Owner("simulate", "p"), force=True).open()
    tx.write_text("events.csv", "t\n")
    tx.write_text("results.json", "{}")
    with pytest.raises(OutputConflictError, match="a folder named results.json") as e:
        tx.commit()
    assert e.value.foreign == ("results.json",)
    tx.abort()
    assert snapshot(out) == before


def test_an_out_name_longer_than_the_file_system_allows_is_a_named_error(tmp_path):
    """Path.exists() raised OSError (ENAMETOOLONG) outside the transaction's try."""
    with pytest.raises(OutputFolderError, match="too long"):
        OutputTransaction(tmp_path / ("x" * 256), Owner("simulate", "p")).open()
    assert list(tmp_path.iterdir()) == []


def test_a_refused_out_leaves_no_new_parent_folder(tmp_path):
    """mkdir(parents=True) created new/ and failed on the long leaf: new/ was not recorded."""
    with pytest.raises(OutputFolderError, match="too long"):
        OutputTransaction(tmp_path / "new" / "deeper" / ("y" * 256), Owner("simulate", "p")).open()
    assert list(tmp_path.iterdir()) == []


def test_a_resumed_sweep_still_reports_a_damaged_chunk(tmp_path):
    out = tmp_path / "s"
    sw.sweep(stride_row, _cases2(), out=out, workers=1, chunk_size=1, progress=False)
    (out / "chunk_000001.parquet").write_bytes(b"garbage")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rows = sw.sweep(stride_row, _cases2(), out=out, workers=1, chunk_size=1, progress=False)
    msgs = [str(w.message) for w in caught if issubclass(w.category, CheckpointWarning)]
    assert len(msgs) == 1 and "chunk_000001.parquet" in msgs[0] and "cases 1 to 1" in msgs[0]
    assert rows["apex_height"].tolist() == [1.2, 1.3]


class _Stop(Exception):
    pass


_CALLS = {"n": 0, "stop": None}


def _stopping_row(case):
    _CALLS["n"] += 1
    if _CALLS["stop"] is not None and _CALLS["n"] >= _CALLS["stop"]:
        raise _Stop(_CALLS["n"])
    return stride_row(case)


def _run(out, stop=None, **kw):
    _CALLS.update(n=0, stop=stop)
    cases = {k: [v] * 4 for k, v in STRIDE.items()} | {"apex_height": [1.2, 1.3, 1.4, 1.5]}
    try:
        return sw.sweep(
            _stopping_row, cases, out=out, workers=1, chunk_size=1, progress=False, **kw
        )
    finally:
        _CALLS["stop"] = None


def test_chunks_beside_a_deleted_manifest_are_refused_then_recomputed(tmp_path):
    """A deleted manifest: the chunks and the journal belong to no recorded run."""
    out = tmp_path / "s"
    with pytest.raises(_Stop):
        _run(out, stop=4)  # the probe call, chunks 0 and 1, stopped in chunk 2
    assert sorted(p.name for p in out.glob("chunk_*")) == [
        "chunk_000000.parquet",
        "chunk_000001.parquet",
    ]
    (out / "manifest.json").unlink()
    before = snapshot(out)
    with pytest.raises(OutputConflictError, match=str(out)):
        _run(out)
    assert snapshot(out) == before
    # Forced, and interrupted again after recomputing chunk 0: the old journal (which
    # recorded chunk 1 of the unrecorded run) must not make chunk 1 trusted later.
    with pytest.raises(_Stop):
        _run(out, stop=3, force=True)
    journal = (out / ".slipoc-partial" / "journal.jsonl").read_text()
    assert "chunk_000001.parquet" not in journal and "chunk_000000.parquet" in journal
    with pytest.raises(OutputConflictError, match="chunk_000001.parquet"):
        _run(out)  # the unrecorded chunk 1 is still a file nothing records
    rows = _run(out, force=True)
    assert _CALLS["n"] == 3 + 1  # chunks 1 to 3 and the probe; chunk 0 is recorded
    assert rows["apex_height"].tolist() == [1.2, 1.3, 1.4, 1.5]
    assert set(json.loads((out / "manifest.json").read_text())["files"]) == {
        f"chunk_{i:06d}.parquet" for i in range(4)
    }


def test_a_deleted_manifest_with_no_chunk_left_is_a_fresh_sweep(tmp_path):
    """Nothing to protect (at most a journal, which names no owner): recompute, warn of none."""
    out = tmp_path / "s"
    with pytest.raises(_Stop):
        _run(out, stop=4)
    (out / "manifest.json").unlink()
    for p in out.glob("chunk_*"):
        p.unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CheckpointWarning)
        rows = _run(out)
    assert _CALLS["n"] == 4 + 1
    assert rows["apex_height"].tolist() == [1.2, 1.3, 1.4, 1.5]
    assert sorted(os.listdir(out)) == [f"chunk_{i:06d}.parquet" for i in range(4)] + [
        "manifest.json"
    ]


def test_an_actuated_run_over_the_dense_sample_budget_keeps_its_events():
    """A dense_dt that would need more than MAX_DENSE_SAMPLES samples for the run: the status
    says so (too_many_samples), the events are kept and nothing is allocated for samples."""
    import dataclasses

    from slipoc.actuated_slip import ActuatedSLIP, FlightState

    leg = ActuatedSLIP(m=80.0, k=11000.0, l0=1.0)
    leg.tolerances = dataclasses.replace(leg.tolerances, dense_dt=1e-7)
    res = leg.simulate(
        FlightState.apex(1.02, 4.5, theta=0.52), None, 2.0, stop_at="apex", stop_count=1, dense=True
    )
    assert res.status == "too_many_samples" and res.trajectory is None
    assert res.events and "MAX_DENSE_SAMPLES" in res.reason
