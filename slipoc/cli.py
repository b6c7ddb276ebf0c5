"""The ``slipoc`` command.

::

    slipoc --version
    slipoc simulate FILE [--out DIR] [--no-plot]
    slipoc solve FILE [--out DIR] [--no-plot] [--small] [--quiet]

``simulate`` validates the problem file completely (and computes any neutral
touchdown angle) before it creates the output folder, runs the simulation,
prints a summary table and writes ``results.json``, ``events.csv``,
``trajectory.csv`` and ``trajectory.png`` (docs/problem-files.md).

Exit codes: 0 the run completed; 1 the gait failed (the results are still
written); 2 invalid input (problem file or command line), nothing written, or
the output folder could not be written.

:func:`results_document` builds results.json in the one schema shared by every
study; :func:`solve_document` is its ``solve`` form (a ``[study]`` table: any
registered :class:`slipoc.studies.StudyType`, including types registered by
modules this one does not know).

``solve`` validates the whole file (the ``[study]`` table by its study type's
options dataclass) before it creates the output folder, runs the study, prints
a summary table and writes ``results.json``, ``apex.csv`` (or ``vlo.csv``),
``inputs.csv``, ``events.csv`` (per-stride events, when the study returns
stride or step results), the study's own tables and figures, and the generic
figures ``apex.png`` (event sequence against the target) and ``inputs.png``.
Exit codes as for ``simulate``: 1 when the study's status is not ``"ok"``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

from ._version import __version__
from .errors import ProblemFileError, SlipocError
from .problem import Problem, load

__all__ = ["main", "simulate", "Simulation", "results_document", "write_results", "summary",
           "solve", "solve_document"]

#: The value of ``results.json["schema"]``; bumped on an incompatible change.
RESULTS_SCHEMA = "slipoc-results/1"
UNITS = {"t": "s", "x": "m", "y": "m", "dx": "m/s", "dy": "m/s", "E": "J", "angle": "rad",
         "length": "m", "force": "N", "stiffness": "N/m", "damping": "N s/m"}


@dataclasses.dataclass
class Simulation:
    """What :func:`simulate` did: the model, the run and how the inputs were chosen."""

    problem: Problem
    model: object
    run: object
    touchdown_angles: tuple
    neutral_angle: float | None
    wall_time: float


def _per(value, i: int):
    """The i-th stride's value of a per-stride option (a scalar, a tuple or None)."""
    return value[i] if isinstance(value, tuple) else value


def simulate(problem: Problem) -> Simulation:
    """Run a validated problem's ``[simulation]`` on the exact model.

    Raises :class:`~slipoc.ProblemFileError` if a neutral touchdown angle is
    asked for and does not exist; gait failures are in ``result.run.status``.
    """
    sim = problem.simulation
    model = problem.model.build()
    # The facades take the dense sampling step from their integrator settings.
    model.tolerances = dataclasses.replace(model.tolerances, dense_dt=sim.dense_dt)
    angles, neutral = problem.touchdown_angles(model)
    t0 = time.perf_counter()
    if problem.running:
        controls = [{"touchdown_angle": a,
                     "decompression_stiffness": _per(sim.decompression_stiffness, i),
                     "liftoff_length": _per(sim.liftoff_length, i)}
                    for i, a in enumerate(angles)]
        run = model.simulate(sim.n_strides, sim.apex_height, sim.apex_speed, controls,
                             terrain=sim.terrain, dense=sim.dense)
    else:
        controls = [{"touchdown_angle": a, "stiffness_update": _per(sim.stiffness_update, i)}
                    for i, a in enumerate(angles)]
        run = model.simulate(sim.n_steps, sim.vlo_height, sim.vlo_speed, controls,
                             vlo_vertical_speed=sim.vlo_vertical_speed, dense=sim.dense)
    return Simulation(problem, model, run, angles, neutral, time.perf_counter() - t0)


# -- results.json ------------------------------------------------------------------------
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


def write_results(out: Path, sim: Simulation, *, plot: bool) -> list[str]:
    """Write the output files of ``slipoc simulate`` into ``out``; returns their names."""
    problem, run = sim.problem, sim.run
    stats = {"wall_time_s": sim.wall_time, "n_requested": problem.simulation.count,
             "n_completed": run.n_completed, "neutral_angle": sim.neutral_angle,
             "integrator_steps": (sum(r.stats["steps"] for r in run.results)
                                  if all("steps" in r.stats for r in run.results) else None)}
    doc = results_document(problem, run, command="simulate", stats=stats)
    out.mkdir(parents=True, exist_ok=True)
    written = ["results.json"]
    (out / "results.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n",
                                      encoding="utf-8")
    if problem.output.csv:
        write_events_csv(out / "events.csv", run, problem.running)
        written.append("events.csv")
        if write_trajectory_csv(out / "trajectory.csv", run, problem.running):
            written.append("trajectory.csv")
    if plot and problem.output.figures:
        from .plotting import plot_run  # matplotlib only when a figure is wanted
        plot_run(run, out / "trajectory.png", title=_title(sim), notes=_notes(sim))
        written.append("trajectory.png")
    return written


# -- the printed summary ------------------------------------------------------------------------
def _title(sim: Simulation) -> str:
    m = sim.problem.model
    name = Path(sim.problem.file).name if sim.problem.file else "problem"
    kind = "SLIP (running)" if m.type == "slip" else "bipedal SLIP (walking)"
    return (f"{name}: {kind}, m = {m.m:g} kg, k = {m.k:g} N/m, l0 = {m.l0:g} m, "
            f"zeta0 = {m.damping_ratio:.3g}")


def _angle_text(sim: Simulation, sep: str = " ") -> str:
    ta = sim.problem.simulation.touchdown_angle
    if sim.neutral_angle is None:
        unit = "stride" if sim.problem.running else "step"
        return f"one per {unit}, as given" if isinstance(ta, tuple) else f"{ta:.6g} rad"
    off = getattr(ta, "neutral_offset", 0.0)
    text = f"neutral {sim.neutral_angle:.6g} rad"
    if off:
        text += f"{sep}{'+' if off > 0 else '-'} offset {abs(off):.6g} rad" \
                f"{sep}= {sim.touchdown_angles[0]:.6g} rad"
    return text


def _notes(sim: Simulation) -> str:
    run = sim.run
    unit = "strides" if sim.problem.running else "steps"
    lines = [f"status: {run.status}", f"{run.n_completed} of {len(run.results)} {unit} done",
             "", "touchdown angle:", "  " + _angle_text(sim, "\n  ")]
    if not run.ok:
        lines += [""] + textwrap.wrap(run.reason, 26)
    return "\n".join(lines)


def summary(sim: Simulation) -> str:
    """The table ``slipoc simulate`` prints: one row per stride or step."""
    running, run = sim.problem.running, sim.run
    unit, ev = ("stride", "apex") if running else ("step", "VLO")
    head = (f"{unit:>6}  {'touchdown angle [rad]':>21}  {'status':<13}"
            f"{ev + ' height [m]':>17}  {ev + ' speed [m/s]':>17}")
    first = run.events[0]
    rows = [head, f"{'start':>6}  {'':>21}  {'':<13}{first.y:17.4f}  {first.dx:17.4f}"]
    for i, (res, u) in enumerate(zip(run.results, run.inputs)):
        end = res.apex if running else res.vlo_next
        tail = f"{end.y:17.4f}  {end.dx:17.4f}" if end is not None else f"{'-':>17}  {'-':>17}"
        rows.append(f"{i:>6}  {u['touchdown_angle']:21.6f}  {res.status:<13}{tail}")
    m = sim.problem.model
    n = len(sim.touchdown_angles)
    return "\n".join([
        f"slipoc {__version__}: simulate {sim.problem.file}",
        f"model: {sim.model!r}, zeta0 = {m.damping_ratio:.4g}",
        f"touchdown angle: {_angle_text(sim)}", "", *rows, "",
        f"status: {run.status}" + (f" ({run.reason})" if run.reason else "")
        + f"; {run.n_completed} of {n} {unit}s completed in {sim.wall_time:.3g} s"])


# -- slipoc solve ---------------------------------------------------------------------------------
def _small_from_env() -> bool:
    import os
    return os.environ.get("SLIPOC_SMALL", "") in ("1", "true", "yes")


def solve(problem: Problem, *, out_dir: Path | None = None, small: bool | None = None,
          progress: bool = True):
    """Run a validated problem's ``[study]``; returns ``(StudyOutput, wall_time_s)``.

    ``small`` (default: the environment variable ``SLIPOC_SMALL=1``) asks the
    study for its reduced settings; ``out_dir`` is where long studies keep
    their checkpoints.
    """
    from .studies import StudyContext
    if problem.study is None:
        raise problem.error(("study",), "slipoc solve needs a [study] table (this file has "
                                        "a [simulation]: use slipoc simulate)")
    st = problem.study.study_type()
    ctx = StudyContext(model=problem.model.build(), options=problem.study.options,
                       out_dir=out_dir, progress=progress,
                       small=_small_from_env() if small is None else small)
    t0 = time.perf_counter()
    output = st.run(ctx)
    return output, time.perf_counter() - t0


def _end_event(res):
    return getattr(res, "apex", None) if hasattr(res, "apex") else getattr(res, "vlo_next", None)


def _offsets(results):
    """World (t, x) of each stride's start: results are in their own frames."""
    t = x = 0.0
    out = []
    for r in results:
        out.append((t, x))
        end = _end_event(r)
        if end is None:
            break
        t, x = t + end.t, x + end.x
    return out


def _result_entries(output):
    from .results import StepResult, StrideResult
    entries = []
    for i, (res, off) in enumerate(zip(output.results, _offsets(output.results))):
        if isinstance(res, (StrideResult, StepResult)):
            u = output.inputs[i] if i < len(output.inputs) else {}
            entries.append(_stride_entry(i, res, off, u, isinstance(res, StrideResult)))
        else:  # a study's own result type: its status and whatever it can say of itself
            e = {"index": i, "status": getattr(res, "status", None),
                 "reason": getattr(res, "reason", "")}
            if hasattr(res, "as_dict"):
                e["result"] = res.as_dict()
            entries.append(e)
    return entries


def solve_document(problem: Problem, output, *, wall_time: float) -> dict:
    """results.json of ``slipoc solve`` (docs/problem-files.md, "results.json").

    The same schema as :func:`results_document`: ``apex`` (or ``vlo``) the
    event-state sequence, ``inputs`` the inputs applied, ``strides`` (or
    ``steps``) per-stride details where the study returns them, plus
    ``study`` (the type), ``target``, ``solver`` (statistics and status) and
    ``extra`` (study-specific results).
    """
    running = output.kind != "vlo"
    doc = {
        "schema": RESULTS_SCHEMA, "slipoc_version": __version__, "command": "solve",
        "problem_file": problem.file, "problem": problem.to_dict(),
        "model": problem.model.describe(), "study": problem.study.type,
        "status": output.status, "reason": output.reason, "units": UNITS,
        "apex" if running else "vlo": [_state(e) for e in output.events],
        "inputs": output.inputs, "target": output.target,
        "strides" if running else "steps": _result_entries(output),
        "solver": output.solver,
        "stats": {"wall_time_s": wall_time, "n_events": len(output.events),
                  "n_inputs": len(output.inputs)},
        "extra": output.extra,
    }
    return _clean(doc)


def _write_rows(path: Path, rows) -> None:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow([_fmt(r.get(k, math.nan)) if not isinstance(r.get(k), (dict, list))
                        else json.dumps(_clean(r.get(k))) for k in keys])


def _numeric_inputs(inputs) -> list[str]:
    keys = list(dict.fromkeys(k for u in inputs for k in u))
    return [k for k in keys if all(isinstance(u.get(k), (int, float)) and
                                   not isinstance(u.get(k), bool) for u in inputs)]


def event_figure(output, title: str = ""):
    """apex.png: the event sequence (height, speed) against the target, per stride."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    axes = fig.subplots(1, 2)
    ev = output.events
    name = "apex" if output.kind != "vlo" else "VLO"
    idx = np.arange(len(ev))
    replay = output.extra.get("replay_apex") if isinstance(output.extra, dict) else None
    for ax, key, label in ((axes[0], "y", f"{name} height [m]"),
                           (axes[1], "dx", f"{name} speed [m/s]")):
        ax.plot(idx, [getattr(e, key) for e in ev], "o-", label=f"{name} (study)")
        if replay:
            ax.plot(np.arange(len(replay)), [r[key] for r in replay], "s--", ms=4,
                    label="exact model replay")
        if output.target:
            ax.plot(np.arange(1, len(output.target) + 1),
                    [t.get(key, math.nan) for t in output.target], "kx", ms=8, label="target")
        ax.set_xlabel(f"{name} index")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def inputs_figure(output, title: str = ""):
    """inputs.png: every numeric input per stride or step."""
    from matplotlib.figure import Figure
    keys = _numeric_inputs(output.inputs)
    # Inputs that never change (a default liftoff length, flat ground) go in the title.
    fixed = [k for k in keys if len({u[k] for u in output.inputs}) == 1]
    shown = [k for k in keys if k not in fixed] or keys[:1]
    units = {"touchdown_angle": "rad", "decompression_stiffness": "N/m",
             "liftoff_length": "m", "ground_height": "m"}
    fig = Figure(figsize=(10, 2.0 * len(shown) + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(shown), 1, sharex=True))
    for ax, key in zip(axes, shown):
        ax.plot(np.arange(len(output.inputs)), [u[key] for u in output.inputs], "o-")
        ax.set_ylabel(f"{key} [{units[key]}]" if key in units else key, fontsize=8)
        ax.grid(alpha=0.3)
    if fixed:
        title += ("\n" if title else "") + "constant: " + ", ".join(
            f"{k} = {output.inputs[0][k]:.6g}" for k in fixed if k not in shown)
    axes[-1].set_xlabel("stride" if output.kind != "vlo" else "step")
    fig.suptitle(title, fontsize=10)
    return fig


def write_solve_results(out: Path, problem: Problem, output, wall_time: float, *,
                        plot: bool) -> list[str]:
    """Write the output files of ``slipoc solve`` into ``out``; returns their names."""
    out.mkdir(parents=True, exist_ok=True)
    doc = solve_document(problem, output, wall_time=wall_time)
    (out / "results.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n",
                                      encoding="utf-8")
    written = ["results.json"]
    key = "apex" if output.kind != "vlo" else "vlo"
    if problem.output.csv:
        rows = []
        for i, e in enumerate(output.events):
            r = {"index": i, **_state(e)}
            if output.target and 0 < i <= len(output.target):
                r.update({f"target_{k}": v for k, v in output.target[i - 1].items()})
            rows.append(r)
        tables = {key: rows, "inputs": [{"stride" if key == "apex" else "step": i, **u}
                                        for i, u in enumerate(output.inputs)]}
        tables.update(output.tables)
        for name, rows in tables.items():
            if rows:
                _write_rows(out / f"{name}.csv", rows)
                written.append(f"{name}.csv")
        from .results import StepResult, StrideResult
        if output.results and all(isinstance(r, (StrideResult, StepResult))
                                  for r in output.results):
            run = type("R", (), {"results": output.results,
                                 "offsets": _offsets(output.results)})()
            write_events_csv(out / "events.csv", run, key == "apex")
            written.append("events.csv")
    if plot and problem.output.figures:
        figures = dict(output.figures)
        title = f"{Path(problem.file).name if problem.file else 'problem'}: " \
                f"{problem.study.type}, status {output.status}"
        if output.events:
            figures.setdefault("apex" if key == "apex" else "vlo", event_figure(output, title))
        if output.inputs and _numeric_inputs(output.inputs):
            figures.setdefault("inputs", inputs_figure(output, title))
        for name, fig in figures.items():
            fig.savefig(out / f"{name}.png", dpi=120)
            written.append(f"{name}.png")
    return written


def solve_summary(problem: Problem, output, wall_time: float) -> str:
    """The table ``slipoc solve`` prints: one row per stride or step, then the solver."""
    kind = "apex" if output.kind != "vlo" else "VLO"
    keys = _numeric_inputs(output.inputs)
    short = {"touchdown_angle": "theta_td [rad]", "decompression_stiffness": "k_d [N/m]",
             "liftoff_length": "r_lo [m]", "ground_height": "ground [m]"}
    heads = ["#"] + [short.get(k, k) for k in keys] + [f"{kind} y [m]", f"{kind} dx [m/s]",
                                                       "target y", "target dx"]
    rows = []
    for i, e in enumerate(output.events):
        u = output.inputs[i - 1] if 0 < i <= len(output.inputs) else {}
        t = output.target[i - 1] if output.target and 0 < i <= len(output.target) else {}
        rows.append([str(i)] + [f"{u[k]:.6g}" if k in u else "" for k in keys]
                    + [f"{e.y:.5f}", f"{e.dx:.5f}"]
                    + [f"{t[c]:.5f}" if c in t else "" for c in ("y", "dx")])
    for name, table in output.tables.items():  # studies without an event sequence
        if not rows and table and len(table) <= 60:
            heads = list(table[0])
            rows = [[f"{r[h]:.4g}" if isinstance(r[h], float) else str(r[h]) for h in heads]
                    for r in table]
            break
    widths = [max([len(h)] + [len(r[j]) for r in rows]) for j, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    solver = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                       for k, v in output.solver.items()
                       if isinstance(v, (int, float, str, bool)) and v is not None)
    return "\n".join([
        f"slipoc {__version__}: solve {problem.file} (study {problem.study.type})",
        f"model: {problem.model.build()!r}", "", *lines, "", f"solver: {solver}",
        f"status: {output.status}" + (f" ({output.reason})" if output.reason else "")
        + f"; {wall_time:.3g} s"])


def _cmd_solve(args) -> int:
    import shutil
    try:
        problem = load(args.file)
        if problem.study is None:
            raise problem.error(("study",), "slipoc solve needs a [study] table (this file "
                                            "has a [simulation]: use slipoc simulate)")
    except (ProblemFileError, SlipocError, ValueError) as e:
        print(f"slipoc: error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out if args.out is not None else problem.output.dir
               if problem.output.dir is not None else Path("out") / Path(args.file).stem)
    existed = out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        print(f"slipoc: error: cannot create {out}: {e}", file=sys.stderr)
        return 2
    try:
        output, wall = solve(problem, out_dir=out, small=True if args.small else None,
                             progress=not args.quiet)
    except (ProblemFileError, SlipocError, ValueError) as e:
        if not existed:  # an input the study rejected: leave nothing behind
            shutil.rmtree(out, ignore_errors=True)
        print(f"slipoc: error: {e}", file=sys.stderr)
        return 2
    try:
        written = write_solve_results(out, problem, output, wall, plot=not args.no_plot)
    except OSError as e:
        print(f"slipoc: error: cannot write the results to {out}: {e}", file=sys.stderr)
        return 2
    print(solve_summary(problem, output, wall))
    print(f"wrote {', '.join(written)} to {out}")
    return 0 if output.ok else 1


# -- the command line ------------------------------------------------------------------------------
def _cmd_simulate(args) -> int:
    try:
        problem = load(args.file)
        sim = simulate(problem)  # may still raise a ProblemFileError (no neutral angle)
    except (ProblemFileError, SlipocError, ValueError) as e:
        print(f"slipoc: error: {e}", file=sys.stderr)
        return 2
    if args.out is not None:
        out = Path(args.out)
    elif problem.output.dir is not None:
        out = Path(problem.output.dir)
    else:
        out = Path("out") / Path(args.file).stem
    try:
        written = write_results(out, sim, plot=not args.no_plot)
    except OSError as e:
        print(f"slipoc: error: cannot write the results to {out}: {e}", file=sys.stderr)
        return 2
    print(summary(sim))
    print(f"wrote {', '.join(written)} to {out}")
    return 0 if sim.run.ok else 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="slipoc", description="SLIP-family models: simulate and solve problem files.",
        epilog="Exit codes: 0 completed, 1 the gait failed (results written), "
               "2 invalid input (nothing written) or the output folder not writable.")
    p.add_argument("--version", action="version", version=f"slipoc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    s = sub.add_parser("simulate", help="run the [simulation] of a TOML problem file",
                       description="Run the [simulation] of a TOML problem file and write "
                                   "results.json, events.csv, trajectory.csv and "
                                   "trajectory.png (see docs/problem-files.md).")
    s.add_argument("file", metavar="FILE", help="the problem file (TOML)")
    s.add_argument("--out", metavar="DIR",
                   help="output folder (default: [output] dir, else out/<FILE stem>/)")
    s.add_argument("--no-plot", action="store_true", help="do not write trajectory.png")
    s.set_defaults(func=_cmd_simulate)
    v = sub.add_parser("solve", help="solve the [study] of a TOML problem file (controller, "
                                     "OCP, seed case study)",
                       description="Validate a problem file, run its [study] and write "
                                   "results.json, CSV tables and figures (see "
                                   "docs/problem-files.md).")
    v.add_argument("file", metavar="FILE", help="the problem file (TOML)")
    v.add_argument("--out", metavar="DIR",
                   help="output folder (default: [output] dir, else out/<FILE stem>/)")
    v.add_argument("--no-plot", action="store_true", help="write no figures")
    v.add_argument("--small", action="store_true",
                   help="the study's reduced settings (also SLIPOC_SMALL=1)")
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    v.set_defaults(func=_cmd_solve)
    try:  # the code-generation command, where that module exists
        from .codegen.command import add_subparser as _codegen_subparser
    except ImportError:
        pass
    else:
        _codegen_subparser(sub)
    return p


def main(argv=None) -> int:
    """Entry point of the ``slipoc`` command; returns the exit code."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --version, --help and usage errors: still return a code
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    if not hasattr(args, "func"):  # a subcommand registered without set_defaults(func=...)
        from .codegen.command import run
        return run(args)
    return args.func(args)
