"""Running a problem file: ``slipoc solve FILE`` for any file, simulation or study.

:func:`run_problem` is the one front end's runner: every problem file runs its
registered :class:`slipoc.studies.StudyType` (:func:`solve`; the ``[simulation]``
table selects a simulation type by ``model.type``, ``[study]`` names its type),
and writes through one open :class:`~slipoc.transaction.OutputTransaction` with
the writers of :mod:`slipoc.output`. :func:`overall_status` is the status a study reports (one
that succeeded on its own model but whose inputs fail, or give NaN, when
replayed on the exact model is not ``"ok"``). The command line is in
:mod:`slipoc.cli`.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .problem import Problem
from .results import STATUSES
from .transaction import OutputTransaction, Owner

#: The statuses a study's run can get beyond its own (slipoc.STATUSES has their texts).
SOLVE_STATUSES = {k: STATUSES[k] for k in ("non_finite", "replay_incomplete")}


def _small_from_env() -> bool:
    import os

    return os.environ.get("SLIPOC_SMALL", "") in ("1", "true", "yes")


def solve(
    problem: Problem,
    *,
    out_dir: Path | None = None,
    small: bool | None = None,
    progress: bool = True,
) -> tuple[Any, float]:
    """Run a validated problem's registered study (``[study]`` or ``[simulation]``).

    Returns ``(StudyOutput, wall_time_s)``; a simulation's output is a
    :class:`~slipoc.studies.simulation.Simulation`. ``small`` (default: the
    environment variable ``SLIPOC_SMALL=1``) asks the study for its reduced
    settings; ``out_dir`` is where long studies keep their checkpoints.
    """
    from .studies import StudyContext

    spec = problem.spec()
    ctx = StudyContext(
        model=problem.model.build(),
        options=spec.options,
        out_dir=out_dir,
        progress=progress,
        small=_small_from_env() if small is None else small,
        problem=problem,
    )
    t0 = time.perf_counter()
    output = spec.study_type().run(ctx)
    return output, time.perf_counter() - t0


def replayed_sequence(output: Any) -> list | None:
    """The exact-model replay of a study's inputs (``extra["replay_apex"]``), if it has one."""
    extra = output.extra if isinstance(output.extra, dict) else {}
    replay = extra.get("replay_apex")
    return list(replay) if isinstance(replay, (list, tuple)) else None


def _nonfinite(values: Any) -> bool:
    return any(
        isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v)
        for v in values
    )


def overall_status(output: Any) -> tuple[str, str]:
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


def replay_deviation(output: Any) -> dict | None:
    """Largest |replayed - planned| in height and speed, with the event index of each."""
    replay = replayed_sequence(output)
    if not replay:
        return None
    dev = {}
    for key in ("y", "dx"):
        pairs = [
            (abs(r.get(key, math.nan) - getattr(e, key)), i)
            for i, (e, r) in enumerate(zip(output.events, replay, strict=False))
        ]
        pairs = [(d if math.isfinite(d) else math.inf, i) for d, i in pairs]
        dev[key] = max(pairs, default=(math.nan, None))
    return dev


def command_of(problem: Problem) -> str:
    """The kind of run a problem file is: ``"simulate"`` for a ``[simulation]``, ``"solve"``
    for a ``[study]`` (whichever command ran it; ``slipoc simulate`` is ``slipoc solve``)."""
    return "simulate" if problem.simulation is not None else "solve"


def problem_owner(problem: Problem, command: str | None = None) -> Owner:
    """Who a problem's output folder belongs to: the kind of run on its file (or its text).

    The kind is :func:`command_of` the problem unless ``command`` says otherwise.
    """
    command = command or command_of(problem)
    if problem.file:
        return Owner.of_problem_file(command, problem.file)
    import hashlib

    digest = hashlib.sha256(problem.to_toml().encode()).hexdigest()
    return Owner(command, f"problem {digest[:16]}", digest)


def run_problem(
    problem: Problem,
    tx: OutputTransaction,
    *,
    small: bool = False,
    progress: bool = True,
    plot: bool = True,
) -> tuple[list[str], str, bool]:
    """Run any validated problem file into the open transaction ``tx`` (not committed).

    Returns ``(files written, the terminal summary, ok)``. ``small`` asks a
    study for its reduced settings (also ``SLIPOC_SMALL=1``); its checkpoints go
    to ``tx``'s hidden checkpoint folder, valid for this exact problem text,
    setting and code only, so an interrupted study resumes.
    """
    from . import output

    small = bool(small) or _small_from_env()
    out_dir = None
    if problem.spec().study_type().resumable:
        out_dir = tx.checkpoints(f"{problem_owner(problem).sha256}:small={small}")
    result, wall = solve(problem, out_dir=out_dir, small=small, progress=progress)
    written = output.write_results(tx, problem, result, wall, plot=plot)
    return written, output.summary(problem, result, wall), overall_status(result)[0] == "ok"
