"""The map Functions behind the walking controllers (Shahbazi 2017 s.6).

:func:`vb_to_vlo_function` is Shahbazi 2017's H (62): virtual bottom -> liftoff ->
next VLO by the UM map's pieces, with the model's energy; it gives the
predicted next-VLO energy that the stiffness update (63) needs.
:func:`regulated_map_function` is the UM VLO return map with the damping and
the update (63) it will make (the damped walker's default angle map).
``_fast`` hands out their compiled single-call paths.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from ..codegen import FastCall


def _over_fore_foot(s: ca.SX, par: ca.SX) -> ca.SX:
    """Next-VLO residual ``x_f - x`` (+ to - when the mass passes above the fore foot)."""
    return par[0] - s[0]


def _energy(
    p: ca.SX, x_f: ca.SX, c_h: float, c_f: float, k: ca.SX | None = None
) -> tuple[Callable[[ca.SX], ca.SX], Callable[[ca.SX], ca.SX]]:
    """The B-SLIP energy ``E(s)`` (legs in contact c_h, c_f; hind foot 0, fore foot x_f;
    springs at ``k``, default ``p[1]``) and its potential ``V(s)``, from the model."""
    from ..models import walking as W

    P = ca.vertcat(p[0], p[1] if k is None else k, p[2], p[3], p[4], 0, x_f, c_h, c_f, 0, 0)

    def E(s: ca.SX) -> ca.SX:
        return W.energy(s, P)

    def V(s: ca.SX) -> ca.SX:
        return W.energy(s, P) - 0.5 * p[0] * (s[2] ** 2 + s[3] ** 2)

    return E, V


@cache
def vb_to_vlo_function() -> ca.Function:
    """Shahbazi 2017 (62), ``s_v = H(s_b)``: virtual bottom -> liftoff -> next VLO by the UM map.

    Inputs ``s_b`` (x, y, dx, dy at the virtual bottom, hind foot at x = 0),
    ``x_f`` (fore foot [m]), ``params`` (the
    :class:`~slipoc.models.walking.WalkingParams` vector m, k, l0, b, g,
    collapse_length; ``k`` the stiffness from the virtual bottom on, the collapse
    length not read), ``k_e`` (the stiffness ``E_v`` is measured with).
    Outputs ``s_v`` (the next VLO, x, y, dx, dy), ``E_v``, ``t`` (from the
    virtual bottom), ``E_loss`` (predicted dissipation), ``liftoff_found``,
    ``vlo_found``.

    Composed from :mod:`slipoc.maps.walking_um`: the liftoff search of its
    double stance (from the virtual bottom, as its restart after the stiffness
    update does) and a single-leg UM segment to the VLO (as
    :func:`slipoc.maps.walking.step_expressions` does); potentials come from
    :func:`slipoc.models.walking.energy`.
    """
    from ..maps import at_slip
    from ..maps import walking as MW
    from ..maps import walking_um as UM
    from ..models import walking as W

    s_b, x_f, params = ca.SX.sym("s_b", 4), ca.SX.sym("x_f"), W.WalkingParams.symbols()
    k_e = ca.SX.sym("k_e")
    p = params[0:5]
    m, k, l0, b, g = (p[i] for i in range(5))
    _, V_ds = _energy(p, x_f, 1, 1)
    lo = UM.segment(
        UM.UMPolar,
        s_b,
        0.5 * x_f,
        at_slip.equivalent(x_f, k, l0, b),
        m,
        g,
        (
            "root",
            UM.hind_force,
            ca.vertcat(0, k, l0, b),
            lambda sol: UM.DS_HORIZON * 2 * ca.pi / sol.osc.wd,
        ),
        V_ds,
    )
    single = {"r_rest": l0, "k_a": k, "k_t": 0 * k, "b_a": b, "b_t": 0 * k}
    _, V_ss = _energy(p, x_f, 0, 1)
    ss = UM.segment(
        UM.UMPolar,
        lo["s"],
        x_f,
        single,
        m,
        g,
        ("root", _over_fore_foot, x_f, lambda sol: MW.SS_HORIZON * 2 * ca.pi / sol.osc.wd),
        V_ss,
    )
    # A liftoff predicted at or past the fore foot (short steps: the exact liftoff comes
    # just before the VLO) has no + to - VLO crossing left: the VLO is the liftoff itself.
    past = lo["s"][0] >= x_f
    s_v = ca.if_else(past, lo["s"], ss["s"])
    return ca.Function(
        "um_vb_to_vlo",
        [s_b, x_f, params, k_e],
        [
            s_v,
            _energy(p, x_f, 0, 1, k_e)[0](s_v),
            lo["t"] + ca.if_else(past, 0, ss["t"]),
            lo["E_loss"] + ca.if_else(past, 0, ss["E_loss"]),
            lo["found"],
            ca.logic_or(past, ss["found"]),
        ],
        ["s_b", "x_f", "params", "k_e"],
        ["s_v", "E_v", "t", "E_loss", "liftoff_found", "vlo_found"],
        {"cse": True},
    )


@cache
def regulated_map_function(method: str = "um", iterations: int = 1) -> ca.Function:
    """The VLO return map with Shahbazi 2017 (63) applied at the map's own virtual bottom.

    ``(vlo, theta_td, E_target, params) -> STEP_OUT + ("k_update",)`` (``params`` the
    :class:`~slipoc.models.walking.WalkingParams` vector). The map,
    evaluated without update, predicts the virtual bottom ``s_vb``; from it
    :func:`vb_to_vlo_function` (the H of :class:`EnergyRegulator`, with its
    handling of a liftoff past the fore foot) gives ``E_v`` and (63) gives
    ``k'`` (``iterations`` times, H at the current ``k'``, ``E_v`` at the
    nominal ``k``), exactly the law the regulator applies on the plant. The
    outputs are the map's with ``k_update = k'`` (``k`` where the map's virtual
    bottom is not in double stance or H finds no VLO).
    """
    from ..maps import walking as MW
    from ..models import walking as W

    F, H = MW.return_map_function(method), vb_to_vlo_function()
    vlo, th = ca.SX.sym("vlo", 3), ca.SX.sym("theta_td")
    e_t, params = ca.SX.sym("E_target"), W.WalkingParams.symbols()
    k, l0 = params[1], params[2]
    o = F(vlo=vlo, params=params, inputs=ca.vertcat(th, k))
    s_vb, x_f = o["s_vb"], o["x_f"]
    den = (l0 - ca.sqrt(s_vb[0] ** 2 + s_vb[1] ** 2)) ** 2 + (
        l0 - ca.sqrt((s_vb[0] - x_f) ** 2 + s_vb[1] ** 2)
    ) ** 2
    k_up, ok = k, o["vb_in_ds"]
    for _ in range(iterations):
        h = H(s_b=s_vb, x_f=x_f, params=ca.vertcat(params[0], k_up, params[2:6]), k_e=k)
        ok = ca.logic_and(ok, ca.logic_and(h["liftoff_found"], h["vlo_found"]))
        k_up = k_up + 2 * (e_t - h["E_v"]) / den
    # if_else evaluates both branches: a NaN k_up must not leak through the 0 weight.
    k_up = ca.if_else(ok, k_up, k, True)
    out = F(vlo=vlo, params=params, inputs=ca.vertcat(th, k_up))
    names = list(MW.STEP_OUT)
    return ca.Function(
        f"{method}_regulated_step_{iterations}",
        [vlo, th, e_t, params],
        [out[n] for n in names] + [k_up],
        ["vlo", "theta_td", "E_target", "params"],
        names + ["k_update"],
        {"cse": True},
    )


@cache
def _fast(kind: str, compiled: bool, iterations: int = 1) -> FastCall:
    """One FastCall per process for each Function (FastCall buffers are per-process)."""
    from ..codegen import FastCall
    from ..maps import walking as MW

    if kind == "H":
        f = vb_to_vlo_function()
    elif kind == "um_regulated":
        f = regulated_map_function("um", iterations)
    else:
        f = MW.return_map_function(kind)
    return FastCall(f, compiled=compiled)


# -- the touchdown-angle policy (61) ---------------------------------------------------------------
