"""Pseudo-arclength continuation of a periodic gait along one parameter.

The unknowns are ``z = (x, q)``: the fixed point ``x`` (apex height at fixed
energy for a lossless leg, :mod:`.floquet`; else the apex (height, speed)) and
the parameter ``q``. The branch is the curve ``G(z) = F(x; q) - x = 0``; with
``J = [G_x, G_q]`` its tangent ``t`` spans the null space of ``J``. Each step
is Keller's predictor-corrector:

* predictor ``z_p = z + ds t``;
* corrector Newton on ``G(z) = 0``, ``t . (z - z_p) = 0`` (the arclength
  condition), which stays regular through a fold where ``G_x`` is singular.

All variables are scaled (heights by ``l0``, speeds by ``sqrt(g l0)``, the
parameter by :func:`default_scale`) so that one arclength weighs them alike.
The step grows after an easy correction and halves after a failed one; a
stride that fails (:class:`~.returnmap.MapValue` not ok) fails the
correction, and when the step falls below ``min_step`` the branch ends with
``status = "left_domain"`` and the stride's reason. A fold is where the
tangent's parameter component changes sign; a stability change where the
number of multipliers outside the unit circle changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..errors import InvalidParameterError
from ..validation import check_positive, check_real
from .floquet import UNIT_MARGIN, FixedPoint, reduced_derivative, speed_at
from .returnmap import ReturnMap, check_parameter

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: ``(G, J, multipliers)`` of one evaluation, scaled (:meth:`_Problem.evaluate`).
Linearisation = tuple[np.ndarray, np.ndarray, np.ndarray]

#: How a branch ends: ``reason`` gives the details.
END_STATUSES = ("max_points", "reached_bound", "left_domain", "step_too_small")


#: What a lossless leg's fixed-energy family can also be continued along: its energy [J].
ENERGY = "energy"


def default_scale(rm: ReturnMap, parameter: str, energy: float = math.nan) -> float:
    """The size of a unit arclength step in ``parameter`` (0.1 rad, or 10% of its scale)."""
    v = rm.values()
    if parameter == ENERGY:
        return 0.1 * energy
    if parameter == "touchdown_angle":
        return 0.1
    if parameter == "b":
        return 0.1 * math.sqrt(rm.leg.m * v["k"])  # a damping-ratio step of 0.05
    kd = v["decompression_stiffness"]
    return 0.1 * float(v["k"] if kd is None or parameter == "k" else kd)


@dataclass
class Branch:
    """A family of periodic gaits along ``parameter`` (SI units, angles in rad).

    Arrays have one row per branch point: ``values`` (the parameter), ``apex``
    (height, speed), ``multipliers`` (one column for a lossless leg's reduced
    map, two otherwise), ``stable``, ``tangent`` (the parameter component of
    the unit tangent, scaled); ``folds`` and ``stability_changes`` are the
    indices of the first point after each; ``status`` / ``reason`` say why the
    branch ended (:data:`END_STATUSES`).
    """

    parameter: str
    method: str
    reduced: bool
    energy: float
    values: np.ndarray
    apex: np.ndarray
    multipliers: np.ndarray
    tangent: np.ndarray
    status: str
    reason: str
    corrector_iterations: list[int] = field(default_factory=list)
    evaluations: int = 0

    @property
    def stable(self) -> np.ndarray:
        return np.all(np.abs(self.multipliers) < 1 - UNIT_MARGIN, axis=1)

    @property
    def folds(self) -> list[int]:
        s = np.sign(self.tangent)
        return [i for i in range(1, len(s)) if s[i] != s[i - 1] and s[i] != 0]

    @property
    def fold_values(self) -> list[float]:
        """The parameter at each fold, from a parabola ``q(y)`` through the three nearest points.

        At a fold the parameter is extremal along the branch, so the vertex of
        ``q`` as a quadratic in the apex height locates it between the points.
        """
        out = []
        for i in self.folds:
            j = min(max(i - 1, 1), len(self) - 2)
            y, q = self.apex[j - 1 : j + 2, 0], self.values[j - 1 : j + 2]
            a, b, _ = np.polyfit(y - y[1], q, 2)
            out.append(float(np.polyval([a, b, _], -b / (2 * a))) if a != 0 else float(q[1]))
        return out

    @property
    def stability_changes(self) -> list[int]:
        n_out = np.sum(np.abs(self.multipliers) > 1 + UNIT_MARGIN, axis=1)
        return [i for i in range(1, len(n_out)) if n_out[i] != n_out[i - 1]]

    def __len__(self) -> int:
        return len(self.values)

    def plot(self, *, degrees: bool | None = None) -> Figure:
        """Apex height and multiplier moduli along the branch (:func:`plot_branches`)."""
        title = f"{self.method}: {len(self)} periodic gaits, ended {self.status}"
        return plot_branches([self], degrees=degrees, title=title)


def plot_branches(
    branches: list[Branch], *, degrees: bool | None = None, title: str = ""
) -> Figure:
    """Branches of one parameter on one matplotlib Figure (no pyplot).

    Apex height (top) and the largest multiplier modulus (bottom): stable
    points solid, unstable dashed; folds marked with crosses, stability
    changes with circles. Angles in degrees by default.
    """
    from matplotlib.figure import Figure

    parameter = branches[0].parameter
    deg = parameter == "touchdown_angle" if degrees is None else degrees
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    ax_y, ax_m = fig.subplots(2, 1, sharex=True)
    labels: set[str] = set()

    def once(label: str) -> str | None:
        new = label not in labels
        labels.add(label)
        return label if new else None

    for br in branches:
        q = np.degrees(br.values) if deg else br.values
        stable = br.stable
        for ax, data in ((ax_y, br.apex[:, 0]), (ax_m, np.abs(br.multipliers).max(axis=1))):
            ax.plot(q, np.where(stable, data, np.nan), "-", color="C0", label=once(f"{ax}s"))
            ax.plot(q, np.where(~stable, data, np.nan), "--", color="C3", label=once(f"{ax}u"))
            for i in br.folds:
                ax.plot(q[i], data[i], "kx", ms=9, label=once(f"{ax}f"))
            for i in br.stability_changes:
                ax.plot(q[i], data[i], "o", mfc="none", mec="k", label=once(f"{ax}c"))
    names = {"s": "stable", "u": "unstable", "f": "fold", "c": "stability change"}
    handles, keys = ax_y.get_legend_handles_labels()
    ax_y.legend(handles, [names[k[-1]] for k in keys], loc="best", fontsize=8)
    ax_y.set_ylabel("apex height [m]")
    ax_m.set_ylabel("max |multiplier|")
    ax_m.axhline(1.0, color="0.5", lw=0.8)
    top = max(float(np.nanmax(np.abs(b.multipliers))) for b in branches)
    if top > 3:  # near a grazing touchdown the multiplier diverges: keep |mu| ~ 1 readable
        ax_m.set_ylim(0, 3)
        ax_m.set_ylabel("max |multiplier| (clipped at 3)")
    units = {"k": " [N/m]", "b": " [N s/m]", ENERGY: " [J]"}
    unit = " [deg]" if deg else units.get(parameter, " [N/m]")
    ax_m.set_xlabel(parameter + unit)
    energy = branches[0].energy
    ax_y.set_title(
        (title or f"periodic gaits along {parameter}")
        + (f" (E = {energy:.1f} J)" if branches[0].reduced and parameter != ENERGY else ""),
        fontsize=9,
    )
    return fig


class _Problem:
    """``G(z)`` and ``J(z)`` in scaled variables, for the reduced or the 2-D map."""

    def __init__(self, rm: ReturnMap, parameter: str, start: FixedPoint, scale: float) -> None:
        self.rm, self.parameter, self.reduced = rm, parameter, start.reduced
        self.energy = start.energy
        self.along_energy = parameter == ENERGY  # the fixed-energy map at a varying energy
        self.fixed = {k: v for k, v in start.parameters.items() if k != parameter}
        leg = rm.leg
        state = [leg.l0] if self.reduced else [leg.l0, math.sqrt(leg.g * leg.l0)]
        self.S = np.array([*state, scale])
        self.n = len(state)
        self.evaluations = 0
        self.reason = ""

    def z_of(self, fp: FixedPoint) -> np.ndarray:
        x = [fp.apex[0]] if self.reduced else list(fp.apex)
        q = fp.energy if self.along_energy else fp.parameters[self.parameter]
        return np.array([*x, q]) / self.S

    def apex(self, z: np.ndarray) -> np.ndarray:
        zp = z * self.S
        if self.reduced:
            energy = zp[-1] if self.along_energy else self.energy
            return np.array([zp[0], speed_at(self.rm, energy, zp[0])])
        return zp[: self.n]

    def evaluate(self, z: np.ndarray) -> Linearisation | None:
        """``(G, J, multipliers)`` scaled, or None (``self.reason`` says why)."""
        self.evaluations += 1
        zp = z * self.S
        q = float(zp[-1])
        x = self.apex(z)
        if not np.all(np.isfinite(x)):
            self.reason = "the apex height exceeds the energy (no forward speed)"
            return None
        if self.along_energy:
            val = self.rm(x, self.fixed)
        else:
            val = self.rm(x, {**self.fixed, self.parameter: q}, (self.parameter,))
        if not val.ok:
            self.reason = val.reason
            return None
        if self.reduced:
            d_dy, d_dq = reduced_derivative(self.rm, x, val.A, val.P)
            # along the energy only the apex speed moves: dv/dE = 1 / (m v)
            d_dq = val.A[0, 1:2] / (self.rm.leg.m * x[1]) if self.along_energy else d_dq
            G = np.array([val.next[0] - x[0]])
            J = np.array([[d_dy - 1.0, d_dq[0]]])
            mult = np.array([d_dy])
        else:
            G = val.next - x
            J = np.hstack([val.A - np.eye(2), val.P])
            mult = np.linalg.eigvals(val.A)
        Ss = self.S[: self.n]
        return G / Ss, (J * self.S[None, :]) / Ss[:, None], mult


def _tangent(
    J: np.ndarray, previous: np.ndarray | None = None, direction: float = 1.0
) -> np.ndarray:
    t = np.linalg.svd(J)[2][-1]
    ref = previous if previous is not None else None
    if ref is not None:
        return t if t @ ref >= 0 else -t
    return t if t[-1] * direction >= 0 else -t


class _Corrected(Protocol):
    """What :func:`march` needs of a continuation problem: its scales ``S`` (the last
    entry the parameter's), ``evaluate(z)`` (residual, Jacobian, multipliers; None for a
    failed stride or step) and the ``reason`` of the last failure."""

    S: np.ndarray
    reason: str

    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None: ...


def march(
    prob: _Corrected,
    z: np.ndarray,
    J: np.ndarray,
    mult: np.ndarray,
    bounds: tuple[float, float],  # as the caller gave them: the reason names them
    parameter: str,
    direction: int,
    step: float,
    min_step: float,
    max_step: float,
    max_points: int,
    tol: float,
) -> tuple[list[np.ndarray], list[float], list[np.ndarray], list[int], str, str]:
    """Pseudo-arclength steps from the converged scaled point ``z`` (Jacobian ``J``,
    multipliers ``mult``): predictor along the tangent, :func:`_correct`, the step halved on
    a failed corrector and grown after an easy one; stops at ``max_points``, a parameter
    outside ``bounds``, or a step below ``min_step``. Returns the points, the tangents'
    parameter components, the multipliers, the corrector iterations, status and reason.
    The running (:func:`continue_branch`) and walking (:func:`~.walking.walking_branch`)
    families both march here."""
    lo, hi = (float(b) for b in bounds)
    t = _tangent(J, direction=direction)
    zs, ts, ms, iters = [z], [float(t[-1])], [mult], [0]
    status, reason, ds = "max_points", f"{max_points} points", step
    while len(zs) < max_points:
        done = _correct(prob, z + ds * t, t, tol)
        if done is None:
            ds *= 0.5
            if ds < min_step:
                status = "left_domain" if prob.reason else "step_too_small"
                reason = prob.reason or "the corrector does not converge"
                break
            continue
        z_new, (_, J, mult), n_it = done
        q = z_new[-1] * prob.S[-1]
        if not lo <= q <= hi:
            status, reason = "reached_bound", f"{parameter} = {q:.6g} is outside {bounds}"
            break
        prob.reason = ""
        t, z = _tangent(J, previous=t), z_new
        zs.append(z)
        ts.append(float(t[-1]))
        ms.append(mult)
        iters.append(n_it)
        ds = min(max_step, ds * 1.5) if n_it <= 3 else ds * (0.7 if n_it >= 6 else 1.0)
    return zs, ts, ms, iters, status, reason


def continue_branch(
    rm: ReturnMap,
    parameter: str,
    start: FixedPoint,
    *,
    bounds: tuple[float, float] = (-math.inf, math.inf),
    direction: int = 1,
    step: float = 0.05,
    min_step: float = 1e-4,
    max_step: float = 0.5,
    max_points: int = 100,
    scale: float | None = None,
    tol: float = 1e-10,
) -> Branch:
    """Continue the fixed point ``start`` along ``parameter`` (pseudo-arclength).

    ``parameter`` is one of :data:`~.returnmap.PARAMETERS`, or ``"energy"``
    [J] for a lossless leg's fixed-energy family (the apex speed follows).
    ``start`` is a converged :class:`~.floquet.FixedPoint` of ``rm`` (reduced
    for a lossless leg: the energy stays fixed along the branch); ``bounds``
    limit the parameter; ``direction`` (+1 or -1) is the parameter's initial
    direction; ``step``, ``min_step``, ``max_step`` are scaled arclengths
    (parameter in units of ``scale``, default :func:`default_scale`).
    """
    if parameter != ENERGY or not start.reduced:
        check_parameter(parameter)
    if not start.ok:
        raise InvalidParameterError("start", start.status, "a converged fixed point ('ok')")
    if start.reduced and parameter in ("b", "decompression_stiffness"):
        raise InvalidParameterError(
            "parameter",
            parameter,
            "touchdown_angle or k for a lossless leg's fixed-energy map (damping or a "
            "stiffness switch changes the energy: continue a 2-D fixed point)",
        )
    if direction not in (1, -1) or isinstance(direction, bool):
        raise InvalidParameterError("direction", direction, "1 or -1")
    step = check_positive("step", step)
    min_step = check_real("min_step", min_step, 0.0, step, low_open=True)
    max_step = check_real("max_step", max_step, step)
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise InvalidParameterError("bounds", bounds, "a pair (low, high) of numbers") from None
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise InvalidParameterError("bounds", bounds, "a pair (low, high) with low < high")
    q0 = start.energy if parameter == ENERGY else start.parameters[parameter]
    if q0 is None:
        raise InvalidParameterError(parameter, None, "a value at the start (k_d tied to k)")
    q0 = float(q0)
    if not lo <= q0 <= hi:
        raise InvalidParameterError("bounds", bounds, f"an interval containing the start {q0}")
    if scale is None:
        scale = default_scale(rm, parameter, start.energy)
    prob = _Problem(rm, parameter, start, scale)
    z = prob.z_of(start)
    first = prob.evaluate(z)
    if first is None:
        raise InvalidParameterError("start", start.apex, f"a completed stride ({prob.reason})")
    G, J, mult = first
    zs, ts, ms, iters, status, reason = march(
        prob, z, J, mult, bounds, parameter, direction, step, min_step, max_step, max_points, tol
    )
    Z = np.array(zs) * prob.S
    apex = np.array([prob.apex(zz) for zz in zs])
    return Branch(
        parameter, rm.method, start.reduced, start.energy, Z[:, -1], apex,
        np.array(ms), np.array(ts), status, reason, iters, prob.evaluations,
    )  # fmt: skip


def _correct(
    prob: _Corrected, z_pred: np.ndarray, t: np.ndarray, tol: float, max_iter: int = 8
) -> tuple[np.ndarray, Linearisation, int] | None:
    """Newton on ``G(z) = 0, t . (z - z_pred) = 0``; None when it fails."""
    z = z_pred.copy()
    for it in range(1, max_iter + 1):
        ev = prob.evaluate(z)
        if ev is None:
            return None
        G, J, _ = ev
        H = np.concatenate([G, [t @ (z - z_pred)]])
        try:
            dz = np.linalg.solve(np.vstack([J, t]), -H)
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if np.max(np.abs(dz)) < tol and np.max(np.abs(G)) < 1e3 * tol:
            final = prob.evaluate(z)
            return None if final is None else (z, final, it)
    prob.reason = prob.reason or ""
    return None


__all__ = ["ENERGY", "Branch", "continue_branch", "plot_branches", "default_scale", "END_STATUSES"]
