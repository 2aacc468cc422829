"""The compiled (numba) form of `archwalk.loaders.normals`' corner normals and weld: the same
method and the same floating-point formulas as the numpy code there (which stays as the
reference and as the path taken when compiling would cost more than it saves, see
`normals.use_compiled`).
Every array argument is C-contiguous with the dtypes documented, so each kernel has exactly one
compiled signature, the one `compile_kernels` compiles (the viewer's warm-up process calls it, so
that later starts find it in numba's disk cache).

One pass over the faces computes each face's unit normal and each corner's angle; a counting sort
(stable, so corners of one vertex keep their order) groups the corners by vertex; each vertex then
compares its corners pairwise (valence <= ``max_pairwise``) or groups them by quantised face
direction (fan centres), exactly as the numpy code does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def _angle(dot, length_product):
    cos = dot / length_product if length_product > 0 else 1.0
    return math.acos(min(1.0, max(-1.0, cos)))


@njit(cache=True, error_model="numpy")
def face_normals_angles(pos, tri, unit, area, angle):
    """Fill unit (M,3) face normals (zero for degenerate faces), area (M,) (zero for degenerate
    faces) and angle (M,3) corner angles in radians, as `normals.face_normals` and
    `normals.corner_angles`; pos (N,3) float64, tri (M,3) int64.  Returns the number of
    degenerate faces."""
    degenerate = 0
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        # edge k leaves corner k: ab = b - a, bc = c - b, ca = a - c
        abx, aby, abz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
        bcx, bcy, bcz = pos[c, 0] - pos[b, 0], pos[c, 1] - pos[b, 1], pos[c, 2] - pos[b, 2]
        cax, cay, caz = pos[a, 0] - pos[c, 0], pos[a, 1] - pos[c, 1], pos[a, 2] - pos[c, 2]
        # face normal from e1 = b - a, e2 = c - a (as np.cross(b - a, c - a))
        e2x, e2y, e2z = pos[c, 0] - pos[a, 0], pos[c, 1] - pos[a, 1], pos[c, 2] - pos[a, 2]
        cx = aby * e2z - abz * e2y
        cy = abz * e2x - abx * e2z
        cz = abx * e2y - aby * e2x
        length = math.sqrt(cx * cx + cy * cy + cz * cz)
        scale = (abx * abx + aby * aby + abz * abz) + (e2x * e2x + e2y * e2y + e2z * e2z)
        if length > 1e-12 * scale:
            unit[f, 0] = cx / length
            unit[f, 1] = cy / length
            unit[f, 2] = cz / length
            area[f] = 0.5 * length
        else:
            unit[f, 0] = 0.0
            unit[f, 1] = 0.0
            unit[f, 2] = 0.0
            area[f] = 0.0
            degenerate += 1
        lab = math.sqrt(abx * abx + aby * aby + abz * abz)
        lbc = math.sqrt(bcx * bcx + bcy * bcy + bcz * bcz)
        lca = math.sqrt(cax * cax + cay * cay + caz * caz)
        # the angle at corner k lies between edge k and the reversed edge k-1
        angle[f, 0] = _angle(-(abx * cax + aby * cay + abz * caz), lab * lca)
        angle[f, 1] = _angle(-(bcx * abx + bcy * aby + bcz * abz), lbc * lab)
        angle[f, 2] = _angle(-(cax * bcx + cay * bcy + caz * bcz), lca * lbc)
    return degenerate


@njit(cache=True, error_model="numpy")
def degenerate_faces(pos, tri):
    """The number of faces of tri (M,3) int64 over pos (N,3) float64 whose normal
    `face_normals_angles` would set to zero (the same test)."""
    count = 0
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        e1x, e1y, e1z = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
        e2x, e2y, e2z = pos[c, 0] - pos[a, 0], pos[c, 1] - pos[a, 1], pos[c, 2] - pos[a, 2]
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        length = math.sqrt(cx * cx + cy * cy + cz * cz)
        scale = (e1x * e1x + e1y * e1y + e1z * e1z) + (e2x * e2x + e2y * e2y + e2z * e2z)
        if not length > 1e-12 * scale:
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def _corners_by_vertex(tri, n_vertices):
    """(start (N+1,), order (3M,)): the corners (flat index f*3+k) of vertex v are
    order[start[v]:start[v+1]], in increasing corner order (a stable counting sort)."""
    nc = tri.shape[0] * 3
    flat = tri.reshape(nc)
    start = np.zeros(n_vertices + 1, dtype=np.int64)
    for c in range(nc):
        start[flat[c] + 1] += 1
    for v in range(n_vertices):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    order = np.empty(nc, dtype=np.int64)
    for c in range(nc):
        v = flat[c]
        order[fill[v]] = c
        fill[v] += 1
    return start, order


@njit(cache=True, error_model="numpy")
def _pairwise_vertex(s, k, order, unit, angle, cos_crease, normal, rep, lf, lw, acc, mask):
    """One vertex of valence k <= 64: every corner's normal is the angle-weighted sum over the
    corners whose face normal is within the crease of its own; corners with the same set of such
    partners share the first one's vertex copy.  lf, acc (64,3), lw, mask (64,) are scratch."""
    for i in range(k):
        c = order[s + i]
        f = c // 3
        lf[i, 0] = unit[f, 0]
        lf[i, 1] = unit[f, 1]
        lf[i, 2] = unit[f, 2]
        lw[i] = angle[f, c - 3 * f]
    # close(i, j) is symmetric: each pair's dot product is computed once.
    for i in range(k):
        mask[i] = np.uint64(0)
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        acc[i, 2] = 0.0
    for i in range(k):
        for j in range(i, k):
            d = lf[i, 0] * lf[j, 0] + lf[i, 1] * lf[j, 1] + lf[i, 2] * lf[j, 2]
            if d > cos_crease:
                mask[i] |= np.uint64(1) << np.uint64(j)
                acc[i, 0] += lf[j, 0] * lw[j]
                acc[i, 1] += lf[j, 1] * lw[j]
                acc[i, 2] += lf[j, 2] * lw[j]
                if j != i:
                    mask[j] |= np.uint64(1) << np.uint64(i)
                    acc[j, 0] += lf[i, 0] * lw[i]
                    acc[j, 1] += lf[i, 1] * lw[i]
                    acc[j, 2] += lf[i, 2] * lw[i]
    for i in range(k):
        ci = order[s + i]
        ax, ay, az = acc[i, 0], acc[i, 1], acc[i, 2]
        length = math.sqrt(ax * ax + ay * ay + az * az)
        if length > 1e-30:
            normal[ci, 0] = ax / length
            normal[ci, 1] = ay / length
            normal[ci, 2] = az / length
        else:
            normal[ci, 0] = 0.0
            normal[ci, 1] = 0.0
            normal[ci, 2] = 0.0
    for i in range(k):
        for j in range(i + 1):
            if mask[j] == mask[i]:
                rep[order[s + i]] = order[s + j]
                break


@njit(cache=True, error_model="numpy")
def _fan_vertex(s, k, order, unit, angle, normal, rep):
    """One vertex of high valence: its corners grouped by face direction rounded to 1/40 (about
    1.5 degrees; round half to even as np.round), each group sharing one normal and copy."""
    keys = np.empty(k, dtype=np.int64)
    for i in range(k):
        f = order[s + i] // 3
        key = 0
        for a in range(3):
            key = key * 81 + (np.int64(np.rint(unit[f, a] * 40.0)) + 40)
        keys[i] = key
    by_key = np.argsort(keys, kind="mergesort")   # stable: a group's first is its lowest corner
    g0 = 0
    while g0 < k:
        g1 = g0 + 1
        while g1 < k and keys[by_key[g1]] == keys[by_key[g0]]:
            g1 += 1
        ax = 0.0
        ay = 0.0
        az = 0.0
        for g in range(g0, g1):
            c = order[s + by_key[g]]
            f = c // 3
            w = angle[f, c - 3 * f]
            ax += unit[f, 0] * w
            ay += unit[f, 1] * w
            az += unit[f, 2] * w
        length = math.sqrt(ax * ax + ay * ay + az * az)
        first = order[s + by_key[g0]]
        for g in range(g0, g1):
            c = order[s + by_key[g]]
            rep[c] = first
            if length > 1e-30:
                normal[c, 0] = ax / length
                normal[c, 1] = ay / length
                normal[c, 2] = az / length
            else:
                normal[c, 0] = 0.0
                normal[c, 1] = 0.0
                normal[c, 2] = 0.0
        g0 = g1


@njit(cache=True, error_model="numpy")
def corner_normals(pos, tri, cos_crease, max_pairwise, normal, rep):
    """Fill normal (3M,3) (each corner's smoothing-group normal, unit, zeros where the group has
    no area) and rep (3M,) (the first corner at the same vertex with the same group) for
    triangles tri (M,3) int64 of pos (N,3) float64; max_pairwise <= 64.  Returns the number of
    degenerate faces."""
    m = tri.shape[0]
    unit = np.empty((m, 3))
    area = np.empty(m)
    angle = np.empty((m, 3))
    degenerate = face_normals_angles(pos, tri, unit, area, angle)
    start, order = _corners_by_vertex(tri, pos.shape[0])
    n = pos.shape[0]
    chunks = min(n, 256)
    # Vertices in chunks with one scratch set each (each vertex writes only its own corners, so
    # the chunks are independent; a prange here was no faster on the shared 2-core machine and
    # doubled the cold compile).
    for chunk in range(chunks):
        lf = np.empty((64, 3))
        lw = np.empty(64)
        acc = np.empty((64, 3))
        mask = np.empty(64, dtype=np.uint64)
        for v in range(chunk * n // chunks, (chunk + 1) * n // chunks):
            s = start[v]
            k = start[v + 1] - s
            if k == 0:
                continue
            if k <= max_pairwise:
                _pairwise_vertex(s, k, order, unit, angle, cos_crease, normal, rep, lf, lw, acc,
                                 mask)
            else:
                _fan_vertex(s, k, order, unit, angle, normal, rep)
    return degenerate


@njit(cache=True, error_model="numpy")
def weld_rows(bits):
    """(new_id (N,), first (K,)) for rows of bits (N,C) uint64 (the raw bit patterns of a
    vertex's attributes): equal rows get one id, ids in order of first occurrence, first[id] =
    the row that introduced it.  An open-addressing hash table, so the order of the input is
    kept (a sort would scatter neighbouring vertices, and the corner pass reads them by
    vertex)."""
    n, width = bits.shape
    size = 16
    while size < 2 * n:
        size *= 2
    slot_mask = np.uint64(size - 1)
    table = np.full(size, -1, dtype=np.int64)
    new_id = np.empty(n, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        h = np.uint64(0x9E3779B97F4A7C15)
        for c in range(width):
            h ^= bits[i, c]
            h *= np.uint64(0xBF58476D1CE4E5B9)
            h ^= h >> np.uint64(31)
        slot = h & slot_mask
        while True:
            t = table[slot]
            if t < 0:
                table[slot] = count
                first[count] = i
                new_id[i] = count
                count += 1
                break
            j = first[t]
            same = True
            for c in range(width):
                if bits[i, c] != bits[j, c]:
                    same = False
                    break
            if same:
                new_id[i] = t
                break
            slot = (slot + np.uint64(1)) & slot_mask
    return new_id, first[:count]


_KERNELS = ("corner_normals", "weld_rows", "degenerate_faces", "split_vertices")


def compile_kernels() -> None:
    """Compile (or load from numba's disk cache) the kernels for the one signature that
    `archwalk.loaders.normals` calls them with: a tetrahedron with a fan-free and a fan vertex."""
    pos = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    tri = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    normal = np.empty((12, 3))
    rep = np.empty(12, dtype=np.int64)
    corner_normals(pos, tri, 0.5, 2, normal, rep)     # max_pairwise 2: vertex 0 takes the fan path
    split_vertices(rep, normal)
    weld_rows(np.ascontiguousarray(pos).view(np.uint64))
    degenerate_faces(pos, tri)


def kernels_cached() -> bool:
    """True when every kernel has an entry in numba's disk cache for this CPU and their current
    source (so the first call loads instead of compiling); False when one has none or numba's
    cache cannot be inspected."""
    try:
        from numba.core.registry import cpu_target

        magic = cpu_target.target_context.codegen().magic_tuple()
        for name in _KERNELS:
            index = globals()[name]._cache._cache_file._load_index()
            if not any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic
                       for key in index):
                return False
        return True
    except Exception:  # noqa: BLE001 - numba internals differ: treat the cache as cold
        return False


@njit(cache=True, error_model="numpy")
def split_vertices(rep, normal):
    """(first (K,) int64, corner_id (3M,) uint32, lost int): the output vertices are the corners
    that are their own representative, numbered in corner order (first[i] = the corner of
    output vertex i); corner_id[c] = the output vertex of corner c (rep[c] <= c, so it is
    numbered already); lost = the number of corners whose normal is all zero (degenerate
    groups)."""
    nc = rep.shape[0]
    corner_id = np.empty(nc, dtype=np.uint32)
    first = np.empty(nc, dtype=np.int64)
    count = 0
    lost = 0
    for c in range(nc):
        r = rep[c]
        if r == c:
            first[count] = c
            corner_id[c] = count
            count += 1
        else:
            corner_id[c] = corner_id[r]
        if normal[c, 0] == 0.0 and normal[c, 1] == 0.0 and normal[c, 2] == 0.0:
            lost += 1
    return first[:count], corner_id, lost
