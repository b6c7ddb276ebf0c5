"""The actuated SLIP of Chen 2020 in the gait OCP: flight, actuated stance, take-off.

A stride from apex i to apex i + 1 (slipoc's world frame, ground at height h,
angles from the vertical, foot ahead positive; Chen 2020's own coordinates
inside :mod:`slipoc.models.actuated`)::

    descent (closed form):  the foot reaches the ground at theta_i:
                            t_d = sqrt(2 (y_i - h - l0 cos(theta_i)) / g)
    swing (Chen 2020 Remark 1):  |theta_i - theta_lo,i-1| <= w_max (t_up,i-1 + t_d,i)
                            (the swing leg turns at most at w_max during the flight)
    touchdown (Chen 2020 Gamma_fs, corrected):  l = l0, the stance state from the velocity
    stance, Chen 2020 (1):  n intervals of T_s / n with the leg actuator u1 [m] and the
                            hip torque u2 [N m] held on each (a zero-order hold, as a
                            robot's control loop applies them); one DOP853 (or RK4) step
                            per interval; a shooting node at every interval boundary
    take-off (selectable):  "vertical_force": the vertical ground force is zero
                            (Chen 2020 S_TO), "axial_force": the leg force k (l0 - l + u1)
                            is zero, "planned": the free stance time T_s ends it;
                            always with the mass rising
    ascent (closed form):   the apex after the ballistic flight from take-off

Along stance (at every node): the ground reaction (axial spring force plus the hip
torque's normal force u2 / l, :func:`slipoc.models.actuated.ground_reaction`) pushes
(``F_y >= 0``), inside a friction cone ``|F_x| <= mu F_y`` when ``friction`` is given (on
both sides of every switch of the held inputs and at points inside each interval),
and the leg is longer than its collapse length. The handles: ``inputs[i]`` has
``touchdown_angle`` [rad], ``leg_actuator`` and ``hip_torque`` (n values each);
``ocp.leg_force(i)`` is the axial force [N] at the stance nodes, ``ocp.ground_reaction(i)``
its ``x``/``y`` components with the hip torque's part, ``ocp.stance_times(i)`` their
times; :func:`actuator_work` is the positive work of both actuators.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from ...errors import InvalidParameterError
from ...models import actuated as A
from ...sim.engine import dop853_step
from .phases import StrideNodes
from .quantities import EVENT_FIELDS, Handle

__all__ = [
    "ActuatedFamily",
    "ActuatedStride",
    "Hopper",
    "friction_cone",
    "cone_forces",
    "stance_cone_forces",
    "actuator_work",
    "takeoff_spring_energy",
]

#: Durations every actuated stride names (``ocp.duration(i, phase)``) [s].
PHASES = ("descent", "stance", "ascent", "stride")


@dataclass(frozen=True)
class Hopper:
    """The actuated leg's constants (from a ``slipoc.ActuatedSLIP``) and the OCP's limits."""

    m: float
    k: float
    l0: float
    g: float
    l_min: float
    w_max: float
    u1_max: float
    u2_max: float
    clearance: float
    phase_time: tuple[float, float]
    n: int
    integrator: str

    @property
    def p(self) -> ca.DM:
        """Chen 2020's parameter vector ``(m, k, l0, g)`` (models/actuated)."""
        return ca.DM([self.m, self.k, self.l0, self.g])


def _rk4(f: Any, x: ca.SX, p: Any, h: Any) -> ca.SX:
    k1 = f(x, p)
    k2 = f(x + h / 2 * k1, p)
    k3 = f(x + h / 2 * k2, p)
    k4 = f(x + h * k3, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@cache  # one Function per integrator and process, shared by every stride and guess
def _step_function(integrator: str) -> ca.Function:
    """``(xs, u, p, h) -> xs(h)``: one step of Chen 2020 (1) with the inputs held."""
    xs, u, p, h = ca.SX.sym("xs", 4), ca.SX.sym("u", 2), ca.SX.sym("p", 4), ca.SX.sym("h")

    def f(x: ca.SX, pu: ca.SX) -> ca.SX:
        return A.stance_rhs(x, pu[4:6], pu[0:4])

    pu = ca.vertcat(p, u)
    x1 = dop853_step(f, xs, pu, h)[0] if integrator == "dop853" else _rk4(f, xs, pu, h)
    return ca.Function(f"actuated_stance_step_{integrator}", [xs, u, p, h], [x1])


class ActuatedStride:
    """One stride of the actuated SLIP: flight, actuated stance, the chosen take-off.

    Parameters
    ----------
    takeoff : {"vertical_force", "axial_force", "planned"}
        The take-off event (:data:`slipoc.models.actuated.TAKEOFF_CONDITIONS`);
        default the model's (``ActuatedSLIP.takeoff``, Chen 2020: vertical force zero).
    friction : float, optional
        Friction coefficient mu of the cone ``|F_x| <= mu F_y`` along stance
        (:func:`cone_forces`: both ends of every hold interval and ``cone_samples``
        points inside each).
    cone_samples : int
        Points inside each hold interval where the cone is checked (default 3).
    """

    kind = "actuated"

    def __init__(
        self, takeoff: str | None = None, friction: float | None = None, cone_samples: int = 3
    ) -> None:
        if takeoff is not None and takeoff not in A.TAKEOFF_CONDITIONS:
            raise InvalidParameterError("takeoff", takeoff, f"one of {A.TAKEOFF_CONDITIONS}")
        if friction is not None and not (
            isinstance(friction, (int, float)) and math.isfinite(friction) and friction > 0
        ):
            raise InvalidParameterError("friction", friction, "a finite number > 0")
        if isinstance(cone_samples, bool) or not isinstance(cone_samples, int) or cone_samples < 0:
            raise InvalidParameterError("cone_samples", cone_samples, "an integer >= 0")
        self.takeoff = takeoff
        self.friction = None if friction is None else float(friction)
        self.cone_samples = cone_samples

    def __repr__(self) -> str:
        return (
            f"ActuatedStride(takeoff={self.takeoff!r}, friction={self.friction!r}, "
            f"cone_samples={self.cone_samples})"
        )

    def build(
        self, nlp: Any, prefix: str, hop: Hopper, apex: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes:
        n, p, g, l0 = hop.n, hop.p, hop.g, hop.l0
        takeoff = self.takeoff or u.context["takeoff"]
        th = u.touchdown_angle
        th_s = A.theta_from_slipoc(th)
        gap = apex.y - ground - l0 * ca.cos(th)
        t_d = ca.sqrt(2.0 * ca.fmax(gap, 0.0) / g)
        nlp.constraint(f"{prefix}.touchdown_gap", gap - hop.clearance, 0.0, np.inf)
        x_td, dy_td = apex.x + apex.dx * t_d, -g * t_d
        foot_x = x_td + l0 * ca.sin(th)
        # Gamma_fs: Chen 2020's flight state (y, ydot, z, zdot, theta_s) relative to the ground.
        xf_td = ca.vertcat(x_td, apex.dx, l0 * ca.cos(th), dy_td, th_s)
        xs_td = A.functions()["to_stance"](xf_td, foot_x)
        lo_t, hi_t = hop.phase_time
        t_guess = 0.5 * math.pi * math.sqrt(hop.m / hop.k) * 2.0
        Ts = nlp.variable(f"{prefix}.stance_time", 1, lo_t, hi_t, t_guess)
        u1, u2 = u.leg_actuator, u.hip_torque
        step = _step_function(hop.integrator)
        nodes = [xs_td]
        guess0 = [0.5 * math.pi, 0.0, l0, 0.0]
        for j in range(n):
            X = nlp.variable(f"{prefix}.stance_node[{j + 1}]", 4, -np.inf, np.inf, guess0)
            x_end = step(nodes[-1], ca.vertcat(u1[j], u2[j]), p, Ts / n)
            nlp.constraint(f"{prefix}.stance_continuity[{j}]", X - x_end)
            nodes.append(X)
        xs_lo, u_lo = nodes[-1], ca.vertcat(u1[n - 1], u2[n - 1])
        # Along stance: the force at each node under the input held over the interval after it
        # (the last node under the last interval's input).
        held = [ca.vertcat(u1[min(j, n - 1)], u2[min(j, n - 1)]) for j in range(n + 1)]
        fa = ca.vertcat(*[A.axial_force(x, uj, p) for x, uj in zip(nodes, held, strict=True)])
        grf = [A.ground_reaction(x, uj, p) for x, uj in zip(nodes, held, strict=True)]
        f_fwd = ca.vertcat(*[r[0] for r in grf])
        f_up = ca.vertcat(*[r[1] for r in grf])
        lengths = ca.vertcat(*[x[2] for x in nodes[1:]])
        nlp.constraint(f"{prefix}.stance_contact", f_up[:-1], 0.0, np.inf)
        nlp.constraint(f"{prefix}.stance_collapse", lengths - hop.l_min, 0.0, np.inf)
        if self.friction is not None:
            both = cone_forces(nodes, u1, u2, Ts, hop, self.cone_samples)
            cone = friction_cone(*both, self.friction)
            nlp.constraint(f"{prefix}.friction_cone", cone, 0.0, np.inf)
        r_axial, r_vertical = (A.takeoff_residuals(xs_lo, u_lo, p)[i] for i in range(2))
        if takeoff == "axial_force":
            nlp.constraint(f"{prefix}.takeoff_guard", r_axial)
        elif takeoff == "vertical_force":
            nlp.constraint(f"{prefix}.takeoff_guard", r_vertical)
        nlp.constraint(f"{prefix}.takeoff_upward", A.vertical_velocity(xs_lo), 0.0, np.inf)
        xf_lo = A.functions()["to_flight"](xs_lo, foot_x)  # Gamma_sf
        z_lo, zd_lo = xf_lo[2], xf_lo[3]
        t_up = zd_lo / g
        previous = u.context.get("previous")
        if previous is not None and hop.w_max < math.inf:
            # Chen 2020 Remark 1: the swing leg turns from the last take-off angle to this
            # touchdown angle within the flight between them, at most at w_max.
            flight = previous.context["ascent_time"] + t_d
            turn = th - previous.context["takeoff_angle"]
            nlp.constraint(
                f"{prefix}.swing_rate",
                ca.vertcat(hop.w_max * flight - turn, hop.w_max * flight + turn),
                0.0,
                np.inf,
            )
        u.context["takeoff_angle"] = A.theta_to_slipoc(xs_lo[0])
        u.context["ascent_time"] = t_up
        t0 = apex.t + t_d
        t_lo = t0 + Ts
        end = Handle(
            f"{prefix}.end",
            {
                "t": t_lo + t_up,
                "x": xf_lo[0] + xf_lo[1] * t_up,
                "y": ground + z_lo + zd_lo**2 / (2 * g),
                "dx": xf_lo[1],
                "dy": ca.SX(0),
            },
        )

        def event(label: str, t: Any, xs: Any) -> Handle:
            xf = A.functions()["to_flight"](xs, foot_x)
            vals = [t, xf[0], ground + xf[2], xf[1], xf[3]]
            polar = {
                "r": xs[2],
                "theta": A.theta_to_slipoc(xs[0]),
                "rdot": xs[3],
                "thetadot": xs[1],
            }
            return Handle(label, {**dict(zip(EVENT_FIELDS, vals, strict=True)), **polar})

        def guess(y0: float, v0: float, uu: dict, hg: float) -> tuple[list, Any]:
            return _guess(hop, nodes[1:], Ts, y0, v0, float(uu["touchdown_angle"]), hg)

        times = ca.vertcat(*[t0 + j * Ts / n for j in range(n + 1)])
        lowest = nodes[n // 2]
        return StrideNodes(
            "actuated",
            event(f"{prefix}.touchdown", t0, xs_td),
            event(f"{prefix}.bottom", t0 + 0.5 * Ts, lowest),
            event(f"{prefix}.liftoff", t_lo, xs_lo),
            end,
            foot_x,
            {"descent": t_d, "stance": Ts, "ascent": t_up, "stride": t_d + Ts + t_up},
            guess,
            fa,
            times,
            {
                "leg_angle": ca.vertcat(*[A.theta_to_slipoc(x[0]) for x in nodes]),
                "ground_reaction": (f_fwd, f_up),
                "stance_nodes": nodes,
                "takeoff_angle": A.theta_to_slipoc(xs_lo[0]),
                "ascent_time": t_up,
            },
        )


def _guess(
    hop: Hopper, nodes: list, Ts: ca.SX, y0: float, v0: float, th: float, hg: float
) -> tuple[list, Any]:
    """The passive stride (zero inputs) from the apex, integrated with the plan's own
    step: the stance time (the leg back at l0, rising), the node states and the next apex."""
    g, l0, n = hop.g, hop.l0, hop.n
    gap = y0 - hg - l0 * math.cos(th)
    if gap <= 0.0:
        return [], None
    t_d = math.sqrt(2.0 * gap / g)
    F = A.functions()
    x_td = v0 * t_d
    foot = x_td + l0 * math.sin(th)
    xf = [x_td, v0, l0 * math.cos(th), -g * t_d, float(A.theta_from_slipoc(th))]
    xs = np.array(F["to_stance"](xf, foot)).ravel()
    step, p, zero = _step_function(hop.integrator), hop.p, ca.DM.zeros(2)

    def advance(x: np.ndarray, h: float) -> np.ndarray:
        return np.array(step(x, zero, p, h)).ravel()

    h, t, x, T = 2e-3, 0.0, xs, None
    while t < hop.phase_time[1]:
        x1 = advance(x, h)
        if not np.all(np.isfinite(x1)) or x1[2] <= hop.l_min:
            return [], None
        if x1[2] >= l0 and x1[3] > 0.0:  # the leg back at its rest length: force zero
            a, b = 0.0, h
            for _ in range(60):
                c = 0.5 * (a + b)
                a, b = (c, b) if advance(x, c)[2] < l0 else (a, c)
            T = t + b
            break
        x, t = x1, t + h
    if T is None:
        return [], None
    pairs: list = [(Ts, T)]
    x = xs
    for X in nodes:
        x = advance(x, T / n)
        pairs.append((X, x))
    xf_lo = np.array(F["to_flight"](x, foot)).ravel()
    if xf_lo[3] <= 0.0:
        return pairs, None
    t_up = xf_lo[3] / g
    nxt = (
        hg + xf_lo[2] + xf_lo[3] ** 2 / (2 * g),
        float(xf_lo[1]),
        float(xf_lo[0] + xf_lo[1] * t_up),
    )
    return pairs, nxt


def friction_cone(f_x: ca.SX, f_y: ca.SX, mu: float) -> ca.SX:
    """``(mu F_y - F_x, mu F_y + F_x)``, both >= 0 inside the cone ``|F_x| <= mu F_y``."""
    return ca.vertcat(mu * f_y - f_x, mu * f_y + f_x)


def cone_forces(
    nodes: list, u1: ca.SX, u2: ca.SX, Ts: ca.SX, hop: Hopper, samples: int
) -> tuple[ca.SX, ca.SX]:
    """``(F_x, F_y)`` [N] of the ground reaction (Chen 2020; :func:`slipoc.models.actuated.
    ground_reaction`) where a friction cone is checked along an actuated stance.

    On each hold interval j under its input: at its two ends (so both sides of every
    switch, where the hip torque's part ``u2 / l`` jumps) and at ``samples`` equally
    spaced points inside it, each one step of the plan's integrator from node j; and the
    first-order point ``F - h dF/dt`` just before take-off. The force goes to zero at a
    vertical-force take-off, along the leg when ``u2 = 0``, so a cone checked at the
    nodes alone misses a leg inclined past it on the way there.
    """
    n, p, step = len(nodes) - 1, hop.p, _step_function(hop.integrator)
    fx, fy = [], []
    for j in range(n):
        uj = ca.vertcat(u1[j], u2[j])
        inner = [step(nodes[j], uj, p, Ts / n * s / (samples + 1)) for s in range(1, samples + 1)]
        for x in [nodes[j], *inner, nodes[j + 1]]:
            r = A.ground_reaction(x, uj, p)
            fx.append(r[0])
            fy.append(r[1])
    # Just before take-off, F(t_lo - h) ~ F(t_lo) - h dF/dt: where the force vanishes at
    # take-off (Chen 2020 S_TO), its direction on the way there, which no sample reaches.
    x_lo, u_lo = nodes[n], ca.vertcat(u1[n - 1], u2[n - 1])
    r_lo = A.ground_reaction(x_lo, u_lo, p)
    rate = ca.jtimes(r_lo, x_lo, A.stance_rhs(x_lo, u_lo, p))
    before = r_lo - Ts / n / (samples + 1) * rate
    return ca.vertcat(*fx, before[0]), ca.vertcat(*fy, before[1])


def stance_cone_forces(ocp: Any, i: int, samples: int = 3) -> tuple[ca.SX, ca.SX]:
    """:func:`cone_forces` of stride ``i`` of a GaitOCP of the actuated SLIP."""
    nodes = ocp._nodes[ocp._stride(i)]
    xs = nodes.extra.get("stance_nodes")
    if xs is None:
        from .quantities import UnavailableQuantityError

        raise UnavailableQuantityError("stance_cone_forces", i, nodes.kind, "an actuated stride")
    u = ocp.inputs[i]
    Ts = ocp.duration(i, "stance")
    return cone_forces(xs, u.leg_actuator, u.hip_torque, Ts, ocp._leg, samples)


def actuator_work(ocp: Any, i: int, *, positive: bool = True, smoothing: float = 1.0) -> ca.SX:
    """Work [J] of both actuators in stride ``i``, exact for the held inputs.

    With ``u2`` held on an interval the hip torque does ``u2 (theta_s,end -
    theta_s,start)`` (its power is ``u2 thetadot``, Chen 2020 (1)). The leg
    actuator moves only at the switches of the hold, where ``u1`` jumps with the
    leg length fixed: it does the spring energy's change
    ``k/2 ((l0 + u1' - l)^2 - (l0 + u1 - l)^2)`` there (including the first setting at
    touchdown, from the unloaded leg; the spring energy left at take-off is lost with
    the massless leg). ``positive``: only positive work counts, interval by interval
    and switch by switch (a motor that cannot recover energy), each as the smooth
    ``(sqrt(w^2 + smoothing^2) + w) / 2`` (``smoothing`` [J]: an overestimate of at
    most ``smoothing / 2`` per term, so that a solver sees a differentiable cost);
    ``positive=False`` gives the net work, which with the spring energy lost at take-off is the
    stride's change of mechanical energy (tests/test_gait_actuated.py).
    """
    nodes = ocp._nodes[ocp._stride(i)]
    xs = nodes.extra.get("stance_nodes")
    if xs is None:
        from .quantities import UnavailableQuantityError

        raise UnavailableQuantityError("actuator_work", i, nodes.kind, "an actuated stride has it")
    u = ocp.inputs[i]
    hop = ocp._leg
    n = len(xs) - 1

    if not (isinstance(smoothing, (int, float)) and math.isfinite(smoothing) and smoothing > 0):
        raise InvalidParameterError("smoothing", smoothing, "a finite number > 0 [J]")

    def part(w: ca.SX) -> ca.SX:
        return 0.5 * (ca.sqrt(w**2 + smoothing**2) + w) if positive else w

    def spring(x: ca.SX, u1: ca.SX | float) -> ca.SX:
        return A.spring_energy(x, ca.vertcat(u1, 0), hop.p)

    work = part(spring(xs[0], u.leg_actuator[0]) - spring(xs[0], 0.0))  # set at touchdown
    for j in range(n):
        work += part(u.hip_torque[j] * (xs[j + 1][0] - xs[j][0]))
        if j:
            work += part(spring(xs[j], u.leg_actuator[j]) - spring(xs[j], u.leg_actuator[j - 1]))
    return work


def takeoff_spring_energy(ocp: Any, i: int) -> ca.SX:
    """The spring energy [J] the massless leg takes away at stride ``i``'s take-off."""
    xs = ocp._nodes[ocp._stride(i)].extra["stance_nodes"]
    u1 = ocp.inputs[i].leg_actuator
    return A.spring_energy(xs[-1], ca.vertcat(u1[u1.numel() - 1], 0), ocp._leg.p)


class ActuatedFamily:
    """The actuated SLIP (Chen 2020): apex nodes ``(y, dx)``, per stride the touchdown
    angle and the stance inputs, flat ground (the simulator's)."""

    name = "actuated"
    stiffness_input = "leg_actuator"

    def __init__(self, leg: Any) -> None:
        self.leg = leg
        self.node = {"y": (1e-6, np.inf, leg.l0 + 0.02), "dx": (0.0, np.inf, 1.0)}

    def context(self, leg: Any, options: Any) -> Hopper:
        return Hopper(
            leg.m,
            leg.k,
            leg.l0,
            leg.g,
            leg.collapse_length,
            leg.w_max,
            options.u1_max if hasattr(options, "u1_max") else 0.1,
            options.u2_max if hasattr(options, "u2_max") else 400.0,
            options.clearance * leg.l0,
            tuple(options.phase_time),
            options.steps_per_phase,
            options.integrator,
        )

    #: A stride count means this transcription (the only one of the actuated SLIP).
    default_transcription = "exact"

    def transcription(self, spec: Any, options: Any) -> ActuatedStride:
        if spec == "exact":
            return ActuatedStride()
        if isinstance(spec, ActuatedStride):
            return spec
        raise InvalidParameterError(
            "stride", spec, '"exact" or an ActuatedStride for an ActuatedSLIP'
        )

    def inputs(self, nlp: Any, prefix: str, hop: Hopper, previous: Handle | None) -> Handle:
        """Touchdown angle [rad], and the leg actuator u1 [m] and hip torque u2 [N m] per
        stance interval (``|u1| <= u1_max``, ``|u2| <= u2_max``)."""
        half = 0.5 * math.pi
        th = nlp.variable(f"{prefix}.touchdown_angle", 1, -half + 1e-3, half - 1e-3, 0.2)
        u1 = nlp.variable(f"{prefix}.leg_actuator", hop.n, -hop.u1_max, hop.u1_max, 0.0)
        u2 = nlp.variable(f"{prefix}.hip_torque", hop.n, -hop.u2_max, hop.u2_max, 0.0)
        h = Handle(
            prefix.replace("stride", "inputs"),
            {"touchdown_angle": th, "leg_actuator": u1, "hip_torque": u2},
            {"takeoff": self.leg.takeoff, "previous": previous},
        )
        return h

    def check_terrain(self, terrain: Any) -> None:
        from .terrain import Flat

        if not isinstance(terrain, Flat):
            raise InvalidParameterError(
                "terrain", terrain, "flat ground for an ActuatedSLIP (its simulator's)"
            )

    def guess(self, ocp: Any) -> np.ndarray:
        from .initial import forward_guess

        return forward_guess(ocp)

    def replay(self, sol: Any, plant: Any, dense: bool) -> list[Any]:
        """Each planned stride on the exact simulator from its *planned* apex: the planned
        touchdown angle (the swing leg already there), the stance inputs held over their
        intervals in stance time, the planned stance time (take-off "planned"); one
        :class:`~slipoc.actuated_slip.ActuatedRunResult` per stride (stopped at the apex)."""
        from scipy.interpolate import PPoly

        from ...actuated_slip import ActuatedSLIP, FlightState, PolynomialLaw

        leg = self.leg if plant is None else plant
        if not isinstance(leg, ActuatedSLIP):
            raise InvalidParameterError("plant", plant, "an ActuatedSLIP")
        ocp = sol.ocp
        apex = sol.apex
        runs = []
        for i in range(ocp.N):
            u = ocp.inputs[i]
            th = float(sol.value(u.touchdown_angle))
            u1 = np.atleast_1d(sol.value(u.leg_actuator))
            u2 = np.atleast_1d(sol.value(u.hip_torque))
            Ts = float(sol.value(ocp.duration(i, "stance")))
            breaks = np.linspace(0.0, Ts, u1.size + 1)
            law = PolynomialLaw(
                [PPoly(u1.reshape(1, -1), breaks), PPoly(u2.reshape(1, -1), breaks)],
                time="phase",
            )
            s0 = FlightState(apex[i].x, apex[i].y, apex[i].dx, 0.0, th)
            runs.append(
                leg.simulate(
                    s0,
                    {"stance": law, "flight": 0.0},
                    10.0,
                    stance_time=Ts,
                    takeoff="planned",
                    stop_at="apex",
                    dense=dense,
                )
            )
        return runs
