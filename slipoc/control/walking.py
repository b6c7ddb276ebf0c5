"""Walking controllers of the bipedal SLIP on Shahbazi 2017's VLO return maps (Shahbazi 2017 s.6).

**Touchdown-angle policy (61).** At every VLO ``s = (y, dx, dy)``:
``theta* = argmin || W (s* - P(s, theta)) ||`` over ``theta in (theta_lo, theta_hi]``,
``P`` a VLO return map (PB by default, as the seed), ``s*`` the desired next
VLO (the seed: the initial state), ``W`` diagonal weights (1: the seed's plain
norm). Shahbazi 2017's ``65 deg <= alpha < 90 deg`` is ``0 < theta <= 25 deg`` from
the vertical. Method: a scan of ``n_scan`` angles brackets the best cell (the
cost is multimodal and the map fails at some angles, which then cost
:data:`FAILED_COST`), a bounded Brent search (``scipy.optimize.minimize_scalar``)
refines it on the two cells beside the best point; every map call goes through
:class:`~slipoc.codegen.FastCall` on the compiled map (~30 us; ~40 per decision).

**Energy-regulating stiffness update (62)-(63).** At the virtual bottom ``s_b``
both legs' stiffness becomes ``k' = k + 2 (E_v0 - E_v) / ((l0 - l_bh)^2 +
(l0 - l_bf)^2)``, ``E_v`` the energy of the next VLO ``H(s_b)`` predicted by
Shahbazi 2017's UM map H (virtual bottom -> liftoff -> VLO), composed here
(:func:`vb_to_vlo_function`) from :mod:`slipoc.maps.walking_um`'s pieces.

Choices the seed leaves open (docs/walking-control.md): every step starts
again at the nominal stiffness (``stiffness_reset``; carried over, the
stiffness ratchets up); a damped walker's policy predicts by default with
``map="um_regulated"`` (:func:`regulated_map_function`: the UM map with the
damping and the update (63) will make); ``iterations > 1`` repeats (63) with
H at the updated stiffness (1 is the seed's formula).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

from .._common import Run
from ..errors import InvalidParameterError, SolveError
from ..options import (
    Array,
    Count,
    Flag,
    Number,
    Range,
    Refusals,
    Scaled,
    Schema,
    Text,
    documented,
    field_of,
    param,
)
from ..results import EventState, StepResult
from ..validation import check_real
from .walking_maps import _fast, regulated_map_function, vb_to_vlo_function  # noqa: F401

if TYPE_CHECKING:
    from ..codegen import FastCall

if TYPE_CHECKING:  # (bslip is imported where used: it imports this package)
    from ..bslip import BSLIP

FloatArray = npt.NDArray[np.float64]
#: A VLO state ``(y, dx, dy)`` [m, m/s] as numbers.
VLOVector = Sequence[float] | FloatArray

#: Shahbazi 2017 (61): alpha in [65, 90) deg from the horizontal, i.e. theta in (0, 25 deg].
THETA_MAX = math.radians(25.0)
#: Cost of a touchdown angle at which the map predicts a failed step [m, m/s as numbers].
FAILED_COST = 1e3
#: Angle maps of the policy.
POLICY_MAPS = ("pb", "um", "um_regulated")
#: The map's validity flags that must all be set for a usable prediction.
_FLAGS = ("touchdown_found", "liftoff_found", "vlo_found", "hind_loaded", "fore_loaded")

#: What each :class:`TouchdownDecision` status means.
DECISION_STATUSES = {
    "ok": "interior minimiser of (61) on the map",
    "at_bound": "the minimiser is at a bound of the angle interval (the map wants a "
    "flatter or steeper leg than allowed)",
    "failed": "the map predicts a failed step at every scanned angle: the previous "
    "angle (or the interval's middle) is applied",
}


#: A touchdown angle from the vertical, as (61) may choose it [rad]: [0, pi/2).
ANGLE = Number(0.0, math.pi / 2, high_open=True)


@documented
@dataclass(frozen=True, kw_only=True)
class TouchdownPolicyOptions(Schema):
    """Settings of :class:`TouchdownPolicy` (SI units); the walking studies' keys too."""

    touchdown_angle_bounds: tuple = param(
        "Angle interval (theta_lo, theta_hi] of (61), from the vertical; theta_lo is open "
        "(the scan starts 1e-6 rad above it). Default Shahbazi 2017's alpha in "
        "[65, 90) deg.",
        Range(ANGLE),
        (0.0, THETA_MAX),
        unit="rad",
    )
    map: str | None = param(
        'The return map P of (61): "pb", "um" or "um_regulated" (the UM map with the '
        'damping and the coming update (63)); none: "pb" for a lossless walker '
        '(Shahbazi 2017 s.6.1), "um_regulated" for a damped one.',
        Text(POLICY_MAPS),
        None,
    )
    weights: tuple = param(
        "Weights of the next-VLO errors in y, dx, dy (three numbers).",
        Array(Number(0.0)),
        (1.0, 1.0, 1.0),
        unit="1/m, s/m, s/m",
    )
    n_scan: int = param(
        "Angles of the bracketing scan (26: 1 deg apart over 25 deg).", Count(10000, low=3), 26
    )
    xtol: float = param(
        "Absolute angle tolerance of the Brent search.",
        Number(0.0, low_open=True),
        1e-6,
        unit="rad",
    )
    search: str = param(
        'How (61) is minimised: "scan" (the scan and the bounded Brent search above) or '
        '"local" (a safeguarded secant on the slope from the previous decision, '
        "slipoc.control.walking_local, a few map evaluations; the scan where it fails or "
        'for the first decision; maps "pb" and "um" only). For a control loop: '
        "from an unrelated previous state it can stop at a worse local minimiser.",
        Text(("scan", "local")),
        "scan",
    )
    local_steps: int = param(
        'Steps of the "local" search after its start before it gives up for the scan.',
        Count(100, low=1),
        8,
    )
    regulation_iterations: int = param(
        'Repetitions of (63) inside the "um_regulated" prediction (1: the seed\'s formula).',
        Count(20),
        1,
    )
    compiled: bool = param(
        "Compile the map to C (cached); false uses casadi's virtual machine.", Flag(), True
    )

    def map_for(self, walker: Any) -> str:
        """The map the policy predicts with on ``walker`` (``map``, or its rule for none)."""
        return self.map or ("pb" if walker.b == 0 else "um_regulated")

    def _cross(self) -> Refusals:
        if len(self.weights) != 3:
            yield ("weights",), f"must be three numbers (y, dx, dy); got {len(self.weights)}"
        if self.search == "local" and self.map == "um_regulated":
            yield ("search",), 'the "local" search needs the map "pb" or "um"'


@dataclass
class TouchdownDecision:
    """One decision of (61): ``status`` (:data:`DECISION_STATUSES`), ``reason``,
    ``touchdown_angle`` [rad from the vertical], ``predicted`` (the map's next
    VLO ``(y, dx, dy)``, NaN if failed), ``cost`` (the weighted error norm),
    ``evaluations`` (map calls), ``solve_time`` [s], ``k_update`` (the
    stiffness the prediction assumed after the virtual bottom [N/m])."""

    status: str
    reason: str
    touchdown_angle: float
    predicted: tuple[float, float, float]
    cost: float
    evaluations: int
    solve_time: float
    k_update: float

    @property
    def alpha(self) -> float:
        """Shahbazi 2017's touchdown angle from the horizontal [rad]."""
        return math.pi / 2 - self.touchdown_angle

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> TouchdownDecision:
        if self.status == "failed":
            raise SolveError(f"touchdown policy failed: {self.reason}")
        return self


class TouchdownPolicy:
    """Shahbazi 2017 (61): the touchdown angle minimising the predicted next-VLO error.

    Parameters
    ----------
    walker : slipoc.BSLIP
        The model the map describes (its nominal m, k, l0, b, g).
    options : TouchdownPolicyOptions, optional

    Examples
    --------
    >>> import slipoc
    >>> w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    >>> pol = TouchdownPolicy(w)
    >>> d = pol.decide((0.96, 1.2185, 0.0), target=(0.96, 1.2185, 0.0))
    >>> d.status, 65 <= math.degrees(d.alpha) < 90, d.cost < 1e-3
    ('ok', True, True)
    """

    def __init__(self, walker: BSLIP, options: TouchdownPolicyOptions | None = None) -> None:
        if options is not None and not isinstance(options, TouchdownPolicyOptions):
            raise InvalidParameterError("options", options, "a TouchdownPolicyOptions")
        o = TouchdownPolicyOptions() if options is None else options
        lo, hi = o.touchdown_angle_bounds
        kind = o.map_for(walker)
        # PB is lossless only: for a damped walker it predicts the walker without its damper.
        kind_note = "lossless PB prediction of a damped walker" if kind == "pb" and walker.b else ""
        self.walker, self.options, self.map, self.note = walker, o, kind, kind_note
        self.lower, self.upper = lo + 1e-6, hi
        b = 0.0 if kind == "pb" else walker.b
        self.p = np.array([walker.m, walker.k, walker.l0, b, walker.g])
        self.w = np.asarray(o.weights, dtype=float)
        if o.search == "local" and kind == "um_regulated":
            raise InvalidParameterError(
                "options.search",
                o.search,
                'the "scan" search on a damped walker (map "um_regulated")',
            )
        self._fc = _fast(kind, o.compiled, o.regulation_iterations)
        self._res = _residual(kind, o.compiled) if o.search == "local" else None
        self._third = None  # k_update for "pb"/"um", E_target for "um_regulated"
        self._last: float | None = None
        self._local_evaluations = 0

    def predict(
        self, vlo: VLOVector, theta: float, target_energy: float | None = None
    ) -> tuple[FloatArray, float]:
        """The map's next VLO ``(y, dx, dy)`` (NaN on a failed step) and its ``k_update``."""
        fc = self._fc
        third = (
            self.walker.k
            if self.map != "um_regulated"
            else (self.walker.vlo_energy(*vlo) if target_energy is None else target_energy)
        )
        params = np.append(self.p, self.walker.parameters.min_length)  # WalkingParams.NAMES
        if self.map == "um_regulated":
            fc(vlo, theta, third, params)
        else:  # the step map's (vlo, params, inputs)
            fc(vlo, params, [theta, third])
        s = fc.output("s_vlo")
        ok = np.all(np.isfinite(s)) and s[2] > 0 and all(fc.output(n)[0] > 0.5 for n in _FLAGS)
        k_up = float(fc.output("k_update")[0]) if self.map == "um_regulated" else self.walker.k
        return (s[1:].copy() if ok else np.full(3, np.nan)), k_up

    def predict_step(
        self, vlo: VLOVector, theta: float, target_energy: float | None = None
    ) -> StepResult:
        """The map's whole predicted step as a :class:`~slipoc.StepResult` (status and events)."""
        from ..maps import walking as MW

        _, k_up = self.predict(vlo, theta, target_energy)
        out = {n: self._fc.output(n) for n in MW.STEP_OUT}
        return MW.step_result("um" if self.map != "pb" else "pb", out, vlo, theta, self.p, k_up)

    def decide(
        self,
        vlo: EventState | VLOVector,
        target: VLOVector,
        target_energy: float | None = None,
    ) -> TouchdownDecision:
        """The angle of (61) at the VLO ``vlo`` (``(y, dx, dy)`` or an EventState).

        ``target`` is the desired next VLO ``(y*, dx*, dy*)``; ``target_energy``
        [J] the ``E_v0`` of the regulated prediction (default: ``vlo``'s energy).
        """
        t0 = time.perf_counter()
        if isinstance(vlo, EventState):
            vlo = (vlo.y, vlo.dx, vlo.dy)
        x = np.asarray(vlo, dtype=float)
        xt = np.asarray(target, dtype=float)
        n = [0]

        def cost(th: float) -> float:
            n[0] += 1
            nxt, _ = self.predict(x, th, target_energy)
            c = float(np.linalg.norm(self.w * (nxt - xt)))
            return c if math.isfinite(c) else FAILED_COST

        # The local search from the previous decision, the scan where it fails; the first
        # decision is the scan's (from the interval's middle the search can stop at a local
        # minimiser the scan ranks below its best: benchmarks/realtime.py's walks).
        if self._res is not None and self._last is not None:
            local = self._local(x, xt)
            if local is not None:
                local.solve_time = time.perf_counter() - t0
                return local
            n[0] = self._local_evaluations
        grid = np.linspace(self.lower, self.upper, self.options.n_scan)
        costs = np.array([cost(t) for t in grid])
        i = int(np.argmin(costs))
        if costs[i] >= FAILED_COST:
            th = self._last if self._last is not None else 0.5 * (self.lower + self.upper)
            nxt, k_up = self.predict(x, th, target_energy)
            return TouchdownDecision(
                "failed",
                "the map predicts a failed step at every scanned angle",
                th,
                tuple(nxt),
                math.inf,
                n[0],
                time.perf_counter() - t0,
                k_up,
            )
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        r = minimize_scalar(
            cost, bounds=(a, b), method="bounded", options={"xatol": self.options.xtol}
        )
        th, c = (float(r.x), float(r.fun)) if r.fun <= costs[i] else (float(grid[i]), costs[i])
        nxt, k_up = self.predict(x, th, target_energy)
        return self._settled(th, nxt, c, n[0], time.perf_counter() - t0, k_up)

    def _settled(
        self, th: float, nxt: FloatArray, c: float, n: int, dt: float, k_up: float
    ) -> TouchdownDecision:
        """The decision at the minimiser ``th`` (ok, or at_bound within 2 xtol of a bound),
        remembered as the previous angle."""
        edge = self.options.xtol * 2
        at = th <= self.lower + edge or th >= self.upper - edge
        self._last = th
        return TouchdownDecision(
            "at_bound" if at else "ok",
            "minimiser at an angle bound" if at else self.note,
            th,
            (float(nxt[0]), float(nxt[1]), float(nxt[2])),  # (y, dx, dy)
            c,
            n,
            dt,
            k_up,
        )

    def _local(self, x: FloatArray, xt: FloatArray) -> TouchdownDecision | None:
        """The decision of the local search (:mod:`slipoc.control.walking_local`) from the
        previous angle; None where it fails."""
        from . import walking_local as WL

        fc = self._res
        assert fc is not None

        def evaluate(th: float) -> tuple[float, float, float, float, FloatArray]:
            ok, c, g, hg, pred = fc(th, x, xt, self.p, self.w)
            return float(ok[0]), float(c[0]), float(g[0]), float(hg[0]), pred

        assert self._last is not None
        o = self.options
        st = WL.search(evaluate, self._last, self.lower, self.upper, o.xtol, o.local_steps)
        self._local_evaluations = int(st[14])
        if st[15] != WL.CONVERGED:
            return None
        return self._settled(float(st[0]), st[4:7], float(st[1]), int(st[14]), 0.0, self.walker.k)

    def reset(self) -> None:
        """Forget the previous angle (the fallback of a failed decision)."""
        self._last = None


@cache
def _residual(kind: str, compiled: bool) -> FastCall:
    """The local search's map with its slope, one FastCall per process."""
    from ..codegen import FastCall
    from . import walking_local as WL

    return FastCall(WL.residual_function(kind), compiled=compiled)


# -- the energy-regulating stiffness update (63) ---------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class EnergyRegulatorOptions(Schema):
    """Settings of :class:`EnergyRegulator` (SI units)."""

    stiffness_bounds: tuple = param(
        "Allowed updated stiffness k' [lower, upper]; a clipped update is reported "
        '(StiffnessDecision.status = "clipped").',
        Range(Number(0.0, low_open=True)),
        Scaled("k", 0.5, 10.0),
        unit="N/m",
    )
    iterations: int = param(
        "Repetitions of (63) with H at the updated stiffness (1: the seed's formula).",
        Count(20),
        1,
    )
    compiled: bool = field_of(TouchdownPolicyOptions, "compiled")


@dataclass
class StiffnessDecision:
    """One update (63): ``status`` (``"ok"``, ``"clipped"``, ``"failed"``: H found no
    liftoff or VLO, the stiffness is left at ``k``), ``stiffness`` [N/m] applied,
    ``predicted_energy`` ``E_v`` [J] of H at the nominal stiffness, ``target_energy``
    ``E_v0`` [J], ``virtual_bottom`` (the exact state), ``solve_time`` [s]."""

    status: str
    stiffness: float
    predicted_energy: float
    target_energy: float
    virtual_bottom: EventState
    solve_time: float


class EnergyRegulator:
    """Shahbazi 2017 (63) at the exact virtual bottom, with Shahbazi 2017's H predicting ``E_v``.

    Call it with the virtual-bottom :class:`~slipoc.EventState` (it is the
    ``stiffness_update`` callable of :meth:`slipoc.BSLIP.step`); it returns
    ``k'`` and appends a :class:`StiffnessDecision` to ``decisions``.

    Examples
    --------
    >>> import slipoc
    >>> w = slipoc.BSLIP(80.0, 16500.0, 1.0, b=2 * 0.1 * (80.0 * 16500.0) ** 0.5)
    >>> reg = EnergyRegulator(w, target_energy=826.0)
    >>> s = w.step(0.97, 1.197, 0.38, stiffness_update=reg)
    >>> s.ok, reg.decisions[0].stiffness > w.k     # energy is added
    (True, True)
    """

    def __init__(
        self,
        walker: BSLIP,
        target_energy: float,
        options: EnergyRegulatorOptions | None = None,
    ) -> None:
        if options is not None and not isinstance(options, EnergyRegulatorOptions):
            raise InvalidParameterError("options", options, "an EnergyRegulatorOptions")
        o = (EnergyRegulatorOptions() if options is None else options).resolved(walker)
        self.walker, self.options = walker, o
        self.target_energy = check_real("target_energy", target_energy, 0.0, low_open=True)
        self.k_lo, self.k_hi = o.stiffness_bounds
        self._fc = _fast("H", o.compiled)
        self.decisions: list[StiffnessDecision] = []

    def predict(
        self, vb: EventState, stiffness: float | None = None, energy_stiffness: float | None = None
    ) -> tuple[FloatArray, float]:
        """``(s_v, E_v)`` of H from the virtual bottom ``vb`` (step frame, hind foot at 0).

        H runs with ``stiffness`` (default nominal); ``E_v`` is measured with
        ``energy_stiffness`` (default nominal: the stiffness the next step
        starts with under the reset), NaN when H finds no liftoff or VLO.
        """
        w = self.walker
        k = w.k if stiffness is None else stiffness
        x_f = vb.x + vb.y * math.tan(vb.extra["theta_f"])  # theta_f = atan2(x_f - x, y)
        ke = w.k if energy_stiffness is None else energy_stiffness
        params = [w.m, k, w.l0, w.b, w.g, w.parameters.min_length]  # WalkingParams.NAMES
        out = self._fc([vb.x, vb.y, vb.dx, vb.dy], x_f, params, ke)
        s_v = out[0].copy()
        ok = out[4][0] > 0.5 and out[5][0] > 0.5 and np.all(np.isfinite(s_v))
        return s_v, (float(out[1][0]) if ok else math.nan)

    def __call__(self, vb: EventState, stiffness: float | None = None) -> float:
        """``k'`` at the virtual bottom ``vb``; ``stiffness`` is the ``k`` of (63)
        (default the nominal one; the current one when the stiffness carries over)."""
        t0 = time.perf_counter()
        w = self.walker
        base = w.k if stiffness is None else float(stiffness)
        den = (w.l0 - vb.extra["l_h"]) ** 2 + (w.l0 - vb.extra["l_f"]) ** 2
        k, e_first, status = base, math.nan, "ok"
        for j in range(self.options.iterations):
            _, e_v = self.predict(vb, k, base)
            if j == 0:
                e_first = e_v
            if not math.isfinite(e_v):
                k, status = base, "failed"
                break
            k = k + 2.0 * (self.target_energy - e_v) / den
        if status == "ok" and not self.k_lo <= k <= self.k_hi:
            k, status = min(max(k, self.k_lo), self.k_hi), "clipped"
        self.decisions.append(
            StiffnessDecision(
                status, float(k), e_first, self.target_energy, vb, time.perf_counter() - t0
            )
        )
        return float(k)


# -- closed loop --------------------------------------------------------------------------------
@dataclass
class WalkingControlRun:
    """A controlled walk on the exact model.

    ``run`` is the plant's :class:`~slipoc._common.Run` (``events``: the VLO
    sequence, world frame); ``decisions`` one :class:`TouchdownDecision` per
    step (None where the angle was given); ``stiffness`` one
    :class:`StiffnessDecision` per step with an update; ``target`` the desired
    VLO ``(y, dx, dy)``; ``target_energy`` ``E_v0`` [J]; ``energies`` the
    VLO energies [J] (nominal stiffness under reset).
    """

    run: Run
    decisions: list
    stiffness: list
    target: tuple[float, float, float]
    target_energy: float
    energies: list[float] = field(default_factory=list)

    @property
    def status(self) -> str:
        return self.run.status

    @property
    def n_steps(self) -> int:
        """Steps completed in a row from the start."""
        return len(self.run.events) - 1

    def stable(self, n_required: int = 50) -> bool:
        """Shahbazi 2017 footnote 8: at least ``n_required`` steps in a row."""
        return self.n_steps >= n_required

    @property
    def touchdown_angles(self) -> list[float]:
        return [u["touchdown_angle"] for u in self.run.inputs]


def walk(
    walker: BSLIP,
    n_steps: int,
    vlo_height: float,
    vlo_speed: float,
    *,
    vlo_vertical_speed: float = 0.0,
    touchdown_angle: float | None = None,
    policy: TouchdownPolicy | None = None,
    regulator: EnergyRegulator | None = None,
    target: VLOVector | None = None,
    stiffness_reset: bool = True,
    dense: bool = False,
) -> WalkingControlRun:
    """Walk ``n_steps`` exact steps (``BSLIP.step(method="exact")``) under the controllers.

    Parameters
    ----------
    walker : slipoc.BSLIP
        The plant, nominal stiffness ``walker.k``.
    touchdown_angle : float, optional
        A constant angle [rad] (the uncontrolled walker); else ``policy`` decides.
    policy : TouchdownPolicy, optional
        Default ``TouchdownPolicy(walker)`` when no constant angle is given.
    regulator : EnergyRegulator, optional
        The stiffness update (63) at every virtual bottom.
    target : (y, dx, dy), optional
        Desired next VLO; default the initial VLO state (the seed's choice).
    stiffness_reset : bool
        Each step starts at the nominal stiffness (default); False carries the
        updated stiffness over, as :meth:`slipoc.BSLIP.simulate` does.

    The run stops at the first failed step (its status is the run's).
    """
    from ..bslip import BSLIP

    if not isinstance(n_steps, int) or n_steps < 1:
        raise InvalidParameterError("n_steps", n_steps, "an integer >= 1")
    if touchdown_angle is None and policy is None:
        policy = TouchdownPolicy(walker)
    if policy is not None:
        policy.reset()
    tgt_list = [
        float(v)
        for v in (target if target is not None else (vlo_height, vlo_speed, vlo_vertical_speed))
    ]
    if len(tgt_list) != 3:
        raise InvalidParameterError("target", target, "a VLO state (y, dx, dy)")
    tgt = (tgt_list[0], tgt_list[1], tgt_list[2])
    e0 = (
        walker.vlo_energy(vlo_height, vlo_speed, vlo_vertical_speed)
        if regulator is None
        else regulator.target_energy
    )
    vlo = EventState(0.0, 0.0, float(vlo_height), float(vlo_speed), float(vlo_vertical_speed))
    events, results, inputs, offsets, decisions = [vlo], [], [], [], []
    energies = [walker.vlo_energy(vlo.y, vlo.dx, vlo.dy)]
    plant, status, reason = walker, "ok", ""
    n_reg = 0 if regulator is None else len(regulator.decisions)
    for i in range(n_steps):
        d = None if policy is None else policy.decide(vlo, tgt, e0)
        decisions.append(d)
        th = touchdown_angle if d is None else d.touchdown_angle
        assert th is not None  # (no policy only with a constant angle)
        if vlo.y > plant.l0:
            s = StepResult(status="airborne", reason="the VLO is above the leg length")
        else:
            upd = (
                None if regulator is None else (lambda vb, k=plant.k: regulator(vb, k))
            )  # (63)'s k: the step's stiffness
            s = plant.step(vlo.y, vlo.dx, th, vlo.dy, stiffness_update=upd, dense=dense)
        results.append(s)
        inputs.append(
            {
                "touchdown_angle": float(th),
                "stiffness": plant.k,
                "stiffness_after_bottom": s.stiffness_after_bottom,
            }
        )
        offsets.append((vlo.t, vlo.x))
        if not s.ok:
            status, reason = s.status, f"step {i}: {s.reason}"
            break
        assert s.vlo_next is not None  # (an ok step has its next VLO: results.checked)
        vlo = s.vlo_next.shifted(vlo.t, vlo.x)
        events.append(vlo)
        if not stiffness_reset and s.stiffness_after_bottom != plant.k:
            plant = BSLIP(
                walker.m,
                s.stiffness_after_bottom,
                walker.l0,
                walker.b,
                walker.g,
                collapse_length=walker.collapse_length,
                rtol=walker.tolerances.rtol,
                atol=walker.tolerances.atol,
            )
        energies.append(plant.vlo_energy(vlo.y, vlo.dx, vlo.dy))
    stiff = [] if regulator is None else regulator.decisions[n_reg:]
    return WalkingControlRun(
        Run(status, reason, results, events, inputs, offsets), decisions, stiff, tgt, e0, energies
    )


__all__ = [
    "TouchdownPolicy",
    "TouchdownPolicyOptions",
    "TouchdownDecision",
    "EnergyRegulator",
    "EnergyRegulatorOptions",
    "StiffnessDecision",
    "WalkingControlRun",
    "walk",
    "vb_to_vlo_function",
    "regulated_map_function",
    "DECISION_STATUSES",
    "ANGLE",
    "THETA_MAX",
    "POLICY_MAPS",
    "FAILED_COST",
]
