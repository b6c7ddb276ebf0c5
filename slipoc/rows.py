"""Ready-made sweep rows for the exact models: :func:`stride_row`, :func:`step_row`.

Row functions for :func:`slipoc.sim.sweep.sweep`: one case dict in, one flat
row of numbers and strings out. They go through the facade classes
(:class:`slipoc.SLIP`, :class:`slipoc.BSLIP`), so that a sweep's cases are
validated like every public call, and therefore live a layer above them
(README.md, "Architecture"); the sweep machinery itself is generic and lives
in :mod:`slipoc.sim.sweep`::

    from slipoc.rows import stride_row
    from slipoc.sim.sweep import grid, sweep

    cases = grid(m=[1.0], k=[800.0], l0=[1.0], b=[0.0], g=[9.81], apex_height=[1.3],
                 apex_speed=[2.0, 3.0], touchdown_angle=[0.2])
    rows = sweep(stride_row, cases, workers=1, progress=False)
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .bslip import BSLIP
from .results import EventState
from .sim import cstride, cstride_walking
from .sim.sweep import read_case
from .slip import SLIP

_EVENT_FIELDS = ("t", "x", "y", "dx", "dy")
_STRIDE_KEYS = ("m", "k", "l0", "b", "apex_height", "apex_speed", "touchdown_angle")
_STRIDE_OPTIONS = ("decompression_stiffness", "liftoff_length", "ground_height")
_STEP_KEYS = ("m", "k", "l0", "b", "vlo_height", "vlo_speed", "touchdown_angle")
_STEP_LEGS = ("l_h", "ldot_h", "l_f", "ldot_f", "r_mid", "rdot_mid", "theta_mid", "E")


def _flatten_event(
    prefix: str, ev: EventState | None, row: dict[str, float | str], extras: Sequence[str] = ()
) -> None:
    for f in _EVENT_FIELDS:
        row[f"{prefix}_{f}"] = math.nan if ev is None else getattr(ev, f)
    for f in extras:
        row[f"{prefix}_{f}"] = math.nan if ev is None else ev.extra.get(f, math.nan)


def stride_row(case: Mapping[str, float]) -> dict[str, float | str]:
    """One exact SLIP stride as a flat row.

    Case keys: ``m, k, l0, b, apex_height, apex_speed, touchdown_angle`` and
    optionally ``g`` (default 9.81) and ``decompression_stiffness,
    liftoff_length, ground_height`` (NaN: absent). A missing key is a
    :class:`~slipoc.sim.sweep.MissingCaseKeyError`; the values are checked by
    :class:`~slipoc.SLIP` (InvalidParameterError).
    """
    case = read_case(case, _STRIDE_KEYS, ("g", *_STRIDE_OPTIONS))
    leg = SLIP(case["m"], case["k"], case["l0"], case["b"], case.get("g", 9.81))
    opt: dict[str, Any] = {}
    for key in _STRIDE_OPTIONS:
        if key in case and not (isinstance(case[key], float) and math.isnan(case[key])):
            opt[key] = case[key]
    s = leg.stride(case["apex_height"], case["apex_speed"], case["touchdown_angle"], **opt)
    row: dict[str, float | str] = {
        "status": s.status,
        "liftoff_reason": s.liftoff_reason,
        "stance_time": s.stance_time,
        "foot_x": s.foot_x,
        "steps": s.stats.get("steps", 0),
    }
    for name in ("touchdown", "bottom", "liftoff", "apex"):
        _flatten_event(
            name,
            getattr(s, name),
            row,
            () if name == "apex" else ("r", "theta", "rdot", "thetadot", "E"),
        )
    for key in ("E_apex0", "E_td", "E_lo", "E_lo_body", "E_spring_lo", "E_apex"):
        row[key] = s.energy.get(key, math.nan)
    return row


def stride_columns(cases: Mapping[str, np.ndarray]) -> dict[str, np.ndarray] | None:
    """:func:`stride_row` for a whole chunk of cases at once, through the compiled stride
    (:mod:`slipoc.sim.cstride`): the same columns, identical values
    (tests/test_cstride.py). None when there is no compiled stride (no compiler,
    ``SLIPOC_SIM_BACKEND=python``) or a required key is missing: the sweep then calls
    :func:`stride_row` per case. A case outside the domain goes through
    :func:`stride_row` too, which raises its named error.
    """
    lib = cstride.compiled_stride()
    if lib is None or os.environ.get("SLIPOC_SIM_BACKEND") == "python":
        return None
    if any(k not in cases for k in _STRIDE_KEYS):
        return None
    col = {k: np.asarray(v, dtype=float) for k, v in cases.items()}
    n = len(col["m"])

    def option(key: str, default: np.ndarray) -> np.ndarray:
        v = col.get(key)
        return default if v is None else np.where(np.isnan(v), default, v)

    k, l0 = col["k"], col["l0"]
    g = col["g"] if "g" in col else np.full(n, 9.81)
    c = np.column_stack([
        col["apex_height"], col["apex_speed"], col["m"], k, l0, col["b"], g, 0.05 * l0,
        col["touchdown_angle"], option("decompression_stiffness", k),
        option("liftoff_length", l0), option("ground_height", np.zeros(n)),
    ])  # fmt: skip
    res = lib.run(c)
    ev = res.events
    td, bo, lo, ap = (ev[:, j] for j in range(4))
    out: dict[str, Any] = {
        "status": res.status_names().astype(object),
        "liftoff_reason": np.asarray(["force_zero", "length", ""], dtype=object)[res.liftoff_by],
        "stance_time": res.stance_time,
        "foot_x": res.foot_x,
        "steps": res.steps.astype(np.int64),
    }
    fields = list(_EVENT_FIELDS)
    extras = ["r", "theta", "rdot", "thetadot", "E"]
    for name, rec in (("touchdown", td), ("bottom", bo), ("liftoff", lo), ("apex", ap)):
        for f in fields + ([] if name == "apex" else extras):
            out[f"{name}_{f}"] = np.ascontiguousarray(rec[:, cstride.VALUES.index(f)])
    e, es = cstride.VALUES.index("E"), cstride.VALUES.index("E_spring")
    out.update(
        E_apex0=res.E_apex0, E_td=td[:, e], E_lo=lo[:, e], E_lo_body=lo[:, e] - lo[:, es],
        E_spring_lo=lo[:, es], E_apex=ap[:, e],
    )  # fmt: skip
    for i in np.flatnonzero(res.status == cstride.BAD_INPUT):  # raises, or a row
        row = stride_row({key: float(v[i]) for key, v in col.items()})
        for key, value in row.items():
            out[key][i] = value
    for key in ("status", "liftoff_reason"):
        out[key] = np.asarray(out[key].tolist(), dtype=str)
    return out


#: The chunk form :func:`slipoc.sim.sweep.sweep` uses (``backend="c"``).
stride_row.columns = stride_columns  # type: ignore[attr-defined]


def step_row(case: Mapping[str, float]) -> dict[str, float | str]:
    """One exact B-SLIP walking step as a flat row.

    Case keys: ``m, k, l0, b, vlo_height, vlo_speed, touchdown_angle`` and
    optionally ``g`` (default 9.81) and ``vlo_vertical_speed`` (default 0);
    checked as in :func:`stride_row`.
    """
    case = read_case(case, _STEP_KEYS, ("g", "vlo_vertical_speed"))
    w = BSLIP(case["m"], case["k"], case["l0"], case["b"], case.get("g", 9.81))
    s = w.step(
        case["vlo_height"],
        case["vlo_speed"],
        case["touchdown_angle"],
        case.get("vlo_vertical_speed", 0.0),
    )
    row: dict[str, float | str] = {
        "status": s.status,
        "failure_phase": s.failure_phase or "",
        "x_fore": s.x_fore,
    }
    for name in ("touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next"):
        _flatten_event(name, getattr(s, name), row, _STEP_LEGS)
    for key in ("E_v", "E_td", "E_lo", "E_lo_after", "E_v_next", "E_min"):
        row[key] = s.energy.get(key, math.nan)
    return row


def step_columns(cases: Mapping[str, np.ndarray]) -> dict[str, np.ndarray] | None:
    """:func:`step_row` for a whole chunk of cases at once, through the compiled walking
    step (:mod:`slipoc.sim.cstride_walking`): the same columns, identical values
    (tests/test_cstride_walking.py). None when there is no compiled step (no compiler,
    ``SLIPOC_SIM_BACKEND=python``) or a required key is missing: the sweep then calls
    :func:`step_row` per case. A case outside the domain goes through :func:`step_row`
    too, which raises its named error.
    """
    lib = cstride_walking.compiled_step()
    if lib is None or os.environ.get("SLIPOC_SIM_BACKEND") == "python":
        return None
    if any(k not in cases for k in _STEP_KEYS):
        return None
    col = {k: np.asarray(v, dtype=float) for k, v in cases.items()}
    n = len(col["m"])
    g = col["g"] if "g" in col else np.full(n, 9.81)
    vy = col["vlo_vertical_speed"] if "vlo_vertical_speed" in col else np.zeros(n)
    c = np.column_stack([
        col["vlo_height"], col["vlo_speed"], vy, col["m"], col["k"], col["l0"], col["b"], g,
        0.05 * col["l0"], col["touchdown_angle"], np.full(n, math.nan), np.zeros(n), np.zeros(n),
    ])  # fmt: skip
    res = lib.run(c)
    phases = np.asarray(["", *cstride_walking.PHASES], dtype=object)
    out: dict[str, Any] = {
        "status": res.status_names().astype(object),
        "failure_phase": phases[res.failure_phase + 1],
        "x_fore": np.ascontiguousarray(res.scalars[:, 0]),
    }
    for name in ("touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next"):
        for f in (*_EVENT_FIELDS, *_STEP_LEGS):
            out[f"{name}_{f}"] = np.ascontiguousarray(res.value(name, f))
    sc = cstride_walking.SCALARS
    out.update(
        E_v=res.value("vlo", "E"), E_td=out["touchdown_E"].copy(), E_lo=out["liftoff_E"].copy(),
        E_lo_after=res.scalars[:, sc.index("E_lo_after")], E_v_next=out["vlo_next_E"].copy(),
        E_min=res.scalars[:, sc.index("E_min")],
    )  # fmt: skip
    for i in np.flatnonzero(res.status == cstride_walking.BAD_INPUT):  # raises, or a row
        row = step_row({key: float(v[i]) for key, v in col.items()})
        for key, value in row.items():
            out[key][i] = value
    for key in ("status", "failure_phase"):
        out[key] = np.asarray(out[key].tolist(), dtype=str)
    return out


#: The chunk form :func:`slipoc.sim.sweep.sweep` uses (``backend="c"``).
step_row.columns = step_columns  # type: ignore[attr-defined]


__all__ = ["stride_row", "stride_columns", "step_row", "step_columns"]
