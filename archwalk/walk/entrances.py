"""Exterior door openings of a building, found with the exact ray caster (scene frame, metres,
+Y up; -Z is north).

1. **The building.**  Objects lower than a door (`DOOR_MIN_HEIGHT_M` above the lowest point:
   fences, garden walls, hedges, furniture, a deck) and ground-like ones (at least
   `GROUND_LIKE_SHARE` of their area facing straight up or down, and starting at the lowest
   point: terrain, lawns, floor slabs) are left out; the other objects' boxes above the ground
   are grouped into clusters of touching (or nested) boxes, and the cluster with the most
   triangle area is the building (a shed or a neighbour's house is another cluster).
2. **Scan.**  From `SCAN_DIRECTIONS` horizontal directions (every 7.5 degrees, so a rotated house
   is seen square-on within 3.75 degrees), a row of parallel rays `SCAN_SPACING_M` apart enters
   the building's box at `SCAN_HEIGHTS_M` above the ground found below each ray's start (a
   slope), the rays starting just outside the box (so a fence around the plot is not in the way).
   Where, after a hit (a jamb), the next rays run more than `DEEP_M` past that jamb's facade
   plane and then a ray stops on or before it again (the other jamb), the rays went *through an
   opening in a wall*.  A ray that passes beside the building under the eaves has no second jamb
   and is not an opening.
3. **Measure.**  Each opening gets a grid of rays square-on to its facade (the jambs' normal):
   its width at the scan height, its sill and its head.  It is a door when its sill is within a
   step (`WalkOptions.step_height_m`) of the ground just outside, its clear height is at least
   `DOOR_MIN_HEIGHT_M`, it has a head (a gate in a fence is open to the sky) and its width is
   within `DOOR_WIDTH_M`.  A window (its sill well above the ground) is not a door.
4. **Enclosed behind.**  From a point `INSIDE_M` behind the opening, rays in the directions that
   do not lead back out through it must hit something within `ENCLOSED_REACH_M` (at least
   `ENCLOSED_SHARE` of them, and the one straight up): the door leads into a room, not onto
   a porch between posts or a yard.
5. **Where to stand.**  `STANDOFF_M` (3, 2.5, ... 1 m: the first that works) outside the door's
   centre, on a walkable floor found below, with room for the body and a clear line of sight to
   the opening, facing the door square-on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from archwalk.scene import point_bounds

SCAN_DIRECTIONS = 48
SCAN_SPACING_M = 0.1
SCAN_HEIGHTS_M = (1.0, 1.8)     # door-handle height; above a garden wall or a low fence
SCAN_MARGIN_M = 0.3             # rays start this far outside the building's box
DEEP_M = 0.3                    # past a jamb's facade plane by this much: through the wall
DOOR_MIN_HEIGHT_M = 1.9
DOOR_WIDTH_M = (0.6, 3.0)
GROUND_LIKE_SHARE = 0.9
AREA_SAMPLE = 20000             # triangles per primitive sampled for its area
GRID_LATERAL_M = 2.0            # measuring grid: +- this along the facade
GRID_STEP_LATERAL_M = 0.025
GRID_STEP_HEIGHT_M = 0.05
GRID_TOP_M = 3.5                # an opening clear this high above the ground has no head
INSIDE_M = 1.2
ENCLOSED_REACH_M = 25.0
ENCLOSED_SHARE = 0.8
STANDOFF_M = (3.0, 2.5, 2.0, 1.5, 1.0)
MERGE_M = 0.6                   # openings found closer than this are one


@dataclass(frozen=True, eq=False)
class Opening:
    """A door in the building's outer wall, scene frame: ``centre_m`` (3,) the middle of the
    opening on the facade plane at threshold height; ``normal`` (3,) horizontal unit, pointing
    out; ``width_m``, ``height_m`` (clear); ``eye_m`` (3,) where a visitor stands outside it at
    eye height and ``yaw_deg`` facing it; ``standoff_m`` how far out that is."""

    centre_m: np.ndarray
    normal: np.ndarray
    width_m: float
    height_m: float
    eye_m: np.ndarray
    yaw_deg: float
    standoff_m: float


@dataclass(frozen=True, eq=False)
class Facade:
    """The building's longest facade seen square-on (scene frame): its ``centre_m`` at ground
    level, outward ``normal``, ``length_m``, and a standing pose ``eye_m``/``yaw_deg``
    ``standoff_m`` out (``grounded``: a floor was found there)."""

    centre_m: np.ndarray
    normal: np.ndarray
    length_m: float
    eye_m: np.ndarray
    yaw_deg: float
    standoff_m: float
    grounded: bool


def yaw_of(direction) -> float | None:
    """Yaw in degrees of a direction (0 looks along -Z, +90 along +X); None if vertical."""
    d = np.asarray(direction, dtype=np.float64)
    h = math.hypot(d[0], d[2])
    if not math.isfinite(h) or h < 1e-9:
        return None
    return math.degrees(math.atan2(d[0], -d[2]))


def cast_rays(caster, origins, dirs, reach_m: float):
    """`RayCaster.cast_batch` (scene frame) of ``origins`` (n, 3) or (3,) along ``dirs`` (one
    direction for all, or one each) up to ``reach_m`` metres."""
    o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(np.broadcast_to(dirs, o.shape), dtype=np.float64)
    return caster.cast_batch(o, d, float(reach_m))


# -- the building ------------------------------------------------------------------------------
def _object_stats(scene):
    """(lowest y of all, and per object: (box above the ground + 0.2 m (lo, hi) or None, lowest
    y, triangle area, horizontal area)).  The areas of all objects come from one vectorised
    pass over their (sampled) triangles: thousands of small objects cost no more than one."""
    prims = [[(p.positions, p.indices) for p in obj.primitives
              if len(p.positions) and len(p.indices)] for obj in scene.objects]
    y_mins = [min((float(pos[:, 1].min()) for pos, _ in ps), default=np.inf) for ps in prims]
    ground_y = min(y_mins, default=0.0)
    tris, owner, weight = [], [], []
    boxes = []
    for k, ps in enumerate(prims):
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for pos, idx in ps:
            t_lo, t_hi = point_bounds(pos, pos[:, 1] > ground_y + 0.2)
            lo, hi = np.minimum(lo, t_lo), np.maximum(hi, t_hi)
            step = max(1, len(idx) // AREA_SAMPLE)   # an even sample of a big mesh's
            sample = pos[idx[::step]]                 # triangles is plenty for its area
            tris.append(sample)
            owner.append(np.full(len(sample), k, dtype=np.int64))
            weight.append(np.full(len(sample), float(step), dtype=np.float32))
        boxes.append((lo, hi) if np.all(np.isfinite(lo)) else None)
    area = flat = np.zeros(len(prims))
    if tris:
        t = np.concatenate(tris).astype(np.float32, copy=False)
        e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
        ny = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
        nx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
        nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        a = 0.5 * norm * np.concatenate(weight)
        who = np.concatenate(owner)
        area = np.bincount(who, weights=a, minlength=len(prims))
        flat = np.bincount(who, weights=a * (np.abs(ny) > 0.85 * norm), minlength=len(prims))
    stats = [(boxes[k], y_mins[k], float(area[k]), float(flat[k])) for k in range(len(prims))]
    return ground_y, stats


def building_box(scene) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(min, max, lowest y) of the building (module docstring, step 1), scene frame; None when
    nothing stands above the ground."""
    ground_y, stats = _object_stats(scene)
    boxes = [(s[0][0], s[0][1], s[2], s[1]) for s in stats if s[0] is not None
             and s[0][1][1] - ground_y >= DOOR_MIN_HEIGHT_M
             and not (s[3] >= GROUND_LIKE_SHARE * s[2] and s[1] <= ground_y + 0.5)]
    if not boxes:
        return None
    los = np.array([b[0] for b in boxes])
    his = np.array([b[1] for b in boxes])
    areas = np.array([b[2] for b in boxes])
    y_mins = np.array([b[3] for b in boxes])
    while True:   # clusters whose boxes overlap (touch, or hold one another) are one
        label = _touching_groups(los, his)
        k = int(label.max()) + 1
        if k == len(los):
            break
        los = np.array([los[label == i].min(axis=0) for i in range(k)])
        his = np.array([his[label == i].max(axis=0) for i in range(k)])
        areas = np.bincount(label, weights=areas, minlength=k)
        y_mins = np.array([y_mins[label == i].min() for i in range(k)])
    main = int(np.argmax(areas))
    return los[main], his[main], float(y_mins[main])


def _touching_groups(los, his, gap_m=0.05) -> np.ndarray:
    """Labels 0..k-1 of the groups of boxes connected by touching or overlapping (within
    ``gap_m``): a sweep along x keeps the boxes whose x range is still open, so each box is
    tested only against those (a forest of free-standing trees stays cheap)."""
    n = len(los)
    parent = np.arange(n)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    active = np.zeros(0, dtype=np.int64)
    for i in np.argsort(los[:, 0], kind="stable"):
        active = active[his[active, 0] + gap_m >= los[i, 0]]
        touch = active[np.all(los[active, 1:] <= his[i, 1:] + gap_m, axis=1)
                       & np.all(his[active, 1:] >= los[i, 1:] - gap_m, axis=1)]
        for j in touch:
            parent[root(int(j))] = root(int(i))
        active = np.append(active, i)
    roots = np.array([root(i) for i in range(n)])
    return np.unique(roots, return_inverse=True)[1].reshape(-1)


# -- step 2: scanning --------------------------------------------------------------------------
def _scan_rows(caster, lo, hi, y_base: float):
    """Per scan direction: (direction d, lateral axis, ray starts (n, 3) where each ray enters the
    margin-grown box, their distance along d from the row's base line, which rays meet the box
    at all, lateral offsets (n,), ground y below each start (n,))."""
    c = 0.5 * (lo + hi)
    r = 0.5 * math.hypot(hi[0] - lo[0], hi[2] - lo[2]) + SCAN_MARGIN_M + 0.5
    lat = np.arange(-r, r + 1e-9, SCAN_SPACING_M)
    blo, bhi = lo - SCAN_MARGIN_M, hi + SCAN_MARGIN_M
    rows = []
    for k in range(SCAN_DIRECTIONS):
        ang = 2.0 * math.pi * k / SCAN_DIRECTIONS
        d = np.array([math.sin(ang), 0.0, -math.cos(ang)])
        side = np.array([-d[2], 0.0, d[0]])
        base = c - d * r
        pts = base[None, :] + lat[:, None] * side[None, :]
        t0, t1 = np.zeros(len(lat)), np.full(len(lat), np.inf)
        for ax in (0, 2):   # slab entry into the margin-grown box
            if abs(d[ax]) < 1e-12:
                inside = (pts[:, ax] >= blo[ax]) & (pts[:, ax] <= bhi[ax])
                t1 = np.where(inside, t1, -np.inf)
                continue
            ta, tb = (blo[ax] - pts[:, ax]) / d[ax], (bhi[ax] - pts[:, ax]) / d[ax]
            t0, t1 = np.maximum(t0, np.minimum(ta, tb)), np.minimum(t1, np.maximum(ta, tb))
        valid = t0 < t1
        rows.append((d, side, pts + t0[:, None] * d[None, :], t0, valid, lat))
    # The ground under every ray's start: one batch for all rows.
    starts = np.concatenate([row[2] for row in rows])
    top = starts.copy()
    top[:, 1] = hi[1] + 1.0
    dist, tri, nrm = cast_rays(caster, top, (0.0, -1.0, 0.0), hi[1] - y_base + 60.0)
    ground = np.where((tri >= 0) & (nrm[:, 1] > 0.5), top[:, 1] - dist, y_base)
    out, at = [], 0
    for d, side, org, t0, valid, lat in rows:
        out.append((d, side, org, t0, valid, lat, ground[at:at + len(lat)]))
        at += len(lat)
    return out


def _runs_in_row(a, valid, nrm, d, lat):
    """(first, last) sample of each run of rays through an opening in one row: after a jamb
    sample j, rays deeper than j's facade plane by DEEP_M, closed by a sample that is not."""
    runs = []
    n = len(a)
    j = 0
    while j < n - 2:
        if not (valid[j] and np.isfinite(a[j])):
            j += 1
            continue
        face = nrm[j]
        facing = -float(face @ d)
        if facing < 0.5:
            j += 1
            continue
        # The jamb's facade plane along the row: depth changes by tan(angle) per lateral metre.
        tan = float(face[0] * -d[2] + face[2] * d[0]) / facing  # n . side / n . -d
        k = j + 1
        while k < n and valid[k] and a[k] > a[j] + (lat[k] - lat[j]) * tan + DEEP_M:
            k += 1
        if k - j - 1 >= 3 and k < n and valid[k]:
            runs.append((j + 1, k - 1))
            j = k
        else:
            j += 1
    return runs


def _candidates(caster, lo, hi, y_base):
    """Openings seen by the scan: (point on the facade plane at scan height, outward normal)."""
    found = []
    rows = _scan_rows(caster, lo, hi, y_base)
    facades = []
    for h in SCAN_HEIGHTS_M:
        origins = np.concatenate([row[2] for row in rows])
        origins[:, 1] = np.concatenate([row[6] for row in rows]) + h
        dirs = np.concatenate([np.broadcast_to(row[0], row[2].shape) for row in rows])
        dist, tri, nrm = cast_rays(caster, origins, dirs, 2.0 * (hi[0] - lo[0] + hi[2] - lo[2]) + 5.0)
        at = 0
        for d, side, _, t0, valid, lat, _ in rows:
            m = len(lat)
            dd, nn = dist[at:at + m], nrm[at:at + m]
            a = np.where(valid, t0 + dd, np.nan)
            oo = origins[at:at + m]
            at += m
            hits = oo + np.where(np.isfinite(dd), dd, 0.0)[:, None] * d
            if h == SCAN_HEIGHTS_M[0]:   # facades seen square-on (within 10 degrees)
                facades.append((d, hits, nn, valid & (nn @ -d > 0.985)))
            for first, last in _runs_in_row(a, valid, nn, d, lat):
                b = _facade_sample(nn, valid & np.isfinite(dd), d, first, last)
                if b is None:
                    continue
                normal = nn[b].copy()
                normal[1] = 0.0
                normal /= np.linalg.norm(normal)
                mid_lat = 0.5 * (lat[first] + lat[last])
                # The opening's middle on that facade plane.
                p = oo[first] + (mid_lat - lat[first]) * side
                p = p + d * float((hits[b] - p) @ normal) / float(d @ normal)
                found.append((p, normal, float(-d @ normal)))
    return found, facades


def _facade_sample(nn, ok, d, first, last, reach=4):
    """The sample beside an opening's run whose normal most others there share: a jamb on the
    facade (beside an oblique run the nearest samples may see the opening's reveal)."""
    idx = [i for i in list(range(first - reach, first)) + list(range(last + 1, last + 1 + reach))
           if 0 <= i < len(nn) and ok[i] and float(nn[i] @ -d) > 0.5 and abs(nn[i][1]) < 0.3]
    if not idx:
        return None
    normals = nn[idx]
    agree = (normals @ normals.T > 0.995).sum(axis=1)
    return idx[int(np.argmax(agree))]


def _merge(cands):
    """One candidate per opening: the one seen most square-on.  A candidate is dropped when a
    better one already kept lies within ``MERGE_M`` on the ground plan, faces the same way
    (normals within ~25 degrees) and at the same level (within 1 m)."""
    kept = []
    points = np.empty((len(cands), 3))     # of the kept ones, in order (vectorised test:
    normals = np.empty((len(cands), 3))    # a big site has thousands of candidates)
    for p, n, square in sorted(cands, key=lambda c: -c[2]):
        k = len(kept)
        if k:
            d = points[:k] - p
            near = np.hypot(d[:, 0], d[:, 2]) <= MERGE_M
            if np.any(near & (normals[:k] @ n >= 0.9) & (np.abs(d[:, 1]) <= 1.0)):
                continue
        points[k], normals[k] = p, n
        kept.append((p, n, square))
    return kept


# -- steps 3-5: measuring ----------------------------------------------------------------------
def _ground_at(caster, point, reach_m: float):
    """y of a walkable surface straight below ``point`` within ``reach_m``, or None."""
    dist, tri, nrm = cast_rays(caster, point, (0.0, -1.0, 0.0), reach_m)
    if tri[0] < 0 or nrm[0, 1] < 0.7:
        return None
    return float(point[1] - dist[0])


def _run_around(clear: np.ndarray, c0: int) -> tuple[int, int]:
    """First and last index of the run of True in ``clear`` that holds ``c0``."""
    ca, cb = c0, c0
    while ca > 0 and clear[ca - 1]:
        ca -= 1
    while cb < len(clear) - 1 and clear[cb + 1]:
        cb += 1
    return ca, cb


def _measure_all(caster, cands, step_m: float):
    """Per candidate (point on the facade at scan height, outward normal): (centre at the
    threshold (3,), width, clear height) of a door there, or None.  Each gets one level row of
    rays square-on to its facade across the opening (its width, and where the facade plane is)
    and one column up its middle (sill and head), cast for all candidates at once."""
    if not cands:
        return []
    ps = np.array([c[0] for c in cands])
    ns = np.array([c[1] for c in cands])
    ts = np.stack([-ns[:, 2], np.zeros(len(ns)), ns[:, 0]], axis=1)
    down = np.array([0.0, -1.0, 0.0])
    dist_g, tri_g, nrm_g = cast_rays(caster, ps + 0.6 * ns, down, 3.0)
    g_out = np.where((tri_g >= 0) & (nrm_g[:, 1] > 0.7), ps[:, 1] - dist_g,
                     ps[:, 1] - SCAN_HEIGHTS_M[0])
    us = np.arange(-GRID_LATERAL_M, GRID_LATERAL_M + 1e-9, GRID_STEP_LATERAL_M)
    hs = np.arange(0.02, GRID_TOP_M + 1e-9, GRID_STEP_HEIGHT_M)   # above g_out
    k, nu, nh = len(cands), len(us), len(hs)
    org = ((ps + ns)[:, None, :] + us[None, :, None] * ts[:, None, :]).reshape(-1, 3)
    row, _, _ = cast_rays(caster, org, np.repeat(-ns, nu, axis=0), 4.0)
    row = row.reshape(k, nu)
    planes = np.array([float(np.median(r[r < 1.0 + DEEP_M])) if np.any(r < 1.0 + DEEP_M)
                       else 1.0 for r in row])
    runs = [_run_around(row[i] > planes[i] + DEEP_M, nu // 2) for i in range(k)]
    mids = np.array([0.5 * (us[a] + us[b]) for a, b in runs])
    col_base = ps + ns + mids[:, None] * ts
    org = np.repeat(col_base, nh, axis=0)
    org[:, 1] = (g_out[:, None] + hs[None, :]).reshape(-1)
    col, _, _ = cast_rays(caster, org, np.repeat(-ns, nh, axis=0), 4.0)
    col = col.reshape(k, nh)
    r0s = np.argmin(np.abs(g_out[:, None] + hs[None, :] - ps[:, 1:2]), axis=1)
    out, floors_at = [], []
    for i, (ca, cb) in enumerate(runs):
        clear_col = col[i] > planes[i] + DEEP_M
        out.append(None)
        if not row[i, nu // 2] > planes[i] + DEEP_M or ca == 0 or cb == nu - 1:
            continue   # no opening at the middle, or wider than the row: a gap, not a door
        if not clear_col[r0s[i]]:
            continue
        ra, rb = _run_around(clear_col, int(r0s[i]))
        if rb == nh - 1:
            continue   # no head: a gate or a gap open to the sky
        sill = g_out[i] + hs[ra] - 0.5 * GRID_STEP_HEIGHT_M
        head = g_out[i] + hs[rb] + 0.5 * GRID_STEP_HEIGHT_M
        width = (cb - ca + 1) * GRID_STEP_LATERAL_M
        if sill - g_out[i] > step_m + 0.05 or head - sill < DOOR_MIN_HEIGHT_M:
            continue   # a window, or too low to walk through
        if not (DOOR_WIDTH_M[0] <= width <= DOOR_WIDTH_M[1]):
            continue
        centre = col_base[i] - planes[i] * ns[i]
        centre[1] = sill
        out[i] = (centre, float(width), float(head - sill))
        floors_at.append(i)
    if floors_at:   # the threshold: the floor in the opening, a little inside the facade plane
        top = np.array([out[i][0] - 0.1 * ns[i] + [0.0, 1.0, 0.0] for i in floors_at])
        dist_f, tri_f, nrm_f = cast_rays(caster, top, down, 1.5)
        for j, i in enumerate(floors_at):
            if tri_f[j] >= 0 and nrm_f[j, 1] > 0.7:
                out[i][0][1] = top[j, 1] - dist_f[j]
    return out


def enclosed_many(caster, points, away=None) -> np.ndarray:
    """(n,) bool: whether each point (scene frame) is inside — the ray straight up and at least
    ENCLOSED_SHARE of 24 level rays (less those within 60 degrees of the horizontal ``away``,
    the way out) hit something within ENCLOSED_REACH_M.  Level rays, because a porch roof or
    eaves catch rays going up from a porch that is open at its sides."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    az = 2.0 * math.pi * np.arange(24) / 24
    dirs = np.stack([np.sin(az), np.zeros(24), -np.cos(az)], axis=1)
    if away is not None:
        a = np.asarray(away, dtype=np.float64)
        dirs = dirs[dirs[:, [0, 2]] @ a[[0, 2]] < 0.5 * math.hypot(a[0], a[2])]
    dirs = np.vstack([dirs, [[0.0, 1.0, 0.0]]])
    m = len(dirs)
    _, tri, _ = cast_rays(caster, np.repeat(pts, m, axis=0), np.tile(dirs, (len(pts), 1)),
                      ENCLOSED_REACH_M)
    hit = (tri >= 0).reshape(len(pts), m)
    return hit[:, -1] & (hit[:, :-1].mean(axis=1) >= ENCLOSED_SHARE)


def enclosed(caster, point, away=None) -> bool:
    """`enclosed_many` for one point."""
    return bool(enclosed_many(caster, point, away)[0])


def stand_outside(caster, centre, n, eye_h: float, radius_m: float, floor_y: float):
    """(eye (3,), yaw_deg, standoff, grounded) facing ``centre`` (on the facade, at floor level)
    from the first of STANDOFF_M with a floor, room for the body and a clear view of it."""
    yaw = yaw_of(-n) or 0.0
    for standoff in STANDOFF_M:
        spot = centre + standoff * n
        g = _ground_at(caster, np.array([spot[0], centre[1] + 1.5, spot[2]]), 6.0)
        if g is None or g > centre[1] + 1.0:
            continue
        ring = np.array([(math.sin(a), 0.0, math.cos(a)) for a in np.arange(8) * math.pi / 4])
        o = np.repeat(np.array([[spot[0], g + 0.5, spot[2]], [spot[0], g + 1.5, spot[2]]]), 8, 0)
        _, tri_r, _ = cast_rays(caster, o, np.tile(ring, (2, 1)), radius_m + 0.1)
        eye = np.array([spot[0], g + eye_h, spot[2]])
        look = centre + np.array([0.0, 1.0, 0.0]) - np.array([spot[0], g + 1.0, spot[2]])
        dist_l, _, _ = cast_rays(caster, eye - [0.0, eye_h - 1.0, 0.0], look / np.linalg.norm(look),
                             float(np.linalg.norm(look)) - 0.05)
        if np.all(tri_r < 0) and not np.isfinite(dist_l[0]):
            return eye, yaw, standoff, True
    spot = centre + STANDOFF_M[-1] * n
    return np.array([spot[0], floor_y + eye_h, spot[2]]), yaw, STANDOFF_M[-1], False


def find_openings(scene, caster, options):
    """(exterior doors as `Opening` list, the longest `Facade` or None), scene frame.
    ``options``: `WalkOptions` (eye and step height, body radius)."""
    box = building_box(scene)
    if box is None:
        return [], None
    lo, hi, y_base = box
    eye_h, radius = float(options.eye_height_m), float(options.body_radius_m)
    cands, facades = _candidates(caster, lo, hi, y_base)
    doors = []
    merged = _merge(cands)
    for (p, n, _), measured in zip(merged, _measure_all(caster, merged,
                                                        float(options.step_height_m))):
        if measured is None:
            continue
        centre, width, height = measured
        inside = centre - INSIDE_M * n + np.array([0.0, 1.2, 0.0])
        if not enclosed(caster, inside, away=n):
            continue
        if any(np.linalg.norm(centre - o.centre_m) < MERGE_M for o in doors):
            continue
        eye, yaw, standoff, _ = stand_outside(caster, centre, n, eye_h, radius, centre[1])
        doors.append(Opening(centre, n, round(width, 3), round(height, 3), eye, yaw, standoff))
    return doors, _longest_facade(caster, facades, y_base, eye_h, radius)


def _longest_facade(caster, facades, y_base, eye_h, radius):
    """The direction whose rays meet the most wall square-on (within 10 degrees) on its
    outermost plane (rays through windows meet inner walls square-on too)."""
    best = None
    for d, hits, nn, square in facades:
        if not square.any():
            continue
        n = nn[square].mean(axis=0)
        n[1] = 0.0
        n /= np.linalg.norm(n)
        offset = hits @ n
        outer = square & (offset >= offset[square].max() - DEEP_M)
        length = float(np.count_nonzero(outer)) * SCAN_SPACING_M / float(n @ -d)
        if best is None or length > best[0] + 1e-9:
            best = (length, n, hits, outer)
    if best is None:
        return None
    length, n, hits, outer = best
    k = np.flatnonzero(outer)
    centre = 0.5 * (hits[k[0]] + hits[k[-1]])
    centre[1] = y_base
    eye, yaw, standoff, grounded = stand_outside(caster, centre, n, eye_h, radius, y_base)
    return Facade(centre, n, round(length, 3), eye, yaw, standoff, grounded)
