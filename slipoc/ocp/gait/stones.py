"""Stepping stones: which stone each stride's foot lands on, as a parameter of the NLP.

The assignment is a one-hot matrix ``A`` (strides x stones), a parameter: the
ground under foot i is ``A_i . h`` and its foothold interval
``[A_i . x_start + margin, A_i . x_end - margin]``, so the NLP stays smooth
for any assignment and a new one is a :meth:`GaitOCP.set_value`, not a
rebuild (a parametric solver Function takes it as an input too).

The assignment is the user's, or chosen by a kinematic heuristic
(:func:`best_assignments`): with the feet ``x_i`` of the OCP's initial
guess (the gait it would run without stones), the cost of an assignment is
``sum_i d(x_i, stone_(a_i))^2``, ``d`` the distance from ``x_i`` to the
stone's allowed interval (0 inside), over the assignments that never step
back (``a_i`` non-decreasing). :func:`solve_footholds` solves the OCP for the
few cheapest ones and keeps the best solution.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import numpy.typing as npt

from ...errors import InvalidParameterError
from .terrain import Steps

if TYPE_CHECKING:
    from .builder import GaitOCP
    from .solution import GaitSolution


def one_hot(assignment: Iterable[int], n_strides: int, n_stones: int) -> np.ndarray:
    """The assignment matrix, flattened row by row, after checking every index."""
    a = list(assignment)
    if len(a) != n_strides:
        raise InvalidParameterError("stones", a, f"{n_strides} stone indices (one per stride)")
    out = np.zeros((n_strides, n_stones))
    for i, j in enumerate(a):
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < n_stones:
            raise InvalidParameterError(f"stones[{i}]", j, f"a stone index in [0, {n_stones - 1}]")
        out[i, int(j)] = 1.0
    return out.ravel()


def steps_of(ocp: GaitOCP) -> Steps:
    """The :class:`~.terrain.Steps` terrain of an OCP with stones (GaitOCP refuses others)."""
    if not isinstance(ocp.terrain, Steps):
        raise InvalidParameterError("stones", None, "a Steps terrain with stones= given")
    return ocp.terrain


def stone_rows(terrain: Steps, A: ca.SX, i: int, margin: float) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(ground height, lower, upper)`` of stride i's foothold under the assignment ``A``."""
    s, n = terrain.symbols, terrain.n_stones
    row = A[i * n : (i + 1) * n]
    return ca.dot(row, s["h"]), ca.dot(row, s["start"]) + margin, ca.dot(row, s["end"]) - margin


def best_assignments(
    feet: npt.ArrayLike, intervals: Sequence[tuple[float, float]], k: int = 3
) -> list[tuple[float, list[int]]]:
    """The ``k`` cheapest non-decreasing assignments of feet to stones: ``(cost, stones)``.

    ``feet``: nominal foot positions [m]; ``intervals``: each stone's allowed
    ``(lower, upper)`` [m]. Exact: a best-first search over partial
    assignments, whose costs only grow, so the first ``k`` complete ones are the
    ``k`` best.
    """
    lo, hi = np.asarray(intervals, dtype=float).T
    d = (
        np.maximum(
            np.maximum(
                lo[None, :] - np.asarray(feet)[:, None], np.asarray(feet)[:, None] - hi[None, :]
            ),
            0.0,
        )
        ** 2
    )
    n, m = d.shape
    heap: list[tuple[float, tuple[int, ...]]] = [(0.0, ())]
    out: list[tuple[float, list[int]]] = []
    while heap and len(out) < k:
        cost, part = heapq.heappop(heap)
        if len(part) == n:
            out.append((cost, list(part)))
            continue
        first = part[-1] if part else 0
        for j in range(first, m):
            heapq.heappush(heap, (cost + float(d[len(part), j]), (*part, j)))
    return out


def solve_footholds(ocp: GaitOCP, k: int = 3) -> GaitSolution:
    """Solve for each of the ``k`` best heuristic assignments; the best solution by cost.

    Infeasible or failed candidates are skipped; if every one fails, the last
    failure is returned (its status says so). ``sol.stones`` is the assignment.
    """
    if ocp._assignment is None:
        raise InvalidParameterError("stones", None, "a Steps terrain with stones= given")
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InvalidParameterError("k", k, "an integer >= 1")
    m = ocp.stone_margin
    vals = {b.name: b.value for b in ocp.nlp.parameters}
    intervals = list(zip(vals["terrain.start"] + m, vals["terrain.end"] - m, strict=True))
    feet = nominal_feet(ocp)
    best = None
    last = None
    for _, stones in best_assignments(feet, intervals, k):
        ocp.assign_stones(stones)
        sol = ocp.solve(warm_start=False)
        sol.stones = stones
        last = sol
        if sol.ok and (best is None or sol.cost < best.cost):
            best = sol
    out = best or last
    assert out is not None and out.stones is not None  # every candidate records its stones
    ocp.assign_stones(out.stones)
    ocp._last = out
    return out


def nominal_feet(ocp: GaitOCP) -> np.ndarray:
    """Foot x [m] of the OCP's initial guess with every foot on the first stone's height."""
    n_st = steps_of(ocp).n_stones
    if ocp._assignment is None:
        raise InvalidParameterError("stones", None, "a Steps terrain with stones= given")
    saved = ocp._assignment_value()
    ocp.set_value(ocp._assignment, one_hot([0] * ocp.N, ocp.N, n_st))
    x = ocp.guess()
    p = ocp.nlp.stacked(ocp.nlp.parameters, "value")
    f = ocp.nlp.function("feet", [ca.vertcat(*(h.x for h in ocp.foot[:]))])
    ocp.set_value(ocp._assignment, saved)
    return np.array(f(x, p)).ravel()
