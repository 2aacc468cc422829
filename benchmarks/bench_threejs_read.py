"""Read time of a ~500k-triangle three.js JSON scene (position+normal+uv+index)."""
import os, tempfile, json, statistics, sys, time
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import numpy as np, trimesh
from archwalk.loaders import threejs
parts = [trimesh.creation.icosphere(subdivisions=7 if k == 0 else 6).apply_translation([3 * k, 0, 0]) for k in range(3)]
m = trimesh.util.concatenate(parts)
v = m.vertices.astype(np.float32); n = m.vertex_normals.astype(np.float32); uv = ((v[:, :2] + 1) / 2)
geo = {"uuid": "g", "type": "BufferGeometry", "data": {"attributes": {
    "position": {"itemSize": 3, "type": "Float32Array", "array": v.ravel().tolist(), "normalized": False},
    "normal": {"itemSize": 3, "type": "Float32Array", "array": n.ravel().tolist(), "normalized": False},
    "uv": {"itemSize": 2, "type": "Float32Array", "array": uv.ravel().tolist(), "normalized": False}},
    "index": {"type": "Uint32Array", "array": m.faces.ravel().tolist()}}}
doc = {"metadata": {"version": 4.6, "type": "Object", "generator": "Object3D.toJSON"},
       "geometries": [geo], "materials": [{"uuid": "m", "type": "MeshStandardMaterial", "color": 16777215}],
       "object": {"uuid": "r", "type": "Scene", "matrix": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1],
                  "children": [{"uuid": "o", "type": "Mesh", "name": "s", "geometry": "g", "material": "m",
                                "matrix": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}]}}
path = os.path.join(tempfile.gettempdir(), "archwalk_bench_500k.json")
open(path, "w").write(json.dumps(doc))
import os
print(len(m.faces), "triangles;", os.path.getsize(path) // 1_000_000, "MB")
def med(fn, k=3):
    ts = []
    for _ in range(k):
        t = time.perf_counter(); fn(); ts.append(time.perf_counter() - t)
    return statistics.median(ts)
a = med(lambda: json.load(open(path)))
b = med(lambda: threejs.read(path, None))
print(f"json.load alone {a*1000:.0f} ms; threejs.read {b*1000:.0f} ms; ratio {b/a:.2f}")
