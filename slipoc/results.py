"""Result types shared by the exact simulator, the analytic maps and the CLI.

:class:`Run` is the chain of strides or steps that ``SLIP.simulate`` and
``BSLIP.simulate`` return (also importable from :mod:`slipoc._common`).

Gait failures are results, never exceptions (DESIGN.md): every result carries
a ``status`` from :data:`STATUSES` and a human-readable ``reason``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from .errors import SolveError

#: Every status a stride or walking step can end with, and its meaning.
STATUSES: dict[str, str] = {
    "ok": "the stride (apex to apex) or step (VLO to VLO) completed",
    "no_touchdown": "the leg cannot touch down: the apex (or VLO) is below the touchdown "
    "height, or the mass moves away from the foot at touchdown",
    "fell": "the mass reached the ground (height above the stance foot <= 0)",
    "leg_collapsed": "a stance leg became shorter than its collapse length (r_min)",
    "backward": "the forward speed dx fell to zero or below in stance after a touchdown with "
    "dx > 0, or became negative after one with dx = 0 (a vertical hop, dx = 0 and "
    "touchdown angle 0, is valid)",
    "no_liftoff": "stance did not end: the leg recompressed before lifting off, or the "
    "stance time limit was reached",
    "no_flight": "liftoff with vertical velocity <= 0, so there is no apex",
    "fore_liftoff": "walking: the fore leg unloaded (force zero) before the hind leg",
    "no_vlo": "walking: the mass passed over the fore foot while still in double stance",
    "airborne": "walking: a single-stance leg unloaded, the walker falls into flight",
    "integration_failed": "the integrator stopped: step size underflow, a non-finite state, "
    "or its step limit (the reason says which)",
    "control_failed": "the control (a simulate() control, or the actuated SLIP's control "
    "law) raised or returned an unusable input; the run keeps what it "
    "finished before",
    "invalid_result": "the result broke an invariant of the model (a NaN, a leg longer "
    "than its rest length at touchdown, dx <= 0 at an event, dy <= 0 at "
    "liftoff): reported instead of ok; please report it",
    "non_finite": "slipoc solve: the study reported ok, but its event sequence or its "
    "replay on the exact model holds NaN or inf",
    "replay_incomplete": "slipoc solve: the study reported ok, but its replay on the exact "
    "model has fewer events than the study's sequence",
    "too_many_events": "actuated SLIP: the run hit its event limit (max_events)",
    "too_many_samples": "the dense trajectory asked for would hold more than "
    "slipoc.sim.engine.MAX_DENSE_SAMPLES samples (a long fall, a tiny dense_dt): the "
    "events are kept, the trajectory is not",
}


@dataclass(frozen=True)
class EventState:
    """The mass at an event: time [s], position [m], velocity [m/s].

    World frame: x forward, y up from the ground at y = 0; t = 0 and x = 0 at the
    start of the stride or step. Model-specific quantities (leg length ``r``,
    angle ``theta`` from the vertical, energy ``E`` [J], leg forces [N], ...)
    are in ``extra`` and also readable as attributes (``ev.theta``).
    """

    t: float
    x: float
    y: float
    dx: float
    dy: float
    extra: Mapping[str, float] = field(default_factory=dict)

    def __getattr__(self, name: str) -> float:
        if name == "extra" or name.startswith("__"):
            raise AttributeError(name)
        try:
            return self.extra[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field or extra {name!r}") from None

    def as_dict(self) -> dict[str, float]:
        """``{"t", "x", "y", "dx", "dy", **extra}`` as plain floats."""
        d = {"t": self.t, "x": self.x, "y": self.y, "dx": self.dx, "dy": self.dy}
        d.update({k: float(v) for k, v in self.extra.items()})
        return d

    def shifted(self, dt: float, dx: float) -> EventState:
        """The same state with time and horizontal position offset (chaining strides)."""
        return EventState(self.t + dt, self.x + dx, self.y, self.dx, self.dy, self.extra)


@dataclass
class Trajectory:
    """Dense samples of a stride or step (``t`` increasing).

    Columns: ``t`` [s], ``x, y`` [m], ``dx, dy`` [m/s], ``phase`` (a label per
    sample: "flight", "stance", "single_stance", "double_stance"), leg length(s)
    [m], leg force(s) [N] and ground reaction force components ``grf_x, grf_y``
    [N] (sum over legs in contact).
    """

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t"])

    @staticmethod
    def concatenate(parts: list[Trajectory]) -> Trajectory:
        keys = list(parts[0].columns)
        return Trajectory({k: np.concatenate([p.columns[k] for p in parts]) for k in keys})


def _finite_event_problems(events: Mapping[str, EventState]) -> list[str]:
    try:  # fast path (every stride pays it): one sum is finite iff all its terms are
        if math.isfinite(
            math.fsum(
                v
                for ev in events.values()
                for v in (ev.t, ev.x, ev.y, ev.dx, ev.dy, *ev.extra.values())
            )
        ):
            return []
    except (TypeError, OverflowError):  # a non-numeric extra, or finite terms summing past 1e308
        pass
    bad = []
    for name, ev in events.items():
        values = {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy, **ev.extra}
        nonfinite = [
            k
            for k, v in values.items()
            if isinstance(v, (int, float, np.floating)) and not math.isfinite(v)
        ]
        if nonfinite:
            bad.append(f"{name}: non-finite {', '.join(nonfinite)}")
    return bad


def _time_order_problems(events: Mapping[str, EventState]) -> list[str]:
    names = list(events)
    return [
        f"{b} (t = {events[b].t:.9g} s) is before {a} (t = {events[a].t:.9g} s)"
        for a, b in zip(names[:-1], names[1:], strict=False)
        if events[b].t < events[a].t
    ]


@dataclass
class StrideResult:
    """One running stride, apex to apex (Ankarali 2010).

    Attributes
    ----------
    status, reason : str
        ``"ok"`` or a failure from :data:`STATUSES`, with details.
    touchdown, bottom, liftoff, apex : EventState or None
        Event states (None where the stride failed before reaching them).
        Extras: ``r, theta, rdot, thetadot, E, leg_force``.
    stance_time : float
        Liftoff time minus touchdown time [s] (nan when there was no liftoff).
    foot_x, foot_y : float
        Stance foot position [m] (foot_y is the ground height at touchdown).
    energy : dict
        ``E_apex0`` (start), ``E_td``, ``E_lo`` (with the spring energy still in
        the leg at a damped or length-commanded liftoff), ``E_spring_lo``,
        ``E_lo_body`` (without it: what the flight keeps), ``E_apex`` [J].
    liftoff_reason : str
        ``"force_zero"`` (Ankarali 2010 (14)) or ``"length"`` (commanded, Ankarali 2010 (15)).
    failure_state : EventState or None
        The state at which a failure was detected.
    trajectory : Trajectory or None
        Dense samples when requested.
    """

    status: str
    reason: str = ""
    method: str = "exact"
    inputs: dict[str, float] = field(default_factory=dict)
    start: EventState | None = None
    touchdown: EventState | None = None
    bottom: EventState | None = None
    liftoff: EventState | None = None
    apex: EventState | None = None
    stance_time: float = math.nan
    foot_x: float = math.nan
    foot_y: float = 0.0
    liftoff_reason: str = ""
    energy: dict[str, float] = field(default_factory=dict)
    failure_state: EventState | None = None
    trajectory: Trajectory | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def events(self) -> dict[str, EventState]:
        """The event states that exist, by name, in time order."""
        names = ("start", "touchdown", "bottom", "liftoff", "apex")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}

    def violations(self, l0: float) -> list[str]:
        """Invariants an ``ok`` stride must satisfy that this one breaks (empty: none).

        docs/conventions.md: every event state finite and in time order;
        ``dx >= 0`` at touchdown and ``dx > 0`` at bottom, liftoff and apex
        unless the stride is a vertical hop (``dx = 0`` at touchdown with
        touchdown angle 0, when ``dx`` stays 0); ``dy > 0`` at liftoff; the leg
        (``r``, rest length ``l0`` [m]) no longer than ``l0`` at touchdown; a
        positive stance time; finite energies.
        """
        if not self.ok:
            return []
        ev = self.events()
        missing = [n for n in ("touchdown", "bottom", "liftoff", "apex") if n not in ev]
        if missing:
            return [f"missing {', '.join(missing)}"]
        bad = _finite_event_problems(ev) + _time_order_problems(ev)
        td = ev["touchdown"]
        hop = td.dx == 0.0 and self.inputs.get("touchdown_angle") == 0.0
        if td.dx < 0.0:
            bad.append(f"dx = {td.dx:.6g} m/s < 0 at touchdown")
        for name in ("bottom", "liftoff", "apex"):
            dx = ev[name].dx
            if (abs(dx) > 1e-12) if hop else not dx > 0.0:
                bad.append(f"dx = {dx:.6g} m/s at {name} ({'a vertical hop' if hop else '<= 0'})")
        if not ev["liftoff"].dy > 0.0:
            bad.append(f"dy = {ev['liftoff'].dy:.6g} m/s <= 0 at liftoff")
        r_td = td.extra.get("r")
        if r_td is not None and r_td > l0 * (1 + 1e-9):
            bad.append(f"leg length {r_td:.9g} m > l0 = {l0:g} m at touchdown")
        if not self.stance_time > 0.0:
            bad.append(f"stance time {self.stance_time!r} s is not positive")
        bad += [f"energy {k} = {v!r}" for k, v in self.energy.items() if not math.isfinite(v)]
        return bad


@dataclass
class StepResult:
    """One walking step, VLO to VLO (Shahbazi 2017 s.4).

    Attributes
    ----------
    status, reason : str
        ``"ok"`` or a failure from :data:`STATUSES`.
    vlo, touchdown, virtual_bottom, midpoint, liftoff, vlo_next : EventState or None
        ``midpoint``: the mass crosses the feet's midpoint; ``virtual_bottom``:
        closest approach to the midpoint during double stance (Shahbazi 2017 s.6.2).
        Extras: ``E``, per leg ``l_h, ldot_h, theta_h, F_h`` and ``_f``.
    x_hind, x_fore : float
        Foot positions [m]; ``q = (x_hind, x_fore, alpha, mode)`` is Shahbazi 2017's
        discrete state (``discrete_state``).
    y_hind, y_fore : float
        The feet's ground heights [m] (world frame, as every event's ``y``): the
        hind (stance) foot's ground and the ground the fore foot lands on.
    touchdown_angle : float
        theta [rad] from the vertical; ``alpha = pi/2 - theta`` (Shahbazi 2017).
    stiffness_after_bottom : float
        The stiffness used after the virtual bottom [N/m] (equals ``k`` unless
        updated, Shahbazi 2017 (63)).
    energy : dict
        ``E_v``, ``E_td``, ``E_lo`` (with the hind spring), ``E_spring_hind_lo``,
        ``E_lo_after``, ``E_v_next`` [J], ``E_min`` (Shahbazi 2017 s.5.1).
    """

    status: str
    reason: str = ""
    method: str = "exact"
    inputs: dict[str, float] = field(default_factory=dict)
    vlo: EventState | None = None
    touchdown: EventState | None = None
    virtual_bottom: EventState | None = None
    midpoint: EventState | None = None
    liftoff: EventState | None = None
    vlo_next: EventState | None = None
    x_hind: float = 0.0
    x_fore: float = math.nan
    y_hind: float = 0.0
    y_fore: float = 0.0
    touchdown_angle: float = math.nan
    stiffness_after_bottom: float = math.nan
    energy: dict[str, float] = field(default_factory=dict)
    failure_phase: str | None = None
    failure_state: EventState | None = None
    trajectory: Trajectory | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def violations(self, l0: float) -> list[str]:
        """Invariants an ``ok`` step must satisfy that this one breaks (empty: none).

        Every event state finite and in time order; ``dx > 0`` at every event
        (a walking step starts with ``dx > 0``); both legs (``l_h``, ``l_f``) no
        longer than the rest length ``l0`` [m] at touchdown; the feet in order
        (``x_hind < x_fore``); finite energies.
        """
        if not self.ok:
            return []
        ev = self.events()
        missing = [n for n in ("vlo", "touchdown", "liftoff", "vlo_next") if n not in ev]
        if missing:
            return [f"missing {', '.join(missing)}"]
        main = {n: ev[n] for n in ("vlo", "touchdown", "liftoff", "vlo_next")}
        bad = _finite_event_problems(ev) + _time_order_problems(main)
        bad += [f"dx = {e.dx:.6g} m/s <= 0 at {n}" for n, e in ev.items() if not e.dx > 0.0]
        for leg in ("l_h", "l_f"):
            length = ev["touchdown"].extra.get(leg)
            if length is not None and length > l0 * (1 + 1e-9):
                bad.append(f"{leg} = {length:.9g} m > l0 = {l0:g} m at touchdown")
        if not self.x_hind < self.x_fore:
            bad.append(f"feet out of order: x_hind = {self.x_hind!r}, x_fore = {self.x_fore!r}")
        bad += [
            f"energy {k} = {v!r}"
            for k, v in self.energy.items()
            if isinstance(v, float) and not math.isfinite(v)
        ]
        return bad

    @property
    def discrete_state(self) -> tuple[float, float, float, str]:
        """Shahbazi 2017's ``q = (x_h, x_f, alpha, mode)`` at the end of the step."""
        return (self.x_hind, self.x_fore, math.pi / 2 - self.touchdown_angle, "SS")

    @property
    def step_length(self) -> float:
        return self.x_fore - self.x_hind

    def events(self) -> dict[str, EventState]:
        names = ("vlo", "touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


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
    results: list[StrideResult] | list[StepResult]
    events: list[EventState]
    inputs: list[dict[str, float]]
    offsets: list[tuple[float, float]] = field(default_factory=list)  # (t, x) of each start
    error: Exception | None = None  # what stopped a "control_failed" run

    def raise_for_status(self) -> Run:
        """Raise :class:`slipoc.SolveError` unless every stride completed; else ``self``."""
        if self.status != "ok":
            raise SolveError(
                f"run ended with status {self.status!r}: {self.reason}"
            ) from self.error
        return self

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def n_completed(self) -> int:
        return sum(r.ok for r in self.results)


#: A stride or step result (what :func:`checked` takes and gives back).
_Result = TypeVar("_Result", StrideResult, StepResult)


def checked(result: _Result, l0: float) -> _Result:
    """``result`` with an ``ok`` that breaks an invariant turned into ``invalid_result``.

    The last step of every public stride and step, so that an ``ok`` never hides
    a NaN or a violated invariant (the reason lists what was broken).
    """
    bad = result.violations(l0)
    if bad:
        result.status = "invalid_result"
        result.reason = "; ".join(bad)
        result.failure_state = None
    return result


def numeric_input_keys(inputs: Sequence[Mapping[str, Any]]) -> list[str]:
    keys = list(dict.fromkeys(k for u in inputs for k in u))
    return [
        k
        for k in keys
        if all(
            isinstance(u.get(k), (int, float)) and not isinstance(u.get(k), bool) for u in inputs
        )
    ]
