"""Small pieces shared by the facade classes (no model knowledge here)."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any, Self, TypeVar

import numpy as np
from scipy.optimize import brentq

from .errors import InvalidParameterError
from .models.params import MAX_EXACT_DAMPING_RATIO, SpringLegSpec
from .results import EventState, Run, StepResult, StrideResult  # Run: also importable from here
from .sim.engine import Tolerances
from .validation import (
    as_finite_real,
    check_bounded,
    check_count,
    check_declared,
    check_real,
)

#: The parameters of :class:`SpringLeg`, checked against their declaration
#: (:class:`~slipoc.models.params.SpringLegSpec`: m, k, l0 and g in the numerical domain
#: [1e-9, 1e9], docs/conventions.md; b only non-negative, since the damping ratio it gives is
#: what the simulators bound, ``MAX_EXACT_DAMPING_RATIO`` and the maps' underdamped leg).
_PARAMETERS = ("m", "k", "l0", "b", "g")


class SpringLeg:
    """Parameters and validation shared by the spring-leg models (SLIP, BSLIP).

    ``m`` [kg], ``k`` [N/m], ``l0`` [m], ``g`` [m/s^2], each a finite real number
    in [1e-9, 1e9] (the numerical domain, docs/conventions.md); ``b`` [N s/m]
    finite and >= 0; ``collapse_length`` [m] in (0, l0) (default 0.05 l0) below
    which a stance leg counts as collapsed; ``rtol`` in [1e-14, 1e-2] and
    ``atol`` in [1e-16, 1e-2] the exact integrator's tolerances.
    """

    # Set (checked) by __init__'s loop over _PARAMETERS.
    m: float
    k: float
    l0: float
    b: float
    g: float

    def __init__(
        self,
        m: float,
        k: float,
        l0: float,
        b: float = 0.0,
        g: float = 9.81,
        *,
        collapse_length: float | None = None,
        rtol: float = 1e-10,
        atol: float = 1e-12,
    ) -> None:
        for name, value in zip(_PARAMETERS, (m, k, l0, b, g), strict=True):
            setattr(self, name, check_declared(SpringLegSpec, name, value))
        # The argument as given: replace() rebuilds the default (0.05 l0) for a new l0.
        self._collapse_length_arg = collapse_length
        self.collapse_length = (
            0.05 * self.l0
            if collapse_length is None
            else check_real(
                "collapse_length", collapse_length, 0.0, self.l0, low_open=True, high_open=True
            )
        )
        self.tolerances = Tolerances(
            rtol=check_real("rtol", rtol, 1e-14, 1e-2), atol=check_real("atol", atol, 1e-16, 1e-2)
        )

    @property
    def damping_ratio(self) -> float:
        """b / (2 sqrt(m k)): Ankarali 2010's zeta0, Shahbazi 2017's xi0."""
        return self.b / (2.0 * math.sqrt(self.m * self.k))

    #: The largest damping ratio the exact simulators accept (models.params).
    MAX_EXACT_DAMPING_RATIO = MAX_EXACT_DAMPING_RATIO

    def check_exact_damping(self, *stiffnesses: float | None) -> None:
        """Refuse a damping ratio the exact simulator cannot integrate (see above)."""
        for k in (self.k, *stiffnesses):
            if k is None:
                continue
            zeta = self.b / (2.0 * math.sqrt(self.m * k))
            if zeta > self.MAX_EXACT_DAMPING_RATIO:
                raise InvalidParameterError(
                    "damping ratio b / (2 sqrt(m k))",
                    zeta,
                    f"<= {self.MAX_EXACT_DAMPING_RATIO:g} for the exact simulator (the damper "
                    "would make the leg a rigid strut, too stiff to integrate explicitly)",
                )

    def replace(self, **changes: float) -> Self:
        """A copy with some of ``m, k, l0, b, g`` changed (tolerances kept).

        The copy is what the constructor gives for the same arguments with the
        changes: the default collapse length follows a new ``l0`` (0.05 l0), and
        an explicit one is checked against it.
        """
        for name, value in changes.items():
            if name not in _PARAMETERS:
                raise InvalidParameterError(name, value, "one of m, k, l0, b, g")
        args = {name: getattr(self, name) for name in _PARAMETERS}
        args.update(changes)
        new = copy.copy(self)
        SpringLeg.__init__(
            new,
            **args,
            collapse_length=self._collapse_length_arg,
            rtol=self.tolerances.rtol,
            atol=self.tolerances.atol,
        )
        new.tolerances = self.tolerances  # also keeps dense_dt
        return new

    def lossless(self) -> Self:
        """The same model without damping (the one neutral angles are defined on)."""
        return self.replace(b=0.0)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(m={self.m:g}, k={self.k:g}, l0={self.l0:g}, "
            f"b={self.b:g}, g={self.g:g})"
        )


class ControlFailed(Exception):
    """A per-stride control raised or returned an unusable input (ends a run, not raised)."""


#: A run's result type: every stride a StrideResult, or every step a StepResult.
_Result = TypeVar("_Result", StrideResult, StepResult)


def chain(
    n: int,
    start: EventState,
    advance: Callable[[int, EventState], tuple[_Result, dict[str, Any], EventState | None]],
    *,
    label: str,
    stop_on_failure: bool,
) -> Run:
    """Chain ``n`` strides or steps from ``start``: the loop behind every ``simulate``.

    ``advance(i, event)`` runs the i-th stride from ``event`` (world frame) and
    returns ``(result, inputs, end_event)`` with ``end_event`` in the result's own
    frame (shifted here); a failed result ends the run unless
    ``stop_on_failure`` is False, in which case the next one starts from the
    same event. A control that fails (:class:`ControlFailed`, or inputs the
    stride refuses with :class:`InvalidParameterError`) ends the run with status
    ``"control_failed"``; the strides finished before it are kept and the
    exception is in ``run.error``.
    """
    n = check_count(f"n_{label}s", n)
    event, events = start, [start]
    results: list[_Result] = []
    inputs: list[dict[str, Any]] = []
    offsets: list[tuple[float, float]] = []
    status, reason = "ok", ""
    error: Exception | None = None
    for i in range(n):
        try:
            res, used, end = advance(i, event)
        except (ControlFailed, InvalidParameterError) as exc:
            error = exc
            if status == "ok":  # the run reports its first failure (stop_on_failure=False)
                status, reason = "control_failed", f"{label} {i}: {exc}"
            break
        results.append(res)
        inputs.append(used)
        offsets.append((event.t, event.x))
        if not res.ok:
            if status == "ok":
                status, reason = res.status, f"{label} {i}: {res.reason}"
            if stop_on_failure:
                break
            continue
        if end is None:  # an ok result always ends at an event; a None here is a bug of advance
            raise RuntimeError(f"{label} {i} is ok but has no end event")
        event = end.shifted(event.t, event.x)
        events.append(event)
    run = Run(status, reason, results, events, inputs, offsets)
    run.error = error
    return run


def scan_roots(
    residual: Callable[[float], float], lo: float, hi: float, n: int, xtol: float = 1e-13
) -> list[float]:
    """All sign changes of ``residual`` on an ``n``-point grid of [lo, hi], refined.

    NaN residuals (failed strides) split the scan; a root is only reported
    between two finite values of opposite sign.
    """
    xs = np.linspace(lo, hi, n)
    vals = [residual(float(x)) for x in xs]
    roots = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:], strict=False):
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


def check_sequence(name: str, values: Any, n: int, label: str) -> list[float]:
    """The first ``n`` entries of a 1-D sequence of reals in the numerical domain, as floats.

    Refuses (:class:`InvalidParameterError`) anything else: a scalar, a string, a
    2-D array, fewer than ``n`` entries, an entry that is not a finite number.
    """
    allowed = f"a sequence of at least n_{label}s = {n} finite real numbers"
    # Entries are checked one by one below (np.ndim would choke on a ragged list).
    if (
        isinstance(values, np.ndarray)
        and values.ndim != 1
        or not isinstance(values, (list, tuple, np.ndarray))
    ):
        raise InvalidParameterError(name, values, allowed)
    if len(values) < n:
        raise InvalidParameterError(name, f"<{len(values)} values>", allowed)
    return [check_bounded(f"{name}[{i}]", v) for i, v in enumerate(list(values)[:n])]


def check_control(control: Any, n: int, label: str) -> None:
    """Refuse, before a run starts, a control that cannot supply ``n`` inputs."""
    if callable(control) or isinstance(control, dict):
        return
    if isinstance(control, np.ndarray) and control.ndim == 0:
        control = control.item()  # a 0-d array is one number (has no len())
    if isinstance(control, (list, tuple, np.ndarray)):
        if len(control) < n:
            raise InvalidParameterError(
                "control",
                f"<a sequence of {len(control)}>",
                f"a callable, a number, a dict, or a sequence of at least n_{label}s = {n} entries",
            )
        return
    check_real("control (touchdown angle)", control)


def apply_control(
    control: Any, i: int, state: EventState, default: dict[str, Any]
) -> dict[str, Any]:
    """Normalise a per-stride control: a callable, a dict, a number or a sequence.

    Raises :class:`ControlFailed` when a callable control raises or any control
    gives no finite ``touchdown_angle``.
    """
    if callable(control):
        try:
            out = control(i, state)
        except Exception as exc:  # user code: the run records why it stopped
            raise ControlFailed(f"the control raised {type(exc).__name__}: {exc}") from exc
    elif isinstance(control, np.ndarray) and control.ndim == 0:
        out = control.item()  # one number for every stride, as a float would be
    elif isinstance(control, (list, tuple, np.ndarray)):
        out = control[i]
    else:
        out = control
    merged = dict(default)
    if isinstance(out, dict):
        unknown = sorted(set(out) - set(default) - {"touchdown_angle"})
        if unknown:  # a misspelt key would otherwise be ignored silently
            raise ControlFailed(
                f"the control gave unknown input(s) {', '.join(map(repr, unknown))}; known: "
                + ", ".join(map(repr, ["touchdown_angle", *default]))
            )
        merged.update(out)
    else:
        merged["touchdown_angle"] = out
    angle = merged.get("touchdown_angle")
    # A number, not a string that float() would parse ("0.25" is no angle).
    value = as_finite_real(angle)
    if value is None:
        raise ControlFailed(
            f"the control gave touchdown_angle = {angle!r} (a finite angle in rad is needed)"
        )
    merged["touchdown_angle"] = value
    for key, entry in merged.items():
        if key != "touchdown_angle" and callable(entry):
            merged[key] = _user_code(key, entry)
    return merged


def _user_code(name: str, f: Callable[..., Any]) -> Callable[..., Any]:
    """``f`` (a callable input a control gave, e.g. a stiffness update) with its
    exceptions turned into :class:`ControlFailed`: in a run they end it as
    ``control_failed``, keeping the strides finished before, like the control's own."""

    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return f(*args, **kwargs)
        except Exception as exc:  # user code: the run records why it stopped
            raise ControlFailed(f"the control's {name} raised {type(exc).__name__}: {exc}") from exc

    return call
