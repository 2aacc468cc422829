"""Generate a Blender-like OBJ (v/vt/vn, triangles and quads) and time archwalk's reader against
trimesh's OBJ loader on the same file (ratio = trimesh / archwalk)."""
import os, sys, time
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from archwalk.loaders import obj

def make(path, n_tris, quads=False, seed=0):
    rng = np.random.default_rng(seed)
    # grid of (k+1)^2 vertices, k^2 quads = 2k^2 triangles
    k = int(np.sqrt(n_tris / 2))
    xs, zs = np.meshgrid(np.arange(k + 1, dtype=float), np.arange(k + 1, dtype=float))
    y = rng.random(xs.shape) * 0.1
    v = np.stack([xs.ravel() * 0.37 + 0.123456, y.ravel(), zs.ravel() * 0.37 - 0.654321], 1)
    vt = np.stack([xs.ravel() / k, zs.ravel() / k], 1)
    vn = rng.normal(size=v.shape); vn /= np.linalg.norm(vn, axis=1, keepdims=True)
    idx = np.arange((k + 1) ** 2).reshape(k + 1, k + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    with open(path, "w") as fh:
        fh.write("# bench\nmtllib none.mtl\no Grid\n")
        fh.write("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in v))
        fh.write("".join(f"vt {x:.6f} {y:.6f}\n" for x, y in vt))
        fh.write("".join(f"vn {x:.4f} {y:.4f} {z:.4f}\n" for x, y, z in vn))
        fh.write("s 0\nusemtl Mat\n")
        if quads:
            f = np.stack([a, b, c, d], 1) + 1
            fh.write("".join("f " + " ".join(f"{i}/{i}/{i}" for i in row) + "\n" for row in f.tolist()))
        else:
            f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + 1
            fh.write("".join(f"f {p}/{p}/{p} {q}/{q}/{q} {r}/{r}/{r}\n" for p, q, r in f.tolist()))
    return 2 * k * k

if __name__ == "__main__" and "--blender" not in sys.argv:
    n = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 500_000
    for quads in (False, True):
        path = f"/tmp/objbench/grid_{n}_{'quads' if quads else 'tris'}.obj"
        if not os.path.exists(path):
            make(path, n, quads)
        size = os.path.getsize(path) / 1e6
        t0, c0 = time.perf_counter(), time.process_time()
        scene = obj.read(path)
        t1, c1 = time.perf_counter(), time.process_time()
        tris = sum(len(p.indices) for o in scene.objects for p in o.primitives)
        line = (f"{'quads' if quads else 'tris '} {size:.0f} MB {tris} triangles: archwalk "
                f"{t1 - t0:.2f} s wall / {c1 - c0:.2f} s CPU")
        if "--trimesh" in sys.argv:
            import trimesh
            t2, c2 = time.perf_counter(), time.process_time()
            trimesh.load(path, process=False)
            t3, c3 = time.perf_counter(), time.process_time()
            line += (f"; trimesh {t3 - t2:.2f} s wall / {c3 - c2:.2f} s CPU; "
                     f"ratio trimesh/archwalk {(c3 - c2) / (c1 - c0):.1f}x (CPU)")
        print(line, flush=True)


def make_blender_like(path, n_quads=250_000, seed=1):
    """Quads and hexagon n-gons (two quads merged, Blender-style with collinear corners), 1000
    objects, a usemtl per object, distinct v/vt/vn indices, 6 decimals like Blender writes."""
    rng = np.random.default_rng(seed)
    k = int(np.sqrt(n_quads))
    xs, zs = np.meshgrid(np.arange(k + 1, dtype=float), np.arange(k + 1, dtype=float))
    v = np.stack([xs.ravel() * 0.37 + 512345.123456, rng.random(xs.size) * 0.1, zs.ravel() * 0.37 - 0.654321], 1)
    idx = np.arange((k + 1) ** 2).reshape(k + 1, k + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    lines = ["# Blender 3.4.1\nmtllib house.mtl\n"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in v]
    lines += [f"vn {x:.4f} {y:.4f} {z:.4f}\n" for x, y, z in rng.normal(size=(len(v) // 2, 3))]
    lines += [f"vt {x:.6f} {y:.6f}\n" for x, y in rng.random((len(v), 2))]
    nv, nn = len(v), len(v) // 2
    faces = []
    for r in range(k):
        c0 = 0
        while c0 < k:
            if c0 + 1 < k and (r + c0) % 10 == 0:  # a hexagon over two quads
                ring = [a[r, c0], a[r, c0 + 1], b[r, c0 + 1], c[r, c0 + 1], d[r, c0 + 1], d[r, c0]]
                c0 += 2
            else:
                ring = [a[r, c0], b[r, c0], c[r, c0], d[r, c0]]
                c0 += 1
            faces.append(ring)
    per_obj = max(1, len(faces) // 1000)
    tris = 0
    for i, ring in enumerate(faces):
        if i % per_obj == 0:
            lines.append(f"o Object_{i // per_obj:04d}\nusemtl Material_{(i // per_obj) % 37}\ns 0\n")
        n = (i * 7) % nn + 1
        lines.append("f " + " ".join(f"{p + 1}/{(p * 3) % nv + 1}/{n}" for p in ring) + "\n")
        tris += len(ring) - 2
    with open(path, "w") as fh:
        fh.write("".join(lines))
    return tris


if __name__ == "__main__" and "--blender" in sys.argv:
    import trimesh
    path = "/tmp/objbench/blender_like.obj"
    if not os.path.exists(path):
        make_blender_like(path)
    size = os.path.getsize(path) / 1e6
    t0, c0 = time.perf_counter(), time.process_time()
    scene = obj.read(path)
    t1, c1 = time.perf_counter(), time.process_time()
    tris = sum(len(p.indices) for o in scene.objects for p in o.primitives)
    print(f"blender-like {size:.0f} MB, {tris} triangles, {len(scene.objects)} objects: "
          f"archwalk {t1 - t0:.2f} s wall / {c1 - c0:.2f} s CPU", flush=True)
    if "--trimesh" in sys.argv:
        t2, c2 = time.perf_counter(), time.process_time()
        trimesh.load(path, process=False)
        t3, c3 = time.perf_counter(), time.process_time()
        print(f"  trimesh {t3 - t2:.2f} s wall / {c3 - c2:.2f} s CPU; ratio trimesh/archwalk "
              f"{(c3 - c2) / (c1 - c0):.1f}x (CPU)")
