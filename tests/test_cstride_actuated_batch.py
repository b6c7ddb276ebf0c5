"""The actuated run's batch (slipoc.sim.cstride_actuated_batch): each case is the one-start
run (slipoc.sim.cstride_actuated.run) of its start, in C and in Python; no case depends on
the ones before it; bad starts are named errors from Python and the bad-input code from C."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slipoc.codegen import compilation_enabled
from slipoc.errors import InvalidParameterError
from slipoc.sim import cstride_actuated as CA
from slipoc.sim import cstride_actuated_batch as CB
from tests.test_cstride_actuated import LAWS, TH_TD, X0, _settings

needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")
BAD = CA.STATUS_CODES.index("bad_input")
#: Starts around the test apex (heights 0.95-1.1 m, speeds 4-4.6 m/s): the third falls
#: after two apexes (LAWS hold a touchdown angle too steep for it); the fourth's leg is held
#: 0.3 rad above the ground: it falls in the first stance.
STARTS = np.array(
    [
        [0.0, 4.5, 1.02, 0.0, TH_TD],
        [0.3, 4.0, 0.95, 0.0, TH_TD],
        [-1.0, 4.6, 1.10, 0.0, TH_TD],
        [0.0, 1.0, 0.9, 0.0, math.pi - 0.3],
        [0.0, 4.3, 1.05, 0.0, TH_TD],
    ]
)
FEET = np.array([0.0, 0.3, -1.2, 0.0, 0.1])


def _assert_case_is_the_run(out: CB.ActuatedBatch, i: int, r: CA.ApexRun, n: int) -> None:
    """Case ``i`` of a batch, field by field, the one-start run ``r`` (bit for bit)."""
    k = len(r.apex) - 1
    assert CA.STATUS_CODES[out.status[i]] == r.status and out.n_apex[i] == k
    np.testing.assert_array_equal(out.apex[i, :k], r.apex[1:])
    np.testing.assert_array_equal(out.plans[i, :k], r.plans[1:])
    assert np.all(np.isnan(out.apex[i, k:])) and out.apex.shape[1] == n
    assert dict(zip(CA.STATS, out.stats[i].tolist(), strict=True)) == r.stats


@needs_cc
def test_each_case_of_the_c_batch_is_the_one_start_run():
    """Five starts (one that falls) x 3 strides in one C call: each case as ``run``'s."""
    n = 3
    out = CB.run_batch(LAWS, _settings(n), STARTS, n, foot_x=FEET)
    for i in range(len(STARTS)):
        _assert_case_is_the_run(out, i, CA.run(LAWS, _settings(n), STARTS[i], n, foot_x=FEET[i]), n)
    assert out.status_names().tolist() == ["ok", "ok", "fell", "fell", "ok"]
    assert out.n_apex.tolist() == [3, 3, 2, 0, 3]
    assert out.reason_text(0) == "" and "ground" in out.reason_text(3)
    assert np.all(out.stat("stance_plans")[[0, 1, 4]] >= 10)


@needs_cc
def test_no_case_depends_on_the_ones_before_it():
    """The stance plan counts up at every re-plan (LAWS): a plan not reset per case would
    carry over. The batch in reverse order gives the same cases, reversed, bit for bit."""
    n = 2
    fwd = CB.run_batch(LAWS, _settings(n), STARTS, n, foot_x=FEET)
    rev = CB.run_batch(LAWS, _settings(n), STARTS[::-1], n, foot_x=FEET[::-1])
    for f in dataclasses.fields(fwd):
        np.testing.assert_array_equal(getattr(fwd, f.name), getattr(rev, f.name)[::-1])
    twice = CB.run_batch(LAWS, _settings(n), np.vstack([STARTS[:1]] * 3), n)
    np.testing.assert_array_equal(twice.apex[0], twice.apex[2])


def test_the_python_batch_is_the_python_run_and_the_c_batch():
    """Python: each case as ``run(backend="python")``; and the C batch within 1e-12 with
    the same counters (the C and Python runs agree so, tests/test_cstride_actuated.py)."""
    n, starts, feet = 2, STARTS[[0, 3]], FEET[[0, 3]]
    py = CB.run_batch(LAWS, _settings(n), starts, n, foot_x=feet, backend="python")
    for i in range(2):
        r = CA.run(LAWS, _settings(n), starts[i], n, foot_x=feet[i], backend="python")
        _assert_case_is_the_run(py, i, r, n)
    if compilation_enabled():
        c = CB.run_batch(LAWS, _settings(n), starts, n, foot_x=feet)
        np.testing.assert_array_equal(c.status, py.status)
        np.testing.assert_allclose(c.apex, py.apex, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(c.stats, py.stats)


@needs_cc
def test_columns_and_a_scalar_foot_are_the_array_form():
    cols = {name: STARTS[:2, j] for j, name in enumerate(CB.START_COLUMNS)}
    a = CB.run_batch(LAWS, _settings(1), cols, 1, foot_x=0.3)
    b = CB.run_batch(LAWS, _settings(1), STARTS[:2], 1, foot_x=[0.3, 0.3])
    np.testing.assert_array_equal(a.apex, b.apex)


def test_bad_starts_are_named_errors_naming_the_row():
    bad = STARTS.copy()
    bad[2, 2] = math.nan
    with pytest.raises(InvalidParameterError, match=r"starts\[2\]\.z"):
        CB.run_batch(LAWS, _settings(1), bad, 1)
    bad[2, 2] = -0.1
    with pytest.raises(InvalidParameterError, match=r"starts\[2\]\.z"):
        CB.run_batch(LAWS, _settings(1), bad, 1, backend="python")
    bad = STARTS.copy()
    bad[4, 4] = math.inf
    with pytest.raises(InvalidParameterError, match=r"starts\[4\]\.theta_s"):
        CB.run_batch(LAWS, _settings(1), bad, 1)
    with pytest.raises(InvalidParameterError, match=r"foot_x\[1\]"):
        CB.run_batch(LAWS, _settings(1), STARTS, 1, foot_x=[0, math.nan, 0, 0, 0])
    with pytest.raises(InvalidParameterError, match="at least one start"):
        CB.run_batch(LAWS, _settings(1), np.empty((0, 5)), 1)
    with pytest.raises(InvalidParameterError, match="starts"):
        CB.run_batch(LAWS, _settings(1), X0, 1)  # one start is a (1, 5) array
    with pytest.raises(InvalidParameterError, match="starts"):
        CB.run_batch(LAWS, _settings(1), {"y": [0.0]}, 1)
    with pytest.raises(InvalidParameterError, match="foot_x"):
        CB.run_batch(LAWS, _settings(1), STARTS, 1, foot_x=[0.0, 1.0])
    with pytest.raises(InvalidParameterError, match="n_strides"):
        CB.run_batch(LAWS, _settings(1), STARTS, 0)
    with pytest.raises(InvalidParameterError, match="settings.max_steps"):
        s = dataclasses.replace(_settings(1), max_steps=500)
        CB.run_batch(LAWS, s, STARTS, 1, backend="python")
    with pytest.raises(InvalidParameterError, match="backend"):
        CB.run_batch(LAWS, _settings(1), STARTS, 1, backend="fortran")


@needs_cc
def test_the_c_entry_gives_a_bad_row_the_bad_input_code_and_runs_the_others():
    """From C (no Python screen): a NaN start and a start below the ground get the
    bad-input code, no apex and zero counters; the others are their runs, with the laws'
    work arrays in the caller's buffer or (NULL) on the stack alike."""
    lib = CA.compiled(LAWS)
    assert lib is not None
    n, nv = 2, 8 + 2
    starts = STARTS[[0, 1, 2]].copy()
    starts[1, 1], starts[2, 2] = math.nan, -0.5
    cfg, feet = _settings(n).vector(LAWS), np.zeros(3)
    outs = []
    for work in (np.empty(lib.work_size // 8 + 1), None):
        status, n_apex = np.empty(3, np.intc), np.empty(3, np.intc)
        apex, stats = np.empty((3, n, nv)), np.empty((3, 8))
        ptr = None if work is None else work.ctypes.data
        code = lib.batch(3, cfg.ctypes.data, starts.ctypes.data, feet.ctypes.data, n, ptr,
                         status.ctypes.data, n_apex.ctypes.data, apex.ctypes.data,
                         stats.ctypes.data)  # fmt: skip
        assert code == 0
        assert status.tolist() == [0, BAD, BAD] and n_apex.tolist() == [n, 0, 0]
        assert np.all(np.isnan(apex[1:])) and np.all(stats[1:] == 0.0)
        outs.append((apex, stats))
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
    r = CA.run(LAWS, _settings(n), starts[0], n)
    np.testing.assert_array_equal(outs[0][0][0, :, :8], r.apex[1:])
    z = np.zeros(1)
    args = (cfg.ctypes.data, starts.ctypes.data, None, 0, None, *([z.ctypes.data] * 4))
    assert lib.batch(1, *args) == -1  # n_strides < 1
