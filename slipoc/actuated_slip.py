"""``slipoc.ActuatedSLIP``: the actuated, differentially flat SLIP of Chen 2020.

A point mass on a massless leg with a linear actuator in series with the
spring (displacement u1 [m]) and a hip torque (u2 [N m]) in stance, and a
kinematic swing leg (angular speed w [rad/s], ``|w| <= w_max``) in flight.
The public API uses slipoc's conventions (docs/conventions.md): world frame x
forward, y up, ground at y = 0; leg angles from the vertical, positive with
the foot ahead of the hip (``theta = theta_s - pi/2`` with Chen 2020's
``theta_s`` from the horizontal, counter-clockwise). ``w`` is the rate of
either angle: positive swings the foot forward.

Control protocol (for :meth:`ActuatedSLIP.simulate`)
----------------------------------------------------
``control`` has a stance part and a flight part, given as

* an object with attributes ``stance`` and ``flight`` (methods or the law
  forms below) and optionally ``stance_time`` (a number or a method), or
* a dict ``{"stance": ..., "flight": ..., "stance_time": ...}``, or
* a pair ``(stance, flight)``; a missing part means zero inputs.

Each part is a law: a callable ``stance(t, s) -> (u1, u2)`` /
``flight(t, f) -> w`` receiving the time t [s] and a named view of the state
(:class:`~slipoc.sim.actuated.StanceView` / ``FlightView``: ``theta,
thetadot, l, ldot, x, y, dx, dy, t_phase, ...``); or a piecewise polynomial
in time (:class:`PolynomialLaw`, a scipy ``PPoly``/``BPoly``/``CubicSpline``,
a numpy polynomial or ``poly1d``, or a number), for stance a pair of them
``(u1, u2)`` or one vector-valued PPoly. ``mode="exact"`` honours the law to
integration accuracy (callables are traced with casadi symbols, so write them
with casadi operations); ``mode="zoh"`` samples it every ``control_period``
(Chen 2020: 1 kHz) and holds it. A planner subclasses
:class:`~slipoc.sim.actuated_laws.ScheduledLaw`: a casadi expression of the
time, the state view and a parameter block that the simulator asks it to
re-choose at each phase start and at the times it schedules (honoured exactly
in ``"exact"`` mode, sampled in ``"zoh"``; :mod:`slipoc.control.flat` is the
example). Details: :mod:`slipoc.sim.actuated`.

Events (each the first crossing in its phase)
---------------------------------------------
* touchdown: the swing foot height ``y - l0 cos(theta)`` crosses zero
  downward with the mass descending (Chen 2020 S_TD). This can come before the
  time Chen 2020's Xi assumes (a swinging leg strikes the ground early). A
  crossing while the mass rises is not on S_TD: it is recorded in
  ``result.warnings`` and the flight continues. The foot lands where it is,
  ``x + l0 sin(theta)``; stance starts with l = l0 (Gamma_fs, corrected).
* take-off, with upward vertical velocity in every case (Chen 2020 S_TO):
  ``"vertical_force"`` (default), the vertical ground force reaches zero,
  ``(k/m) sin(theta_s)(l0 - l + u1) + cos(theta_s) u2 / (m l) = 0``, the
  seed's formula and its QP's terminal constraint ``yddot_2 = -g`` (the seed's
  text says "horizontal acceleration"; the formula is vertical);
  ``"axial_force"``, the leg force ``k (l0 - l + u1)`` reaches zero (the
  same as the first when u2 = 0); ``"planned"``, the end of the planned
  stance time T_S. A force crossing while the mass descends is not on S_TO:
  recorded in ``warnings``, stance continues. A ZOH or polynomial input jump
  across the condition fires it at the jump. After take-off the swing leg has
  length l0 and the stance angle (Gamma_sf); if that puts the foot below the
  ground (l < l0 at take-off) a warning says so, and touchdown needs the foot
  to rise and cross down again.
* apex (``dy`` crosses zero downward), recorded.
* failures (results, never exceptions): the mass reaches the ground
  (``"fell"``), the leg collapses (``"leg_collapsed"``), the planned take-off
  comes with ``dy <= 0`` (``"no_liftoff"``), a law gives a non-finite input,
  or under ``mode="zoh"`` a law or stance-time callable raises or returns no
  usable number (``"control_failed"``, the exception in ``result.error``).
  Chen 2020's stance keeps the foot on the ground even when the vertical ground
  force turns negative (it would pull); that is recorded in ``warnings`` too.

Energy: kinetic + gravitational (y from the ground) + in stance the spring
``k/2 (l0 + u1 - l)^2``; conserved when u = 0, changed by actuator work
otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from numbers import Real
from typing import Any

import casadi as ca
import numpy as np
import numpy.typing as npt

from .errors import InvalidParameterError
from .models import actuated as M
from .sim import actuated as _sim
from .sim.actuated import ActuatedRunResult, PiecewisePolynomial
from .sim.actuated_laws import StanceView
from .sim.actuated_states import (
    FlatInverse,
    FlatOutputs,
    FlightState,
    StanceInput,
    StanceState,
    check_finite,
    check_flat,
    check_flight,
    check_stance,
    check_vector,
    state_from_dict,
)
from .validation import check_choice, check_positive, check_real

__all__ = [
    "ActuatedSLIP",
    "StanceState",
    "FlightState",
    "StanceInput",
    "FlatOutputs",
    "FlatInverse",
    "PolynomialLaw",
    "ActuatedRunResult",
]

#: A float array (the model's parameter vector, a state seed, polynomial coefficients).
FloatArray = npt.NDArray[np.float64]
#: A value a law computes: a float, or a casadi symbol when the law is traced.
LawValue = float | ca.SX


class PolynomialLaw(PiecewisePolynomial):
    """A control law piecewise polynomial in time, honoured exactly in ``"exact"`` mode.

    Parameters
    ----------
    parts : sequence or polynomial
        One entry per input (stance ``(u1, u2)``, flight ``w``): a number, a
        ``numpy.polynomial`` series, a ``numpy.poly1d`` or a scalar scipy
        ``PPoly``/``BPoly`` (``CubicSpline`` included); or one vector-valued
        ``PPoly`` with the inputs on its last axis. A PPoly built with
        ``extrapolate=False`` is undefined outside its breakpoints (the run
        then ends with ``"control_failed"``); otherwise the end pieces extend.
    time : {"absolute", "phase"}
        The polynomial's variable: simulation time t [s], or the time since
        the current phase began.

    Examples
    --------
    >>> from scipy.interpolate import PPoly
    >>> law = PolynomialLaw((PPoly([[0.0, 0.02]], [0.0, 0.1, 1.0]), 0.0))  # u1 steps at 0.1 s
    >>> law.breaks.tolist(), law(0.05).tolist(), law(0.2).tolist()
    ([0.0, 0.1, 1.0], [0.0, 0.0], [0.02, 0.0])
    """

    def __init__(self, parts: Any, time: str = "absolute") -> None:
        from scipy.interpolate import BPoly, PPoly

        if isinstance(parts, BPoly):
            parts = PPoly.from_bernstein_basis(parts)
        if isinstance(parts, PPoly) and parts.c.ndim == 3:
            parts = [
                PPoly(parts.c[..., j], parts.x, parts.extrapolate) for j in range(parts.c.shape[2])
            ]
        elif not isinstance(parts, (list, tuple)):
            parts = [parts]
        super().__init__([_pieces(q, BPoly, PPoly) for q in parts], time)


def _pieces(q: Any, BPoly: Any, PPoly: Any) -> tuple[FloatArray, list[FloatArray], bool]:
    """``(breaks, ascending coefficients per piece, extrapolate)`` of one input.

    ``BPoly``, ``PPoly``: the scipy classes (imported by the caller, untyped).
    """
    if isinstance(q, BPoly):
        q = PPoly.from_bernstein_basis(q)
    if isinstance(q, PPoly):
        if q.c.ndim != 2 or q.extrapolate not in (True, False):
            raise InvalidParameterError(
                "control",
                q,
                "a scalar-valued PPoly per input, with extrapolate True or False (not 'periodic')",
            )
        if not np.isfinite(q.c).all():
            raise InvalidParameterError("control", q, "finite polynomial coefficients")
        return (
            np.asarray(q.x, float),
            [np.asarray(q.c[::-1, i], float) for i in range(q.c.shape[1])],
            bool(q.extrapolate),
        )
    if isinstance(q, np.poly1d):
        c = np.asarray(q.coeffs, float)[::-1]
    elif hasattr(q, "convert") and hasattr(q, "coef"):
        c = np.asarray(np.polynomial.Polynomial.cast(q).coef, float)
    elif isinstance(q, Real) and not isinstance(q, bool):
        c = np.array([float(q)])
    else:
        raise InvalidParameterError("control", q, "a number or a numpy/scipy polynomial")
    if not np.isfinite(c).all():
        raise InvalidParameterError("control", q, "finite polynomial coefficients")
    return np.array([-math.inf, math.inf]), [c], True


def _poly_like(v: object) -> bool:
    from scipy.interpolate import BPoly, PPoly

    return (
        isinstance(v, (PiecewisePolynomial, PPoly, BPoly, np.poly1d))
        or (isinstance(v, Real) and not isinstance(v, bool))
        or (hasattr(v, "convert") and hasattr(v, "coef"))
    )


def _law(kind: str, spec: Any) -> PiecewisePolynomial | Callable[..., Any]:
    """Normalise one part of the control into a PolynomialLaw or a callable."""
    n = 2 if kind == "stance" else 1
    if spec is None:
        return PolynomialLaw([0.0] * n)
    if isinstance(spec, PiecewisePolynomial):
        return spec
    if isinstance(spec, (list, tuple)) and all(_poly_like(v) for v in spec):
        return PolynomialLaw(list(spec))
    if _poly_like(spec):
        return PolynomialLaw(spec)
    if callable(spec):
        return spec
    raise InvalidParameterError(
        f"control.{kind}", spec, "a callable law(t, state), a piecewise polynomial or a number"
    )


class ActuatedSLIP:
    """Actuated SLIP with leg-length actuator, hip torque and swing leg, Chen 2020 (1)-(2).

    Parameters
    ----------
    m, k, l0 : float
        Mass [kg], leg stiffness [N/m], leg rest length [m].
    g : float, default 9.81
        Gravity [m/s^2].
    w_max : float, default 2 pi
        Bound on the swing-leg angular speed [rad/s]; the simulator saturates w.
    takeoff : {"vertical_force", "axial_force", "planned"}
        Take-off condition (all with upward vertical velocity):
        Chen 2020's S_TO formula, zero vertical ground force (the condition its
        QP imposes, yddot_2 = -g; the seed's text says "horizontal
        acceleration" but the formula is vertical); zero axial leg force; or
        the end of the planned stance time T_S (``stance_time``).
    collapse_length : float, optional
        Leg length [m] below which a run fails with ``"leg_collapsed"``
        (default 0.05 l0).
    swing_clearance : bool, default True
        The swing foot cannot pass through the ground: touchdown is its first
        downward crossing with the mass descending. False takes Chen 2020's S_TD
        literally (its Xi assumes the first contact at T_F): the foot may pass
        through the ground, and touchdown is any zero of its height, downward
        or upward, with the mass descending.
    rtol, atol : float
        Integrator tolerances (defaults 1e-10, 1e-12).

    Examples
    --------
    >>> leg = ActuatedSLIP(m=80.0, k=11000.0, l0=1.0)
    >>> r = leg.simulate(FlightState.apex(1.02, 4.5, theta=0.52), None, 2.0, stop_at="takeoff")
    >>> r.status, [e.kind for e in r.events]
    ('ok', ['start', 'touchdown', 'takeoff'])
    """

    def __init__(
        self,
        m: float,
        k: float,
        l0: float,
        g: float = 9.81,
        w_max: float = 2 * math.pi,
        takeoff: str = "vertical_force",
        *,
        collapse_length: float | None = None,
        swing_clearance: bool = True,
        rtol: float = 1e-10,
        atol: float = 1e-12,
    ) -> None:
        self.m = check_positive("m", m)
        self.k = check_positive("k", k)
        self.l0 = check_positive("l0", l0)
        self.g = check_positive("g", g)
        self.w_max = check_positive("w_max", w_max)
        self.takeoff = check_choice("takeoff", takeoff, M.TAKEOFF_CONDITIONS)
        self.collapse_length = (
            0.05 * self.l0
            if collapse_length is None
            else check_real(
                "collapse_length", collapse_length, 0.0, self.l0, low_open=True, high_open=True
            )
        )
        self.swing_clearance = bool(swing_clearance)
        self.tolerances = _sim.Tolerances(
            rtol=check_real("rtol", rtol, 1e-14, 1e-2), atol=check_real("atol", atol, 1e-16, 1e-2)
        )
        # The argument as given: replace() rebuilds the default (0.05 l0) for a new l0.
        self._collapse_length_arg = collapse_length

    def replace(self, **changes: float) -> ActuatedSLIP:
        """A copy with some of ``m`` [kg], ``k`` [N/m], ``l0`` [m], ``g`` [m/s^2] changed
        (``w_max``, the take-off condition, the swing clearance and the tolerances kept; the
        default collapse length follows a new ``l0``, an explicit one is checked against it).

        >>> ActuatedSLIP(80.0, 11000.0, 1.0).replace(k=12000.0)
        ActuatedSLIP(m=80, k=12000, l0=1, g=9.81, w_max=6.28319, takeoff='vertical_force')
        """
        args = {"m": self.m, "k": self.k, "l0": self.l0, "g": self.g}
        for name, value in changes.items():
            if name not in args:  # (no b: the actuated leg has no damper, Chen 2020 (1))
                raise InvalidParameterError(name, value, "one of m, k, l0, g")
        args.update(changes)
        new = ActuatedSLIP(
            **args,
            w_max=self.w_max,
            takeoff=self.takeoff,
            collapse_length=self._collapse_length_arg,
            swing_clearance=self.swing_clearance,
            rtol=self.tolerances.rtol,
            atol=self.tolerances.atol,
        )
        new.tolerances = self.tolerances  # also keeps dense_dt
        return new

    def __repr__(self) -> str:
        return (
            f"ActuatedSLIP(m={self.m:g}, k={self.k:g}, l0={self.l0:g}, g={self.g:g}, "
            f"w_max={self.w_max:g}, takeoff={self.takeoff!r})"
        )

    @property
    def params(self) -> np.ndarray:
        """The model parameter vector ``p = (m, k, l0, g)`` of the casadi Functions."""
        return np.array([self.m, self.k, self.l0, self.g])

    @staticmethod
    def functions() -> dict[str, ca.Function]:
        """The model's casadi Functions (:func:`slipoc.models.actuated.functions`)."""
        return M.functions()

    # -- maps --------------------------------------------------------------
    # Every map takes its state through _stance/_flight/_flat (one check of the
    # documented domains) and returns through _finite (no inf or NaN from an overflow).
    def flat_from_state(self, state: StanceState, u: npt.ArrayLike = (0.0, 0.0)) -> FlatOutputs:
        """Chen 2020 (6): flat outputs of a stance state under inputs ``u = (u1, u2)``.

        Raises :class:`~slipoc.errors.InvalidParameterError` for a state outside
        :class:`StanceState`'s domain, ``u`` not two finite numbers, or a result
        too large for a float (here and in every map below).
        """
        s = check_stance("state", state)
        y, yd, ydd = M.functions()["flat_from_state"](
            s.seed(), check_vector("u", u, 2), self.params
        )
        out = check_finite("flat_from_state", state, ca.vertcat(y, yd, ydd).full())
        return FlatOutputs(*(float(v) for v in out))

    def state_from_flat(self, flat: FlatOutputs, foot_x: float = 0.0) -> FlatInverse:
        """Chen 2020 (7)-(8): stance state (foot at ``foot_x`` [m]) and inputs from flat outputs.

        ``flat`` must be a :class:`FlatOutputs` of finite numbers with the mass
        above the foot (``y2 > 0``).
        """
        v = check_flat("flat", flat)
        foot = check_real("foot_x", foot_x)
        xs, u = M.functions()["state_from_flat"](v[0:2], v[2:4], v[4:6], self.params)
        out = check_finite("state_from_flat", flat, ca.vertcat(xs, u).full(), "flat")
        th = float(M.theta_to_slipoc(float(out[0])))
        return FlatInverse(
            StanceState(th, float(out[1]), float(out[2]), float(out[3]), foot),
            StanceInput(float(out[4]), float(out[5])),
        )

    def to_stance(self, state: FlightState, foot_x: float | None = None) -> StanceState:
        """Chen 2020 Gamma_fs (corrected): the stance state of a flight state.

        ``foot_x`` [m] defaults to where the swing foot is (``x + l0 sin(theta)``).
        """
        xf = check_flight("state", state).seed()
        if foot_x is None:
            foot = float(M.functions()["foot"](xf, self.params)[0])
        else:
            foot = check_real("foot_x", foot_x)
        xs = check_finite(
            "to_stance", state, np.asarray(M.functions()["to_stance"](xf, foot)).ravel()
        )
        return StanceState(
            float(M.theta_to_slipoc(float(xs[0]))), float(xs[1]), float(xs[2]), float(xs[3]), foot
        )

    def to_flight(self, state: StanceState) -> FlightState:
        """Chen 2020 Gamma_sf: the flight state (swing angle = stance angle) of a stance state."""
        s = check_stance("state", state)
        xf = check_finite(
            "to_flight", state, np.asarray(M.functions()["to_flight"](s.seed(), s.foot_x)).ravel()
        )
        return FlightState(
            float(xf[0]),
            float(xf[2]),
            float(xf[1]),
            float(xf[3]),
            float(M.theta_to_slipoc(float(xf[4]))),
        )

    def energy(self, state: StanceState | FlightState, u: npt.ArrayLike = (0.0, 0.0)) -> float:
        """Mechanical energy [J]; in stance with the spring term ``k/2 (l0 + u1 - l)^2``.

        ``u`` (two finite numbers) is read in stance only.
        """
        f = M.functions()
        if isinstance(state, StanceState):
            e = f["stance_energy"](
                check_stance("state", state).seed(), check_vector("u", u, 2), self.params
            )
        elif isinstance(state, FlightState):
            e = f["flight_energy"](check_flight("state", state).seed(), self.params)
        else:
            raise InvalidParameterError("state", state, "a StanceState or a FlightState")
        return float(check_finite("energy", state, np.asarray(e).ravel())[0])

    def flat_plan(
        self, y1: npt.ArrayLike, y2: npt.ArrayLike, t0: float | None = None
    ) -> Callable[[LawValue, StanceView], tuple[LawValue, LawValue]]:
        """A stance law tracking polynomial flat outputs, Chen 2020 (12) with (7)-(8).

        ``y1, y2``: ascending power-series coefficients (at least one finite
        number each) of the foot-to-mass vector [m] in ``tau = t - t0`` [s], or
        in the time since touchdown when ``t0`` is None. Returns
        ``law(t, s) -> (u1, u2)``, open loop, usable in both modes (it is built
        from casadi operations).
        """
        c = [np.asarray(check_vector(n, a, None), float) for n, a in (("y1", y1), ("y2", y2))]
        t0 = None if t0 is None else check_real("t0", t0)
        d = [
            [q, np.polynomial.polynomial.polyder(q, 1), np.polynomial.polynomial.polyder(q, 2)]
            for q in c
        ]
        F, p = M.functions()["state_from_flat"], self.params

        def horner(coef: FloatArray, tau: LawValue) -> LawValue:
            acc: LawValue = 0.0
            for a in coef[::-1]:
                acc = acc * tau + float(a)
            return acc

        def law(t: LawValue, s: StanceView) -> tuple[LawValue, LawValue]:
            tau = s.t_phase if t0 is None else t - t0
            y, yd, ydd = ([horner(d[j][i], tau) for j in range(2)] for i in range(3))
            u = F(_cat(y), _cat(yd), _cat(ydd), p)[1]
            return u[0], u[1]

        return law

    # -- simulation ----------------------------------------------------------
    def simulate(
        self,
        initial_state: FlightState | StanceState | dict[str, float],
        control: Any = None,
        t_final: float = 10.0,
        *,
        mode: str = "exact",
        control_period: float = 1e-3,
        stance_time: float | Callable[..., float] | None = None,
        takeoff: str | None = None,
        dense: bool = False,
        stop_at: str | None = None,
        stop_count: int = 1,
        max_events: int = 10_000,
        on_apex: Callable[[Any], float] | None = None,
    ) -> ActuatedRunResult:
        """Simulate the hybrid model from ``t = 0`` under ``control``.

        Parameters
        ----------
        initial_state : FlightState, StanceState or dict
            Where the run starts; a dict ``{"apex_height", "apex_speed",
            "theta"}`` is an apex (x = 0), other dicts are the fields of one
            of the two states.
        control : see the module docstring
            Stance and flight laws (None: zero inputs throughout).
        t_final : float
            End time [s].
        mode : {"exact", "zoh"}
            Honour the laws to integration accuracy, or sample-and-hold them
            every ``control_period`` [s] (default 1e-3, Chen 2020's 1 kHz); in
            ``"zoh"`` at most :data:`slipoc.sim.actuated.MAX_CONTROL_SAMPLES`
            samples: ``t_final / control_period`` may not exceed it.
        stance_time : float or callable, optional
            Planned stance time T_S [s] for ``takeoff="planned"``, or
            ``stance_time(t_td, s)`` called at each touchdown; the control's
            own ``stance_time`` takes precedence.
        takeoff : str, optional
            Override the model's take-off condition for this run.
        dense : bool
            Also return dense samples (``result.trajectory``).
        stop_at : {"touchdown", "takeoff", "apex"}, optional
            End the run (status "ok") at the ``stop_count``-th such event
            (an integer >= 1).
        max_events : int
            Guard against chattering laws (status ``"too_many_events"``), >= 1.
        on_apex : callable, optional
            ``on_apex(event) -> dv``, called at every apex the run continues from
            (not the one ``stop_at`` ends on) with its
            :class:`~slipoc.sim.actuated.ActuatedEvent`: the horizontal speed
            changes by ``dv`` [m/s] there and the run continues in the same
            integration (the closed loop of :mod:`slipoc.closed_loop` decides
            here); raising :class:`~slipoc.sim.actuated.ApexStop` ends the run
            with ``"control_failed"``.

        Returns
        -------
        ActuatedRunResult
            Never raises for a gait failure: see ``result.status``. A law or a
            stance-time callable that raises, or returns a non-finite number,
            ends the run with ``"control_failed"`` (the exception in
            ``result.error``).

        Raises
        ------
        InvalidParameterError
            An argument outside the above (a state outside
            :class:`StanceState`'s or :class:`FlightState`'s domain, a dict
            with other keys, a law that returns something other than numbers,
            in ``"exact"`` mode a law casadi cannot trace).
        """
        tf = check_positive("t_final", t_final)
        mode = check_choice("mode", mode, ("exact", "zoh"))
        period = check_positive("control_period", control_period)
        if mode == "zoh" and tf / period > _sim.MAX_CONTROL_SAMPLES:
            # Each sample is one integration segment: bound the work up front.
            raise InvalidParameterError(
                "control_period",
                control_period,
                f"at least t_final / {_sim.MAX_CONTROL_SAMPLES:,} = "
                f"{tf / _sim.MAX_CONTROL_SAMPLES:.3g} s in mode='zoh' (at most "
                f"{_sim.MAX_CONTROL_SAMPLES:,} control samples per run)",
            )
        takeoff = (
            self.takeoff
            if takeoff is None
            else check_choice("takeoff", takeoff, M.TAKEOFF_CONDITIONS)
        )
        if stop_at is not None:
            check_choice("stop_at", stop_at, ("touchdown", "takeoff", "apex"))
        for name, v in (("stop_count", stop_count), ("max_events", max_events)):
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise InvalidParameterError(name, v, "an integer >= 1")
        kind, x0, foot = self._initial(initial_state)
        stance, flight, ts = self._split(control)
        ts = stance_time if ts is None else ts
        if takeoff == "planned":
            if ts is None:
                raise InvalidParameterError(
                    "stance_time",
                    None,
                    "a planned stance time T_S (a positive number or a "
                    "callable) for takeoff='planned'",
                )
            if not callable(ts):
                ts = check_positive("stance_time", ts)
        return _sim.simulate(
            self.params,
            kind,
            x0,
            _law("stance", stance),
            _law("flight", flight),
            tf,
            foot_x=foot,
            takeoff=takeoff,
            mode=mode,
            control_period=period,
            stance_time=ts,
            collapse_length=self.collapse_length,
            w_max=self.w_max,
            tolerances=self.tolerances,
            dense=dense,
            stop_at=stop_at,
            stop_count=stop_count,
            max_events=max_events,
            swing_clearance=self.swing_clearance,
            on_apex=on_apex,
        )

    def _initial(self, s: Any) -> tuple[str, FloatArray, float]:
        if isinstance(s, dict):
            s = state_from_dict(s)
        if isinstance(s, StanceState):
            s = check_stance("initial_state", s, self.collapse_length)
            return "stance", s.seed(), s.foot_x
        if isinstance(s, FlightState):
            return "flight", check_flight("initial_state", s).seed(), 0.0
        raise InvalidParameterError("initial_state", s, "a FlightState, a StanceState or a dict")

    @staticmethod
    def _split(control: Any) -> tuple[Any, Any, Any]:
        if control is None:
            return None, None, None
        if isinstance(control, dict):
            unknown = set(control) - {"stance", "flight", "stance_time"}
            if unknown:
                raise InvalidParameterError(
                    "control", sorted(unknown)[0], "a key among 'stance', 'flight', 'stance_time'"
                )
            return control.get("stance"), control.get("flight"), control.get("stance_time")
        if isinstance(control, tuple) and len(control) == 2:
            return control[0], control[1], None
        if hasattr(control, "stance") or hasattr(control, "flight"):
            return (
                getattr(control, "stance", None),
                getattr(control, "flight", None),
                getattr(control, "stance_time", None),
            )
        raise InvalidParameterError(
            "control", control, "an object with .stance/.flight, a dict or a (stance, flight) pair"
        )


def _cat(vals: Sequence[LawValue]) -> ca.SX:
    return ca.vertcat(*vals)
