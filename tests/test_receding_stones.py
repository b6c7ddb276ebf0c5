"""Receding horizon over stepping stones known a preview distance ahead
(problems/receding_horizon_stones.toml, ``footholds = true``).

The study runs through ``slipoc solve --small`` as a user runs it. Every foot of the
receding horizon's closed-loop run on the exact model must land on a stone of the true
terrain (read from the problem file, not from the controller), on its top, inside its
edges; the deadbeat controller, blind to the gaps, on the same run stumbles on an edge.
The foothold intervals the controller states are checked against what it can know.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from slipoc import ProblemFileError
from slipoc import problem as P
from slipoc.closed_loop import Observation, RecedingHorizon
from slipoc.errors import InvalidParameterError
from slipoc.ocp.gait.terrain import Steps
from slipoc.results import EventState

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
STONES = (PROBLEMS / "receding_horizon_stones.toml").read_text()


@pytest.fixture(scope="module")
def doc(solved_small):
    return solved_small("receding_horizon_stones")[0]


def test_every_replayed_foot_lands_on_a_stone(doc):
    study = doc["problem"]["study"]
    stones = study["disturbances"]["terrain"]["segments"]
    margin = study["stone_margin"]
    strides = doc["strides"]  # the receding horizon's run on the exact model, world frame
    assert len(strides) == 6 and all(s["status"] == "ok" for s in strides)
    for s in strides:
        on = [(a, b, h) for a, b, h in stones if a <= s["foot_x"] <= b]
        assert on, f"foot at {s['foot_x']} m is in a gap"
        a, b, h = on[0]
        assert s["foot_y"] == pytest.approx(h, abs=1e-9)  # on the top, not on a face
        # the map plans the foot margin inside; the exact plant lands within a few mm of it
        assert a + margin / 2 <= s["foot_x"] <= b - margin / 2
    rh = doc["extra"]["comparison"]["receding_horizon"]
    assert rh["falls"] == 0 and rh["feet_off_stones"] == 0
    # the flat-ground gait it follows would step into the first gap: the stones mattered
    assert doc["extra"]["comparison"]["deadbeat"]["feet_off_stones"] >= 1


def test_the_footholds_are_only_the_stones_within_the_preview():
    stones = Steps([(-5.0, 3.28, 0.0), (3.68, 5.6, 0.0), (5.6, 7.91, 0.05), (8.31, 12.5, 0.0)])
    import slipoc

    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.2 * math.sqrt(1500.0))  # zeta0 = 0.1
    rh = RecedingHorizon(leg, footholds=True, stone_margin=0.05, stones=stones, preview=4.0)
    apex = EventState(0.0, 0.0, 1.6, 3.0, 0.0)
    lo, hi, h, which = rh.footholds(Observation(0, apex, (0.0, 0.0, 0.0)), np.zeros(3))
    # before any plan the feet are predicted at the neutral point, strides 2 advances apart
    s = 3.0 * math.pi * math.sqrt(1 / 1500) / 2
    th = math.asin(s)
    adv = 3.0 * math.sqrt(2 * (1.6 - math.cos(th)) / 9.81) + math.sin(th)
    assert adv == pytest.approx(1.177, abs=1e-3)
    # foot 0 (1.18 m) on stone 0; foot 1 (3.53 m, in the gap) on the nearer stone 1, which
    # begins within 4 m and crosses the preview's edge: taken to go on; foot 2 (5.9 m) is
    # beyond the edge: free
    assert which == [0, 1, None]
    assert (lo[0], hi[0]) == (-4.95, pytest.approx(3.23))
    assert lo[1] == pytest.approx(3.73) and hi[1] > 1e5
    assert lo[2] < -1e5 and hi[2] > 1e5
    assert list(h) == [0.0, 0.0, 0.0]
    with pytest.raises(InvalidParameterError, match="stones"):
        RecedingHorizon(leg, footholds=True)


@pytest.mark.parametrize(
    "old,new,key,needle",
    [
        ("\nterrain = {", "\n# terrain = {", "study.footholds", "footholds = true"),
        ("stone_margin = 0.05", "stone_margin = -0.05", "study.stone_margin", "stone_margin"),
    ],
)
def test_bad_stone_settings_name_key_and_line(old, new, key, needle):
    assert old in STONES
    text = STONES.replace(old, new, 1)
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    assert e.value.key_path == key
    assert e.value.line == next(
        i for i, s in enumerate(text.splitlines(), 1) if s.startswith(needle)
    )
