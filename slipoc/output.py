"""The results.json schema and the CSV writers shared by ``simulate`` and ``solve``.

One schema for every study (docs/problem-files.md): :func:`results_document`
builds it for a simulation run; :mod:`slipoc.solve` extends it for studies.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ._version import __version__
from .problem import Problem

#: The value of ``results.json["schema"]``; bumped on an incompatible change.
RESULTS_SCHEMA = "slipoc-results/1"
UNITS = {"t": "s", "x": "m", "y": "m", "dx": "m/s", "dy": "m/s", "E": "J", "angle": "rad",
         "length": "m", "force": "N", "stiffness": "N/m", "damping": "N s/m"}


def _clean(v):
    """JSON-ready: non-finite floats to null, tuples to lists, numpy scalars to Python."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if hasattr(v, "item"):  # numpy scalar
        v = v.item()
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    return v


def _state(ev) -> dict:
    return {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy}


def _stride_entry(i, res, offset, inputs, running: bool) -> dict:
    t0, x0 = offset
    events = {name: ev.shifted(t0, x0).as_dict() for name, ev in res.events().items()}
    entry = {"index": i, "status": res.status, "reason": res.reason, "inputs": inputs,
             "t0": t0, "x0": x0, "events": events,
             "failure_state": (res.failure_state.shifted(t0, x0).as_dict()
                               if res.failure_state is not None else None)}
    if running:
        entry.update(foot_x=x0 + res.foot_x, foot_y=res.foot_y, stance_time=res.stance_time,
                     liftoff_reason=res.liftoff_reason)
    else:
        entry.update(failure_phase=res.failure_phase, x_hind=x0 + res.x_hind,
                     x_fore=x0 + res.x_fore, step_length=res.step_length,
                     touchdown_angle=res.touchdown_angle,
                     stiffness_after_bottom=res.stiffness_after_bottom)
    entry.update(energy=dict(res.energy), stats=dict(res.stats))
    return entry


def results_document(problem: Problem, run, *, command: str, stats: dict) -> dict:
    """results.json: one schema for every study (docs/problem-files.md, "results.json").

    ``apex`` (running) or ``vlo`` (walking) is the event-state sequence in the
    world frame, the initial state first; ``inputs`` the inputs applied per
    stride or step; ``strides``/``steps`` every event state of each; ``stats``
    timings and counters (a solve adds its solver statistics there).
    """
    running = problem.running
    m = problem.model
    model = m.describe()
    doc = {
        "schema": RESULTS_SCHEMA, "slipoc_version": __version__, "command": command,
        "problem_file": problem.file, "problem": problem.to_dict(), "model": model,
        "status": run.status, "reason": run.reason, "units": UNITS,
        "apex" if running else "vlo": [_state(e) for e in run.events],
        "inputs": run.inputs,
        "strides" if running else "steps": [
            _stride_entry(i, res, off, u, running)
            for i, (res, off, u) in enumerate(zip(run.results, run.offsets, run.inputs))],
        "stats": stats,
    }
    return _clean(doc)


# -- CSV -------------------------------------------------------------------------------------
def _fmt(v) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))  # indices stay integers in the CSV
    v = float(v)
    return repr(v) if math.isfinite(v) else "nan"


def write_events_csv(path: Path, run, running: bool):
    """One row per event of every stride or step (world frame), with the energy E."""
    unit = "stride" if running else "step"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([unit, "event", "t", "x", "y", "dx", "dy", "E"])
        for i, (res, (t0, x0)) in enumerate(zip(run.results, run.offsets)):
            events = dict(res.events())
            if res.failure_state is not None:
                events["failure"] = res.failure_state
            for name, ev in events.items():
                e = ev.shifted(t0, x0)
                w.writerow([i, name] + [_fmt(v) for v in (e.t, e.x, e.y, e.dx, e.dy,
                                                          e.extra.get("E", math.nan))])


def write_trajectory_csv(path: Path, run, running: bool) -> bool:
    """The dense samples (world frame) of every stride or step; False if there are none."""
    parts = [(i, r.trajectory, off) for i, (r, off) in enumerate(zip(run.results, run.offsets))
             if r.trajectory is not None and len(r.trajectory)]
    if not parts:
        return False
    keys = list(parts[0][1].columns)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["stride" if running else "step"] + keys)
        for i, tr, (t0, x0) in parts:
            cols = [tr[k] + (t0 if k == "t" else x0 if k == "x" else 0.0)
                    if k != "phase" else tr[k] for k in keys]
            for row in zip(*cols):
                w.writerow([i] + [_fmt(v) for v in row])
    return True
