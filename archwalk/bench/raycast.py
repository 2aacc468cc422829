"""`archwalk bench` section ``raycast``: the project's BVH (`archwalk.walk.raycast.RayCaster`)
against brute force, trimesh's ray module and (when importable) Embree through embreex, on
closed spheres and on real architecture.

Spheres (robustness): closed noisy geodesic spheres of about 50k / 500k / 2M triangles
(``--quick``: 50k), vertices rounded to float32 as in a loaded scene.  Per method: build
seconds, single-ray query time (µs, spread over different rays), batch rays/s, and the leak
count of the watertightness test (rays from inside aimed exactly at vertices and edge points
that report no hit) beside each; the distance error is the largest relative difference from
brute force on the rays brute force evaluated.  Embree is called directly (embreex's
``EmbreeScene.run``, float32, as benchmarks/bench_raycast.py does), not through trimesh's
wrapper, whose Python (about 130 µs per call) would hide the peer's own time.

Architecture: the sample house (assets/house.glb), *house split*: the house with every triangle
split in four until it has at least 500 000 (1 438 208: 5618 x 4^4), and a site of the house placed
3x3 on a ground plane (``--quick``: the house alone).  Rays start inside the house's rooms
(assets/house.json, a random point of a random room, every copy's rooms on the site).  Per scene:
the 9-ray collision query (a 3x3 patch of parallel rays 0.1 m apart, one random direction per
query, µs) and a batch of 200 000 random rays (rays/s), archwalk on every core against Embree on
its one thread, in alternating rounds; the ratio is the median of the rounds' archwalk/Embree time
ratios.  The batch's hits are compared ray by ray (*hit mismatch*: the fraction where one hits and
the other misses, or the distances differ by more than 1 mm + 1e-5 of the distance; *other
triangle*: the fraction of common hits on a different triangle).  Beside them the rays per second
of a bounce-light bake on the same scene (`archwalk.gi.bake`, quality *low*, over `bake_bounds`:
probe rays + shadow rays over its wall time), the caster's real workload.
"""

from __future__ import annotations

import math
import time

import numpy as np

from archwalk.bench.measure import row, spread

SECTION = "raycast"
REFERENCE = ("nearest hit by brute-force float64 Möller–Trumbore over every triangle "
             "(distance error = max relative difference to it); leaks = aimed rays from inside "
             "the closed mesh (at vertices and edge points) that report no hit")
SIZES = (("sphere 50k", 50), ("sphere 500k", 158), ("sphere 2M", 316))
ARCH_SCENES = ("house", "house split", "site 3x3")
ARCH_SCENES_QUICK = ("house",)
ARCH_BATCH = 200_000          # rays per batch
ARCH_QUERIES = 300            # 9-ray queries per round
ARCH_ROUNDS = 5               # alternating rounds (``--quick``: 3)
ARCH_BRUTE_RAYS = 20          # rays checked against brute force per scene
SUBDIVIDED_AT_LEAST = 500_000
SITE_SIDE = 3
SITE_GAP_M = 10.0             # between neighbouring houses' boxes on the site
BAKE_QUALITY = "low"          # the bake whose rays per second are reported beside the casters
BAKE_SETTINGS = None          # a `BakeSettings` instead of BAKE_QUALITY's (tests: a tiny bake)
EMBREE_ROW = "Embree (embreex, direct)"


def geodesic_sphere(m: int, seed: int = 0, noise: float = 0.02):
    """A closed sphere: each icosahedron face split into m*m triangles (20*m*m in all), vertices
    shared between faces, radius 1 with radial noise.  Returns (vertices (V, 3), faces (F, 3))."""
    import trimesh

    ico = trimesh.creation.icosahedron()
    iv, jv = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
    keep = iv + jv <= m
    iv, jv = iv[keep], jv[keep]
    local = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(iv, jv))}
    tri_local = []
    for a in range(m):
        for b in range(m - a):
            tri_local.append((local[a, b], local[a + 1, b], local[a, b + 1]))
            if a + b < m - 1:
                tri_local.append((local[a + 1, b], local[a + 1, b + 1], local[a, b + 1]))
    tri_local = np.array(tri_local)
    w = np.stack([iv, jv, m - iv - jv], axis=1) / m
    pts, faces = [], []
    for f, (p, q, r) in enumerate(ico.faces):
        pts.append(w @ ico.vertices[[q, r, p]])
        faces.append(tri_local + f * len(w))
    pts = np.concatenate(pts)
    faces = np.concatenate(faces)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    # weld the copies of shared edge vertices so the mesh is closed (watertight by index)
    _, first, inverse = np.unique(np.round(pts * 1e9).astype(np.int64), axis=0,
                                  return_index=True, return_inverse=True)
    verts = pts[first]
    faces = inverse.reshape(-1)[faces]
    rng = np.random.default_rng(seed)
    return verts * (1.0 + noise * rng.standard_normal((len(verts), 1))), faces


def aimed_rays(verts, faces, n: int, seed: int):
    """n rays from inside (within 0.3 of the centre), half aimed exactly at vertices, half at
    points on edges.  Returns (origins, directions), unnormalised directions."""
    rng = np.random.default_rng(seed)
    o = rng.uniform(-0.3, 0.3, size=(n, 3))
    target = np.empty((n, 3))
    half = n // 2
    target[:half] = verts[rng.integers(0, len(verts), half)]
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    pick = e[rng.integers(0, len(e), n - half)]
    s = rng.uniform(0, 1, size=(n - half, 1))
    target[half:] = verts[pick[:, 0]] + s * (verts[pick[:, 1]] - verts[pick[:, 0]])
    return o, target - o


def brute_force(tris: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(N,) nearest hit distance (inf = miss) of each ray by vectorised float64 Möller–Trumbore
    over every triangle; ``d`` need not be unit (distances are in units of |d|)."""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    out = np.full(len(o), np.inf)
    for i in range(len(o)):
        p = np.cross(d[i], e2)
        det = np.einsum("tk,tk->t", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o[i] - v0
            u = np.einsum("tk,tk->t", s, p) * inv
            q = np.cross(s, e1)
            v = (q @ d[i]) * inv
            t = np.einsum("tk,tk->t", q, e2) * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
        if ok.any():
            out[i] = t[ok].min()
    return out


def _per_call_us(fn, items) -> dict:
    samples = []
    for item in items:
        t0 = time.perf_counter()
        fn(item)
        samples.append((time.perf_counter() - t0) * 1e6)
    return spread(samples)


def _rel_error(got, ref) -> float:
    both = np.isfinite(ref) & np.isfinite(got)
    if not both.any():
        return math.nan
    return float(np.max(np.abs(got[both] - ref[both]) / ref[both]))


def _trimesh_intersector(verts, faces):
    """trimesh's pure-numpy ray module over the mesh and its build seconds; (None, nan) when
    trimesh or rtree (its broad phase) is missing."""
    try:
        import rtree  # noqa: F401  ray_triangle's broad phase
        import trimesh
        from trimesh.ray.ray_triangle import RayMeshIntersector
    except ImportError:
        return None, math.nan
    t0 = time.perf_counter()
    caster = RayMeshIntersector(trimesh.Trimesh(verts, faces, process=False))
    caster.intersects_location(np.zeros((1, 3)), np.ones((1, 3)), multiple_hits=False)
    return caster, time.perf_counter() - t0        # the first query builds its tree


def embree_scene(verts, faces):
    """An Embree scene (embreex, float32) over the mesh, or None when embreex is missing.  Used
    directly, not through trimesh's wrapper, whose Python would dominate a 9-ray query."""
    try:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, verts.astype(np.float32), faces.astype(np.int32))
    return scene


def embree_query(scene, o, d):
    """Nearest hits as a caller of Embree gets them: float32 rays in, distance (in units of
    |d|; inf-like 1e37 for a miss), triangle (-1 = miss) and geometric normal out (the
    conversion is part of the query, as it is for any caller)."""
    res = scene.run(np.ascontiguousarray(o, np.float32), np.ascontiguousarray(d, np.float32),
                    output=1)
    return res["tfar"], res["primID"], res["Ng"]


def _trimesh_first(caster, o, d) -> np.ndarray:
    """(N,) distance of each ray's first hit through trimesh's API (inf = miss)."""
    locs, ray_idx, _ = caster.intersects_location(o, d, multiple_hits=False)
    out = np.full(len(o), np.inf)
    if len(ray_idx):
        dn = np.linalg.norm(d[ray_idx], axis=1)
        out[ray_idx] = np.linalg.norm(locs - o[ray_idx], axis=1) / dn
    return out


def run(quick: bool, log=print) -> tuple[list[dict], list[str]]:
    """The sphere rows of the section (`archwalk.bench.raycast_arch.run` adds the houses)."""
    from archwalk.walk.raycast import RayCaster

    rows = []
    RayCaster(np.random.default_rng(0).normal(size=(20_000, 3, 3)))   # JIT outside timings
    sizes = SIZES[:1] if quick else SIZES
    for name, m in sizes:
        verts, faces = geodesic_sphere(m)
        # Rounded to float32, as a loaded scene's positions are (the caster stores them so).
        verts = verts.astype(np.float32).astype(np.float64)
        tris = verts[faces]
        n_tris = len(tris)
        rng = np.random.default_rng(1)
        n_batch = 100_000 if quick else 1_000_000
        n_leak = 20_000 if quick else 100_000
        o = rng.uniform(-0.3, 0.3, size=(n_batch, 3))
        d = rng.normal(size=(n_batch, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        lo, ld = aimed_rays(verts, faces, n_leak, 5)
        n_small = 20 if n_tris > 100_000 else 100        # brute force / trimesh rays
        n_small_leak = 200 if n_tris > 100_000 else 2000
        # -- brute force: the reference and the baseline of the time ratio
        t0 = time.perf_counter()
        ref = brute_force(tris, o[:n_small], d[:n_small])
        brute_us = spread([(time.perf_counter() - t0) / n_small * 1e6])
        brute_t = _per_call_us(lambda i: brute_force(tris, o[i:i + 1], d[i:i + 1]),
                               range(min(n_small, 10)))
        brute_leaks = int(np.count_nonzero(~np.isfinite(brute_force(
            tris, lo[:n_small_leak // 10], ld[:n_small_leak // 10]))))
        base = brute_t["median"]
        rows.append(row(SECTION, name, "brute force (numpy)", brute_t, "us", {
            "leaks": brute_leaks, "max_rel_dist_err": 0.0}, REFERENCE, "brute force (numpy)",
            base, triangles=n_tris, build_s=0.0,
            batch_rays_per_s=1e6 / brute_us["median"], leak_rays=n_small_leak // 10))
        # -- this project's BVH
        builds = []
        for _ in range(2):
            t0 = time.perf_counter()
            caster = RayCaster(tris)
            builds.append(time.perf_counter() - t0)
        caster.cast(o[0], d[0])
        single = _per_call_us(lambda i: caster.cast(o[i], d[i]), range(500))
        t0 = time.perf_counter()
        dist, _, _ = caster.cast_batch(o, d)
        rays_s = n_batch / (time.perf_counter() - t0)
        leaks = int(np.count_nonzero(caster.cast_batch(lo, ld)[1] < 0))
        rows.append(row(SECTION, name, "archwalk BVH", single, "us", {
            "leaks": leaks, "max_rel_dist_err": _rel_error(dist[:n_small], ref)}, REFERENCE,
            "brute force (numpy)", base, triangles=n_tris, build_s=min(builds),
            batch_rays_per_s=rays_s, leak_rays=n_leak))
        # -- trimesh's pure-numpy ray module (few rays: it is slow)
        tm, build_s = _trimesh_intersector(verts, faces)
        if tm is None:
            log(f"  {name}: trimesh ray_triangle not importable (rtree missing), skipped")
        else:
            single_t = _per_call_us(lambda i: _trimesh_first(tm, o[i:i + 1], d[i:i + 1]),
                                    range(n_small))
            t0 = time.perf_counter()
            got = _trimesh_first(tm, o[:n_small], d[:n_small])
            rs = n_small / (time.perf_counter() - t0)
            tl = int(np.count_nonzero(~np.isfinite(_trimesh_first(
                tm, lo[:n_small_leak], ld[:n_small_leak]))))
            rows.append(row(SECTION, name, "trimesh ray_triangle", single_t, "us", {
                "leaks": tl, "max_rel_dist_err": _rel_error(got, ref)}, REFERENCE,
                "brute force (numpy)", base, triangles=n_tris, build_s=build_s,
                batch_rays_per_s=rs, leak_rays=n_small_leak))
        # -- Embree, called directly (embreex), where installed
        t0 = time.perf_counter()
        em = embree_scene(verts, faces)
        if em is not None:
            embree_query(em, o[:1], d[:1])               # Embree builds on the first query
            em_build_s = time.perf_counter() - t0
            single_t = _per_call_us(lambda i: embree_query(em, o[i:i + 1], d[i:i + 1]),
                                    range(500))
            t0 = time.perf_counter()
            tfar, prim, _ = embree_query(em, o, d)
            rs = n_batch / (time.perf_counter() - t0)
            got = np.where(prim >= 0, tfar, np.inf).astype(np.float64)
            el = int(np.count_nonzero(embree_query(em, lo, ld)[1] < 0))
            rows.append(row(SECTION, name, EMBREE_ROW, single_t, "us", {
                "leaks": el, "max_rel_dist_err": _rel_error(got[:n_small], ref)}, REFERENCE,
                "brute force (numpy)", base, triangles=n_tris, build_s=em_build_s,
                batch_rays_per_s=rs, leak_rays=n_leak))
        log(f"  raycast {name}: done")
    notes = ["spheres: single-query time is one ray per call (cast() for the BVH, a 1-ray call "
             "through trimesh's API for trimesh, embree_query for Embree); brute force and "
             "trimesh evaluate few rays (20..100) and few leak rays, so their leak counts are "
             "of fewer rays (leak rays column)"]
    try:
        import embreex  # noqa: F401
    except ImportError:
        notes.append("embreex is not installed here: Embree is not measured, archwalk is "
                     "reported alone (pip install embreex)")
    return rows, notes
