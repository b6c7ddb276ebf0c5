"""``gait_ocp`` on ``[model] type = "actuated"``: problems/gait_actuated_stride.toml end to end.

The file runs through ``slipoc solve --small`` as a user runs it. What it promises is
checked on the replay on the exact ActuatedSLIP (adaptive DOP853 with the planned inputs
held), not on the plan: the planned apexes are reached, the target apex of Chen 2020
Fig. 6 is the last one, the ground reaction the simulator reports along every replayed
stance stays inside the friction cone, and the planned net actuator work is the replayed
change of mechanical energy. Bad tables are ProblemFileErrors naming key path and line.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from slipoc import ProblemFileError
from slipoc import problem as P
from slipoc.cli import main

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
STRIDE = (PROBLEMS / "gait_actuated_stride.toml").read_text()


@pytest.fixture(scope="module")
def run(solved_small):
    return solved_small("gait_actuated_stride")


def test_the_replay_reaches_the_planned_apexes_and_the_target(run):
    doc, _ = run
    planned, replayed = doc["apex"], doc["extra"]["replay_apex"]
    assert doc["extra"]["replay_status"] == "ok" and len(replayed) == len(planned) == 3
    for p, r in zip(planned, replayed, strict=True):
        for k in ("t", "x", "y", "dx"):
            assert r[k] == pytest.approx(p[k], abs=1e-7), k
    target = doc["problem"]["study"]["constraint"][0]  # apex_target
    assert replayed[-1]["y"] == pytest.approx(target["height"], abs=1e-7)
    assert replayed[-1]["dx"] == pytest.approx(target["speed"], abs=1e-7)
    start = doc["problem"]["study"]["start"]
    assert (planned[0]["y"], planned[0]["dx"]) == (start["y"], start["dx"])


def test_the_friction_cone_holds_along_every_replayed_stance(run):
    doc, out = run
    mu = doc["problem"]["study"]["constraint"][1]["coefficient"]
    with open(out / "trajectory.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["phase"] == "stance"]
    assert {int(r["stride"]) for r in rows} == {0, 1}
    fx = np.array([float(r["grf_x"]) for r in rows])
    fy = np.array([float(r["grf_y"]) for r in rows])
    assert fy.min() > -1e-6 and fy.max() > 1000.0  # the ground pushes, a real stance
    # the simulator's own ground reaction, sampled every ms: inside |F_x| <= mu F_y
    assert np.all(np.abs(fx) <= mu * fy + 1e-5)
    # ... and the cone matters: a passive leg would need more friction than it has
    assert max(s["friction_needed"] for s in doc["extra"]["stance"]) == pytest.approx(mu, abs=1e-4)


def test_the_net_work_is_the_replayed_change_of_energy(run):
    doc, _ = run
    m, g = doc["model"]["m"], doc["model"]["g"]
    apex = doc["extra"]["replay_apex"]
    energy = [m * g * a["y"] + 0.5 * m * a["dx"] ** 2 for a in apex]
    for i, s in enumerate(doc["extra"]["stance"]):
        # what the actuators put in, less the spring energy the massless leg takes away
        assert s["net_work"] - s["takeoff_spring_energy"] == pytest.approx(
            energy[i + 1] - energy[i], abs=1e-4
        )
        assert 0.0 < s["positive_work"] < 10.0  # least positive work: the drop needs little
        assert s["peak_leg_actuator"] <= 0.1 + 1e-6 and s["peak_hip_torque"] <= 400.0 + 1e-4


BAD = [
    (
        "coefficient = 0.6",
        "coefficient = 0.0",
        "study.constraint[1].coefficient",
        "coefficient = 0.0",
        "must be in (0, inf)",
    ),
    (
        "coefficient = 0.6",
        "coefficient = -0.2",
        "study.constraint[1].coefficient",
        "coefficient = -0.2",
        "must be in (0, inf)",
    ),
    (
        'type = "actuator_work"   # J, positive work of both actuators\nweight = 1.0',
        'type = "input_effort"',
        "study.cost[0].type",
        'type = "input_effort"',
        "actuator_effort",
    ),  # the actuated SLIP has no stiffness input
    (
        "height = 1.02\nspeed = 4.5",
        "node = 3\nheight = 1.02",
        "study.constraint[0].node",
        "node = 3",
        "out of range",
    ),
]


def _line(text: str, needle: str) -> int:
    return next(i for i, s in enumerate(text.splitlines(), 1) if needle in s)


@pytest.mark.parametrize("old,new,key,needle,words", BAD, ids=[b[2] for b in BAD])
def test_bad_actuated_tables_name_key_and_line(tmp_path, capsys, old, new, key, needle, words):
    assert old in STRIDE
    text = STRIDE.replace(old, new, 1)
    (tmp_path / "bad.toml").write_text(text)
    assert main(["solve", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"bad.toml:{_line(text, needle)}: [{key}]" in err and words in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


SLIP = """
[model]
type = "slip"
m = 1.0
k = 1500.0
l0 = 1.0
zeta0 = 0.1

[study]
type = "gait_ocp"
strides = 2
transcription = "TRANSCRIPTION"
start = { y = 1.6, dx = 3.0 }

[[study.cost]]
type = "apex_tracking"
speed = 3.0
"""


@pytest.mark.parametrize(
    "table,key,words",
    [
        ('[[study.cost]]\ntype = "actuator_work"', "study.cost[1].type", "actuated stride"),
        (
            '[[study.cost]]\ntype = "actuator_effort"\nstrides = [1]',
            "study.cost[1].strides[0]",
            "actuated stride",
        ),
    ],
)
def test_an_actuated_entry_on_the_running_slip_is_refused(table, key, words):
    text = SLIP.replace("TRANSCRIPTION", "exact") + table + "\n"
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    assert e.value.key_path == key and words in str(e.value)
    assert e.value.line == _line(text, table.splitlines()[-1])  # the key it names


def test_a_friction_cone_on_a_map_stride_is_refused_and_on_an_exact_one_holds():
    cone = '[[study.constraint]]\ntype = "friction_cone"\ncoefficient = 0.5\n'
    text = SLIP.replace("TRANSCRIPTION", "damped") + cone
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    assert e.value.key_path == "study.constraint[0].strides" and "not available" in str(e.value)
    # on exact running strides the cone is the axial force's: |tan(theta)| <= mu at every node
    from slipoc.ocp.gait.spec import build

    p = P.loads(SLIP.replace("TRANSCRIPTION", "exact") + cone)
    ocp = build(p.spec().options, p.model.build())
    sol = ocp.solve()
    assert sol.status == "ok"
    for i in range(ocp.N):
        th = np.atleast_1d(sol.value(ocp._nodes[i].extra["leg_angle"]))
        F = np.atleast_1d(sol.value(ocp.leg_force(i)))
        pushing = F > 1e-6
        assert np.all(np.abs(np.tan(th[pushing])) <= 0.5 + 1e-6)
