"""Chen 2020's case studies (s.IV) as registered studies on ``[model] type = "actuated"``.

* ``flat_roa`` (Figs. 4-5): regions of attraction and the accumulated squared
  apex error over ``n_strides`` periods of the flat-QP controller (event-based)
  and the linearised deadbeat baseline, over an apex grid, for disturbances
  before and after the apex.
* ``flat_run`` (Fig. 6): both controllers from one initial apex (1.8 m, 4 m/s).
* ``flat_noise`` (Fig. 7): uniform measurement noise on both speeds,
  TD/TO planning against receding-horizon re-planning.

Grids run through :func:`slipoc.sim.sweep.sweep` (all cores, progress,
resumable in the output folder). Definitions (docs/flat-qp.md): a run
*converges* if all strides complete and the last apex is within
``tol_height`` and ``tol_speed`` of the target; the accumulated error is
``sum_{i=1..n} (y_i - y*)^2 + (v_i - v*)^2`` [m^2 + (m/s)^2 as numbers] over
the apexes after the start (inf if the run fails first). "Before": both
controllers see the disturbed apex. "After": the disturbance strikes just
after an apex, so the first plan (the flat controller's first flight plan,
the deadbeat's first inputs) is made from the undisturbed target apex while
the mass flies from the disturbed one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..control.flat import FlatControlOptions
from ..ocp.flat_qp import FlatQPOptions
from ..options import Count, Flag, Number, Schema, documented, field_of, param
from . import StudyContext, StudyOutput, StudyType, register, run_sweep

_POS = Number(0.0, low_open=True)


@dataclass(frozen=True, kw_only=True)
class _FlatStudy(Schema):
    """The settings every flat study passes on: the stance QP's and the leg's."""

    degree: int = field_of(FlatQPOptions, "degree")
    reference: str = field_of(FlatQPOptions, "reference")
    limits: str = field_of(FlatQPOptions, "limits")
    swing_clearance: bool = param(
        "The swing foot cannot pass through the ground (true, the default: "
        "touchdown is its first downward crossing with the mass descending); "
        "false follows Chen 2020's Xi (first contact assumed at T_F).",
        Flag(),
        True,
    )


@dataclass(frozen=True, kw_only=True)
class _FlatGrid(_FlatStudy):
    """A flat study that sweeps a grid of runs."""

    workers: int = param("Worker processes (0: all cores).", Number(0, 256, integer=True), 0)


@documented
@dataclass(frozen=True, kw_only=True)
class FlatRunOptions(_FlatStudy):
    """``[study] type = "flat_run"``: both controllers from one apex (Chen 2020 Fig. 6)."""

    apex_height: float = param("Initial apex height.", _POS, 1.8, unit="m")
    apex_speed: float = param("Initial apex speed.", _POS, 4.0, unit="m/s")
    target_height: float = param("Desired apex height.", _POS, 1.02, unit="m")
    target_speed: float = param("Desired apex speed.", _POS, 4.5, unit="m/s")
    n_strides: int = param("Strides (apex to apex).", Count(1000), 8)
    mode: str = field_of(FlatControlOptions, "mode")
    rate: float = field_of(FlatControlOptions, "rate")


@documented
@dataclass(frozen=True, kw_only=True)
class FlatRoAOptions(_FlatGrid):
    """``[study] type = "flat_roa"``: regions of attraction and transients (Figs. 4-5)."""

    height_min: float = param("Lowest initial apex height.", _POS, 1.01, unit="m")
    height_max: float = param(
        "Highest initial apex height.", _POS, 3.0, unit="m", above="height_min"
    )
    n_heights: int = param("Grid points in height, both ends included.", Count(1000, low=2), 21)
    speed_min: float = param("Lowest initial apex speed.", _POS, 1.8, unit="m/s")
    speed_max: float = param(
        "Highest initial apex speed.", _POS, 7.3, unit="m/s", above="speed_min"
    )
    n_speeds: int = param("Grid points in speed, both ends included.", Count(1000, low=2), 23)
    target_height: float = param("Desired apex height.", _POS, 1.02, unit="m")
    target_speed: float = param("Desired apex speed.", _POS, 4.5, unit="m/s")
    n_strides: int = param("Strides per run (the accumulated error's periods).", Count(100), 8)
    tol_height: float = param(
        "Convergence tolerance on the last apex height.", _POS, 0.01, unit="m"
    )
    tol_speed: float = param(
        "Convergence tolerance on the last apex speed.", _POS, 0.05, unit="m/s"
    )


@documented
@dataclass(frozen=True, kw_only=True)
class FlatNoiseOptions(_FlatGrid):
    """``[study] type = "flat_noise"``: measurement noise, TD/TO vs re-planning (Fig. 7)."""

    noise_min: float = param("Smallest noise bound on both speeds.", _POS, 0.1, unit="m/s")
    noise_max: float = param("Largest noise bound.", _POS, 0.8, unit="m/s", above="noise_min")
    n_levels: int = param(
        "Noise levels from noise_min to noise_max, both included.", Count(100, low=2), 8
    )
    n_seeds: int = param("Seeded runs per level and scheme.", Count(1000), 3)
    seed: int = param("Base seed of the noise generators.", Number(0, 2**31, integer=True), 0)
    n_strides: int = param("Strides per run.", Count(1000), 16)
    settle: int = param(
        "Leading strides left out of the apex statistics (fewer than "
        "n_strides, so that some are left).",
        Number(0, 1000, integer=True),
        2,
        below="n_strides",
    )
    rate: float = field_of(FlatControlOptions, "rate")
    apex_height: float = param("Initial (and desired) apex height.", _POS, 1.02, unit="m")
    apex_speed: float = param("Initial (and desired) apex speed.", _POS, 4.5, unit="m/s")
    exact_event: bool = param(
        "Run the TD/TO scheme on the exact inputs (true) or with the "
        "same 1 kHz ZOH as the receding scheme (false).",
        Flag(),
        False,
    )


# -- controllers, cached per process (forked sweep workers inherit them) ------------
_CACHE: dict = {}
# The codes of the sweep cases' "ref" and "lim" columns (the tables record them).
_REF = ("closed_form", "integrate", "fixed_step")  # codes: append only
_LIM = ("constraints", "penalty", "none")


def _flat(params, target, clearance, qp, **control):
    """The flat controller of the leg ``params = (m, k, l0, g)`` for the target apex.

    ``qp`` holds the :class:`~slipoc.ocp.flat_qp.FlatQPOptions` fields and ``control``
    the :class:`~slipoc.control.flat.FlatControlOptions` fields (``w_max`` also the
    leg's) that differ from the controller's defaults. Cached per process (forked sweep
    workers inherit it); the noise and its seed change per run without a rebuild.
    """
    from ..actuated_slip import ActuatedSLIP
    from ..control.flat import FlatController

    per_run = {k: control.pop(k) for k in ("noise", "seed") if k in control}
    key = ("flat", tuple(params), tuple(target), bool(clearance))
    key += (tuple(sorted(qp.items())), tuple(sorted(control.items())))
    if key not in _CACHE:
        m, k, l0, g = params
        w_max = control.get("w_max", FlatControlOptions.w_max)
        leg = ActuatedSLIP(m, k, l0, g, w_max=w_max, swing_clearance=bool(clearance))
        base = FlatControlOptions()  # the controller's own QP defaults, with these changes
        o = replace(base, qp=replace(base.qp, **qp), target_apex=tuple(target), **control)
        _CACHE[key] = FlatController(leg, o)
    ctl = _CACHE[key]
    ctl.o = replace(ctl.o, noise=float(per_run.get("noise", 0.0)), seed=int(per_run.get("seed", 0)))
    return ctl


def _qp(source) -> dict:
    """The QP fields of a study (its options) or of a sweep case (their codes)."""
    if isinstance(source, _FlatStudy):
        return source.shared(FlatQPOptions)
    return {
        "degree": int(source["degree"]),
        "reference": _REF[int(source["ref"])],
        "limits": _LIM[int(source["lim"])],
    }


def _deadbeat(params, target):
    from ..control.linearized_deadbeat import LinearizedDeadbeat

    key = ("deadbeat", tuple(params), tuple(target))
    if key not in _CACHE:
        m, k, l0, g = params
        _CACHE[key] = LinearizedDeadbeat(m, k, l0, tuple(target), g)
    return _CACHE[key]


def _metrics(apex, target, n, tol):
    ys = np.array([a["y"] for a in apex[1:]])
    vs = np.array([a["dx"] for a in apex[1:]])
    done = len(ys) >= n
    acc = float(np.sum((ys - target[0]) ** 2 + (vs - target[1]) ** 2)) if done else math.inf
    conv = bool(done and abs(ys[-1] - target[0]) <= tol[0] and abs(vs[-1] - target[1]) <= tol[1])
    return acc, conv, len(ys)


def roa_row(case) -> dict:
    """One run of the RoA grid: case keys ``h, v, controller (0 flat, 1 deadbeat),
    after (0/1), n, m, k, l0, g, w_max, th, tv, degree, ref, lim, clearance, tol_h, tol_v``."""
    from ..actuated_slip import FlightState

    params = (case["m"], case["k"], case["l0"], case["g"])
    target = (case["th"], case["tv"])
    n, after = int(case["n"]), case["after"] > 0.5
    if case["controller"] < 0.5:
        ctl = _flat(params, target, case["clearance"] > 0.5, _qp(case), w_max=case["w_max"])
        plan = FlightState.apex(*target) if after else None
        run = ctl.run(FlightState.apex(case["h"], case["v"]), n, planning_state=plan)
        status, apex = run.status, run.apex
        extra = {
            "qp_median_s": run.solver["stance_replan_time_median"] or math.nan,
            "stance_failed": run.solver["stance_failed"],
        }
    else:
        run = _deadbeat(params, target).run(
            (case["h"], case["v"]), n, planning_apex=target if after else None
        )
        status, apex = run.status, run.apex
        extra = {"qp_median_s": math.nan, "stance_failed": 0}
    acc, conv, k = _metrics(apex, target, n, (case["tol_h"], case["tol_v"]))
    return {
        "status": status,
        "acc_error": acc,
        "converged": float(conv),
        "n_apex": k,
        "last_y": apex[-1]["y"],
        "last_v": apex[-1]["dx"],
        **extra,
    }


def noise_row(case) -> dict:
    """One noisy run: case keys ``noise, seed, receding (0/1), n, settle, rate, exact_event``
    plus the model and QP keys of :func:`roa_row`."""
    from ..actuated_slip import FlightState

    params = (case["m"], case["k"], case["l0"], case["g"])
    target = (case["th"], case["tv"])
    rec = case["receding"] > 0.5
    ctl = _flat(
        params,
        target,
        case["clearance"] > 0.5,
        _qp(case),
        mode="receding" if rec else "event",
        rate=case["rate"],
        noise=case["noise"],
        seed=int(case["seed"]),
        sim_mode="zoh" if (rec or case["exact_event"] < 0.5) else "exact",
        w_max=case["w_max"],
    )
    n = int(case["n"])
    run = ctl.run(FlightState.apex(*target), n)
    ys = np.array([a["y"] for a in run.apex[1 + int(case["settle"]) :]])
    vs = np.array([a["dx"] for a in run.apex[1 + int(case["settle"]) :]])
    stable = run.ok and len(run.apex) > n

    def f(a, fn):
        return float(fn(a)) if a.size else math.nan

    return {
        "status": run.status,
        "stable": float(stable),
        "n_apex": len(run.apex) - 1,
        "y_mean": f(ys, np.mean),
        "y_std": f(ys, np.std),
        "v_mean": f(vs, np.mean),
        "v_std": f(vs, np.std),
    }


def _base_case(model, o):
    return {
        "m": model.m,
        "k": model.k,
        "l0": model.l0,
        "g": model.g,
        "th": o.target_height if hasattr(o, "target_height") else o.apex_height,
        "tv": o.target_speed if hasattr(o, "target_speed") else o.apex_speed,
        "degree": o.degree,
        "ref": _REF.index(o.reference),
        "lim": _LIM.index(o.limits),
        "clearance": float(o.swing_clearance),
        "w_max": model.w_max,
    }


def _events(apex):
    from ..results import EventState

    return [EventState(a["t"], a["x"], a["y"], a["dx"], a["dy"]) for a in apex]


# -- figures ----------------------------------------------------------------------------
def _fig(*shape, size=(9, 3.6)):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt.subplots(*shape, figsize=size, constrained_layout=True)


def _map(ax, cols, sel, hs, vs, key, target, title, log=False):
    z = cols[key][sel].reshape(len(hs), len(vs)).astype(float)
    if log:
        z = np.log10(np.where(np.isfinite(z) & (z > 0), z, np.nan))
    im = ax.pcolormesh(vs, hs, z, shading="nearest", cmap="viridis")
    ax.plot(target[1], target[0], "ko", mfc="none", ms=8)
    ax.plot(4.0, 1.8, "kD", mfc="none", ms=7)
    ax.set(xlabel="apex speed [m/s]", ylabel="apex height [m]", title=title)
    return im


def fig4(cols, hs, vs, target):
    """Regions of attraction, disturbance before / after the apex (Chen 2020 Fig. 4)."""
    fig, axs = _fig(1, 2)
    for ax, a, name in zip(axs, (0, 1), ("before", "after"), strict=False):
        for c, color in ((0, "tab:blue"), (1, "tab:green")):
            sel = (cols["controller"] == c) & (cols["after"] == a)
            z = cols["converged"][sel].reshape(len(hs), len(vs))
            ax.contourf(vs, hs, z, levels=[0.5, 1.5], colors=[color], alpha=0.45)
            ax.contour(vs, hs, z, levels=[0.5], colors=["red" if c == 0 else "black"])
        ax.plot(target[1], target[0], "ko", mfc="none", ms=8)
        ax.plot(4.0, 1.8, "kD", mfc="none", ms=7)
        ax.set(
            xlabel="apex speed [m/s]",
            ylabel="apex height [m]",
            title=f"RoA, disturbance {name} apex\nblue: flat QP, green: deadbeat",
        )
    return fig


def fig5(cols, hs, vs, target):
    """log10 accumulated squared apex error over the periods (Chen 2020 Fig. 5)."""
    fig, axs = _fig(1, 3, size=(13, 3.6))
    for ax, (c, a, name) in zip(
        axs,
        ((0, 0, "flat QP"), (1, 0, "deadbeat, before"), (1, 1, "deadbeat, after")),
        strict=False,
    ):
        sel = (cols["controller"] == c) & (cols["after"] == a)
        im = _map(
            ax, cols, sel, hs, vs, "acc_error", target, f"log10 accumulated error: {name}", log=True
        )
        fig.colorbar(im, ax=ax)
    return fig


def fig6(traj, flat_apex, db, model, target):
    """CoM path and forward speed of both controllers (Chen 2020 Fig. 6)."""
    fig, axs = _fig(1, 2)
    if traj is not None:
        axs[0].plot(traj["x"], traj["y"], "b-", label="flat QP (CoM)")
        axs[1].plot(traj["t"], traj["dx"], "b-", label="flat QP")
    axs[0].plot([a["x"] for a in flat_apex], [a["y"] for a in flat_apex], "bo", ms=4)
    axs[0].plot(
        [a["x"] for a in db.apex],
        [a["y"] for a in db.apex],
        "gs-",
        ms=4,
        label=f"deadbeat apexes ({db.status})",
    )
    axs[1].plot(
        [a["t"] for a in db.apex],
        [a["dx"] for a in db.apex],
        "gs-",
        ms=4,
        label="deadbeat (apex speeds)",
    )
    axs[0].axhline(target[0], color="k", lw=0.5)
    axs[1].axhline(target[1], color="k", lw=0.5)
    axs[0].set(xlabel="x [m]", ylabel="y [m]", title="CoM trajectory")
    axs[1].set(xlabel="t [s]", ylabel="forward speed [m/s]", title="horizontal speed")
    for ax in axs:
        ax.legend(fontsize=7)
    return fig


def _finite_mean(a):
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else math.nan


def fig7(cols, levels, target):
    """Mean and standard deviation of the apex under noise (Chen 2020 Fig. 7)."""
    fig, axs = _fig(1, 2)
    for r, name, color in ((0, "TD/TO planning", "tab:orange"), (1, "re-planning", "tab:blue")):
        for ax, key, tv in ((axs[0], "y", target[0]), (axs[1], "v", target[1])):
            m, s = [], []
            for lv in levels:
                sel = (cols["receding"] == r) & np.isclose(cols["noise"], lv)
                m.append(_finite_mean(cols[f"{key}_mean"][sel]))
                s.append(_finite_mean(cols[f"{key}_std"][sel]))
            ax.errorbar(
                levels + (0.01 if r else 0), m, yerr=s, fmt="o-", color=color, capsize=3, label=name
            )
            ax.axhline(tv, color="k", lw=0.5)
    axs[0].set(xlabel="noise bound [m/s]", ylabel="apex height [m]")
    axs[1].set(xlabel="noise bound [m/s]", ylabel="apex speed [m/s]")
    axs[0].legend(fontsize=7)
    return fig


# -- studies ---------------------------------------------------------------------------
def run_flat_run(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Fig. 6: CoM paths and speeds of both controllers from one apex."""
    from ..actuated_slip import FlightState

    o, model = ctx.options, ctx.model
    n = min(o.n_strides, 4) if ctx.small else o.n_strides
    target = (o.target_height, o.target_speed)
    ctl = _flat(
        model.params,
        target,
        o.swing_clearance,
        _qp(o),
        mode=o.mode,
        rate=o.rate,
        w_max=model.w_max,
    )
    run = ctl.run(FlightState.apex(o.apex_height, o.apex_speed), n, dense=True)
    db = _deadbeat(model.params, target).run((o.apex_height, o.apex_speed), n)
    plans = [r for r in run.plans]
    inputs = [
        {"touchdown_angle": r["touchdown_angle"], "swing_speed": r["w"], "flight_time": r["T_F"]}
        for r in plans
        if r["phase"] == "flight"
    ]
    st = [r for r in plans if r["phase"] == "stance"]
    for i, r in enumerate(st[: len(inputs)]):
        inputs[i]["stance_time"] = r["T"]
    traj = run.result.trajectory
    status = run.status
    return StudyOutput(
        status,
        run.reason,
        "apex",
        _events(run.apex),
        inputs,
        [{"y": target[0], "dx": target[1]}],
        [],
        run.solver,
        tables={"flat_plans": plans, "deadbeat_apex": db.apex, "deadbeat_inputs": db.inputs},
        figures={"fig6": fig6(traj, run.apex, db, model, target)},
        extra={
            "deadbeat_status": db.status,
            "deadbeat_reason": db.reason,
            "flat_apex": run.apex,
            "deadbeat_apex": db.apex,
        },
    )


def run_flat_roa(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Figs. 4-5 over a grid of initial apexes."""
    from ..sim.sweep import grid

    o, model = ctx.options, ctx.model
    nh, nv, n = (4, 4, min(o.n_strides, 4)) if ctx.small else (o.n_heights, o.n_speeds, o.n_strides)
    hs = np.linspace(o.height_min, o.height_max, nh)
    vs = np.linspace(o.speed_min, o.speed_max, nv)
    cases = grid(controller=[0, 1], after=[0, 1], h=hs, v=vs)
    base = _base_case(model, o)
    base.update(n=n, tol_h=o.tol_height, tol_v=o.tol_speed)
    cols, rows = run_sweep(
        ctx, roa_row, cases, base, name="sweep_roa", chunk_size=16, workers=o.workers or None
    )
    summary = {}
    for c, cn in ((0, "flat"), (1, "deadbeat")):
        for a, an in ((0, "before"), (1, "after")):
            sel = (cols["controller"] == c) & (cols["after"] == a)
            acc = cols["acc_error"][sel]
            summary[f"{cn}_{an}"] = {
                "converged": int(cols["converged"][sel].sum()),
                "cases": int(sel.sum()),
                "median_acc_error_converged": float(np.median(acc[cols["converged"][sel] > 0]))
                if cols["converged"][sel].any()
                else None,
            }
    target = (o.target_height, o.target_speed)
    flat_demo = _flat(model.params, target, o.swing_clearance, _qp(o), w_max=model.w_max)
    from ..actuated_slip import FlightState

    demo = flat_demo.run(FlightState.apex(1.8, 4.0), n)
    return StudyOutput(
        "ok",
        "",
        "apex",
        _events(demo.apex),
        [],
        [{"y": target[0], "dx": target[1]}],
        [],
        {**demo.solver, "grid_runs": len(rows)},
        tables={"roa_grid": rows},
        figures={"fig4": fig4(cols, hs, vs, target), "fig5": fig5(cols, hs, vs, target)},
        extra={
            "summary": summary,
            "heights": hs.tolist(),
            "speeds": vs.tolist(),
            "n_strides": n,
            "demo_initial_apex": [1.8, 4.0],
        },
    )


def run_flat_noise(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Fig. 7: apex statistics under measurement noise, TD/TO vs re-planning."""
    from ..sim.sweep import grid

    o, model = ctx.options, ctx.model
    if ctx.small:
        levels, seeds, n = np.array([o.noise_min, o.noise_max]), 1, min(o.n_strides, 4)
    else:
        levels, seeds, n = np.linspace(o.noise_min, o.noise_max, o.n_levels), o.n_seeds, o.n_strides
    cases = grid(receding=[0, 1], noise=levels, seed=o.seed + np.arange(seeds))
    base = _base_case(model, o)
    base.update(n=n, settle=min(o.settle, n - 1), rate=o.rate, exact_event=float(o.exact_event))
    cols, rows = run_sweep(
        ctx, noise_row, cases, base, name="sweep_noise", chunk_size=2, workers=o.workers or None
    )
    summary = {}
    for r, rn in ((0, "td_to"), (1, "receding")):
        sel = cols["receding"] == r
        # "stable up to": the largest level up to which every seeded run of every level
        # completed all strides.
        ok_levels = []
        for lv in levels:
            if not np.all(cols["stable"][sel & np.isclose(cols["noise"], lv)] > 0):
                break
            ok_levels.append(float(lv))
        frac = {
            f"{lv:g}": float(np.mean(cols["stable"][sel & np.isclose(cols["noise"], lv)]))
            for lv in levels
        }
        summary[rn] = {
            "stable_up_to": max(ok_levels) if ok_levels else 0.0,
            "stable_levels": ok_levels,
            "stable_fraction": frac,
        }
    target = (o.apex_height, o.apex_speed)
    return StudyOutput(
        "ok",
        "",
        "apex",
        _events([{"t": 0.0, "x": 0.0, "y": target[0], "dx": target[1], "dy": 0.0}]),
        [],
        [{"y": target[0], "dx": target[1]}],
        [],
        {"runs": len(rows)},
        tables={"noise_runs": rows},
        figures={"fig7": fig7(cols, levels, target)},
        extra={"summary": summary, "levels": levels.tolist(), "n_strides": n, "seeds": seeds},
    )


for _name, _opts, _fn, _summary in (
    (
        "flat_run",
        FlatRunOptions,
        run_flat_run,
        "Chen 2020 Fig. 6: flat-QP control vs linearised deadbeat from one apex",
    ),
    (
        "flat_roa",
        FlatRoAOptions,
        run_flat_roa,
        "Chen 2020 Figs. 4-5: regions of attraction and accumulated apex error",
    ),
    (
        "flat_noise",
        FlatNoiseOptions,
        run_flat_noise,
        "Chen 2020 Fig. 7: measurement noise, TD/TO planning vs 20 Hz re-planning",
    ),
):
    register(StudyType(_name, ("actuated",), _opts, _fn, _summary))
