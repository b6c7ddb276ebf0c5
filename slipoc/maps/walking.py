"""VLO-to-VLO walking return map of the bipedal SLIP from analytic phases, Shahbazi 2017 s.4.

One step (Shahbazi 2017 Fig. 3), all in closed form plus fixed Newton iterations:

1. single stance on the hind leg (foot at x = 0) from the VLO until the
   swing leg touches down, ``y = l0 cos(theta_td)`` (56): the damped
   single-leg stance approximation (Ankarali 2010's, i.e. the UM solution with
   ``k_t = b_t = 0``, ``k_a = k``, ``r_rest = l0``, with the same gravity
   correction and energy correction (36));
2. double stance from touchdown to the hind-leg liftoff (57) by the UM or PB
   map, with the stiffness update ``k_update`` at the virtual bottom (63);
3. single stance on the fore leg until the next VLO, ``x = x_f``.

``return_map_function(method)`` is the casadi Function of ``(vlo, params, inputs)``
(:class:`~slipoc.models.walking.WalkingParams` and
:class:`~slipoc.models.walking.StepInputs` vectors); its Jacobian with respect to the
VLO state and the inputs is ``return_map_jacobian(method)``.
:func:`step_result` turns one evaluation into a :class:`slipoc.StepResult`.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from ..models import walking as MW
from ..results import EventState, StepResult, checked
from ..sim.walking import checked_double_stance
from . import walking_pb, walking_um
from .oscillator import first_phase_root
from .walking_um import hind_force, segment

#: Scan horizons of the single-stance events, in radial periods ``2 pi / w_d``
#: (the exact phases last up to ~1.8 periods on Shahbazi 2017's domain).
SS_HORIZON = 2.5

METHODS = {"um": walking_um.UMPolar, "pb": walking_pb.PBPolar}

#: Output names of the return map, in order.
STEP_OUT = (
    "s_td",
    "t_td",
    "x_f",
    "s_vb",
    "t_vb",
    "s_lo",
    "t_lo",
    "s_vlo",
    "t_vlo",
    "E_v",
    "E_td",
    "E_lo",
    "E_v_next",
    "E_loss",
    "r_min",
    "r_rest",
    "touchdown_found",
    "liftoff_found",
    "vlo_found",
    "vb_in_ds",
    "energy_ok",
    "fore_loaded",
    "hind_loaded",
    "residual",
)


def _above(s, par):
    """Touchdown residual ``y - y_td`` (56), + to - when the swing leg reaches the ground."""
    return s[1] - par[0]


def _behind(s, par):
    """VLO residual ``x_f - x``, + to - when the mass passes above the stance foot."""
    return par[0] - s[0]


def _single_leg(k, l0, b):
    return {"r_rest": l0, "k_a": k, "k_t": 0 * k, "b_a": b, "b_t": 0 * k}


def _ss_potential(m, k, l0, g, x_foot):
    def V(s):
        length = ca.sqrt((s[0] - x_foot) ** 2 + s[1] ** 2)
        return 0.5 * k * (l0 - length) ** 2 + m * g * s[1]

    return V


def _horizon(sol):
    return SS_HORIZON * 2 * ca.pi / sol.osc.wd


def _unloads_before(seg, k, l0, t_end):
    """1 if the single-stance leg's force (``k (l0 - r)`` at the radial top) turns
    negative before ``t_end``: the walker would fall into flight ("airborne")."""
    o = seg["solution"].osc
    # rdot ~ cos(w_d t - psi), psi = atan2(D, C): it turns + to - at w_d t = psi + pi/2.
    t_top = first_phase_root(ca.atan2(o.D, o.C) + ca.pi / 2, 0, o.wd)
    return ca.logic_and(t_top < t_end, k * (l0 - o.r(t_top)) < 0)


def step_expressions(
    method, vlo, theta_td, k_update, p, restart=True, momentum=walking_um.MOMENTUM
):
    """One analytic step as SX, by :data:`STEP_OUT` (absolute: VLO at t = 0, x = 0)."""
    m, k, l0, b, g = (p[i] for i in range(5))
    s0 = ca.vertcat(0, vlo[0], vlo[1], vlo[2])
    UM = walking_um.UMPolar
    w = momentum
    y_td = l0 * ca.cos(theta_td)
    ss1 = segment(
        UM,
        s0,
        0,
        _single_leg(k, l0, b),
        m,
        g,
        ("root", _above, y_td, _horizon),
        _ss_potential(m, k, l0, g, 0),
        w,
    )
    # The touchdown is *defined* by y = l0 cos(theta) (Shahbazi 2017 (56)); the root of the
    # single stance meets it to the Newton tolerance only (6e-9 m on a case the fuzz suite
    # found), which let the fore leg land longer than l0. The state takes the defined height.
    s_td = ss1["s"]
    s_td = ca.vertcat(s_td[0], y_td, s_td[2], s_td[3])
    x_f = s_td[0] + l0 * ca.sin(theta_td)
    feet = ca.vertcat(0, x_f)
    ds = walking_um.double_stance_expressions(METHODS[method], s_td, feet, p, k_update, restart, w)
    k_lo = ca.if_else(ds["vb_in_ds"], k_update, k) if restart else k
    ss2 = segment(
        UM,
        ds["s_lo"],
        x_f,
        _single_leg(k_lo, l0, b),
        m,
        g,
        ("root", _behind, x_f, _horizon),
        _ss_potential(m, k_lo, l0, g, x_f),
        w,
    )
    s_v = ss2["s"]
    t_td = ss1["t"]
    t_lo = t_td + ds["t_lo"]
    e_v = MW.vlo_energy(vlo[0], vlo[1], vlo[2], m, k, l0, g)
    e_vn = MW.vlo_energy(s_v[1], s_v[2], s_v[3], m, k_lo, l0, g)
    hind_par = ca.vertcat(0, k, l0, b)
    loaded = ca.logic_and(
        ca.logic_and(hind_force(s0, hind_par) >= 0, hind_force(s_td, hind_par) > 0),
        1 - _unloads_before(ss1, k, l0, ss1["t"]),
    )
    fore_v = ca.logic_and(
        hind_force(s_v, ca.vertcat(x_f, k_lo, l0, b)) >= 0,
        1 - _unloads_before(ss2, k_lo, l0, ss2["t"]),
    )
    return {
        "s_td": s_td,
        "t_td": t_td,
        "x_f": x_f,
        "s_vb": ds["s_vb"],
        "t_vb": t_td + ds["t_vb"],
        "s_lo": ds["s_lo"],
        "t_lo": t_lo,
        "s_vlo": s_v,
        "t_vlo": t_lo + ss2["t"],
        "E_v": e_v,
        "E_td": ds["E_td"],
        "E_lo": ds["E_lo"],
        "E_v_next": e_vn,
        "E_loss": ss1["E_loss"] + ds["E_loss"] + ss2["E_loss"],
        "r_min": ds["r_min"],
        "r_rest": ds["r_rest"],
        "touchdown_found": ss1["found"],
        "liftoff_found": ds["liftoff_found"],
        "vlo_found": ss2["found"],
        "vb_in_ds": ds["vb_in_ds"],
        "energy_ok": ca.logic_and(
            ca.logic_and(ss1["energy_ok"], ds["energy_ok"]), ss2["energy_ok"]
        ),
        "fore_loaded": ca.logic_and(ds["fore_loaded"], fore_v),
        "hind_loaded": loaded,
        "residual": ca.fmax(
            ca.fmax(ca.fabs(ss1["residual"]), ca.fabs(ds["residual"])), ca.fabs(ss2["residual"])
        ),
        # internals for tests: the event searches' final trajectories and horizons
        "_ss1_args": ss1["args"],
        "_ss1_horizon": ss1["horizon"],
        "_y_td": y_td,
        "_ss2_args": ss2["args"],
        "_ss2_horizon": ss2["horizon"],
    }


def _split(params: ca.SX, inputs: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(theta_td, k_update, p)`` of a ``params`` (:class:`~slipoc.models.walking.
    WalkingParams` layout) and an ``inputs`` (:class:`~slipoc.models.walking.StepInputs`
    layout) vector: ``p = (m, k, l0, b, g)`` is what the closed forms take (the collapse
    length is checked on the result, :func:`step_result`)."""
    p = ca.vertcat(*(params[i] for i in range(5)))
    return inputs[MW.IN_TOUCHDOWN_ANGLE], inputs[MW.IN_STIFFNESS_UPDATE], p


#: Argument names of the step Functions, in order.
STEP_IN = ("vlo", "params", "inputs")


@cache
def return_map_function(method: str = "um", restart: bool = True, momentum="mean") -> ca.Function:
    """The VLO-to-VLO step as a casadi Function.

    Inputs :data:`STEP_IN`: ``vlo`` (y [m], dx [m/s], dy [m/s] at the VLO),
    ``params`` (:class:`slipoc.models.walking.WalkingParams` layout: m, k, l0, b,
    g, collapse_length) and ``inputs`` (:class:`~slipoc.models.walking.StepInputs`
    layout: the touchdown angle from the vertical [rad], Shahbazi 2017 (56), and
    the stiffness after the virtual bottom [N/m], (63); ``k`` for none). Outputs
    :data:`STEP_OUT`: event states (x, y, dx, dy, absolute) and times,
    energies (``E_v``, ``E_v_next`` as Shahbazi 2017 s.6.2 defines them), the
    predicted dissipation, validity flags and the largest event residual.

    >>> F = return_map_function("um")
    >>> out = F(vlo=[0.98, 1.0, 0.0], params=[80.0, 20000.0, 1.0, 0.0, 9.81, 0.05],
    ...         inputs=[0.2305, 20000.0])
    >>> round(float(out["s_vlo"][1]), 3), round(float(out["s_vlo"][2]), 3)
    (0.98, 1.0)
    """
    vlo = ca.SX.sym("vlo", 3)
    params, inputs = MW.WalkingParams.symbols(), MW.StepInputs.symbols()
    th, ku, p = _split(params, inputs)
    out = step_expressions(method, vlo, th, ku, p, restart, momentum)
    return ca.Function(
        f"{method}_walking_step",
        [vlo, params, inputs],
        [out[n] for n in STEP_OUT],
        list(STEP_IN),
        list(STEP_OUT),
        {"cse": True},
    )


@cache
def return_map_jacobian(method: str = "um") -> ca.Function:
    """``(vlo, params, inputs) -> (vlo_next, J)`` with ``vlo_next = (y, dx, dy)``.

    The arguments are :func:`return_map_function`'s. ``J`` (3 x 5) is
    d vlo_next / d (y, dx, dy, touchdown_angle, stiffness_update), the VLO and then
    the :class:`~slipoc.models.walking.StepInputs` in their order, by automatic
    differentiation through the closed forms and the fixed Newton iterations (exact
    for the map as evaluated, once the iterations converged).
    """
    vlo = ca.SX.sym("vlo", 3)
    params, inputs = MW.WalkingParams.symbols(), MW.StepInputs.symbols()
    th, ku, p = _split(params, inputs)
    out = step_expressions(method, vlo, th, ku, p)
    nxt = out["s_vlo"][1:]
    J = ca.jacobian(nxt, ca.vertcat(vlo, inputs))
    return ca.Function(
        f"{method}_walking_step_jacobian",
        [vlo, params, inputs],
        [nxt, J],
        list(STEP_IN),
        ["vlo_next", "J"],
        {"cse": True},
    )


def _event(t, s, **extra) -> EventState:
    return EventState(
        float(t),
        float(s[0]),
        float(s[1]),
        float(s[2]),
        float(s[3]),
        {k: float(v) for k, v in extra.items()},
    )


def _bad(*xs) -> bool:
    return not all(np.all(np.isfinite(np.asarray(x, dtype=float))) for x in xs)


def _ds_status(o: dict[str, Any], x_f: float) -> tuple[str, str] | None:
    """Status and reason of a double stance from the map's flags, else ``None``."""
    s_lo = o["s_lo"]
    if o["vb_in_ds"] and not o["s_vb"][2] > 0:  # the maps see dx only at their events
        return "backward", "the predicted forward speed is not positive at the virtual bottom"
    if _bad(s_lo, o["t_lo"]) or not o["liftoff_found"]:
        return "no_liftoff", "the analytic double stance found no hind-leg liftoff (57)"
    if s_lo[1] <= 0:
        return "fell", "the predicted mass reached the ground in double stance"
    if s_lo[2] <= 0:
        return "backward", "the predicted forward speed is not positive at liftoff"
    if s_lo[0] >= x_f:
        return "no_vlo", "the predicted mass passed over the fore foot in double stance"
    if not o["fore_loaded"]:
        return "fore_liftoff", "the predicted fore-leg force is not positive at liftoff"
    return None


def step_result(method: str, out: dict, vlo, theta_td: float, p, k_update: float) -> StepResult:
    """A :class:`StepResult` from one evaluation of :func:`return_map_function`.

    ``out`` maps :data:`STEP_OUT` names to numbers or arrays. The status is
    inferred from the flags (a NaN or an event not found is a failure with a
    reason, never an exception), and an ``ok`` passes
    :func:`slipoc.results.checked`. ``p = (m, k, l0, b, g)``.
    """
    o = {n: np.asarray(v, dtype=float).ravel() for n, v in out.items()}
    o = {n: (v[0] if v.size == 1 else v) for n, v in o.items()}
    y, dx, dy = (float(v) for v in vlo)
    m, k, l0, _, g = (float(v) for v in p)
    res = StepResult(
        status="ok",
        method=method,
        touchdown_angle=theta_td,
        inputs={
            "vlo_height": y,
            "vlo_speed": dx,
            "vlo_vertical_speed": dy,
            "touchdown_angle": theta_td,
        },
        stiffness_after_bottom=k,
    )
    res.vlo = _event(0.0, (0.0, y, dx, dy), E=o["E_v"])
    res.energy.update(E_v=float(o["E_v"]), E_min=MW.min_vlo_energy(theta_td, m, k, l0, g))
    res.stats["residual"] = float(o["residual"])

    def fail(status: str, reason: str, phase: str, state: EventState | None) -> StepResult:
        res.status, res.reason, res.failure_phase, res.failure_state = (
            status,
            reason,
            phase,
            state,
        )
        return res

    if _bad(o["s_td"], o["t_td"]):
        # Before the flags: a NaN compares false, which would read as "unloaded".
        return fail(
            "no_touchdown",
            "the analytic single stance gives no finite touchdown (56) for these parameters",
            "single_stance_1",
            res.vlo,
        )
    if not o["hind_loaded"]:
        return fail(
            "airborne",
            "the predicted stance leg does not push at the VLO or unloads before touchdown",
            "single_stance_1",
            res.vlo,
        )
    if _bad(o["s_td"], o["t_td"]) or not o["touchdown_found"]:
        return fail(
            "no_touchdown",
            "the analytic single stance found no touchdown (56)",
            "single_stance_1",
            res.vlo,
        )
    res.touchdown = _event(o["t_td"], o["s_td"], E=o["E_td"])
    res.x_fore = float(o["x_f"])
    res.energy["E_td"] = float(o["E_td"])
    if o["vb_in_ds"]:
        res.virtual_bottom = _event(o["t_vb"], o["s_vb"])
        res.stiffness_after_bottom = float(k_update)
    bad = _ds_status(o, res.x_fore)
    if bad:
        return fail(*bad, "double_stance", res.touchdown)
    res.liftoff = _event(o["t_lo"], o["s_lo"], E=o["E_lo"])
    res.energy["E_lo"] = float(o["E_lo"])
    s_v = o["s_vlo"]
    if _bad(s_v, o["t_vlo"]) or not o["vlo_found"]:
        return fail(
            "no_vlo", "the analytic single stance found no next VLO", "single_stance_2", res.liftoff
        )
    if not o["fore_loaded"]:
        return fail(
            "airborne",
            "the predicted fore-leg force turns negative before the next VLO",
            "single_stance_2",
            res.liftoff,
        )
    if s_v[2] <= 0:
        return fail(
            "backward",
            "the predicted forward speed is not positive at the next VLO",
            "single_stance_2",
            res.liftoff,
        )
    res.vlo_next = _event(o["t_vlo"], s_v, E=o["E_v_next"])
    res.energy["E_v_next"] = float(o["E_v_next"])
    res.energy["E_loss"] = float(o["E_loss"])
    return checked(res, l0)  # every caller's ok (BSLIP.step, the controllers) is checked


def double_stance_result(method: str, out: dict, state, feet, p, k_update: float) -> StepResult:
    """A :class:`StepResult` of the double-stance map alone (touchdown at t = 0).

    ``p = (m, k, l0, b, g)``. A touchdown at which a leg already pulls or unloads,
    or the mass moves backward, fails as in the exact simulator
    (:func:`slipoc.models.walking.start_failure`), before the map's flags.
    """
    o = {n: np.asarray(v, dtype=float).ravel() for n, v in out.items()}
    o = {n: (v[0] if v.size == 1 else v) for n, v in o.items()}
    k = float(p[1])
    res = StepResult(
        status="ok",
        method=method,
        x_hind=float(feet[0]),
        x_fore=float(feet[1]),
        stiffness_after_bottom=k,
        inputs={
            "x": state[0],
            "y": state[1],
            "dx": state[2],
            "dy": state[3],
            "x_hind": feet[0],
            "x_fore": feet[1],
        },
    )
    res.touchdown = _event(0.0, state, E=o["E_td"])
    res.energy["E_td"] = float(o["E_td"])
    res.stats["residual"] = float(o["residual"])
    both = MW.ContactInputs(feet[0], feet[1], 1.0, 1.0)
    # The start checks read no collapse length (forces, the fore foot, dx).
    pv = MW.phase_vector(MW.WalkingParams(p[0], p[1], p[2], p[3], p[4], 0.0), both)
    start = MW.start_failure(state, pv, MW.DS_START)
    if start:
        res.status, res.reason = start
        res.failure_phase, res.failure_state = "double_stance", res.touchdown
        return res
    if o["vb_in_ds"]:
        res.virtual_bottom = _event(o["t_vb"], o["s_vb"])
        res.stiffness_after_bottom = float(k_update)
    bad = _ds_status(o, float(feet[1]))
    if bad:
        res.status, res.reason = bad
        res.failure_phase, res.failure_state = "double_stance", res.touchdown
        return res
    res.liftoff = _event(o["t_lo"], o["s_lo"], E=o["E_lo"])
    res.energy.update(E_lo=float(o["E_lo"]), E_loss=float(o["E_loss"]))
    return checked_double_stance(res, float(p[2]))


def check_method_parameters(
    method: str, m: float, k: float, b: float, stiffness_update=None
) -> float:
    """Validate a walker for an analytic method; return the stiffness after the update.

    PB is lossless only (:func:`slipoc.maps.walking_pb.check_lossless`). Both
    maps assume underdamped oscillators: the single-stance leg has
    ``zeta = xi0 = b / (2 sqrt(m k))`` and the AT-SLIP axial leg
    ``zeta <= sqrt(2) (r_rest / l0) xi0 <= sqrt(2) xi0`` (Shahbazi 2017 (10), Table
    A.3), so ``sqrt(2) xi0 < 1`` is required, for ``k`` and for the updated
    stiffness. ``stiffness_update`` must be a number (or None) for the maps.
    """
    from ..errors import InvalidParameterError
    from .oscillator import check_underdamped

    if method == "pb":
        walking_pb.check_lossless(b)
    if callable(stiffness_update):
        raise InvalidParameterError(
            "stiffness_update",
            stiffness_update,
            f"a stiffness [N/m] (a number) for method {method!r}",
        )
    k_up = k if stiffness_update is None else float(stiffness_update)
    for kk in (k, k_up):
        check_underdamped(
            "sqrt(2) * xi0 (bound on the AT-SLIP axial damping ratio)",
            math.sqrt(2.0) * MW.damping_ratio(b, m, kk),
        )
    return k_up


def map_step(
    walker,
    method: str,
    vlo_height: float,
    vlo_speed: float,
    touchdown_angle: float,
    vlo_vertical_speed: float = 0.0,
    stiffness_update=None,
) -> StepResult:
    """:meth:`slipoc.BSLIP.step` for ``method="um"`` or ``"pb"`` (inputs validated)."""
    k_up = check_method_parameters(method, walker.m, walker.k, walker.b, stiffness_update)
    p = [walker.m, walker.k, walker.l0, walker.b, walker.g]
    vlo = [vlo_height, vlo_speed, vlo_vertical_speed]
    inputs = MW.StepInputs(touchdown_angle, k_up)
    out = return_map_function(method)(
        vlo=vlo, params=walker.parameters.vector(), inputs=inputs.vector()
    )
    return step_result(method, out, vlo, touchdown_angle, p, k_up)


def map_double_stance(walker, method: str, state, feet, stiffness_update=None) -> StepResult:
    """:meth:`slipoc.BSLIP.double_stance` for ``method="um"`` or ``"pb"`` (inputs validated)."""
    k_up = check_method_parameters(method, walker.m, walker.k, walker.b, stiffness_update)
    p = [walker.m, walker.k, walker.l0, walker.b, walker.g]
    F = (walking_um if method == "um" else walking_pb).double_stance_function()
    params = walker.parameters.vector()
    out = F(s_td=list(state), feet=list(feet), params=params, stiffness_update=k_up)
    return double_stance_result(method, out, list(state), feet, p, k_up)
