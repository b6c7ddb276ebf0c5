"""Small pieces shared by the facade classes (no model knowledge here)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.optimize import brentq

from .results import EventState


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
