"""Small pieces shared by the facade classes (no model knowledge here)."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.optimize import brentq

from .errors import InvalidParameterError
from .results import EventState
from .sim.running import Tolerances
from .validation import check_nonnegative, check_positive, check_real

_PARAMETER_CHECKS = {"m": check_positive, "k": check_positive, "l0": check_positive,
                     "b": check_nonnegative, "g": check_positive}


class SpringLeg:
    """Parameters and validation shared by the spring-leg models (SLIP, BSLIP).

    ``m`` [kg], ``k`` [N/m], ``l0`` [m], ``b`` [N s/m], ``g`` [m/s^2];
    ``collapse_length`` [m] (default 0.05 l0) below which a stance leg counts as
    collapsed; ``rtol``/``atol`` the exact integrator's tolerances.
    """

    def __init__(self, m: float, k: float, l0: float, b: float = 0.0, g: float = 9.81, *,
                 collapse_length: float | None = None, rtol: float = 1e-10,
                 atol: float = 1e-12):
        for name, value in (("m", m), ("k", k), ("l0", l0), ("b", b), ("g", g)):
            setattr(self, name, _PARAMETER_CHECKS[name](name, value))
        self.collapse_length = (0.05 * self.l0 if collapse_length is None else
                                check_real("collapse_length", collapse_length, 0.0, self.l0,
                                           low_open=True, high_open=True))
        self.tolerances = Tolerances(rtol=check_real("rtol", rtol, 1e-14, 1e-2),
                                     atol=check_real("atol", atol, 1e-16, 1e-2))

    @property
    def damping_ratio(self) -> float:
        """b / (2 sqrt(m k)): seed000's zeta0, seed001's xi0."""
        return self.b / (2.0 * math.sqrt(self.m * self.k))

    def replace(self, **changes):
        """A copy with some of ``m, k, l0, b, g`` changed (tolerances kept)."""
        new = copy.copy(self)
        for name, value in changes.items():
            if name not in _PARAMETER_CHECKS:
                raise InvalidParameterError(name, value, "one of m, k, l0, b, g")
            setattr(new, name, _PARAMETER_CHECKS[name](name, value))
        return new

    def lossless(self):
        """The same model without damping (the one neutral angles are defined on)."""
        return self.replace(b=0.0)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(m={self.m:g}, k={self.k:g}, l0={self.l0:g}, "
                f"b={self.b:g}, g={self.g:g})")


@dataclass
class Run:
    """A chain of strides (running) or steps (walking) from :meth:`simulate`.

    ``results`` are the per-stride results in their own frames (t = 0, x = 0 at
    their start); ``events`` are the start events (apex or VLO) in the world
    frame, the first one included; ``inputs`` the per-stride inputs applied;
    ``status`` is ``"ok"`` if every stride completed, else the first failure's.
    """

    status: str
    reason: str
    results: list
    events: list[EventState]
    inputs: list[dict[str, float]]
    offsets: list[tuple[float, float]] = field(default_factory=list)  # (t, x) of each start

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def n_completed(self) -> int:
        return sum(r.ok for r in self.results)


def chain(n: int, start: EventState, advance, *, label: str, stop_on_failure: bool) -> Run:
    """Chain ``n`` strides or steps from ``start``: the loop behind every ``simulate``.

    ``advance(i, event)`` runs the i-th stride from ``event`` (world frame) and
    returns ``(result, inputs, end_event)`` with ``end_event`` in the result's own
    frame (shifted here); a failed result ends the run unless
    ``stop_on_failure`` is False, in which case the next one starts from the
    same event.
    """
    if not isinstance(n, int) or n < 1:
        raise InvalidParameterError(f"n_{label}s", n, "an integer >= 1")
    event, events, results, inputs, offsets = start, [start], [], [], []
    status, reason = "ok", ""
    for i in range(n):
        res, used, end = advance(i, event)
        results.append(res)
        inputs.append(used)
        offsets.append((event.t, event.x))
        if not res.ok:
            status, reason = res.status, f"{label} {i}: {res.reason}"
            if stop_on_failure:
                break
            continue
        event = end.shifted(event.t, event.x)
        events.append(event)
    return Run(status, reason, results, events, inputs, offsets)


def scan_roots(residual: Callable[[float], float], lo: float, hi: float, n: int,
               xtol: float = 1e-13) -> list[float]:
    """All sign changes of ``residual`` on an ``n``-point grid of [lo, hi], refined.

    NaN residuals (failed strides) split the scan; a root is only reported
    between two finite values of opposite sign.
    """
    xs = np.linspace(lo, hi, n)
    vals = [residual(float(x)) for x in xs]
    roots = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:]):
        if not (math.isfinite(fa) and math.isfinite(fb)):
            continue
        if fa == 0.0:
            roots.append(float(a))
        elif fa * fb < 0.0:
            try:
                roots.append(brentq(residual, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps))
            except ValueError:  # the residual turned NaN inside the bracket
                continue
    return roots


def apply_control(control, i: int, state: EventState, default: dict[str, Any]) -> dict:
    """Normalise a per-stride control: a callable, a dict, a number or a sequence."""
    if callable(control):
        out = control(i, state)
    elif isinstance(control, (list, tuple, np.ndarray)):
        out = control[i]
    else:
        out = control
    if isinstance(out, dict):
        merged = dict(default)
        merged.update(out)
        return merged
    merged = dict(default)
    merged["touchdown_angle"] = float(out)
    return merged
