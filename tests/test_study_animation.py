"""Animations: a simulation's exact run, a solved gait OCP (planned and replayed), a
receding-horizon run.

``[output] animation`` is allowed for the study types that keep a run to animate
(``gait_ocp``, ``receding_horizon``) and refused at load for the others. The frames
are checked against the simulator's own samples: in an actuated stance the leg drawn
from the foot to the mass has the simulator's leg length, and the foot is where the
simulator put it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from slipoc.animation import animate, frame_geometry
from slipoc.cli import main
from slipoc.errors import ProblemFileError
from slipoc.plotting import dense_world_samples
from slipoc.problem import load, loads
from slipoc.studies import StudyContext, get

ROOT = Path(__file__).resolve().parents[1]


def with_animation(stem: str, tmp_path: Path, value: str = "gif") -> Path:
    text = (ROOT / "problems" / f"{stem}.toml").read_text()
    if re.search(r"^animation = ", text, re.M):  # a shipped example that animates already
        text = re.sub(r'^animation = "\w+"', f'animation = "{value}"', text, count=1, flags=re.M)
    elif "\n[output]\n" in text:
        text = text.replace("\n[output]\n", f'\n[output]\nanimation = "{value}"\n', 1)
    else:
        text += f'\n[output]\nanimation = "{value}"\n'

    out = tmp_path / f"{stem}.toml"
    out.write_text(text)
    return out


@pytest.fixture(scope="module")
def actuated():
    p = load(ROOT / "problems" / "gait_actuated_stride.toml")
    out = get("gait_ocp").run(
        StudyContext(p.model.build(), p.spec().options, progress=False, small=True)
    )
    assert out.ok
    return out


def test_an_actuated_gait_ocp_is_animated_planned_and_replayed(actuated, tmp_path):
    from PIL import Image

    movie = actuated.animation
    assert movie["planned"] == actuated.events  # the planned apexes, beside the replay
    gif = animate(path=tmp_path / "a.gif", fps=6.0, dpi=40, **movie)
    with Image.open(gif) as im:
        n = im.n_frames
        frames = []
        for k in (0, n // 2, n - 1):
            im.seek(k)
            frames.append(np.asarray(im.convert("L"), dtype=float))
    t_end = movie["run"].events[-1].t
    assert n == math.floor(t_end * 6.0 / 0.5) + 1  # 6 frames per second, half speed
    assert all(np.abs(frames[0] - f).max() > 0 for f in frames[1:])  # the hopper moves


def test_an_actuated_frame_draws_the_simulators_leg(actuated):
    run = actuated.animation["run"]
    dense = dense_world_samples(run)
    stance = np.flatnonzero(dense["phase"] == "stance")
    feet = [r.foot_positions[0] for r in run.results]
    for j in stance[:: max(1, stance.size // 40)]:
        g = frame_geometry(run, dense, float(dense["t"][j]))
        ((foot, mass),) = g.legs
        assert min(abs(foot[0] - f) for f in feet) < 1e-12 and foot[1] == 0.0
        length = math.hypot(mass[0] - foot[0], mass[1] - foot[1])
        assert length == pytest.approx(float(dense["leg_length"][j]), abs=1e-9)
        assert g.swing is None
    flight = np.flatnonzero(dense["phase"] == "flight")
    g = frame_geometry(run, dense, float(dense["t"][flight[len(flight) // 2]]))
    assert not g.legs and g.swing is not None  # the swing leg at its commanded angle
    (x, y), (tx, ty) = g.swing
    assert math.hypot(tx - x, ty - y) == pytest.approx(1.0, abs=1e-9)  # l0


def test_bad_animation_keywords_are_named_errors(actuated, tmp_path):
    from slipoc.errors import InvalidParameterError

    movie = dict(actuated.animation)
    with pytest.raises(InvalidParameterError, match="feet"):
        animate(path=tmp_path / "b.gif", **{**movie, "feet": [(1.0, math.nan)]})
    with pytest.raises(InvalidParameterError, match="terrain"):
        animate(path=tmp_path / "b.gif", **{**movie, "terrain": ([0.0, 1.0], [0.0])})
    assert not (tmp_path / "b.gif").exists()


@pytest.mark.slow
@pytest.mark.parametrize("stem", ["receding_horizon_terrain", "gait_stepping_stones"])
def test_the_output_key_writes_the_studys_animation(stem, tmp_path):
    from PIL import Image

    # figures = false, not --no-plot: the flag also turns the movie off, the key does not
    f = with_animation(stem, tmp_path)
    f.write_text(f.read_text().replace("figures = true", "figures = false", 1))
    out = tmp_path / "out"
    assert main(["solve", str(f), "--small", "--out", str(out), "--quiet"]) == 0
    assert not list(out.glob("*.png"))
    with Image.open(out / "animation.gif") as im:
        assert im.n_frames > 100  # six (four) strides of about 0.55 s at half speed, 25 fps
    assert "animation.gif" in (out / ".slipoc-manifest.json").read_text()


@pytest.mark.parametrize("stem", ["periodic_gait", "chen2020_fig6_run", "running_deadbeat"])
def test_a_study_without_a_run_to_animate_is_refused_at_load(stem, tmp_path):
    f = with_animation(stem, tmp_path)
    text = f.read_text()
    with pytest.raises(ProblemFileError) as e:
        load(f)
    assert e.value.key_path == "output.animation"
    assert e.value.line == text.splitlines().index('animation = "gif"') + 1
    assert '"gait_ocp"' in str(e.value) and '"receding_horizon"' in str(e.value)
    assert main(["solve", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert not (tmp_path / "out").exists()


def test_a_gait_ocp_and_a_receding_horizon_accept_the_key(tmp_path):
    for stem in ("gait_stepping_stones", "receding_horizon_terrain", "gait_actuated_stride"):
        assert loads(with_animation(stem, tmp_path).read_text()).output.animation == "gif"


def test_the_issue_examples_ship_with_their_animation():
    # issue 12 item 7: the actuated stride OCP and the receding horizon over stepping stones
    for stem in ("gait_actuated_stride", "receding_horizon_stones"):
        text = (ROOT / "problems" / f"{stem}.toml").read_text()
        assert loads(text).output.animation == "gif", stem


def test_a_study_refuses_the_key_at_load_with_its_line(tmp_path):
    f = with_animation("periodic_gait", tmp_path, "gif")
    with pytest.raises(ProblemFileError, match="animation") as e:
        load(f)
    assert e.value.line == f.read_text().splitlines().index('animation = "gif"') + 1
    assert main(["solve", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_an_unknown_format_is_refused(tmp_path):
    f = with_animation("running_simulation", tmp_path, "avi")
    with pytest.raises(ProblemFileError, match="gif"):
        load(f)


@pytest.mark.slow
def test_a_simulation_writes_its_animation(tmp_path):
    from PIL import Image

    f = with_animation("walking_simulation", tmp_path, "gif")
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out), "--quiet"]) == 0
    gif = out / "animation.gif"
    with Image.open(gif) as im:
        assert im.n_frames > 50  # ten steps at half speed, 25 frames per second
    manifest = (out / ".slipoc-manifest.json").read_text()
    assert "animation.gif" in manifest  # written through the output transaction


def test_no_plot_writes_no_animation(tmp_path):
    # --no-plot writes no figures, and a movie is one (the baselines are recorded with it)
    f = with_animation("walking_simulation", tmp_path, "gif")
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out), "--quiet", "--no-plot"]) == 0
    assert (out / "results.json").exists()
    assert not list(out.glob("animation.*")) and not list(out.glob("*.png"))
