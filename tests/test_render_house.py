"""The bundled sample house (assets/house.glb + house.json): head-on walls, default view, CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.walk.raycast import RayCaster

W, H = 160, 120


@pytest.fixture(scope="module")
def house(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    path = repo_root / "assets" / "house.glb"
    scene = load_scene(str(path), LoadOptions(use_cache=False))
    facts = json.loads((repo_root / "assets" / "house.json").read_text())
    return scene, facts


@pytest.fixture(scope="module")
def renderer(house):
    ctx = imgcheck.offscreen_context()
    r = Renderer(ctx, RenderOptions())
    r.set_scene(house[0])
    yield r
    r.release()
    ctx.release()


def _views():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return json.loads((root / "assets" / "house.json").read_text())["head_on_views"]


@pytest.mark.parametrize("view", _views(), ids=lambda v: v["object"])
def test_head_on_wall_shows_its_material_and_id(house, renderer, view):
    scene, _ = house
    eye, target = np.array(view["eye"], float), np.array(view["target"], float)
    cam = Camera.look_at(eye, target, fov_y_deg=view["fov_y_deg"])
    renderer.render(cam, (W, H))
    ids, albedo, beauty = renderer.read_aov("id"), renderer.read_aov("albedo"), renderer.read_aov("beauty")
    cy, cx = H // 2, W // 2
    centre_id = int(ids[cy, cx])
    assert centre_id > 0 and scene.objects[centre_id - 1].name == view["object"], \
        imgcheck.write_failure_images(f"house_{view['object']}_id", beauty)
    assert renderer.object_at(cx, cy) == centre_id - 1
    colour = np.array(view["base_color_linear"][:3])
    patch = (slice(cy - 3, cy + 3), slice(cx - 3, cx + 3))
    imgcheck.assert_close(albedo[patch], imgcheck.srgb_encode(colour) * 255, 1.0,
                          f"house_{view['object']}_albedo")
    # lit colour: the wall faces the camera -> the analytic sun + sky term, with the sun term
    # only where an exact ray from the wall towards the sun reaches the sky (interior walls lie
    # in the shadow of the house); a flat wall's centre is unoccluded, so AO is 1 there
    normal = (eye - target) / np.linalg.norm(eye - target)
    sun = sun_direction(RenderOptions().sun_azimuth_deg, RenderOptions().sun_elevation_deg)
    wall_point = scene.to_scene_frame(eye) + (target - eye) / np.linalg.norm(target - eye) * (
        float(renderer.read_aov("depth")[cy, cx]) / max(1e-9, float(
            np.dot((target - eye) / np.linalg.norm(target - eye), cam.forward()))))
    sunlit = RayCaster.from_scene(scene).cast(wall_point + normal * 1e-3, sun) is None
    albedo_lin = imgcheck.gbuffer_albedo(colour)
    radiance = albedo_lin * (imgcheck.sun_radiance(sun[1]) * sunlit * max(float(normal @ sun), 0.0)
                             + imgcheck.ambient(normal, sun[1]))
    expected = imgcheck.to_display(radiance)
    imgcheck.assert_close(beauty[patch], expected, 2.0, f"house_{view['object']}_beauty")
    depth = renderer.read_aov("depth")[cy, cx]
    assert abs(depth - np.linalg.norm(target - eye)) < 0.02


def test_default_view_sees_the_house_front(house, renderer):
    from archwalk.views import default_exterior_camera

    scene, facts = house
    cam = default_exterior_camera(scene)
    stats = renderer.render(cam, (W, H))
    # the house has glass (composited by lighting, which also tone-maps); the shadow map may
    # be cached from an earlier frame of this renderer
    assert [p for p in stats.passes_run if p != "shadow_map"] == [
        "gbuffer", "glass", "ssao", "ssao_blur", "lighting", "fxaa"]
    assert "shadow_map" in stats.passes_run or \
        stats.passes_skipped["shadow_map"].startswith("cached")
    ids = renderer.read_aov("id")
    names = {scene.objects[i - 1].name for i in np.unique(ids) if i > 0}
    # standing in the garden south of the house, looking level at the south facade and roof
    assert facts["bounds"]["min"][2] < cam.position_m[2] < facts["bounds"]["max"][2]
    assert {"Wall_Ext_South", "Roof_South", "Ground_Garden"} <= names
    # the whole house is in view: sky in the top corners and along the top row, ground below
    assert ids[0, 0] == 0 and ids[0, -1] == 0 and np.all(ids[0] == 0)
    assert np.all(ids[-1] > 0)
    south = [i + 1 for i, o in enumerate(scene.objects) if o.name == "Wall_Ext_South"][0]
    cols = np.nonzero(np.any(ids == south, axis=0))[0]
    assert cols.min() > 0 and cols.max() < W - 1             # the facade is not cut off
    assert abs((cols.min() + cols.max()) / 2 - W / 2) < 3      # and centred


def test_render_command_on_the_house(repo_root, subprocess_env, tmp_path):
    out = tmp_path / "house.png"
    proc = subprocess.run([sys.executable, "-m", "archwalk", "render", str(repo_root / "assets" / "house.glb"),
                           "-o", str(out), "--size", "320x240", "--stats"],
                          env=subprocess_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout)
    assert stats["size"] == [320, 240] and stats["triangles"] > 0 and stats["draw_calls"] > 0
    assert set(stats["pass_ms"]) == set(stats["passes_run"])
    from PIL import Image

    img = Image.open(out)
    assert img.size == (320, 240) and img.mode == "RGB"
    arr = np.asarray(img)
    assert arr[0].mean(axis=0)[2] > arr[0].mean(axis=0)[0]      # sky on top
    assert arr.std() > 10                                        # not a blank image
