"""Real-architecture scenes of the ``raycast`` section (`archwalk.bench.raycast`) and of
benchmarks/bench_raycast.py: the sample house, the house split in four until it has 500k
triangles or more, a 3x3 site; rays from inside the rooms; archwalk against Embree in
alternating rounds; the bake's rays/s."""

from __future__ import annotations

import json
import statistics
import time

import numpy as np

import archwalk.bench.raycast as rc
from archwalk.bench.measure import row, spread

ROOM_MARGIN_M = 0.05          # ray origins stay this far inside a room's box


def house() -> tuple[np.ndarray, np.ndarray]:
    """The sample house: ((T, 3, 3) float64 triangles, scene frame, metres; (R, 2, 3) its
    rooms' (min, max) boxes from house.json, scene frame)."""
    from archwalk.app.assets import sample_house_path
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    path = sample_house_path()
    scene = load_scene(str(path), LoadOptions(use_cache=False))
    tris, _, _ = scene.triangle_soup()
    rooms = json.loads(path.with_name("house.json").read_text(encoding="utf-8"))["rooms"]
    boxes = np.array([[scene.to_scene_frame(r["min"]), scene.to_scene_frame(r["max"])]
                      for r in rooms], np.float64)
    return tris, boxes


def split_in_four(tris: np.ndarray, at_least: int) -> np.ndarray:
    """``tris`` (T, 3, 3) with every triangle split in four at its edge midpoints until there are
    at least ``at_least``; rounded to float32 as a loaded scene's positions are."""
    while tris.shape[0] < at_least:
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        tris = np.concatenate([np.stack(t, axis=1) for t in
                               ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return tris.astype(np.float32).astype(np.float64)


def site(tris: np.ndarray, rooms: np.ndarray, side: int = 3, gap_m: float = 10.0):
    """``side`` x ``side`` copies of the house (``tris``, ``rooms`` from `house`) ``gap_m`` apart
    (box to box, in x and z) on one ground plane 1 cm below the house's lowest point, reaching
    ``gap_m`` past the outer houses.  Returns (triangles, rooms) of the site, scene frame."""
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    step = (hi - lo) + gap_m
    shifts = [np.array([i * step[0], 0.0, j * step[2]]) for i in range(side) for j in range(side)]
    g_lo = lo - gap_m
    g_hi = lo + (side - 1) * step + (hi - lo) + gap_m
    y = lo[1] - 0.01
    corners = np.array([[g_lo[0], y, g_lo[2]], [g_hi[0], y, g_lo[2]], [g_hi[0], y, g_hi[2]],
                        [g_lo[0], y, g_hi[2]]])
    ground = corners[[[0, 2, 1], [0, 3, 2]]]          # facing up (+Y)
    out = np.concatenate([tris + s for s in shifts] + [ground])
    return (out.astype(np.float32).astype(np.float64),
            np.concatenate([rooms + s for s in shifts]))


def scene_named(name: str, cache: dict):
    """(triangles, rooms) of architecture scene ``name`` ("house", "house split", "site 3x3")."""
    if "house" not in cache:
        cache["house"] = house()
    tris, rooms = cache["house"]
    if name == "house":
        return tris, rooms
    if name == "house split":
        return split_in_four(tris, rc.SUBDIVIDED_AT_LEAST), rooms
    if name == "site 3x3":
        return site(tris, rooms, rc.SITE_SIDE, rc.SITE_GAP_M)
    raise ValueError(f"unknown architecture scene {name!r}")


def room_origins(rooms: np.ndarray, n: int, rng) -> np.ndarray:
    """(n, 3) points, each uniform in a random room's box shrunk by ``ROOM_MARGIN_M``."""
    pick = rooms[rng.integers(0, len(rooms), n)]
    lo, hi = pick[:, 0] + ROOM_MARGIN_M, pick[:, 1] - ROOM_MARGIN_M
    return lo + rng.random((n, 3)) * np.maximum(hi - lo, 0.0)


def query_patches(rooms: np.ndarray, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """n 9-ray collision queries (origins, directions), each (n, 9, 3): a 3x3 patch of parallel
    rays 0.1 m apart (in x and y) at a random room point, one random direction per query."""
    patch = np.stack(np.meshgrid([-0.1, 0, 0.1], [-0.1, 0, 0.1], [0.0]), -1).reshape(9, 3)
    o = room_origins(rooms, n, rng)[:, None, :] + patch[None]
    d = np.repeat(rng.normal(size=(n, 1, 3)), 9, axis=1)
    return np.ascontiguousarray(o), np.ascontiguousarray(d)


def alternate(fa, fb, rounds: int) -> tuple[list[float], list[float], float]:
    """Rounds that time fa, then fb (seconds each): (a's times, b's times, median of the rounds'
    a/b ratios).  A slow stretch of the shared machine hits both halves of a round."""
    ta, tb = [], []
    for _ in range(max(1, rounds)):
        t0 = time.perf_counter()
        fa()
        ta.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        fb()
        tb.append(time.perf_counter() - t0)
    return ta, tb, statistics.median(a / b for a, b in zip(ta, tb))


def hit_agreement(dist, tri, tfar, prim) -> tuple[float, float]:
    """(hit mismatch, other triangle): the fraction of rays where exactly one caster hits or the
    distances differ by more than 1 mm + 1e-5 of the distance; the fraction of rays both hit
    whose triangles differ (e.g. coplanar or shared-edge ties)."""
    a_hit, b_hit = tri >= 0, prim >= 0
    both = a_hit & b_hit
    far = np.zeros_like(both)
    far[both] = np.abs(dist[both] - tfar[both]) > 1e-3 + 1e-5 * dist[both]
    mismatch = float(np.mean((a_hit != b_hit) | far))
    other = float(np.mean(tri[both] != prim[both])) if both.any() else 0.0
    return mismatch, other


def bake_rays_per_s(tris: np.ndarray) -> float:
    """Rays per second (probe + shadow rays over the wall time) of a bounce-light bake of
    ``tris`` (albedo 0.8) at quality `raycast.BAKE_QUALITY` (or `raycast.BAKE_SETTINGS`) over
    `bake_bounds`, under the renderer's default sun."""
    from archwalk.gi.bake import bake
    from archwalk.gi.extent import bake_bounds
    from archwalk.gi.lights import SunSky
    from archwalk.gi.quality import settings_for
    from archwalk.gi.surfaces import LightScene
    from archwalk.render.frame import sun_direction
    from archwalk.render.options import RenderOptions

    o = RenderOptions()
    ls = LightScene(tris, np.full((len(tris), 3), 0.8))
    settings = rc.BAKE_SETTINGS or settings_for(rc.BAKE_QUALITY)
    result = bake(ls, SunSky.from_sun(sun_direction(o.sun_azimuth_deg, o.sun_elevation_deg)),
                  settings, bake_bounds(ls))
    return result.rays / result.seconds


def _scene_rows(name: str, tris: np.ndarray, rooms: np.ndarray, quick: bool, log) -> list[dict]:
    from archwalk.walk.raycast import RayCaster

    rng = np.random.default_rng(3)
    n_tris = len(tris)
    t0 = time.perf_counter()
    caster = RayCaster(tris)
    build_s = time.perf_counter() - t0
    verts = tris.reshape(-1, 3)
    faces = np.arange(len(verts)).reshape(-1, 3)
    t0 = time.perf_counter()
    em = rc.embree_scene(verts, faces)
    qo, qd = query_patches(rooms, rc.ARCH_QUERIES, rng)
    if em is not None:
        rc.embree_query(em, qo[0], qd[0])                 # Embree builds on the first query
        em_build_s = time.perf_counter() - t0
    caster.cast_batch(qo[0], qd[0])
    n = rc.ARCH_BATCH
    bo = room_origins(rooms, n, rng)
    bd = rng.normal(size=(n, 3))
    bd /= np.linalg.norm(bd, axis=1, keepdims=True)
    dist, tri, _ = caster.cast_batch(bo, bd)
    k = rc.ARCH_BRUTE_RAYS
    ref = rc.brute_force(tris, bo[:k], bd[:k])
    rounds = 3 if quick else rc.ARCH_ROUNDS
    q = rc.ARCH_QUERIES

    def ours_queries():
        for i in range(q):
            caster.cast_batch(qo[i], qd[i])

    bake_rs = bake_rays_per_s(tris)
    common = dict(triangles=n_tris, rooms=len(rooms), queries=q, rounds=rounds, batch_rays=n)
    if em is None:
        ta = [_timed(ours_queries) for _ in range(rounds)]
        tb_batch = [_timed(lambda: caster.cast_batch(bo, bd)) for _ in range(rounds)]
        rows = [row(rc.SECTION, name, "archwalk BVH, 9-ray query", spread(
            [t / q * 1e6 for t in ta]), "us", {"max_rel_dist_err": rc._rel_error(dist[:k], ref)},
            rc.REFERENCE, None, None, build_s=build_s,
            batch_rays_per_s=n / statistics.median(tb_batch), bake_rays_per_s=bake_rs,
            **common)]
        log(f"  raycast {name}: done (no Embree)")
        return rows
    ta, tb, q_ratio = alternate(ours_queries, lambda: [rc.embree_query(em, qo[i], qd[i])
                                                       for i in range(q)], rounds)
    ba, bb, b_ratio = alternate(lambda: caster.cast_batch(bo, bd),
                                lambda: rc.embree_query(em, bo, bd), rounds)
    tfar, prim, _ = rc.embree_query(em, bo, bd)
    mismatch, other = hit_agreement(dist, tri, tfar.astype(np.float64), prim)
    em_dist = np.where(prim >= 0, tfar, np.inf).astype(np.float64)
    base = statistics.median(tb) / q * 1e6
    ours = row(rc.SECTION, name, "archwalk BVH, 9-ray query", spread([t / q * 1e6 for t in ta]),
               "us", {"max_rel_dist_err": rc._rel_error(dist[:k], ref)}, rc.REFERENCE,
               f"{rc.EMBREE_ROW}, 9-ray query", base, build_s=build_s,
               batch_rays_per_s=n / statistics.median(ba), batch_vs_embree=1.0 / b_ratio,
               bake_rays_per_s=bake_rs, **common)
    ours["ratio"] = q_ratio      # the rounds' median ratio, steadier than a ratio of medians
    theirs = row(rc.SECTION, name, f"{rc.EMBREE_ROW}, 9-ray query",
                 spread([t / q * 1e6 for t in tb]), "us",
                 {"max_rel_dist_err": rc._rel_error(em_dist[:k], ref),
                  "hit_mismatch": mismatch, "other_triangle": other}, rc.REFERENCE,
                 f"{rc.EMBREE_ROW}, 9-ray query", base, build_s=em_build_s,
                 batch_rays_per_s=n / statistics.median(bb), batch_vs_embree=1.0,
                 bake_rays_per_s=bake_rs, **common)
    log(f"  raycast {name}: 9-ray {ours['median']:.1f} µs (Embree {theirs['median']:.1f}), "
        f"batch {ours['batch_rays_per_s'] / 1e6:.2f} M rays/s (Embree "
        f"{theirs['batch_rays_per_s'] / 1e6:.2f}), bake {bake_rs / 1e6:.2f} M rays/s")
    return [ours, theirs]


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def architecture_rows(names, quick: bool, log=print) -> list[dict]:
    """Rows of the architecture scenes ``names`` (see `scene_named`)."""
    cache: dict = {}
    rows = []
    for name in names:
        tris, rooms = scene_named(name, cache)
        rows += _scene_rows(name, tris, rooms, quick, log)
    return rows


def run(quick: bool, log=print) -> tuple[list[dict], list[str]]:
    """The whole ``raycast`` section: the spheres (`archwalk.bench.raycast.run`), then the
    architecture scenes."""
    rows, notes = rc.run(quick, log)
    rows += architecture_rows(rc.ARCH_SCENES_QUICK if quick else rc.ARCH_SCENES, quick, log)
    notes.insert(1, "architecture (house, house split, site 3x3): time = one 9-ray collision "
                    "query (µs); the archwalk row's ratio is the median of the alternating "
                    "rounds' archwalk/Embree time ratios; batch x Embree = the rounds' median of "
                    "archwalk's batch rays/s over Embree's (archwalk on every core, embreex on "
                    "one thread); bake rays/s = a bounce-light bake (quality low) on the same "
                    "triangles")
    return rows, notes
