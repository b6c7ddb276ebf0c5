"""Receding-horizon control: an N-stride gait OCP re-solved at every apex (MPC on the VLO).

At the apex of stride i, with the measured apex ``X_0 = (y, v)``, the targets
``X*_1..X*_N`` of the next N apexes and the ground ``h_1..h_N`` it expects, the
controller solves

    min   sum_j  w_y (y_j + d_y - y*_j)^2 + w_v (v_j + d_v - v*_j)^2 + w_k (k_d,j / k - 1)^2
    s.t.  X_(j+1) = F(X_j, U_j, h_j)      (an apex return map of Ankarali 2010,
          U_j in the input box             or slipoc's improved map; docs/gait-ocp.md)

(a :class:`~slipoc.ocp.gait.GaitOCP` of map strides; ``d`` the apex offset
estimate below, zero by default) through its parametric
solver Function (``GaitOCP.to_function``: casadi ``sqpmethod`` with ``qrqp``
and the Gauss-Newton Hessian ``2 J^T J``), built once. Each solve starts from
the previous primal-dual solution shifted by one stride (the last stride
repeated), the first from the OCP's forward guess. It applies ``U_1``.

Offset-free tracking (``offset_gain`` g > 0): a plant that is not the plan's
model (a stiffer leg, more damping) leaves a deadbeat or MPC law on the
nominal map with a steady apex error. The controller keeps the estimate
``d <- (1 - g) d + g (X_measured - X_predicted)`` of the apex offset, constant
over the horizon (an output disturbance model, as in offset-free MPC:
Pannocchia & Rawlings 2003), and aims the plan at ``X* - d``.

Stepping stones (``footholds``, with a :class:`~slipoc.ocp.gait.terrain.Steps`
terrain): the OCP also has a foothold interval ``lo_j <= x_foot,j <= hi_j`` per
stride, parameters of the Function. At each apex at ``x_a`` the controller knows
the stones that begin within ``preview`` of it (a stone that crosses ``x_a +
preview`` is taken to go on, as :class:`~slipoc.closed_loop.TerrainPreview`
assumes the last height it sees). Each coming stride whose predicted foot (the
last plan's, shifted one stride; before any plan the spring-mass neutral point)
is within that distance gets the nearest known stone not behind the previous
stride's, ``stone_margin`` inside its edges, and that stone's height as its
ground; a stride beyond it is free.

A solve is ``"ok"`` when the returned point is finite and its largest
constraint violation is below ``feasibility_tol``. Otherwise the decision is
``"fallback"``: the next input of the last good plan (or, with none, the
first input of the forward guess), and the next solve warm-starts from that
plan shifted. With ``compare_cold`` every decision also solves the same
problem cold (forward guess, zero multipliers) through the same Function and
records its time and status in ``info``: the warm re-solve's p99 against a cold
solve on the same run.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InvalidParameterError
from ..models.inputs import ChosenInputs
from ..ocp.gait import GaitOCP, StrideHeights, stack
from ..ocp.gait.catalog import ApexTracking
from ..ocp.gait.settings import GaitOCPOptions
from ..ocp.gait.spec import GaitStudy
from ..ocp.gait.terrain import Steps
from ..options import Count, Flag, Number, Text, documented, field_of, param
from .api import Decision, Observation
from .disturbances import neutral_foot_ahead

_NONNEG = Number(0.0)
#: The bound of a free foothold [m]: far beyond any stride.
_FREE = 1e6
_INDEXED = re.compile(r"^(stride|apex)\[(\d+)\](.*)$")


@documented
@dataclass(frozen=True, kw_only=True)
class RecedingHorizonOptions(ChosenInputs):
    """Settings of :class:`RecedingHorizon` (SI units); the receding-horizon study's keys too."""

    horizon: int = param("Strides N of the OCP solved at every apex.", Count(50), 3)
    map: str = param(
        'The apex return map of the OCP\'s strides: "geyer", "damped" (Ankarali 2010) or '
        '"improved".',
        Text(("geyer", "damped", "improved")),
        "damped",
    )
    # declared once: the apex-tracking cost of the gait OCP's catalog
    weight_height: float = field_of(ApexTracking, "weight_height")
    weight_speed: float = field_of(ApexTracking, "weight_speed")
    weight_stiffness: float = param(
        "Weight of the relative stiffness input (k_d / k - 1)^2.", _NONNEG, 1e-4
    )
    max_iter: int = param("SQP iterations per solve.", Count(1000), 50)
    tol: float = param("SQP tolerance (primal and dual).", Number(0.0, low_open=True), 1e-8)
    feasibility_tol: float = field_of(GaitOCPOptions, "feasibility_tol")  # the OCP's own
    offset_gain: float = param(
        "Gain of the apex offset estimate (0: off; 1: the last prediction error in full): "
        "offset-free tracking of a plant that differs from the plan.",
        Number(0.0, 1.0),
        0.0,
    )
    compare_cold: bool = param(
        "Also solve every decision cold (forward guess) and record its time.", Flag(), False
    )
    footholds: bool = param(
        "Plan each foot onto a stepping stone of the steps terrain, those known within the "
        "preview (needs a steps terrain).",
        Flag(),
        False,
    )
    stone_margin: float = field_of(GaitStudy, "stone_margin")  # the gait OCP's own


def _shift_map(blocks: list[Any]) -> np.ndarray:
    """Index map of a one-stride shift: entry j takes the value at ``src[j]``.

    Blocks named ``stride[i].*`` / ``apex[i].*`` take the same-named block of
    i + 1 when it exists (the last stride keeps its own); the rest stay.
    """
    by_name = {b.name: b for b in blocks}
    src = np.arange(sum(b.size for b in blocks))
    for b in blocks:
        m = _INDEXED.match(b.name)
        if not m:
            continue
        nxt = by_name.get(f"{m.group(1)}[{int(m.group(2)) + 1}]{m.group(3)}")
        if nxt is not None and nxt.size == b.size:
            src[b.start : b.start + b.size] = np.arange(nxt.start, nxt.start + nxt.size)
    return src


class RecedingHorizon:
    """Receding-horizon control of the running SLIP on an N-stride map OCP.

    Parameters
    ----------
    leg : slipoc.SLIP
        The model it plans on (underdamped: the maps assume it).
    options : RecedingHorizonOptions, optional; keywords override its fields.
    stones : Steps, optional
        The stepping stones of the ground (needed by ``footholds``).
    preview : float
        How far ahead of its apex [m] the controller knows the stones (as the
        run's :class:`~slipoc.closed_loop.TerrainPreview`).

    ``info`` of each decision: ``solve_status``, ``violation``, ``warm``
    (whether it was warm-started), ``solve_s`` (the Function call),
    ``plan_apex`` (the N planned apexes), ``cold_s``/``cold_status`` with
    ``compare_cold``.
    """

    name = "receding_horizon"

    def __init__(
        self,
        leg: Any,
        options: RecedingHorizonOptions | None = None,
        *,
        stones: Steps | None = None,
        preview: float = math.inf,
        **settings: Any,
    ) -> None:
        import dataclasses

        o = options or RecedingHorizonOptions()
        o = dataclasses.replace(o, **settings) if settings else o
        self.options = o = o.resolved(leg)
        if o.footholds and not isinstance(stones, Steps):
            raise InvalidParameterError("stones", stones, "a Steps terrain (footholds = true)")
        if not (isinstance(preview, (int, float)) and preview >= 0 and not math.isnan(preview)):
            raise InvalidParameterError("preview", preview, "a number >= 0 [m]")
        self.stones = stones if o.footholds else None
        self.preview = float(preview)
        self.leg = leg
        N = self.N = o.horizon
        ocp = GaitOCP(
            leg,
            [o.map] * N,
            terrain=StrideHeights(np.zeros(N)),
            solver="sqp",
            hessian="gauss-newton",
            bounds=o.bounds,
            max_iter=o.max_iter,
            tol=o.tol,
            feasibility_tol=o.feasibility_tol,
        )
        y_ref = ocp.parameter(N, name="y_ref", value=1.0)
        v_ref = ocp.parameter(N, name="v_ref", value=1.0)
        ys, vs = stack(ocp.apex[1:], "y"), stack(ocp.apex[1:], "dx")
        ocp.add_least_squares(ys - y_ref, name="height", weight=o.weight_height)
        ocp.add_least_squares(vs - v_ref, name="speed", weight=o.weight_speed)
        kd = stack(ocp.inputs[:], "decompression_stiffness")
        ocp.add_least_squares(kd / leg.k - 1.0, name="effort", weight=o.weight_stiffness)
        self.ocp = ocp
        self._y_ref, self._v_ref = y_ref, v_ref
        self._h = ocp.terrain.symbols["h"]
        th = stack(ocp.inputs[:], "touchdown_angle")
        inputs = [ocp.start, y_ref, v_ref, self._h]
        if self.stones is not None:  # free (+-FREE) until a stone is known
            lo = ocp.parameter(N, name="foot_lo", value=-_FREE)
            hi = ocp.parameter(N, name="foot_hi", value=_FREE)
            for j in range(N):
                ocp.subject_to(ocp.bounded(lo[j], ocp.foot[j].x, hi[j]), name=f"foothold[{j}]")
            inputs += [lo, hi]
        feet = ca.vertcat(*(ocp.foot[j].x for j in range(N)))
        self.function = ocp.to_function(
            "receding_horizon", inputs, [ca.vertcat(th, kd), ca.vertcat(ys, vs), feet], solver="sqp"
        )
        nlp = ocp.nlp
        self._shift_x = _shift_map(nlp.variables)
        self._shift_g = _shift_map(nlp.constraints)
        self._nx, self._ng = int(nlp.x.numel()), int(nlp.g.numel())
        self.reset()

    def reset(self) -> None:
        self._warm: tuple[np.ndarray, ...] | None = None
        self._plan: np.ndarray | None = None  # (N, 2) inputs of the last good plan
        self._age = 0  # strides since the last good plan
        self._predicted: np.ndarray | None = None  # the last plan's next apex
        self._feet: np.ndarray | None = None  # the last good plan's feet (world x) [m]
        self._offset = np.zeros(2)  # estimated apex offset (measured - predicted)

    def _guess(self, x0: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The OCP's forward guess from the apex ``x0`` over the ground ``h``."""
        ocp = self.ocp
        ocp.set_start(y=float(x0[0]), dx=float(x0[1]))
        ocp.set_value(self._h, h)
        return ocp.guess()

    def _solve(
        self, args: list[Any], x0: np.ndarray, lx: np.ndarray, lg: np.ndarray
    ) -> tuple[bool, np.ndarray, np.ndarray, tuple[np.ndarray, ...], float, float]:
        t0 = time.perf_counter()
        try:
            out = self.function(*args, x0, lx, lg)
        except RuntimeError:  # a NaN in an iterate (a map outside its domain): a failed solve
            nan = np.full(self.N, np.nan)
            self._solved_feet = nan
            dt = time.perf_counter() - t0
            empty = (np.full(self._nx, np.nan), np.zeros(self._nx), np.zeros(self._ng))
            return False, np.c_[nan, nan], np.c_[nan, nan], empty, math.inf, dt
        dt = time.perf_counter() - t0
        u = np.array(out[0]).ravel().reshape(2, self.N).T
        plan = np.array(out[1]).ravel().reshape(2, self.N).T
        self._solved_feet = np.array(out[2]).ravel()
        x, lam_x, lam_g = (np.array(out[k]).ravel() for k in (3, 4, 5))
        viol = float(out[6])
        finite = all(np.all(np.isfinite(a)) for a in (u, plan, x, lam_x, lam_g))
        good = finite and math.isfinite(viol) and viol <= self.options.feasibility_tol
        return good, u, plan, (x, lam_x, lam_g), viol, dt

    def _predicted_feet(self, state: Observation) -> np.ndarray:
        """World x [m] of the coming N feet: the last plan's shifted one stride (its last
        step repeated), else the spring-mass neutral point and strides twice its advance."""
        N, a = self.N, state.apex
        if self._feet is not None and self._age == 0 and N > 1:
            f = self._feet
            return np.append(f[1:], f[-1] + (f[-1] - f[-2]))
        advance = neutral_foot_ahead(a, state.ground_height, self.leg)
        return a.x + advance * (1.0 + 2.0 * np.arange(N))

    def footholds(
        self, state: Observation, h: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int | None]]:
        """``(lo, hi, h, stone)`` per coming stride: its foothold interval [m], the ground
        under it [m] and the stone index (None: free), from the stones known at ``state``."""
        assert self.stones is not None
        v = self.stones.values
        start, end, height = v["start"], v["end"], v["h"]
        m, edge = self.options.stone_margin, state.apex.x + self.preview
        # a stone that crosses the preview's edge is taken to go on (TerrainPreview.known)
        known = [k for k in range(start.size) if start[k] <= edge and end[k] - start[k] > 2 * m]
        reach = {k: (start[k] + m, end[k] - m if end[k] <= edge else _FREE) for k in known}
        lo, hi = np.full(self.N, -_FREE), np.full(self.N, _FREE)
        h = np.array(h, dtype=float)
        stone: list[int | None] = [None] * self.N
        first = 0
        for j, x in enumerate(self._predicted_feet(state)):
            options = [k for k in known if k >= first]
            if x > edge or not options:
                break  # beyond what it knows: the plan is free there
            k = min(options, key=lambda k: max(reach[k][0] - x, x - reach[k][1], 0.0))
            (lo[j], hi[j]), h[j], stone[j], first = reach[k], height[k], k, k
        return lo, hi, h, stone

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        N = self.N
        tg = np.asarray(target, dtype=float).reshape(-1, 2)
        tg = np.vstack([tg, np.repeat(tg[-1:], max(0, N - len(tg)), axis=0)])[:N]
        h = np.asarray(state.ground_ahead, dtype=float)
        h = np.concatenate([h, np.full(max(0, N - h.size), h[-1])])[:N]
        x0 = np.array(state.state)
        gain = self.options.offset_gain
        if gain > 0 and self._predicted is not None:
            self._offset = (1 - gain) * self._offset + gain * (x0 - self._predicted)
        aim = tg - self._offset  # the plan's apexes plus the offset track the targets
        stones: list[int | None] = []
        if self.stones is not None:
            lo, hi, h, stones = self.footholds(state, h)
        args = [[float(state.apex.x), x0[0], x0[1]], aim[:, 0], aim[:, 1], h]
        if self.stones is not None:
            args += [lo, hi]
        if self._warm is None:
            start = (self._guess(x0, h), np.zeros(self._nx), np.zeros(self._ng))
            warm = False
        else:
            x, lx, lg = self._warm
            start = (x[self._shift_x], lx[self._shift_x], lg[self._shift_g])
            warm = True
        good, u, plan, primal_dual, viol, dt = self._solve(args, *start)
        feet = self._solved_feet
        info: dict = {
            "solve_status": "ok" if good else "failed",
            "violation": viol,
            "warm": warm,
            "solve_s": dt,
            "plan_apex": plan.tolist(),
            "offset": self._offset.tolist(),
        }
        if self.stones is not None:
            info.update(plan_feet=feet.tolist(), stones=stones)
        if self.options.compare_cold:  # (its solve overwrites _solved_feet: feet keeps ours)
            tc = time.perf_counter()
            if warm:
                guess = self._guess(x0, h)
                t_guess = time.perf_counter() - tc
                c_good, *_rest, c_dt = self._solve(
                    args, guess, np.zeros(self._nx), np.zeros(self._ng)
                )
                info.update(cold_s=c_dt + t_guess, cold_solve_s=c_dt)
                info["cold_status"] = "ok" if c_good else "failed"
            info["comparison_s"] = time.perf_counter() - tc
        if good:
            self._warm, self._plan, self._age = primal_dual, u, 0
            self._feet = feet
            self._predicted = plan[0]
            ins = u[0]
            status, reason = "ok", ""
        else:
            self._age += 1
            if self._plan is not None and self._age < N:
                ins = self._plan[self._age]
                reason = f"solve failed (violation {viol:.3g}): plan input {self._age} applied"
            else:
                ins = self._forward_input(x0, h)
                reason = f"solve failed (violation {viol:.3g}): forward-guess input applied"
                self._plan, self._warm = None, None
            if self._warm is not None:  # shift the kept warm start along with the plan
                x, lx, lg = self._warm
                self._warm = (x[self._shift_x], lx[self._shift_x], lg[self._shift_g])
            status = "fallback"
            self._predicted = None
        return Decision(
            {"touchdown_angle": float(ins[0]), "decompression_stiffness": float(ins[1])},
            status,
            info,
            reason,
        )

    def _forward_input(self, x0: np.ndarray, h: np.ndarray) -> np.ndarray:
        x = self._guess(x0, h)
        nlp = self.ocp.nlp
        pick = {b.name: b.start for b in nlp.variables}
        return np.array(
            [x[pick["stride[0].touchdown_angle"]], x[pick["stride[0].decompression_stiffness"]]]
        )


__all__ = ["RecedingHorizon", "RecedingHorizonOptions"]
