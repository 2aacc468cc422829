"""What bounce light sees of a scene (archwalk/gi/surfaces.py) and what archwalk/gi imports."""

from __future__ import annotations

import numpy as np

from archwalk.gi.bake import BakeSettings, bake
from archwalk.gi.lights import SunSky
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.scene import AlphaMode, Material, Texture

from imgcheck import quad, scene_of, srgb_decode
from test_import_graph import import_graph, imported_names, module_files


def test_glass_is_left_out_like_the_shadow_map_and_albedo_is_linear_base_colour():
    wall = Material("wall", base_color=(0.5, 0.25, 0.125, 1.0))
    glass = Material("glass", base_color=(0.6, 0.7, 0.8, 0.3), alpha_mode=AlphaMode.BLEND)
    cut = Material("cut", base_color=(1, 1, 1, 0.2), alpha_mode=AlphaMode.MASK, alpha_cutoff=0.5)
    tex = Material("tex", base_color=(1.0, 0.5, 1.0, 1.0),
                   base_color_texture=Texture("t", np.full((2, 2, 4), 128, np.uint8)))
    scene = scene_of([("w", [quad((0, 0, 0), (1, 0, 0), (0, 1, 0), 0)]),
                      ("g", [quad((0, 0, 1), (1, 0, 0), (0, 1, 0), 1)]),
                      ("c", [quad((0, 0, 2), (1, 0, 0), (0, 1, 0), 2)]),
                      ("t", [quad((0, 0, 3), (1, 0, 0), (0, 1, 0), 3)])], [wall, glass, cut, tex])
    ls = LightScene.from_scene(scene)
    assert ls.triangles.shape[0] == 4  # the wall's and the textured quad's two triangles each
    np.testing.assert_allclose(ls.triangles[:2, :, 2], 0.0)
    np.testing.assert_allclose(ls.triangles[2:, :, 2], 3.0)
    np.testing.assert_allclose(ls.albedo[0], (0.5, 0.25, 0.125))
    np.testing.assert_allclose(ls.albedo[2], np.array([1.0, 0.5, 1.0]) * srgb_decode(128 / 255))


def test_bake_reports_progress_in_chunks_up_to_one():
    from archwalk.walk.shapes import box_triangles

    tris = np.concatenate([box_triangles((-3, -0.1, -3), (3, 0, 3)),
                           box_triangles((-0.1, 0, -3), (0.1, 2, 3))])
    ls = LightScene(tris, np.full((len(tris), 3), 0.5))
    seen = []
    bake(ls, SunSky.from_sun(sun_direction(90, 40)),
         BakeSettings(spacing_m=1.0, rays_per_probe=32, bounces=2, chunk_probes=20),
         bounds=((-3, 0, -3), (3, 2, 3)), progress=lambda f, msg: seen.append(f))
    assert len(seen) >= 4 and seen == sorted(seen) and seen[-1] == 1.0


def test_bounce_light_never_imports_gl_the_window_or_the_renderer_beyond_its_sky_model():
    modules = module_files()
    graph = import_graph()
    for module in [m for m in graph if m.startswith("archwalk.gi")]:
        names = imported_names(modules[module], module)
        assert not [n for n in names if n.split(".")[0] in ("moderngl", "glfw", "imgui_bundle")]
        render = {m for m in graph[module] if m.startswith("archwalk.render")}
        assert render <= {"archwalk.render", "archwalk.render.sky"}, (module, render)
        assert not {m for m in graph[module] if m.startswith(("archwalk.app", "archwalk.probe"))}
