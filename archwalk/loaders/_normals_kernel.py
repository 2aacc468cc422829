"""The compiled (numba) form of `archwalk.loaders.normals`' corner normals and weld: the same
method as the numpy code there (which stays as the reference and as the path taken when
compiling would cost more than it saves, see `normals.use_compiled`), with the same vertex
splitting and normals equal to ~1e-16.
Every array argument is C-contiguous with the dtypes documented, so each kernel has exactly one
compiled signature, the one `compile_kernels` compiles (the viewer's warm-up process calls it, so
that later starts find it in numba's disk cache).

`split_normals` makes four passes, laid out so that only one of them scatters per corner (the
per-vertex work reads memory in order; a corner pass that read each corner's face normal and
angle where its face lies cost ~4 cache misses per corner):

1. valence: the number of corners of each vertex, then their starting slots (a counting sort,
   stable: the corners of a vertex keep their corner order);
2. faces, in order: each face's unit normal and its corners' angles, written into its corners'
   slots as one 32-byte record (normal, angle);
3. vertices, in order: each vertex reads its records (contiguous), compares its corners pairwise
   (valence <= ``max_pairwise``) or groups them by quantised face direction (fan centres),
   exactly as the numpy code does, and stores per slot the slot of its group's first corner, and
   in that first slot's record the group's normal;
4. corners, in order: a corner that is its group's first gets the next output vertex (so output
   vertices are numbered by their first corner, as in the numpy code), the others take their
   group's.

`weld_classes` finds bit-identical vertices with a hash table whose entries carry 31 bits of
the hash beside the row, so a vertex without a twin costs one table read and no row compare.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# fdlibm's acos (e_acos.c, error < 1 ulp; libm's acos costs ~23 ns here, and two of them a
# face were a third of the corner pass): a rational approximation around 0 and, for |x| >= 0.5,
# of acos as 2 asin(sqrt((1 - |x|) / 2)).
_PIO2_HI = 1.57079632679489655800e+00
_PIO2_LO = 6.12323399573676603587e-17
_PI = 3.14159265358979311600e+00
_PS = (1.66666666666666657415e-01, -3.25565818622400915405e-01, 2.01212532134862925881e-01,
       -4.00555345006794114027e-02, 7.91534994289814532176e-04, 3.47933107596021167570e-05)
_QS = (-2.40339491173441421878e+00, 2.02094576023350569471e+00, -6.88283971605453293030e-01,
       7.70381505559019352791e-02)


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _acos_ratio(z):
    p = z * (_PS[0] + z * (_PS[1] + z * (_PS[2] + z * (_PS[3] + z * (_PS[4] + z * _PS[5])))))
    q = 1.0 + z * (_QS[0] + z * (_QS[1] + z * (_QS[2] + z * _QS[3])))
    return p / q


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _acos(x):
    """acos(x) in radians for x in [-1, 1], within 1 ulp of libm's."""
    if x >= 1.0:
        return 0.0
    if x <= -1.0:
        return _PI + 2.0 * _PIO2_LO
    if abs(x) < 0.5:
        return _PIO2_HI - (x - (_PIO2_LO - x * _acos_ratio(x * x)))
    if x < 0.0:
        z = (1.0 + x) * 0.5
        s = math.sqrt(z)
        return _PI - 2.0 * (s + (_acos_ratio(z) * s - _PIO2_LO))
    z = (1.0 - x) * 0.5
    s = math.sqrt(z)
    t = s * 134217729.0          # Veltkamp split: df = s to 26 bits, so df * df is exact
    df = t - (t - s)
    c = (z - df * df) / (s + df)
    return 2.0 * (df + (_acos_ratio(z) * s + c))


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _angle(dot, length_product):
    cos = dot / length_product if length_product > 0 else 1.0
    return _acos(min(1.0, max(-1.0, cos)))


@njit(cache=True, error_model="numpy", nogil=True)
def _count_corners(tri, vertex_class, welded, start):
    """Pass 1: start (N,) int64 = the first slot of each vertex's corners (an exclusive prefix
    sum of the valences); vertex = vertex_class[index] when ``welded``.  False when an index
    is outside [0, N)."""
    n_vertices = start.shape[0]
    start[:] = 0
    for f in range(tri.shape[0]):
        for k in range(3):
            v = tri[f, k]
            if v < 0 or v >= n_vertices:
                return False
            if welded:
                v = vertex_class[v]
            start[v] += 1
    total = 0
    for v in range(n_vertices):
        count = start[v]
        start[v] = total
        total += count
    return True


@njit(cache=True, error_model="numpy", nogil=True)
def _face_records(pos, tri, vertex_class, welded, start, record, slot_of):
    """Pass 2: record[slot] = (face unit normal x, y, z, corner angle in radians) for every
    corner, slot_of[corner] (int32) = its slot; start[v] advances to the end of vertex v's
    slots.  The normal and the degenerate test are those of `normals.face_normals`; of the
    three angles the largest (opposite the longest edge, >= 60 degrees) is pi minus the
    other two, which saves an acos and stays within ~4e-16 rad.  Degenerate faces have a zero
    normal, so their angle weighs nothing and is 0.  Returns the number of degenerate
    faces."""
    degenerate = 0
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        if welded:
            a, b, c = vertex_class[a], vertex_class[b], vertex_class[c]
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
        ab2 = abx * abx + aby * aby + abz * abz
        scale = ab2 + (e2x * e2x + e2y * e2y + e2z * e2z)
        ux = uy = uz = w0 = w1 = w2 = 0.0
        if length > 1e-12 * scale:
            ux, uy, uz = cx / length, cy / length, cz / length
            bc2 = bcx * bcx + bcy * bcy + bcz * bcz
            ca2 = cax * cax + cay * cay + caz * caz
            lab, lbc, lca = math.sqrt(ab2), math.sqrt(bc2), math.sqrt(ca2)
            # the angle at corner k lies between edge k and the reversed edge k-1
            if bc2 >= ca2 and bc2 >= ab2:
                w1 = _angle(-(bcx * abx + bcy * aby + bcz * abz), lbc * lab)
                w2 = _angle(-(cax * bcx + cay * bcy + caz * bcz), lca * lbc)
                w0 = math.pi - w1 - w2
            elif ca2 >= ab2:
                w0 = _angle(-(abx * cax + aby * cay + abz * caz), lab * lca)
                w2 = _angle(-(cax * bcx + cay * bcy + caz * bcz), lca * lbc)
                w1 = math.pi - w0 - w2
            else:
                w0 = _angle(-(abx * cax + aby * cay + abz * caz), lab * lca)
                w1 = _angle(-(bcx * abx + bcy * aby + bcz * abz), lbc * lab)
                w2 = math.pi - w0 - w1
        else:
            degenerate += 1
        for k in range(3):
            v = a if k == 0 else (b if k == 1 else c)
            s = start[v]
            start[v] = s + 1
            record[s, 0] = ux
            record[s, 1] = uy
            record[s, 2] = uz
            record[s, 3] = w0 if k == 0 else (w1 if k == 1 else w2)
            slot_of[3 * f + k] = s
    return degenerate


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _set_normal(record, s, ax, ay, az, sx, sy, sz):
    """record[s]'s normal = (ax, ay, az) normalised; where that has no length (a group of
    degenerate faces) the vertex's smooth sum (sx, sy, sz) normalised, or +Y."""
    length = math.sqrt(ax * ax + ay * ay + az * az)
    if not length > 1e-30:
        ax, ay, az = sx, sy, sz
        length = math.sqrt(ax * ax + ay * ay + az * az)
        if not length > 1e-30:
            ax, ay, az, length = 0.0, 1.0, 0.0, 1.0
    record[s, 0] = ax / length
    record[s, 1] = ay / length
    record[s, 2] = az / length


@njit(cache=True, error_model="numpy", nogil=True)
def _smooth_sum(record, s, k):
    """The angle-weighted sum of the face normals of slots s..s+k (in slot order, which is
    corner order: the summation order of `normals.smooth_vertex_normals`)."""
    sx = sy = sz = 0.0
    for i in range(s, s + k):
        sx += record[i, 0] * record[i, 3]
        sy += record[i, 1] * record[i, 3]
        sz += record[i, 2] * record[i, 3]
    return sx, sy, sz


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _pairwise_vertex(s, k, record, cos_crease, lf, lw, acc, mask):
    """One vertex of valence k <= 64, slots s..s+k: every corner's normal is the angle-weighted
    sum over the corners whose face normal is within the crease of its own; corners with the
    same set of such partners share the first one's vertex copy.  lf, acc (64,3), lw, mask
    (64,) are scratch."""
    for i in range(k):
        lf[i, 0] = record[s + i, 0]
        lf[i, 1] = record[s + i, 1]
        lf[i, 2] = record[s + i, 2]
        lw[i] = record[s + i, 3]
        mask[i] = np.uint64(0)
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        acc[i, 2] = 0.0
    # close(i, j) is symmetric: each pair's dot product is computed once; every acc[i] sums
    # its partners in increasing order, so corners with the same partners get the same sum.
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
    smooth_done = False
    sx = sy = sz = 0.0
    for i in range(k):
        j = 0
        while mask[j] != mask[i]:
            j += 1
        record[s + i, 3] = s + j       # the angle was copied to lw: the field now holds the rep
        if j == i:
            ax, ay, az = acc[i, 0], acc[i, 1], acc[i, 2]
            if not smooth_done and not math.sqrt(ax * ax + ay * ay + az * az) > 1e-30:
                # from the scratch copy: earlier groups' normals have overwritten records
                for q in range(k):
                    sx += lf[q, 0] * lw[q]
                    sy += lf[q, 1] * lw[q]
                    sz += lf[q, 2] * lw[q]
                smooth_done = True
            _set_normal(record, s + i, ax, ay, az, sx, sy, sz)


@njit(cache=True, error_model="numpy", nogil=True)
def _fan_vertex(s, k, record):
    """One vertex of high valence, slots s..s+k: its corners grouped by face direction rounded
    to 1/40 (about 1.5 degrees; round half to even as np.round), each group sharing one normal
    and copy."""
    keys = np.empty(k, dtype=np.int64)
    for i in range(k):
        key = 0
        for a in range(3):
            key = key * 81 + (np.int64(np.rint(record[s + i, a] * 40.0)) + 40)
        keys[i] = key
    by_key = np.argsort(keys, kind="mergesort")   # stable: a group's first is its lowest slot
    sx, sy, sz = _smooth_sum(record, s, k)
    sums = np.empty((k, 3))
    rep = np.empty(k, dtype=np.int64)
    g0 = 0
    while g0 < k:
        g1 = g0 + 1
        while g1 < k and keys[by_key[g1]] == keys[by_key[g0]]:
            g1 += 1
        ax = ay = az = 0.0
        for g in range(g0, g1):
            i = s + by_key[g]
            ax += record[i, 0] * record[i, 3]
            ay += record[i, 1] * record[i, 3]
            az += record[i, 2] * record[i, 3]
        first = by_key[g0]
        sums[first, 0], sums[first, 1], sums[first, 2] = ax, ay, az
        for g in range(g0, g1):
            rep[by_key[g]] = first
        g0 = g1
    # the normals and reps overwrite the records only now: the sums above read them
    for i in range(k):
        record[s + i, 3] = s + rep[i]
        if rep[i] == i:
            _set_normal(record, s + i, sums[i, 0], sums[i, 1], sums[i, 2], sx, sy, sz)


@njit(cache=True, error_model="numpy", nogil=True)
def split_normals(pos, tri, vertex_class, welded, cos_crease, max_pairwise, work):
    """Split the vertices of triangles tri (M,3) int64 over pos (N,3) float64 at hard edges;
    returns (the number K of output vertices, the number of zero-area faces), or (-1, 0) when
    an index is outside pos.  ``welded``: vertex i is read as vertex_class[i] (int32 (N,), from
    `weld_classes`; ignored otherwise); max_pairwise <= 64; 3M < 2**31.  ``work`` = (start
    (N,) int64, record (3M,4) float64, corner (3M,) int32, first_vertex (3M,) int64, normal
    (3M,3) float64), allocated by the caller (numpy asks the kernel for huge pages, which
    makes first touching them far cheaper than numba's own allocations).  Results:
    first_vertex[:K] the input vertex of each output vertex, normal[:K] its unit normal,
    corner (as uint32) the output vertex of each corner, numbered in the order of their first
    corners."""
    start, record, corner, first_vertex, normal = work
    if not _count_corners(tri, vertex_class, welded, start):
        return -1, 0
    degenerate = _face_records(pos, tri, vertex_class, welded, start, record, corner)
    _group_vertices(start, record, cos_crease, max_pairwise)
    count = _number_corners(tri, vertex_class, welded, corner, record, first_vertex, normal)
    return count, degenerate


@njit(cache=True, error_model="numpy", nogil=True)
def _group_vertices(end, record, cos_crease, max_pairwise):
    """Pass 3: every vertex's smoothing groups; end[v] = the end of vertex v's slots (its start
    is the previous vertex's end).  Each record's angle is replaced by the slot of its group's
    first corner, whose record's normal becomes the group's normal."""
    lf = np.empty((64, 3))
    lw = np.empty(64)
    acc = np.empty((64, 3))
    mask = np.empty(64, dtype=np.uint64)
    begin = 0
    for v in range(end.shape[0]):
        k = end[v] - begin
        if 0 < k <= max_pairwise:
            _pairwise_vertex(begin, k, record, cos_crease, lf, lw, acc, mask)
        elif k > max_pairwise:
            _fan_vertex(begin, k, record)
        begin = end[v]


@njit(cache=True, error_model="numpy", nogil=True)
def _number_corners(tri, vertex_class, welded, corner, record, first_vertex, normal):
    """Pass 4, in corner order: corner[c] (the slot of corner c) becomes its output vertex;
    first_vertex, normal as `split_normals`.  A numbered group's first record holds
    -(its output vertex + 1) where the rep slot was, so one cache line answers both
    questions.  Returns K."""
    nc = corner.shape[0]
    flat = tri.reshape(nc)
    count = 0
    for c in range(nc):
        s = corner[c]
        r = np.int64(record[s, 3])
        if r == s:
            record[s, 3] = -(count + 1)
            v = flat[c]
            first_vertex[count] = vertex_class[v] if welded else v
            normal[count, 0] = record[s, 0]
            normal[count, 1] = record[s, 1]
            normal[count, 2] = record[s, 2]
            corner[c] = count
            count += 1
        else:
            corner[c] = -np.int64(record[r, 3]) - 1   # r's corner comes before c: numbered
    return count


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _plus_zero(bits):
    """The bits of a float64 with -0.0 read as 0.0 (equal numbers weld)."""
    return np.uint64(0) if bits == np.uint64(0x8000000000000000) else bits


@njit(cache=True, error_model="numpy", nogil=True)
def weld_classes(bits, vertex_class, table):
    """Fill vertex_class (N,) int32 with, for each row of bits (N,C) uint64 (the raw bit
    patterns of a vertex's float64 attributes), the first row equal to it (-0.0 = 0.0);
    returns the number of distinct rows.  table: int64, a power of two >= 2N long, filled
    with -1 (the caller's, for huge pages): an open-addressing hash table of (31 hash bits <<
    32 | row) entries, so a row is compared only with rows of the same hash bits."""
    n, width = bits.shape
    slot_mask = np.uint64(table.shape[0] - 1)
    distinct = 0
    for i in range(n):
        h = np.uint64(0x9E3779B97F4A7C15)
        for c in range(width):
            h ^= _plus_zero(bits[i, c])
            h *= np.uint64(0xBF58476D1CE4E5B9)
            h ^= h >> np.uint64(31)
        tag = np.int64(h >> np.uint64(33))
        slot = h & slot_mask
        while True:
            entry = table[slot]
            if entry < 0:
                table[slot] = (tag << 32) | i
                vertex_class[i] = i
                distinct += 1
                break
            if (entry >> 32) == tag:
                j = entry & 0xFFFFFFFF
                same = True
                for c in range(width):
                    if _plus_zero(bits[i, c]) != _plus_zero(bits[j, c]):
                        same = False
                        break
                if same:
                    vertex_class[i] = j
                    break
            slot = (slot + np.uint64(1)) & slot_mask
    return distinct


@njit(cache=True, error_model="numpy", nogil=True)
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


_KERNELS = ("split_normals", "weld_classes", "degenerate_faces")


def split_work(n_vertices: int, n_triangles: int) -> tuple:
    """The ``work`` arrays of `split_normals` (uninitialised numpy arrays)."""
    nc = 3 * n_triangles
    return (np.empty(n_vertices, dtype=np.int64), np.empty((nc, 4)), np.empty(nc, dtype=np.int32),
            np.empty(nc, dtype=np.int64), np.empty((nc, 3)))


def weld_table(n_rows: int) -> np.ndarray:
    """The empty hash table of `weld_classes` for ``n_rows`` rows."""
    size = 16
    while size < 2 * n_rows:
        size *= 2
    return np.full(size, -1, dtype=np.int64)


def compile_kernels() -> None:
    """Compile (or load from numba's disk cache) the kernels for the one signature that
    `archwalk.loaders.normals` calls them with: a tetrahedron with a fan-free and a fan vertex,
    plain and welded."""
    pos = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    tri = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    vertex_class = np.empty(4, dtype=np.int32)
    weld_classes(np.ascontiguousarray(pos).view(np.uint64), vertex_class,
                 np.full(16, -1, dtype=np.int64))
    split_normals(pos, tri, vertex_class, True, 0.5, 2, split_work(4, 4))   # vertex 0: a fan
    degenerate_faces(pos, tri)


def kernels_cached() -> bool:
    """True when every kernel has an entry in numba's disk cache for this CPU and their current
    source (so the first call loads instead of compiling); False when one has none or numba's
    cache cannot be inspected."""
    from archwalk.loaders.numba_cache import disk_cached

    return disk_cached(globals()[name] for name in _KERNELS)
