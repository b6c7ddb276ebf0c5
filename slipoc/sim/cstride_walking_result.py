"""One walking step through the compiled C step as the Python step's result.

:func:`step_result` runs one case of :mod:`slipoc.sim.cstride_walking`'s library and builds
from its arrays the :class:`~slipoc.results.StepResult` that :func:`slipoc.sim.walking.step`
builds (Shahbazi 2017 s.4): the same events with the same extras in the same order, the
same energies, statuses and reasons, then :func:`slipoc.results.checked`, field by field
(tests/test_cstride_walking.py). A callable stiffness update (63) is called back from the C
at the virtual bottom (:class:`_Update`).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InvalidParameterError
from ..models import walking as W
from ..results import EventState, StepResult, checked
from ..validation import check_positive
from .cstride_walking import (
    _NO_TIME_SCALE,
    _NW,
    PHASES,
    REASONS,
    STATUS_CODES,
    VALUES,
    _build,
    compiled_step,
)
from .engine import Tolerances


def _extras(hind: bool, fore: bool) -> tuple[tuple[str, int], ...]:
    """The extras :func:`slipoc.sim.walking._event` keeps under these contacts, in its
    order (E, the legs in contact, the AT-SLIP state in double stance, the GRF), with
    their positions in a record of :data:`VALUES`."""
    names = ["E"]
    if hind:
        names += ["l_h", "ldot_h", "theta_h", "F_h"]
    if fore:
        names += ["l_f", "ldot_f", "theta_f", "F_f"]
    if hind and fore:
        names += ["r_mid", "rdot_mid", "theta_mid"]
    return tuple((n, VALUES.index(n)) for n in [*names, "grf_x", "grf_y"])


_EXTRAS = {(h, f): _extras(h, f) for h in (False, True) for f in (False, True)}


def _event(v: list[float]) -> EventState:
    """A record (a list of :data:`VALUES`) as :func:`slipoc.sim.walking._event` builds it."""
    return EventState(
        v[0], v[1], v[2], v[3], v[4], {n: v[j] for n, j in _EXTRAS[bool(v[5]), bool(v[6])]}
    )


#: The C type of a stiffness update: ``double (*)(const double *record)``.
_UPDATE_FN = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.POINTER(ctypes.c_double))


class _Update:
    """A callable stiffness update (63) as the C step calls it: the virtual-bottom record
    becomes the :class:`~slipoc.results.EventState` the Python step passes, and the
    answer is checked as the Python step checks it (NaN to the C for one that is no
    stiffness, kept for the reason; an exception is kept and raised after the call)."""

    def __init__(self, fn: Callable[[EventState], object]) -> None:
        self.fn = fn
        self.vb: EventState | None = None
        self.answer: object = None
        self.error: BaseException | None = None
        self.c = _UPDATE_FN(self)

    def __call__(self, rec: Any) -> float:
        try:
            self.vb = vb = _event([rec[i] for i in range(_NW)])
            self.answer = k = self.fn(vb)
            try:
                return check_positive("stiffness update", k)
            except InvalidParameterError:
                return math.nan
        except BaseException as exc:  # (a ctypes callback cannot raise: kept, raised after)
            self.error = exc
            return math.nan


def step_result(
    params: W.WalkingParams,
    inputs: W.StepInputs | tuple[float, float | Callable[[EventState], object] | None],
    vlo: tuple[float, float, float],
    *,
    max_phase_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
    ground_heights: tuple[float, float] = (0.0, 0.0),
) -> StepResult | None:
    """:func:`slipoc.sim.walking.step` (without dense output or recorded phases; the
    grounds ``ground_heights`` = (hind, fore) [m] as it takes them) through the compiled
    step: the same :class:`~slipoc.results.StepResult`,
    field by field (tests/test_cstride_walking.py). ``inputs`` is the touchdown angle
    [rad] and the stiffness update [N/m] (None: none; a callable of the virtual-bottom
    state, as :meth:`slipoc.BSLIP.step` takes it, is called back from the C at the
    virtual bottom); ``vlo`` the VLO height [m], speed and vertical speed [m/s]. None
    without a compiler or for a case the C screens out (the caller then runs the Python
    step); an exception of the callable is raised, as from the Python step."""
    lib = compiled_step()
    hh, hf = ground_heights
    if lib is None or (hh != hf and _build(True) is None):  # (no feet's library: Python)
        return None
    th, ku = (inputs.touchdown_angle, inputs.stiffness_update) if isinstance(
        inputs, W.StepInputs
    ) else inputs  # fmt: skip
    y, v, vy = vlo
    update = _Update(ku) if callable(ku) else None
    k_col = math.nan if ku is None or update is not None else ku
    case = np.array([[y, v, vy, *params.vector(), th, k_col, hh, hf]])
    out = lib.run(
        case,
        max_phase_time=max_phase_time,
        tolerances=tolerances,
        update=None if update is None else update.c,
    )
    if update is not None and update.error is not None:
        raise update.error  # as the Python step lets the callable's exception through
    status, reason = STATUS_CODES[out.status[0]], REASONS[out.reason[0]]
    if status == "bad_input" or reason == _NO_TIME_SCALE:
        return None
    sc = out.scalars[0].tolist()
    res = StepResult(
        status="ok" if status == "invalid_result" else status,
        reason=""
        if status == "invalid_result"
        else out.reason_text(0, update and update.answer, case[0]),
        touchdown_angle=th,
        inputs={
            "vlo_height": y,
            "vlo_speed": v,
            "vlo_vertical_speed": vy,
            "touchdown_angle": th,
            **({"ground_height": hf, "stance_ground_height": hh} if hf or hh else {}),
        },
        stiffness_after_bottom=sc[1],
        y_hind=hh,
        y_fore=hf,
    )
    ev = out.events[0].tolist()
    have = [not math.isnan(r[0]) for r in ev]
    res.vlo = _event(ev[0])
    res.energy["E_v"] = res.vlo.E
    res.energy["E_min"] = sc[2]
    if have[1]:
        res.x_fore = sc[0]
        res.touchdown = _event(ev[1])
        res.energy["E_td"] = res.touchdown.E
    vb = None if update is None else update.vb  # the state the callable was given
    for j, name in ((2, "virtual_bottom"), (3, "midpoint")):
        if have[j]:
            setattr(res, name, vb if vb is not None and ev[j] == ev[2] else _event(ev[j]))
    if have[4]:
        res.liftoff = _event(ev[4])
        res.energy.update(E_lo=res.liftoff.E, E_spring_hind_lo=sc[3], E_lo_after=sc[4])
    if have[5]:
        res.vlo_next = _event(ev[5])
        res.energy["E_v_next"] = res.vlo_next.E
    if out.failure_phase[0] >= 0:
        res.failure_phase = PHASES[out.failure_phase[0]]
        res.failure_state = vb if vb is not None and ev[6] == ev[2] else _event(ev[6])
    res.stats["phases"] = int(out.phases[0])
    res.stats["steps"] = int(out.steps[0])
    return checked(res, params.l0)


__all__ = ["step_result"]
