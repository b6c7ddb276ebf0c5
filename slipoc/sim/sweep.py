"""Batch sweeps over grids of states and parameters, on all cores, resumable.

A sweep applies a *row function* (a picklable function of one case dict that
returns a flat dict of numbers and strings) to every case. Cases are cut into
chunks; worker processes evaluate chunks and the parent writes each finished
chunk to ``out/chunk_NNNNNN.npz`` atomically (temporary file + rename). A
``manifest.json`` fingerprints the cases and the row function, so running the
same sweep again with the same ``out`` skips finished chunks: an interrupted
sweep resumes where it stopped and loses at most the chunks in flight.

Row functions for the exact models are :func:`stride_row` and :func:`step_row`.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib

import json
import math
import multiprocessing as mp
import os
import pathlib
from typing import Callable, Mapping

import numpy as np

from ..errors import InvalidParameterError, SlipocError
from ..progress import Progress

Cases = Mapping[str, np.ndarray]

_EVENT_FIELDS = ("t", "x", "y", "dx", "dy")


def grid(**axes) -> dict[str, np.ndarray]:
    """Cartesian product of 1-D axes as equal-length columns (last axis fastest)."""
    names = list(axes)
    values = [np.asarray(axes[n], dtype=float).ravel() for n in names]
    mesh = np.meshgrid(*values, indexing="ij")
    return {n: m.ravel() for n, m in zip(names, mesh)}


def n_cases(cases: Cases) -> int:
    lengths = {len(np.atleast_1d(v)) for v in cases.values()}
    if len(lengths) != 1:
        raise InvalidParameterError("cases", {k: len(v) for k, v in cases.items()},
                                    "columns of equal length")
    return lengths.pop()


def _flatten_event(prefix: str, ev, row: dict, extras=()) -> None:
    for f in _EVENT_FIELDS:
        row[f"{prefix}_{f}"] = math.nan if ev is None else getattr(ev, f)
    for f in extras:
        row[f"{prefix}_{f}"] = math.nan if ev is None else ev.extra.get(f, math.nan)


def stride_row(case: Mapping[str, float]) -> dict:
    """One exact SLIP stride as a flat row.

    Case keys: ``m, k, l0, b, g, apex_height, apex_speed, touchdown_angle`` and
    optionally ``decompression_stiffness, liftoff_length, ground_height``.
    """
    from ..slip import SLIP  # deferred: the sweep layer is generic

    leg = SLIP(case["m"], case["k"], case["l0"], case["b"], case.get("g", 9.81))
    opt = {}
    for key in ("decompression_stiffness", "liftoff_length", "ground_height"):
        if key in case and not (isinstance(case[key], float) and math.isnan(case[key])):
            opt[key] = case[key]
    s = leg.stride(case["apex_height"], case["apex_speed"], case["touchdown_angle"], **opt)
    row = {"status": s.status, "liftoff_reason": s.liftoff_reason, "stance_time": s.stance_time,
           "foot_x": s.foot_x, "steps": s.stats.get("steps", 0)}
    for name in ("touchdown", "bottom", "liftoff", "apex"):
        _flatten_event(name, getattr(s, name), row,
                       () if name == "apex" else ("r", "theta", "rdot", "thetadot", "E"))
    for key in ("E_apex0", "E_td", "E_lo", "E_lo_body", "E_spring_lo", "E_apex"):
        row[key] = s.energy.get(key, math.nan)
    return row


def step_row(case: Mapping[str, float]) -> dict:
    """One exact B-SLIP walking step as a flat row.

    Case keys: ``m, k, l0, b, g, vlo_height, vlo_speed, touchdown_angle`` and
    optionally ``vlo_vertical_speed``.
    """
    from ..bslip import BSLIP

    w = BSLIP(case["m"], case["k"], case["l0"], case["b"], case.get("g", 9.81))
    s = w.step(case["vlo_height"], case["vlo_speed"], case["touchdown_angle"],
               case.get("vlo_vertical_speed", 0.0))
    row = {"status": s.status, "failure_phase": s.failure_phase or "", "x_fore": s.x_fore}
    legs = ("l_h", "ldot_h", "l_f", "ldot_f", "r_mid", "rdot_mid", "theta_mid", "E")
    for name in ("touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next"):
        _flatten_event(name, getattr(s, name), row, legs)
    for key in ("E_v", "E_td", "E_lo", "E_lo_after", "E_v_next", "E_min"):
        row[key] = s.energy.get(key, math.nan)
    return row


def _run_chunk(row_fn: Callable, cases: dict[str, np.ndarray], lo: int, hi: int) -> dict:
    rows = []
    for i in range(lo, hi):
        rows.append(row_fn({k: float(v[i]) for k, v in cases.items()}))
    keys = list(rows[0])
    out = {}
    for k in keys:
        vals = [r[k] for r in rows]
        out[k] = np.asarray(vals) if not isinstance(vals[0], str) else np.asarray(vals, dtype=str)
    return out


def _fingerprint(row_fn: Callable, cases: Cases, chunk_size: int) -> str:
    h = hashlib.sha256()
    h.update(f"{row_fn.__module__}.{row_fn.__qualname__}:{chunk_size}".encode())
    for k in sorted(cases):
        h.update(k.encode())
        h.update(np.ascontiguousarray(cases[k], dtype=float).tobytes())
    return h.hexdigest()


def _code_fingerprint() -> str:
    """Hash of slipoc's own source: a resumed sweep must not mix results of two codes."""
    h = hashlib.sha256()
    root = pathlib.Path(__file__).resolve().parents[1]
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def sweep(row_fn: Callable[[Mapping[str, float]], dict], cases: Cases, *,
          out: str | os.PathLike | None = None, workers: int | None = None,
          chunk_size: int = 1000, progress: bool = True, unit: str = "cases") -> dict:
    """Evaluate ``row_fn`` on every case; return the rows as columns.

    Parameters
    ----------
    row_fn : callable
        A module-level (picklable) function of one case ``dict`` returning a
        flat ``dict`` of floats, ints or strings (same keys for every case).
    cases : mapping of str to array
        Equal-length columns (see :func:`grid`).
    out : path, optional
        Folder for the streamed chunks and the manifest; with it, a re-run
        resumes. Without it nothing is written.
    workers : int, optional
        Worker processes (default: all cores); 1 runs in this process.
    chunk_size : int
        Cases per chunk (the unit of work and of loss on interruption).
    progress : bool
        Progress bar on stderr.

    Returns
    -------
    dict of str to numpy array
        One column per row key, in case order, plus the case columns.
    """
    cases = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in cases.items()}
    n = n_cases(cases)
    if not isinstance(chunk_size, int) or chunk_size < 1:
        raise InvalidParameterError("chunk_size", chunk_size, "an integer >= 1")
    workers = os.cpu_count() or 1 if workers is None else int(workers)
    bounds = [(lo, min(lo + chunk_size, n)) for lo in range(0, n, chunk_size)]
    folder = None
    done: set[int] = set()
    if out is not None:
        folder = pathlib.Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        fp = _fingerprint(row_fn, cases, chunk_size)
        code = _code_fingerprint()
        manifest = folder / "manifest.json"
        if manifest.exists():
            old = json.loads(manifest.read_text())
            if old.get("fingerprint") != fp:
                raise SlipocError(
                    f"{folder} holds a different sweep (other cases, row function or chunk "
                    f"size); use another folder or delete it")
            if old.get("code") != code:
                raise SlipocError(
                    f"{folder} was written by another version of slipoc's code, so its "
                    f"results cannot be resumed; delete it (or use another folder) to recompute")
        else:
            manifest.write_text(json.dumps({"fingerprint": fp, "code": code, "n_cases": n,
                                            "chunk_size": chunk_size,
                                            "row_function": f"{row_fn.__module__}."
                                                            f"{row_fn.__qualname__}",
                                            "columns": sorted(cases)}, indent=1))
        done = {i for i in range(len(bounds)) if (folder / f"chunk_{i:06d}.npz").exists()}
    results: dict[int, dict] = {}
    todo = [i for i in range(len(bounds)) if i not in done]
    initial = sum(bounds[i][1] - bounds[i][0] for i in done)

    def store(i, cols):
        if folder is not None:
            tmp = folder / f".chunk_{i:06d}.tmp.npz"
            np.savez(tmp, **cols)
            os.replace(tmp, folder / f"chunk_{i:06d}.npz")
        else:
            results[i] = cols

    if todo:
        # Fail fast on a bad row function, and build (compile) the model's Functions
        # once here so that forked workers inherit them instead of rebuilding.
        lo = bounds[todo[0]][0]
        row_fn({k: float(v[lo]) for k, v in cases.items()})
    with Progress(n, unit, enabled=progress, initial=initial) as bar:
        if workers <= 1 or len(todo) <= 1:
            for i in todo:
                store(i, _run_chunk(row_fn, cases, *bounds[i]))
                bar.update(bounds[i][1] - bounds[i][0])
        else:
            ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(_run_chunk, row_fn, cases, *bounds[i]): i for i in todo}
                try:
                    for fut in cf.as_completed(futures):
                        i = futures[fut]
                        store(i, fut.result())
                        bar.update(bounds[i][1] - bounds[i][0])
                except BaseException:
                    for f in futures:
                        f.cancel()
                    raise
    parts = []
    for i in range(len(bounds)):
        if folder is not None:
            with np.load(folder / f"chunk_{i:06d}.npz") as z:
                parts.append({k: z[k] for k in z.files})
        else:
            parts.append(results[i])
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    for k, v in cases.items():
        cols.setdefault(k, v)
    return cols


def product_size(**axes) -> int:
    """Number of cases :func:`grid` would make."""
    return int(np.prod([len(np.atleast_1d(a)) for a in axes.values()]))


__all__ = ["grid", "sweep", "stride_row", "step_row", "n_cases", "product_size"]

