"""Read time of a ~500k-triangle GLB (normals + uvs): archwalk.loaders.gltf vs trimesh.load."""
import os, tempfile, statistics, sys, time
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import trimesh
from archwalk.loaders import gltf

parts = []
for k in range(4):
    s = trimesh.creation.icosphere(subdivisions=[7, 6, 6, 5][k])
    s.apply_translation([3 * k, 0, 0])
    parts.append(s)
mesh = trimesh.util.concatenate(parts)
uv = (mesh.vertices[:, :2] + 1) / 2
mesh.visual = trimesh.visual.TextureVisuals(uv=uv)
_ = mesh.vertex_normals
scene = trimesh.Scene()
rot = trimesh.transformations.rotation_matrix(0.3, [0, 1, 0])
rot[:3, 3] = [100.0, 2.0, -50.0]
scene.add_geometry(mesh, node_name="spheres", transform=rot)  # a real node transform
path = os.path.join(tempfile.gettempdir(), "archwalk_bench_500k.glb")
scene.export(path, include_normals=True)
print(f"{len(mesh.faces)} triangles, {len(mesh.vertices)} vertices")

def best(fn, n=11):
    times = []
    for _ in range(n):
        t = time.perf_counter(); fn(); times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)

raw = gltf.read(path, None)
p = raw.objects[0].primitives[0]
print("read:", p.positions.shape, p.indices.shape, None if p.normals is None else p.normals.shape,
      None if p.uvs is None else p.uvs.shape)
ours = best(lambda: gltf.read(path, None))
theirs = best(lambda: trimesh.load(path, force="scene"))
print(f"archwalk gltf.read  median {ours[0]*1000:.1f} ms  (min {ours[1]*1000:.1f})")
print(f"trimesh.load        median {theirs[0]*1000:.1f} ms  (min {theirs[1]*1000:.1f})")
print(f"ratio ours/trimesh  {ours[0]/theirs[0]:.2f}")
