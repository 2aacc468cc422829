"""Bad-input corpus cases of the three.js legacy formats (JSON Model format 3 ``.js``, JSON Scene
format 3.2): broken face streams, hostile numbers, files outside the scene's folder, and a
reuse bomb.  `legacy_cases(root, write) -> list[Case]` (see make_corpus.py for the driver)."""

from __future__ import annotations

import json

if __package__:  # imported as corpus.corpus_threejs_legacy (tests/ on sys.path)
    from .corpus_gltf import Case
else:  # make_corpus.py run as a script puts this folder on sys.path
    from corpus_gltf import Case

MODEL = {"metadata": {"formatVersion": 3.1, "generatedBy": "corpus"},
         "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0], "normals": [0, 0, 1],
         "uvs": [[0, 0, 1, 0, 0, 1, 1, 1]], "faces": [41, 0, 1, 3, 2, 0, 1, 3, 2, 0, 0, 0, 0],
         "materials": [{"DbgName": "wall", "colorDiffuse": [0.8, 0.8, 0.8]}]}


def _scene(geometries: dict, objects: dict, embeds: dict | None = None) -> dict:
    return {"metadata": {"formatVersion": 3.2, "type": "scene"}, "geometries": geometries,
            "objects": objects, "embeds": embeds or {}}


def legacy_cases(root: str, write) -> list[Case]:
    cases = []

    def add(rel, doc, expect, why, match=None, render=False, text=None):
        write(root, rel, text if text is not None else json.dumps(doc))
        cases.append(Case(rel, expect, why, match, render))

    def model(**changes):
        return {**MODEL, **changes}

    add("threejs3/valid_reference.js", MODEL, "ok",
        "the unmodified base (a quad with uvs and vertex normals): the cases below fail for "
        "their mutation only")
    add("threejs3/face_stream_truncated.js", model(faces=MODEL["faces"][:-2]), "error",
        "the last face needs 13 integers, 11 are left", "ends inside face 0", True)
    add("threejs3/face_index_out_of_range.js", model(faces=[0, 0, 1, 7]), "error",
        "a triangle names vertex 7 of 4", "vertex 7")
    add("threejs3/face_type_unknown_bits.js", model(faces=[512, 0, 1, 2]), "error",
        "bits above 7 are not part of format 3: the rest of the stream cannot be framed",
        "bits above 7")
    add("threejs3/faces_not_integers.js", model(faces=[0, 0, 1, 2.5]), "error",
        "a fractional index", "integers only")
    add("threejs3/nan_vertex.json", None, "error", "NaN is not a coordinate (Python's JSON "
        "parser accepts the literal)", "nan",
        text=json.dumps(model(vertices=[0, 0, 0, 1, float("nan"), 0, 0, 1, 0, 1, 1, 0])))
    add("threejs3/zero_scale.js", model(scale=0), "error",
        "JSONLoader divides by scale: 0 gives infinite coordinates", "scale")
    add("threejs3/texture_passwd.js",
        model(materials=[{"DbgName": "m", "mapDiffuse": "../../../../etc/passwd"}]), "warn",
        "texture paths leaving the folder are refused: the colour with a warning", "passwd")
    add("threejs3/morph_and_bones.js",
        model(morphTargets=[{"name": "m", "vertices": [0] * 12}], bones=[{"parent": -1}]),
        "warn", "animation data is ignored: the rest pose is shown", "rest pose")
    tri = {k: v for k, v in MODEL.items() if k != "metadata"}
    add("threejs3/scene_model_passwd.json",
        _scene({"e": {"type": "embedded", "id": "e"},
                "p": {"type": "ascii", "url": "../../../../etc/passwd"}},
               {"a": {"geometry": "e"}, "b": {"geometry": "p"}}, {"e": tri}),
        "warn", "a model url leaving the folder is never opened; the rest of the scene shows",
        "leave the model's folder")
    add("threejs3/scene_model_remote.json",
        _scene({"e": {"type": "embedded", "id": "e"},
                "r": {"type": "ascii", "url": "https://example.invalid/house.js"}},
               {"a": {"geometry": "e"}, "b": {"geometry": "r"}}, {"e": tri}),
        "warn", "remote model urls are never fetched", "remote")
    add("threejs3/scene_missing_geometry.json",
        _scene({}, {"a": {"geometry": "nope"}}), "error",
        "an object names a geometry the scene does not define", "nope")
    bomb = {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0], "faces": [0, 0, 1, 2] * 12000}
    add("threejs3/scene_reuse_bomb.json",
        _scene({"g": {"type": "embedded", "id": "g"}},
               {f"o{i}": {"geometry": "g"} for i in range(1000)}, {"g": bomb}), "error",
        "a 150 kB scene placing one 36000-corner model 1000 times (3.6e7 vertices): refused "
        "before copying", "more than")
    return cases
