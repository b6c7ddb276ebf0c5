"""Stride transcriptions of the running SLIP behind one small protocol.

A transcription turns one stride, from the apex node that starts it to the
apex that ends it, into NLP variables, guard constraints and named handles
(:class:`StrideNodes`). The builder (:mod:`.builder`) knows only the protocol
:class:`Transcription`: ``build(ctx, apex, inputs, ground) -> StrideNodes``.
A new phase family (the walker's SS/DS phases, the actuated SLIP) is a new
class with that method; the builder does not change.

:class:`ExactStride`
    Flight in closed form (ballistic descent to touchdown, Ankarali 2010
    s.2), compression with stiffness k and decompression with k_d (Ankarali
    2010 eqs. (1)-(2), polar coordinates), each a free duration integrated by
    a fixed number of steps inside the graph, joined at a shooting node at the
    bottom with the guards ``rdot = 0`` (bottom) and leg force zero (liftoff,
    Ankarali 2010 eq. (14)) or ``r = r_lo`` with the force >= 0 (eq. (15)).
:class:`MapStride`
    An analytic apex-to-apex return map (``"geyer"``: Geyer 2005, ``"damped"``:
    Ankarali 2010 eqs. (3)-(17), ``"improved"``) inlined as SX.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING, Any, Protocol

import casadi as ca
import numpy as np

from ...errors import InvalidParameterError
from ...maps import running as R
from ...maps.running_stance import METHODS
from ...models import running as M
from ...sim import running as S
from ...sim.engine import dop853_step
from .nlp import NLPParts
from .quantities import EVENT_FIELDS, POLAR_FIELDS, Handle

if TYPE_CHECKING:  # (the slipoc package imports this one)
    from ...results import StrideResult
    from ...slip import SLIP

#: A stride's guess: ``[(symbol, value)]`` and the next apex ``(y, dx, advance)`` or None.
Guess = tuple[list[tuple[ca.SX, Any]], tuple[float, float, float] | None]

#: Durations every running stride names (``ocp.duration(i, phase)``) [s].
PHASES = ("descent", "compression", "decompression", "stance", "ascent", "stride")
INTEGRATORS = ("dop853", "rk4")


@dataclass(frozen=True)
class Leg:
    """The running leg's constants (from a ``slipoc.SLIP``) and the OCP's guard settings."""

    m: float
    k: float
    l0: float
    b: float
    g: float
    r_min: float
    free_liftoff_length: bool = False
    clearance: float = 0.01  # apex above the touchdown height [m] (keeps sqrt(2 gap/g) smooth)
    phase_time: tuple[float, float] = (1e-4, 2.0)  # bounds of a free phase duration [s]

    @classmethod
    def of(cls, leg: SLIP, **settings: Any) -> Leg:
        return cls(leg.m, leg.k, leg.l0, leg.b, leg.g, leg.collapse_length, **settings)

    def params(self, k: Any = None) -> list[Any]:
        """The model's ``params`` vector (``RunningParams.NAMES``), k replaced by ``k``."""
        return [self.m, self.k if k is None else k, self.l0, self.b, self.g, self.r_min]

    def p(self, r_lo: Any, k: Any = None) -> ca.SX:
        """The stance vector ``(m, k, l0, b, g, r_lo, r_min)`` (models.running.stance_vector)."""
        return ca.vertcat(*M.stance_vector(self.params(k), r_lo))


@dataclass
class StrideNodes:
    """What a transcription gives the builder for one stride (world frame).

    ``touchdown``, ``bottom``, ``liftoff``: event handles (``t x y dx dy`` and
    the polar ``r theta rdot thetadot``); ``end``: the apex the stride reaches
    (``t x y dx dy``), tied to the next apex node by the builder;
    ``foot_x``: the foot's x [m]; ``durations``: :data:`PHASES` [s];
    ``leg_force``, ``stance_times``: the axial leg force [N] at the stance grid
    points and their times [s] (exact strides only, else None); ``guess``:
    ``guess(apex_y, apex_dx, inputs, ground) -> ([(symbol, value)], (y, dx, advance) or None)``.
    """

    kind: str
    touchdown: Handle
    bottom: Handle
    liftoff: Handle
    end: Handle
    foot_x: ca.SX
    durations: dict[str, ca.SX]
    guess: Callable[..., Guess]
    leg_force: ca.SX | None = None
    stance_times: ca.SX | None = None
    extra: dict = field(default_factory=dict)


class Transcription(Protocol):
    """One stride's transcription: ``build`` adds its variables and guards to ``nlp``."""

    kind: str

    def build(
        self, nlp: NLPParts, prefix: str, leg: Leg, apex: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes: ...


def check_steps(n: object) -> int:
    """A fixed step count per phase: an integer in [1, 400]."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 400:
        raise InvalidParameterError("steps_per_phase", n, "an integer in [1, 400]")
    return n


def _event(label: str, t: ca.SX, cart: ca.SX, xs: ca.SX | None = None) -> Handle:
    vals = dict(zip(EVENT_FIELDS, [t, cart[0], cart[1], cart[2], cart[3]], strict=True))
    if xs is not None:
        vals.update(zip(POLAR_FIELDS, [xs[0], xs[1], xs[2], xs[3]], strict=True))
    return Handle(label, vals)


def _rk4(f: Callable[[ca.SX, ca.SX], ca.SX], x: ca.SX, p: ca.SX, h: ca.SX) -> ca.SX:
    k1 = f(x, p)
    k2 = f(x + h / 2 * k1, p)
    k3 = f(x + h / 2 * k2, p)
    k4 = f(x + h * k3, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@cache
def _phase_grid(n: int, integrator: str) -> ca.Function:
    """``(xs0, p, T) -> [xs_0 .. xs_n]``: ``n`` fixed steps of Ankarali 2010 eqs. (1)-(2).

    One SX Function per (n, integrator), built once per process; calling it on
    the NLP's SX symbols inlines it, so the NLP stays one SX graph with exact
    derivatives while each stride costs no Python-level graph construction.
    """
    x0, p, T = ca.SX.sym("xs", 4), ca.SX.sym("p", len(M.PARAMS)), ca.SX.sym("T")
    h, x, out = T / n, x0, [x0]
    for _ in range(n):
        x = (
            dop853_step(M.stance_rhs, x, p, h)[0]
            if integrator == "dop853"
            else _rk4(M.stance_rhs, x, p, h)
        )
        out.append(x)
    return ca.Function(f"slip_stance_grid_{integrator}_{n}", [x0, p, T], [ca.horzcat(*out)])


class ExactStride:
    """Exact stance phases with free durations (multiple shooting, bottom node).

    Parameters
    ----------
    steps_per_phase : int
        Fixed integration steps per stance phase (compression, decompression).
    integrator : {"dop853", "rk4"}
        The fixed step inside the graph: DOP853 (Hairer et al., the exact
        simulator's scheme; today's ``RunningOCP``) or classical RK4 (cheaper
        per step, 4th order).
    """

    kind = "exact"

    def __init__(self, steps_per_phase: int = 16, integrator: str = "dop853") -> None:
        check_steps(steps_per_phase)
        if integrator not in INTEGRATORS:
            raise InvalidParameterError("integrator", integrator, f"one of {INTEGRATORS}")
        self.n, self.integrator = steps_per_phase, integrator

    def __repr__(self) -> str:
        return f"ExactStride(steps_per_phase={self.n}, integrator={self.integrator!r})"

    def _grid(self, nlp: NLPParts, name: str, x: ca.SX, p: ca.SX, T: ca.SX) -> list[ca.SX]:
        out = nlp.call(name, _phase_grid(self.n, self.integrator), x, p, T)
        return [out[:, j] for j in range(self.n + 1)]

    def build(
        self, nlp: NLPParts, prefix: str, leg: Leg, apex: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes:
        y, v, th = apex.y, apex.dx, u.touchdown_angle
        kd, rlo = u.decompression_stiffness, u.liftoff_length
        p, p_d = leg.p(rlo), leg.p(rlo, kd)
        gap, t_td, x_td, y_td, dx_td, dy_td, foot_rel, xs_td = M.touchdown_from_apex(
            y, v, th, ground, p
        )
        lo_t, hi_t = leg.phase_time
        tc_init = 0.5 * math.pi * math.sqrt(leg.m / leg.k)
        Tc = nlp.variable(f"{prefix}.compression_time", 1, lo_t, hi_t, tc_init)
        Td = nlp.variable(f"{prefix}.decompression_time", 1, lo_t, hi_t, tc_init)
        XB = nlp.variable(f"{prefix}.bottom_state", 4, -np.inf, np.inf, [leg.l0, 0, 0, 0])
        comp = self._grid(nlp, f"{prefix}.compression", xs_td, p, Tc)
        dec = self._grid(nlp, f"{prefix}.decompression", XB, p_d, Td)
        xlo = dec[-1]
        foot_x = apex.x + foot_rel
        cb = M.polar_to_cartesian(XB, foot_x, ground)
        cl = M.polar_to_cartesian(xlo, foot_x, ground)
        t_up, xa, ya, dxa = M.apex_from_liftoff(cl[0], cl[1], cl[2], cl[3], leg.g)
        force_lo = M.leg_force(xlo, p_d)
        nlp.constraint(f"{prefix}.touchdown_gap", gap - leg.clearance, 0.0, np.inf)
        nlp.constraint(f"{prefix}.touchdown_approach", -xs_td[2], 0.0, np.inf)
        nlp.constraint(f"{prefix}.bottom_continuity", XB - comp[-1])
        nlp.constraint(f"{prefix}.bottom_guard", XB[2])
        nlp.constraint(f"{prefix}.bottom_collapse", XB[0] - leg.r_min, 0.0, np.inf)
        if leg.free_liftoff_length:
            nlp.constraint(f"{prefix}.liftoff_guard", xlo[0] - rlo)
            nlp.constraint(f"{prefix}.liftoff_force", force_lo, 0.0, np.inf)
        else:
            nlp.constraint(f"{prefix}.liftoff_guard", force_lo)
        nlp.constraint(f"{prefix}.liftoff_upward", cl[3], 0.0, np.inf)
        t0, tb = apex.t + t_td, apex.t + t_td + Tc
        tl = tb + Td
        force = ca.vertcat(
            *[M.leg_force(s, p) for s in comp[:-1]], *[M.leg_force(s, p_d) for s in dec]
        )
        times = ca.vertcat(
            *[t0 + j * Tc / self.n for j in range(self.n)],
            *[tb + j * Td / self.n for j in range(self.n + 1)],
        )
        td_cart = ca.vertcat(apex.x + x_td, y_td, dx_td, dy_td)

        def guess(y0: float, v0: float, uu: Mapping[str, float], hg: float) -> Guess:
            vals = _exact_guess(leg, y0, v0, uu, hg)
            if vals is None:
                return [], None
            tc, td, xb, nxt = vals
            return [(Tc, tc), (Td, td), (XB, xb)], nxt

        return StrideNodes(
            "exact",
            _event(f"{prefix}.touchdown", t0, td_cart, xs_td),
            _event(f"{prefix}.bottom", tb, cb, XB),
            _event(f"{prefix}.liftoff", tl, cl, xlo),
            Handle(f"{prefix}.end", {"t": tl + t_up, "x": xa, "y": ya, "dx": dxa, "dy": 0 * ya}),
            foot_x,
            {
                "descent": t_td,
                "compression": Tc,
                "decompression": Td,
                "stance": Tc + Td,
                "ascent": t_up,
                "stride": t_td + Tc + Td + t_up,
            },
            guess,
            force,
            times,
            {"leg_angle": ca.vertcat(*[st[1] for st in comp[:-1]], *[st[1] for st in dec])},
        )


def simulate_stride(
    leg: Leg,
    y: float,
    v: float,
    u: Mapping[str, float],
    hg: float,
    *,
    kd: float | None = None,
) -> StrideResult:
    """One stride of the exact simulator (sim/running.py) from an apex with the inputs ``u``."""
    params = M.RunningParams(leg.m, leg.k, leg.l0, leg.b, leg.g, leg.r_min)
    inputs = M.StrideInputs.of(
        params,
        u["touchdown_angle"],
        u["decompression_stiffness"] if kd is None else kd,
        u["liftoff_length"] if leg.free_liftoff_length else None,
        hg,
    )
    return S.stride(params, inputs, y, v)


def _exact_guess(
    leg: Leg, y: float, v: float, u: Mapping[str, float], hg: float
) -> tuple[float, float, np.ndarray, tuple[float, float, float] | None] | None:
    """Phase times, bottom state and next apex of the exact simulator (None if it fails)."""
    s = simulate_stride(leg, y, v, u, hg)
    if s.touchdown is None or s.bottom is None or s.liftoff is None:  # (a bottom has a touchdown)
        return None
    b = s.bottom
    xb = np.array([b.r, b.theta, 0.0, b.thetadot])
    nxt = (s.apex.y, s.apex.dx, s.apex.x) if s.apex is not None else None
    return b.t - s.touchdown.t, s.liftoff.t - b.t, xb, nxt


class MapStride:
    """An analytic apex return map as the stride transition (no stance variables).

    ``method``: ``"geyer"`` (Geyer 2005), ``"damped"`` (Ankarali 2010 eqs.
    (3)-(17)) or ``"improved"`` (maps/running_stance.py). The leg force inside
    the stride is not a quantity of a map (:class:`UnavailableQuantityError`).
    """

    def __init__(self, method: str = "damped") -> None:
        if method not in METHODS:
            raise InvalidParameterError("map", method, f"one of {METHODS}")
        self.method = method
        self.kind = f"map:{method}"

    def __repr__(self) -> str:
        return f"MapStride({self.method!r})"

    def build(
        self, nlp: NLPParts, prefix: str, leg: Leg, apex: Handle, u: Handle, ground: ca.SX
    ) -> StrideNodes:
        kd, rlo = u.decompression_stiffness, u.liftoff_length
        f = R.apex_to_apex(self.method)
        out = f(apex.y, apex.dx, leg.params(), ca.vertcat(u.touchdown_angle, kd, rlo, ground))
        td, bt, lo, ap, foot_rel, gap, xs_td, xs_b, xs_lo = out[:9]
        nlp.constraint(f"{prefix}.touchdown_gap", gap - leg.clearance, 0.0, np.inf)
        nlp.constraint(f"{prefix}.liftoff_upward", lo[4], 0.0, np.inf)
        nlp.constraint(f"{prefix}.bottom_height", bt[2] - ground - leg.r_min, 0.0, np.inf)

        def ev(label: str, vec: ca.SX, xs: ca.SX | None) -> Handle:
            return _event(label, apex.t + vec[0], ca.vertcat(apex.x + vec[1], vec[2:5]), xs)

        def guess(y0: float, v0: float, uu: Mapping[str, float], hg: float) -> Guess:
            inputs = [uu[n] for n in M.StrideInputs.NAMES[:3]] + [hg]
            res = f(y0, v0, leg.params(), inputs)
            a = np.array(res[3]).ravel()
            ok = float(res[5]) > 0 and np.all(np.isfinite(a)) and float(res[2][4]) > 0
            return [], ((float(a[2]), float(a[3]), float(a[1])) if ok else None)

        return StrideNodes(
            self.kind,
            ev(f"{prefix}.touchdown", td, xs_td),
            ev(f"{prefix}.bottom", bt, xs_b),
            ev(f"{prefix}.liftoff", lo, xs_lo),
            ev(f"{prefix}.end", ap, None),
            apex.x + foot_rel,
            {
                "descent": td[0],
                "compression": bt[0] - td[0],
                "decompression": lo[0] - bt[0],
                "stance": lo[0] - td[0],
                "ascent": ap[0] - lo[0],
                "stride": ap[0],
            },
            guess,
        )


def transcription(spec: str | Transcription) -> Transcription:
    """A transcription from a name (``"exact"``, ``"geyer"``, ``"damped"``, ``"improved"``)."""
    if isinstance(spec, str):
        if spec == "exact":
            return ExactStride()
        if spec in METHODS:
            return MapStride(spec)
        raise InvalidParameterError("stride", spec, f"'exact', one of {METHODS} or a transcription")
    if not callable(getattr(spec, "build", None)):
        raise InvalidParameterError("stride", spec, "a name or an object with a build method")
    return spec
