"""Animations (slipoc.animation): the geometry of each frame, and the movie file."""

import math
import shutil

import numpy as np
import pytest
from PIL import Image

import slipoc
from slipoc.animation import animate, frame_geometry
from slipoc.errors import InvalidParameterError, OutputConflictError
from slipoc.plotting import dense_world_samples


@pytest.fixture(scope="module")
def running():
    leg = slipoc.SLIP(m=80, k=20000, l0=1)
    return leg.simulate(2, 1.1, 4.0, {"touchdown_angle": 0.35}, dense=True)


@pytest.fixture(scope="module")
def walking():
    walker = slipoc.BSLIP(m=80, k=16500, l0=1)
    return walker.simulate(2, 0.96, 1.2185, {"touchdown_angle": 0.3}, dense=True)


def test_running_frames_show_the_stance_leg_and_the_swing_leg(running):
    dense = dense_world_samples(running)
    for i, res in enumerate(running.results):
        t0, x0 = running.offsets[i]
        # mid-stance: one leg, from the stride's foot to the mass, as long as the spring
        tm = t0 + 0.5 * (res.touchdown.t + res.liftoff.t)
        g = frame_geometry(running, dense, tm)
        assert g.index == i and g.swing is None and len(g.legs) == 1
        (foot, mass) = g.legs[0]
        assert foot == (x0 + res.foot_x, res.foot_y)
        j = np.searchsorted(dense["t"], tm, side="right") - 1
        assert math.isclose(math.dist(foot, mass), dense["leg_length"][j], rel_tol=1e-9)
        # at the apex: no leg on the ground, the swing leg at the touchdown angle, length l0
        g = frame_geometry(running, dense, t0)
        assert g.legs == () and g.swing is not None
        (hip, toe) = g.swing
        assert math.isclose(math.dist(hip, toe), 1.0, rel_tol=1e-9)
        assert math.isclose(math.atan2(toe[0] - hip[0], hip[1] - toe[1]), 0.35, rel_tol=1e-9)


def test_walking_frames_show_one_leg_then_both_then_the_other(walking):
    dense = dense_world_samples(walking)
    res, (t0, x0) = walking.results[0], walking.offsets[0]
    hind, fore = (x0 + res.x_hind, 0.0), (x0 + res.x_fore, 0.0)
    early = frame_geometry(walking, dense, t0 + 0.5 * res.touchdown.t)
    double = frame_geometry(walking, dense, t0 + 0.5 * (res.touchdown.t + res.liftoff.t))
    late = frame_geometry(walking, dense, t0 + 0.5 * (res.liftoff.t + res.vlo_next.t))
    assert [leg[0] for leg in early.legs] == [hind]
    assert [leg[0] for leg in double.legs] == [hind, fore]
    assert [leg[0] for leg in late.legs] == [fore]
    assert early.swing is double.swing is late.swing is None


def test_the_movie_has_one_frame_per_time_step_and_the_mass_moves_forward(running, tmp_path):
    out = animate(running, tmp_path / "run.gif", fps=10, speed=1.0, dpi=40)
    span = running.results[-1].trajectory["t"][-1] + running.offsets[-1][0]
    with Image.open(out) as im:
        assert im.n_frames == math.floor(span * 10) + 1
        dark = []
        for k in (0, im.n_frames - 1):
            im.seek(k)
            px = np.asarray(im.convert("L"))
            cols = np.nonzero((px < 40).sum(axis=0) > 3)[0]  # the mass: the darkest blob
            dark.append(cols.mean())
        assert dark[1] > dark[0] + 10  # pixels: the mass ends far to the right
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]  # no temporary left


def test_an_existing_file_is_kept_unless_overwrite(running, tmp_path):
    f = tmp_path / "a.gif"
    f.write_bytes(b"mine")
    with pytest.raises(OutputConflictError):
        animate(running, f, fps=5, speed=2.0, dpi=30)
    assert f.read_bytes() == b"mine"
    animate(running, f, fps=5, speed=2.0, dpi=30, overwrite=True)
    assert f.read_bytes()[:3] == b"GIF"


def test_bad_arguments_are_named_errors(running, tmp_path, monkeypatch):
    plain = slipoc.SLIP(m=80, k=20000, l0=1).simulate(1, 1.1, 4.0, {"touchdown_angle": 0.35})
    cases = [
        (plain, tmp_path / "x.gif", {}),  # no dense samples
        ("run", tmp_path / "x.gif", {}),
        (running, tmp_path / "x.avi", {}),
        (running, tmp_path / "none" / "x.gif", {}),
        (running, tmp_path / "x.gif", {"fps": 0}),
        (running, tmp_path / "x.gif", {"speed": math.nan}),
        (running, tmp_path / "x.gif", {"fps": 1000, "max_frames": 50}),
        (running, tmp_path / "x.gif", {"planned": [1, 2]}),
        (running, tmp_path / "x.gif", {"footholds": [(1.0, 0.5)]}),
        (running, tmp_path / "x.gif", {"footholds": ["ab"]}),
        (running, tmp_path / "x.gif", {"dpi": 5}),
    ]
    for run, path, kw in cases:
        with pytest.raises(InvalidParameterError):
            animate(run, path, **kw)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(InvalidParameterError, match="ffmpeg"):
        animate(running, tmp_path / "x.mp4")
    assert list(tmp_path.iterdir()) == []


def test_a_plan_and_footholds_are_drawn(walking, tmp_path):
    out = animate(
        walking,
        tmp_path / "w.gif",
        planned=walking.events,
        footholds=[(0.3, 0.5)],
        fps=5,
        speed=1.0,
        dpi=60,
    )
    with Image.open(out) as im:
        im.seek(0)
        rgb = np.asarray(im.convert("RGB")).astype(int)
    plan = np.abs(rgb - [0x94, 0x67, 0xBD]).sum(axis=2) < 90  # PLAN colour
    hold = np.abs(rgb - [0x8C, 0x56, 0x4B]).sum(axis=2) < 90  # FOOTHOLD colour
    assert plan.sum() > 20 and hold.sum() > 20
