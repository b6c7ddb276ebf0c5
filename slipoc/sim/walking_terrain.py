"""Where a walking step's fore foot lands on a terrain ``h(x)``: the swing tip's first contact.

:meth:`slipoc.BSLIP.simulate` with a callable terrain asks :func:`terrain_contact` for
each step's fore-foot ground, then runs the exact step (:func:`slipoc.sim.walking.step`)
on it: the touchdown event (Shahbazi 2017 (56) on that ground) then lands the foot at
the contact found here.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..models import walking as W
from .engine import Tolerances
from .walking import _SS1, _integrate, _kit, time_scale

#: Scan step of the terrain contact search [s] (as the gait OCP's running replay).
CONTACT_DT = 2e-3


def terrain_contact(
    m, k, l0, b, g, vlo_height, vlo_speed, touchdown_angle, height, *, stance_ground,
    vlo_vertical_speed=0.0, x0=0.0, collapse_length=None, tolerances=Tolerances(),
) -> tuple[float | None, str]:  # fmt: skip
    """``(ground, "")``: the height [m] of the terrain where the swing leg's tip first
    reaches it in single stance on the hind foot; ``(None, reason)`` if it never does.

    ``height(x)`` is the terrain [m] at world ``x`` [m] (the VLO at ``x0``), a user
    callable; the hind foot stands at ``(x0, stance_ground)``. The stance phase
    (Shahbazi 2017 (1) on the hind leg; the swing leg does not act on it) is
    integrated to its own end (the leg unloads, collapses, the mass falls or stops)
    with every step recorded, the tip-to-terrain gap ``y - l0 cos(theta) -
    h(x + l0 sin(theta))`` is scanned at :data:`CONTACT_DT` and its first sign change
    refined by Brent's method on the exact partial steps. A foot meeting a riser's
    face lands on the face (the ground is the tip's height there). A callable that
    raises or returns a non-finite height gives ``None`` and a reason naming it.
    """
    kit = _kit()
    stepper = kit["stepper"]
    model = W.WalkingParams(m, k, l0, b, g, collapse_length)
    omega = time_scale(m, k, l0, g)
    if omega is None:
        return None, "no finite time scale of the walker"
    c, s_ = l0 * math.cos(touchdown_angle), l0 * math.sin(touchdown_angle)
    # (No touchdown event: the phase runs to its own end, the contact is found on it.)
    p = W.phase_vector(model, W.ContactInputs())
    s0 = np.array([0.0, vlo_height - stance_ground, vlo_speed, vlo_vertical_speed])
    out = _integrate(kit, s0, p, 0.0, 20.0 * math.pi / omega + 5.0, _SS1[1:], omega,
                     tolerances, True)  # fmt: skip
    if not out.steps:
        return None, "the stance phase did not start"

    def gap(t: float, x: np.ndarray) -> float:
        xt = x0 + float(x[0]) + s_
        try:
            h = float(height(xt))
        except Exception as exc:  # a user callable: any failure is a named one
            raise _TerrainError(f"terrain({xt:g}) raised {type(exc).__name__}: {exc}") from exc
        if not math.isfinite(h):
            raise _TerrainError(f"terrain({xt:g}) = {h!r}, not a finite height")
        return float(x[1]) + stance_ground - c - h

    t_end = out.t
    ts = np.append(np.arange(0.0, t_end, CONTACT_DT), t_end)
    xs = stepper.sample(out.steps, p, ts)
    xs[-1] = out.x
    try:
        gaps = [gap(t, x) for t, x in zip(ts, xs, strict=True)]
        if gaps[0] < 0.0:
            return None, "the swing leg's tip starts below the terrain at the VLO"
        j = next((i for i, v in enumerate(gaps) if v <= 0.0), None)
        if j is None:
            return None, "the swing leg's tip never reaches the terrain in single stance"
        if j == 0:
            return float(s0[1]) + stance_ground - c, ""
        t = brentq(lambda t: gap(t, stepper.sample(out.steps, p, [t])[0]), ts[j - 1], ts[j],
                   xtol=1e-14)  # fmt: skip
    except _TerrainError as exc:
        return None, str(exc)
    y = float(stepper.sample(out.steps, p, [t])[0][1])
    return y + stance_ground - c, ""


class _TerrainError(Exception):
    """A terrain callable raised or gave a non-finite height (reported as a reason)."""
