"""Sweeps: parallel equals serial, streaming to disk, resume, progress."""

import concurrent.futures as cf
import json
import multiprocessing as mp
import os
import signal
import time

import numpy as np
import pytest

import slipoc
from slipoc.grids import ANKARALI2010_AXES, ankarali2010_grid, ankarali2010_size
from slipoc.rows import step_row, stride_row
from slipoc.sim import sweep as sw


def _cases():
    return sw.grid(
        m=[1.0],
        k=[900.0, 1600.0],
        l0=[1.0],
        b=[0.0, 6.0],
        g=[9.81],
        apex_height=[1.3, 1.6],
        apex_speed=[2.0, 4.0],
        touchdown_angle=np.linspace(0.05, 0.4, 5),
    )


def test_parallel_equals_serial_and_single_strides():
    cases = _cases()
    a = sw.sweep(stride_row, cases, workers=1, chunk_size=7, progress=False)
    b = sw.sweep(stride_row, cases, workers=2, chunk_size=7, progress=False)
    assert list(a["status"]) == list(b["status"])
    np.testing.assert_array_equal(a["apex_y"], b["apex_y"])
    i = 13
    s = slipoc.SLIP(1.0, cases["k"][i], 1.0, cases["b"][i]).stride(
        cases["apex_height"][i], cases["apex_speed"][i], cases["touchdown_angle"][i]
    )
    assert a["status"][i] == s.status
    assert a["apex_x"][i] == s.apex.x if s.ok else np.isnan(a["apex_x"][i])


def test_interrupted_sweep_resumes_and_loses_nothing(tmp_path):
    cases = _cases()
    full = sw.sweep(stride_row, cases, workers=1, chunk_size=10, progress=False)
    calls = {"n": 0}

    def flaky(case):
        calls["n"] += 1
        if calls["n"] > 35:  # dies in the 4th chunk (the first call warms up)
            raise KeyboardInterrupt
        return stride_row(case)

    with pytest.raises(KeyboardInterrupt):
        sw.sweep(flaky, cases, out=tmp_path, workers=1, chunk_size=10, progress=False)
    written = sorted(p.name for p in tmp_path.glob("chunk_*.parquet"))
    assert written == ["chunk_000000.parquet", "chunk_000001.parquet", "chunk_000002.parquet"]
    assert not list(tmp_path.glob(".chunk_*"))  # no half-written chunk left behind
    resumed_calls = {"n": 0}

    def counting(case):
        resumed_calls["n"] += 1
        return stride_row(case)

    counting.__qualname__ = flaky.__qualname__  # same sweep identity as the first run
    counting.__module__ = flaky.__module__
    out = sw.sweep(counting, cases, out=tmp_path, workers=1, chunk_size=10, progress=False)
    n = sw.n_cases(cases)
    assert resumed_calls["n"] == n - 30 + 1  # only the missing chunks (+1 warm-up)
    np.testing.assert_array_equal(out["apex_y"], full["apex_y"])
    assert json.loads((tmp_path / "manifest.json").read_text())["n_cases"] == n


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_stopping_the_workers_ends_the_chunks_in_flight():
    # What Ctrl-C of a parallel sweep does: the workers' chunks in flight are lost anyway,
    # so their processes are ended at once instead of waited for (before, shutdown forgot
    # the processes first and the interrupt waited for every chunk in flight).
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    # A worker inheriting a handler that ignores SIGTERM (say an application's) still ends.
    old = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        _stop_two_sleeping_workers(ctx)
    finally:
        signal.signal(signal.SIGTERM, old)


def _stop_two_sleeping_workers(ctx) -> None:
    init = {"initializer": sw._worker_init, "initargs": (os.getpid(),)}
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx, **init) as pool:
        futures = [pool.submit(_sleep, 120.0) for _ in range(4)]
        procs = []
        while len(procs) < 2:  # both workers started (and each took a task)
            procs = list((pool._processes or {}).values())
            time.sleep(0.05)
        sw._stop_workers(pool)
        # exitcode, not is_alive(): the executor's own thread may reap a worker first, and a
        # join racing it returns early (multiprocessing reports such a process as alive).
        deadline = time.monotonic() + 30.0
        while any(proc.exitcode is None for proc in procs) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert all(proc.exitcode is not None for proc in procs)
    assert all(f.done() for f in futures)


def test_a_different_sweep_in_the_same_folder_is_refused(tmp_path):
    cases = _cases()
    sw.sweep(stride_row, cases, out=tmp_path, workers=1, chunk_size=50, progress=False)
    cases["k"] = cases["k"] * 1.01
    with pytest.raises(slipoc.SlipocError, match="different sweep"):
        sw.sweep(stride_row, cases, out=tmp_path, workers=1, chunk_size=50, progress=False)


def test_progress_bar_reports(capsys):
    sw.sweep(stride_row, _cases(), workers=1, chunk_size=10, progress=True, unit="strides")
    err = capsys.readouterr().err
    assert "80/80 strides" in err and "100.0%" in err


def test_unequal_columns_rejected():
    with pytest.raises(slipoc.InvalidParameterError, match="cases"):
        sw.sweep(stride_row, {"k": [1.0, 2.0], "m": [1.0]}, progress=False)


def test_seed000_grid_sizes_and_reduced_subset():
    assert ankarali2010_size() == 94248
    assert [len(v) for v in ANKARALI2010_AXES.values()] == [9, 7, 8, 17, 11]
    g = ankarali2010_grid(reduced=True, workers=1)
    assert len(g["k"]) == ankarali2010_size(reduced=True) == 675
    assert np.allclose(g["touchdown_angle"], g["theta_neutral"] + g["theta_rel"])
    assert np.allclose(g["b"], 2 * g["zeta0"] * np.sqrt(g["k"]))


def test_walking_row():
    row = step_row(
        {
            "m": 80.0,
            "k": 20000.0,
            "l0": 1.0,
            "b": 0.0,
            "g": 9.81,
            "vlo_height": 0.98,
            "vlo_speed": 1.0,
            "touchdown_angle": 0.3,
        }
    )
    assert row["status"] == "ok" and row["vlo_next_x"] == pytest.approx(row["x_fore"])


def test_a_sweep_written_by_other_code_is_not_resumed(tmp_path):
    cases = _cases()
    sw.sweep(stride_row, cases, out=tmp_path, workers=1, chunk_size=50, progress=False)
    manifest = tmp_path / "manifest.json"
    m = json.loads(manifest.read_text())
    m["code"] = "0" * 64  # as if slipoc's source had changed since
    manifest.write_text(json.dumps(m))
    with pytest.raises(slipoc.SlipocError, match="another version of slipoc's code"):
        sw.sweep(stride_row, cases, out=tmp_path, workers=1, chunk_size=50, progress=False)
