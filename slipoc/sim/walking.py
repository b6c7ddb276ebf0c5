"""Exact VLO-to-VLO walking step of the bipedal SLIP (Shahbazi 2017 s.4, Fig. 3).

VLO -> single stance on the hind leg (SS1) -> touchdown (56) -> double stance
(DS) -> hind-leg liftoff (57) -> single stance on the fore leg (SS2) -> next
VLO. Each phase is integrated by :mod:`slipoc.sim.engine` until its first
event; the midpoint crossing and the virtual bottom (where Shahbazi 2017 (63)
updates the stiffness) are recorded on the way through DS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..codegen import FastCall
from ..errors import InvalidParameterError
from ..models import walking as W
from ..results import EventState, StepResult, Trajectory, _finite_event_problems, checked
from ..validation import check_positive
from .engine import DenseSampler, DenseSamplingError, Stepper, Tolerances

#: ``"c"``: :func:`step` (any stiffness update: a callable is called back from the C; any
#: grounds), without dense output or recorded phases, runs whole in the C step
#: (:mod:`slipoc.sim.cstride_walking`, identical results) while the stepper's backend is
#: ``"c"``; ``"python"``: the chain below over the stepper's phases (the C phase driver
#: or the Python loop), e.g. to measure one against the other.
STEP_BACKEND = "c"


@cache
def _kit(uneven: bool = False):
    """The stepper and wrappers of Shahbazi 2017 (1): level ground, or (``uneven``) the
    fore foot on its own ground (:func:`slipoc.models.walking.functions_feet`)."""
    f = W.functions_feet() if uneven else W.functions()
    return {
        "stepper": Stepper(f["rhs"], f["events"], "bslip_feet" if uneven else "bslip"),
        "record": FastCall(f["record"]),
        "rates": FastCall(f["event_rates"]),
        "hh": 0.0,  # the hind foot's ground [m]: the step's frame is the hind foot's
    }


def _grounded(hind: float, fore: float) -> dict:
    """The kit of a step whose hind foot stands at ``hind`` and fore foot lands at ``fore``
    [m] (world heights): level ground (``hind == fore``) keeps Shahbazi 2017 (1) as is."""
    kit = _kit(fore != hind)
    return kit if hind == 0.0 else {**kit, "hh": hind}


_SS1 = [(W.EV_TD, -1), (W.EV_FH, -1), (W.EV_HEIGHT, -1), (W.EV_COLLAPSE_H, -1), (W.EV_DX, -1)]
_SS1_FAIL = {
    1: ("airborne", "the stance leg unloaded before touchdown"),
    2: ("fell", "the mass reached the ground before touchdown"),
    3: ("leg_collapsed", "the stance leg collapsed before touchdown"),
    4: ("backward", "the mass moved backward before touchdown"),
}
_DS = [
    (W.EV_FH, -1),
    (W.EV_FF, -1),
    (W.EV_OVER_FORE, +1),
    (W.EV_HEIGHT, -1),
    (W.EV_COLLAPSE_H, -1),
    (W.EV_COLLAPSE_F, -1),
    (W.EV_DX, -1),
]
_DS_FAIL = {
    1: ("fore_liftoff", "the fore leg unloaded before the hind leg"),
    2: ("no_vlo", "the mass passed over the fore foot while still in double stance"),
    3: ("fell", "the mass reached the ground in double stance"),
    4: ("leg_collapsed", "the hind leg collapsed in double stance"),
    5: ("leg_collapsed", "the fore leg collapsed in double stance"),
    6: ("backward", "the mass moved backward in double stance"),
}
_DS_MARKS = [(W.EV_MID, +1), (W.EV_VBOTTOM, +1)]
#: The reasons of a phase that reached its time limit (status no_touchdown, no_liftoff,
#: no_vlo): SS1, DS, SS2.
_TIMEOUTS = (
    ("no_touchdown", "the swing leg did not reach the ground in time"),
    ("no_liftoff", "double stance did not end within the phase time limit"),
    ("no_vlo", "the next VLO was not reached in time"),
)
_SS2 = [
    (W.EV_OVER_FORE, +1),
    (W.EV_FF, -1),
    (W.EV_HEIGHT, -1),
    (W.EV_COLLAPSE_F, -1),
    (W.EV_DX, -1),
]
_SS2_FAIL = {
    1: ("airborne", "the fore leg unloaded before the next VLO"),
    2: ("fell", "the mass reached the ground before the next VLO"),
    3: ("leg_collapsed", "the fore leg collapsed before the next VLO"),
    4: ("backward", "the mass moved backward before the next VLO"),
}


def _event(kit, t, s, p) -> EventState:
    """The event record at ``s`` (the hind foot's frame), in the world frame: ``y`` and
    the potential energy from the world's ``y = 0``, the hind foot at ``kit["hh"]``."""
    rec = kit["record"](s, p)[0]
    hh = kit["hh"]
    extra = {"E": float(rec[0] + p[0] * p[4] * hh) if hh else float(rec[0])}
    names = W.RECORD
    if p[W.I_CH]:
        for n in ("l_h", "ldot_h", "theta_h", "F_h"):
            extra[n] = float(rec[names.index(n)])
    if p[W.I_CF]:
        for n in ("l_f", "ldot_f", "theta_f", "F_f"):
            extra[n] = float(rec[names.index(n)])
    if p[W.I_CH] and p[W.I_CF]:
        for n in ("r_mid", "rdot_mid", "theta_mid"):
            extra[n] = float(rec[names.index(n)])
    extra["grf_x"], extra["grf_y"] = float(rec[9]), float(rec[10])
    y = float(s[1]) + hh if hh else float(s[1])
    return EventState(float(t), float(s[0]), y, float(s[2]), float(s[3]), extra)


@dataclass
class _Phases:
    """Integrated phases (outcome, parameter vector, label) for dense output, or with
    ``keep_steps`` for the sensitivities (:mod:`slipoc.sim.walking_jacobian`)."""

    items: list
    keep_steps: bool = False

    def add(self, outcome, p, label):
        self.items.append((outcome, p.copy(), label))


#: Leg length slack at touchdown (re-exported for BSLIP.double_stance).
LENGTH_SLACK = W.LENGTH_SLACK


def _lost_at_start(kit, s, p, checks, phase, res: StepResult, t) -> bool:
    """Fail ``res`` if a watched + to - condition already holds at a phase start
    (:func:`slipoc.models.walking.start_failure`); True when it was failed."""
    failure = W.start_failure(s, p, checks, kit["rates"])
    if failure is None:
        return False
    res.status, res.reason = failure
    res.failure_phase, res.failure_state = phase, _event(kit, t, s, p)
    return True


def checked_double_stance(result: StepResult, l0: float) -> StepResult:
    """:func:`slipoc.results.checked` for the touchdown-to-liftoff map (no VLOs).

    The invariants of an ``ok`` double stance (docs/conventions.md): every event
    finite, touchdown before liftoff (``t_lo > 0``), ``dx >= 0`` at touchdown (the
    given state) and ``dx > 0`` at every later event, both legs no longer than
    ``l0`` at touchdown, the feet in order, finite energies. A broken one makes
    the status ``invalid_result``.
    """
    if not result.ok:
        return result
    ev = result.events()
    if result.liftoff is None or result.touchdown is None:
        bad = ["missing touchdown or liftoff"]
    else:
        # The midpoint and the virtual bottom come in either order, both in [t_td, t_lo].
        t_td, t_lo = result.touchdown.t, result.liftoff.t
        bad = _finite_event_problems(ev) + [
            f"{n} at t = {e.t!r} s, outside the double stance [{t_td!r}, {t_lo!r}] s"
            for n, e in ev.items()
            if n != "touchdown" and not t_td <= e.t <= t_lo
        ]
        if not t_lo > t_td:
            bad.append(f"liftoff at t = {t_lo!r} s, not after touchdown")
    bad += [
        f"dx = {e.dx:.6g} m/s at {n}"
        for n, e in ev.items()
        if not (e.dx >= 0.0 if n == "touchdown" else e.dx > 0.0)
    ]
    td = result.touchdown
    for foot, name in ((result.x_hind, "l_h"), (result.x_fore, "l_f")):
        if td is None:  # (reported above: no AttributeError)
            break
        length = math.hypot(td.x - foot, td.y)
        if not length <= l0 * (1.0 + LENGTH_SLACK):
            bad.append(f"{name} = {length:.9g} m > l0 = {l0:g} m at touchdown")
    if not result.x_hind < result.x_fore:
        bad.append(f"feet out of order: x_hind = {result.x_hind!r}, x_fore = {result.x_fore!r}")
    bad += [f"energy {k} = {v!r}" for k, v in result.energy.items() if not math.isfinite(v)]
    if bad:
        result.status, result.reason = "invalid_result", "; ".join(bad)
        result.failure_state = None
    return result


def time_scale(m, k, l0, g) -> float | None:
    """The walker's fastest rate omega [1/s] that sets step sizes and time limits.

    ``max(sqrt(2 k / m), sqrt(g / l0))``: the double-stance spring (Shahbazi 2017
    (8), both legs) and the pendulum of the stance leg. None when a parameter
    combination puts the derived step sizes (``0.02 / omega``) or phase time
    limit (``20 pi / omega``) outside the float range, e.g. ``k = 5e-324``
    with ``g / l0`` underflowing too.
    """
    # Python floats: a product or quotient out of range is inf or 0, never an exception.
    omega = max(math.sqrt(2.0 * k / m), math.sqrt(g / l0))
    ok = math.isfinite(omega) and omega > 0.0
    return omega if ok and math.isfinite(20.0 * math.pi / omega) and 0.02 / omega > 0.0 else None


def no_time_scale_reason(m: float, k: float, l0: float, g: float) -> str:
    """The reason of a step whose :func:`time_scale` is None (status integration_failed)."""
    return (
        "step size out of the float range: the walker's rates sqrt(2 k / m) = "
        f"{math.sqrt(2.0 * k / m):g} 1/s and sqrt(g / l0) = {math.sqrt(g / l0):g} 1/s "
        "give no finite positive step size and time limit"
    )


def below_ground_reason(
    y_td: float, y0: float, hf: float, vlo_height: float, l0: float, touchdown_angle: float
) -> str:
    """The reason of a step whose swing tip starts below the fore foot's ground: ``y_td``
    the touchdown height and ``y0`` the VLO height above the hind foot [m]."""
    return (
        f"the swing leg's tip starts {y_td - y0:.6g} m below the fore foot's ground "
        f"(ground_height = {hf:g} m > vlo_height - l0 cos(theta) = "
        f"{vlo_height - l0 * math.cos(touchdown_angle):g} m)"
    )


def bad_update_reason(value: object) -> str:
    """The reason of a step whose stiffness update (a callable's answer) is no stiffness."""
    return f"stiffness update returned {value!r} (a finite stiffness > 0 N/m)"


def _no_time_scale(res: StepResult, m, k, l0, g) -> StepResult:
    res.status = "integration_failed"
    res.reason = no_time_scale_reason(m, k, l0, g)
    return res


def _liftoff_energies(res: StepResult, p, l0) -> None:
    """``E_lo`` (hind spring included), the hind spring's energy and ``E_lo_after``."""
    lo = res.liftoff
    assert lo is not None  # (the callers pass a result with a liftoff)
    spring_h = 0.5 * p[W.I_K] * W.square(l0 - lo.l_h)
    res.energy.update(E_lo=lo.E, E_spring_hind_lo=spring_h, E_lo_after=lo.E - spring_h)


def _integrate(kit, s, p, t0, t_max, spec, omega, tol, dense, keep_steps=False):
    return kit["stepper"].integrate(
        s,
        p,
        t0,
        t_max,
        spec,
        h0=0.02 / omega,
        h_max=0.5 / omega,
        rtol=tol.rtol,
        atol=tol.atol,
        record=dense,
        keep_steps=keep_steps,
    )


def double_stance(
    kit, res: StepResult, s, t, p, *, stiffness_update, omega, t_max, tol, dense, phases: _Phases
):
    """Integrate DS from touchdown; fills ``res`` and returns the liftoff state or None.

    ``stiffness_update`` is None, a stiffness [N/m], or a callable receiving the
    virtual-bottom :class:`EventState` and returning the stiffness to use from
    there on (Shahbazi 2017 (63)).
    """
    if _lost_at_start(kit, s, p, W.DS_START, "double_stance", res, t):
        return None
    marks = list(_DS_MARKS)
    t_end = t + t_max
    while True:
        spec = _DS + marks
        out = _integrate(kit, s, p, t, t_end, spec, omega, tol, dense, phases.keep_steps)
        phases.add(out, p, "double_stance")
        if out.event is None:
            res.status, res.reason = (
                ("integration_failed", out.failure) if out.failed else _TIMEOUTS[1]
            )
            res.failure_phase, res.failure_state = "double_stance", _event(kit, out.t, out.x, p)
            return None
        comp = spec[out.event][0]
        # Marks that crossed at the same instant as the event (a symmetric step's
        # midpoint and virtual bottom coincide) are recorded at that state too.
        hit = [c for c in (comp, *(spec[k][0] for k in out.ties)) if c in (W.EV_MID, W.EV_VBOTTOM)]
        if hit:
            ev = _event(kit, out.t, out.x, p)
            marks = [mk for mk in marks if mk[0] not in hit]
            if W.EV_MID in hit:
                res.midpoint = ev
            if W.EV_VBOTTOM in hit:
                res.virtual_bottom = ev
                if stiffness_update is not None:
                    k_new = stiffness_update(ev) if callable(stiffness_update) else stiffness_update
                    try:  # a callable's answer is user data: any value, any type
                        k_new = check_positive("stiffness update", k_new)
                    except InvalidParameterError:
                        res.status = "no_liftoff"
                        res.reason = bad_update_reason(k_new)
                        res.failure_phase, res.failure_state = "double_stance", ev
                        return None
                    p[W.I_K] = k_new
                    omega = max(omega, math.sqrt(k_new / p[0]))
        if comp in (W.EV_MID, W.EV_VBOTTOM):
            s, t = out.x, out.t
            continue
        if out.event == 0:
            res.liftoff = _event(kit, out.t, out.x, p)
            return out
        res.status, res.reason = _DS_FAIL[out.event]
        res.failure_phase, res.failure_state = "double_stance", _event(kit, out.t, out.x, p)
        return None


def step(
    m,
    k,
    l0,
    b,
    g,
    vlo_height,
    vlo_speed,
    touchdown_angle,
    *,
    vlo_vertical_speed=0.0,
    stiffness_update=None,
    collapse_length=None,
    max_phase_time=None,
    tolerances=Tolerances(),
    dense=False,
    phases=None,
    ground_heights=(0.0, 0.0),
    backend: str | None = None,
) -> StepResult:
    """One exact walking step from a VLO at ``t = 0, x = 0`` (inputs validated).

    See :meth:`slipoc.BSLIP.step` for the arguments; ``ground_heights = (hind, fore)``
    [m] are the world heights of the hind (stance) foot's ground and of the ground the
    fore foot lands on, ``vlo_height`` the world height of the mass. The step is
    integrated in the hind foot's frame (the hind foot at ``(0, 0)``), on
    :func:`slipoc.models.walking.rhs_feet` when the two differ; the events are
    reported in the world frame. The result has passed :func:`slipoc.results.checked`.
    ``phases``, when given (a list), receives the integrated phases ``(outcome, phase
    vector, label)`` with their accepted steps recorded, for the sensitivities
    (:mod:`slipoc.sim.walking_jacobian`). ``backend``: see :data:`STEP_BACKEND` (None:
    that default); ``"python"`` always runs the chain below.
    """
    hh, hf = ground_heights
    kit = _grounded(hh, hf)
    use_c = (backend or STEP_BACKEND) == "c" and kit["stepper"].backend == "c"
    if use_c and not dense and phases is None:
        from .cstride_walking_result import step_result

        done = step_result(
            W.WalkingParams(m, k, l0, b, g, collapse_length),
            (touchdown_angle, stiffness_update),
            (vlo_height, vlo_speed, vlo_vertical_speed),
            max_phase_time=max_phase_time,
            tolerances=tolerances,
            ground_heights=(hh, hf),
        )
        if done is not None:
            return done
    uneven = hf != hh
    model = W.WalkingParams(m, k, l0, b, g, collapse_length)
    omega = time_scale(m, k, l0, g)
    t_max = max_phase_time or (20.0 * math.pi / omega + 5.0 if omega else math.inf)
    y_td = l0 * math.cos(touchdown_angle)
    y0 = vlo_height - hh if hh else vlo_height  # above the hind foot
    if uneven:  # the swing leg's tip reaches the fore foot's ground dh above the hind foot's
        y_td += hf - hh
    # Single stance on the hind foot at x = 0, the swing leg to touch down at y_td.
    p = W.phase_vector(model, W.ContactInputs(touchdown_height=y_td))
    if uneven:
        p = np.append(p, hf - hh)
    s = np.array([0.0, y0, vlo_speed, vlo_vertical_speed])
    res = StepResult(
        status="ok",
        touchdown_angle=touchdown_angle,
        inputs={
            "vlo_height": vlo_height,
            "vlo_speed": vlo_speed,
            "vlo_vertical_speed": vlo_vertical_speed,
            "touchdown_angle": touchdown_angle,
            **({"ground_height": hf, "stance_ground_height": hh} if hf or hh else {}),
        },
        stiffness_after_bottom=k,
        y_hind=hh,
        y_fore=hf,
    )
    keep = phases is not None
    phases = _Phases([] if phases is None else phases, keep_steps=keep)
    res.vlo = _event(kit, 0.0, s, p)
    res.energy["E_v"] = res.vlo.E
    res.energy["E_min"] = (
        W.vlo_energy(y_td, 0.0, 0.0, m, k, l0, g) + m * g * hh  # at rest at touchdown height
        if uneven
        else W.min_vlo_energy(touchdown_angle, m, k, l0, g) + m * g * hh
    )

    def finish():
        if dense:
            _add_trajectory(res, kit, phases, tolerances.dense_dt)
        res.stats["phases"] = len(phases.items)
        res.stats["steps"] = sum(out.n_steps for out, _, _ in phases.items)
        return checked(res, l0)  # an ok never hides a NaN or a broken invariant

    if omega is None:
        _no_time_scale(res, m, k, l0, g)
        return finish()
    if _lost_at_start(kit, s, p, W.SS1_START, "vlo", res, 0.0):
        return finish()
    if uneven and y0 < y_td - 1e-12:  # (level ground: the stance leg's own failure decides)
        res.status = "no_touchdown"
        res.reason = below_ground_reason(y_td, y0, hf, vlo_height, l0, touchdown_angle)
        res.failure_phase, res.failure_state = "vlo", res.vlo
        return finish()
    # SS1 on the hind leg until the swing leg's tip reaches the ground (56).
    if abs(y0 - y_td) <= 1e-12 and vlo_vertical_speed <= 0.0:
        t_td, s_td = 0.0, s.copy()
    else:
        out = _integrate(kit, s, p, 0.0, t_max, _SS1, omega, tolerances, dense, keep)
        phases.add(out, p, "single_stance")
        if out.event != 0:
            if out.event is None:
                res.status, res.reason = (
                    ("integration_failed", out.failure) if out.failed else _TIMEOUTS[0]
                )
            else:
                res.status, res.reason = _SS1_FAIL[out.event]
            res.failure_phase, res.failure_state = "single_stance_1", _event(kit, out.t, out.x, p)
            return finish()
        t_td, s_td = out.t, out.x
    x_f = float(s_td[0]) + l0 * math.sin(touchdown_angle)
    p[W.I_XF], p[W.I_CF] = x_f, 1.0
    res.x_fore = x_f
    res.touchdown = _event(kit, t_td, s_td, p)
    res.energy["E_td"] = res.touchdown.E
    lo = double_stance(
        kit,
        res,
        s_td,
        t_td,
        p,
        stiffness_update=stiffness_update,
        omega=omega,
        t_max=t_max,
        tol=tolerances,
        dense=dense,
        phases=phases,
    )
    res.stiffness_after_bottom = float(p[W.I_K])
    if lo is None:
        return finish()
    _liftoff_energies(res, p, l0)
    # SS2 on the fore leg until the mass is above it (the next VLO).
    p[W.I_CH] = 0.0
    if _lost_at_start(kit, lo.x, p, W.SS2_START, "single_stance_2", res, lo.t):
        return finish()
    out = _integrate(kit, lo.x, p, lo.t, lo.t + t_max, _SS2, omega, tolerances, dense, keep)
    phases.add(out, p, "single_stance")
    if out.event != 0:
        if out.event is None:
            res.status, res.reason = (
                ("integration_failed", out.failure) if out.failed else _TIMEOUTS[2]
            )
        else:
            res.status, res.reason = _SS2_FAIL[out.event]
        res.failure_phase, res.failure_state = "single_stance_2", _event(kit, out.t, out.x, p)
        return finish()
    res.vlo_next = _event(kit, out.t, out.x, p)
    res.energy["E_v_next"] = res.vlo_next.E
    return finish()


def double_stance_map(
    m,
    k,
    l0,
    b,
    g,
    state,
    feet,
    *,
    stiffness_update=None,
    collapse_length=None,
    max_phase_time=None,
    tolerances=Tolerances(),
    dense=False,
) -> StepResult:
    """Shahbazi 2017's touchdown-to-liftoff map, exact: DS from ``state = (x, y, dx, dy)``.

    The result has passed :func:`checked_double_stance`.
    """
    kit = _kit()
    model = W.WalkingParams(m, k, l0, b, g, collapse_length)
    omega = time_scale(m, k, l0, g)
    t_max = max_phase_time or (20.0 * math.pi / omega + 5.0 if omega else math.inf)
    x_h, x_f = feet
    p = W.phase_vector(model, W.ContactInputs(x_h, x_f, 1.0, 1.0))
    s = np.asarray(state, dtype=float)
    res = StepResult(
        status="ok",
        x_hind=x_h,
        x_fore=x_f,
        stiffness_after_bottom=k,
        inputs={"x": s[0], "y": s[1], "dx": s[2], "dy": s[3], "x_hind": x_h, "x_fore": x_f},
    )
    phases = _Phases([])
    res.touchdown = _event(kit, 0.0, s, p)
    res.energy["E_td"] = res.touchdown.E
    if omega is None:
        return _no_time_scale(res, m, k, l0, g)  # not ok: nothing to check
    lo = double_stance(
        kit,
        res,
        s,
        0.0,
        p,
        stiffness_update=stiffness_update,
        omega=omega,
        t_max=t_max,
        tol=tolerances,
        dense=dense,
        phases=phases,
    )
    res.stiffness_after_bottom = float(p[W.I_K])
    if lo is not None:
        _liftoff_energies(res, p, l0)
    if dense:
        _add_trajectory(res, kit, phases, tolerances.dense_dt)
    return checked_double_stance(res, l0)


def _add_trajectory(res, kit, phases: _Phases, dt: float) -> None:
    """``res.trajectory``, or none and status ``too_many_samples`` past the sample budget
    (one :class:`~slipoc.sim.engine.DenseSampler` for the whole step, as the running
    simulator does); a gait failure keeps its status."""
    try:
        res.trajectory = _trajectory(kit, phases, DenseSampler(dt))
    except DenseSamplingError as exc:
        res.trajectory = None
        if res.ok:
            res.status, res.reason = "too_many_samples", str(exc)
        else:
            res.reason = f"{res.reason} (no dense samples: {exc})"


def _trajectory(kit, phases: _Phases, dt: float | DenseSampler) -> Trajectory:
    stepper = kit["stepper"]
    cols: dict[str, list[float | str]] = {  # (str: the phase labels)
        k: []
        for k in ("t", "x", "y", "dx", "dy", "phase", "l_h", "l_f", "F_h", "F_f", "grf_x", "grf_y")
    }
    hh = kit["hh"]  # the world height of the hind foot's frame
    for out, p, label in phases.items:
        for tau, s in zip(*stepper.dense(out, p, dt), strict=False):
            rec = kit["record"](s, p)[0]
            for key, v in zip(("t", "x", "y", "dx", "dy"), (tau, *s), strict=False):
                cols[key].append(float(v) + hh if hh and key == "y" else float(v))
            cols["phase"].append(label)
            cols["l_h"].append(float(rec[1]) if p[W.I_CH] else math.nan)
            cols["F_h"].append(float(rec[4]) if p[W.I_CH] else math.nan)
            cols["l_f"].append(float(rec[5]) if p[W.I_CF] else math.nan)
            cols["F_f"].append(float(rec[8]) if p[W.I_CF] else math.nan)
            cols["grf_x"].append(float(rec[9]))
            cols["grf_y"].append(float(rec[10]))
    return Trajectory(
        {k: np.asarray(v, dtype=object if k == "phase" else float) for k, v in cols.items()}
    )
