"""Running a problem file: ``slipoc solve FILE`` for any file, simulation or study.

:func:`run_problem` is the one front end's runner: every problem file runs its
registered :class:`slipoc.studies.StudyType` (:func:`solve`; the ``[simulation]``
table selects a simulation type by ``model.type``, ``[study]`` names its type),
and writes through one open :class:`~slipoc.transaction.OutputTransaction` with
the writers of :mod:`slipoc.output`, which also says the status a run reports
(:func:`slipoc.output.overall_status`). The command line is in :mod:`slipoc.cli`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from . import output
from .output import overall_status, problem_owner
from .problem import Problem
from .studies import StudyContext, StudyOutput
from .transaction import OutputTransaction


def _small_from_env() -> bool:
    return os.environ.get("SLIPOC_SMALL", "") in ("1", "true", "yes")


def solve(
    problem: Problem,
    *,
    out_dir: Path | None = None,
    small: bool | None = None,
    progress: bool = True,
) -> tuple[StudyOutput, float]:
    """Run a validated problem's registered study (``[study]`` or ``[simulation]``).

    Returns ``(StudyOutput, wall_time_s)``. ``small`` (default: the environment variable
    ``SLIPOC_SMALL=1``) asks the study for its reduced settings; ``out_dir`` is where long
    studies keep their checkpoints.
    """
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
    result = spec.study_type().run(ctx)
    return result, time.perf_counter() - t0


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
    small = bool(small) or _small_from_env()
    out_dir = None
    if problem.spec().study_type().resumable:
        out_dir = tx.checkpoints(f"{problem_owner(problem).sha256}:small={small}")
    result, wall = solve(problem, out_dir=out_dir, small=small, progress=progress)
    written = output.write_results(tx, problem, result, wall, plot=plot)
    return written, output.summary(problem, result, wall), overall_status(result)[0] == "ok"
