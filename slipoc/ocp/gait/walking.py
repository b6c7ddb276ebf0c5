"""The bipedal SLIP walker in the gait OCP: VLO nodes and exact SS, DS, SS phases.

A step from one vertical leg orientation (VLO, the mass above the stance
foot) to the next, of the bipedal SLIP walker as Shahbazi 2017 (1) states it
(:mod:`slipoc.models.walking`), transcribed as four phases with free
durations ``T1..T4``, each a fixed number of DOP853 steps in the graph, and
shooting nodes at touchdown and liftoff (equation numbers of Shahbazi 2017)::

    S_td = Phi_SS(V_i, T1),          y(S_td) = l0 cos(theta_i)         (touchdown, (56))
                                     dy(S_td) <= -0.01 m/s             (a crossing, not a graze)
    x_f  = x(S_td) + l0 sin(theta_i)                                   (the fore foot)
    S_vb = Phi_DS(S_td, T2),         (x - x_f/2) dx + y dy = 0         (virtual bottom)
    S_lo = Phi_DS,k'(S_vb, T3),      hind leg force = 0                (liftoff, (57))
                                     fore leg force >= 0
    V_(i+1) = Phi_SS,k'(S_lo, T4),   x(V_(i+1)) = x_f                  (next VLO)

with the stiffness ``k'_i`` from the virtual bottom on (Shahbazi 2017 (63)) carried
into the next step's stance leg until its virtual bottom. This is today's
``WalkingOCP`` problem; its inputs per step are ``touchdown_angle`` [rad] and
``stiffness_update`` [N/m] (``options.bounds.stiffness``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ...errors import InvalidParameterError
from ...models import walking as W
from ...models.walking import rhs_feet
from ...results import StepResult
from ...sim.engine import dop853_step
from .phases import StrideNodes, check_steps
from .quantities import Handle
from .replay import replay_walking

if TYPE_CHECKING:
    from ...bslip import BSLIP
    from ...results import Run
    from .builder import GaitOCP
    from .nlp import NLPParts
    from .phases import Guess
    from .settings import GaitOCPOptions
    from .solution import GaitSolution
    from .terrain import Terrain

WALK_PHASES = (
    "single_stance_1", "double_stance_1", "double_stance_2", "single_stance_2",
    "double_stance", "step",
)  # fmt: skip


@dataclass(frozen=True)
class Walker:
    """The walker's constants (from a ``slipoc.BSLIP``) and the guard settings."""

    m: float
    k: float
    l0: float
    b: float
    g: float
    l_min: float
    phase_time: tuple[float, float]
    descent: float = 0.01  # least downward speed at touchdown [m/s]
    flat: bool = True  # level ground (Shahbazi 2017 (1) as is); else the feet's own heights

    def p(
        self, k: ca.SX | float, hind: float, fore: float, x_fore: ca.SX | float, y_td: ca.SX
    ) -> ca.SX:
        """Shahbazi 2017 (1)'s parameters ``(m, k, l0, b, g, x_h, x_f, c_h, c_f, y_td, l_min)``."""
        return ca.vertcat(self.m, k, self.l0, self.b, self.g, 0, x_fore, hind, fore, y_td,
                          self.l_min)  # fmt: skip


@cache
def _phase(n: int, uneven: bool = False) -> ca.Function:
    """``(s, p, T) -> [s_0 .. s_n]``: ``n`` fixed DOP853 steps of Shahbazi 2017 (1), built once.

    ``uneven``: the fore foot at ``p[11]`` above the hind foot (:func:`rhs_feet`).
    """
    f = rhs_feet if uneven else W.rhs
    s, p, T = ca.SX.sym("s", 4), ca.SX.sym("p", len(W.PARAMS) + uneven), ca.SX.sym("T")
    h, x, out = T / n, s, [s]
    for _ in range(n):  # (engine.fixed_steps, keeping every grid point)
        x = dop853_step(f, x, p, h)[0]
        out.append(x)
    tag = "_uneven" if uneven else ""
    return ca.Function(f"bslip_phase{tag}_{n}", [s, p, T], [ca.horzcat(*out)])


def _force(s: ca.SX, p: ca.SX, foot_x: ca.SX | float, foot_y: ca.SX | float = 0.0) -> ca.SX:
    """A leg's axial force ``k (l0 - l) - b ldot`` [N] from its foot (Shahbazi 2017 (1))."""
    return W.leg(s - ca.vertcat(0, foot_y, 0, 0), p, foot_x)[3]


class WalkingStep:
    """One walking step on its exact phases (Shahbazi 2017), ``steps_per_phase`` steps each.

    On flat ground (a :class:`~.terrain.Flat` terrain) the step is Shahbazi 2017 (1)
    as the simulator integrates it; on any other terrain the fore foot lands
    ``dh = h_f - h_h`` above the hind foot (:func:`rhs_feet`), the touchdown
    guard is ``y = dh + l0 cos(theta)`` and the virtual bottom is taken to the
    feet's midpoint ``(x_f / 2, dh / 2)`` (heights from the hind foot).
    """

    kind = "exact_walking"

    def __init__(self, steps_per_phase: int = 12) -> None:
        self.n = check_steps(steps_per_phase)

    def build(
        self, nlp: NLPParts, prefix: str, w: Walker, vlo: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes:
        th, kn, k_prev = u.touchdown_angle, u.stiffness_update, u.context["k_before"]
        # The hind foot's ground: the last step's fore foot (the start's ground for the first).
        hh = u.context.get("ground_before", ground)
        uneven = not w.flat
        fn, count, n = _phase(self.n, uneven), itertools.count(1), self.n
        dh = ground - hh if uneven else 0.0

        # One call of the phase Function, named by its place in the step.
        def phase(s: ca.SX, p: ca.SX, T: ca.SX) -> list[ca.SX]:
            g = nlp.call(
                f"{prefix}.phase{next(count)}", fn, s, ca.vertcat(p, dh) if uneven else p, T
            )
            return [g[:, j] for j in range(n + 1)]

        y_td = w.l0 * ca.cos(th)
        T = nlp.variable(f"{prefix}.phase_times", 4, *w.phase_time, 0.1)
        STD = nlp.variable(f"{prefix}.touchdown_state", 4, -np.inf, np.inf, 0.0)
        SLO = nlp.variable(f"{prefix}.liftoff_state", 4, -np.inf, np.inf, 0.0)
        # The step's frame: the hind foot at (0, 0), so y is the height above it.
        s0 = ca.vertcat(0, vlo.y - hh, vlo.dx, vlo.dy)
        p1 = w.p(k_prev, 1, 0, 0, y_td)
        g1 = phase(s0, p1, T[0])
        nlp.constraint(f"{prefix}.touchdown_continuity", STD - g1[-1])
        nlp.constraint(f"{prefix}.touchdown_guard", STD[1] - y_td - dh)
        xf = STD[0] + w.l0 * ca.sin(th)
        # The swing leg's tip crosses the ground (not grazes it): d/dt (y - h(x_tip)) < 0,
        # with the ground's slope under the tip where the terrain is not flat.
        rate = STD[3] - u.context["ground_slope"](vlo.x + xf) * STD[2] if uneven else STD[3]
        nlp.constraint(f"{prefix}.touchdown_descent", -rate - w.descent, 0.0, np.inf)
        if uneven:  # the swing leg's tip starts above the ground it lands on (not under a rise)
            nlp.constraint(f"{prefix}.touchdown_height", s0[1] - dh - y_td - 1e-3, 0.0, np.inf)
        p2 = w.p(k_prev, 1, 1, xf, y_td)
        g2 = phase(STD, p2, T[1])
        svb = g2[-1]
        nlp.constraint(f"{prefix}.virtual_bottom_guard", (svb[0] - 0.5 * xf) * svb[2]
                       + (svb[1] - 0.5 * dh) * svb[3])  # fmt: skip
        pl = w.p(kn, 1, 1, xf, y_td)
        g3 = phase(svb, pl, T[2])
        nlp.constraint(f"{prefix}.liftoff_continuity", SLO - g3[-1])
        nlp.constraint(f"{prefix}.liftoff_guard", _force(SLO, pl, 0))
        nlp.constraint(f"{prefix}.fore_leg_push", _force(SLO, pl, xf, dh), 0.0, np.inf)
        p4 = w.p(kn, 0, 1, xf, y_td)
        g4 = phase(SLO, p4, T[3])
        sv = g4[-1]
        nlp.constraint(f"{prefix}.vlo_guard", sv[0] - xf)

        def ev(label: str, t: ca.SX, s: ca.SX) -> Handle:
            return Handle(label, {"t": vlo.t + t, "x": vlo.x + s[0], "y": s[1] + hh, "dx": s[2],
                                  "dy": s[3]})  # fmt: skip

        t_td, t_vb, t_lo = T[0], T[0] + T[1], T[0] + T[1] + T[2]
        end = ev(f"{prefix}.end", t_lo + T[3], sv)

        # Each stance leg's force at the phase grid (the state at the virtual bottom with the
        # updated stiffness, as the running stride's bottom point has k_d): the hind leg from
        # the VLO to its liftoff, the fore leg from touchdown to the next VLO.
        def grid(t0: ca.SX | float, Tj: ca.SX, js: range) -> list[ca.SX]:
            return [vlo.t + t0 + j * Tj / n for j in js]

        first, rest = range(n), range(1, n + 1)
        hind = [(s, p1) for s in g1[:-1]] + [(STD, p2)] + [(s, p2) for s in g2[1:-1]]
        hind += [(s, pl) for s in g3[:-1]] + [(SLO, pl)]
        fore = [(STD, p2)] + [(s, p2) for s in g2[1:-1]] + [(s, pl) for s in g3[:-1]]
        fore += [(SLO, pl)] + [(s, p4) for s in g4[1:]]
        t_hind = grid(0, T[0], first) + grid(t_td, T[1], first) + grid(t_vb, T[2], first)
        t_fore = grid(t_td, T[1], first) + grid(t_vb, T[2], first) + [vlo.t + t_lo]
        t_fore += grid(t_lo, T[3], rest)
        t_hind.append(vlo.t + t_lo)

        def angle(s: ca.SX, foot_x: ca.SX | float, foot_y: ca.SX | float) -> ca.SX:
            return ca.atan2(foot_x - s[0], s[1] - foot_y)  # from the vertical, foot ahead > 0

        legs = {
            "hind": (ca.vertcat(*(_force(s, p, 0) for s, p in hind)), ca.vertcat(*t_hind),
                     ca.vertcat(*(angle(s, 0, 0) for s, _ in hind))),
            "fore": (ca.vertcat(*(_force(s, p, xf, dh) for s, p in fore)), ca.vertcat(*t_fore),
                     ca.vertcat(*(angle(s, xf, dh) for s, _ in fore))),
        }  # fmt: skip

        def guess(*_: object) -> Guess:
            return [], None

        nodes = StrideNodes(
            self.kind,
            ev(f"{prefix}.touchdown", t_td, STD),
            ev(f"{prefix}.bottom", t_vb, svb),
            ev(f"{prefix}.liftoff", t_lo, SLO),
            end,
            vlo.x + xf,
            dict(
                zip(WALK_PHASES, (T[0], T[1], T[2], T[3], T[1] + T[2], ca.sum1(T)), strict=True)
            ),  # fmt: skip
            guess,
            ca.vertcat(legs["hind"][0], legs["fore"][0]),
            ca.vertcat(legs["hind"][1], legs["fore"][1]),
        )
        nodes.extra.update(phase_times=T, touchdown_state=STD, liftoff_state=SLO, legs=legs,
                           leg_angle=ca.vertcat(legs["hind"][2], legs["fore"][2]))  # fmt: skip
        return nodes


class WalkingMapStep:
    """One walking step on the analytic VLO-to-VLO map (Shahbazi 2017 s.4): ``"um"`` or ``"pb"``.

    The map is inlined as SX (:func:`slipoc.maps.walking.return_map_function`)
    with the carried stiffness as its ``k``; the map's own event-found flags
    are checked at the solution (a step the map cannot complete is not "ok").
    """

    def __init__(self, method: str = "um") -> None:
        if method not in ("um", "pb"):
            raise InvalidParameterError("map", method, '"um" or "pb"')
        self.method, self.kind = method, f"map:{method}"

    def build(
        self, nlp: NLPParts, prefix: str, w: Walker, vlo: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes:
        from ...maps import walking as MW

        th, kn, k_prev = u.touchdown_angle, u.stiffness_update, u.context["k_before"]
        # WalkingParams and StepInputs vectors; the stiffness is the previous step's.
        params = ca.vertcat(w.m, k_prev, w.l0, w.b, w.g, w.l_min)
        step = MW.return_map_function(self.method)
        out = step(vlo=ca.vertcat(vlo.y, vlo.dx, vlo.dy), params=params, inputs=ca.vertcat(th, kn))
        # The swing leg reaches the ground below the VLO (the map's touchdown root exists);
        # its closed forms extrapolate past a missing root, so that is a constraint here.
        nlp.constraint(f"{prefix}.touchdown_height", vlo.y - w.l0 * ca.cos(th) - 1e-3, 0, np.inf)
        nlp.constraint(f"{prefix}.touchdown_descent", -out["s_td"][3] - w.descent, 0.0, np.inf)

        def ev(label: str, t: ca.SX, s: ca.SX) -> Handle:
            return Handle(label, {"t": vlo.t + t, "x": vlo.x + s[0], "y": s[1], "dx": s[2],
                                  "dy": s[3]})  # fmt: skip

        t_td, t_vb, t_lo, t_v = out["t_td"], out["t_vb"], out["t_lo"], out["t_vlo"]
        nodes = StrideNodes(
            self.kind,
            ev(f"{prefix}.touchdown", t_td, out["s_td"]),
            ev(f"{prefix}.bottom", t_vb, out["s_vb"]),
            ev(f"{prefix}.liftoff", t_lo, out["s_lo"]),
            ev(f"{prefix}.end", t_v, out["s_vlo"]),
            vlo.x + out["x_f"],
            dict(
                zip(
                    WALK_PHASES,
                    (t_td, t_vb - t_td, t_lo - t_vb, t_v - t_lo, t_lo - t_td, t_v),
                    strict=True,
                )
            ),  # fmt: skip
            lambda *_: ([], None),
        )
        nodes.extra["checks"] = {
            f"{prefix}.{flag}": out[flag]
            for flag in ("touchdown_found", "liftoff_found", "vlo_found")
        }
        return nodes


class WalkingFamily:
    """The bipedal SLIP walker (Shahbazi 2017): VLO nodes ``(y, dx, dy)``."""

    name = "walking"
    stiffness_input = "stiffness_update"

    def __init__(self, walker: BSLIP) -> None:
        self.walker = walker
        self.flat = True
        self._strides: list[Any] = []
        self.node = {"y": (-np.inf, np.inf, walker.l0), "dx": (-np.inf, np.inf, 1.0),
                     "dy": (-np.inf, np.inf, 0.0)}  # fmt: skip

    def context(self, walker: BSLIP, options: GaitOCPOptions) -> Walker:
        self.bounds = options.bounds.resolved(walker)
        return Walker(walker.m, walker.k, walker.l0, walker.b, walker.g, walker.collapse_length,
                      tuple(options.phase_time), flat=self.flat)  # fmt: skip

    def transcription(self, spec: Any, options: GaitOCPOptions) -> WalkingStep | WalkingMapStep:
        if spec == "exact":
            return WalkingStep(options.steps_per_phase)
        if spec in ("um", "pb"):
            if spec == "pb" and self.walker.b != 0:
                raise InvalidParameterError("stride", spec, "used with a lossless walker (b = 0)")
            return WalkingMapStep(spec)
        if isinstance(spec, (WalkingStep, WalkingMapStep)):
            return spec
        raise InvalidParameterError(
            "stride", spec, '"exact", "um", "pb" or a WalkingStep / WalkingMapStep for a walker'
        )

    def inputs(self, nlp: NLPParts, prefix: str, w: Walker, previous: Handle | None) -> Handle:
        b = self.bounds
        (th_min, th_max), (k_min, k_max) = b.touchdown_angle, b.stiffness  # [lower, upper] pairs
        h = Handle(prefix.replace("stride", "inputs"), {
            "touchdown_angle": nlp.variable(f"{prefix}.touchdown_angle", 1, th_min, th_max,
                                            init=0.3),
            "stiffness_update": nlp.variable(f"{prefix}.stiffness_update", 1, k_min, k_max,
                                             init=w.k),
        })  # fmt: skip
        # Shahbazi 2017 (63): the previous step's update stays in the stance leg until this
        # step's virtual bottom (the first step starts with k).
        h.context["k_before"] = previous.stiffness_update if previous is not None else w.k
        return h

    def check_strides(self, walker: BSLIP, options: GaitOCPOptions, strides: Sequence[Any]) -> None:
        self._strides = list(strides)  # (check_terrain, next, refuses uneven ground under a map)

    def check_terrain(self, terrain: Terrain) -> None:
        """Any terrain of x under exact steps; the maps (flat ground at 0) take only that."""
        from .terrain import Flat, StrideHeights

        if isinstance(terrain, StrideHeights):  # the hind foot's ground would be undefined
            raise InvalidParameterError("terrain", terrain, "a height profile over x for a walker")
        self.flat = isinstance(terrain, Flat)
        if any(isinstance(s, WalkingMapStep) for s in self._strides) and not (
            self.flat and float(terrain.values["height"][0]) == 0.0
        ):
            raise InvalidParameterError(
                "terrain", terrain, "flat ground at 0 under a walker's UM/PB map steps"
            )

    def guess(self, ocp: GaitOCP) -> np.ndarray:
        """The exact simulation at the neutral touchdown angle (as ``WalkingOCP``)."""
        nlp, walker = ocp.nlp, self.walker
        blocks = {bl.name: bl for bl in nlp.variables}
        _, y, dx, dy = (float(v) for v in next(p for p in nlp.parameters
                                               if p.name == "start").value)  # fmt: skip
        th = walker.neutral_angle(y, dx)
        th = th if math.isfinite(th) else 0.3
        run = walker.simulate(ocp.N, y, dx, th, vlo_vertical_speed=dy)
        if not run.ok:
            raise InvalidParameterError(
                "start", (y, dx, dy), f"a VLO from which the neutral gait walks N steps "
                f"({run.reason}); or set an initial guess")  # fmt: skip

        def put(name: str, val: Any) -> None:
            if name not in ocp._user_init:
                bl = blocks[name]
                bl.value = np.clip(np.ravel(val).astype(float), bl.lower, bl.upper)

        for i, s in enumerate(run.results):
            assert isinstance(s, StepResult)  # (a walker's run)
            pre, e = f"stride[{i}]", run.events[i + 1]
            td, vb, lo, vn = s.touchdown, s.virtual_bottom, s.liftoff, s.vlo_next
            put(f"{pre}.touchdown_angle", th)
            put(f"{pre}.stiffness_update", walker.k)
            if f"{pre}.phase_times" in blocks:  # an exact step
                # (the run is ok: each step has these events)
                assert td is not None and vb is not None and lo is not None and vn is not None
                put(f"{pre}.phase_times", [td.t, vb.t - td.t, lo.t - vb.t, vn.t - lo.t])
                put(f"{pre}.touchdown_state", [td.x, td.y, td.dx, td.dy])
                put(f"{pre}.liftoff_state", [lo.x, lo.y, lo.dx, lo.dy])
            for f in ("y", "dx", "dy"):
                put(f"apex[{i + 1}].{f}", getattr(e, f))
        return nlp.stacked(nlp.variables, "value")

    def replay(self, sol: GaitSolution, plant: BSLIP | None, dense: bool) -> Run:
        """The plan's inputs on the exact simulator, over the OCP's terrain."""
        return replay_walking(sol, self.walker if plant is None else plant, dense)
