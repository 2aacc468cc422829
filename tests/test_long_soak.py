"""A short soak (benchmarks/soak.py): 300 offscreen frames walking the replayed path through
the sample house; memory and GL objects stay flat after the warm-up, no GL error."""

from __future__ import annotations

import importlib.util
import math

import pytest

FRAMES = 300
EVERY = 100
RSS_TOLERANCE_MB = 20.0     # measured here: 0.1-0.5 MB over 300 frames


@pytest.fixture(scope="module")
def soak_module(repo_root):
    spec = importlib.util.spec_from_file_location("soak", repo_root / "benchmarks" / "soak.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_path_goes_round_the_house_and_up_the_stairs(soak_module, tmp_path, repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.recording import Replayer

    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    caster = RayCaster.from_scene(scene)
    n = soak_module.make_path(scene, caster, tmp_path / "walk.jsonl")
    replay = Replayer(tmp_path / "walk.jsonl")
    assert len(replay) == n
    ctrl = replay.make_controller(caster, origin_m=scene.origin_m)
    reached = 0
    for frame in replay:
        ctrl.update(frame)
        x, _, z = ctrl.eye_m
        wx, wz = soak_module.WAYPOINTS[min(reached, len(soak_module.WAYPOINTS) - 1)]
        if reached < len(soak_module.WAYPOINTS) and math.hypot(wx - x, wz - z) < soak_module.ARRIVE_M:
            reached += 1
    assert reached == len(soak_module.WAYPOINTS)          # every waypoint, in order
    assert ctrl.eye_m[1] == pytest.approx(2.89 + 1.7, abs=1e-3)   # on the upper floor


def test_short_soak_keeps_memory_and_gl_objects_flat(soak_module):
    lines = []
    report = soak_module.soak(FRAMES, (160, 120), EVERY, out=lines.append)
    assert report["frames"] == FRAMES and len(lines) == FRAMES // EVERY + 1
    assert report["gl_objects_end"] == report["gl_objects_after_warmup"]
    assert abs(report["rss_growth_after_warmup_mb"]) < RSS_TOLERANCE_MB, report["rss_mb"]
    assert report["frame_ms"]["median"] > 0
