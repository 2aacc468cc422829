"""Valid compressed glTF files (a small grid, .gltf + .bin) that the fuzz tests mutate:
KHR_draco_mesh_compression (DracoPy's encoder) and EXT_meshopt_compression with the OCTAHEDRAL
filter (meshopt's encoder).  Each is built only when its package is installed (the ``test``
extra installs both where wheels exist)."""

from __future__ import annotations

import importlib.util
import json

import numpy as np

# A 3 x 3 grid of 8 triangles in the z = 0 plane, normals +z.
_U, _V = np.meshgrid(np.arange(3.0), np.arange(3.0))
POSITIONS = np.stack([_U.ravel(), _V.ravel(), np.zeros(9)], 1).astype(np.float32)
NORMALS = np.tile(np.float32([0, 0, 1]), (9, 1))
TRIANGLES = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6],
                      [4, 5, 8], [4, 8, 7]], np.uint32)


def _doc(extension: str, buffers: list[dict], views: list[dict], accessors: list[dict],
         primitive: dict) -> dict:
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": "grid"}], "meshes": [{"primitives": [primitive]}],
            "accessors": accessors, "bufferViews": views, "buffers": buffers,
            "extensionsUsed": [extension], "extensionsRequired": [extension]}


def draco_files() -> tuple[dict, bytes]:
    """(glTF JSON, mesh.bin) of the grid as one Draco stream."""
    import DracoPy

    data = DracoPy.encode(POSITIONS.astype(np.float64), TRIANGLES, quantization_bits=12,
                          normals=NORMALS.astype(np.float64),
                          normal_quantization_bits=8, preserve_order=True)
    ids = {"POSITION": 0, "NORMAL": 1}
    for attribute in DracoPy.decode(data).attributes:
        name = {0: "POSITION", 1: "NORMAL"}.get(int(attribute["attribute_type"]))
        if name:
            ids[name] = int(attribute["unique_id"])
    doc = _doc("KHR_draco_mesh_compression",
               [{"uri": "mesh.bin", "byteLength": len(data)}],
               [{"buffer": 0, "byteLength": len(data)}],
               [{"componentType": 5126, "type": "VEC3", "count": 9},
                {"componentType": 5126, "type": "VEC3", "count": 9},
                {"componentType": 5125, "type": "SCALAR", "count": 24}],
               {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2,
                "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0,
                                                              "attributes": ids}}})
    return doc, data


def meshopt_files() -> tuple[dict, bytes]:
    """(glTF JSON, mesh.bin) of the grid with meshopt-compressed views: positions, OCTAHEDRAL
    normals (BYTE, KHR_mesh_quantization), TRIANGLES indices; the fallback buffer has no data."""
    import meshopt

    normals4 = np.concatenate([NORMALS, np.ones((9, 1), np.float32)], 1)
    parts = [(meshopt.encode_gltf_buffer(POSITIONS, "ATTRIBUTES"), 12, "ATTRIBUTES", None),
             (meshopt.encode_gltf_buffer(np.ascontiguousarray(
                 meshopt.encode_filter_oct(normals4, 4, 8)), "ATTRIBUTES"), 4, "ATTRIBUTES",
              "OCTAHEDRAL"),
             (meshopt.encode_gltf_buffer(TRIANGLES.ravel(), "TRIANGLES"), 4, "TRIANGLES", None)]
    data, views, fallback = bytearray(), [], 0
    for encoded, stride, mode, filter_ in parts:
        data += b"\0" * (-len(data) % 4)
        count = 24 if mode == "TRIANGLES" else 9
        ext = {"buffer": 0, "byteOffset": len(data), "byteLength": len(encoded),
               "byteStride": stride, "count": count, "mode": mode}
        if filter_:
            ext["filter"] = filter_
        view = {"buffer": 1, "byteOffset": fallback, "byteLength": count * stride,
                "extensions": {"EXT_meshopt_compression": ext}}
        if mode == "ATTRIBUTES":
            view["byteStride"] = stride
        views.append(view)
        data += encoded
        fallback += count * stride
    doc = _doc("EXT_meshopt_compression",
               [{"uri": "mesh.bin", "byteLength": len(data)},
                {"byteLength": fallback, "extensions": {"EXT_meshopt_compression":
                                                        {"fallback": True}}}],
               views,
               [{"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 9},
                {"bufferView": 1, "componentType": 5120, "type": "VEC3", "count": 9,
                 "normalized": True},
                {"bufferView": 2, "componentType": 5125, "type": "SCALAR", "count": 24}],
               {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2})
    doc["extensionsUsed"].append("KHR_mesh_quantization")
    return doc, bytes(data)


def compressed_bases() -> dict[str, tuple[str, dict[str, bytes], dict]]:
    """format -> (file loaded, {file name: bytes}, glTF JSON) for the installed decoders."""
    bases = {}
    for fmt, module, build in (("gltf_draco", "DracoPy", draco_files),
                               ("gltf_meshopt", "meshopt", meshopt_files)):
        if importlib.util.find_spec(module) is not None:
            doc, data = build()
            bases[fmt] = ("model.gltf", {"model.gltf": json.dumps(doc).encode(),
                                         "mesh.bin": data}, doc)
    return bases
