"""``slipoc solve``: run a problem file's ``[study]`` and write its results.

:func:`solve` runs any registered :class:`slipoc.studies.StudyType`
(including types registered by modules this one does not know);
:func:`solve_document` builds results.json in the schema shared with
``simulate`` (:func:`slipoc.cli.results_document`); :func:`write_solve_results`
writes it with the CSV tables and figures; :func:`solve_summary` is the table
printed on the terminal. The command-line wrapper is in :mod:`slipoc.cli`.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from ._version import __version__
from .output import RESULTS_SCHEMA, UNITS, _clean, _fmt, _state, _stride_entry, \
    write_events_csv
from .problem import Problem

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
