"""The state-action transition map of the running SLIP on a grid, and its viability kernel.

Viability in the sense of Heim and Sproewitz 2019 (sheim/vibly): grid the
apex state space S and the action space A (the touchdown angle), compute the
transition map ``Q_map : S x A -> S`` once (one stride from every grid state
with every grid action), and mark the failing pairs ``Q_F`` (any stride status
but ``"ok"``, slipoc.results.STATUSES). A state-action pair is *viable* if it
does not fail and lands in a viable state; a state is viable if some action
makes the pair viable. The *viability kernel* is the largest set of states
closed under this rule; :func:`viability_kernel` reaches it by iterating from
"every state with a non-failing action" down to the fixed point (the sequence
only shrinks, so it ends after at most ``n_states`` sweeps).

The state is the apex ``(height [m], speed [m/s])``, or, for a lossless leg,
vibly's fixed-energy reduction to the apex height alone: with the total energy
``E`` fixed, the apex speed is ``sqrt(2 (E / m - g y))`` and energy
conservation keeps every next apex on the same level set. Every stride runs
through :func:`slipoc.sim.sweep.sweep` (all cores, or a Dask cluster with
``scheduler=``; resumable in ``out``), on the exact model or an analytic map.

A next state is assigned to the nearest grid cell on each axis (vibly's
digitisation); one beyond half a cell outside the grid counts as leaving it,
which is not viable (the grid is the region the study knows about).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._common import SpringLeg
from ..errors import InvalidParameterError
from ..models.running import level_speed
from ..sim.sweep import column, read_case, sweep
from ..slip import SLIP

#: Case keys of :func:`transition_row` (the leg's parameters, one apex and one action).
CASE_KEYS = ("m", "k", "l0", "b", "g", "apex_height", "apex_speed", "touchdown_angle")


def transition_row(case: Mapping[str, float], method: str = "exact") -> dict:
    """One stride of :class:`slipoc.SLIP` from a grid state with a grid action, as a row.

    ``case`` holds :data:`CASE_KEYS` (SI units, the angle in rad from the
    vertical); ``method`` is ``"exact"`` or an analytic map (``SLIP.stride``).
    The row: ``status`` and the next apex ``next_height`` [m], ``next_speed``
    [m/s] (NaN unless the stride is ``"ok"``).
    """
    c = read_case(case, CASE_KEYS)
    leg = _leg(c["m"], c["k"], c["l0"], c["b"], c["g"])
    s = leg.stride(c["apex_height"], c["apex_speed"], c["touchdown_angle"], method)
    ok = s.status == "ok" and s.apex is not None
    return {
        "status": s.status,
        "next_height": s.apex.y if ok and s.apex else math.nan,
        "next_speed": s.apex.dx if ok and s.apex else math.nan,
    }


@functools.lru_cache(maxsize=16)
def _leg(m: float, k: float, l0: float, b: float, g: float) -> SLIP:
    # One facade per parameter set and process: a sweep's rows share their leg.
    return SLIP(m, k, l0, b, g)


def leg_case(leg: SpringLeg) -> dict[str, float]:
    """The leg's (or walker's) parameters (SI units) as the constant case columns of a sweep row."""
    p = vars(leg)  # set by SpringLeg.__init__ through setattr, so read them by name
    return {k: float(p[k]) for k in ("m", "k", "l0", "b", "g")}


def nearest_cell(axis: np.ndarray, values: Any) -> np.ndarray:
    """Index of the nearest point of an increasing ``axis`` per value; -1 outside the grid.

    Outside: NaN, or beyond half the first (last) spacing past the first (last)
    point. A one-point axis takes only its own value.
    """
    v = np.asarray(values, dtype=float)
    if len(axis) == 1:
        return np.where(np.isclose(v, axis[0]), 0, -1)
    mid = 0.5 * (axis[1:] + axis[:-1])
    idx = np.searchsorted(mid, v)
    lo = axis[0] - 0.5 * (axis[1] - axis[0])
    hi = axis[-1] + 0.5 * (axis[-1] - axis[-2])
    inside = np.isfinite(v) & (v >= lo) & (v <= hi)
    return np.where(inside, idx, -1)


def _axis(name: str, values: Any) -> np.ndarray:
    a = column(name, values)
    if len(a) < 1 or not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
        raise InvalidParameterError(name, values, "a non-empty increasing list of finite numbers")
    return a


class PairGrid:
    """What a viability kernel reads of a transition map: each pair's status and next cell.

    Shared by the running (:class:`TransitionMap`) and walking
    (:class:`slipoc.viability.walking.WalkingTransitionMap`) maps; ``status`` and
    ``next_index`` have the shape ``state_shape + (n_actions,)``.
    """

    status: np.ndarray
    next_index: np.ndarray

    @property
    def state_shape(self) -> tuple[int, ...]:
        return self.status.shape[:-1]

    @property
    def failed(self) -> np.ndarray:
        """``Q_F``: the pairs whose stride or step did not complete."""
        return self.status != "ok"

    @property
    def non_failing(self) -> np.ndarray:
        """States with at least one action whose stride or step completes."""
        return np.any(~self.failed, axis=-1)


@dataclass(frozen=True)
class TransitionMap(PairGrid):
    """``Q_map`` and ``Q_F`` on a state-action grid (vibly's names).

    Attributes
    ----------
    heights, speeds : ndarray
        The state axes: apex heights [m] and apex speeds [m/s]. With the
        fixed-energy reduction ``speeds`` is None and ``energy`` [J] is set.
    angles : ndarray
        The action axis: touchdown angles [rad].
    status : ndarray of str, shape ``state_shape + (n_actions,)``
        Each stride's status (``"infeasible_state"`` where the energy level
        holds no apex at that height).
    next_state : ndarray, shape ``state_shape + (n_actions, 2)``
        The next apex (height, speed); NaN where the stride failed.
    next_index : ndarray of int, shape ``state_shape + (n_actions,)``
        The flat index of the next state's grid cell; -1 where the stride
        failed or left the grid.
    method : str
        ``"exact"`` or the analytic map that computed it.
    mass_gravity : (float, float)
        The leg's mass [kg] and gravity [m/s^2] (the reduction's apex speed).
    """

    heights: np.ndarray
    speeds: np.ndarray | None
    angles: np.ndarray
    energy: float | None
    status: np.ndarray
    next_state: np.ndarray
    next_index: np.ndarray
    method: str
    mass_gravity: tuple[float, float]

    def state(self, flat: int) -> tuple[float, float]:
        """The apex (height [m], speed [m/s]) of the grid cell with flat index ``flat``."""
        if self.speeds is None:
            y = float(self.heights[flat])
            return y, level_speed(self.energy or 0.0, y, *self.mass_gravity)
        i, j = np.unravel_index(flat, self.state_shape)
        return float(self.heights[i]), float(self.speeds[j])


def transition_map(
    leg: SLIP,
    heights: Any,
    angles: Any,
    *,
    speeds: Any = None,
    energy: float | None = None,
    method: str = "exact",
    **sweep_options: Any,
) -> TransitionMap:
    """Compute ``Q_map`` and ``Q_F`` on the grid ``states x angles`` (one stride per pair).

    Give either ``speeds`` (the state is the apex height and speed) or
    ``energy`` [J] (vibly's reduction to the apex height, for a lossless leg
    only: with damping the energy is not conserved and the reduction would be
    wrong). The other keywords (``out``, ``workers``, ``scheduler``,
    ``chunk_size`` (default 500), ``progress`` (default off), ``force``) go to
    :func:`slipoc.sim.sweep.sweep`.
    """
    if not isinstance(leg, SLIP):
        raise InvalidParameterError("leg", leg, "a slipoc.SLIP")
    p = check_grid(leg, method, SLIP.METHODS, speeds, energy, "apex", "leg")
    ys = _axis("heights", heights)
    th = _axis("angles", angles)
    mg = (p["m"], p["g"])
    if energy is not None:
        vs = None
        speed_of_state = np.array([level_speed(float(energy), y, *mg) for y in ys])
        state_y, state_v = ys, speed_of_state
    else:
        vs = _axis("speeds", speeds)
        if vs[0] < 0:
            raise InvalidParameterError("speeds", speeds, "apex speeds >= 0")
        yy, vv = np.meshgrid(ys, vs, indexing="ij")
        state_y, state_v = yy.ravel(), vv.ravel()
    n_a = len(th)
    if not np.isfinite(state_v).any():
        raise InvalidParameterError("energy", energy, "an energy above m g y at some grid height")
    status, nxt = run_pairs(
        functools.partial(transition_row, method=method),
        p,
        {"apex_height": state_y, "apex_speed": state_v},
        th,
        ("next_height", "next_speed"),
        sweep_options,
    )
    index = _next_index(ys, vs, nxt)
    index[status != "ok"] = -1
    shape = (len(ys),) if vs is None else (len(ys), len(vs))
    return TransitionMap(
        ys,
        vs,
        th,
        None if energy is None else float(energy),
        status.reshape(*shape, n_a),
        nxt.reshape(*shape, n_a, 2),
        index.reshape(*shape, n_a),
        method,
        mg,
    )


def check_grid(
    leg: SpringLeg,
    method: str,
    methods: tuple[str, ...],
    speeds: Any,
    energy: float | None,
    section: str,
    who: str,
) -> dict[str, float]:
    """The checks a transition map makes before any step runs; the leg's parameters.

    ``method`` one of ``methods``; either ``speeds`` or ``energy``, and ``energy``
    (the fixed-energy reduction) only for a lossless ``leg`` (``b = 0``).
    """
    if method not in methods:
        raise InvalidParameterError("method", method, "one of " + ", ".join(methods))
    if (speeds is None) == (energy is None):
        raise InvalidParameterError(
            "speeds",
            speeds,
            f"either speeds (the {section} speed axis) or energy, not both or neither",
        )
    p = leg_case(leg)
    if energy is not None and p["b"] != 0:
        raise InvalidParameterError(
            "energy", energy, f"a lossless {who} (b = 0): damping does not conserve energy"
        )
    return p


def run_pairs(
    row: Any,
    constants: dict[str, float],
    states: dict[str, np.ndarray],
    angles: np.ndarray,
    next_keys: tuple[str, ...],
    options: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray]:
    """One ``row`` per (state, action) pair whose state columns are all finite, in one sweep.

    ``states`` are the flat state columns (NaN marks a state the grid cannot
    hold, such as a height above the energy level); those pairs get the status
    ``"infeasible_state"`` and are not run. Returns ``status`` (n_states,
    n_actions) and the next state (n_states, n_actions, len(next_keys)), NaN
    where a pair was not run or failed.
    """
    n_s, n_a = len(next(iter(states.values()))), len(angles)
    feasible = np.all([np.isfinite(v) for v in states.values()], axis=0)
    si = np.repeat(np.flatnonzero(feasible), n_a)
    ai = np.tile(np.arange(n_a), int(feasible.sum()))
    cases = {
        **{k: np.full(len(si), v) for k, v in constants.items()},
        **{k: v[si] for k, v in states.items()},
        "touchdown_angle": angles[ai],
    }
    cols = run_grid(row, cases, 500, options)
    status = np.full((n_s, n_a), "infeasible_state", dtype=object)
    nxt = np.full((n_s, n_a, len(next_keys)), np.nan)
    status[si, ai] = cols["status"].astype(object)
    for j, key in enumerate(next_keys):
        nxt[si, ai, j] = cols[key]
    return status, nxt


def run_grid(row: Any, cases: dict, chunk_size: int, options: dict[str, Any]) -> dict:
    """:func:`slipoc.sim.sweep.sweep` with this package's defaults (quiet, ``chunk_size``)."""
    options = {"chunk_size": chunk_size, "progress": False, "unit": "strides", **options}
    return sweep(row, cases, **options)


def _next_index(ys: np.ndarray, vs: np.ndarray | None, nxt: np.ndarray) -> np.ndarray:
    """Flat grid index of each next apex (-1 outside the grid or after a failure)."""
    return cell_index([ys] if vs is None else [ys, vs], nxt)


def cell_index(axes: list[np.ndarray], values: np.ndarray) -> np.ndarray:
    """Flat index (C order over ``axes``) of the nearest grid cell of each point; -1 outside.

    ``values[..., j]`` is the coordinate on ``axes[j]``; a point outside any
    axis (:func:`nearest_cell`) is outside the grid.
    """
    idx = [nearest_cell(a, values[..., j]) for j, a in enumerate(axes)]
    inside = np.all([i >= 0 for i in idx], axis=0)
    flat = np.ravel_multi_index([np.where(inside, i, 0) for i in idx], [len(a) for a in axes])
    return np.where(inside, flat, -1)


@dataclass(frozen=True)
class Kernel:
    """The viability kernel of a :class:`TransitionMap` and its viable state-action set.

    ``states`` (shape ``state_shape``) marks the kernel; ``pairs`` (shape
    ``state_shape + (n_actions,)``) marks vibly's viable set ``Q_V`` (the pairs
    that do not fail and land in the kernel); ``iterations`` counts the sweeps
    until the fixed point.
    """

    states: np.ndarray
    pairs: np.ndarray
    iterations: int

    @property
    def fraction(self) -> float:
        """The share of grid states in the kernel."""
        return float(self.states.mean())


def viability_kernel(tm: PairGrid, max_iter: int | None = None) -> Kernel:
    """Iterate ``S_V <- {s : exists a, not Q_F(s, a) and Q_map(s, a) in S_V}`` to its fixed point.

    Starts from the states with a non-failing action (Heim 2019's initial
    guess); each sweep can only remove states, so the loop ends within
    ``n_states`` sweeps (``max_iter`` caps it lower; then the result is a
    superset of the kernel and ``iterations == max_iter``).

    Examples
    --------
    >>> import numpy as np, slipoc
    >>> leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0)
    >>> tm = transition_map(leg, np.linspace(0.3, 2.3, 21), np.radians(np.arange(0, 71, 10)),
    ...                     energy=leg.energy(1.0, 5.0), workers=1)
    >>> k = viability_kernel(tm)
    >>> int(tm.non_failing.sum()), int(k.states.sum()), k.iterations  # of 21 heights
    (16, 14, 2)
    >>> bool(np.all(k.states <= tm.non_failing))
    True
    """
    idx = tm.next_index.reshape(-1, tm.next_index.shape[-1])
    lands = idx >= 0
    viable = np.any(lands, axis=1)
    cap = viable.size if max_iter is None else int(max_iter)
    it = 0
    while it < cap:
        it += 1
        pairs = lands & viable[np.where(lands, idx, 0)]
        new = np.any(pairs, axis=1)
        if np.array_equal(new, viable):
            break
        viable = new
    pairs = lands & viable[np.where(lands, idx, 0)]
    return Kernel(viable.reshape(tm.state_shape), pairs.reshape(tm.next_index.shape), it)


__all__ = [
    "PairGrid",
    "TransitionMap",
    "Kernel",
    "transition_map",
    "viability_kernel",
    "transition_row",
    "nearest_cell",
    "cell_index",
    "leg_case",
    "CASE_KEYS",
]
