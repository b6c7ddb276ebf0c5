"""Fuzz the sweep checkpoints: damage them at random, resume, compare (issue 9, s.3 and s.6).

A tiny grid of exact SLIP strides (:func:`slipoc.rows.stride_row`, one
worker) is swept into a folder, completely or interrupted after a random
number of cases. Then the checkpoints are damaged at random: a chunk file
truncated at any byte, emptied, overwritten with garbage, a byte flipped,
bytes appended, deleted, two chunks swapped, one copied over another's name;
or a manifest entry altered; or the manifest itself cut, overwritten, given
the wrong shape or deleted; or the journal of an interrupted sweep cut.

The same sweep run again must

* return exactly the rows of an undamaged run (every column, row for row,
  nan where it was nan, the same dtypes kinds), never rows from damaged data;
* report every damaged chunk by name in one CheckpointWarning, and no
  undamaged chunk; recompute exactly the damaged (and the missing) chunks;
* refuse a damaged manifest with a ManifestError (or, when the manifest is
  gone and the chunks are files nothing records, an OutputConflictError) that
  names the folder, leave the folder as it was, and recompute everything
  with ``force=True``; a deleted manifest with no chunk file left is a fresh
  sweep (the journal records no owner: nothing of it is trusted or reported);
* leave a complete manifest listing every chunk with its size and sha256,
  after which a third run computes nothing and warns of nothing.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from fuzz_files_strategies import budget
from hypothesis import event, given, note
from hypothesis import strategies as st

from slipoc.errors import (
    CheckpointWarning,
    ManifestError,
    OutputConflictError,
    OutputFolderError,
    SlipocError,
)
from slipoc.sim import sweep as sw

try:
    from slipoc.rows import stride_row
except ImportError:  # before the row functions moved out of the sweep module
    stride_row = sw.stride_row

CALLS = {"n": 0, "stop_at": None}


class Interrupted(Exception):
    """Stands for Ctrl-C (a KeyboardInterrupt would stop hypothesis itself)."""


def counted_row(case):
    """stride_row, counted, and interrupted at call ``CALLS["stop_at"]``."""
    CALLS["n"] += 1
    if CALLS["stop_at"] is not None and CALLS["n"] >= CALLS["stop_at"]:
        raise Interrupted(f"interrupted at call {CALLS['n']}")
    return stride_row(case)


@pytest.fixture(scope="module", autouse=True)
def one_code_version():
    """Other engineers edit slipoc while these tests run: the resume's code check would
    see a new version between two calls. Within this module the code is one version."""
    fixed = sw.code_fingerprint()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sw, "code_fingerprint", lambda: fixed)
        yield


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_sweep")


# -- the sweeps ------------------------------------------------------------------------------------
HEIGHTS = [1.15, 1.3, 1.5]
SPEEDS = [0.5, 2.0, 4.0]
ANGLES = [0.1, 0.3, 0.5, 1.2]  # 1.2: the mass hits the ground (a failed stride: nan columns)


@st.composite
def sweeps(draw):
    """(cases, chunk_size): a grid of 2 to 12 strides."""

    def pick(xs):
        return draw(st.lists(st.sampled_from(xs), min_size=1, max_size=3, unique=True))

    cases = sw.grid(
        m=[1.0],
        k=[draw(st.sampled_from([800.0, 1500.0]))],
        l0=[1.0],
        b=[draw(st.sampled_from([0.0, 2.0]))],
        g=[9.81],
        apex_height=pick(HEIGHTS),
        apex_speed=pick(SPEEDS),
        touchdown_angle=pick(ANGLES),
    )
    n = len(cases["m"])
    if n < 2:
        cases = {k: np.concatenate([v, v]) for k, v in cases.items()}
        cases["apex_height"][1] += 0.05
        n = 2
    return cases, draw(st.integers(1, max(1, min(4, n - 1))))


@functools.cache
def _reference(key):
    cases, chunk = key[0], key[1]
    return sw.sweep(
        stride_row, {k: np.array(v) for k, v in cases}, workers=1, chunk_size=chunk, progress=False
    )


def reference(cases, chunk):
    return _reference((tuple((k, tuple(v)) for k, v in sorted(cases.items())), chunk))


def run(cases, chunk, out, **kw):
    return sw.sweep(counted_row, cases, out=out, workers=1, chunk_size=chunk, progress=False, **kw)


def assert_same_rows(got: dict, ref: dict):
    assert set(got) == set(ref), sorted(set(got) ^ set(ref))
    for k, r in ref.items():
        g = got[k]
        assert g.shape == r.shape, k
        assert g.dtype.kind == r.dtype.kind, (k, g.dtype, r.dtype)
        if r.dtype.kind == "f":
            assert np.array_equal(g, r, equal_nan=True), (k, g, r)
        else:
            assert list(g) == list(r), (k, g, r)


def snapshot(folder: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            out[str(p.relative_to(folder))] = "<dir>" if p.is_dir() else p.read_bytes()
    return out


def _journal(folder: Path) -> list[dict]:
    out = []
    with contextlib.suppress(OSError, UnicodeDecodeError):
        for line in (folder / ".slipoc-partial" / "journal.jsonl").read_text().splitlines():
            with contextlib.suppress(ValueError):
                rec = json.loads(line)
                if isinstance(rec, dict) and isinstance(rec.get("name"), str):
                    out.append(rec)
    return out


def recorded(folder: Path) -> set[str]:
    """The chunks the folder's records name as landed: the manifest's files and the put
    lines of the journal (the test's own reading; a torn line records nothing)."""
    names = {r["name"] for r in _journal(folder) if r.get("op") == "put"}
    with contextlib.suppress(OSError, ValueError, AttributeError, TypeError, KeyError):
        files = json.loads((folder / "manifest.json").read_text())["files"]
        names |= {n for n, e in files.items() if not e.get("pending")}
    return names


def announced(folder: Path) -> set[str]:
    """The chunks the journal names as about to land (known, but not trusted)."""
    return {r["name"] for r in _journal(folder)}


def chunk_names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("chunk_*.parquet"))


def bounds(n: int, chunk: int) -> dict[str, tuple[int, int]]:
    return {
        f"chunk_{i:06d}.parquet": (lo, min(lo + chunk, n))
        for i, lo in enumerate(range(0, n, chunk))
    }


# -- damage ----------------------------------------------------------------------------------------
CHUNK_DAMAGE = [
    "truncate",
    "empty",
    "garbage",
    "flip",
    "append",
    "delete",
    "swap",
    "copy",
    "entry_cases",
    "entry_sha",
]
MANIFEST_DAMAGE = [
    "manifest_truncate",
    "manifest_garbage",
    "manifest_list",
    "manifest_files_not_table",
    "manifest_delete",
    "manifest_entry_not_table",
]


def _edit_manifest(folder: Path, fn) -> bool:
    """Apply ``fn`` to the manifest's entries (the final manifest, else it cannot apply)."""
    path = folder / "manifest.json"
    if not path.is_file():
        return False
    doc = json.loads(path.read_text())
    if not doc.get("complete") or not doc.get("files"):
        return False
    fn(doc)
    path.write_text(json.dumps(doc))
    return True


@st.composite
def damage(draw, folder: Path, interrupted: bool):
    """Damage the folder at random; returns (chunks that no longer match, manifest damage)."""
    present = chunk_names(folder)
    names = sorted(set(present))
    kinds = CHUNK_DAMAGE + (["journal_cut", "journal_garbage"] if interrupted else [])
    bad_chunks: set[str] = set()
    manifest = None
    for _ in range(draw(st.integers(1, 3))):
        has_manifest = (folder / "manifest.json").is_file()
        group = draw(st.sampled_from(["chunk"] * 4 + ["manifest"]))
        if group == "manifest" and manifest is None and has_manifest:
            kind = draw(st.sampled_from(MANIFEST_DAMAGE))
        else:
            kind = draw(st.sampled_from(kinds))
        event(f"damage: {kind}")
        if kind in MANIFEST_DAMAGE:
            manifest = kind
            path = folder / "manifest.json"
            text = path.read_bytes()
            if kind == "manifest_truncate":
                path.write_bytes(text[: draw(st.integers(0, len(text) - 3))])
            elif kind == "manifest_garbage":
                path.write_bytes(draw(st.binary(min_size=0, max_size=40)).replace(b"{", b"("))
            elif kind == "manifest_list":
                path.write_text("[]")
            elif kind == "manifest_files_not_table":
                doc = json.loads(text)
                doc["files"] = sorted(doc["files"])
                path.write_text(json.dumps(doc))
            elif kind == "manifest_entry_not_table":
                doc = json.loads(text)
                doc["files"] = {n: 5 for n in doc["files"]} or {"chunk_000000.parquet": 5}
                path.write_text(json.dumps(doc))
            else:
                path.unlink()
            continue
        j = folder / ".slipoc-partial" / "journal.jsonl"
        if kind == "journal_garbage":
            if j.exists():
                j.write_bytes(draw(st.binary(max_size=60)))
            continue
        if kind == "journal_cut":
            if j.exists():
                data = j.read_bytes()
                # Cut inside the last line only: a torn append, as a kill leaves it.
                start = data.rfind(b"\n", 0, len(data) - 1) + 1
                j.write_bytes(data[: draw(st.integers(start, len(data)))])
            continue
        if not names:
            continue
        a = draw(st.sampled_from(names))
        p = folder / a
        if kind in ("entry_cases", "entry_sha"):

            def edit(doc, a=a, kind=kind):
                e = doc["files"][a]
                if kind == "entry_cases":
                    e["cases"] = [e["cases"][0], e["cases"][1] + 1]
                else:
                    e["sha256"] = hashlib.sha256(b"another file").hexdigest()

            if manifest is None and _edit_manifest(folder, edit):
                bad_chunks.add(a)
            continue
        if not p.exists():
            continue
        data = p.read_bytes()
        if kind == "truncate":
            p.write_bytes(data[: draw(st.integers(0, max(0, len(data) - 1)))])
        elif kind == "empty":
            p.write_bytes(b"")
        elif kind == "garbage":
            p.write_bytes(draw(st.binary(min_size=1, max_size=200)))
        elif kind == "flip":
            if data:
                i = draw(st.integers(0, len(data) - 1))
                p.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :])
        elif kind == "append":
            p.write_bytes(data + draw(st.binary(min_size=1, max_size=16)))
        elif kind == "delete":
            p.unlink()
        else:
            others = [n for n in names if n != a and (folder / n).exists()]
            if not others:
                continue
            b = draw(st.sampled_from(others))
            other = (folder / b).read_bytes()
            (folder / b).write_bytes(data)
            if kind == "swap":
                p.write_bytes(other)
    return bad_chunks, manifest


# -- the property ----------------------------------------------------------------------------------
@budget(120)
@given(sweep=sweeps(), interrupt=st.one_of(st.none(), st.integers(1, 14)), data=st.data())
def test_damaged_checkpoints_are_named_recomputed_and_never_returned(sweep, interrupt, data, base):
    cases, chunk = sweep
    n = len(cases["m"])
    ref = reference(cases, chunk)
    folder = Path(tempfile.mkdtemp(dir=base)) / "sweep"
    try:
        _check(cases, chunk, n, ref, folder, interrupt, data)
    finally:
        CALLS["stop_at"] = None
        shutil.rmtree(folder.parent, ignore_errors=True)


def _check(cases, chunk, n, ref, folder, interrupt, data):
    CALLS.update(n=0, stop_at=interrupt)
    interrupted = False
    try:
        first = run(cases, chunk, folder)
    except Interrupted:
        interrupted = True
    else:
        assert_same_rows(first, ref)
    CALLS["stop_at"] = None
    note(
        f"{n} cases, chunks of {chunk}, interrupted: {interrupted}, chunks present: "
        f"{chunk_names(folder)}"
    )
    original = {c: (folder / c).read_bytes() for c in chunk_names(folder)}
    assert recorded(folder) == set(original), "a chunk file the records do not name"
    bad_entries, manifest = data.draw(damage(folder, interrupted), label="damage")
    # A chunk still recorded whose file or entry changed must be reported; a chunk whose
    # record was torn off the journal is unknown again and recomputed without a report.
    trusted = recorded(folder)
    damaged = {
        c
        for c in trusted & set(original)
        if not (folder / c).exists() or (folder / c).read_bytes() != original[c]
    } | (bad_entries & trusted)
    # Chunk files no record names at all (the journal lost): files slipoc did not write.
    unknown = set(chunk_names(folder)) - trusted - announced(folder)
    note(
        f"damaged chunks: {sorted(damaged)}, recorded: {sorted(trusted)}, unknown: "
        f"{sorted(unknown)}, manifest: {manifest}"
    )
    before = snapshot(folder)
    CALLS["n"] = 0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            got = run(cases, chunk, folder)
        except SlipocError as e:
            err = e
        else:
            err = None
    messages = [str(w.message) for w in caught if issubclass(w.category, CheckpointWarning)]
    event(f"interrupted={interrupted}, manifest damage={manifest}")
    event(
        f"resume: {type(err).__name__ if err else 'ok'}, {len(messages)} warned, "
        f"{len(set(bounds(n, chunk)) - trusted - set(damaged))} unrecorded"
    )
    # A deleted manifest with no chunk file left: the folder holds nothing to protect (at
    # most a journal, which records no owner and is not trusted): a fresh sweep.
    emptied = manifest == "manifest_delete" and not chunk_names(folder)
    if emptied:
        assert err is None, f"a folder without a manifest or chunks was refused: {err}"
        assert_same_rows(got, ref)
        assert messages == [], f"warned of chunks no manifest records: {messages}"
        assert CALLS["n"] == n + 1, f"{CALLS['n']} calls to recompute all {n} cases"
    elif manifest is not None or err is not None or unknown:
        # A damaged manifest, or chunk files nothing records, are refused by name, and
        # nothing is touched.
        assert err is not None, (
            f"a damaged manifest ({manifest}) or unrecorded chunks "
            f"{sorted(unknown)} were not refused"
        )
        assert isinstance(err, OutputFolderError), type(err)
        if manifest is None:
            assert unknown, f"{type(err).__name__}: {err}"
        if manifest in ("manifest_delete", None):
            assert isinstance(err, OutputConflictError), f"{type(err).__name__}: {err}"
        else:
            assert isinstance(err, ManifestError), f"{type(err).__name__}: {err}"
            assert "manifest.json" in str(err)
        assert str(folder) in str(err), str(err)
        assert snapshot(folder) == before, "a refused resume changed the folder"
        CALLS["n"] = 0
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            got = run(cases, chunk, folder, force=True)
        # force=True trusts no manifest it cannot read, but still every chunk whose record
        # (journal line) and checksum are intact.
        kept = trusted - damaged if manifest is None else set()
        size = sum(hi - lo for c, (lo, hi) in bounds(n, chunk).items() if c not in kept)
        assert CALLS["n"] == size + (1 if size else 0), (
            f"force=True recomputed {CALLS['n']} cases; {size} were not trusted"
        )
        assert_same_rows(got, ref)
    else:
        assert_same_rows(got, ref)
        named = {c for c in bounds(n, chunk) if any(c in m for m in messages)}
        assert named == damaged, f"warned of {sorted(named)}, damaged {sorted(damaged)}"
        assert len(messages) == len(damaged), messages
        for c in damaged:
            lo, hi = bounds(n, chunk)[c]
            assert any(c in m and f"cases {lo} to {hi - 1}" in m for m in messages), c
        todo = damaged | (set(bounds(n, chunk)) - trusted)
        size = sum(hi - lo for c, (lo, hi) in bounds(n, chunk).items() if c in todo)
        assert CALLS["n"] == size + (1 if todo else 0), (
            f"{CALLS['n']} calls to recompute {sorted(todo)} ({size} cases)"
        )
    # The folder is whole again: a complete manifest of every chunk, nothing left to do.
    m = json.loads((folder / "manifest.json").read_text())
    assert m["complete"] is True and set(m["files"]) == set(bounds(n, chunk))
    assert set(os.listdir(folder)) == set(bounds(n, chunk)) | {"manifest.json"}
    for c, (lo, hi) in bounds(n, chunk).items():
        data_ = (folder / c).read_bytes()
        assert m["files"][c]["cases"] == [lo, hi]
        assert m["files"][c]["sha256"] == hashlib.sha256(data_).hexdigest()
        assert m["files"][c]["size"] == len(data_)
    CALLS["n"] = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", CheckpointWarning)
        again = run(cases, chunk, folder)
    assert CALLS["n"] == 0
    assert_same_rows(again, ref)


# -- bugs the fuzzing found (minimal reproducers) --------------------------------------------------
def test_a_sweep_manifest_entry_that_is_not_a_table_is_a_manifest_error(tmp_path):
    cases = {
        "m": [1.0, 1.0],
        "k": [1000.0] * 2,
        "l0": [1.0] * 2,
        "b": [0.0] * 2,
        "g": [9.81] * 2,
        "apex_height": [1.2, 1.3],
        "apex_speed": [3.0] * 2,
        "touchdown_angle": [0.25] * 2,
    }
    out = tmp_path / "s"
    run(cases, 1, out)
    doc = json.loads((out / "manifest.json").read_text())
    doc["files"]["chunk_000000.parquet"] = 5
    (out / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(ManifestError):
        run(cases, 1, out)
