"""Multiple-shooting OCP of the bipedal SLIP walking over N steps, on the exact phases.

The problem, as :class:`WalkingOCP` states it::

    minimise    sum_i  w_y (y_{i+1} - y*_i)^2 + w_v (v_{i+1} - v*_i)^2 + w_dy ydot_{i+1}^2
                     + w_k ((k'_i - k) / k)^2 + w_th (theta_i - theta_{i-1})^2
    over        VLO nodes V_i = (y_i, xdot_i, ydot_i), i = 0..N, and per step the
                touchdown angle theta_i and the stiffness k'_i from the virtual bottom on
                (seed001 (63)); the phase durations T1..T4 and shooting nodes at
                touchdown S_td and liftoff S_lo
    subject to  V_0 given, inputs in bounds, and per step (hind foot at x = 0, stiffness
                k'_{i-1} until the virtual bottom, k'_{-1} = k):
                S_td = Phi_SS(V_i, T1),            y(S_td) = l0 cos(theta_i)      (touchdown, (56))
                                                   ydot(S_td) <= -0.01 m/s          (a crossing)
                x_f = x(S_td) + l0 sin(theta_i)
                S_vb = Phi_DS(S_td, T2),           (x - x_f/2) xdot + y ydot = 0    (virtual bottom)
                S_lo = Phi_DS,k'(S_vb, T3),        hind leg force = 0               (liftoff, (57))
                S_v  = Phi_SS,k'(S_lo, T4),        x(S_v) = x_f                     (next VLO)
                V_{i+1} = (y, xdot, ydot)(S_v)

Each Phi is ``steps_per_phase`` fixed DOP853 steps of seed001 (1)
(:func:`slipoc.models.walking.rhs`) over its free duration. The initial guess
is the exact simulation at the neutral touchdown angle. Results and statuses
as for :class:`~slipoc.ocp.RunningOCP`; :meth:`WalkingOCP.replay` runs the
inputs on :meth:`slipoc.BSLIP.simulate`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..errors import InvalidParameterError
from ..models import walking as W
from ..options import Count, Flag, Number, Range, Scaled, Schema, Table, documented, field_of, param
from ..results import EventState
from ..sim.engine import fixed_steps
from .multiple_shooting import OCPSolution, RunningOCPOptions, TrackingWeights, _status


@documented
@dataclass(frozen=True, kw_only=True)
class WalkingOCPOptions(Schema):
    """Settings of :class:`WalkingOCP` and its :meth:`~WalkingOCP.solve`; the
    ``walking_ocp`` study's keys too."""

    N: int = param("Number of steps (VLO nodes 0..N).", Count(200))
    stiffness_update: bool = param(
        "Make the stiffness from each virtual bottom on a decision (Shahbazi 2017 (63)); "
        "otherwise it stays k.",
        Flag(),
        True,
    )
    steps_per_phase: int = param("DOP853 steps per phase (four phases per step).", Count(200), 12)
    max_iter: int = field_of(RunningOCPOptions, "max_iter")
    touchdown_angle: tuple = param(
        "Touchdown angle bounds [lower, upper] from the vertical.",
        Range(Number(0.0, math.pi / 2, low_open=True, high_open=True)),
        (0.05, 0.7),
        unit="rad",
    )
    stiffness: tuple = param(
        "Stiffness-update bounds [lower, upper].",
        Range(Number(0.0, low_open=True)),
        Scaled("k", 0.5, 2.0),
        unit="N/m",
    )
    weights: TrackingWeights = param(
        "Cost weights of the tracking and the effort.", Table(TrackingWeights), TrackingWeights()
    )
    vertical_speed_weight: float = param(
        "Cost weight of the VLO vertical speed squared: a small one keeps the gait from "
        "bouncing without fighting the tracking.",
        Number(0.0),
        0.01,
    )

    def cost_weights(self) -> tuple[float, ...]:
        """The five weights of :meth:`WalkingOCP.solve` (height, speed, stiffness effort,
        angle rate, VLO vertical speed)."""
        return (*self.weights.vector(), self.vertical_speed_weight)


#: The declared defaults (a dataclass field's default is its class attribute).
_D = WalkingOCPOptions
_DEFAULT_WEIGHTS = WalkingOCPOptions(N=1).cost_weights()


def _phase(s, p, T, n):
    """``n`` fixed DOP853 steps of the walking dynamics over the duration ``T``."""
    return fixed_steps(W.rhs, s, p, T, n)


class WalkingOCP:
    """N-step optimal control of the B-SLIP walker on its exact phases (seed001).

    Parameters
    ----------
    walker : slipoc.BSLIP
    N : int
        Number of steps (VLO nodes 0..N).
    stiffness_update : bool
        Make the stiffness from each virtual bottom on a decision (seed001 (63));
        otherwise it stays k.
    steps_per_phase : int
        DOP853 steps per phase (four phases per step).
    ipopt : dict, optional
        Extra IPOPT options.

    Examples
    --------
    >>> import slipoc
    >>> from slipoc.ocp.walking import WalkingOCP
    >>> w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    >>> sol = WalkingOCP(w, 2, steps_per_phase=8).solve((0.98, 1.0), (0.98, 1.05))
    >>> sol.status, round(sol.apex[-1].dx, 3)
    ('ok', 1.049)
    """

    def __init__(
        self,
        walker,
        N: int,
        *,
        stiffness_update: bool = _D.stiffness_update,
        steps_per_phase: int = _D.steps_per_phase,
        ipopt: dict | None = None,
    ):
        self.options = WalkingOCPOptions(
            N=N, stiffness_update=stiffness_update, steps_per_phase=steps_per_phase
        )
        self.walker, self.N = walker, N
        self.stiffness_update = self.options.stiffness_update
        self.steps_per_phase = self.options.steps_per_phase
        self.ipopt = {"max_iter": self.options.max_iter, **dict(ipopt or {})}
        self.descent = 0.01  # [m/s] the least downward speed at touchdown
        self._solver = None
        self._last = None
        self.build_time = 0.0

    def _build(self):
        t0 = time.perf_counter()
        w, N, n = self.walker, self.N, self.steps_per_phase
        m, k, l0, b, g, lmin = w.m, w.k, w.l0, w.b, w.g, w.collapse_length
        V = ca.SX.sym("V", 3, N + 1)
        U = ca.SX.sym("U", 2, N)  # theta, k'
        T = ca.SX.sym("T", 4, N)
        STD, SLO = ca.SX.sym("S_td", 4, N), ca.SX.sym("S_lo", 4, N)
        tgt, wts = ca.SX.sym("target", 2, N), ca.SX.sym("weights", 5)
        geq, gin, dts, dxs = [], [], [], []
        cost = 0
        k_prev = k
        for i in range(N):
            th, kn = U[0, i], U[1, i]
            y_td = l0 * ca.cos(th)
            s0 = ca.vertcat(0, V[:, i])

            def par(kk, ch, cf, xf, y_td=y_td):  # bound now: par is called in this iteration
                return ca.vertcat(m, kk, l0, b, g, 0, xf, ch, cf, y_td, lmin)

            std = _phase(s0, par(k_prev, 1, 0, 0), T[0, i], n)
            geq += [STD[:, i] - std, STD[1, i] - y_td]
            # Descending through the touchdown height, not grazing it: a touchdown at
            # ydot = 0 is a tangency the simulator's crossing test need not see.
            gin += [-STD[3, i] - self.descent]
            xf = STD[0, i] + l0 * ca.sin(th)
            svb = _phase(STD[:, i], par(k_prev, 1, 1, xf), T[1, i], n)
            geq.append((svb[0] - 0.5 * xf) * svb[2] + svb[1] * svb[3])
            pl = par(kn, 1, 1, xf)
            slo = _phase(svb, pl, T[2, i], n)
            geq += [SLO[:, i] - slo, W.leg(SLO[:, i], pl, 0)[3]]
            sv = _phase(SLO[:, i], par(kn, 0, 1, xf), T[3, i], n)
            geq += [sv[0] - xf, V[:, i + 1] - sv[1:]]
            gin += [W.leg(SLO[:, i], pl, xf)[3]]  # the fore leg still pushes at liftoff
            dts.append(ca.sum1(T[:, i]))
            dxs.append(xf)
            cost += (
                wts[0] * (V[0, i + 1] - tgt[0, i]) ** 2 + wts[1] * (V[1, i + 1] - tgt[1, i]) ** 2
            )
            cost += wts[2] * ((kn - k) / k) ** 2 + wts[4] * V[2, i + 1] ** 2
            if i > 0:
                cost += wts[3] * (th - U[0, i - 1]) ** 2
            k_prev = kn
        x = ca.vertcat(ca.vec(V), ca.vec(U), ca.vec(T), ca.vec(STD), ca.vec(SLO))
        P = ca.vertcat(ca.vec(tgt), wts)
        ge, gi = ca.vertcat(*geq), ca.vertcat(*gin)
        self._n_eq, self._n_in = ge.numel(), gi.numel()
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-10,
            "ipopt.constr_viol_tol": 1e-10,
        }
        opts.update(
            {("ipopt." + key if "." not in key else key): val for key, val in self.ipopt.items()}
        )
        self._solver = ca.nlpsol(
            f"bslip_ocp_N{N}", "ipopt", {"x": x, "p": P, "f": cost, "g": ca.vertcat(ge, gi)}, opts
        )
        self._info = ca.Function("info", [x, P], [ca.vertcat(*dts), ca.vertcat(*dxs)])
        self._nw = x.numel()
        self.build_time = time.perf_counter() - t0

    def _guess(self, vlo, theta):
        """The exact simulation at a constant touchdown angle, as the NLP's variables."""
        w, N = self.walker, self.N
        run = w.simulate(N, vlo[0], vlo[1], theta, vlo_vertical_speed=vlo[2])
        if not run.ok:
            raise InvalidParameterError(
                "apex",
                tuple(vlo),
                f"a VLO from which the neutral gait walks N steps ({run.reason})",
            )
        V = np.array([[e.y, e.dx, e.dy] for e in run.events])
        U = np.array([[theta, w.k]] * N)
        T, STD, SLO = np.zeros((N, 4)), np.zeros((N, 4)), np.zeros((N, 4))
        for i, s in enumerate(run.results):
            td, vb, lo, vn = s.touchdown, s.virtual_bottom, s.liftoff, s.vlo_next
            T[i] = [td.t, vb.t - td.t, lo.t - vb.t, vn.t - lo.t]
            STD[i] = [td.x, td.y, td.dx, td.dy]
            SLO[i] = [lo.x, lo.y, lo.dx, lo.dy]
        return np.r_[V.ravel(), U.ravel(), T.T.ravel(order="F"), STD.ravel(), SLO.ravel()]

    def solve(
        self,
        vlo,
        target,
        *,
        touchdown_angle_bounds=_D.touchdown_angle,
        stiffness_bounds=None,
        weights=_DEFAULT_WEIGHTS,
        warm_start: bool = True,
    ) -> OCPSolution:
        """Solve from the VLO ``(y, xdot[, ydot])`` for the per-step target ``(y*, xdot*)``.

        ``weights`` = (height, speed, stiffness effort, angle rate, VLO vertical
        speed), :class:`WalkingOCPOptions`' weight fields; ``stiffness_bounds``
        default its rule. Bounds and weights are validated there.
        """
        if len(weights) != len(_DEFAULT_WEIGHTS):
            raise InvalidParameterError("weights", weights, "five numbers")
        *tracking, vertical = weights
        given = {
            "touchdown_angle": touchdown_angle_bounds,
            "weights": dict(
                zip(("height", "speed", "stiffness", "angle_rate"), tracking, strict=True)
            ),
            "vertical_speed_weight": vertical,
        }
        if stiffness_bounds is not None:
            given["stiffness"] = stiffness_bounds
        o = replace(self.options, **given).resolved(self.walker)
        t0 = time.perf_counter()
        N, w = self.N, self.walker
        if self._solver is None:
            self._build()
        build = self.build_time if self._last is None else 0.0
        vlo = (
            np.r_[np.asarray(vlo, dtype=float), [0.0]][:3]
            if len(vlo) == 2
            else np.asarray(vlo, dtype=float)
        )
        tg = np.asarray(target, dtype=float)
        tg = np.tile(tg, (N, 1)) if tg.ndim == 1 else tg
        if tg.shape != (N, 2):
            raise InvalidParameterError("target", tg.shape, f"one (y, xdot) pair or {N}")
        kb, touchdown_angle_bounds = o.stiffness, o.touchdown_angle
        if not self.stiffness_update:
            kb = (w.k, w.k)
        lbx = np.r_[
            vlo,
            [-np.inf] * 3 * N,
            np.tile([touchdown_angle_bounds[0], kb[0]], N),
            np.full(4 * N, 1e-4),
            np.full(8 * N, -np.inf),
        ]
        ubx = np.r_[
            vlo,
            [np.inf] * 3 * N,
            np.tile([touchdown_angle_bounds[1], kb[1]], N),
            np.full(4 * N, 3.0),
            np.full(8 * N, np.inf),
        ]
        if warm_start and self._last is not None and self._last.ok:
            x0 = np.array(self._last.iterate["w"])
            x0[:3] = vlo
        else:
            th = w.neutral_angle(vlo[0], vlo[1])
            x0 = self._guess(vlo, th if np.isfinite(th) else 0.3)
        P = np.r_[tg.ravel(), o.cost_weights()]
        t1 = time.perf_counter()
        sol = self._solver(
            x0=np.clip(x0, lbx, ubx),
            p=P,
            lbx=lbx,
            ubx=ubx,
            lbg=np.zeros(self._n_eq + self._n_in),
            ubg=np.r_[np.zeros(self._n_eq), np.full(self._n_in, np.inf)],
        )
        stats = self._solver.stats()
        t_solve = time.perf_counter() - t1
        xs = np.array(sol["x"]).ravel()
        status, reason = _status(stats, xs)
        V = xs[: 3 * (N + 1)].reshape(N + 1, 3)
        U = xs[3 * (N + 1) : 3 * (N + 1) + 2 * N].reshape(N, 2)
        dts, dxs = (np.array(v).ravel() for v in self._info(xs, P))
        events, t, x = [], 0.0, 0.0
        for i in range(N + 1):
            events.append(EventState(t, x, float(V[i, 0]), float(V[i, 1]), float(V[i, 2])))
            if i < N:
                t, x = t + float(dts[i]), x + float(dxs[i])
        inputs = [
            {"touchdown_angle": float(U[i, 0]), "stiffness_update": float(U[i, 1])}
            for i in range(N)
        ]
        keep = ("return_status", "unified_return_status", "success", "iter_count")
        res = OCPSolution(
            status,
            reason,
            "exact_bslip",
            events,
            inputs,
            [tuple(map(float, r)) for r in tg],
            float(sol["f"]),
            int(stats.get("iter_count", -1)),
            {"build_s": build, "solve_s": t_solve, "total_s": time.perf_counter() - t0},
            {k: stats.get(k) for k in keep},
            [],
            {
                "w": xs.tolist(),
                "lam_g": np.array(sol["lam_g"]).ravel().tolist(),
                "lam_x": np.array(sol["lam_x"]).ravel().tolist(),
            },
        )
        self._last = res
        return res

    def replay(self, sol: OCPSolution, *, dense: bool = False):
        """The solution's inputs on :meth:`slipoc.BSLIP.simulate` (exact, event-locating)."""
        v = sol.apex[0]
        ctl = [dict(u) for u in sol.inputs]
        return self.walker.simulate(self.N, v.y, v.dx, ctl, vlo_vertical_speed=v.dy, dense=dense)


__all__ = ["WalkingOCP", "WalkingOCPOptions"]
