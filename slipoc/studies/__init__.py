"""Studies that ``slipoc solve FILE`` runs: the registry and its contract.

A *study* is a controller run, an optimal-control problem or a paper's case study (a grid
of runs and a figure), registered as a :class:`StudyType` with the decorator :func:`study`.
The front end (problem.py, solve.py) validates the file, builds the model, calls the study's
``run`` with a :class:`StudyContext` and writes the :class:`StudyOutput` it returns in the
one results.json schema (docs/problem-files.md). Study modules register themselves on import;
:func:`load_all` imports them, so the registry stays free of import cycles and heavy imports
until a study is asked for. What every study does is here: :func:`axis` (a grid-axis
option), :func:`run_sweep` (a grid on all cores, resumable), :func:`replayed_output` (an OCP
and its replay on the exact model), :func:`trajectory_figure` and :func:`median`.
CONTRIBUTING.md ("How to add a study") gives what an options class must declare and refuse.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..options import Axis, AxisOf, Number, Schema, Text, documented, param
from ..sim.sweep_dask import SCHEDULER_ADDRESS, SCHEDULER_FORM

#: Modules that define study types (imported by :func:`load_all`).
STUDY_MODULES = (
    "slipoc.studies.simulation",
    "slipoc.studies.running",
    "slipoc.studies.walking",
    "slipoc.studies.flat",
    "slipoc.studies.periodic",
    "slipoc.studies.closed_loop",
    "slipoc.studies.viability",
    "slipoc.studies.gait",
)


@dataclass
class StudyContext:
    """What a study's ``run`` receives.

    ``model`` is the facade object built from ``[model]`` (``SLIP``, ``BSLIP`` or
    ``ActuatedSLIP``); ``options`` the validated ``[study]`` dataclass;
    ``out_dir`` the output folder (already created) for checkpoints of long
    runs, so that an interrupted study resumes (None: write nothing);
    ``progress`` whether to show a progress bar; ``small`` asks for the study's
    reduced settings (CI, notebooks); ``problem`` the validated problem file it
    comes from (None when a study is run from Python).
    """

    model: Any
    options: Any
    out_dir: Path | None = None
    progress: bool = True
    small: bool = False
    problem: Any = None

    def sweep_keywords(self, name: str) -> dict[str, Any]:
        """How the study's grid runs, as keywords of :func:`slipoc.sim.sweep.sweep` (and of
        the engines built on it): checkpoints in ``out_dir / name`` (none without
        ``out_dir``), the options' ``workers`` (:class:`Sweeping`: 0 or None is all cores)
        and the progress bar."""
        out = None if self.out_dir is None else self.out_dir / name
        workers = getattr(self.options, "workers", None) or None
        return {"out": out, "workers": workers, "progress": self.progress}


@dataclass
class StudyOutput:
    """What a study returns; the front end writes it.

    Attributes
    ----------
    status, reason : str
        ``"ok"`` or a failure (a gait status, ``"infeasible"``, ``"solver_failed"``...).
    kind : {"apex", "vlo"}
        Which event sequence ``events`` holds (running or walking).
    events : list of EventState
        The apex (or VLO) sequence in the world frame, the initial one first.
    inputs : list of dict
        Per-stride inputs applied (touchdown angle [rad], stiffnesses [N/m], ...).
    target : list of dict or None
        The target event sequence (``{"y", "dx"}`` or full states), if any.
    results : list
        Per-stride results (StrideResult / StepResult / others) for detail tables.
    solver : dict
        Solver statistics: iterations, solve times [s], solver status, ...
    tables : dict of str to list of dict
        Extra tables, written as ``<name>.csv``.
    figures : dict of str to matplotlib Figure
        Written as ``<name>.png``.
    extra : dict
        Study-specific JSON-able results (grids, summary statistics).
    stats : dict
        Counts of the run, added to results.json's ``stats``.
    run : Run or None
        A run on the exact model kept whole (a simulation's): its dense samples are
        written as trajectory.csv and its figure (:func:`slipoc.plotting.plot_run`) as
        trajectory.png, its offsets place ``results`` in the world frame.
    animation : dict
        What ``[output] animation`` animates (a study registered with ``animates``):
        the keywords of :func:`slipoc.animation.animate`, its ``run`` first (a replay
        with dense samples), with ``planned``, ``feet``, ``footholds``, ``terrain``.
        Empty: ``run`` is animated, if it has results.
    """

    status: str
    reason: str = ""
    kind: str = "apex"
    events: list = field(default_factory=list)
    inputs: list = field(default_factory=list)
    target: list | None = None
    results: list = field(default_factory=list)
    solver: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    run: Any = None
    animation: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def of_run(
        cls, run: Any, /, status: str | None = None, kind: str = "apex", **fields: Any
    ) -> StudyOutput:
        """The output of a study whose result is ``run`` on the exact model (a
        :class:`~slipoc.results.Run`, a controller's closed loop or a simulation): its
        status (unless ``status``, e.g. a controller's own), reason, events, inputs and
        results; ``fields`` are the others (``target``, ``solver``, ``run`` to keep it...)."""
        status = run.status if status is None else status
        return cls(status, run.reason, kind, run.events, run.inputs, results=run.results, **fields)


@dataclass(frozen=True)
class StudyType:
    """A registered study: ``[study] type = name`` in a problem file.

    ``table`` is the problem-file table that states it: ``"study"``, or
    ``"simulation"`` for the simulation types, which ``[simulation]`` selects by
    ``model.type``. ``resumable`` studies get a checkpoint folder (``out_dir``).
    ``animates``: the study keeps a run to animate (``StudyOutput.animation``), so
    ``[output] animation`` is allowed for it.
    """

    name: str
    models: tuple[str, ...]
    options: type[Schema]
    run: Callable[[StudyContext], StudyOutput]
    summary: str
    table: str = "study"
    resumable: bool = True
    animates: bool = False


@dataclass(frozen=True, kw_only=True)
class Sweeping(Schema):
    """What every study that runs its grid through :func:`run_sweep` declares."""

    # Not a Count: 0 is a setting (all cores, as none is), the flat studies' default.
    workers: int | None = param(
        "Worker processes (0 or none: all cores).", Number(0, 1024, integer=True), None
    )


@documented
@dataclass(frozen=True, kw_only=True)
class SweepSpec(Schema):
    """``[sweep]``: where a study's grid runs. ``scheduler`` is declared here once; the
    studies that run their grid on a Dask cluster (the viability studies) also take it as a
    ``[study]`` key, and ``slipoc solve --scheduler`` overrides both."""

    scheduler: str | None = param(
        "Dask scheduler address (tcp://host:8786): run the grid's chunks on that cluster "
        "instead of local processes (needs the dask extra).",
        Text(pattern=SCHEDULER_ADDRESS, what=SCHEDULER_FORM),
        None,
    )


def axis(kind: Any, low: float, high: float, n: int, doc: str, unit: str = "") -> Any:
    """A grid-axis option of a study: values of ``kind``, by default ``n`` from ``low`` to
    ``high`` (:class:`~slipoc.options.Axis`; the file may give its own values instead)."""
    return param(doc, AxisOf(kind), Axis(low=low, high=high, n=n), unit=unit)


def median(values: Iterable[float]) -> float | None:
    """The median of the finite values, None if there are none (a JSON-able summary)."""
    finite = [float(x) for x in values if math.isfinite(x)]
    return float(np.median(finite)) if finite else None


def run_sweep(
    ctx: StudyContext,
    row: Callable,
    cases: dict,
    constants: dict,
    *,
    name: str,
    chunk_size: int,
    unit: str = "runs",
) -> tuple[dict, list[dict], float]:
    """Run a study's grid: every case through ``row`` (:func:`slipoc.sim.sweep.sweep`).

    ``constants`` are broadcast over the ``cases`` as columns of their own (so the table
    records each run's settings); the grid runs as :meth:`StudyContext.sweep_keywords`
    says, checkpointed under ``name``, so that an interrupted study resumes. Returns the
    columns and the rows as plain Python dicts (one per case, in case order), and the
    sweep's wall-clock time [s].
    """
    from ..sim.sweep import sweep  # pyarrow on demand

    t0 = time.perf_counter()
    n = len(next(iter(cases.values())))
    cases = {**cases, **{k: np.full(n, float(v)) for k, v in constants.items()}}
    cols = sweep(row, cases, chunk_size=chunk_size, unit=unit, **ctx.sweep_keywords(name))
    rows = [
        {k: (v[i].item() if hasattr(v[i], "item") else v[i]) for k, v in cols.items()}
        for i in range(n)
    ]
    return cols, rows, time.perf_counter() - t0


def trajectory_figure(ctx: StudyContext, run: Any, what: str) -> dict[str, Any]:
    """``{"trajectory": figure}`` of a run on the exact model with dense samples (its path,
    forces and event states, :func:`slipoc.plotting.plot_run`); ``{}`` without samples."""
    if not run.results or run.results[0].trajectory is None:
        return {}
    from ..plotting import plot_run

    return {"trajectory": plot_run(run, title=f"{what}: exact model, {ctx.model!r}")}


def replayed_output(
    ctx: StudyContext,
    sol: Any,
    replay: Any,
    also: tuple[str, ...],
    extra: dict[str, Any],
    *,
    dynamics: str | None = None,
    target: list[tuple[float, float]] | None,
    walking: bool = False,
) -> StudyOutput:
    """The output of an OCP study: the solution ``sol`` (its status, planned apex or VLO
    sequence, inputs, cost and solver statistics) and the run ``replay`` of its inputs on
    the exact model, in ``extra`` as ``replay_*`` with the deviations in y, dx and the
    keys ``also``. ``dynamics`` names the OCP's model in the solver statistics (default
    ``sol.dynamics``); ``target`` holds each stride's or step's target (height [m], speed
    [m/s]), if any."""
    dynamics = sol.dynamics if dynamics is None else dynamics
    dev = [
        {k: getattr(e, k) - getattr(a, k) for k in ("y", "dx", *also)}
        for e, a in zip(replay.events, sol.apex, strict=False)
    ]
    solver = {"solver": "ipopt", "dynamics": dynamics, "N": len(sol.inputs), "cost": sol.cost}
    solver.update(iterations=sol.iterations, **sol.stats, **sol.timings)
    replayed = [{"t": e.t, "x": e.x, "y": e.y, "dx": e.dx, "dy": e.dy} for e in replay.events]
    extra = {
        "replay_status": replay.status,
        "replay_reason": replay.reason,
        "replay_apex": replayed,
        "replay_deviation": dev,
        "max_replay_deviation": max((max(abs(d["y"]), abs(d["dx"])) for d in dev), default=None),
        **extra,
    }
    what = "walking OCP" if walking else f"OCP ({dynamics})"
    return StudyOutput(
        sol.status,
        sol.reason,
        "vlo" if walking else "apex",
        sol.apex,
        sol.inputs,
        None if target is None else [{"y": y, "dx": v} for y, v in target],
        replay.results,
        solver,
        {"replay": replayed},
        trajectory_figure(ctx, replay, f"{what} inputs replayed"),
        extra,
    )


_REGISTRY: dict[str, StudyType] = {}


def register(study: StudyType) -> StudyType:
    """Add a study type (called by the study modules at import)."""
    _REGISTRY[study.name] = study
    return study


def study(
    name: str,
    models: tuple[str, ...],
    options: type[Schema],
    *,
    resumable: bool = True,
    animates: bool = False,
) -> Callable[[Callable[[StudyContext], StudyOutput]], Callable[[StudyContext], StudyOutput]]:
    """Register the decorated run function as the study type ``name`` of ``models`` with
    the options class ``options``; the first paragraph of its docstring is the summary."""

    def wrap(run: Callable[[StudyContext], StudyOutput]) -> Callable[[StudyContext], StudyOutput]:
        summary = (run.__doc__ or "").strip().split("\n\n")[0]
        summary = " ".join(summary.split()).rstrip(".")
        register(
            StudyType(name, models, options, run, summary, resumable=resumable, animates=animates)
        )
        return run

    return wrap


def load_all() -> dict[str, StudyType]:
    """Import every study module and return the registry.

    A study module that fails to import is an error, never a study silently
    missing from ``slipoc solve``.
    """
    for name in STUDY_MODULES:
        importlib.import_module(name)
    # In STUDY_MODULES order, whichever module a caller imported first: the generated docs
    # and the error messages must not depend on import order.
    # (sorted is stable: in one module, and after them the others', in registration order)
    rank = {m: i for i, m in enumerate(STUDY_MODULES)}
    ordered = sorted(_REGISTRY.values(), key=lambda st: rank.get(st.run.__module__, len(rank)))
    return {st.name: st for st in ordered}


def get(name: str) -> StudyType:
    """The study type ``name``, or an error listing the known ones."""
    studies = load_all()
    if name not in studies:
        raise InvalidParameterError(
            "study.type", name, "one of " + ", ".join(repr(n) for n in sorted(studies))
        )
    return studies[name]
