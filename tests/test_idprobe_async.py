"""The asynchronous ID-buffer collider (read-back 2 frames late, never stalls) on the sample
house and on a thin fast wall: it never lets the body into a wall, and it ends the house walks
within ASYNC_TOL_M of the exact ray walks.  The tolerance is the start-up delay (the body holds
still until the first probes are back: latency 2 frames x 1.4 m/s / 60 fps = 4.7 cm) plus
1 cm for slides limited by probe samples instead of exact contacts."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.walk.collide import RayCollider
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder
from archwalk.probe.cache import HOLD, ProbeCache
from archwalk.walk.collide import SweepBox

FPS = 60.0
ASYNC_TOL_M = 2 * 1.4 / FPS + 0.01
R = WalkOptions().body_radius_m



@pytest.fixture(scope="module")
def house(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    return scene, RayCaster.from_scene(scene)


def clearance(c, caster) -> float:
    a, b, _ = c.body._segment(lifted=True)
    _, _, _, d = caster.capsule_contacts(a, b, R + 1.0)
    return float(d.min()) - R if len(d) else np.inf


def test_async_walks_match_ray_walks_and_never_penetrate(ctx, house):
    from archwalk.probe.async_collider import AsyncIdProbeCollider

    scene, caster = house
    walks = [((1.2, 1.7, 3.6), 0.0, 4.0),      # up the stairs
             ((-3.0, 1.7, 3.0), 160.0, 3.0),   # into the living room's south wall, sliding
             ((-3.0, 1.7, 2.0), 45.0, 3.0)]    # diagonally into a corner
    for eye, yaw, seconds in walks:
        ends = []
        for make in (lambda: RayCollider(caster), lambda: AsyncIdProbeCollider(ctx, scene)):
            collider = make()
            c = Controller(WalkOptions(), collider, eye_m=eye, yaw_deg=yaw, origin_m=scene.origin_m)
            worst = np.inf
            for _ in range(int(seconds * FPS)):
                c.update(FrameInput(frame_s=1 / FPS, forward=1.0))
                worst = min(worst, clearance(c, caster))
            ends.append(c.eye_m)
            assert worst >= 0.0, (eye, worst)
            if hasattr(collider, "release"):
                assert c.stats["holds"] > 0  # the first frames wait for the first probes
                collider.release()
        assert np.linalg.norm(ends[0] - ends[1]) < ASYNC_TOL_M, (eye, ends)


def test_async_thin_wall_fast_long_frames(ctx):
    from archwalk.probe.async_collider import AsyncIdProbeCollider

    sb = SceneBuilder()
    sb.floor("floor", -10, 10, -40, 10)
    sb.box("thin", (-5, 0, -5.05), (5, 3, -5.0))
    scene = sb.build()
    collider = AsyncIdProbeCollider(ctx, scene)
    try:
        c = Controller(WalkOptions(walk_speed_m_s=30.0, run_factor=1.0), collider,
                       eye_m=(0, 1.7, 0))
        for _ in range(40):
            c.update(FrameInput(frame_s=0.2, forward=1.0))
            # It holds wherever its probes do not reach yet, but never enters the wall or
            # drops through the floor.
            assert c.eye_m[2] > -5.0 + R - 1e-6
            assert c.eye_m[1] == pytest.approx(1.7, abs=1e-5)
        assert c.eye_m[2] < -4.0  # and it does get there
    finally:
        collider.release()


def test_cache_holds_outside_what_it_has_seen():
    cache = ProbeCache()
    up = np.array([0.0, 1.0, 0.0])
    fwd = np.array([0.0, 0.0, -1.0])
    q = SweepBox(np.array([0.0, 1.0, 0.0]), fwd, up, 0.26, 0.7, 1.0)
    assert cache.sweep(q) is HOLD  # nothing seen yet
    n = 16
    dist = np.full((n, n), 0.8)  # a wall 0.8 m ahead over the whole probe
    ids = np.full((n, n), 3, dtype=np.uint32)
    cache.add("sweep", SweepBox(np.array([0.0, 1.0, 0.1]), fwd, up, 0.4, 0.9, 2.0), dist, ids)
    hit = cache.sweep(q)
    # The wall is at z = 0.1 - 0.8 = -0.7: 0.7 m from the query's near face.  The samples
    # nearest the axis are half a pixel (0.025 m) off it.
    assert hit.object_index == 2 and hit.distance_m == pytest.approx(0.7, abs=1e-9)
    assert hit.travel_m == pytest.approx(0.7 - np.sqrt(0.26 ** 2 - 0.025 ** 2), abs=1e-9)
    assert np.allclose(hit.normal, [0, 0, 1], atol=1e-6)
    turned = SweepBox(q.centre, np.array([1.0, 0.0, 0.0]), up, 0.26, 0.7, 1.0)
    assert cache.sweep(turned) is HOLD  # a direction no probe looked along


@pytest.mark.parametrize("kind,asynchronous,label,latency", [
    ("ray", True, "ray", 0),
    ("idbuffer", True, "idbuffer (async, 2-frame latency)", 2),
    ("idbuffer", False, "idbuffer (sync, reads back every step)", 0),
    ("both", True, "both (rays move; ID buffer compared 2 steps late)", 0),
])
def test_factory_collider_kinds_stop_at_the_wall(ctx, kind, asynchronous, label, latency):
    from archwalk.probe.factory import describe, make_collider

    sb = SceneBuilder()
    sb.floor("floor", -5, 5, -5, 5)
    sb.box("wall", (-5, 0, -3.2), (5, 3, -3.0))
    scene = sb.build()
    collider, resources = make_collider(kind, scene, RayCaster.from_scene(scene), WalkOptions(),
                                        ctx, asynchronous=asynchronous)
    try:
        c = Controller(WalkOptions(), collider)
        for _ in range(200):
            c.update(FrameInput(frame_s=1 / 60, forward=1.0))
        assert 0.0 <= (c.eye_m[2] + 3.0) - R <= 0.02
        assert c.stats["disagreements"] == 0
        # The async latency is counted from the frames between submission and read-back.
        assert describe(c.collider) == (label, latency)
    finally:
        for res in resources:
            res.release()


def test_factory_refuses_unknown_kinds_and_missing_contexts():
    from archwalk.probe.factory import describe, make_collider

    sb = SceneBuilder()
    sb.floor("floor", -1, 1, -1, 1)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    with pytest.raises(ValueError, match="unknown collision method"):
        make_collider("sonar", scene, caster, WalkOptions())
    with pytest.raises(ValueError, match="needs a GL context"):
        make_collider("idbuffer", scene, caster, WalkOptions())
    assert describe(None) == ("none", None)
