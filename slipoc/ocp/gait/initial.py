"""The default initial guess of a gait OCP: a forward pass of its strides.

Each stride's variables (phase durations, the bottom state) and the next apex
come from the exact simulator (exact strides) or the map (map strides), run
from the guessed apex with the guessed inputs, so the guess is dynamically
consistent stride by stride; values the user set (``set_initial``) are kept.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .phases import Leg, simulate_stride
from .stones import steps_of
from .terrain import Flat, StrideHeights

if TYPE_CHECKING:
    from .builder import GaitOCP
    from .solution import GaitSolution


def forward_guess(ocp: GaitOCP) -> np.ndarray:
    """The initial guess: the user's values, else a forward pass of each stride.

    Inputs not set by the user start at the spring-mass neutral point
    (Raibert's heuristic: the foot half a stance sweep ahead,
    ``sin(theta) = v T_s / (2 l0)``, ``T_s = pi sqrt(m/k)``) and ``k_d = k``;
    each stride's variables and the next apex come from the exact simulator
    (exact strides) or the map (map strides) from the guessed apex.
    """
    nlp, leg = ocp.nlp, ocp._leg
    blocks = {b.name: b for b in nlp.variables}
    pvals = {b.name: b.value for b in nlp.parameters}
    x0, y, v = (float(a) for a in pvals["start"])
    if "apex[0].y" in blocks:  # free_start: the start's own guess
        y, v = float(blocks["apex[0].y"].value[0]), float(blocks["apex[0].dx"].value[0])
    skip = {b.name for b in nlp.variables if b.name in ocp._user_init}

    def put(name: str, val: npt.ArrayLike) -> None:
        blk = blocks[name]
        if name not in skip:
            blk.value = np.clip(np.ravel(val).astype(float), blk.lower, blk.upper)

    for i, nodes in enumerate(ocp._nodes):
        pre = f"stride[{i}]"
        u = {}
        for key in ("touchdown_angle", "decompression_stiffness", "liftoff_length"):
            blk = blocks.get(f"{pre}.{key}")
            if blk is None:
                u[key] = leg.l0
                continue
            if key == "touchdown_angle":  # Raibert's neutral point
                s = min(0.99, v * math.pi * math.sqrt(leg.m / leg.k) / (2 * leg.l0))
                put(blk.name, math.asin(s))
            u[key] = float(blk.value[0])
        hg = _ground_guess(ocp, i, x0, y, v, u, pvals)
        kd_blk = blocks.get(f"{pre}.decompression_stiffness")
        if kd_blk is not None and kd_blk.name not in skip:
            put(kd_blk.name, _energy_keeping_kd(leg, y, v, u, hg))
            u["decompression_stiffness"] = float(kd_blk.value[0])
        if f"{pre}.ground_height" in blocks:
            put(f"{pre}.ground_height", hg)
        sym_vals, nxt = nodes.guess(y, v, u, hg)
        for sym, val in sym_vals:
            idx = nlp.indices(sym, "guess")
            blk = next(b for b in nlp.variables if b.start <= idx[0] < b.start + b.size)
            put(blk.name, val)
        if nxt is not None and nxt[0] - hg > leg.l0:  # (next apex height, speed, advance)
            y, v, x0 = nxt[0], nxt[1], x0 + nxt[2]
        else:  # the open-loop pass fell: restart the nodes from the start apex
            y, v, x0 = float(pvals["start"][1]), float(pvals["start"][2]), x0 + v * 0.3
        put(f"apex[{i + 1}].y", y)
        put(f"apex[{i + 1}].dx", v)
    return nlp.stacked(nlp.variables, "value")


def _energy_keeping_kd(leg: Leg, y: float, v: float, u: dict[str, float], hg: float) -> float:
    """``k_d`` whose stiffness-switch energy ``(k_d - k)(l0 - r_b)^2 / 2`` replaces the stride's
    damping loss (Ankarali 2010's energy input), so the guessed gait neither dies nor runs away.
    """
    s = simulate_stride(leg, y, v, u, hg, kd=leg.k)
    if s.bottom is None or s.liftoff is None or "E_lo" not in s.energy:
        return leg.k
    loss = s.energy["E_apex0"] - s.energy["E_lo"]
    return leg.k + 2.0 * max(loss, 0.0) / max((leg.l0 - s.bottom.r) ** 2, 1e-9)


def _ground_guess(
    ocp: GaitOCP,
    i: int,
    x0: float,
    y: float,
    v: float,
    u: dict[str, float],
    p: dict[str, np.ndarray],
) -> float:
    """The ground under stride i's foot for the guess (a fixed point of h = terrain(x_foot))."""
    t = ocp.terrain
    vals = {k[len("terrain.") :]: v for k, v in p.items() if k.startswith("terrain.")}
    if isinstance(t, StrideHeights):
        return float(vals["h"][i])
    if isinstance(t, Flat):
        return float(vals["height"][0])
    if ocp._assignment is not None:
        n = steps_of(ocp).n_stones
        return float(np.dot(p["stones.assignment"][i * n : (i + 1) * n], vals["h"]))
    h, th, l0, g = 0.0, u["touchdown_angle"], ocp._leg.l0, ocp._leg.g
    for _ in range(8):
        gap = max(y - h - l0 * math.cos(th), 0.0)
        h = t.numeric(x0 + v * math.sqrt(2 * gap / g) + l0 * math.sin(th), vals)
    return h


def initial_from(ocp: GaitOCP, sol: GaitSolution) -> None:
    """Seed ``ocp``'s guess from another OCP's solution with the same stride count.

    Variables of the same name (apex nodes, inputs, ground heights) are
    copied; the rest of each stride (an exact stride's phase durations and
    bottom state after a map solution) comes from the stride's own guess at
    the copied apex and inputs: the map-to-exact continuation of today's
    ``RunningOCP``, by hand.
    """
    from ...errors import InvalidParameterError

    src = sol.ocp
    if src.N != ocp.N or src.family.name != ocp.family.name:
        raise InvalidParameterError("solution", f"{src.N} {src.family.name} strides",
                                    f"{ocp.N} {ocp.family.name} strides")  # fmt: skip
    values = {b.name: sol.x[b.start : b.start + b.size] for b in src.nlp.variables}
    blocks = {b.name: b for b in ocp.nlp.variables}
    for name, blk in blocks.items():
        if name in values and values[name].size == blk.size:
            blk.value = np.clip(values[name], blk.lower, blk.upper)
    apex, inputs, ground = sol.apex, sol.inputs, sol.sample("ground")
    for i, nodes in enumerate(ocp._nodes):
        u = {k: v for k, v in inputs[i].items() if k != "ground_height"}
        pairs, _ = nodes.guess(apex[i].y, apex[i].dx, u, float(ground[i]))
        for sym, val in pairs:
            idx = ocp.nlp.indices(sym, "initial_from")
            blk = next(b for b in ocp.nlp.variables if b.start <= idx[0] < b.start + b.size)
            blk.value = np.clip(np.ravel(val).astype(float), blk.lower, blk.upper)
    ocp._user_init.update(blocks)  # the forward pass must not overwrite the seed
    ocp._last = None
