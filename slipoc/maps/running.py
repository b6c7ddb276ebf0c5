"""Apex-to-apex return maps of the running SLIP for every analytic stance map.

Closed-form flight (models/running.py: ballistic descent to touchdown, ascent
to apex) composed with a stance map (:mod:`slipoc.maps.running_stance`) into
one SX graph per method, so the Jacobian (and generated C) come free.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..models import running as M
from ..results import EventState, StrideResult
from ..sim.running import settle
from .running_stance import METHODS, stance

#: Output layout of :func:`apex_to_apex`: event vectors are (t, x, y, dx, dy).
OUTPUTS = (
    "touchdown",
    "bottom",
    "liftoff",
    "apex",
    "foot_x",
    "gap",
    "xs_td",
    "xs_b",
    "xs_lo",
    "flags",
    "E_lo",
    "E_spring_lo",
    "zeta",
)
INPUTS = ("apex_height", "apex_speed", "params", "inputs")


def _expressions(
    method: str,
    ya: ca.SX,
    va: ca.SX,
    th: ca.SX,
    hg: ca.SX,
    p: ca.SX,
    kd: ca.SX,
    newton_steps: int = 4,
) -> dict[str, ca.SX]:
    gap, t_td, x_td, y_td, dx_td, dy_td, foot_x, xs_td = M.touchdown_from_apex(ya, va, th, hg, p)
    st = stance(xs_td, p, kd, method, newton_steps)
    cb = M.polar_to_cartesian(st["xs_b"], foot_x, hg)
    cl = M.polar_to_cartesian(st["xs_lo"], foot_x, hg)
    t_up, xa, ya2, dxa = M.apex_from_liftoff(cl[0], cl[1], cl[2], cl[3], p[4])
    t_b, t_lo = t_td + st["t_b"], t_td + st["t_lo"]
    comp_lo = p[2] - st["xs_lo"][0]
    p_lo = ca.vertcat(p[0], kd, p[2], p[3], p[4], p[5], p[6])
    e_spring = 0.5 * kd * comp_lo**2
    return {
        "touchdown": ca.vertcat(t_td, x_td, y_td, dx_td, dy_td),
        "bottom": ca.vertcat(t_b, cb),
        "liftoff": ca.vertcat(t_lo, cl),
        "apex": ca.vertcat(t_lo + t_up, xa, ya2, dxa, 0),
        "foot_x": foot_x,
        "gap": gap,
        "xs_td": xs_td,
        "xs_b": st["xs_b"],
        "xs_lo": st["xs_lo"],
        "flags": ca.vertcat(st["by_force"], st["liftoff_found"], st["energy_corrected"]),
        "E_lo": M.mechanical_energy(cl, p_lo, comp_lo),
        "E_spring_lo": e_spring,
        "zeta": ca.vertcat(st["zeta_c"], st["zeta_d"]),
    }


def _split(params: ca.SX, inputs: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(touchdown_angle, ground_height, p, k_d)`` of a ``params`` and an ``inputs``
    vector: the stance vector (:func:`slipoc.models.running.stance_vector`) the
    model's expressions take, and the inputs the flight and the stance use apart."""
    p = ca.vertcat(*M.stance_vector(params, inputs[M.IN_LIFTOFF_LENGTH]))
    return (
        inputs[M.IN_TOUCHDOWN_ANGLE],
        inputs[M.IN_GROUND_HEIGHT],
        p,
        inputs[M.IN_DECOMPRESSION_STIFFNESS],
    )


@cache
def apex_to_apex(method: str, newton_steps: int = 4) -> ca.Function:
    """Full stride map: apex -> touchdown, bottom, liftoff, next apex (named outputs).

    Inputs :data:`INPUTS`: the start apex height [m] and speed [m/s], ``params``
    (:class:`slipoc.models.running.RunningParams` layout) and ``inputs``
    (:class:`~slipoc.models.running.StrideInputs` layout).
    """
    if method not in METHODS:
        raise ValueError(method)
    ya, va = ca.SX.sym("apex_height"), ca.SX.sym("apex_speed")
    params, inputs = M.RunningParams.symbols(), M.StrideInputs.symbols()
    th, hg, p, kd = _split(params, inputs)
    ex = _expressions(method, ya, va, th, hg, p, kd, newton_steps)
    return ca.Function(
        f"slip_apex_to_apex_{method}",
        [ya, va, params, inputs],
        [ex[n] for n in OUTPUTS],
        list(INPUTS),
        list(OUTPUTS),
    )


@cache
def legacy_apex_to_apex(method: str) -> ca.Function:
    """:func:`apex_to_apex` in its argument layout before issue 10 (item 2).

    Inputs ``(apex_height, apex_speed, touchdown_angle, ground_height, p, k_d)``
    with ``p`` the stance vector ``(m, k, l0, b, g, r_lo, r_min)``
    (:func:`slipoc.models.running.stance_vector`); the same graph and outputs. For
    code written against that layout: the frozen OCP formulation in
    ``benchmarks/baselines`` that ``benchmarks/ocp.py`` and ``tests/test_ocp.py``
    compare with. New code passes ``params`` and ``inputs``.
    """
    f = apex_to_apex(method)
    ya, va, th, hg, kd = (ca.SX.sym(n) for n in ("ya", "va", "th", "hg", "kd"))
    p = ca.SX.sym("p", len(M.PARAMS))
    params = ca.vertcat(p[0], p[1], p[2], p[3], p[4], p[6])  # RunningParams.NAMES
    inputs = ca.vertcat(th, kd, p[5], hg)  # StrideInputs.NAMES
    return ca.Function(
        f"slip_apex_to_apex_{method}_legacy",
        [ya, va, th, hg, p, kd],
        f.call([ya, va, params, inputs]),
        ["apex_height", "apex_speed", "touchdown_angle", "ground_height", "p", "k_d"],
        list(OUTPUTS),
    )


@cache
def return_map(method: str) -> ca.Function:
    """The Poincare return map ``(y, v) -> (y', v')`` with its Jacobians.

    Inputs ``apex`` = (height [m], speed [m/s]), ``params``
    (:class:`slipoc.models.running.RunningParams` layout) and ``inputs``
    (:class:`~slipoc.models.running.StrideInputs` layout); outputs ``apex_next``
    (height, speed), ``A`` = d apex_next / d apex and ``B`` = d apex_next / d u,
    ``u`` = (touchdown_angle, decompression_stiffness), the first two inputs: the
    ones a controller chooses (Ankarali 2010 s.5.2).
    """
    x = ca.SX.sym("apex", 2)
    params, inputs = M.RunningParams.symbols(), M.StrideInputs.symbols()
    th, hg, p, kd = _split(params, inputs)
    ex = _expressions(method, x[0], x[1], th, hg, p, kd)
    nxt = ca.vertcat(ex["apex"][2], ex["apex"][3])
    return ca.Function(
        f"slip_return_map_{method}",
        [x, params, inputs],
        [nxt, ca.jacobian(nxt, x), ca.jacobian(nxt, ca.vertcat(th, kd))],
        ["apex", "params", "inputs"],
        ["apex_next", "A", "B"],
    )


@cache
def _fast(method: str) -> FastCall:
    return FastCall(apex_to_apex(method))


def stride(
    method: str,
    params: M.RunningParams,
    inputs: M.StrideInputs,
    apex_height: float,
    apex_speed: float,
) -> StrideResult:
    """A :class:`StrideResult` from an analytic map (inputs validated by the facade).

    Statuses come from the classifier the exact simulator uses
    (:func:`slipoc.models.running.stride_status`), given what the map sees:
    its touchdown, and the stance failures :func:`_predicted_failure` reads
    from its bottom and liftoff states; a map cannot see failures between its
    events.
    """
    r_min = params.r_min
    touchdown_angle, ground_height = inputs.touchdown_angle, inputs.ground_height
    p = np.array(M.stance_vector(params.vector(), inputs.liftoff_length))
    out = _fast(method)(apex_height, apex_speed, params.vector(), inputs.vector())
    td, bt, lo, ap, foot_x, gap, xs_td, xs_b, xs_lo, flags, e_lo, e_sp, _ = (
        np.array(o) for o in out
    )
    start = EventState(
        0.0,
        0.0,
        apex_height,
        apex_speed,
        0.0,
        {"E": M.mechanical_energy((0.0, apex_height, apex_speed, 0.0), p, 0.0)},
    )
    res = StrideResult(
        status="ok",
        method=method,
        inputs=inputs.record(apex_height, apex_speed),
        start=start,
        foot_y=ground_height,
    )
    res.energy["E_apex0"] = start.E
    res.stats["energy_corrected"] = bool(flags[2])

    def ev(vec: np.ndarray, xs: np.ndarray | None = None, e: float | None = None) -> EventState:
        extra = (
            {}
            if xs is None
            else {
                "r": float(xs[0]),
                "theta": float(xs[1]),
                "rdot": float(xs[2]),
                "thetadot": float(xs[3]),
            }
        )
        if e is not None:
            extra["E"] = float(e)
        t, x, y, dx, dy = (float(v) for v in vec)
        return EventState(t, x, y, dx, dy, extra)

    motion = M.forward_motion_at_touchdown(apex_speed, touchdown_angle)
    if not gap[0] < 0:  # NaN goes on, as the classifier does
        res.foot_x = float(foot_x[0])
        res.touchdown = ev(td, xs_td, start.E)
        res.energy["E_td"] = start.E
    seen = M.StrideSeen(start, float(gap[0]), res.touchdown, float(xs_td[2]), motion)
    if settle(res, M.stride_status(seen)):
        return res
    res.bottom = ev(bt, xs_b)
    found = bool(flags[1] and np.all(np.isfinite(lo)))
    if found:
        res.liftoff = ev(lo, xs_lo, e_lo[0])
        res.liftoff_reason = "force_zero" if flags[0] else "length"
        res.stance_time = float(lo[0] - td[0])
        res.energy.update(
            E_lo=float(e_lo[0]), E_spring_lo=float(e_sp[0]), E_lo_body=float(e_lo[0] - e_sp[0])
        )
    verdict = M.stride_status(
        replace(
            seen,
            stance_failure=_predicted_failure(method, res, found, motion, xs_b, bt, lo, r_min),
            liftoff=res.liftoff,
            liftoff_dy=float(lo[4]),
        )
    )
    if settle(res, verdict):
        return res
    res.apex = EventState(
        float(ap[0]),
        float(ap[1]),
        float(ap[2]),
        float(ap[3]),
        0.0,
        {"E": M.mechanical_energy((ap[1], ap[2], ap[3], 0.0), p, 0.0)},
    )
    res.energy["E_apex"] = res.apex.E
    return res


def _predicted_failure(
    method: str,
    res: StrideResult,
    found: bool,
    motion: str,
    xs_b: np.ndarray,
    bt: np.ndarray,
    lo: np.ndarray,
    r_min: float,
) -> tuple[str, str, EventState] | None:
    """The first stance failure a map sees, ``(status, reason, state)`` or None.

    A map sees only its events, so it checks their states where the exact
    simulator watches events: no liftoff root first (nothing after the bottom
    exists then), then at the bottom the collapse (``r <= collapse_length``),
    the fall (height above the ground ``<= 0``) and ``dx <= 0`` (``backward``,
    docs/conventions.md), then ``dx <= 0`` at liftoff.
    """
    if not found:
        assert res.bottom is not None  # (the caller sets it first)
        return "no_liftoff", "the map finds no liftoff root", res.bottom
    for name, status, bad in (
        ("bottom", "leg_collapsed", xs_b[0] <= r_min),
        ("bottom", "fell", bt[2] <= res.foot_y),
        ("bottom", "backward", motion == "monitor" and bt[3] <= 0),
        ("liftoff", "backward", motion == "monitor" and lo[3] <= 0),
    ):
        if bad:
            return status, f"predicted at {name} by the {method} map", getattr(res, name)
    return None


__all__ = ["apex_to_apex", "return_map", "stride", "METHODS"]
