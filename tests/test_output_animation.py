"""``[output] animation``: a movie of a simulation's exact run, refused where there is none."""

from __future__ import annotations

from pathlib import Path

import pytest

from slipoc.cli import main
from slipoc.errors import ProblemFileError
from slipoc.problem import load

ROOT = Path(__file__).resolve().parents[1]


def with_animation(src: Path, tmp_path: Path, value: str) -> Path:
    text = src.read_text()
    if "\n[output]\n" in text:
        text = text.replace("\n[output]\n", f'\n[output]\nanimation = "{value}"\n', 1)
    else:
        text += f'\n[output]\nanimation = "{value}"\n'
    out = tmp_path / src.name
    out.write_text(text)
    return out


def test_a_study_refuses_the_key_at_load_with_its_line(tmp_path):
    f = with_animation(ROOT / "problems" / "periodic_gait.toml", tmp_path, "gif")
    with pytest.raises(ProblemFileError, match="animation") as e:
        load(f)
    assert e.value.line == f.read_text().splitlines().index('animation = "gif"') + 1
    assert main(["solve", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_an_unknown_format_is_refused(tmp_path):
    f = with_animation(ROOT / "problems" / "running_simulation.toml", tmp_path, "avi")
    with pytest.raises(ProblemFileError, match="gif"):
        load(f)


@pytest.mark.slow
def test_a_simulation_writes_its_animation(tmp_path):
    from PIL import Image

    f = with_animation(ROOT / "problems" / "walking_simulation.toml", tmp_path, "gif")
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out), "--quiet"]) == 0
    gif = out / "animation.gif"
    with Image.open(gif) as im:
        assert im.n_frames > 50  # ten steps at half speed, 25 frames per second
    manifest = (out / ".slipoc-manifest.json").read_text()
    assert "animation.gif" in manifest  # written through the output transaction


def test_no_plot_writes_no_animation(tmp_path):
    # --no-plot writes no figures, and a movie is one (the baselines are recorded with it)
    f = with_animation(ROOT / "problems" / "walking_simulation.toml", tmp_path, "gif")
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out), "--quiet", "--no-plot"]) == 0
    assert (out / "results.json").exists()
    assert not list(out.glob("animation.*")) and not list(out.glob("*.png"))
