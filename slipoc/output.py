"""Every writer of slipoc's results: results.json, the CSV tables and the terminal summaries.

One schema for every run (docs/problem-files.md): :func:`results_document`
builds it for a simulation and for a study; :func:`write_results` writes a run's
files into an :class:`~slipoc.transaction.OutputTransaction` (all-or-nothing,
the manifest last); :func:`summary` is the table printed on the terminal
(with a study's planned sequence beside its replay on the exact model);
:func:`overall_status` is the status both report. Figures come from :mod:`slipoc.plotting`.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .errors import OutputFolderError
from .problem import Problem
from .results import STATUSES, EventState, StepResult, StrideResult
from .results import numeric_input_keys as _numeric_inputs
from .studies import StudyOutput
from .transaction import OutputTransaction, Owner

#: The value of ``results.json["schema"]``; bumped on an incompatible change.
RESULTS_SCHEMA = "slipoc-results/1"
UNITS = {
    "t": "s",
    "x": "m",
    "y": "m",
    "dx": "m/s",
    "dy": "m/s",
    "E": "J",
    "angle": "rad",
    "length": "m",
    "force": "N",
    "stiffness": "N/m",
    "damping": "N s/m",
}


Row = dict[str, Any]
#: Each event sequence's unit: its CSV column, results.json's key of the entries.
_UNIT = {"apex": ("stride", "strides"), "vlo": ("step", "steps")}
#: The statuses a study's run can get beyond its own (slipoc.STATUSES has their texts).
SOLVE_STATUSES = {k: STATUSES[k] for k in ("non_finite", "replay_incomplete")}


# -- the status of a run -----------------------------------------------------------------------
def replayed_sequence(output: StudyOutput) -> list[Row] | None:
    """The exact-model replay of a study's inputs (``extra["replay_apex"]``), if it has one."""
    replay = output.extra.get("replay_apex")
    return list(replay) if isinstance(replay, (list, tuple)) else None


def _nonfinite(values: Iterable[Any]) -> bool:
    return any(
        isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v)
        for v in values
    )


def overall_status(output: StudyOutput) -> tuple[str, str]:
    """``(status, reason)`` of a solve: ``"ok"`` only if everything it reports is.

    The study's own status if it failed; ``"non_finite"`` if its event sequence
    holds NaN; for a study that replays its inputs on the exact model (the
    OCPs), the replay's status if the replay failed, ``"replay_incomplete"`` or
    ``"non_finite"`` if it stopped early or holds NaN (:data:`SOLVE_STATUSES`).
    """
    if not output.ok:
        return output.status, output.reason
    if _nonfinite(v for e in output.events for v in (e.y, e.dx)):
        return "non_finite", "the study's event sequence holds NaN or inf"
    replay = replayed_sequence(output)
    if replay is None:
        return output.status, output.reason
    extra = output.extra
    status, reason = extra.get("replay_status", "ok"), extra.get("replay_reason", "")
    head = "the study succeeded, but its inputs replayed on the exact model"
    if status != "ok":
        return status, f"{head} failed: {reason or status}"
    if _nonfinite(r.get(k) for r in replay for k in ("y", "dx")):
        return "non_finite", f"{head} give NaN or inf"
    if len(replay) < len(output.events):
        return "replay_incomplete", (
            f"{head} give {len(replay)} events where the study has {len(output.events)}"
        )
    return output.status, output.reason


def replay_deviation(output: StudyOutput) -> dict[str, tuple[float, int | None]] | None:
    """Largest |replayed - planned| in height and speed, with the event index of each."""
    replay = replayed_sequence(output)
    if not replay:
        return None
    dev: dict[str, tuple[float, int | None]] = {}
    for key in ("y", "dx"):
        pairs = [
            (abs(r.get(key, math.nan) - getattr(e, key)), i)
            for i, (e, r) in enumerate(zip(output.events, replay, strict=False))
        ]
        finite = [(d if math.isfinite(d) else math.inf, i) for d, i in pairs]
        dev[key] = max(finite, default=(math.nan, None))
    return dev


def command_of(problem: Problem) -> str:
    """The kind of run a problem file is: ``"simulate"`` for a ``[simulation]``, ``"solve"``
    for a ``[study]`` (whichever command ran it; ``slipoc simulate`` is ``slipoc solve``)."""
    return "simulate" if problem.simulation is not None else "solve"


def problem_owner(problem: Problem) -> Owner:
    """Who a problem's output folder belongs to: the kind of run (:func:`command_of`) on
    its file (or its text)."""
    command = command_of(problem)
    if problem.file:
        return Owner.of_problem_file(command, problem.file)
    import hashlib

    digest = hashlib.sha256(problem.to_toml().encode()).hexdigest()
    return Owner(command, f"problem {digest[:16]}", digest)


# -- results.json ------------------------------------------------------------------------------
def _clean(v: Any) -> Any:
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


def _state(ev: EventState) -> dict[str, float]:
    return {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy}


#: The keys a stride's or step's entry in results.json adds to the common ones, in order.
_ENTRY_KEYS = {
    StrideResult: ("foot_x", "foot_y", "stance_time", "liftoff_reason"),
    StepResult: (
        "failure_phase",
        "x_hind",
        "x_fore",
        "step_length",
        "touchdown_angle",
        "stiffness_after_bottom",
    ),
}
#: The positions among them: in the result's own frame, shifted by its start's x0.
_SHIFTED = {"foot_x", "x_hind", "x_fore"}


def _stride_entry(
    i: int,
    res: StrideResult | StepResult,
    offset: tuple[float, float],
    inputs: dict[str, Any],
) -> dict[str, Any]:
    t0, x0 = offset
    failure = res.failure_state
    entry: dict[str, Any] = {
        "index": i,
        "status": res.status,
        "reason": res.reason,
        "inputs": inputs,
        "t0": t0,
        "x0": x0,
        "events": {name: ev.shifted(t0, x0).as_dict() for name, ev in res.events().items()},
        "failure_state": failure.shifted(t0, x0).as_dict() if failure is not None else None,
    }
    for key in _ENTRY_KEYS[type(res)]:
        entry[key] = x0 + getattr(res, key) if key in _SHIFTED else getattr(res, key)
    entry.update(energy=dict(res.energy), stats=dict(res.stats))
    return entry


def results_document(problem: Problem, output: StudyOutput, wall_time: float) -> dict[str, Any]:
    """results.json: one schema for every run (docs/problem-files.md, "results.json").

    ``apex`` (running) or ``vlo`` (walking) is the event-state sequence in the
    world frame, the initial state first; ``inputs`` the inputs applied per
    stride or step; ``strides``/``steps`` every event state of each; ``stats``
    timings and counters (with the study's own, ``output.stats``); ``study`` its
    type, ``target``, ``solver`` (statistics and status) and ``extra`` its own
    results.
    """
    status, reason = overall_status(output)
    doc = {
        "schema": RESULTS_SCHEMA,
        "slipoc_version": __version__,
        "command": command_of(problem),
        "problem_file": problem.file,
        "problem": problem.to_dict(),
        "model": problem.model.describe(),
        "status": status,
        "reason": reason,
        "units": UNITS,
        output.kind: [_state(e) for e in output.events],
        "inputs": output.inputs,
        _UNIT[output.kind][1]: _result_entries(output),
    }
    doc.update(study=problem.spec().type, target=output.target, solver=output.solver)
    doc["stats"] = {
        "wall_time_s": wall_time,
        "n_events": len(output.events),
        "n_inputs": len(output.inputs),
        **output.stats,
    }
    doc["extra"] = output.extra
    return _clean(doc)


# -- CSV -------------------------------------------------------------------------------------
def _fmt(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))  # indices stay integers in the CSV
    v = float(v)
    return repr(v) if math.isfinite(v) else "nan"


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Iterable[Any]]) -> None:
    """The one CSV writer: the header, then every cell through :func:`_fmt`."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([_fmt(v) for v in row] for row in rows)


def write_events_csv(
    path: Path,
    results: Sequence[StrideResult | StepResult],
    offsets: Sequence[tuple[float, float]],
    running: bool,
) -> None:
    """One row per event of every stride or step (world frame), with the energy E.

    ``offsets`` holds the world ``(t, x)`` at which each result starts (its frame's
    origin): :attr:`slipoc.results.Run.offsets`, or :func:`world_offsets`.
    """
    rows = []
    for i, (res, (t0, x0)) in enumerate(zip(results, offsets, strict=False)):
        events = dict(res.events())
        if res.failure_state is not None:
            events["failure"] = res.failure_state
        for name, ev in events.items():
            e = ev.shifted(t0, x0)
            rows.append([i, name, e.t, e.x, e.y, e.dx, e.dy, e.extra.get("E", math.nan)])
    unit = "stride" if running else "step"
    _write_csv(path, [unit, "event", "t", "x", "y", "dx", "dy", "E"], rows)


def write_trajectory_csv(path: Path, run: Any, running: bool) -> bool:
    """The dense samples (world frame) of every stride or step; False if there are none."""
    parts = [
        (i, r.trajectory, off)
        for i, (r, off) in enumerate(zip(run.results, run.offsets, strict=False))
        if r.trajectory is not None and len(r.trajectory)
    ]
    if not parts:
        return False
    keys = list(parts[0][1].columns)

    def rows() -> Iterator[list[Any]]:  # streamed: a long run has millions of samples
        for i, tr, (t0, x0) in parts:
            cols = [
                tr[k] + (t0 if k == "t" else x0 if k == "x" else 0.0) if k != "phase" else tr[k]
                for k in keys
            ]
            yield from ([i, *row] for row in zip(*cols, strict=False))

    _write_csv(path, ["stride" if running else "step"] + keys, rows())
    return True


# -- a study's files and summary ----------------------------------------------------------
def _result_entries(output: StudyOutput) -> list[dict[str, Any]]:
    entries = []
    for i, (res, off) in enumerate(zip(output.results, _offsets(output), strict=False)):
        if isinstance(res, (StrideResult, StepResult)):
            u = output.inputs[i] if i < len(output.inputs) else {}
            entries.append(_stride_entry(i, res, off, u))
        else:  # a study's own result type: its status and whatever it can say of itself
            e = {
                "index": i,
                "status": getattr(res, "status", None),
                "reason": getattr(res, "reason", ""),
            }
            if hasattr(res, "as_dict"):
                e["result"] = res.as_dict()
            entries.append(e)
    return entries


def _offsets(output: StudyOutput) -> list[tuple[float, float]]:
    """World ``(t, x)`` of each result's start: its run's offsets if it keeps its run."""
    return output.run.offsets if output.run is not None else world_offsets(output.results)


def world_offsets(results: Iterable[Any]) -> list[tuple[float, float]]:
    """World ``(t, x)`` of each stride's or step's start: results are in their own frames,
    each starting where the previous one's end event (apex or VLO) is."""
    t = x = 0.0
    out = []
    for r in results:
        out.append((t, x))
        end: EventState | None = getattr(r, "apex" if hasattr(r, "apex") else "vlo_next", None)
        if end is None:
            break
        t, x = t + end.t, x + end.x
    return out


def _write_rows(path: Path, rows: Sequence[Row]) -> None:
    """A table of dicts: a column per key of any row (NaN where a row lacks it), a nested
    dict or list as its JSON text."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    cells = [[r.get(k, math.nan) for k in keys] for r in rows]
    json_cells = [
        [json.dumps(_clean(v)) if isinstance(v, (dict, list)) else v for v in c] for c in cells
    ]
    _write_csv(path, keys, json_cells)


def write_results(
    out: OutputTransaction | str | Path,
    problem: Problem,
    output: StudyOutput,
    wall_time: float,
    *,
    plot: bool,
    force: bool = False,
) -> list[str]:
    """Write a run's files; returns their names (docs/problem-files.md lists them).

    ``out`` is an open :class:`~slipoc.transaction.OutputTransaction` (the
    files are staged in it; the caller commits) or a folder, written through
    a transaction of its own and committed: refused if it holds another
    run's results or files slipoc did not write, unless ``force``. Every run
    writes its event sequence, inputs, events and own tables as CSV and its
    figures; one that keeps its exact run (``output.run``, a simulation) its
    dense samples (trajectory.csv) and their figure (trajectory.png) too.
    """
    if not isinstance(out, OutputTransaction):
        with OutputTransaction(out, problem_owner(problem), force=force) as tx:
            written = write_results(tx, problem, output, wall_time, plot=plot)
            tx.commit()
        return written
    tx = out
    doc = results_document(problem, output, wall_time)
    tx.write_text("results.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    written = ["results.json"]
    try:
        written += _study_files(tx, problem, output, doc["status"], plot)
    except OSError as e:  # a full disk: nothing staged is moved into place
        raise OutputFolderError(
            tx.folder, f"cannot write the results to {tx.folder}: {e.strerror or e}"
        ) from None
    return written


def _study_files(
    tx: OutputTransaction, problem: Problem, output: StudyOutput, status: str, plot: bool
) -> list[str]:
    key = output.kind
    written = _write_tables(tx, output, key) if problem.output.csv else []
    if plot and problem.output.figures:
        figures = dict(output.figures)
        name = Path(problem.file).name if problem.file else "problem"
        title = f"{name}: {problem.spec().type}, status {status}"
        if output.events:
            from .plotting import event_figure, inputs_figure  # matplotlib on demand

            figures.setdefault(key, event_figure(output, title))
        if output.inputs and _numeric_inputs(output.inputs):
            figures.setdefault("inputs", inputs_figure(output, title))
        if output.run is not None and output.run.results and "trajectory" not in figures:
            from .plotting import plot_run  # unless the study drew its run itself

            figures["trajectory"] = plot_run(output.run, title=title)
        for name, fig in figures.items():
            fig.savefig(tx.path(f"{name}.png"), dpi=120)
            written.append(f"{name}.png")
    anim = problem.output.animation
    movie = output.animation or ({"run": output.run} if output.run is not None else {})
    # --no-plot (plot False) writes no figures, and a movie is one
    if plot and anim is not None and movie.get("run") is not None and movie["run"].results:
        from .animation import animate  # matplotlib on demand

        name = f"animation.{anim}"
        animate(path=tx.path(name), title=Path(problem.file).name if problem.file else "", **movie)
        written.append(name)
    return written


def _write_tables(tx: OutputTransaction, output: StudyOutput, key: str) -> list[str]:
    written = []
    rows = []
    for i, e in enumerate(output.events):
        r = {"index": i, **_state(e)}
        if output.target and 0 < i <= len(output.target):
            r.update({f"target_{k}": v for k, v in output.target[i - 1].items()})
        rows.append(r)
    tables = {
        key: rows,
        "inputs": [{_UNIT[key][0]: i, **u} for i, u in enumerate(output.inputs)],
    }
    tables.update(output.tables)
    for name, table in tables.items():
        if table:
            _write_rows(tx.path(f"{name}.csv"), table)
            written.append(f"{name}.csv")
    if output.results and all(isinstance(r, (StrideResult, StepResult)) for r in output.results):
        write_events_csv(tx.path("events.csv"), output.results, _offsets(output), key == "apex")
        written.append("events.csv")
    if output.run is not None and write_trajectory_csv(
        tx.path("trajectory.csv"), output.run, key == "apex"
    ):
        written.append("trajectory.csv")
    return written


def _replay_lines(output: StudyOutput, kind: str) -> list[str]:
    """The lines under the table that say what the replay on the exact model did."""
    dev = replay_deviation(output)
    if dev is None:
        return []
    extra = output.extra
    status = extra.get("replay_status", "?")
    text = f"replayed on the exact model: {status}"
    if extra.get("replay_reason"):
        text += f" ({extra['replay_reason']})"
    parts = []
    for key, label, unit in (("y", "height", "m"), ("dx", "speed", "m/s")):
        d, i = dev[key]
        if i is not None:
            parts.append(f"{d:.3g} {unit} in {label} ({kind} {i})")
    if parts:
        text += "; max |replayed - planned|: " + ", ".join(parts)
    return [text]


#: The summary's headings of the running SLIP's inputs.
_SHORT = {
    "touchdown_angle": "theta_td [rad]",
    "decompression_stiffness": "k_d [N/m]",
    "liftoff_length": "r_lo [m]",
    "ground_height": "ground [m]",
}


def summary(problem: Problem, output: StudyOutput, wall_time: float) -> str:
    """The table ``slipoc solve`` prints: one row per stride or step, then the solver.

    For a study that replays its inputs on the exact model (the OCPs), the
    planned sequence and the replayed one are both shown, labelled, with the
    largest deviation; the status line is :func:`overall_status`, never
    ``"ok"`` when the replay failed or holds NaN.
    """
    kind = "apex" if output.kind != "vlo" else "VLO"
    keys = _numeric_inputs(output.inputs)
    replay = replayed_sequence(output)
    targets = ("y", "dx") if output.target else ()
    heads = ["#", *(_SHORT.get(k, k) for k in keys)]
    for seq in ("planned", "replayed") if replay is not None else (kind,):
        heads += [f"{seq} y [m]", f"{seq} dx [m/s]"]
    heads += [f"target {c}" for c in targets]
    rows = []
    for i, e in enumerate(output.events):
        u = output.inputs[i - 1] if 0 < i <= len(output.inputs) else {}
        t = output.target[i - 1] if output.target and 0 < i <= len(output.target) else {}
        cells = [str(i), *(f"{u[k]:.6g}" if k in u else "" for k in keys)]
        cells += [f"{e.y:.5f}", f"{e.dx:.5f}"]
        if replay is not None:
            r = replay[i] if i < len(replay) else {}
            cells += [
                f"{r[c]:.5f}" if isinstance(r.get(c), (int, float)) else "-" for c in ("y", "dx")
            ]
        rows.append(cells + [f"{t[c]:.5f}" if c in t else "" for c in targets])
    for _name, table in output.tables.items():  # studies without an event sequence
        if not rows and table and len(table) <= 60:
            heads = list(table[0])
            rows = [
                [f"{r[h]:.4g}" if isinstance(r[h], float) else str(r[h]) for h in heads]
                for r in table
            ]
            break
    widths = [max([len(h)] + [len(r[j]) for r in rows]) for j, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=False))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=False)) for r in rows]
    if replay is not None:
        model = output.solver.get("dynamics") if isinstance(output.solver, dict) else None
        lines = [
            f"planned: the study's {kind} sequence"
            + (f" on its {model} model" if model else "")
            + "; replayed: its inputs run on the exact model",
            *lines,
            *_replay_lines(output, kind),
        ]
    solver = ", ".join(
        f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
        for k, v in output.solver.items()
        if isinstance(v, (int, float, str, bool)) and v is not None
    )
    status, reason = overall_status(output)
    return "\n".join(
        [
            f"slipoc {__version__}: solve {problem.file} (study {problem.spec().type})",
            f"model: {problem.model.build()!r}",
            "",
            *lines,
            "",
            *([f"solver: {solver}"] if solver else []),
            f"status: {status}" + (f" ({reason})" if reason else "") + f"; {wall_time:.3g} s",
        ]
    )
