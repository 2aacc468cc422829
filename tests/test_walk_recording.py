"""Recording and replaying walks: the header, round-trips of every input (NaN included), and
bit-identical replays on the same scene."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.recording import FORMAT, VERSION, Recorder, Replayer
from archwalk.walk.shapes import SceneBuilder


def scene_and_caster():
    sb = SceneBuilder()
    sb.floor("floor", -10, 10, -10, 10)
    sb.box("wall", (-10, 0, -4.2), (10, 3, -4.0))
    sb.stairs("stairs", 2, 3, 2.0, 0.28, 0.17, 6)
    scene = sb.build(origin_m=(100.0, 0.0, -50.0))  # file frame = scene frame + (100, 0, -50)
    return scene, RayCaster.from_scene(scene)


def random_frames(n, seed=5):
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n):
        frames.append(FrameInput(
            frame_s=float(rng.uniform(0.004, 0.07)), forward=float(rng.uniform(-1, 1)),
            right=float(rng.uniform(-1, 1)), run=bool(k % 3 == 0), jump=bool(k % 40 == 7),
            look_dx_px=float(rng.normal(0, 20)) if k % 50 else math.nan,
            look_dy_px=float(rng.normal(0, 5)),
            events=["toggle_fly"] if k in (100, 160) else []))
    return frames


def test_record_then_replay_is_bit_identical(tmp_path):
    scene, caster = scene_and_caster()
    live = Controller(WalkOptions(), caster, eye_m=(100.5, 1.7, -49.0), yaw_deg=30.0,
                      origin_m=scene.origin_m)
    # Some history before the recording starts: the header must capture the exact state.
    for f in random_frames(20, seed=1):
        live.update(f)
    path = tmp_path / "walk.jsonl"
    with Recorder(path, controller=live, scene_file="/some/where/model.glb") as rec:
        for f in random_frames(300):
            rec.write(f)
            live.update(f)
    header = json.loads(path.read_text().splitlines()[0])
    assert header["format"] == FORMAT and header["version"] == VERSION
    assert header["scene_file"] == "model.glb"
    assert header["walk"]["body_radius_m"] == 0.25
    assert len(path.read_text().splitlines()) == 301

    rep = Replayer(path)
    assert len(rep) == 300
    replayed = rep.make_controller(RayCaster.from_scene(scene), origin_m=scene.origin_m)
    end = rep.replay(replayed)
    assert end.tobytes() == live.eye_m.tobytes()  # bit for bit
    assert replayed.yaw_deg == live.yaw_deg and replayed.pitch_deg == live.pitch_deg
    assert replayed.mode == live.mode


def test_frames_round_trip_exactly(tmp_path):
    frames = random_frames(60)
    frames.append(FrameInput(frame_s=math.inf, forward=math.nan, look_dx_px=-math.inf))
    path = tmp_path / "r.jsonl"
    rec = Recorder(path)
    for f in frames:
        rec.write(f)
    rec.close()
    back = list(Replayer(path))
    for a, b in zip(frames, back):
        da, db = a.to_dict(), b.to_dict()
        for key in da:
            va, vb = da[key], db[key]
            if isinstance(va, float) and math.isnan(va):
                assert math.isnan(vb)
            else:
                assert va == vb and type(va) is type(vb), key


@pytest.mark.parametrize("text, message", [
    ("", "empty"), ("hello\n", "not an archwalk walk recording"),
    ('{"format": "archwalk-walk-recording", "version": 99}\n', "version"),
    ('{"format": "archwalk-walk-recording", "version": 1}\n[1, 2]\n', "line 2"),
])
def test_bad_recordings_are_input_errors(tmp_path, text, message):
    path = tmp_path / "bad.jsonl"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        Replayer(path)


def test_replay_on_other_scene_origin_is_refused(tmp_path):
    scene, caster = scene_and_caster()
    live = Controller(WalkOptions(), caster, eye_m=(100.5, 1.7, -49.0), origin_m=scene.origin_m)
    path = tmp_path / "w.jsonl"
    Recorder(path, controller=live).close()
    with pytest.raises(InputError, match="origin"):
        Replayer(path).make_controller(caster, origin_m=(0.0, 0.0, 0.0))
