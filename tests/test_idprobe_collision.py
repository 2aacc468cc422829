"""The object-ID buffer probe against exact CPU ray casts (EGL offscreen).

Tolerance: where a probe pixel and the ray through the same pixel centre both hit, their
distances agree within PIXEL_TOL_M = 1 mm (24-bit depth over a <= 10 m probe is ~0.6 um; the
rest is float32 vertex rounding); the two may disagree on whether a pixel is covered only on
silhouette edges (at most EDGE_SHARE of the pixels).  Walks driven by the ID buffer end within
WALK_TOL_M = 2 cm of the same walks driven by rays (the same stops; a slide along a wall keeps
slightly less of its speed when limited by the sweep than when pushed out exactly)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from archwalk.camera import Camera
from archwalk.walk.collide import BothCollider, RayCollider, SweepBox, box_ray_grid
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder

PIXEL_TOL_M = 1e-3
EDGE_SHARE = 0.05
WALK_TOL_M = 0.02



@pytest.fixture(scope="module")
def house(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    desc = json.loads((repo_root / "assets" / "house.json").read_text())
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    return desc, scene, RayCaster.from_scene(scene)


def simple_scene():
    sb = SceneBuilder()
    sb.floor("floor", -10, 10, -10, 10)
    sb.box("wall", (-10, 0, -5.2), (10, 3, -5.0))
    sb.box("post", (0.3, 0, -3.1), (0.5, 2, -2.9))
    return sb.build(origin_m=(5e5, 0.0, 5e6))  # georeferenced: camera-relative matrices matter


def test_sweep_distance_and_object_analytic(ctx):
    from archwalk.probe.idprobe import IdProbe

    scene = simple_scene()
    probe = IdProbe(ctx, scene, resolution=32)
    try:
        o = scene.origin_m
        centre = scene.to_scene_frame(o + np.array([0.0, 1.0, 0.0]))
        box = SweepBox(centre, np.array([0, 0, -1.0]), np.array([0, 1.0, 0]), 0.26, 0.7, 6.0)
        hit = probe.sweep(box)
        assert hit.object_index == 1 and hit.distance_m == pytest.approx(5.0, abs=PIXEL_TOL_M)
        assert np.allclose(hit.normal, [0, 0, 1], atol=1e-3)
        box.far_m = 4.9
        assert probe.sweep(box) is None  # the far plane is the collision distance
        box2 = SweepBox(centre + [0.4, 0, 0], np.array([0, 0, -1.0]), np.array([0, 1.0, 0]), 0.26, 0.7, 6.0)
        hit = probe.sweep(box2)
        assert hit.object_index == 2 and hit.distance_m == pytest.approx(2.9, abs=PIXEL_TOL_M)
    finally:
        probe.release()
        probe.release()  # twice is harmless
    assert probe.released


def test_probe_pixels_match_rays_in_the_house(ctx, house):
    from archwalk.probe.idprobe import IdProbe

    desc, scene, caster = house
    rng = np.random.default_rng(11)
    agree = total = 0
    for n in (16, 64):
        probe = IdProbe(ctx, scene, resolution=n)
        try:
            for _ in range(12):
                room = desc["rooms"][int(rng.integers(len(desc["rooms"])))]
                p = rng.uniform(np.array(room["min"]) + 0.4, np.array(room["max"]) - 0.4)
                p[1] = room["min"][1] + 0.35 + 0.725
                a = rng.uniform(0, 2 * np.pi)
                f = np.array([np.sin(a), 0.0, -np.cos(a)])
                box = SweepBox(scene.to_scene_frame(p), f, np.array([0, 1.0, 0]), 0.26, 0.725, 3.0)
                img = probe.sweep_image(box)
                origins = box_ray_grid(box, n)
                dist, tri, _ = caster.cast_batch(origins, np.tile(f, (n * n, 1)), box.far_m)
                ray = dist.reshape(n, n)
                both = np.isfinite(ray) & np.isfinite(img.distance_m)
                edge = np.isfinite(ray) != np.isfinite(img.distance_m)
                assert edge.mean() <= EDGE_SHARE
                if both.any():
                    assert np.max(np.abs(ray[both] - img.distance_m[both])) < PIXEL_TOL_M
                    ids = caster.object_ids[tri.reshape(n, n)[both]] + 1
                    agree += int(np.sum(ids == img.ids[both]))
                    total += int(both.sum())
        finally:
            probe.release()
    # Object ids differ only where two objects' faces coincide (abutting stair steps, a step
    # against a wall): a tie at equal depth, where either answer is right.
    assert agree / total > 0.9


def test_idbuffer_walks_match_ray_walks(ctx, house):
    from archwalk.probe.idprobe import IdProbe
    from archwalk.probe.sync_collider import IdProbeCollider

    desc, scene, caster = house
    probe = IdProbe(ctx, scene, resolution=32)
    walks = [((0.0, 1.7, 5.5), 0.0, 1.5),     # through the front door into the hall
             ((1.2, 1.7, 3.6), 0.0, 2.0),     # up the stairs
             ((-3.0, 1.7, 3.0), 160.0, 2.0),  # into the living room's south wall, sliding
             ((-3.3, 1.7, -1.2), 0.0, 1.0)]   # into the dining table
    try:
        for w, (eye, yaw, seconds) in enumerate(walks):
            ends = []
            colliders = [RayCollider(caster), IdProbeCollider(probe)]
            if w == 2:
                colliders.append(BothCollider(RayCollider(caster), IdProbeCollider(probe)))
            for collider in colliders:
                c = Controller(WalkOptions(), collider, eye_m=eye, yaw_deg=yaw,
                               origin_m=scene.origin_m)
                for _ in range(int(seconds * 30)):
                    c.update(FrameInput(frame_s=1 / 30, forward=1.0))
                ends.append(c.eye_m)
                if isinstance(collider, BothCollider):
                    # Compared without stalling: each step's probe is read back 2 steps later.
                    steps_moved = c.stats["compared"]
                    collider.finish()
                    assert c.stats["compared"] == steps_moved + probe.latency_frames
                    assert c.stats["compared"] > 0 and c.stats["disagreements"] == 0
            assert np.linalg.norm(ends[0] - ends[1]) < WALK_TOL_M, (eye, ends)
            if len(ends) == 3:
                assert ends[0].tobytes() == ends[2].tobytes()  # "both" moves with the rays
    finally:
        probe.release()


def test_object_under_crosshair_with_latency(ctx):
    from archwalk.probe.idprobe import IdProbe

    scene = simple_scene()
    probe = IdProbe(ctx, scene, resolution=16, ring=3)
    try:
        o = scene.origin_m
        at_post = Camera(position_m=o + [0.4, 1.5, 0.0], yaw_deg=0.0)
        at_wall = Camera(position_m=o + [-2.0, 1.5, 0.0], yaw_deg=0.0)
        at_sky = Camera(position_m=o + [0.0, 1.5, 0.0], yaw_deg=0.0, pitch_deg=80.0)
        assert probe.latency_frames == 2
        seen = [probe.object_under_crosshair(cam) for cam in
                (at_post, at_wall, at_sky, at_post, at_post)]
        # Each answer is the view of two frames before.
        assert seen == [None, None, "post", "wall", None]
        index, distance = probe.pick(at_wall)
        assert scene.objects[index].name == "wall" and distance == pytest.approx(5.0, abs=0.01)
    finally:
        probe.release()


def test_idbuffer_fly_up_stops_under_the_ceiling(ctx, house):
    from archwalk.probe.idprobe import IdProbe
    from archwalk.probe.sync_collider import IdProbeCollider

    desc, scene, caster = house
    ceiling = desc["levels"][0]["ceiling_y"]
    probe = IdProbe(ctx, scene, resolution=16)
    try:
        c = Controller(WalkOptions(mode="fly"), IdProbeCollider(probe), eye_m=(-3.0, 1.7, 2.0),
                       origin_m=scene.origin_m)
        for _ in range(30):
            c.update(FrameInput(frame_s=1 / 30, up=1.0))
        head = c.eye_m[1] - 1.7 + 1.8
        assert ceiling - 0.02 <= head <= ceiling
        assert scene.objects[c.stats["blocked_by"]].name == "Ceiling_Ground"
    finally:
        probe.release()
