"""Catalog entries of the decisions that solve an optimisation: the flight touchdown-angle
search (Chen 2020 (18)-(19)) and the N-stride running OCP on the damped apex map.

Kept apart from :mod:`slipoc.export.catalog` (which calls :func:`register_builtin`
at its end; this module imports the catalog only inside functions, so either may be
imported first) so the catalog module stays a reasonable size; the entries are
registered in the same catalog, with the same status codes
(:data:`slipoc.control.deadbeat_function.STATUS_CODES`).

The OCP entry is the problem of ``problems/running_ocp_speed_change.toml``:
Ankarali 2010's model with m = 1 kg, k = 1500 N/m, l0 = 1 m, zeta0 = 0.1, N = 10
strides on the damped map, the default bounds and weights, the initial apex
(1.6 m, 3 m/s) and the speed ramp 3.1 ... 4.0 m/s (tests/test_ocp_function.py
checks this against the file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..codegen.units import Arg

if TYPE_CHECKING:
    from ..ocp.ocp_function import RunningOCPFunction


@dataclass(frozen=True)
class SpeedChange:
    """The speed-change problem (problems/running_ocp_speed_change.toml), SI units."""

    m: float = 1.0
    k: float = 1500.0
    l0: float = 1.0
    zeta0: float = 0.1
    N: int = 10
    apex: tuple[float, float] = (1.6, 3.0)
    target_height: float = 1.6
    target_speed: tuple[float, ...] = tuple(round(3.0 + 0.1 * i, 10) for i in range(1, 11))

    def targets(self, dy: float = 0.0, dv: float = 0.0) -> np.ndarray:
        """The (N, 2) target apexes (y* [m], v* [m/s]), offset by ``(dy, dv)``."""
        return np.array([(self.target_height + dy, v + dv) for v in self.target_speed])


SPEED_CHANGE = SpeedChange()


def _status_arg(meanings: dict[str, str]) -> Arg:
    from ..control.deadbeat_function import STATUS_CODES

    codes = ", ".join(f"{c} {n}" for n, c in STATUS_CODES.items() if n in meanings)
    return Arg(
        f"status code ({codes}): "
        + "; ".join(f"{n}: {meanings[n]}" for n in STATUS_CODES if n in meanings),
        (("status", "1"),),
    )


# -- the flight touchdown-angle search --------------------------------------------------


def _flight() -> ca.Function:
    from ..control.flat import SEED003, desired_takeoff
    from ..control.flight_function import flight_function
    from ..ocp.flat_qp import StanceQP

    c = SEED003
    p = (c["m"], c["k"], c["l0"], c["g"])
    return flight_function(StanceQP(p, desired_takeoff(*p, *c["target_apex"])[0]))


def _flight_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Apex flight states near Chen 2020's 4.5 m/s hop: height 1.02 m +- 5 %, speed +- 10 %,
    the swing leg at theta_s = pi/2 + 0.5 +- 0.1 rad (an admissible touchdown exists)."""
    from ..control.flat import SEED003, desired_takeoff

    c = SEED003
    p = np.array([c["m"], c["k"], c["l0"], c["g"]])
    xf = np.vstack(
        [
            np.zeros(n),
            4.5 * rng.uniform(0.9, 1.1, n),
            1.02 * rng.uniform(0.95, 1.05, n),
            np.zeros(n),
            math.pi / 2 + 0.5 + rng.uniform(-0.1, 0.1, n),
        ]
    )
    target = desired_takeoff(c["m"], c["k"], c["l0"], c["g"], *c["target_apex"])[0]
    return [xf, np.tile(p[:, None], n), np.tile(target[:, None], n)]


def _flight_units() -> dict[str, Arg]:
    from .catalog import _QP_UNITS, _scalar

    return {
        "target": _QP_UNITS["target"],
        "theta_f": _scalar(
            "theta_f touchdown angle from the horizontal (Chen 2020's theta_s)", "rad"
        ),
        "T_F": _scalar("T_F flight time to touchdown", "s"),
        "value": _scalar("value J(theta_f) of (18): swing effort plus the stance QP's cost", "-"),
        "status": _status_arg(
            {
                "ok": "an admissible angle with a solved stance QP was found",
                "infeasible": "no admissible angle, or the stance QP fails at every one (w, "
                "T_F and value are 0)",
                "bad_input": "a non-finite input or a non-positive parameter: every other output 0",
            }
        ),
        "evaluations": _scalar("evaluations stance-QP graphs in the search (fixed)", "1"),
    }


# -- the running OCP ---------------------------------------------------------------------


@cache
def speed_change_ocp() -> RunningOCPFunction:
    """The speed-change OCP's Function object (built once: an IPOPT solve gives its
    nominal warm start)."""
    from ..control.deadbeat_function import STATUS_CODES
    from ..ocp import RunningOCPOptions
    from ..ocp.ocp_function import RunningOCPFunction
    from ..slip import SLIP

    c = SPEED_CHANGE
    leg = SLIP(m=c.m, k=c.k, l0=c.l0, b=c.zeta0 * 2 * math.sqrt(c.m * c.k))
    return RunningOCPFunction(
        leg, RunningOCPOptions(N=c.N), STATUS_CODES, apex=c.apex, target=c.targets()
    )


def _ocp_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Re-solves near the nominal problem, warm from its IPOPT solution: the initial apex
    within +-2 cm and +-0.1 m/s, the targets within +-2 cm and +-0.1 m/s, flat ground."""
    R = speed_change_ocp()
    c = SPEED_CHANGE
    N = c.N
    apex = np.array(c.apex)[:, None] + rng.uniform(-1, 1, (2, n)) * [[0.02], [0.1]]
    base = c.targets().ravel()
    target = base[:, None] + rng.uniform(-1, 1, (2 * N, n)) * np.tile([0.02, 0.1], N)[:, None]
    warm = [np.tile(w[:, None], n) for w in R.warm_start()]
    return [apex, target, np.zeros((N, n)), *warm]


_X_UNITS = {"touchdown_angle": "rad", "decompression_stiffness": "N/m", "y": "m", "dx": "m/s"}
#: The constraints of one stride of RunningOCP on a map, in the NLP's order, with units.
_G_UNITS = (
    ("touchdown_gap", "m"),
    ("liftoff_upward", "m/s"),
    ("bottom_height", "m"),
    ("continuity[0]", "m"),
    ("continuity[1]", "m/s"),
)


def ocp_layout(N: int) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """``(name, unit)`` of every decision variable and constraint of the N-stride OCP on a
    map, in the NLP's order (each stride's inputs, then the apex node it ends at)."""
    xs: list[tuple[str, str]] = []
    gs: list[tuple[str, str]] = []
    for i in range(N):
        xs += [
            (f"stride[{i}].{k}", _X_UNITS[k])
            for k in ("touchdown_angle", "decompression_stiffness")
        ]
        xs += [(f"apex[{i + 1}].{k}", _X_UNITS[k]) for k in ("y", "dx")]
        gs += [(f"stride[{i}].{k}", u) for k, u in _G_UNITS]
    return xs, gs


def _ocp_units(N: int) -> dict[str, Arg]:
    from ..ocp.gait import GaitOCPOptions
    from ..ocp.ocp_function import KKT_TOL, MULTIPLIER_TOL, OCP_MEANINGS
    from .catalog import _DEADBEAT_UNITS, _scalar

    xs, gs = ocp_layout(N)

    def per(what: str, fields: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
        return tuple((f"{what}[{i}] {f}", u) for i in range(N) for f, u in fields)

    apex_fields = (("y", "m"), ("v", "m/s"))
    mult = "multipliers (casadi's convention: positive on an upper bound), cost per unit"
    return {
        "apex": _DEADBEAT_UNITS["apex"],
        "target": Arg(
            "target apex after each stride (entries 2i, 2i + 1: stride i)",
            per("target", apex_fields),
        ),
        "terrain": Arg(
            "ground height under each touchdown", tuple((f"h[{i}]", "m") for i in range(N))
        ),
        "x0": Arg("warm start: the NLP's variables (the last solution, shifted)", tuple(xs)),
        "lam_x0": Arg(
            f"warm start: bound {mult} (entries below {MULTIPLIER_TOL:g} are taken as 0)",
            tuple((n, f"1/{u}") for n, u in xs),
        ),
        "lam_g0": Arg(f"warm start: constraint {mult}", tuple((n, f"1/{u}") for n, u in gs)),
        "u": Arg(
            "planned inputs (entries 2i, 2i + 1: stride i; u[0], u[1] are applied now)",
            per("u", (("touchdown_angle", "rad"), ("decompression_stiffness", "N/m"))),
        ),
        "plan": Arg("planned apex after each stride", per("plan", apex_fields)),
        "status": _status_arg(
            {  # the catalog Function's tolerances
                k: v.replace("kkt_tol", f"{KKT_TOL:g}").replace(
                    "feasibility_tol", f"{GaitOCPOptions().feasibility_tol:g}"
                )
                for k, v in OCP_MEANINGS.items()
            }
        ),
        "residual": _scalar("residual KKT residual (stationarity, complementarity)", "-"),
        "violation": _scalar("violation largest bound or constraint violation", "m, m/s"),
        "x": Arg("solution: the NLP's variables (the next warm start)", tuple(xs)),
        "lam_x": Arg(f"solution: bound {mult}", tuple((n, f"1/{u}") for n, u in xs)),
        "lam_g": Arg(f"solution: constraint {mult}", tuple((n, f"1/{u}") for n, u in gs)),
    }


def register_builtin() -> None:
    """Register the two entries (called once by :mod:`slipoc.export.catalog`)."""
    from .catalog import Entry, register

    register(
        Entry(
            "actuated_flight_plan",
            "actuated",
            "flight touchdown-angle optimisation (Chen 2020 (18)-(19)): a 10-angle scan and "
            "12 golden-section steps, each a stance-QP graph; inputs screened, status code",
            _flight,
            _flight_sample,
            _flight_units(),
            decision=True,
        )
    )
    N = SPEED_CHANGE.N
    register(
        Entry(
            f"slip_ocp_damped_{N}",
            "slip",
            f"N = {N} stride running OCP on the damped apex map (Ankarali 2010; "
            "problems/running_ocp_speed_change.toml): SQP with qrqp, warm-started, inputs "
            "screened, status code from the KKT conditions",
            lambda: speed_change_ocp().function,
            _ocp_sample,
            _ocp_units(N),
            decision=True,
        )
    )
