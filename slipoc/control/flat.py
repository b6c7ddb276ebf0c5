"""Flat-output QP control of the actuated SLIP (Chen 2020 s.III-C), on the exact model.

The controller couples the stance QP (:class:`~slipoc.ocp.flat_qp.StanceQP`,
Chen 2020 (14)) and the flight optimisation
(:class:`~slipoc.control.flight.FlightPlanner`, Chen 2020 (18)-(19)) to the
hybrid simulator through :class:`~slipoc.sim.actuated_laws.ScheduledLaw`:

* ``mode="event"``: plan at each phase start, i.e. at touchdown (stance QP)
  and take-off (flight), and at the initial state; the plan runs until the
  next event (Chen 2020: "solve ... only at each touch down or take
  off event"). Default ``sim_mode="exact"``: the plan's inputs
  ``u = psi(y, yddot_plan(t))`` (Chen 2020 (8), ``tracking``) are honoured to
  integration accuracy, so the take-off event (zero vertical ground force,
  ``yddot_2 = -g``) fires at the planned T_S.
* ``mode="receding"``: re-plan every ``1 / rate`` s (Chen 2020: 20 Hz) from
  the measured state, inputs applied at ``1 / control_period`` (1 kHz) with
  a zero-order hold (``sim_mode="zoh"``). A stance re-plan starts from the
  inputs applied at that instant, so the inputs stay continuous.

Measurements: ``noise`` adds i.i.d. uniform noise in ``[-noise, noise]``
[m/s] to both measured speeds at every plan (Chen 2020 s.IV-B), from a seeded
generator (reproducible). Positions are exact.

Choices the seed leaves open (docs/flat-qp.md):

* desired take-off state: the liftoff of the passive periodic gait through
  the target apex (lossless SLIP, neutral touchdown angle);
* after the planned T_S (if the take-off has not fired, e.g. under ZOH) the
  flat outputs continue on their second-order Taylor expansion with the
  vertical acceleration falling at ``overrun_jerk`` [m/s^3], so the vertical
  force crosses zero and the leg lifts off;
* ``saturate``: applied inputs are clipped to ``|u1| <= u1_max``,
  ``|u2| <= u2_max`` (the actuators cannot do more, whatever the plan);
* if the constrained QP is infeasible the penalty form is solved instead
  (``fallback``); if that fails too, the previous plan is kept (a stance
  re-plan) or the leg goes passive (u = 0) / keeps its swing speed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, TypedDict

import casadi as ca
import numpy as np

from .._deprecation import deprecated_alias
from ..codegen import FastCall
from ..errors import InvalidParameterError, SolveError
from ..models import actuated as M
from ..ocp.flat_qp import FlatQPOptions, StancePlan, StanceQP
from ..options import Array, Count, Flag, Number, Refusals, Schema, Table, Text, documented, param
from ..sim.actuated import ActuatedRunResult
from ..sim.actuated_laws import FlightView, ScheduledLaw, StanceView
from .flight import FlightPlan, FlightPlanner

if TYPE_CHECKING:
    from ..actuated_slip import ActuatedSLIP, FlightState, StanceState

__all__ = [
    "FlatControlOptions",
    "FlatController",
    "FlatRun",
    "desired_takeoff",
    "CHEN2020",
    "SEED003",
    "chen2020_touchdown",
    "seed003_touchdown",
]


class Case(TypedDict):
    """A model and its desired apex: m [kg], k [N/m], l0 [m], g [m/s^2], (height, speed)."""

    m: float
    k: float
    l0: float
    g: float
    target_apex: tuple[float, float]


#: Chen 2020 s.IV's case: mass [kg], stiffness [N/m], rest length [m], desired apex (m, m/s).
CHEN2020: Case = {"m": 80.0, "k": 11000.0, "l0": 1.0, "g": 9.81, "target_apex": (1.02, 4.5)}
#: Deprecated name of :data:`CHEN2020` (an internal label of Chen 2020; removed next release).
SEED003 = CHEN2020


def chen2020_touchdown(
    apex_height: float = 1.02, apex_speed: float = 4.5, angle_offset: float = 0.0
) -> np.ndarray:
    """Chen 2020 stance state ``(theta_s, thetadot, l, ldot)`` at the touchdown of the passive
    SLIP from an apex with the neutral angle plus ``angle_offset`` [rad] (tests, benchmarks)."""
    from ..slip import SLIP

    c = CHEN2020
    leg = SLIP(c["m"], c["k"], c["l0"], 0.0, c["g"])
    th = leg.neutral_angle(apex_height, apex_speed) + angle_offset
    s = leg.stride(apex_height, apex_speed, th)
    td = s.touchdown
    if td is None:  # the stride failed before touchdown (e.g. an apex below it)
        raise SolveError(f"the passive stride from this apex has no touchdown: {s.reason}")
    return np.array([float(M.theta_from_slipoc(th)), td.thetadot, td.r, td.rdot])


#: Deprecated alias (the old name carried an internal label of Chen 2020).
seed003_touchdown = deprecated_alias(chen2020_touchdown, "seed003_touchdown")


_POS = Number(0.0, low_open=True)


@documented
@dataclass(frozen=True, kw_only=True)
class FlatControlOptions(Schema):
    """Options of :class:`FlatController` (SI units); the flat studies take theirs from here."""

    qp: FlatQPOptions = param(
        "The stance QP (default: the QP's defaults with two linearisations of the input "
        "limits; the flight optimisation's value function V_S uses one, for speed).",
        Table(FlatQPOptions),
        FlatQPOptions(linearization_iterations=2),
    )
    mode: str = param(
        'Flat controller: "event" (plan at touchdown and take-off only) or "receding" '
        "(re-plan at rate).",
        Text(("event", "receding")),
        "event",
    )
    rate: float = param(
        "Re-planning rate of the receding mode (Chen 2020: 20 Hz).", _POS, 20.0, unit="Hz"
    )
    sim_mode: str | None = param(
        'How the simulator applies the inputs: "exact" or "zoh" (none: "exact" for the '
        'event mode, "zoh" for the receding one).',
        Text(("exact", "zoh")),
        None,
    )
    control_period: float = param(
        "Zero-order-hold period (Chen 2020: 1 kHz).",
        Number(0.0, 0.1, low_open=True),
        1e-3,
        unit="s",
    )
    target_apex: tuple = param(
        "Desired apex [height, speed] that defines the take-off target.",
        Array(_POS),
        (1.02, 4.5),
        unit="m, m/s",
    )
    w_max: float = param(
        "Flight optimisation: bound on the swing-leg angular speed (FlightPlanner).",
        _POS,
        2 * math.pi,
        unit="rad/s",
    )
    w_weight: float = param(
        "Flight optimisation: running cost w_weight w^2 (Chen 2020's c(x_f, w)).",
        Number(0.0),
        0.0,
        unit="1/(rad^2 s)",
    )
    n_grid: int = param(
        "Flight optimisation: admissible touchdown angles scanned before the refinement.",
        Count(1000),
        10,
    )
    saturate: bool = param(
        "Clip the applied inputs to |u1| <= u1_max, |u2| <= u2_max.", Flag(), True
    )
    fallback: bool = param(
        "Solve the penalty form when the constrained QP is infeasible.", Flag(), True
    )
    overrun_jerk: float = param(
        "Fall rate of the vertical acceleration after the planned T_S (module docstring).",
        _POS,
        1000.0,
        unit="m/s^3",
    )
    tracking: str = param(
        'Stance inputs u = psi(y_measured, yddot_plan(t)) ("flat": the actual flat '
        'accelerations are the planned ones) or Chen 2020\'s open loop ("open_loop": '
        "u = psi(y_plan(t), yddot_plan(t))); identical on an undisturbed plan.",
        Text(("flat", "open_loop")),
        "flat",
    )
    noise: float = param(
        "Bound of the uniform noise on both measured speeds.", Number(0.0), 0.0, unit="m/s"
    )
    seed: int = param("Seed of the noise generator.", Number(0, 2**63, integer=True), 0)

    def _cross(self) -> Refusals:
        if len(self.target_apex) != 2:
            yield ("target_apex",), f"must be [height, speed]; got {len(self.target_apex)} values"

    @property
    def simulation_mode(self) -> str:
        return self.sim_mode or ("exact" if self.mode == "event" else "zoh")


def desired_takeoff(
    m: float, k: float, l0: float, g: float, apex_height: float, apex_speed: float
) -> tuple[np.ndarray, float]:
    """Take-off flat state ``(y1, y1dot, y2, y2dot)`` of the passive periodic gait.

    The lossless SLIP's neutral (symmetric) touchdown angle at the apex makes
    it periodic; its exact liftoff relative to the foot is the target.
    """
    from ..slip import SLIP

    leg = SLIP(m, k, l0, 0.0, g)
    th = leg.neutral_angle(apex_height, apex_speed)
    s = leg.stride(apex_height, apex_speed, th)
    lo = s.liftoff
    if lo is None:  # the stride failed before liftoff
        raise SolveError(f"the passive stride from the target apex has no liftoff: {s.reason}")
    return np.array([lo.x - s.foot_x, lo.dx, lo.y, lo.dy]), th


@dataclass
class FlatRun:
    """A controlled run: the simulator's result plus the controller's log.

    ``apex`` the apex sequence (the initial apex first) as dicts ``t, x, y,
    dx, dy``; ``plans`` one record per plan (phase, time, status, timings,
    iterations, horizon, touchdown angle); ``solver`` summary statistics.
    """

    status: str
    reason: str
    result: ActuatedRunResult
    apex: list[dict[str, float]]
    plans: list[dict[str, Any]]
    solver: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class _StanceLaw(ScheduledLaw):
    kind = "stance"
    _last: np.ndarray | None  # the current plan's block (set by update, cleared by run)

    def __init__(self, ctl: FlatController) -> None:
        self.ctl = ctl
        self.n = ctl.qp.n
        self.n_params = 3 + 2 * self.n  # (active, t_start, T, coefficients of y1, y2)
        self._psi = FastCall(M.functions()["state_from_flat"])

    def expression(self, t: ca.SX, view: StanceView, c: ca.SX) -> tuple[ca.SX, ca.SX]:
        ctl, n = self.ctl, self.n
        tau = t - c[1]
        T = c[2]
        tc = ca.fmin(tau, T)
        d = ca.fmax(tau - T, 0)
        B = ctl.qp.basis.symbolic(tc, T)
        a = [c[3 : 3 + n], c[3 + n : 3 + 2 * n]]
        y, yd, ydd = (
            [sum(B[o][i] * a[j][i] for i in range(n)) for j in range(2)] for o in range(3)
        )
        if ctl.o.tracking == "flat":
            # The measured leg vector with the planned accelerations: (6) makes the actual
            # flat accelerations equal the planned ones whatever the state, so the vertical
            # force reaches zero at T exactly (positions are measured without noise).
            yy = ca.vertcat(view.x - view.foot_x, view.y)
        else:  # past T: the second-order Taylor continuation of the plan
            yy = ca.vertcat(*[y[j] + yd[j] * d + 0.5 * ydd[j] * d**2 for j in range(2)])
        # Past T the vertical acceleration keeps falling, so the vertical force crosses zero.
        aa = ca.vertcat(ydd[0], ydd[1] - ctl.o.overrun_jerk * d)
        _, u = M.state_from_flat(yy, ca.SX(2, 1), aa, ctl.p)
        u = c[0] * u
        if ctl.o.saturate:
            lim = (ctl.o.qp.u1_max, ctl.o.qp.u2_max)
            u = ca.vertcat(*[ca.fmin(ca.fmax(u[i], -lim[i]), lim[i]) for i in range(2)])
        return u[0], u[1]

    def current_input(self, t: float, view: StanceView) -> np.ndarray:
        """The input the current plan applies at t in state ``view`` (after saturation)."""
        c = getattr(self, "_last", None)
        if c is None or c[0] == 0.0:
            return np.zeros(2)
        tau = min(max(t - c[1], 0.0), c[2])
        basis, n = self.ctl.qp.basis, self.n
        co = c[3:].reshape(2, n)
        y, yd, ydd = (basis.matrix([tau], o, c[2])[0] @ co.T for o in range(3))
        if self.ctl.o.tracking == "flat":
            y = np.array([view.x - view.foot_x, view.y])
        u = self._psi(y, yd, ydd, self.ctl.p)[1].copy()
        if self.ctl.o.saturate:
            lim = np.array([self.ctl.o.qp.u1_max, self.ctl.o.qp.u2_max])
            u = np.clip(u, -lim, lim)
        return u

    def update(self, t: float, view: StanceView) -> tuple[np.ndarray, float]:
        ctl = self.ctl
        start = view.t_phase == 0.0
        u0 = np.zeros(2) if start else self.current_input(t, view)
        dx, dy = ctl.measure(view.dx, view.dy)
        xf = np.array([view.x, dx, view.y, dy, view.theta_s])
        xs = ctl.to_stance(xf, view.foot_x)[0].copy()
        plan = ctl.qp.plan(xs, u0)
        used = "qp"
        if not plan.ok and ctl.qp_soft is not None:
            plan = ctl.qp_soft.plan(xs, u0)
            used = "qp_penalty"
        ctl.log("stance", t, plan, used=used)
        t_next = math.inf if ctl.o.mode == "event" else t + 1.0 / ctl.o.rate
        if plan.ok:
            c = np.concatenate([[1.0, t, plan.T], plan.coefs.ravel()])
        elif not start and (last := getattr(self, "_last", None)) is not None:
            c = last  # keep the previous plan
        else:
            c = np.concatenate([[0.0, t, 1.0], np.zeros(2 * self.n)])  # passive
        self._last = c
        return c, t_next


class _FlightLaw(ScheduledLaw):
    kind = "flight"
    n_params = 2  # (w, theta_f)

    def __init__(self, ctl: FlatController) -> None:
        self.ctl = ctl
        self.w, self.theta_f = 0.0, math.nan
        self.decided = False  # the next phase-start update keeps (w, theta_f)

    def expression(self, t: ca.SX, view: FlightView, c: ca.SX) -> ca.SX:
        # Chen 2020 (19): constant w until the leg reaches theta_f, then hold it there (a
        # longer flight than planned, e.g. after an unseen disturbance, must not keep
        # swinging the leg).
        return ca.if_else(c[0] * (c[1] - view.theta_s) > 0, c[0], 0)

    def update(self, t: float, view: FlightView) -> tuple[np.ndarray, float]:
        ctl = self.ctl
        t_next = math.inf if ctl.o.mode == "event" else t + 1.0 / ctl.o.rate
        if self.decided:  # planned at the apex by the closed loop (slipoc.closed_loop.FlatQP)
            self.decided = False
            return np.array([self.w, self.theta_f]), t_next
        if ctl.planning_state is not None:  # a disturbance the controller did not see
            xf = ctl.planning_state
            ctl.planning_state = None
        else:
            dx, dy = ctl.measure(view.dx, view.dy)
            xf = np.array([view.x, dx, view.y, dy, view.theta_s])
        self.plan(t, xf, view.theta_s)
        return np.array([self.w, self.theta_f]), t_next

    def plan(self, t: float, xf: np.ndarray, theta_s: float) -> FlightPlan:
        """Chen 2020 (18)-(19) from the measured flight state ``xf`` at ``t`` [s]: sets the
        swing speed ``w`` and the target angle ``theta_f`` (kept, or the leg held at
        ``theta_s``, if the optimisation fails)."""
        ctl = self.ctl
        plan = ctl.planner.plan(xf)
        used = "planner"
        if not plan.ok and plan.rejected_early_strike:
            # Every reachable angle strikes early (a low flight): plan without the check
            # and let the stance QP start from wherever the foot lands.
            plan = ctl.planner.plan(xf, strike_check=False)
            used = "planner_strike_allowed"
        ctl.log("flight", t, plan, used=used)
        if plan.ok:
            self.w, self.theta_f = plan.w, plan.theta_f
        elif not math.isfinite(self.theta_f):
            self.theta_f = theta_s
        return plan


def _check_leg(leg: Any, o: FlatControlOptions, name: str = "leg") -> None:
    """Refuse a leg the controller would silently run differently from what it says: it
    plans Chen 2020's vertical-force take-off (S_TO, the stance QP's terminal condition) and
    runs its plant with it, and it plans the swing with ``o.w_max``."""
    if getattr(leg, "takeoff", "vertical_force") != "vertical_force":
        raise InvalidParameterError(
            f"{name}.takeoff",
            leg.takeoff,
            '"vertical_force": the flat-QP controller plans and runs Chen 2020\'s '
            "vertical-force take-off (S_TO)",
        )
    if getattr(leg, "w_max", o.w_max) != o.w_max:
        raise InvalidParameterError(
            f"{name}.w_max",
            leg.w_max,
            f"the options' w_max = {o.w_max:g} rad/s the flight plan is bounded by (set "
            "FlatControlOptions(w_max=leg.w_max))",
        )


class FlatController:
    """Chen 2020's flatness-based controller for an :class:`~slipoc.ActuatedSLIP`.

    Examples
    --------
    >>> from slipoc.actuated_slip import ActuatedSLIP, FlightState
    >>> leg = ActuatedSLIP(m=80.0, k=11000.0, l0=1.0)
    >>> ctl = FlatController(leg)
    >>> run = ctl.run(FlightState.apex(1.02, 4.5, theta=0.3), n_strides=1)
    >>> run.status, round(run.apex[-1]["y"], 2), round(run.apex[-1]["dx"], 2)
    ('ok', 1.02, 4.5)
    """

    def __init__(self, leg: ActuatedSLIP, options: FlatControlOptions | None = None) -> None:
        self.leg = leg
        self.o = o = options or FlatControlOptions()
        _check_leg(leg, o)
        self.p = leg.params
        m, k, l0, g = self.p
        self.target, self.neutral_angle = desired_takeoff(m, k, l0, g, *o.target_apex)
        self.qp = StanceQP(self.p, self.target, o.qp)
        self.qp_soft = (
            StanceQP(self.p, self.target, replace(o.qp, limits="penalty"))
            if o.fallback and o.qp.limits == "constraints"
            else None
        )
        self.qp_value = StanceQP(self.p, self.target, replace(o.qp, linearization_iterations=1))
        self.planner = FlightPlanner(
            self.qp_value,
            o.w_max,
            o.w_weight,
            o.n_grid,
            strike_check=getattr(leg, "swing_clearance", True),
        )
        self.to_stance = FastCall(M.functions()["to_stance"])
        self.stance = _StanceLaw(self)
        self.flight = _FlightLaw(self)
        self.planning_state: np.ndarray | None = None
        self.plans: list[dict[str, Any]] = []
        self.rng = np.random.default_rng(o.seed)
        #: How the speeds are measured at each plan, if not by ``noise``: a closed loop's
        #: sensor (its MeasurementNoise, slipoc.closed_loop), ``(dx, dy) -> (dx, dy)``.
        self.sensor: Callable[[float, float], tuple[float, float]] | None = None

    def measure(self, dx: float, dy: float) -> tuple[float, float]:
        """The measured speeds: true ones plus the seeded uniform noise (or the sensor's)."""
        if self.sensor is not None:
            return self.sensor(dx, dy)
        if self.o.noise <= 0.0:
            return dx, dy
        n = self.rng.uniform(-self.o.noise, self.o.noise, 2)
        return dx + n[0], dy + n[1]

    def log(self, phase: str, t: float, plan: StancePlan | FlightPlan, **extra: Any) -> None:
        rec: dict[str, Any] = {"phase": phase, "t": float(t), "status": plan.status}
        if isinstance(plan, StancePlan):  # phase "stance" (a FlightPlan for "flight")
            rec.update(
                T=plan.T,
                iterations=plan.iterations,
                objective=plan.objective,
                violation=plan.violation,
                **{f"time_{k}": v for k, v in plan.timings.items()},
            )
        else:
            rec.update(
                theta_f=plan.theta_f,
                touchdown_angle=plan.touchdown_angle if plan.ok else math.nan,
                w=plan.w,
                T_F=plan.T_F,
                value=plan.value,
                evaluations=plan.evaluations,
                rejected_early_strike=plan.rejected_early_strike,
                time_total=plan.wall_time,
            )
        rec.update(extra)
        self.plans.append(rec)

    def run(
        self,
        initial_state: FlightState | StanceState | dict[str, float],
        n_strides: int = 8,
        *,
        t_final: float | None = None,
        planning_state: FlightState | np.ndarray | None = None,
        dense: bool = False,
    ) -> FlatRun:
        """Run the controlled model for ``n_strides`` apexes (or until ``t_final``).

        ``planning_state``: a :class:`~slipoc.actuated_slip.FlightState` the
        first flight plan is made from instead of the true initial state
        (Chen 2020 Fig. 4b, a disturbance just after the apex the plan saw).
        """
        from ..actuated_slip import FlightState

        self.reset()
        self.planning_state = (
            planning_state.seed() if isinstance(planning_state, FlightState) else planning_state
        )
        res = self.simulate(self.leg, initial_state, n_strides, t_final=t_final, dense=dense)
        return self.summarise(res)

    def reset(self) -> None:
        """Forget the run so far: plans, the noise generator, the current stance and flight
        plans, the sensor, and the QP solvers' state (:meth:`StanceQP.reset`: a run's plans
        do not depend on the runs before it)."""
        for qp in (self.qp, self.qp_soft, self.qp_value):
            if qp is not None:
                qp.reset()
        self.plans = []
        self.rng = np.random.default_rng(self.o.seed)
        self.stance._last = None
        self.flight.w, self.flight.theta_f = 0.0, math.nan
        self.flight.decided = False
        self.planning_state = None
        self.sensor = None

    def simulate(
        self,
        plant: ActuatedSLIP,
        initial_state: FlightState | StanceState | dict[str, float],
        n_strides: int,
        *,
        t_final: float | None = None,
        dense: bool = False,
        on_apex: Callable[[Any], float] | None = None,
    ) -> ActuatedRunResult:
        """``plant`` (this controller's leg, or another: a mismatch) run under this
        controller's laws for ``n_strides`` apexes (or until ``t_final`` [s])."""
        tf = t_final if t_final is not None else 2.0 * n_strides + 2.0
        if plant is not self.leg:
            _check_leg(plant, self.o, "plant")
        return plant.simulate(
            initial_state,
            self,
            tf,
            mode=self.o.simulation_mode,
            control_period=self.o.control_period,
            takeoff="vertical_force",
            dense=dense,
            stop_at=None if t_final is not None else "apex",
            stop_count=n_strides,
            max_events=50 * n_strides + 50,
            on_apex=on_apex,
        )

    def summarise(self, res: ActuatedRunResult) -> FlatRun:
        """The :class:`FlatRun` of a simulation under this controller (its plans so far)."""
        status, reason = res.status, res.reason
        back = [e for e in res.apexes if e.dx <= 0.0]
        if status == "ok" and back:
            status, reason = "moved_backward", f"apex at t = {back[0].t:.4g} s has dx <= 0"
        first = res.events[0]
        apex = [{"t": first.t, "x": first.x, "y": first.y, "dx": first.dx, "dy": first.dy}]
        apex += [{"t": e.t, "x": e.x, "y": e.y, "dx": e.dx, "dy": e.dy} for e in res.apexes]
        st = [r for r in self.plans if r["phase"] == "stance"]
        fl = [r for r in self.plans if r["phase"] == "flight"]
        tot = np.array([r.get("time_total", math.nan) for r in st]) if st else np.zeros(0)
        solver = {
            "stance_plans": len(st),
            "flight_plans": len(fl),
            "stance_failed": sum(r["status"] != "ok" for r in st),
            "flight_failed": sum(r["status"] != "ok" for r in fl),
            "stance_replan_time_median": float(np.median(tot)) if tot.size else None,
            "stance_iterations_max": max((r["iterations"] for r in st), default=0),
            "flight_time_median": float(np.median([r["time_total"] for r in fl])) if fl else None,
            "qp_solver": self.o.qp.solver,
        }
        return FlatRun(status, reason, res, apex, list(self.plans), solver)
