"""The papers' evaluation grids, built once for tests, benchmarks and notebooks.

STYLE.md: one factory of seed settings, so that a test's reduced grid is the
full grid's subset and a benchmark cannot drift from the paper's settings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._deprecation import deprecated_alias
from .sim.sweep import grid, read_case, sweep

#: Ankarali 2010 s.5.1 (its Table 2): m = 1, l0 = 1, 94,248 strides (9 x 7 x 8 x 17 x 11).
ANKARALI2010_AXES = {
    "apex_speed": np.linspace(1.0, 5.0, 9),  # xdot at apex [m/s]
    "apex_height": np.linspace(1.15, 1.75, 7),  # y at apex [m]
    "k": np.linspace(250.0, 2000.0, 8),  # [N/m]
    "theta_rel": np.linspace(-0.15, 0.25, 17),  # touchdown angle minus neutral [rad]
    "zeta0": np.linspace(0.0, 0.5, 11),  # b / (2 sqrt(m k))
}

#: Indices of the reduced (~0.7%) grid used in CI: every axis keeps its ends.
ANKARALI2010_REDUCED = {
    "apex_speed": [0, 4, 8],
    "apex_height": [0, 3, 6],
    "k": [0, 3, 7],
    "theta_rel": [0, 4, 8, 12, 16],
    "zeta0": [0, 2, 5, 8, 10],
}


def neutral_row(case: Mapping[str, Any]) -> dict[str, float]:
    """Row function: the lossless neutral angle at one (apex, k) combination."""
    from .slip import SLIP

    case = read_case(case, ("m", "k", "l0", "g", "apex_height", "apex_speed"))
    leg = SLIP(case["m"], case["k"], case["l0"], 0.0, case["g"])
    return {"theta_neutral": leg.neutral_angle(case["apex_height"], case["apex_speed"])}


def ankarali2010_grid(
    reduced: bool = False,
    *,
    m: float = 1.0,
    l0: float = 1.0,
    g: float = 9.81,
    workers: int | None = None,
    progress: bool = False,
) -> dict[str, np.ndarray]:
    """The Ankarali 2010 Table 2 grid as case columns for :func:`slipoc.sim.sweep.stride_row`.

    The touchdown angle is ``theta_neutral + theta_rel`` with the neutral angle
    of the *lossless* leg at the same apex and stiffness (Ankarali 2010 s.5.1's
    "deviation of the touchdown angle from its value that would result in a
    neutral stride"); ``b = 2 zeta0 sqrt(m k)``.
    """
    axes = {k: (v[ANKARALI2010_REDUCED[k]] if reduced else v) for k, v in ANKARALI2010_AXES.items()}
    base = grid(apex_speed=axes["apex_speed"], apex_height=axes["apex_height"], k=axes["k"])
    n = len(base["k"])
    base.update(m=np.full(n, m), l0=np.full(n, l0), g=np.full(n, g))
    neutral = sweep(
        neutral_row, base, workers=workers, chunk_size=8, progress=progress, unit="neutral angles"
    )["theta_neutral"]
    cols = grid(i=np.arange(n), theta_rel=axes["theta_rel"], zeta0=axes["zeta0"])
    i = cols.pop("i").astype(int)
    out = {key: base[key][i] for key in ("apex_speed", "apex_height", "k", "m", "l0", "g")}
    out["theta_rel"], out["zeta0"] = cols["theta_rel"], cols["zeta0"]
    out["theta_neutral"] = neutral[i]
    out["touchdown_angle"] = out["theta_neutral"] + out["theta_rel"]
    out["b"] = 2.0 * out["zeta0"] * np.sqrt(out["m"] * out["k"])
    if not np.all(np.isfinite(out["theta_neutral"])):
        bad = int(np.sum(~np.isfinite(neutral)))
        raise RuntimeError(f"{bad} apex/stiffness combinations have no neutral angle")
    return out


def ankarali2010_size(reduced: bool = False) -> int:
    return math.prod(
        len(v) if not reduced else len(ANKARALI2010_REDUCED[k])
        for k, v in ANKARALI2010_AXES.items()
    )


# Deprecated aliases (the old names carried an internal label of Ankarali 2010).
SEED000_AXES = ANKARALI2010_AXES
SEED000_REDUCED = ANKARALI2010_REDUCED
seed000_grid = deprecated_alias(ankarali2010_grid, "seed000_grid")
seed000_size = deprecated_alias(ankarali2010_size, "seed000_size")
