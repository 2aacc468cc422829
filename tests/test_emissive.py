"""Emission (`Material.emissive_rgb`, `emissive_texture`): loaders, the cache, and the deferred
pipeline adding it to the lit colour, unaffected by shadows, SSAO or the sun.

Render references are analytic: a black-albedo surface reflects nothing, so its pixel is the
tone map of its emission alone, `imgcheck.to_display` (exposure, Narkowicz's ACES, sRGB, written
again in numpy from inc_color.glsl); a grey floor adds `imgcheck.shade` / `imgcheck.ambient`.
"""

from __future__ import annotations

import base64
import io
import json
import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.loaders import cache as scene_cache
from archwalk.loaders import gltf, obj, threejs
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import AlphaMode, Material, Texture

W, H = 64, 48
# the sun below the horizon: no sun term at all (the sky's night ambient stays, which a black
# albedo reflects as nothing)
NIGHT = {"sun_elevation_deg": -90.0, "exposure": 1.0}
LEVEL_TOL = 1.0    # 8-bit levels: the shader's sRGB curve is a fit within 0.008 of a level


def render(ctx, scene, camera, aovs=("beauty",), **opts):
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        r.render(camera, (W, H), aovs[0], extra_outputs=tuple(aovs[1:]))
        return {name: r.read_aov(name) for name in aovs}, r.graph.descs()
    finally:
        r.release()


def wall_scene(*materials):
    """A 40 m square wall 5 m ahead of a camera at the origin (fills the view), material 0."""
    return scene_of([("wall", [quad((0, 0, -5), (20, 0, 0), (0, 20, 0), 0)])], list(materials))


# -- loaders -----------------------------------------------------------------------------------
def _one_triangle_gltf(tmp_path, material: dict, extensions_used=()) -> str:
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "name": "lamp"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 3,
                          "min": [0, 0, 0], "max": [1, 1, 0]}],
           "bufferViews": [{"buffer": 0, "byteLength": len(positions)}],
           "buffers": [{"byteLength": len(positions), "uri": "data:application/octet-stream;"
                        "base64," + base64.b64encode(positions).decode()}],
           "materials": [material]}
    if extensions_used:
        doc["extensionsUsed"] = list(extensions_used)
    path = tmp_path / "lamp.gltf"
    # allow_nan: the file may hold NaN, as a broken exporter's would
    path.write_text(json.dumps(doc, allow_nan=True))
    return str(path)


def test_gltf_emissive_factor_times_strength(tmp_path):
    path = _one_triangle_gltf(tmp_path, {
        "emissiveFactor": [0.5, 0.25, 1.0],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}},
        ["KHR_materials_emissive_strength"])
    raw = gltf.read(path)
    assert raw.materials[0].emissive_rgb == (2.0, 1.0, 4.0)
    assert raw.warnings == []


def test_gltf_without_emission_is_black(tmp_path):
    raw = gltf.read(_one_triangle_gltf(tmp_path, {"name": "plain"}))
    assert raw.materials[0].emissive_rgb == (0.0, 0.0, 0.0)
    assert not raw.materials[0].emissive


@pytest.mark.parametrize("factor", [[1, 1], [1, 1, 1, 1], ["1", 0, 0], [math.nan, 0, 0],
                                    [-1, 0, 0], "red", {"r": 1}, [True, 0, 0]])
def test_gltf_bad_emissive_factor_is_one_warning_and_black(tmp_path, factor):
    raw = gltf.read(_one_triangle_gltf(tmp_path, {"emissiveFactor": factor}))
    assert raw.materials[0].emissive_rgb == (0.0, 0.0, 0.0)
    assert len([w for w in raw.warnings if "emissiveFactor" in w]) == 1


@pytest.mark.parametrize("strength", [-2.0, math.nan, math.inf, "4", None, [4]])
def test_gltf_bad_emissive_strength_is_one_warning_and_1(tmp_path, strength):
    raw = gltf.read(_one_triangle_gltf(tmp_path, {
        "emissiveFactor": [0.5, 0.25, 1.0],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}}))
    assert raw.materials[0].emissive_rgb == (0.5, 0.25, 1.0)
    assert len([w for w in raw.warnings if "emissiveStrength" in w]) == 1


def _png_uri(rgb) -> str:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(np.full((2, 2, 3), rgb, np.uint8)).save(out, format="PNG")
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()


def _with_textures(path: str, **material_fields) -> str:
    """The one-triangle file with uvs, two one-colour images and ``material_fields``."""
    doc = json.loads(open(path).read())
    uvs = np.array([[0, 0], [1, 0], [0, 1]], np.float32).tobytes()
    old = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    doc["buffers"][0] = {"byteLength": len(old) + len(uvs), "uri": "data:application/"
                         "octet-stream;base64," + base64.b64encode(old + uvs).decode()}
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(old), "byteLength": len(uvs)})
    doc["accessors"].append({"bufferView": 1, "componentType": 5126, "type": "VEC2",
                             "count": 3})
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 1
    doc["images"] = [{"uri": _png_uri((10, 20, 30))}, {"uri": _png_uri((255, 128, 0))}]
    doc["textures"] = [{"source": 0}, {"source": 1}]
    doc["materials"][0].update(material_fields)
    doc["extensionsUsed"] = ["KHR_texture_transform"]
    with open(path, "w") as fh:
        json.dump(doc, fh)
    return path


def test_gltf_emissive_texture_alone_is_read(tmp_path):
    path = _with_textures(_one_triangle_gltf(tmp_path, {}), emissiveFactor=[1, 1, 1],
                          emissiveTexture={"index": 1})
    raw = gltf.read(path)
    mat = raw.materials[0]
    assert raw.warnings == []
    assert tuple(mat.emissive_texture.rgba[0, 0]) == (255, 128, 0, 255)
    assert mat.base_color_texture is None


def test_gltf_emissive_texture_on_other_uvs_is_dropped_with_a_warning(tmp_path):
    shifted = {"extensions": {"KHR_texture_transform": {"offset": [0.5, 0]}}}
    path = _with_textures(_one_triangle_gltf(tmp_path, {}), emissiveFactor=[1, 1, 1],
                          pbrMetallicRoughness={"baseColorTexture": {"index": 0}},
                          emissiveTexture={"index": 1, **shifted})
    raw = gltf.read(path)
    mat = raw.materials[0]
    assert mat.emissive_texture is None and mat.base_color_texture is not None
    assert mat.emissive_rgb == (1.0, 1.0, 1.0)
    assert len([w for w in raw.warnings if "emissive texture uses other uvs" in w]) == 1


@pytest.mark.parametrize("info", ["tex", {"index": 7}, {"texCoord": 0}])
def test_gltf_bad_emissive_texture_reference_is_a_warning(tmp_path, info):
    path = _with_textures(_one_triangle_gltf(tmp_path, {}), emissiveFactor=[1, 1, 1],
                          emissiveTexture=info)
    raw = gltf.read(path)
    assert raw.materials[0].emissive_rgb == (1.0, 1.0, 1.0)
    assert raw.materials[0].emissive_texture is None
    assert len([w for w in raw.warnings if "without the texture" in w]) == 1


def test_obj_ke_is_srgb_decoded_emission(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl lamp\nKd 0 0 0\nKe 1 0.5 2\nnewmtl plain\nKd 1 1 1\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                    "usemtl lamp\nf 1 2 3\nusemtl plain\nf 2 4 3\n")
    raw = obj.read(str(tmp_path / "m.obj"))
    by_name = {m.name: m for m in raw.materials}
    expected_half = ((0.5 + 0.055) / 1.055) ** 2.4       # IEC 61966-2-1
    expected_two = ((2.0 + 0.055) / 1.055) ** 2.4        # the same curve continued above 1
    assert by_name["lamp"].emissive_rgb == pytest.approx((1.0, expected_half, expected_two),
                                                         rel=1e-12)
    assert by_name["plain"].emissive_rgb == (0.0, 0.0, 0.0)


def test_obj_negative_ke_is_a_warning(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl lamp\nKe -1 0 0\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl lamp\n"
                                    "f 1 2 3\n")
    raw = obj.read(str(tmp_path / "m.obj"))
    assert raw.materials[0].emissive_rgb == (0.0, 0.0, 0.0)
    assert len([w for w in raw.warnings if "Ke -1 0 0" in w]) == 1


def test_obj_map_ke_alone_is_the_image(tmp_path):
    from PIL import Image

    Image.fromarray(np.full((2, 2, 3), (255, 128, 0), np.uint8)).save(tmp_path / "glow.png")
    (tmp_path / "m.mtl").write_text("newmtl lamp\nmap_Ke glow.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\n"
                                    "vt 0 1\nusemtl lamp\nf 1/1 2/2 3/3\n")
    raw = obj.read(str(tmp_path / "m.obj"))
    mat = raw.materials[0]
    assert mat.emissive_rgb == (1.0, 1.0, 1.0)
    assert mat.emissive_texture is not None
    assert tuple(mat.emissive_texture.rgba[0, 0]) == (255, 128, 0, 255)


def test_threejs_emissive_hex_and_intensity(tmp_path):
    doc = {"metadata": {"version": 4.5, "type": "Object"},
           "geometries": [{"uuid": "g", "type": "BufferGeometry", "data": {"attributes": {
               "position": {"itemSize": 3, "type": "Float32Array",
                            "array": [0, 0, 0, 1, 0, 0, 0, 1, 0]}}}}],
           "materials": [{"uuid": "m", "type": "MeshStandardMaterial", "name": "red",
                          "emissive": 0xFF0000, "emissiveIntensity": 3},
                         {"uuid": "n", "type": "MeshStandardMaterial", "name": "half",
                          "emissive": 0x008000}],
           "object": {"uuid": "s", "type": "Scene", "children": [
               {"uuid": "a", "type": "Mesh", "name": "a", "geometry": "g", "material": "m"},
               {"uuid": "b", "type": "Mesh", "name": "b", "geometry": "g", "material": "n"}]}}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc))
    raw = threejs.read(str(path))
    by_name = {m.name: m for m in raw.materials}
    assert by_name["red"].emissive_rgb == (3.0, 0.0, 0.0)
    g = 128 / 255.0
    assert by_name["half"].emissive_rgb == pytest.approx(
        (0.0, ((g + 0.055) / 1.055) ** 2.4, 0.0), rel=1e-12)


def test_cache_keeps_emission_and_refuses_an_older_entry(tmp_path):
    glow = Texture("glow", np.full((2, 2, 4), 200, np.uint8))
    scene = wall_scene(Material("lamp", (0, 0, 0, 1), emissive_rgb=(2.0, 1.0, 4.0),
                                emissive_texture=glow))
    scene_cache.store("emission-entry", scene)
    back = scene_cache.load("emission-entry")
    assert back.materials[0].emissive_rgb == (2.0, 1.0, 4.0)
    np.testing.assert_array_equal(back.materials[0].emissive_texture.rgba, glow.rgba)
    # an entry written before emission existed (format 2) is dropped, not read as black
    path = scene_cache.entry_path("emission-entry")
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    meta = json.loads(arrays["meta"].tobytes().decode())
    assert meta["version"] == scene_cache.CACHE_FORMAT_VERSION >= 3
    meta["version"] = 2
    for m in meta["materials"]:
        m.pop("emissive_rgb")
        m.pop("emissive_texture")
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    assert scene_cache.load("emission-entry") is None


# -- rendering ---------------------------------------------------------------------------------
EMISSION = np.array([0.5, 0.25, 1.0])


def test_emissive_wall_is_its_tone_mapped_emission(ctx):
    out, descs = render(ctx, wall_scene(Material("lamp", (0, 0, 0, 1),
                                                 emissive_rgb=tuple(EMISSION))),
                        Camera(position_m=[0, 0, 0]), aovs=("beauty", "id"), **NIGHT)
    imgcheck.assert_close(out["beauty"], imgcheck.to_display(EMISSION), LEVEL_TOL,
                          "emissive_wall")
    # the id target is still the object's id (the emissive target is attached after it)
    imgcheck.assert_true(bool(np.all(out["id"] == 1)), "id AOV changed", "emissive_wall_id",
                         out["id"])
    assert "emissive" in descs


def test_black_wall_without_emission_is_black_and_declares_no_target(ctx):
    out, descs = render(ctx, wall_scene(Material("plain", (0, 0, 0, 1))),
                        Camera(position_m=[0, 0, 0]), **NIGHT)
    imgcheck.assert_close(out["beauty"], 0, 0, "black_wall")
    assert "emissive" not in descs       # no emission: the G-buffer has no extra target


def test_emissive_texture_multiplies_the_emission(ctx):
    texel = np.array([128, 64, 255], np.uint8)
    rgba = np.empty((4, 4, 4), np.uint8)
    rgba[..., :3], rgba[..., 3] = texel, 255
    material = Material("sign", (0, 0, 0, 1), emissive_rgb=(2.0, 2.0, 1.0),
                        emissive_texture=Texture("glow", rgba))
    out, _ = render(ctx, wall_scene(material), Camera(position_m=[0, 0, 0]), **NIGHT)
    expected = imgcheck.to_display(np.array([2.0, 2.0, 1.0]) * imgcheck.srgb_decode(texel / 255))
    imgcheck.assert_close(out["beauty"], expected, LEVEL_TOL, "emissive_texture")


def test_emission_is_not_darkened_by_a_shadow(ctx):
    """A floor seen from above, the half x < 0 in the shadow of a roof above the camera; the
    sun in the east (azimuth 90), 60 degrees high.  Black floor: the same emission in shadow and
    in sun.  Grey floor: each half is its own analytic lit value plus the emission."""
    elevation = 60.0
    sun = sun_direction(90.0, elevation)
    roof_height_m = 3.0
    # the roof's edge is placed so that its shadow's edge on the floor is the line x = 0
    edge_x = roof_height_m * sun[0] / sun[1]
    roof = quad((edge_x - 20, roof_height_m, 0), (20, 0, 0), (0, 0, 20), 1)
    floor = quad((0, 0, 0), (20, 0, 0), (0, 0, -20), 0)
    camera = Camera(position_m=[0, 1.0, 0], yaw_deg=0.0, pitch_deg=-89.0)
    opts = {"sun_azimuth_deg": 90.0, "sun_elevation_deg": elevation, "exposure": 1.0,
            "ssao": False}
    cols = np.arange(W)
    shadowed, lit = cols < W // 2 - 8, cols >= W // 2 + 8     # clear of the penumbra
    roof_material = Material("roof", (0.5, 0.5, 0.5, 1), double_sided=True)

    black = Material("black", (0, 0, 0, 1), emissive_rgb=tuple(EMISSION))
    out, _ = render(ctx, scene_of([("floor", [floor]), ("roof", [roof])],
                                  [black, roof_material]), camera, **opts)
    imgcheck.assert_close(out["beauty"], imgcheck.to_display(EMISSION), LEVEL_TOL,
                          "emission_in_shadow_black_floor")

    grey = 0.5
    albedo = imgcheck.gbuffer_albedo(np.full(3, grey))
    in_shadow = albedo * imgcheck.ambient(np.array([0, 1.0, 0]), sun[1])
    in_sun = imgcheck.shade(albedo, [0, 1.0, 0], sun)
    for emission, label in ((np.zeros(3), "no_emission"), (EMISSION, "emission")):
        floor_material = Material("grey", (grey, grey, grey, 1), emissive_rgb=tuple(emission))
        out, _ = render(ctx, scene_of([("floor", [floor]), ("roof", [roof])],
                                      [floor_material, roof_material]), camera, **opts)
        beauty = out["beauty"]
        imgcheck.assert_close(beauty[:, shadowed], imgcheck.to_display(in_shadow + emission),
                              1.5, f"grey_floor_shadow_{label}")
        imgcheck.assert_close(beauty[:, lit], imgcheck.to_display(in_sun + emission), 1.5,
                              f"grey_floor_sun_{label}")
    assert imgcheck.to_display(in_shadow).max() < imgcheck.to_display(in_sun).min() - 20


def test_emissive_glass_adds_its_emission_times_its_opacity(ctx):
    opacity = 0.5
    glass = Material("neon", (0, 0, 0, opacity), alpha_mode=AlphaMode.BLEND,
                     emissive_rgb=tuple(EMISSION))
    scene = scene_of([("wall", [quad((0, 0, -6), (20, 0, 0), (0, 20, 0), 0)]),
                      ("glass", [quad((0, 0, -5), (20, 0, 0), (0, 20, 0), 1)])],
                     [Material("black", (0, 0, 0, 1)), glass])
    out, descs = render(ctx, scene, Camera(position_m=[0, 0, 0]), **NIGHT)
    # glass_over holds the layer / GLASS_RANGE (4) in 8-bit sRGB: within a level there
    imgcheck.assert_close(out["beauty"], imgcheck.to_display(EMISSION * opacity), 2.0,
                          "emissive_glass")
    assert "emissive" not in descs      # only glass glows: the G-buffer needs no extra target


def test_threejs_legacy_color_emissive(tmp_path):
    doc = {"metadata": {"formatVersion": 3.1}, "scale": 1.0,
           "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0],
           # face type 2: a triangle with a material index
           "faces": [2, 0, 1, 2, 0],
           "materials": [{"DbgName": "lamp", "colorDiffuse": [0, 0, 0],
                          "colorEmissive": [1.0, 0.5, 0.0]}]}
    path = tmp_path / "model.js"
    path.write_text(json.dumps(doc))
    raw = threejs.read(str(path))        # format 3 goes to the legacy reader
    lamp = next(m for m in raw.materials if m.name == "lamp")
    assert lamp.emissive_rgb == pytest.approx((1.0, ((0.5 + 0.055) / 1.055) ** 2.4, 0.0),
                                              rel=1e-12)
