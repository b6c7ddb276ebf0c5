"""A walker's gait OCP over terrain replays on the exact simulator (BSLIP.simulate).

The plan (Shahbazi 2017's SS, DS, SS as exact phases, each foot on its own ground)
and the simulator (slipoc.sim.walking with the fore foot's ground found where the
swing leg's tip meets the terrain) are independent computations of the same model:
the open-loop replay of the planned inputs reaches every planned touchdown, virtual
bottom, liftoff and VLO to the flat-ground replay's 1e-6
(tests/test_gait_ocp_walking.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import slipoc
from slipoc.ocp import OCPBounds
from slipoc.ocp.gait import GaitOCP, PiecewiseLinear

WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=60.0)
BOUNDS = OCPBounds(touchdown_angle=(0.05, 0.7), stiffness=(15000.0, 25000.0))


def planned_walk(terrain, n: int = 3, x0: float = 0.0):
    ocp = GaitOCP(WALKER, n, transcription="exact", steps_per_phase=8, phase_time=(1e-4, 3.0),
                  bounds=BOUNDS, terrain=terrain)  # fmt: skip
    ocp.set_start(x=x0, y=0.98 + terrain.numeric(x0), dx=1.0)
    for i in range(n):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective((a.dx - 1.0) ** 2 + 0.01 * a.dy**2 + (a.y - ocp.foot[i].y - 0.98) ** 2)
        ocp.add_objective(1e-4 * ((u.stiffness_update - WALKER.k) / WALKER.k) ** 2)
        # The exact model's legs push, never pull: an unloading leg lifts off in the replay.
        ocp.subject_to(ocp.leg_force(i) >= 0.0)
    sol = ocp.solve()
    assert sol.ok, sol.reason
    return ocp, sol


@pytest.mark.parametrize(
    ("terrain", "x0"),
    [
        (PiecewiseLinear([(-1.0, -0.03), (5.0, 0.15)]), 0.0),  # a 3 % slope up
        (PiecewiseLinear([(0.0, 0.0), (0.40, 0.0), (0.45, 0.04), (5.0, 0.04)]), 0.0),  # 4 cm
        # The step 1 m on, from a start at x = 1 m: the replay's events in the plan's x.
        (PiecewiseLinear([(1.0, 0.0), (1.40, 0.0), (1.45, 0.04), (5.0, 0.04)]), 1.0),
    ],
    ids=["slope", "step", "step_from_x_1"],
)
def test_replay_reaches_every_planned_event_over_terrain(terrain, x0):
    ocp, sol = planned_walk(terrain, x0=x0)
    run = sol.replay()
    assert run.ok, run.reason
    assert len(run.results) == ocp.N
    feet_x, feet_y = sol.sample("foot.x"), sol.sample("foot.y")
    levels = []
    for i, s in enumerate(run.results):
        t0, xo = run.offsets[i]
        for name, planned in (("touchdown", ocp.touchdown[i]), ("virtual_bottom", ocp.bottom[i]),
                              ("liftoff", ocp.liftoff[i])):  # fmt: skip
            e = getattr(s, name)
            got = [e.t + t0, e.x + xo, e.y, e.dx, e.dy]
            assert got == pytest.approx(np.ravel(sol.value(planned.vector))[:5], abs=1e-6), name
        assert (s.x_fore + xo, s.y_fore) == pytest.approx((feet_x[i], feet_y[i]), abs=1e-6)
        levels.append(s.y_fore - s.y_hind)
    for e, a in zip(run.events, sol.apex, strict=True):  # every VLO, the start's x included
        assert [e.t, e.x, e.y, e.dx, e.dy] == pytest.approx([a.t, a.x, a.y, a.dx, a.dy], abs=1e-6)
    assert max(abs(v) for v in levels) > 0.005  # double stances on two ground heights [m]
