"""GaitOCP's catalog of named costs and constraints, and the periodic-gait search."""

from __future__ import annotations

import math

import pytest

import slipoc
from slipoc.ocp.gait import GaitOCP
from slipoc.ocp.gait.catalog import CONSTRAINTS, COSTS, apply_catalog
from slipoc.options import OptionError

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=2 * 0.1 * math.sqrt(1500.0))


def test_periodic_gait_search_finds_the_exact_fixed_point():
    ocp = GaitOCP(LEG, ["exact"], free_start=True)
    ocp.set_start(y=1.6, dx=3.0)  # only the start's guess: it is a decision here
    apply_catalog(ocp, costs=[{"type": "input_effort"}], constraints=[{"type": "periodic"}])
    ocp.subject_to(ocp.apex[0].y == 1.6, name="height")
    ocp.subject_to(ocp.apex[0].dx == 3.0, name="speed")
    sol = ocp.solve()
    assert sol.ok, sol.reason
    ref = LEG.periodic_gait(1.6, 3.0, "exact")  # Newton on the exact model
    u = sol.inputs[0]
    assert u["touchdown_angle"] == pytest.approx(ref.inputs["touchdown_angle"], abs=1e-8)
    assert u["decompression_stiffness"] == pytest.approx(
        ref.inputs["decompression_stiffness"], rel=1e-7
    )
    run = sol.replay()
    assert run.ok
    assert (run.events[-1].y, run.events[-1].dx) == pytest.approx((1.6, 3.0), abs=1e-8)


def test_catalog_costs_and_constraints_hold_in_the_solution():
    ocp = GaitOCP(LEG, ["exact", "exact", "damped"], steps_per_phase=12)
    ocp.set_start(y=1.6, dx=3.0)
    apply_catalog(
        ocp,
        costs=[
            {"type": "apex_tracking", "height": 1.6, "speed": 3.6},
            {"type": "input_rate", "angle": 1e-3},
            {"type": "input_effort"},
            {"type": "total_time", "weight": 1e-3},
        ],
        constraints=[
            {"type": "speed", "bounds": [2.5, 3.4], "nodes": [1, 2, 3]},
            {"type": "stance_time", "bounds": [0.05, 0.25]},
            {"type": "max_leg_force", "force": 200.0, "strides": [0, 1]},
            {"type": "apex_clearance", "clearance": 1.5},
            {"type": "foothold", "stride": 1, "interval": [3.3, 3.5]},
            {"type": "input_bounds", "touchdown_angle": [0.0, 0.5]},
        ],
    )
    sol = ocp.solve()
    assert sol.ok, sol.reason
    assert max(sol.sample("apex.dx")[1:]) <= 3.4 + 1e-8  # the bound beats the 3.6 target
    assert 3.3 - 1e-8 <= sol.sample("foot.x")[1] <= 3.5 + 1e-8
    assert max(sol.sample("leg_force", stride=0)[1]) <= 200.0 + 1e-6
    assert all(0.05 - 1e-9 <= d <= 0.25 + 1e-9 for d in sol.sample("duration.stance"))
    assert "constraint[2].max_leg_force.stride[1]" in sol.constraints


@pytest.mark.parametrize(
    "costs, constraints, path",
    [
        ([{"type": "apex_trackin"}], [], "cost[0].type"),
        ([], [{"type": "speed", "bounds": [3.0, 2.0]}], "constraint[0].bounds"),
        ([], [{"type": "speed", "bounds": [2.0, 3.0], "limit": 1}], "constraint[0].limit"),
        ([], [{"type": "foothold", "stride": 7, "interval": [0, 1]}], "constraint[0].stride[0]"),
        ([], [{"type": "max_leg_force", "force": -1.0}], "constraint[0].force"),
        (
            [],
            [{"type": "speed", "bounds": [2, 4]}, {"type": "max_leg_force", "force": 99.0}],
            "constraint[1].strides",
        ),  # stride 0 is a map stride: no leg force there
        ([{"type": "apex_tracking", "nodes": [0]}], [], "cost[0].nodes[0]"),
        (
            [],
            [{"type": "input_bounds", "liftoff_length": [0.9, 1.0]}],
            "constraint[0].liftoff_length",
        ),
    ],
)
def test_bad_catalog_entries_name_their_key_path_and_add_nothing(costs, constraints, path):
    ocp = GaitOCP(LEG, ["damped", "exact"])
    before = (len(ocp.nlp.constraints), len(ocp._objective))
    with pytest.raises(OptionError) as err:
        apply_catalog(ocp, costs=costs, constraints=constraints)
    assert err.value.key_path == path
    assert isinstance(err.value, slipoc.ProblemFileError)
    assert (len(ocp.nlp.constraints), len(ocp._objective)) == before


def test_every_catalog_entry_is_documented_with_units():
    for table in (COSTS, CONSTRAINTS):
        for tag, cls in table.items():
            assert f'type = "{tag}"' in cls.__doc__
            assert "Attributes" in cls.__doc__  # generated from the field declarations


STUDY = """
strides = ["exact", "exact", "exact"]
steps_per_phase = 12
start = {y = 1.6, dx = 3.0}
terrain = {type = "steps", segments = [[-1.0, 3.2, 0.0], [3.6, 30.0, 0.0]]}
stones = "auto"
stone_margin = 0.01

[[cost]]
type = "apex_tracking"
height = 1.6
speed = 3.0

[[cost]]
type = "input_effort"

[[constraint]]
type = "max_leg_force"
force = 300.0
"""


def test_a_study_table_states_a_stepping_stone_ocp():
    import tomllib

    from slipoc.ocp.gait import foot_positions
    from slipoc.ocp.gait.spec import GaitStudy, solve

    ocp, sol, run = solve(GaitStudy(**tomllib.loads(STUDY)), LEG)
    assert sol.ok, sol.reason
    assert run.ok
    # the default gait would step at x ~ 3.47, in the gap (3.2, 3.6): every foot is on a stone
    for x in foot_positions(run):
        assert x <= 3.2 - 1e-3 or x >= 3.6 + 1e-3
    assert max(sol.sample("leg_force")[1]) <= 300.0 + 1e-6


@pytest.mark.parametrize(
    "change, path",
    [
        ({"strides": ["exact", "spline"]}, "strides[1]"),
        ({"terrain": {"type": "moon"}}, "terrain.type"),
        ({"terrain": None, "stones": [0, 0, 0]}, "stones"),
        ({"start": {"y": -1.0, "dx": 3.0}}, "start.y"),
        ({"cost": [{"type": "total_time", "weight": -1.0}]}, "cost[0].weight"),
        ({"stones": [0, 0, 5]}, "stones"),
    ],
)
def test_bad_study_tables_name_their_key_path(change, path):
    import tomllib

    from slipoc.ocp.gait.spec import GaitStudy, build

    table = {**tomllib.loads(STUDY), **change}
    if table.get("terrain") is None:
        table.pop("terrain")
    with pytest.raises(OptionError) as err:
        build(GaitStudy(**table), LEG)
    assert err.value.key_path == path


def _examples() -> dict[str, str]:
    """The ``# example: <name>`` TOML blocks of docs/gait-ocp.md."""
    import pathlib
    import re

    text = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "gait-ocp.md").read_text()
    blocks = re.findall(r"```toml\n# example: (\w+)[^\n]*\n(.*?)```", text, re.S)
    return dict(blocks)


def test_the_docs_have_the_four_examples():
    assert set(_examples()) == {"stepping_stones", "obstacle", "periodic", "walking_foothold"}


@pytest.mark.parametrize("name", ["stepping_stones", "obstacle", "periodic", "walking_foothold"])
def test_docs_example_runs_and_does_what_it_says(name):
    import tomllib

    import numpy as np

    from slipoc.ocp.gait import foot_positions
    from slipoc.ocp.gait.spec import GaitStudy, solve

    table = tomllib.loads(_examples()[name])
    model = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0) if name.startswith("walking") else LEG
    ocp, sol, run = solve(GaitStudy(**table), model, dense=name == "obstacle")
    assert sol.ok, sol.reason
    assert run.ok, run.reason
    if name == "stepping_stones":  # the default gait's foot at ~3.47 would be in the gap
        assert all(x <= 3.2 - 1e-3 or x >= 3.6 + 1e-3 for x in foot_positions(run))
    elif name == "obstacle":
        lowest = min(
            float(
                np.min(
                    r.trajectory["y"][
                        (r.trajectory["x"] + x0 >= 4.5) & (r.trajectory["x"] + x0 <= 4.7)
                    ],
                    initial=np.inf,
                )
            )
            for r, (_, x0) in zip(run.results, run.offsets, strict=True)
        )
        assert 1.7 <= lowest < np.inf
    elif name == "periodic":
        a, b = run.events[0], run.events[-1]
        assert (b.y, b.dx) == pytest.approx((a.y, a.dx), abs=1e-6)
        assert 2.9 - 1e-9 <= a.dx <= 3.1 + 1e-9
    else:  # the replayed second fore foot lands in its interval
        x_f = sol.sample("foot.x")[1]
        assert 0.70 - 1e-8 <= x_f <= 0.75 + 1e-8
        r, (_, x0) = run.results[1], run.offsets[1]
        assert r.touchdown.x + x0 + model.l0 * np.sin(sol.inputs[1]["touchdown_angle"]) == (
            pytest.approx(x_f, abs=1e-6)
        )
