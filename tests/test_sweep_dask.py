"""The Dask backend of the sweep runner on a two-worker LocalCluster (slipoc.sim.sweep_dask).

Every table is compared row for row with an uninterrupted local run of the same
sweep (workers=1): after a worker is killed mid-run, after the cluster gives up
on a chunk (KilledWorker) and the sweep is run again, and after the driver
itself is killed and restarted.
"""

from __future__ import annotations

import functools
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import numpy as np
import pytest

from slipoc.errors import InvalidParameterError
from slipoc.sim import sweep as sw
from slipoc.sim.sweep_dask import (
    ChunkLostWarning,
    CodeMismatchError,
    SweepIncompleteError,
    run_chunk_checked,
)
from slipoc.viability.transition import transition_row

distributed = pytest.importorskip("distributed")

ROW = functools.partial(transition_row, method="exact")
N = 600
CASES = {
    "m": np.full(N, 80.0),
    "k": np.full(N, 8200.0),
    "l0": np.ones(N),
    "b": np.zeros(N),
    "g": np.full(N, 9.81),
    "apex_height": np.repeat(np.linspace(0.9, 1.5, 20), 30),
    "apex_speed": np.full(N, 5.0),
    "touchdown_angle": np.tile(np.radians(np.linspace(10.0, 60.0, 30)), 20),
}
CHUNK = 20


@pytest.fixture(scope="module")
def reference():
    return sw.sweep(ROW, CASES, workers=1, chunk_size=CHUNK, progress=False)


@pytest.fixture(scope="module")
def client():
    import dask

    # One retry per task: a worker killed once costs its chunk a second run; a chunk
    # whose second worker dies too is given up (KilledWorker).
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def same_table(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        if a[k].dtype.kind in "fc":
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # NaN where NaN
        else:
            assert list(a[k]) == list(b[k]), k


def chunk_files(folder: pathlib.Path) -> list[pathlib.Path]:
    return sorted(folder.glob("chunk_*.parquet"))


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_dask_sweep_equals_a_local_one_row_for_row(client, reference, tmp_path):
    same_table(sw.sweep(ROW, CASES, scheduler=client, chunk_size=CHUNK, progress=False), reference)
    # The same through a scheduler address, committing chunks to a folder.
    out = tmp_path / "sweep"
    cols = sw.sweep(
        ROW, CASES, scheduler=client.scheduler.address, out=out, chunk_size=CHUNK, progress=False
    )
    same_table(cols, reference)
    assert len(chunk_files(out)) == N // CHUNK


def logging_row(case, log: str):
    """``transition_row``, appending the case it computes and the process that computes it
    to ``log`` (one line per run)."""
    with open(log, "a") as f:
        f.write(f"{case['apex_height']!r} {case['touchdown_angle']!r} {os.getpid()}\n")
    return transition_row(case)


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_worker_killed_mid_run_costs_only_its_chunks(client, reference, tmp_path):
    out = tmp_path / "sweep"
    log = tmp_path / "runs.log"
    row = functools.partial(logging_row, log=str(log))
    before = set(client.run(os.getpid).values())
    killed = []

    def kill_one_worker():
        while len(chunk_files(out)) < 3:  # the sweep is under way
            time.sleep(0.01)
        pid = next(iter(client.run(os.getpid).values()))
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    t = threading.Thread(target=kill_one_worker, daemon=True)
    t.start()
    cols = sw.sweep(row, CASES, scheduler=client, out=out, chunk_size=CHUNK, progress=False)
    t.join(5)
    assert killed and killed[0] in before
    same_table(cols, reference)
    assert len(chunk_files(out)) == N // CHUNK
    # What the kill cost: the cases run twice are those of the few chunks the dead worker
    # held or had finished but not yet handed over (the driver's own first-case check is
    # one more run), not the sweep.
    # Every case runs at least once, and a case that ran more than once (beyond the driver's
    # own first-case check) first ran in the killed worker: its chunk's result died with it.
    # How many chunks that is depends on how many results the dead worker still held (Dask
    # keeps a finished task's result on its worker until the driver fetches it).
    runs = [line.rsplit(" ", 1) for line in log.read_text().splitlines()]
    cases = [c for c, _ in runs]
    assert len(set(cases)) == N
    driver = os.getpid()
    first: dict[str, str] = {}
    for c, pid in runs:
        if int(pid) != driver:
            first.setdefault(c, pid)
    again = [c for c, pid in runs if int(pid) != driver and first[c] != pid]
    print(f"cases run again after the kill: {len(again)}")
    assert all(int(first[c]) == killed[0] for c in again), "a chunk the kill did not cost ran twice"
    assert len(again) < N // 2  # a kill mid-run costs some chunks, not the sweep
    client.wait_for_workers(1, timeout=60)  # the nanny restarts it


def dying_row(case, flag: str):
    """``transition_row``, but the process running case 45 dies while ``flag`` exists."""
    if (
        case["apex_height"] == CASES["apex_height"][45]
        and case["touchdown_angle"] == (CASES["touchdown_angle"][45])
        and os.path.exists(flag)
        and os.getpid() != int(open(flag).read())
    ):
        os._exit(1)
    return transition_row(case)


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_chunk_the_cluster_gives_up_is_named_and_the_sweep_goes_on(client, reference, tmp_path):
    flag = tmp_path / "die"
    flag.write_text(str(os.getpid()))  # the driver's own check of the first case survives
    row = functools.partial(dying_row, flag=str(flag))
    out = tmp_path / "sweep"
    lost = f"chunk_{45 // CHUNK:06d}.parquet"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(SweepIncompleteError) as e:
            sw.sweep(row, CASES, scheduler=client, out=out, chunk_size=CHUNK, progress=False)
    # The chunk whose case kills its worker is lost; so may be a chunk that was queued
    # on the same worker when it died the second time (Dask counts it as suspect too).
    assert lost in e.value.chunks and len(e.value.chunks) <= 3
    for name in e.value.chunks:
        assert any(
            issubclass(w.category, ChunkLostWarning) and name in str(w.message) for w in caught
        )
    names = [p.name for p in chunk_files(out)]
    assert not set(names) & set(e.value.chunks)
    assert len(names) == N // CHUNK - len(e.value.chunks)  # every other chunk committed
    client.wait_for_workers(1, timeout=60)
    flag.unlink()
    stamps = {p.name: p.stat().st_mtime_ns for p in chunk_files(out)}
    cols = sw.sweep(row, CASES, scheduler=client, out=out, chunk_size=CHUNK, progress=False)
    same_table(cols, reference)
    again = {p.name: p.stat().st_mtime_ns for p in chunk_files(out)}
    assert {k: again[k] for k in stamps} == stamps  # only the lost chunks were computed


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_killed_driver_resumes_and_loses_nothing(client, reference, tmp_path):
    out = tmp_path / "sweep"
    script = tmp_path / "driver.py"
    script.write_text(
        textwrap.dedent(f"""
        import functools, sys
        sys.path[:0] = {sys.path[:3]!r}
        import numpy as np
        from slipoc.sim import sweep as sw
        sys.path.insert(0, {str(pathlib.Path(__file__).parent)!r})
        from test_sweep_dask import CASES, CHUNK, ROW
        sw.sweep(ROW, CASES, scheduler={client.scheduler.address!r}, out={str(out)!r},
                 chunk_size=CHUNK, progress=False)
    """)
    )
    driver = subprocess.Popen([sys.executable, str(script)])
    try:
        deadline = time.monotonic() + 60
        while len(chunk_files(out)) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
            assert driver.poll() is None, "the driver ended before it was interrupted"
        driver.send_signal(signal.SIGKILL)
    finally:
        driver.wait(10)
    kept = {p.name: p.stat().st_mtime_ns for p in chunk_files(out)}
    assert 5 <= len(kept) < N // CHUNK
    cols = sw.sweep(ROW, CASES, scheduler=client, out=out, chunk_size=CHUNK, progress=False)
    same_table(cols, reference)
    # The chunks the killed driver committed are kept as they were, not recomputed.
    now = {p.name: p.stat().st_mtime_ns for p in chunk_files(out)}
    assert {k: now[k] for k in kept} == kept


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_worker_with_other_code_refuses_to_compute(client):
    part = {k: v[:3] for k, v in CASES.items()}
    with pytest.raises(CodeMismatchError):
        run_chunk_checked(sw._run_chunk, ROW, part, "0" * 64)
    fut = client.submit(run_chunk_checked, sw._run_chunk, ROW, part, "0" * 64, pure=False)
    with pytest.raises(CodeMismatchError):
        fut.result()


@pytest.mark.parametrize("scheduler", ["localhost:8786", 8786, object()])
def test_a_bad_scheduler_is_a_named_error_and_nothing_is_written(scheduler, tmp_path):
    out = tmp_path / "sweep"
    with pytest.raises(InvalidParameterError, match="scheduler"):
        sw.sweep(ROW, CASES, scheduler=scheduler, out=out, chunk_size=CHUNK, progress=False)
    assert not out.exists()


@pytest.mark.slow  # a LocalCluster takes seconds to start
def test_a_worker_with_two_threads_gives_the_local_rows():
    """The compiled simulators and the controller caches keep per-process state: a worker
    process with two threads runs its chunks one at a time, so its table is the local one."""
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None
    )
    import slipoc
    from slipoc.viability import region_of_attraction

    leg = slipoc.SLIP(80.0, 8200.0, 1.0, 0.0)
    kw = dict(controller="improved", target=(1.0, 4.5), n_strides=4, chunk_size=2)
    grid = (np.linspace(0.95, 1.1, 4), np.linspace(4.0, 4.9, 4))
    local = region_of_attraction(leg, *grid, workers=1, progress=False, **kw).columns
    try:
        with distributed.Client(cluster) as c:
            there = region_of_attraction(leg, *grid, scheduler=c, progress=False, **kw).columns
    finally:
        cluster.close()
    same_table({k: v for k, v in there.items() if k != "wall_s"},
               {k: v for k, v in local.items() if k != "wall_s"})  # fmt: skip
