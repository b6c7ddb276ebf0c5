"""Batch sweeps over grids of states and parameters, on all cores, resumable.

A sweep applies a *row function* (a module-level function of one case dict
that returns a flat dict of numbers and strings) to every case. Cases are cut
into chunks; worker processes evaluate chunks and the parent commits each
finished chunk to ``out/chunk_NNNNNN.parquet`` through a
:class:`slipoc.transaction.OutputTransaction` (staged, fsynced, moved into
place, then recorded). A chunk is a Parquet table (pyarrow) of its rows: the
row function's columns, then the case columns it did not return, so the folder
reads as one table (``pandas.read_parquet(sorted(glob("out/chunk_*.parquet")))``);
its schema metadata names the sweep's fingerprint and the chunk's case range.
``manifest.json`` fingerprints the cases, the row function and slipoc's
code, and records each chunk's case range, size and sha256, so running the
same sweep again with the same ``out`` skips finished chunks: an interrupted
sweep resumes where it stopped and loses at most the chunks in flight. A
chunk file that no longer matches its record (truncated, emptied, replaced by
another chunk's file) is reported by name
(:class:`~slipoc.errors.CheckpointWarning`) and recomputed, never returned.

With ``scheduler=`` (a Dask scheduler address or a ``distributed.Client``)
the chunks run as tasks on a Dask cluster instead, and the driver commits
their results the same way (:mod:`slipoc.sim.sweep_dask`: lost workers,
tasks the cluster gives up on, the code check on the workers).

Worker processes ignore Ctrl-C (the parent stops them) and exit on their own
when the parent process dies. Ready-made row functions for the exact models,
which go through the facade classes, are a layer above this generic one:
:func:`slipoc.rows.stride_row` and :func:`slipoc.rows.step_row`.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import hashlib
import io
import json
import math
import multiprocessing as mp
import os
import pathlib
import pickle
import signal
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from numbers import Real

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import CheckpointWarning, InvalidParameterError, ManifestError, OutputConflictError
from ..progress import Progress
from ..transaction import (
    OutputTransaction,
    Owner,
    check_folder,
    code_fingerprint,
    read_manifest,
)

Cases = Mapping[str, np.ndarray]


def column(name: str, values) -> np.ndarray:
    """``values`` as a 1-D float array: the one check of every axis and case column.

    A number or a 1-D sequence (list, tuple, numpy array) of real numbers; strings,
    bools, None, complex numbers, mappings, ragged or 2-D data and integers no float
    can hold are refused with :class:`~slipoc.errors.InvalidParameterError`. The
    values themselves (NaN included, which :func:`slipoc.rows.stride_row` reads as
    an absent optional input) are the row function's to check.
    """
    allowed = "a number or a 1-D sequence of real numbers"
    if values is None or isinstance(values, (str, bytes, Mapping)):
        raise InvalidParameterError(name, values, allowed)
    try:
        # A sequence element by element (a bool among floats would become 1.0); an array
        # by its dtype (an object array like a sequence).
        a = np.asarray(values, dtype=None if isinstance(values, np.ndarray) else object)
        if a.dtype.kind == "O":  # ragged data leaves sequences among the elements
            if not all(isinstance(v, Real) and not isinstance(v, bool) for v in a.ravel()):
                raise InvalidParameterError(name, values, allowed)
            a = np.array([float(v) for v in a.ravel()]).reshape(a.shape)
        elif a.dtype.kind not in "iuf":
            raise InvalidParameterError(name, values, allowed)
    except (TypeError, ValueError, OverflowError) as e:  # ragged; an int like 10**400
        if isinstance(e, InvalidParameterError):
            raise
        raise InvalidParameterError(name, values, allowed) from None
    if a.ndim > 1:
        raise InvalidParameterError(name, f"<array of shape {a.shape}>", allowed)
    return np.atleast_1d(a.astype(float))


def grid(**axes) -> dict[str, np.ndarray]:
    """Cartesian product of 1-D axes as equal-length columns (last axis fastest).

    Each axis goes through :func:`column`; no axes give ``{}``.
    """
    values = {n: column(n, v) for n, v in axes.items()}
    mesh = np.meshgrid(*values.values(), indexing="ij")
    return {n: m.ravel() for n, m in zip(values, mesh, strict=True)}


def n_cases(cases: Cases) -> int:
    """The number of cases of equal-length columns (:class:`InvalidParameterError` else)."""
    if not isinstance(cases, Mapping) or not cases:
        raise InvalidParameterError(
            "cases", type(cases).__name__, "a non-empty mapping of column names to arrays"
        )
    lengths = {k: len(column(f"cases[{k!r}]", v)) for k, v in cases.items()}
    if len(set(lengths.values())) != 1:
        raise InvalidParameterError("cases", lengths, "columns of equal length")
    return next(iter(lengths.values()))


class MissingCaseKeyError(InvalidParameterError, KeyError):
    """A row function asked for a case column the sweep's cases do not have."""

    def __init__(self, key, columns):
        InvalidParameterError.__init__(
            self,
            "cases",
            f"columns {', '.join(map(str, columns))}",
            f"a mapping with a column {key!r} (the row function reads it)",
        )
        self.key = key

    def __str__(self):  # KeyError.__str__ would quote the message
        return self.args[0] if self.args else ""


class _Case(dict):
    """One case; a missing key is a named error, not a bare KeyError from the row function."""

    def __missing__(self, key):
        raise MissingCaseKeyError(key, sorted(self))


def _case(cases: Mapping[str, np.ndarray], i: int) -> _Case:
    return _Case({k: float(v[i]) for k, v in cases.items()})


def _run_chunk(
    row_fn: Callable, cases: dict[str, np.ndarray], lo: int, hi: int, backend: str = "c"
) -> dict:
    # A row function with a chunk form (``row_fn.columns``, e.g. slipoc.rows.stride_row:
    # the compiled stride) computes the chunk in one call; None from it means "per case".
    columns = getattr(row_fn, "columns", None)
    if backend == "c" and columns is not None:
        out = columns({k: v[lo:hi] for k, v in cases.items()})
        if out is not None:
            return out
    rows = [row_fn(_case(cases, i)) for i in range(lo, hi)]
    keys = list(rows[0])
    out = {}
    for k in keys:
        vals = [r[k] for r in rows]
        out[k] = np.asarray(vals) if not isinstance(vals[0], str) else np.asarray(vals, dtype=str)
    return out


def _fn_name(row_fn: Callable) -> str:
    fn = getattr(row_fn, "func", row_fn)  # functools.partial
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', type(fn).__name__)}"


def _fingerprint(row_fn: Callable, cases: Cases, chunk_size: int) -> str:
    h = hashlib.sha256()
    h.update(f"{_fn_name(row_fn)}:{chunk_size}".encode())
    if isinstance(row_fn, functools.partial):  # its bound arguments are part of its identity
        h.update(repr((row_fn.args, sorted(row_fn.keywords.items()))).encode())
    for k in sorted(cases):
        h.update(k.encode())
        h.update(np.ascontiguousarray(cases[k], dtype=float).tobytes())
    return h.hexdigest()


def _check_row_fn(row_fn, workers: int) -> None:
    """Refuse row functions a sweep cannot identify for resuming or send to its workers."""
    if not callable(row_fn):
        raise InvalidParameterError("row_fn", row_fn, "a function of one case dict")
    fn = getattr(row_fn, "func", row_fn)
    if getattr(fn, "__name__", "") == "<lambda>":
        # Every lambda has the same name, so a resumed sweep could take another lambda's
        # checkpoints for its own; and a lambda cannot be pickled to a worker process.
        raise InvalidParameterError("row_fn", row_fn, "a module-level function (def), not a lambda")
    if workers > 1:
        try:
            pickle.dumps(row_fn)
        except Exception as e:  # noqa: BLE001 - whatever pickle says, workers cannot run it
            raise InvalidParameterError(
                "row_fn",
                row_fn,
                f"a module-level (picklable) function when workers > 1 "
                f"({type(e).__name__}: {e}); define it with def at the top "
                f"of a module, or pass workers=1",
            ) from None


def _check_workers(workers) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InvalidParameterError("workers", workers, "a positive integer or None (all cores)")
    return int(workers)


def _worker_init(parent: int) -> None:
    """Worker start-up: leave Ctrl-C to the parent, end on the parent's terminate, and exit
    when the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A forked worker inherits the parent's SIGTERM handler and mask (an application's, a
    # library's): the parent's terminate must end it whatever those are.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})

    def watch():
        while True:
            time.sleep(0.25)
            if os.getppid() != parent:  # reparented: the parent was killed
                os._exit(1)

    threading.Thread(target=watch, name="slipoc-parent-watch", daemon=True).start()


def _stop_workers(pool) -> None:
    # The chunks in flight are lost anyway: do not wait for them to finish. The processes
    # are taken before shutdown, which forgets them (pool._processes = None): terminating
    # after it stopped none, and Ctrl-C waited for every chunk in flight.
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001 - already gone
            pass
    deadline = time.monotonic() + 2.0
    for proc in procs:  # one that outlives its terminate (a handler, a mask) is killed
        try:
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.exitcode is None:
                proc.kill()
        except Exception:  # noqa: BLE001 - reaped by the executor's thread meanwhile
            pass


class _Checkpoints:
    """A sweep folder: chunk files committed one by one through an OutputTransaction.

    The manifest records, per chunk, its case range ``[lo, hi)``, size and sha256. A
    chunk whose file is missing, truncated, emptied or replaced by another chunk's file
    no longer matches its entry: it is reported by name (CheckpointWarning) and
    recomputed, never returned. The contract does not depend on the file format.
    """

    def __init__(self, folder, fp: str, meta: dict, force: bool):
        self.folder = pathlib.Path(folder)
        self.fp = fp
        try:
            old = read_manifest(self.folder, "manifest.json") if self.folder.is_dir() else None
        except ManifestError as e:
            if not force:
                raise ManifestError(
                    self.folder,
                    f"{e}; delete the folder to recompute the sweep, or pass force=True",
                ) from None
            old = None
        if old is not None and not force:
            legacy = sorted(n for n in old.get("files", {}) if str(n).endswith(".npz"))
            if legacy:
                # Checked before the code: the generic "another version" would not say
                # what changed. The old chunks cannot be converted into this sweep's:
                # they come from other code, which the contract never mixes in.
                raise LegacyChunksError(
                    self.folder,
                    f"{self.folder} holds NumPy .npz sweep chunks ({legacy[0]}, ...) "
                    f"written by a slipoc older than the Parquet chunk format; delete "
                    f"the folder, or pass force=True (--force), to recompute the sweep",
                    owner="sweep",
                )
            if old.get("fingerprint") != fp:
                raise OutputConflictError(
                    self.folder,
                    f"{self.folder} holds a different sweep (other cases, row "
                    f"function or chunk size); use another folder or delete it",
                )
            if old.get("code") != meta["code"]:
                raise OutputConflictError(
                    self.folder,
                    f"{self.folder} was written by another version of slipoc's "
                    f"code, so its results cannot be resumed; delete it (or use "
                    f"another folder) to recompute",
                )
        self.tx = OutputTransaction(
            self.folder,
            Owner("sweep", fp),
            force=force,
            manifest="manifest.json",
            meta=meta,
            force_hint="force=True",
        ).open()

    @staticmethod
    def name(i: int) -> str:
        return f"chunk_{i:06d}{CHUNK_SUFFIX}"

    def load(self, i: int, lo: int, hi: int) -> dict | None:
        """Chunk ``i``'s columns if its file matches its manifest entry, else None."""
        name = self.name(i)
        entry = self.tx.files.get(name)
        if entry is None:
            return None
        try:
            if entry.get("cases") != [lo, hi]:
                raise ManifestError(
                    self.folder, f"its entry covers cases {entry.get('cases')}, not [{lo}, {hi})"
                )
            cols = read_chunk(self.tx.read(name), self.fp, lo, hi)
        except (ManifestError, ValueError, OSError, pa.ArrowException) as e:
            warnings.warn(
                f"sweep checkpoint {self.folder / name} (cases {lo} to {hi - 1}) is "
                f"not the chunk its manifest records ({e}); recomputing it",
                CheckpointWarning,
                stacklevel=3,
            )
            return None
        self.tx.keep(name)
        return cols

    def store(self, i: int, lo: int, hi: int, cols: dict) -> None:
        self.tx.commit_file(self.name(i), chunk_bytes(cols, self.fp, lo, hi), cases=[lo, hi])


#: The chunk files' ending: Parquet tables (issue 15; slipoc before it wrote ``.npz``).
CHUNK_SUFFIX = ".parquet"
_META = b"slipoc.sweep"


class LegacyChunksError(OutputConflictError):
    """A sweep folder holds NumPy ``.npz`` chunks of a slipoc older than the Parquet format."""


def chunk_bytes(cols: Mapping[str, np.ndarray], fp: str, lo: int, hi: int) -> bytes:
    """A chunk's columns as a Parquet file; the metadata names the sweep and the case range."""
    table = pa.table({k: pa.array(np.asarray(v)) for k, v in cols.items()})
    meta = json.dumps({"fingerprint": fp, "cases": [lo, hi]}).encode()
    buf = io.BytesIO()
    pq.write_table(table.replace_schema_metadata({_META: meta}), buf)
    return buf.getvalue()


def read_chunk(data: bytes, fp: str, lo: int, hi: int) -> dict[str, np.ndarray]:
    """The columns of a chunk file written by :func:`chunk_bytes` for this sweep and range.

    Strings come back as numpy ``str`` arrays (Arrow hands them out as objects),
    numbers with their dtype, so a resumed sweep returns what a fresh one does.
    Raises ValueError for a file of another sweep or range or with the wrong
    number of rows (pyarrow's own errors for a damaged file).
    """
    table = pq.read_table(io.BytesIO(data))
    meta = json.loads((table.schema.metadata or {}).get(_META, b"{}"))
    if meta.get("fingerprint") != fp or meta.get("cases") != [lo, hi]:
        raise ValueError(f"it is not this sweep's chunk of cases [{lo}, {hi})")
    if table.num_columns == 0 or table.num_rows != hi - lo:
        raise ValueError(f"it does not hold {hi - lo} rows")
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
            cols[name] = np.asarray(col.to_pylist(), dtype=str)
        else:
            cols[name] = col.to_numpy()
    return cols


def sweep(
    row_fn: Callable[[Mapping[str, float]], dict],
    cases: Cases,
    *,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    chunk_size: int = 1000,
    progress: bool = True,
    unit: str = "cases",
    force: bool = False,
    scheduler=None,
    backend: str = "c",
) -> dict:
    """Evaluate ``row_fn`` on every case; return the rows as columns.

    Parameters
    ----------
    row_fn : callable
        A module-level function (``def``, not a lambda; picklable when
        ``workers > 1``) of one case ``dict`` returning a flat ``dict`` of
        floats, ints or strings (same keys for every case).
    cases : mapping of str to array
        Equal-length columns of real numbers (see :func:`grid`, :func:`column`),
        at least one case.
    out : path, optional
        Folder for the streamed chunks and the manifest; with it, a re-run
        resumes. Without it nothing is written. A folder that holds another
        sweep, files slipoc did not write or an unreadable manifest is refused
        (:class:`~slipoc.errors.OutputFolderError`) unless ``force``.
    workers : int, optional
        Worker processes (default: all cores); 1 runs in this process.
    chunk_size : int
        Cases per chunk (the unit of work and of loss on interruption).
    progress : bool
        Progress bar on stderr.
    force : bool
        Use ``out`` even if it holds another sweep or foreign files (another
        sweep's chunks are recomputed and replaced; foreign files stay).
    scheduler : str or distributed.Client, optional
        Run the chunks on this Dask cluster (``"tcp://host:8786"``) instead of
        local processes (``workers`` is then ignored). Needs the ``dask`` extra.
    backend : {"c", "python"}
        ``"c"`` (default): a row function with a chunk form (``row_fn.columns``, as
        :func:`slipoc.rows.stride_row` has: the compiled stride,
        :mod:`slipoc.sim.cstride`) computes each chunk in one call when a compiler is
        present; ``"python"``: ``row_fn`` per case. Same results either way.

    Returns
    -------
    dict of str to numpy array
        One column per row key, in case order, plus the case columns.

    Raises
    ------
    InvalidParameterError
        A lambda (or, with workers > 1, unpicklable) row function, bad
        ``workers`` or ``chunk_size``, an ``out`` that is not a path, case
        columns that are not numbers (:func:`column`), unequal or empty, a
        column the row function reads and ``cases`` lacks
        (:class:`MissingCaseKeyError`). An error the row function raises in a
        worker process reaches the caller as itself.
    OutputFolderError
        ``out`` refused or not writable (before any case is run).
    """
    if not isinstance(cases, Mapping):
        raise InvalidParameterError(
            "cases", type(cases).__name__, "a mapping of column names to arrays"
        )
    if out is not None:
        out = check_folder("out", out)
    workers = _check_workers(workers)
    if scheduler is not None:
        from .sweep_dask import check_scheduler

        check_scheduler(scheduler)  # a named error before anything is written
    _check_row_fn(row_fn, 2 if scheduler is not None else workers)
    if backend not in ("c", "python"):
        raise InvalidParameterError("backend", backend, "'c' or 'python'")
    cases = {str(k): column(f"cases[{k!r}]", v) for k, v in cases.items()}
    n = n_cases(cases)
    if n == 0:
        raise InvalidParameterError("cases", 0, "at least one case (an empty sweep)")
    if (
        isinstance(chunk_size, bool)
        or not isinstance(chunk_size, (int, np.integer))
        or chunk_size < 1
    ):
        raise InvalidParameterError("chunk_size", chunk_size, "an integer >= 1")
    chunk_size = int(chunk_size)
    bounds = [(lo, min(lo + chunk_size, n)) for lo in range(0, n, chunk_size)]
    results: dict[int, dict] = {}
    store = None
    if out is not None:
        fp = _fingerprint(row_fn, cases, chunk_size)
        store = _Checkpoints(
            out,
            fp,
            {
                "fingerprint": fp,
                "code": code_fingerprint(),
                "n_cases": n,
                "chunk_size": chunk_size,
                "row_function": _fn_name(row_fn),
                "columns": sorted(cases),
            },
            force,
        )
        for i, (lo, hi) in enumerate(bounds):
            cols = store.load(i, lo, hi)
            if cols is not None:
                results[i] = cols
    try:
        _compute(
            row_fn, cases, bounds, results, store, workers, progress, unit, n, scheduler, backend
        )
    except BaseException:
        if store is not None:
            store.tx.close()  # the committed chunks stay for the resume
        raise
    if store is not None:
        store.tx.commit()
    cols = {k: np.concatenate([results[i][k] for i in range(len(bounds))]) for k in results[0]}
    for k, v in cases.items():
        cols.setdefault(k, v)
    return cols


def _compute(
    row_fn, cases, bounds, results, store, workers, progress, unit, n, scheduler, backend="c"
) -> None:
    """Run the chunks not in ``results``, committing each to ``store`` as it finishes."""
    todo = [i for i in range(len(bounds)) if i not in results]
    initial = sum(bounds[i][1] - bounds[i][0] for i in results)
    if todo:
        # Fail fast on a bad row function, and build (compile) the model's Functions
        # once here so that forked workers inherit them instead of rebuilding.
        row_fn(_case(cases, bounds[todo[0]][0]))
    with Progress(n, unit, enabled=progress, initial=initial) as bar:

        def done(i, cols):
            # The case columns the row does not return join the chunk, so that every
            # chunk file is a self-contained table of inputs and results.
            lo, hi = bounds[i]
            cols = {**cols, **{k: v[lo:hi] for k, v in cases.items() if k not in cols}}
            if store is not None:
                store.store(i, *bounds[i], cols)
            results[i] = cols
            bar.update(bounds[i][1] - bounds[i][0])

        if scheduler is not None and todo:
            from .sweep_dask import compute_on_dask

            tag = _fingerprint(row_fn, cases, len(bounds))
            compute_on_dask(
                scheduler, _run_chunk, row_fn, cases, bounds, todo, done, _Checkpoints.name, tag
            )
            return
        if workers <= 1 or len(todo) <= 1:
            for i in todo:
                done(i, _run_chunk(row_fn, cases, bounds[i][0], bounds[i][1], backend))
            return
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        with cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),)
        ) as pool:
            # Each task gets only its chunk's cases: pickling every column for every chunk
            # cost more than the compiled stride computing the chunk.
            futures = {
                pool.submit(
                    _run_chunk,
                    row_fn,
                    {k: v[lo:hi] for k, v in cases.items()},
                    0,
                    hi - lo,
                    backend,
                ): i
                for i, (lo, hi) in ((i, bounds[i]) for i in todo)
            }
            try:
                for fut in cf.as_completed(futures):
                    done(futures[fut], fut.result())
            except BaseException:
                _stop_workers(pool)
                raise


def product_size(**axes) -> int:
    """Number of cases :func:`grid` would make (its axes checked the same way)."""
    return math.prod(len(column(n, a)) for n, a in axes.items())


def read_case(case, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict:
    """The values a row function reads from one case: the one check of its keys.

    ``case`` must be a mapping holding every ``required`` key
    (:class:`MissingCaseKeyError`, an InvalidParameterError, names the first
    missing one); ``optional`` keys are copied when present. Other keys are
    ignored (a sweep's cases may carry columns for bookkeeping).
    """
    if not isinstance(case, Mapping):
        raise InvalidParameterError("case", case, "a mapping of case keys to values")
    for key in required:
        if key not in case:
            raise MissingCaseKeyError(key, sorted(map(str, case)))
    return {k: case[k] for k in (*required, *optional) if k in case}


_MOVED = {"stride_row": "slipoc.rows", "step_row": "slipoc.rows"}


def __getattr__(name: str):
    # Not an alias: importing slipoc.rows from here would break the layering (README.md).
    if name in _MOVED:
        raise AttributeError(
            f"slipoc.sim.sweep.{name} moved to {_MOVED[name]}.{name} "
            f"(from {_MOVED[name]} import {name})"
        )
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "column",
    "grid",
    "sweep",
    "n_cases",
    "product_size",
    "read_case",
    "read_chunk",
    "MissingCaseKeyError",
    "LegacyChunksError",
    "CHUNK_SUFFIX",
]
