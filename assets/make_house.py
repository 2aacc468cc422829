"""Generate archwalk's sample house: ``assets/house.glb`` and its description ``assets/house.json``.

    python assets/make_house.py [--out-dir DIR]

Deterministic: fixed seeds and fixed construction order, so a re-run writes byte-identical files
(``tests/test_house_asset.py`` checks it).  File frame: metres, +Y up, ground at y = 0, the front
door on the +Z side.  Every object is its own glTF node named after what it is (walls, steps,
posts, ...), with identity transforms (positions are baked); one empty node, ``spawn``, marks
where a visitor starts (eye height, looking at the front door).

house.json is written from the same data the geometry is built from; see `describe` for what
is in it.  Units "m", up "y", colours linear RGB.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

try:  # imported as archwalk.assets.make_house
    from . import house_textures
    from .house_garden import Garden
    from .house_parts import MATERIALS, r6
    from .house_plan import Building, LEVELS, head_on_views
except ImportError:  # run as a script: python assets/make_house.py
    import house_textures
    from house_garden import Garden
    from house_parts import MATERIALS, r6
    from house_plan import Building, LEVELS, head_on_views

HERE = os.path.dirname(os.path.abspath(__file__))
TEXTURES = {"grass": house_textures.grass, "wood": house_textures.wood, "tiles": house_textures.tiles}


def build():
    """(parts, description) of the whole model, parts in their node order."""
    building = Building().build()
    garden = Garden().build()
    parts = building.parts + garden.parts
    names = [p.name for p in parts]
    if len(set(names)) != len(names):
        dupes = sorted({n for n in names if names.count(n) > 1})
        raise RuntimeError(f"duplicate object names: {dupes}")
    return parts, {**building.desc, **garden.desc}


def spawn_matrix(eye, yaw_deg: float) -> np.ndarray:
    """Node matrix of the spawn marker: rotation about +Y taking local -Z to the view direction
    (yaw 0 looks along -Z, positive yaw turns towards +X), then translation to the eye."""
    a = math.radians(-yaw_deg)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = math.cos(a), math.sin(a), -math.sin(a), math.cos(a)
    m[:3, 3] = eye
    return m + 0.0  # no "-0.0" entries in the written matrix


def make_scene(parts, desc):
    """A trimesh Scene with one node per part plus the empty ``spawn`` node."""
    import trimesh
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    images = {key: fn() for key, fn in TEXTURES.items()}
    materials = {}
    for spec in MATERIALS.values():
        kw = dict(name=spec.name, baseColorFactor=list(spec.rgba8), metallicFactor=spec.metallic,
                  roughnessFactor=spec.roughness, alphaMode=spec.alpha_mode,
                  doubleSided=spec.double_sided)
        if spec.texture:
            kw["baseColorTexture"] = images[spec.texture]
        materials[spec.name] = PBRMaterial(**kw)
    scene = trimesh.Scene()
    for p in parts:
        m = p.mesh()
        mesh = trimesh.Trimesh(vertices=m.positions, faces=m.faces, vertex_normals=m.normals,
                               process=False,
                               visual=TextureVisuals(uv=m.uvs, material=materials[p.material]))
        scene.add_geometry(mesh, geom_name=p.name, node_name=p.name)
    sp = desc["spawn"]
    scene.graph.update(frame_from=scene.graph.base_frame, frame_to=sp["node"],
                       matrix=spawn_matrix(sp["eye"], sp["yaw_deg"]))
    return scene


def describe(parts, desc) -> dict:
    """The machine-readable description written to house.json."""
    lo = np.min([p.bounds()[0] for p in parts], axis=0)
    hi = np.max([p.bounds()[1] for p in parts], axis=0)
    objects = []
    for p in parts:
        plo, phi = p.bounds()
        objects.append({"name": p.name, "kind": p.kind, "material": p.material,
                        "triangles": int(sum(len(m.faces) for m in p.meshes)),
                        "min": r6(plo), "max": r6(phi)})
    materials = [{"name": s.name, "base_color_linear": r6(s.base_color), "alpha_mode": s.alpha_mode,
                  "double_sided": s.double_sided, "roughness": s.roughness, "metallic": s.metallic,
                  "texture": s.texture, "texture_tile_m": s.tile_m if s.texture else None}
                 for s in MATERIALS.values()]
    return {
        "format": "archwalk sample house description",
        "version": 1,
        "generator": "assets/make_house.py",
        "model": "house.glb",
        "units": "m",
        "up": "y",
        "front": "+z",
        "bounds": {"min": r6(lo), "max": r6(hi)},
        "triangles": int(sum(o["triangles"] for o in objects)),
        "levels": [{"level": lv["level"], "name": lv["name"], "y_top": r6(lv["y_top"]),
                    "ceiling_y": r6(lv["ceiling_y"])} for lv in LEVELS],
        "floors": desc["floors"],
        "spawn": desc["spawn"],
        "rooms": desc["rooms"],
        "walls": desc["walls"],
        "doors": desc["doors"],
        "windows": desc["windows"],
        "stairs": desc["stairs"],
        "railings": desc["railings"],
        "slabs": desc["slabs"],
        "roof": desc["roof"],
        "furniture": desc["furniture"],
        "ground": desc["ground"],
        "fence": desc["fence"],
        "trees": desc["trees"],
        "head_on_views": head_on_views(),
        "materials": materials,
        "objects": objects,
    }


def write(out_dir: str) -> tuple[str, str]:
    """Write house.glb and house.json into ``out_dir``; returns their paths."""
    parts, desc = build()
    glb = make_scene(parts, desc).export(file_type="glb")
    text = json.dumps(describe(parts, desc), indent=1) + "\n"
    os.makedirs(out_dir, exist_ok=True)
    glb_path = os.path.join(out_dir, "house.glb")
    json_path = os.path.join(out_dir, "house.json")
    with open(glb_path, "wb") as f:
        f.write(glb)
    with open(json_path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    return glb_path, json_path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Generate the sample house (house.glb, house.json).")
    parser.add_argument("--out-dir", default=HERE, help="folder to write into (default: assets/)")
    args = parser.parse_args(argv)
    glb_path, json_path = write(args.out_dir)
    print(f"wrote {glb_path} ({os.path.getsize(glb_path)} bytes) and {json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
