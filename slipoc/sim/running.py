"""Exact apex-to-apex stride of the damped SLIP (Ankarali 2010 (1)-(2)).

Flight is ballistic and evaluated in closed form (touchdown and apex times are
exact); stance is integrated by :mod:`slipoc.sim.engine` in two phases,
compression (touchdown to bottom, stiffness k) and decompression (bottom to
liftoff, stiffness k_d), each ended by its first event.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from functools import cache
from typing import Any, TypedDict

import numpy as np

from ..codegen import FastCall
from ..models import running as M
from ..results import EventState, StrideResult, Trajectory
from .engine import (  # Tolerances: also importable from here
    DenseSampler,
    DenseSamplingError,
    PhaseOutcome,
    Stepper,
    Tolerances,
)

#: ``"c"``: :func:`stride` without dense output or sensitivities runs whole in the compiled
#: C stride (:mod:`slipoc.sim.cstride`, identical results) while the stepper's backend is
#: ``"c"``; ``"python"``: the chain below over the stepper's phases (the C phase driver or
#: the Python loop), e.g. to measure one against the other.
STRIDE_BACKEND = "c"

#: The stance phases integrated: each outcome with its stance vector.
_Phases = list[tuple[PhaseOutcome, np.ndarray]]


class _Kit(TypedDict):
    stepper: Stepper
    touchdown: FastCall
    event_state: FastCall
    apex: FastCall
    ballistic: FastCall


@cache
def _kit() -> _Kit:
    f = M.functions()
    return {
        "stepper": Stepper(f["rhs"], f["events"], "slip"),
        "touchdown": FastCall(f["touchdown"]),
        "event_state": FastCall(f["event_state"]),
        "apex": FastCall(f["apex"]),
        "ballistic": FastCall(f["ballistic"]),
    }


_COMPRESSION = [(M.EV_BOTTOM, +1), (M.EV_HEIGHT, -1), (M.EV_COLLAPSE, -1), (M.EV_DX, -1)]
_COMPRESSION_FAIL = {
    1: ("fell", "the mass reached the ground during compression"),
    2: ("leg_collapsed", "the leg collapsed during compression"),
    3: ("backward", "the mass moved backward during compression"),
}
_DECOMPRESSION = [
    (M.EV_FORCE, -1),
    (M.EV_LENGTH, +1),
    (M.EV_BOTTOM, -1),
    (M.EV_HEIGHT, -1),
    (M.EV_COLLAPSE, -1),
    (M.EV_DX, -1),
]
_DECOMPRESSION_FAIL = {
    2: ("no_liftoff", "the leg recompressed before lifting off"),
    3: ("fell", "the mass reached the ground during decompression"),
    4: ("leg_collapsed", "the leg collapsed during decompression"),
    5: ("backward", "the mass moved backward during decompression"),
}


def _event(
    kit: _Kit,
    t: float,
    xs: np.ndarray,
    p: np.ndarray,
    foot_x: float,
    foot_y: float,
    cart: Sequence[float] | np.ndarray | None = None,
) -> EventState:
    """The event record of stance state ``xs``; ``cart`` overrides its Cartesian state."""
    cart_xs, energy, spring, force, _ = kit["event_state"](xs, p, foot_x, foot_y)
    cart = cart_xs if cart is None else cart
    return EventState(
        float(t),
        float(cart[0]),
        float(cart[1]),
        float(cart[2]),
        float(cart[3]),
        {
            "r": float(xs[0]),
            "theta": float(xs[1]),
            "rdot": float(xs[2]),
            "thetadot": float(xs[3]),
            "E": float(energy[0]),
            "E_spring": float(spring[0]),
            "leg_force": float(force[0]),
        },
    )


def stride(
    params: M.RunningParams,
    inputs: M.StrideInputs,
    apex_height: float,
    apex_speed: float,
    *,
    max_stance_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
    dense: bool = False,
    phases: list[tuple[PhaseOutcome, np.ndarray]] | None = None,
    backend: str | None = None,
) -> StrideResult:
    """One exact stride from an apex at ``t = 0, x = 0`` (inputs already validated).

    ``params`` the model, ``inputs`` this stride's inputs, the apex height [m] and
    speed [m/s]; see :meth:`slipoc.SLIP.stride` for the meaning of every argument.
    ``phases``, when given, receives the stance phases as ``(outcome, stance
    vector)`` with their accepted steps recorded (by the C driver when available)
    for their sensitivities (:mod:`slipoc.sim.running_jacobian`). Without ``dense``
    and ``phases`` the stride runs whole in the compiled C stride
    (:mod:`slipoc.sim.cstride`, the same result field by field) when ``backend`` is
    ``"c"`` (None: :data:`STRIDE_BACKEND`), the stepper's backend is ``"c"`` too and a
    compiler is present; otherwise (``backend="python"``: always) this module's
    chain of the closed-form flights and the stepper's stance phases, the reference.
    """
    use_c = (backend or STRIDE_BACKEND) == "c" and _kit()["stepper"].backend == "c"
    if use_c and not dense and phases is None:
        from .cstride import stride_result

        done = stride_result(
            params, inputs, (apex_height, apex_speed), max_stance_time=max_stance_time,
            tolerances=tolerances,
        )  # fmt: skip
        if done is not None:
            return done
    kit = _kit()
    m, k = params.m, params.k
    k_d, r_lo = inputs.decompression_stiffness, inputs.liftoff_length
    touchdown_angle, ground_height = inputs.touchdown_angle, inputs.ground_height
    omega = math.sqrt(max(k, k_d) / m)
    t_stance_max = (
        max_stance_time
        if max_stance_time is not None
        else 20.0 * math.pi / math.sqrt(min(k, k_d) / m) + 10.0
    )
    p = np.array(M.stance_vector(params.vector(), inputs.liftoff_length))
    inputs_record = inputs.record(apex_height, apex_speed)
    start = EventState(
        0.0,
        0.0,
        apex_height,
        apex_speed,
        0.0,
        {"E": M.mechanical_energy((0.0, apex_height, apex_speed, 0.0), p, 0.0)},
    )
    res = StrideResult(status="ok", inputs=inputs_record, start=start, foot_y=ground_height)
    res.energy["E_apex0"] = start.E
    stepper: Stepper = kit["stepper"]
    h0, h_max = 0.02 / omega, 0.5 / omega
    tol: dict[str, Any] = {"rtol": tolerances.rtol, "atol": tolerances.atol, "record": dense}
    tol["keep_steps"] = phases is not None

    td, xs_td = kit["touchdown"](apex_height, apex_speed, params.vector(), inputs.vector())
    gap, t_td, x_td, y_td, dx_td, dy_td, foot_x = (float(v) for v in td)
    xs_td = xs_td.copy()
    motion = M.forward_motion_at_touchdown(apex_speed, touchdown_angle)
    if not gap < 0.0:  # NaN goes on, as the classifier does
        res.foot_x = foot_x
        # The touchdown state is the flight's (closed form: dx is the apex speed exactly),
        # not its round trip through polar coordinates (dx = -1e-16 from standstill).
        res.touchdown = _event(
            kit, t_td, xs_td, p, foot_x, ground_height, (x_td, y_td, dx_td, dy_td)
        )
        res.energy["E_td"] = res.touchdown.E
    seen = M.StrideSeen(start, gap, res.touchdown, float(xs_td[2]), motion)
    if settle(res, M.stride_status(seen)):
        return res
    # A vertical hop keeps dx exactly 0: not watched (its round-off is not motion).
    compression = _COMPRESSION if motion == "monitor" else _COMPRESSION[:-1]
    decompression = _DECOMPRESSION if motion == "monitor" else _DECOMPRESSION[:-1]
    if motion == "monitor":
        _match_forward_speed(kit["stepper"], xs_td, p, apex_speed)

    # Compression: touchdown to bottom (or a failure).
    comp = stepper.integrate(
        xs_td, p, t_td, t_td + t_stance_max, compression, h0=h0, h_max=h_max, **tol
    )
    steps: _Phases = [] if phases is None else phases
    steps.append((comp, p.copy()))
    res.stats["steps"] = comp.n_steps
    if comp.event != 0:
        return _fail(res, seen, kit, comp, p, _COMPRESSION_FAIL, dense, steps, tolerances)
    res.bottom = _event(kit, comp.t, comp.x, p, foot_x, ground_height)

    # Decompression with k_d: the stiffness switch at bottom is the energy input.
    p[1] = k_d
    if comp.x[0] >= r_lo:  # the commanded length is already reached at bottom
        # Liftoff at the bottom (docs/conventions.md, "Liftoff at the bottom"): rdot = 0
        # there by definition, not the located round-off (6e-17 m/s), so the vertical
        # speed is -r thetadot sin(theta): zero for a vertical hop, as in the maps.
        x_b = comp.x.copy()
        x_b[2] = 0.0
        res.bottom = _event(kit, comp.t, x_b, steps[-1][1], foot_x, ground_height)
        dec = type(comp)(comp.t, x_b, 1)
    else:
        dec = stepper.integrate(
            comp.x, p, comp.t, comp.t + t_stance_max, decompression, h0=h0, h_max=h_max, **tol
        )
    steps.append((dec, p.copy()))
    res.stats["steps"] += dec.n_steps
    if dec.event not in (0, 1):
        return _fail(res, seen, kit, dec, p, _DECOMPRESSION_FAIL, dense, steps, tolerances)
    res.liftoff_reason = "force_zero" if dec.event == 0 else "length"
    lo = _event(kit, dec.t, dec.x, p, foot_x, ground_height)
    res.liftoff = lo
    res.stance_time = dec.t - t_td
    res.energy.update(E_lo=lo.E, E_spring_lo=lo.E_spring, E_lo_body=lo.E - lo.E_spring)
    if not settle(res, M.stride_status(replace(seen, liftoff=lo, liftoff_dy=lo.dy))):
        t_up, xa, ya, dxa = (
            float(v) for v in kit["apex"](np.array([lo.x, lo.y, lo.dx, lo.dy]), p)[0]
        )
        res.apex = EventState(
            lo.t + t_up, xa, ya, dxa, 0.0, {"E": M.mechanical_energy((xa, ya, dxa, 0.0), p, 0.0)}
        )
        res.energy["E_apex"] = res.apex.E
    if dense:
        _add_trajectory(res, kit, steps, foot_x, ground_height, tolerances)
    return res


def _match_forward_speed(
    stepper: Stepper, xs_td: np.ndarray, p: np.ndarray, apex_speed: float
) -> None:
    """Make the stance state's forward speed at touchdown have the flight's sign.

    The polar touchdown state carries round-off: from standstill or a tiny apex
    speed its forward speed can come out -1e-16 m/s, below zero although the
    flight has ``dx = apex_speed >= 0``. The stance phases watch ``dx`` crossing
    from + to - (docs/conventions.md, "Moving backward: one definition"), which
    cannot fire from a negative start: a tiny forward speed with the foot ahead
    would end ``ok`` with the mass going backward. ``thetadot`` is moved by as
    many ulps as it takes (a few; ``dx = -rdot sin(theta) - r thetadot cos(theta)``)
    until the sign agrees: ``dx > 0`` for ``apex_speed > 0``, ``dx >= 0`` from
    standstill. ``xs_td`` is changed in place; a state already agreeing is kept.
    """

    def agrees(x: np.ndarray) -> bool:
        v = stepper.events_at(x, p)[M.EV_DX]
        return v > 0.0 if apex_speed > 0.0 else v >= 0.0

    # cos(theta) > 0 in (-pi/2, pi/2): dx grows as thetadot decreases.
    for _ in range(256):
        if agrees(xs_td):
            return
        xs_td[3] = np.nextafter(xs_td[3], -np.inf)


def _add_trajectory(
    res: StrideResult,
    kit: _Kit,
    steps: _Phases,
    foot_x: float,
    foot_y: float,
    tolerances: Tolerances,
) -> None:
    """``res.trajectory``, or no trajectory and status ``too_many_samples`` past the cap."""
    try:
        res.trajectory = _trajectory(res, kit, steps, foot_x, foot_y, tolerances)
    except DenseSamplingError as exc:
        res.trajectory = None
        if res.ok:
            res.status, res.reason = "too_many_samples", str(exc)
        else:  # the gait failure stays the status
            res.reason = f"{res.reason} (no dense samples: {exc})"


def settle(res: StrideResult, verdict: tuple[str, str, EventState | None] | None) -> bool:
    """Record the shared classifier's verdict (:func:`slipoc.models.running.stride_status`)
    on ``res``; True when the stride ended in a failure. The exact simulator and the
    maps (:func:`slipoc.maps.running.stride`) both end a stride through here."""
    if verdict is None or verdict[0] == "ok":
        return False
    res.status, res.reason, res.failure_state = verdict
    return True


def _fail(
    res: StrideResult,
    seen: M.StrideSeen[EventState],
    kit: _Kit,
    outcome: PhaseOutcome,
    p: np.ndarray,
    table: Mapping[int, tuple[str, str]],
    dense: bool,
    steps: _Phases,
    tolerances: Tolerances,
) -> StrideResult:
    """End a stance phase stopped by a failure event (``table``), the integrator or its
    time limit, through the shared classifier."""
    if outcome.event is None:
        if outcome.failed:
            status, reason = "integration_failed", outcome.failure
        else:
            status, reason = "no_liftoff", "the stance time limit was reached"
    else:
        status, reason = table[outcome.event]
    foot_x, foot_y = res.foot_x, res.foot_y
    state = _event(kit, outcome.t, outcome.x, p, foot_x, foot_y)
    settle(res, M.stride_status(replace(seen, stance_failure=(status, reason, state))))
    if dense:
        _add_trajectory(res, kit, steps, foot_x, foot_y, tolerances)
    return res


def _trajectory(
    res: StrideResult,
    kit: _Kit,
    stance_phases: _Phases,
    foot_x: float,
    foot_y: float,
    tolerances: Tolerances,
) -> Trajectory:
    """Dense samples: descent, stance phases (engine dense output), ascent.

    At most :data:`slipoc.sim.engine.MAX_DENSE_SAMPLES` in all (one
    :class:`DenseSampler`); :class:`DenseSamplingError` past them.
    """
    sampler = DenseSampler(tolerances.dense_dt)
    cols: dict[str, list[object]] = {
        k: []
        for k in ("t", "x", "y", "dx", "dy", "phase", "leg_length", "leg_force", "grf_x", "grf_y")
    }
    p0 = stance_phases[0][1]

    def add_flight(t0: float, cart0: np.ndarray, t1: float) -> None:
        for tau in sampler.times(0.0, t1 - t0):
            c = kit["ballistic"](cart0, p0, tau)[0]
            for key, v in zip(("t", "x", "y", "dx", "dy"), (t0 + tau, *c), strict=False):
                cols[key].append(float(v))
            cols["phase"].append("flight")
            for key in ("leg_length", "leg_force", "grf_x", "grf_y"):
                cols[key].append(math.nan)

    s, td = res.start, res.touchdown
    if s is not None and td is not None:  # (a stride has its start)
        add_flight(0.0, np.array([s.x, s.y, s.dx, s.dy]), td.t)
    stepper = kit["stepper"]
    for outcome, p in stance_phases:
        for tau, xs in zip(*stepper.dense(outcome, p, sampler), strict=False):
            cart, _, _, force, grf = kit["event_state"](xs, p, foot_x, foot_y)
            for key, v in zip(("t", "x", "y", "dx", "dy"), (tau, *cart), strict=False):
                cols[key].append(float(v))
            cols["phase"].append("stance")
            cols["leg_length"].append(float(xs[0]))
            cols["leg_force"].append(float(force[0]))
            cols["grf_x"].append(float(grf[0]))
            cols["grf_y"].append(float(grf[1]))
    lo, ap = res.liftoff, res.apex
    if lo is not None and ap is not None:
        add_flight(lo.t, np.array([lo.x, lo.y, lo.dx, lo.dy]), ap.t)
    return Trajectory(
        {k: np.asarray(v) if k != "phase" else np.asarray(v, dtype=object) for k, v in cols.items()}
    )
