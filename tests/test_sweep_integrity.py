"""Sweep checkpoints and misuse: corrupt chunks are recomputed, bad input gets named errors.

Also: every SlipocError survives pickling (a worker's error reaches the caller
as itself), and worker processes exit with their parent.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import pickle
import pkgutil
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import slipoc
from slipoc.errors import (
    CheckpointWarning,
    InvalidParameterError,
    ManifestError,
    OutputConflictError,
    SlipocError,
)
from slipoc.rows import stride_row
from slipoc.sim import sweep as sw

ROOT = Path(__file__).resolve().parents[1]


def square_row(case):
    """A cheap row function (module level, so workers can run it)."""
    return {"y": case["x"] ** 2, "tag": "even" if int(case["x"]) % 2 == 0 else "odd"}


def picky_row(case):
    """Refuses one case, as a model refuses an out-of-range parameter."""
    if case["x"] == 17:
        raise InvalidParameterError("x", case["x"], "not 17")
    return {"y": case["x"]}


CALLS = {"n": 0}


def counting_row(case):
    CALLS["n"] += 1
    return square_row(case)


CASES = {"x": np.arange(40.0)}


def run(out, **kw):
    kw = {"workers": 1, "chunk_size": 10, "progress": False, **kw}
    return sw.sweep(counting_row, CASES, out=out, **kw)


@pytest.fixture
def done(tmp_path):
    """A finished sweep of 4 chunks and its reference result."""
    ref = run(tmp_path)
    CALLS["n"] = 0
    return tmp_path, ref


def _recomputed(folder, ref, chunk):
    with pytest.warns(CheckpointWarning, match=f"chunk_{chunk:06d}.parquet") as rec:
        got = run(folder)
    assert len(rec) == 1  # reported by name, once
    assert CALLS["n"] == 10 + 1  # that chunk only (+ the warm-up call)
    np.testing.assert_array_equal(got["y"], ref["y"])
    assert list(got["tag"]) == list(ref["tag"])


def test_a_resumed_sweep_runs_nothing_when_all_chunks_match(done):
    folder, ref = done
    with warnings.catch_warnings():
        warnings.simplefilter("error", CheckpointWarning)
        got = run(folder)
    assert CALLS["n"] == 0
    np.testing.assert_array_equal(got["y"], ref["y"])
    m = json.loads((folder / "manifest.json").read_text())
    assert m["complete"] is True
    assert m["files"]["chunk_000002.parquet"]["cases"] == [20, 30]
    assert len(m["files"]["chunk_000002.parquet"]["sha256"]) == 64


@pytest.mark.parametrize("damage", ["truncated", "emptied", "replaced", "deleted"])
def test_a_damaged_chunk_is_reported_and_recomputed(done, damage):
    folder, ref = done
    chunk = folder / "chunk_000001.parquet"
    if damage == "truncated":
        chunk.write_bytes(chunk.read_bytes()[:-40])
    elif damage == "emptied":
        chunk.write_bytes(b"")
    elif damage == "replaced":  # a valid file, but another chunk's rows
        shutil.copyfile(folder / "chunk_000002.parquet", chunk)
    else:
        chunk.unlink()
    _recomputed(folder, ref, 1)


def test_a_manifest_entry_for_other_cases_is_not_trusted(done):
    folder, ref = done
    m = json.loads((folder / "manifest.json").read_text())
    m["files"]["chunk_000003.parquet"]["cases"] = [0, 10]
    (folder / "manifest.json").write_text(json.dumps(m))
    _recomputed(folder, ref, 3)


def test_an_interrupted_sweep_keeps_its_chunks_in_the_journal(tmp_path):
    def interrupted(case):
        if case["x"] == 25:
            raise KeyboardInterrupt
        return counting_row(case)

    interrupted.__qualname__ = counting_row.__qualname__  # the same sweep, for the resume
    with pytest.raises(KeyboardInterrupt):
        sw.sweep(interrupted, CASES, out=tmp_path, workers=1, chunk_size=10, progress=False)
    assert json.loads((tmp_path / "manifest.json").read_text())["complete"] is False
    CALLS["n"] = 0
    got = run(tmp_path)
    assert CALLS["n"] == 20 + 1  # chunks 2 and 3
    np.testing.assert_array_equal(got["y"], CASES["x"] ** 2)


def test_a_truncated_manifest_is_a_named_error(done):
    folder, ref = done
    text = (folder / "manifest.json").read_text()
    (folder / "manifest.json").write_text(text[: len(text) // 2])
    with pytest.raises(ManifestError, match="manifest.json") as e:
        run(folder)
    assert isinstance(e.value, SlipocError) and "force=True" in str(e.value)
    got = run(folder, force=True)  # recomputes everything
    assert CALLS["n"] == 40 + 1
    np.testing.assert_array_equal(got["y"], ref["y"])


def test_a_folder_with_foreign_files_is_refused(tmp_path):
    (tmp_path / "thesis.tex").write_text("mine")
    with pytest.raises(OutputConflictError, match="thesis.tex"):
        run(tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"thesis.tex"}


def test_chunks_are_parquet_tables_of_cases_and_rows(done):
    """Read with pyarrow alone: the folder is the sweep's table, chunk by chunk, in case order."""
    import pyarrow.parquet as pq

    folder, ref = done
    files = sorted(folder.glob("chunk_*.parquet"))
    assert [f.name for f in files] == [f"chunk_{i:06d}.parquet" for i in range(4)]
    tables = [pq.read_table(f) for f in files]
    assert all(t.column_names == ["y", "tag", "x"] for t in tables)
    x = np.concatenate([t.column("x").to_numpy() for t in tables])
    np.testing.assert_array_equal(x, CASES["x"])
    np.testing.assert_array_equal(np.concatenate([t.column("y").to_numpy() for t in tables]), x**2)
    assert sum((t.column("tag").to_pylist() for t in tables), []) == [
        "even" if int(v) % 2 == 0 else "odd" for v in x
    ]
    meta = json.loads(tables[2].schema.metadata[b"slipoc.sweep"])
    assert meta["cases"] == [20, 30]
    assert meta["fingerprint"] == json.loads((folder / "manifest.json").read_text())["fingerprint"]


def test_a_resumed_sweep_returns_what_a_fresh_one_does(done):
    folder, ref = done
    got = run(folder)  # every chunk read back from Parquet
    assert CALLS["n"] == 0
    assert list(got) == list(ref) == ["y", "tag", "x"]
    for k in ref:
        assert got[k].dtype.kind == ref[k].dtype.kind, k  # strings as str, not object
        np.testing.assert_array_equal(got[k], ref[k])


def test_every_column_kind_comes_back_from_a_chunk_as_it_went_in():
    cols = {
        "ok": np.array([True, False]),
        "n": np.array([1, 2]),
        "y": np.array([np.nan, 1.5]),
        "why": np.array(["", "airborne"]),
    }
    back = sw.read_chunk(sw.chunk_bytes(cols, "fp", 10, 12), "fp", 10, 12)
    for k, v in cols.items():
        assert back[k].dtype == v.dtype, k
        np.testing.assert_array_equal(back[k], v)
    for fp, lo, hi in (("other", 10, 12), ("fp", 0, 2)):  # another sweep's or range's chunk
        with pytest.raises(ValueError, match="not this sweep's chunk"):
            sw.read_chunk(sw.chunk_bytes(cols, "fp", 10, 12), fp, lo, hi)


def test_a_folder_of_npz_chunks_is_refused_by_name_then_recomputed_with_force(done):
    """A sweep folder of a slipoc before the Parquet format: a named error, nothing touched."""
    folder, ref = done
    m = json.loads((folder / "manifest.json").read_text())
    for name in list(m["files"]):
        old = name.replace(".parquet", ".npz")
        (folder / name).rename(folder / old)
        m["files"][old] = m["files"].pop(name)
    (folder / "manifest.json").write_text(json.dumps(m))
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    with pytest.raises(sw.LegacyChunksError, match=r"\.npz.*delete the folder.*force=True"):
        run(folder)
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    got = run(folder, force=True)
    assert CALLS["n"] == 40 + 1
    np.testing.assert_array_equal(got["y"], ref["y"])
    assert not list(folder.glob("*.npz"))  # the old chunks were the same owner's: replaced


# -- misuse: named errors -------------------------------------------------------------------
def test_a_lambda_row_function_is_refused():
    with pytest.raises(InvalidParameterError, match="not a lambda"):
        sw.sweep(lambda c: {"y": c["x"]}, CASES, workers=1, progress=False)


def test_an_unpicklable_row_function_is_refused_for_workers():
    def local(case):
        return {"y": case["x"]}

    with pytest.raises(InvalidParameterError, match="picklable"):
        sw.sweep(local, CASES, workers=2, progress=False)
    assert sw.sweep(local, CASES, workers=1, progress=False)["y"][3] == 3.0  # in-process: fine


@pytest.mark.parametrize("workers", ["two", 0, -1, 2.5, True])
def test_bad_workers_are_refused(workers):
    with pytest.raises(InvalidParameterError, match="workers"):
        sw.sweep(square_row, CASES, workers=workers, progress=False)


def test_bad_cases_are_refused():
    with pytest.raises(InvalidParameterError, match="at least one case"):
        sw.sweep(square_row, {"x": []}, workers=1, progress=False)
    with pytest.raises(InvalidParameterError, match="cases"):
        sw.sweep(square_row, [1.0, 2.0], workers=1, progress=False)
    with pytest.raises(InvalidParameterError, match="chunk_size"):
        sw.sweep(square_row, CASES, workers=1, chunk_size=0, progress=False)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_case_missing_a_key_is_a_named_error(workers):
    cases = {"m": [1.0] * 4, "k": [1000.0] * 4}  # stride_row also needs l0, b, apex_height...
    with pytest.raises(InvalidParameterError, match="'l0'") as e:
        sw.sweep(stride_row, cases, workers=workers, chunk_size=2, progress=False)
    assert isinstance(e.value, KeyError)  # still what `except KeyError` code expects


def test_an_error_in_a_later_chunk_of_a_parallel_sweep_is_the_named_error():
    with pytest.raises(InvalidParameterError, match="x must be not 17") as e:
        sw.sweep(picky_row, {"x": np.arange(40.0)}, workers=2, chunk_size=5, progress=False)
    assert e.value.name == "x" and e.value.value == 17.0


def _all_error_types():
    for mod in pkgutil.walk_packages(slipoc.__path__, "slipoc."):
        if mod.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(mod.name)
        except ImportError:
            pass
    seen, todo = [], [SlipocError]
    while todo:
        cls = todo.pop()
        seen.append(cls)
        todo += cls.__subclasses__()
    return seen


def _instance(cls):
    sig = inspect.signature(cls.__init__)
    required = [
        p
        for p in list(sig.parameters.values())[1:]
        if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
    ]
    return cls(*[f"arg{i}" for i in range(len(required))]) if required else cls("message")


@pytest.mark.parametrize("cls", _all_error_types(), ids=lambda c: c.__name__)
def test_every_slipoc_error_survives_a_pickle_round_trip(cls):
    err = _instance(cls)
    err.extra = lambda: None  # an attribute pickle cannot take travels as its repr
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is cls and str(back) == str(err) and back.args == err.args
    assert {k: v for k, v in vars(back).items() if k != "extra"} == {
        k: v for k, v in vars(err).items() if k != "extra"
    }
    assert isinstance(back.extra, str)


def test_problem_file_error_keeps_its_location_through_pickle():
    e = slipoc.ProblemFileError("out of range", "model.k", 12, "a.toml")
    back = pickle.loads(pickle.dumps(e))
    assert (back.key_path, back.line, back.file, str(back)) == ("model.k", 12, "a.toml", str(e))


# -- worker processes -----------------------------------------------------------------------
ORPHANS = """
import os, sys, time
import numpy as np
from slipoc.sim.sweep import sweep

PIDS, PARENT = sys.argv[1], os.getpid()

def slow_row(case):
    if os.getpid() != PARENT:  # the parent's warm-up call returns at once
        with open(PIDS, "a") as fh:
            fh.write(f"{os.getpid()}\\n")
        time.sleep(30)
    return {"y": case["x"]}

if __name__ == "__main__":
    sweep(slow_row, {"x": np.arange(8.0)}, workers=2, chunk_size=1, progress=False)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie is dead, merely not reaped by its new parent


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_workers_exit_when_the_parent_is_killed(tmp_path):
    script, pids = tmp_path / "orphans.py", tmp_path / "pids.txt"
    script.write_text(ORPHANS)
    parent = subprocess.Popen([sys.executable, str(script), str(pids)])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # both workers busy in a row
            if pids.exists() and len(set(pids.read_text().split())) >= 2:
                break
            time.sleep(0.05)
        workers = {int(p) for p in pids.read_text().split()}
        assert len(workers) >= 2
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.05)
    alive = [p for p in workers if _alive(p)]
    for p in alive:  # do not leave them behind if the test fails
        os.kill(p, signal.SIGKILL)
    assert not alive, "sweep workers outlived their killed parent"
