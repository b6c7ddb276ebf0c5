"""The runs behind Chen 2020 Figs. 4-7: the flat-QP controller against the linearised
deadbeat baseline, one closed-loop run a row.

Every run is one :func:`~slipoc.closed_loop.run_closed_loop` call: the flat controller
(:class:`~slipoc.closed_loop.FlatQP`) on its :class:`~slipoc.ActuatedSLIP`, the baseline
(:class:`~slipoc.closed_loop.LinearDeadbeat`) on the lossless SLIP it is linearised
about; the disturbance after the apex is a :class:`~slipoc.closed_loop.PushAfterDecision`,
Fig. 7's noise a :class:`~slipoc.closed_loop.MeasurementNoise` (on both speeds at every
plan). :func:`flat_closed_loop` and :func:`deadbeat_closed_loop` give the runs in the
form of :meth:`FlatController.run` and :meth:`LinearizedDeadbeat.run`, which they repeat
exactly (tests/test_closed_loop_actuated.py).

Figs. 4-5's grid runs on the region-of-attraction engine
(:func:`slipoc.viability.flat_roa.figs45`: one run of either controller from each initial
apex, the convergence and the accumulated squared apex error); :func:`noise_row` runs the
flat controller under measurement noise (Fig. 7: the apex statistics), a row of
:func:`slipoc.sim.sweep.sweep` (a dict of numbers in, a dict out), so the grid runs on all
cores; text settings travel as indices into :data:`REFERENCES` and :data:`LIMITS`.
Definitions (docs/flat-qp.md): a run *converges* if all strides complete and the last
apex is within the tolerances of the target; the accumulated error is
``sum_{i=1..n} (y_i - y*)^2 + (v_i - v*)^2`` over the apexes after the start (inf if the
run fails first, :func:`accumulated_error`). "After": the disturbance strikes just after
an apex, so the first plan is made from the undisturbed target apex while the mass flies
from the disturbed one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..actuated_slip import ActuatedSLIP
from ..control.flat import FlatController, FlatControlOptions, FlatRun
from ..control.linearized_deadbeat import DeadbeatRun, LinearizedDeadbeat
from ..errors import SolveError
from .actuated import FlatQP
from .adapters import LinearDeadbeat
from .disturbances import Disturbance, MeasurementNoise, PushAfterDecision
from .loop import ClosedLoopRun, run_closed_loop

__all__ = [
    "REFERENCES",
    "LIMITS",
    "flat_controller",
    "flat_options",
    "case_constants",
    "linearized_deadbeat",
    "flat_closed_loop",
    "deadbeat_closed_loop",
    "apex_metrics",
    "qp_fields",
    "deadbeat_status",
    "accumulated_error",
    "noise_row",
    "roa_summary",
    "noise_summary",
]

Case = Mapping[str, Any]
#: The codes of a case's ``ref`` and ``lim`` columns (FlatQPOptions' reference and limits;
#: the sweep tables record them, so append only).
REFERENCES = ("closed_form", "integrate", "fixed_step")
LIMITS = ("constraints", "penalty", "none")

# Controllers, cached per process: forked sweep workers inherit them, and a controller's
# QPs are built once for all the runs that share its leg, target and settings.
_CACHE: dict[tuple[Any, ...], Any] = {}


def flat_controller(
    params: Sequence[float],
    target: Sequence[float],
    clearance: bool,
    qp: Mapping[str, Any],
    **control: Any,
) -> FlatController:
    """The flat controller of the leg ``params = (m, k, l0, g)`` for the target apex.

    ``qp`` holds the :class:`~slipoc.ocp.flat_qp.FlatQPOptions` fields and ``control``
    the :class:`~slipoc.control.flat.FlatControlOptions` fields (``w_max`` also the
    leg's) that differ from the controller's defaults; ``clearance`` is the leg's
    ``swing_clearance``. Cached per process; the ``noise`` and its ``seed`` change per
    run without a rebuild.
    """
    per_run = {k: control.pop(k) for k in ("noise", "seed") if k in control}
    key: tuple[Any, ...] = ("flat", tuple(params), tuple(target), bool(clearance))
    key += (tuple(sorted(qp.items())), tuple(sorted(control.items())))
    if key not in _CACHE:
        m, k, l0, g = params
        w_max = control.get("w_max", FlatControlOptions.w_max)
        leg = ActuatedSLIP(m, k, l0, g, w_max=w_max, swing_clearance=bool(clearance))
        o = replace(flat_options(qp, **control), target_apex=tuple(target))
        _CACHE[key] = FlatController(leg, o)
    ctl: FlatController = _CACHE[key]
    ctl.o = replace(ctl.o, noise=float(per_run.get("noise", 0.0)), seed=int(per_run.get("seed", 0)))
    return ctl


def flat_options(qp: Mapping[str, Any], **control: Any) -> FlatControlOptions:
    """The flat controller's options: its own defaults with the
    :class:`~slipoc.ocp.flat_qp.FlatQPOptions` fields ``qp`` and the
    :class:`~slipoc.control.flat.FlatControlOptions` fields ``control`` changed."""
    base = FlatControlOptions()
    return replace(base, qp=replace(base.qp, **qp), **control)


def case_constants(
    leg: Any, target: Sequence[float], qp: Mapping[str, Any], clearance: bool
) -> dict[str, float]:
    """The constants of a study's cases (the keys :func:`noise_row` reads and the Figs. 4-5
    table records): the leg ``m, k, l0, g, w_max``, the target apex ``th, tv`` [m, m/s],
    the QP's ``degree, ref, lim`` (codes of :data:`REFERENCES`, :data:`LIMITS`) and
    ``clearance`` (0/1)."""
    return {
        "m": float(leg.m),
        "k": float(leg.k),
        "l0": float(leg.l0),
        "g": float(leg.g),
        "th": float(target[0]),
        "tv": float(target[1]),
        "degree": float(qp["degree"]),
        "ref": float(REFERENCES.index(qp["reference"])),
        "lim": float(LIMITS.index(qp["limits"])),
        "clearance": float(clearance),
        "w_max": float(leg.w_max),
    }


def linearized_deadbeat(params: Sequence[float], target: Sequence[float]) -> LinearizedDeadbeat:
    """Chen 2020's baseline for the leg ``params = (m, k, l0, g)`` and the target apex
    (cached per process like :func:`flat_controller`)."""
    key = ("deadbeat", tuple(params), tuple(target))
    if key not in _CACHE:
        m, k, l0, g = params
        _CACHE[key] = LinearizedDeadbeat(m, k, l0, (float(target[0]), float(target[1])), g)
    deadbeat: LinearizedDeadbeat = _CACHE[key]
    return deadbeat


def flat_closed_loop(
    ctl: FlatController,
    start: Sequence[float],
    n: int,
    *,
    seen: Sequence[float] | None = None,
    noise: float = 0.0,
    seed: int = 0,
    dense: bool = False,
) -> FlatRun:
    """``n`` strides of the flat controller ``ctl`` on its leg from the apex ``start =
    (height [m], speed [m/s])`` through the closed loop, as a :class:`FlatRun`.

    ``seen``: the apex the first decision is taken on (a push just after it, Chen 2020
    Fig. 4b); ``noise`` [m/s]: the uniform bound on both measured speeds at every plan,
    from ``seed`` (Fig. 7).
    """
    dist: list[Disturbance] = []
    if seen is not None:
        dist.append(PushAfterDecision(seen))
    if noise > 0.0:
        dist.append(MeasurementNoise(speed=noise, seed=seed))
    ctl.o = replace(ctl.o, noise=0.0)
    adapter = FlatQP(ctl)
    target = tuple(ctl.o.target_apex)
    cl = run_closed_loop(ctl.leg, adapter, tuple(start), target, n, disturbances=dist, dense=dense)
    if cl.plant_result is None:  # the first decision failed: no simulation ran
        raise SolveError(f"the flat controller's first decision failed: {cl.run.reason}")
    return adapter.flat_run(cl.plant_result)


def deadbeat_closed_loop(
    params: Sequence[float],
    target: Sequence[float],
    start: Sequence[float],
    n: int,
    *,
    seen: Sequence[float] | None = None,
) -> DeadbeatRun:
    """``n`` strides of Chen 2020's linearised deadbeat baseline (leg ``params = (m, k,
    l0, g)``, about the gait through ``target``) on the lossless SLIP through the closed
    loop, as a :class:`DeadbeatRun` (``seen`` as in :func:`flat_closed_loop`).

    A decision whose inputs leave the law's domain ends the run with
    ``"input_out_of_range"`` (the stride refuses them), as in
    :meth:`LinearizedDeadbeat.run`.
    """
    law = linearized_deadbeat(params, target)
    m, k, l0, g = params
    adapter = LinearDeadbeat(m, k, l0, g)
    adapter._laws[(float(target[0]), float(target[1]))] = law  # the per-process cached law
    dist = [PushAfterDecision(seen)] if seen is not None else []
    cl = run_closed_loop(law.leg, adapter, tuple(start), tuple(target), n, disturbances=dist)
    apex = [{"t": e.t, "x": e.x, "y": e.y, "dx": e.dx, "dy": 0.0} for e in cl.run.events]
    inputs = [dict(d.inputs) for d in cl.decisions]
    return DeadbeatRun(*deadbeat_status(cl), apex, inputs)


def deadbeat_status(cl: ClosedLoopRun) -> tuple[str, str]:
    """``(status, reason)`` of a closed-loop run of the linearised deadbeat law as
    :meth:`LinearizedDeadbeat.run` gives them: a decision outside the law's domain
    (``k_d <= 0`` or ``|theta| >= pi/2``, refused by the stride) is ``"input_out_of_range"``."""
    status, reason = cl.status, cl.run.reason
    last = cl.decisions[-1] if cl.decisions else None
    if status == "control_failed" and last is not None and last.status == "failed":
        status = "input_out_of_range"
        reason = f"stride {len(cl.decisions) - 1}: {last.reason}"
    return status, reason


def apex_metrics(
    apex: Sequence[Mapping[str, float]],
    target: Sequence[float],
    n: int,
    tol: Sequence[float],
) -> tuple[float, bool, int]:
    """(accumulated squared error, converged, apexes reached) of a run's apexes (the
    initial one first) against ``target`` over ``n`` strides, within ``tol`` (height,
    speed) of it at the last apex."""
    ys = np.array([a["y"] for a in apex[1:]])
    vs = np.array([a["dx"] for a in apex[1:]])
    acc = accumulated_error(ys, vs, target, n)
    done = len(ys) >= n
    conv = bool(done and abs(ys[-1] - target[0]) <= tol[0] and abs(vs[-1] - target[1]) <= tol[1])
    return acc, conv, len(ys)


def accumulated_error(
    heights: np.ndarray, speeds: np.ndarray, target: Sequence[float], n: int
) -> float:
    """Chen 2020 Fig. 5's accumulated squared apex error ``sum_{i=1..n} (y_i - y*)^2 +
    (v_i - v*)^2`` [m^2 + (m/s)^2] of the apex heights [m] and speeds [m/s] after the start;
    inf if fewer than ``n`` apexes were reached (the run failed first)."""
    if len(heights) < n:
        return math.inf
    return float(np.sum((heights - target[0]) ** 2 + (speeds - target[1]) ** 2))


def qp_fields(case: Case) -> dict[str, Any]:
    """The :class:`~slipoc.ocp.flat_qp.FlatQPOptions` fields of a case (from its codes)."""
    return {
        "degree": int(case["degree"]),
        "reference": REFERENCES[int(case["ref"])],
        "limits": LIMITS[int(case["lim"])],
    }


def _leg(case: Case) -> tuple[tuple[float, float, float, float], tuple[float, float]]:
    return (case["m"], case["k"], case["l0"], case["g"]), (case["th"], case["tv"])


def _stat(a: np.ndarray, fn: Any) -> float:
    return float(fn(a)) if a.size else math.nan


def noise_row(case: Case) -> dict[str, Any]:
    """One noisy run of Chen 2020 Fig. 7 from the target apex: case keys ``noise, seed,
    receding`` (0 TD/TO planning, 1 re-planning at ``rate``), ``n`` strides, ``settle``
    (leading strides left out of the statistics), ``exact_event`` (0/1) plus the leg,
    target and QP keys of the study's cases: ``m, k, l0, g, w_max``, ``th, tv``,
    ``degree, ref, lim`` and ``clearance`` (0/1)."""
    params, target = _leg(case)
    rec = case["receding"] > 0.5
    ctl = flat_controller(
        params,
        target,
        case["clearance"] > 0.5,
        qp_fields(case),
        mode="receding" if rec else "event",
        rate=case["rate"],
        sim_mode="zoh" if (rec or case["exact_event"] < 0.5) else "exact",
        w_max=case["w_max"],
    )
    n = int(case["n"])
    run = flat_closed_loop(ctl, target, n, noise=float(case["noise"]), seed=int(case["seed"]))
    ys = np.array([a["y"] for a in run.apex[1 + int(case["settle"]) :]])
    vs = np.array([a["dx"] for a in run.apex[1 + int(case["settle"]) :]])
    return {
        "status": run.status,
        "stable": float(run.ok and len(run.apex) > n),
        "n_apex": len(run.apex) - 1,
        "y_mean": _stat(ys, np.mean),
        "y_std": _stat(ys, np.std),
        "v_mean": _stat(vs, np.mean),
        "v_std": _stat(vs, np.std),
    }


def roa_summary(cols: Mapping[str, np.ndarray]) -> dict[str, dict[str, Any]]:
    """Per controller and disturbance side (``flat_before`` ... ``deadbeat_after``) of a
    grid of Figs. 4-5 (columns ``controller`` 0 flat / 1 deadbeat, ``after`` 0/1,
    ``converged``, ``acc_error``): the runs that converged, of how many, and the median
    accumulated error of those that did (None if none did)."""
    summary = {}
    for c, cn in ((0, "flat"), (1, "deadbeat")):
        for a, an in ((0, "before"), (1, "after")):
            sel = (cols["controller"] == c) & (cols["after"] == a)
            conv = cols["converged"][sel] > 0
            acc = cols["acc_error"][sel]
            summary[f"{cn}_{an}"] = {
                "converged": int(cols["converged"][sel].sum()),
                "cases": int(sel.sum()),
                "median_acc_error_converged": float(np.median(acc[conv])) if conv.any() else None,
            }
    return summary


def noise_summary(cols: Mapping[str, np.ndarray], levels: Iterable[float]) -> dict[str, Any]:
    """Per scheme (``td_to``, ``receding``) of a sweep of :func:`noise_row` over the noise
    ``levels``: the share of stable runs at each level, and "stable up to", the largest
    level up to which every seeded run of every level completed all strides."""
    summary = {}
    for r, rn in ((0, "td_to"), (1, "receding")):
        sel = cols["receding"] == r
        stable = {float(lv): cols["stable"][sel & np.isclose(cols["noise"], lv)] for lv in levels}
        ok_levels = []
        for lv, s in stable.items():
            if not np.all(s > 0):
                break
            ok_levels.append(lv)
        summary[rn] = {
            "stable_up_to": max(ok_levels) if ok_levels else 0.0,
            "stable_levels": ok_levels,
            "stable_fraction": {f"{lv:g}": float(np.mean(s)) for lv, s in stable.items()},
        }
    return summary
