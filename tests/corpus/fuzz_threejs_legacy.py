"""Valid three.js legacy files that the fuzz tests mutate: a JSON Model format 3 (``.js``) whose
face stream uses most of the type bits, and a JSON Scene format 3.2 that places it (external
url) and an embedded copy with position/rotation, quaternion, matrix and nested children, with
scene materials and a texture.  `legacy_bases(png)` -> {format: (file loaded, {name: bytes},
the loaded file's JSON document)}."""

from __future__ import annotations

import json

MODEL = {
    "metadata": {"formatVersion": 3.1, "generatedBy": "fuzz"},
    "scale": 1.0,
    "materials": [{"DbgName": "wall", "colorDiffuse": [0.8, 0.8, 0.8], "transparency": 1.0},
                  {"DbgName": "wood", "colorDiffuse": [1, 1, 1], "mapDiffuse": "tex.png",
                   "mapDiffuseRepeat": [2, 2], "mapDiffuseOffset": [0.5, 0],
                   "shading": "phong", "specularCoef": 20, "doubleSided": True}],
    "vertices": [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5, 1.5, 0],
    "normals": [0, 0, 1, 0, 0.1, 0.99],
    "colors": [0xFF0000, 0x00FF00],
    "uvs": [[0, 0, 1, 0, 1, 1, 0, 1], [0.5, 0.5]],
    # a quad: material, face-vertex uvs (2 layers), vertex normals, vertex colours (type 171);
    # a triangle: material, face uv, face normal, face colour (type 86)
    "faces": [171, 0, 1, 2, 3, 1, 0, 1, 2, 3, 0, 0, 0, 0, 0, 0, 1, 1, 0, 1, 0, 1,
              86, 3, 2, 4, 0, 0, 0, 1, 1],
}

SCENE = {
    "metadata": {"formatVersion": 3.2, "type": "scene", "generatedBy": "fuzz"},
    "urlBaseType": "relativeToScene",
    "objects": {
        "house": {"geometry": "geo_model", "material": "", "position": [1, 0, 0],
                  "rotation": [0, 1.5707963, 0], "scale": [2, 2, 2], "visible": True,
                  "children": {"porch": {"geometry": "geo_embedded", "material": "painted",
                                         "quaternion": [0, 0.7071068, 0, 0.7071068],
                                         "position": [0, 0, 3], "doubleSided": True}}},
        "shed": {"geometry": "geo_embedded", "material": "faces",
                 "matrix": [1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        "Camera": {"type": "PerspectiveCamera", "fov": 50, "position": [0, 1.7, 10],
                   "target": [0, 1.7, 0]},
        "sun": {"type": "DirectionalLight", "direction": [0, 1, 1], "color": 0xFFFFFF},
    },
    "geometries": {"geo_model": {"type": "ascii", "url": "model.js"},
                   "geo_embedded": {"type": "embedded", "id": "emb"}},
    "embeds": {"emb": {key: value for key, value in MODEL.items() if key != "metadata"}},
    "textures": {"tex": {"url": "tex.png", "repeat": [2, 1], "offset": [0, 0.5],
                         "wrap": ["repeat", "mirror"]}},
    "materials": {
        "painted": {"type": "MeshPhongMaterial", "parameters": {"color": 0xCC8844,
                                                               "opacity": 0.5, "map": "tex",
                                                               "shininess": 30}},
        "plain": {"type": "MeshLambertMaterial", "parameters": {"color": 0x888888,
                                                               "side": "double"}},
        "faces": {"type": "MeshFaceMaterial", "parameters": {"materials": ["plain", "painted"]}},
    },
    "transform": {"position": [0, 0, 0], "rotation": [0, 0, 0], "scale": [1, 1, 1]},
    "defaults": {"bgcolor": [0, 0, 0], "bgalpha": 1, "camera": "Camera"},
}


def legacy_bases(png: bytes) -> dict:
    model = json.dumps(MODEL).encode()
    return {
        "threejs3": ("model.js", {"model.js": model, "tex.png": png}, MODEL),
        "threejs3_scene": ("scene.json", {"scene.json": json.dumps(SCENE).encode(),
                                          "model.js": model, "tex.png": png}, SCENE),
    }
