"""`archwalk bench` section ``scale``: loading real-size models — first load, cached load, the
normals, the collision BVH and peak memory — beside F3D on the same files.

Models: *estates*, the sample house subdivided to about 556 000 triangles (every primitive split
4^3-fold, the largest by area 4^4-fold) and placed in a grid 60 m apart, flattened to one mesh per
material, of 1 and 5 M triangles (``--quick``: 1 M; `benchmarks/bench_scale.py` adds 10 and 20
M), each written as GLB and OBJ, with and without vertex normals (generated once into the temp
folder).  Per file, each in a fresh process: *first load* (interpreter start, imports,
`load_scene` without the scene cache: read, normalise, normals), then the BVH build
(`RayCaster.from_scene`, after a warm-up build on a small scene so that numba's cache loading is
not counted) and the process's peak memory; *cached load* (a fresh process loading it again from
the scene cache); F3D (``pip install f3d``) as the wall time of a process that loads the file
and renders one 640x360 offscreen frame.  The normals rows time `weld_and_compute_normals` on the
1 M estate's primitives with the numpy reference and the compiled kernels, and their largest
difference.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from archwalk.bench.measure import row, spread

SECTION = "scale"
REFERENCE = ("F3D 4 (a process that loads the file and renders one offscreen frame); normals: "
             "the numpy reference implementation")
HOUSE_TRIANGLES = 556_000
SPACING_M = 60.0
SIZES_M = (1, 5)
FORMATS = ("glb", "obj")

F3D_SCRIPT = """
import sys
import f3d
f3d.Engine.autoload_plugins()
engine = f3d.Engine.create(True)
engine.window.size = (640, 360)
engine.scene.add(sys.argv[1])
engine.window.render_to_image().save(sys.argv[2])
"""

LOAD_SCRIPT = """
import json, resource, sys, time
t0 = time.perf_counter()
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
t1 = time.perf_counter()
scene = load_scene(sys.argv[1], LoadOptions(use_cache=sys.argv[2] == "cached"))
t2 = time.perf_counter()
out = {"import_s": t1 - t0, "load_s": t2 - t1, "triangles": scene.triangle_count,
       "load_end_epoch": time.time()}
if sys.argv[3] == "bvh":
    import numpy as np
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.warmup import _scene, _triangles
    RayCaster.from_scene(_scene(_triangles(70_000)))   # numba's cache loading, not timed
    t3 = time.perf_counter()
    RayCaster.from_scene(scene)
    out["bvh_s"] = time.perf_counter() - t3
# VmHWM, this process's own peak (ru_maxrss would include the parent's RSS at fork time)
with open("/proc/self/status") as fh:
    hwm = [line.split()[1] for line in fh if line.startswith("VmHWM:")]
out["peak_mb"] = (float(hwm[0]) if hwm else
                  resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024.0
print(json.dumps(out))
"""


def _subdivide(v, f, levels: int):
    import trimesh.remesh

    for _ in range(levels):
        v, f = trimesh.remesh.subdivide(v, f)
    return v, f


def big_house(target: int = HOUSE_TRIANGLES):
    """The sample house with its primitives subdivided to about ``target`` triangles:
    {material index: (positions (N,3) float64 file frame, indices (M,3) int64)}, one mesh per
    material.  Deterministic."""
    from archwalk.app.assets import sample_house_path
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    house = load_scene(sample_house_path(), LoadOptions(use_cache=False))
    prims = [p for _, p in house.primitives()]
    area = []
    for p in prims:
        t = p.positions[p.indices].astype(np.float64)
        area.append(float(np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]),
                                         axis=1).sum()))
    levels = [3] * len(prims)
    total = sum(p.triangle_count * 64 for p in prims)
    for i in np.argsort(area)[::-1]:
        if total >= target:
            break
        levels[i] = 4
        total += prims[i].triangle_count * (256 - 64)
    by_material: dict[int, list] = {}
    for p, lv in zip(prims, levels):
        v, f = _subdivide(p.positions.astype(np.float64) + house.origin_m,
                          p.indices.astype(np.int64), lv)
        by_material.setdefault(p.material, []).append((v, f))
    out = {}
    for material, parts in by_material.items():
        offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
        out[material] = (np.concatenate([v for v, _ in parts]),
                         np.concatenate([f + o for (_, f), o in zip(parts, offsets)]))
    return out, house.materials


def estate(house: dict, copies: int) -> dict:
    """``copies`` of ``house`` (from `big_house`) in a square grid ``SPACING_M`` apart, flattened
    per material: {material: (positions, indices)}."""
    side = math.ceil(math.sqrt(copies))
    shifts = [np.array([SPACING_M * (k % side), 0.0, SPACING_M * (k // side)])
              for k in range(copies)]
    out = {}
    for material, (v, f) in house.items():
        out[material] = (np.concatenate([v + s for s in shifts]),
                         np.concatenate([f + k * len(v) for k in range(copies)]))
    return out


def _vertex_normals(v, f):
    from archwalk.loaders.normals import smooth_vertex_normals

    return smooth_vertex_normals(v, f).astype(np.float32)


def write_glb(meshes: dict, materials, path: Path, normals: bool) -> None:
    """One glTF mesh per material (base colours only), with or without NORMAL attributes."""
    import trimesh

    scene = trimesh.Scene()
    for material, (v, f) in meshes.items():
        m = materials[material]
        mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
        mesh.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
            name=m.name, baseColorFactor=[float(c) for c in m.base_color]))
        if normals:
            mesh.vertex_normals = _vertex_normals(v, f)
        scene.add_geometry(mesh, geom_name=f"mat{material}")
    path.write_bytes(scene.export(file_type="glb", include_normals=normals))


def write_obj(meshes: dict, path: Path, normals: bool) -> None:
    """One ``o`` group per material; ``f v//vn`` when ``normals``."""
    with open(path, "w", encoding="ascii") as fh:
        base = 1
        for material, (v, f) in meshes.items():
            fh.write(f"o mat{material}\n")
            np.savetxt(fh, v, fmt="v %.5f %.5f %.5f")
            if normals:
                np.savetxt(fh, _vertex_normals(v, f), fmt="vn %.4f %.4f %.4f")
                g = f + base
                np.savetxt(fh, np.repeat(g, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")
            else:
                np.savetxt(fh, f + base, fmt="f %d %d %d")
            base += len(v)


def model_files(sizes_m, formats=FORMATS, folder: Path | None = None, log=print) -> dict:
    """{(size_m, fmt, with_normals): path} of the estates, written once into ``folder``
    (default: ``<temp>/archwalk_bench_scale``)."""
    folder = Path(folder or Path(tempfile.gettempdir()) / "archwalk_bench_scale")
    folder.mkdir(parents=True, exist_ok=True)
    house = materials = None
    out = {}
    for size in sizes_m:
        copies = max(1, round(size * 1e6 / HOUSE_TRIANGLES))
        meshes = None
        for fmt in formats:
            for with_normals in (False, True):
                path = folder / f"estate_{size}M_{'normals' if with_normals else 'bare'}.{fmt}"
                out[(size, fmt, with_normals)] = path
                if path.is_file():
                    continue
                if house is None:
                    log("  generating the big house")
                    house, materials = big_house()
                if meshes is None:
                    meshes = estate(house, copies)
                log(f"  writing {path.name}")
                tmp = path.with_suffix(".tmp")
                if fmt == "glb":
                    write_glb(meshes, materials, tmp, with_normals)
                else:
                    write_obj(meshes, tmp, with_normals)
                os.replace(tmp, path)
    return out


def _child(script: str, args, env) -> tuple[dict | None, float]:
    """(the JSON the child printed last, with ``spawn_epoch`` added; or None if it failed,
    the child's wall time in seconds)."""
    spawn_epoch = time.time()
    t0 = time.perf_counter()
    result = subprocess.run([sys.executable, "-c", script, *map(str, args)], env=env,
                            capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if result.returncode != 0:
        return None, wall
    lines = [ln for ln in result.stdout.splitlines() if ln.startswith("{")]
    out = json.loads(lines[-1]) if lines else {}
    out["spawn_epoch"] = spawn_epoch
    return out, wall


def f3d_available() -> bool:
    """Whether F3D's Python package is installed (it is imported only in the child process)."""
    import importlib.util

    return importlib.util.find_spec("f3d") is not None


def _normals_rows(meshes: dict, case: str) -> list[dict]:
    from archwalk.loaders.normals import weld_and_compute_normals

    triangles = sum(len(f) for _, f in meshes.values())
    weld_and_compute_normals(*next(iter(meshes.values())), compiled=True)   # cache loading
    results, times = {}, {}
    for compiled in (False, True):
        t0 = time.perf_counter()
        results[compiled] = [weld_and_compute_normals(v, f, compiled=compiled)
                             for v, f in meshes.values()]
        times[compiled] = time.perf_counter() - t0
    diff = max(float(np.max(np.abs(a[1] - b[1]))) if len(a[1]) else 0.0
               for a, b in zip(results[False], results[True]))
    same_split = all(np.array_equal(a[3], b[3]) for a, b in zip(results[False], results[True]))
    rows = []
    for compiled in (False, True):
        label = "normals: compiled (numba)" if compiled else "normals: numpy reference"
        rows.append(row(SECTION, case, label, spread([times[compiled]]), "s",
                        {"max_normal_diff": 0.0 if not compiled else diff,
                         "split_differs": 0.0 if same_split or not compiled else 1.0},
                        REFERENCE, "normals: numpy reference", times[False],
                        triangles=triangles, us_per_triangle=times[compiled] / triangles * 1e6))
    return rows


def run(quick: bool, log=print, sizes_m=None, formats=FORMATS, f3d: bool = True,
        folder: Path | None = None) -> tuple[list[dict], list[str]]:
    sizes_m = tuple(sizes_m or ((1,) if quick else SIZES_M))
    files = model_files(sizes_m, formats, folder, log)
    use_f3d = f3d and f3d_available()
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="archwalk-bench-scale-") as tmp:
        env = dict(os.environ, ARCHWALK_CACHE_DIR=str(Path(tmp) / "scenes"))
        for (size, fmt, with_normals), path in files.items():
            case = f"{size}M {fmt} {'with' if with_normals else 'without'} normals"
            first, _ = _child(LOAD_SCRIPT, [path, "cold", "bvh"], env)
            if first is None:
                log(f"  {case}: the load failed")
                continue
            # process start to the end of load_scene (the BVH built afterwards is not in it)
            first_wall = first["load_end_epoch"] - first["spawn_epoch"]
            n = first["triangles"]
            f3d_wall = None
            if use_f3d:
                res, f3d_wall = _child(F3D_SCRIPT, [path, Path(tmp) / "f3d.png"], env)
                f3d_wall = f3d_wall if res is not None else None
            base = f3d_wall
            rows.append(row(SECTION, case, "archwalk first load (process)", spread([first_wall]),
                            "s", {}, REFERENCE, "F3D first frame" if base else None, base,
                            triangles=n, load_s=first["load_s"],
                            us_per_triangle=first["load_s"] / n * 1e6,
                            bvh_s_per_mtri=first["bvh_s"] / n * 1e6,
                            peak_mb=first["peak_mb"],
                            bytes_per_triangle=first["peak_mb"] * 2**20 / n))
            # the scene cache: write it (a load with the cache), then time a fresh process
            _child(LOAD_SCRIPT, [path, "cached", "-"], env)
            cached, cached_wall = _child(LOAD_SCRIPT, [path, "cached", "-"], env)
            if cached is not None:
                rows.append(row(SECTION, case, "archwalk cached load", spread([cached["load_s"]]),
                                "s", {}, REFERENCE, "F3D first frame" if base else None, base,
                                triangles=n, load_s=cached["load_s"],
                                s_per_mtri=cached["load_s"] / n * 1e6,
                                process_s=cached_wall, peak_mb=cached["peak_mb"]))
            if f3d_wall is not None:
                rows.append(row(SECTION, case, "F3D first frame", spread([f3d_wall]), "s", {},
                                REFERENCE, "F3D first frame", base, triangles=n))
            log(f"  {case}: first load {first_wall:.2f} s (load {first['load_s']:.2f} s, BVH "
                f"{first['bvh_s']:.2f} s, peak {first['peak_mb']:.0f} MB), cached "
                f"{cached['load_s'] if cached else math.nan:.2f} s, F3D {f3d_wall} s")
    smallest = min(sizes_m)
    log("  normals: numpy against compiled")
    house, _ = big_house()
    meshes = estate(house, max(1, round(smallest * 1e6 / HOUSE_TRIANGLES)))
    rows += _normals_rows(meshes, f"{smallest}M estate (in process)")
    notes = ["first load: from the start of a fresh process to the end of load_scene "
             "(interpreter start, imports, reading, normalising, normals); load_s is the "
             "load_scene call alone; the BVH and the peak memory (VmHWM: the loaded "
             "scene plus the BVH, without GL) come from the same process; cached load: load_scene from the scene cache in a fresh process (the file "
             "is hashed for the key); F3D: a process that loads and renders one 640x360 frame",
             "normals: the compiled kernels are loaded from numba's cache (its ~0.5 s are not "
             "counted; the loader takes them only where they pay, see "
             "archwalk.loaders.normals.use_compiled)"]
    if not use_f3d:
        notes.append("F3D is not installed here: no F3D rows (pip install f3d)")
    return rows, notes
