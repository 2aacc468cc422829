"""The compiled (numba) form of `archwalk.loaders.normals`' corner normals and weld: the same
method as the numpy code there (which stays as the reference and as the path taken when
compiling would cost more than it saves, see `normals.use_compiled`), with the same vertex
splitting and normals equal to ~3e-15.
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
   (valence <= ``max_pairwise``; the partner sets first, then one sum per group) or groups them
   by quantised face direction (fan centres), exactly as the numpy code does, and stores per
   slot the slot of its group's first corner (in a separate int32 array), and in that first
   slot's record the group's normal;
4. corners, in order: a corner that is its group's first gets the next output vertex (so output
   vertices are numbered by their first corner, as in the numpy code) and its normal is
   written out, the others take their group's; then each output vertex's position.

`split_normals` runs the passes on one thread; `split_in_parts` cuts each into P parts that
its caller runs on P threads (`archwalk.loaders.normals`), with the same results bit for bit:
pass 1 counts each face range's corners per vertex on its own and gives a vertex's slots to
the ranges in face order (so slots stay in corner order), pass 2 fills each range's slots with
that range's cursor, pass 3 cuts the vertices into ranges of about equal slots and also counts
each range's groups by the part of their first corner (so pass 4 knows where each part's
output vertices start), and pass 4 leaves a corner whose group's first corner lies in an
earlier part (known from the slot alone) to a last pass after all parts are numbered.

`weld_classes` finds bit-identical vertices with a hash table whose entries carry 31 bits of
the hash beside the row, so a vertex without a twin costs one table read and no row compare.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# acos(x) = sqrt(1 - x) P(x) on [0, 1], P of degree 17 (a Chebyshev least-squares fit of
# acos(x) / sqrt(1 - x), which is analytic there, to 40-digit values; within 5 ulp, 9e-16, of
# the exact acos on [-1, 1], tests/test_normals_compiled.py).  Unlike fdlibm's rational form
# (one or two divisions, a branch at |x| = 0.5 that a mesh's random angles mispredict) it has
# no division and one well-predicted branch (x < 0: not for the two smaller angles of a face).
_ACOS_P = (1.5707963267948966, -0.21460183660241727, 0.08904862253437368, -0.05079281395946,
           0.033681273928618354, -0.02437415368377773, 0.01867071194026789,
           -0.014876088587496578, 0.012169439182598269, -0.010061558892498552,
           0.008188707402711888, -0.006292738981397178, 0.0043240457653709865,
           -0.0024982306724771856, 0.001134243133533205, -0.00037240633876675134,
           7.769345398425487e-05, -7.674044968443306e-06)
_PI = 3.14159265358979311600e+00


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _acos(x):
    """acos(x) in radians for x in [-1, 1] (clamped), within 5 ulp (9e-16) of the exact value."""
    a = min(abs(x), 1.0)
    c = _ACOS_P
    # Estrin's scheme: a short dependency chain, so the two angles of a face overlap
    a2 = a * a
    a4 = a2 * a2
    a8 = a4 * a4
    p = (((c[0] + c[1] * a) + (c[2] + c[3] * a) * a2)
         + ((c[4] + c[5] * a) + (c[6] + c[7] * a) * a2) * a4) \
        + ((((c[8] + c[9] * a) + (c[10] + c[11] * a) * a2)
            + ((c[12] + c[13] * a) + (c[14] + c[15] * a) * a2) * a4)
           + (c[16] + c[17] * a) * a8) * a8
    y = math.sqrt(1.0 - a) * p
    return y if x >= 0.0 else _PI - y


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _angle(dot, length_product):
    cos = dot / length_product if length_product > 0 else 1.0
    return _acos(min(1.0, max(-1.0, cos)))


@njit(cache=True, error_model="numpy", nogil=True)
def count_corners(tri, f0, f1, vertex_class, welded, count):
    """Pass 1 for the faces f0..f1 (one part): count (N,) int64 = the number of their corners
    at each vertex; vertex = vertex_class[index] when ``welded``.  False when an index is
    outside [0, N)."""
    n_vertices = count.shape[0]
    count[:] = 0
    for f in range(f0, f1):
        for k in range(3):
            v = tri[f, k]
            if v < 0 or v >= n_vertices:
                return False
            if welded:
                v = vertex_class[v]
            count[v] += 1
    return True


@njit(cache=True, error_model="numpy", nogil=True)
def part_starts(cursor):
    """Pass 1's end: cursor (P,N) int64, each row a part's `count_corners`, becomes each
    part's first slot at each vertex: the slots of a vertex are its part 0 corners, then its
    part 1 corners, ..., so with the parts in face order the slots stay in corner order (a
    stable counting sort however many parts there are)."""
    parts, n_vertices = cursor.shape
    total = 0
    for v in range(n_vertices):
        for p in range(parts):
            count = cursor[p, v]
            cursor[p, v] = total
            total += count


@njit(cache=True, error_model="numpy", nogil=True)
def face_records(pos, tri, f0, f1, vertex_class, welded, start, record, slot_of):
    """Pass 2 for the faces f0..f1 (one part, ``start`` its row of `part_starts`' cursor):
    record[slot] = (face unit normal x, y, z, corner angle in radians) for each of their
    corners, slot_of[corner] (int32) = its slot; start[v] advances to the end of the part's
    slots at vertex v (so the last part's row ends as each vertex's end).  The normal and the
    degenerate test are those of `normals.face_normals`, bit for bit (c - a is -(a - c)
    exactly); of the three angles the largest (opposite the longest edge, >= 60 degrees) is
    pi minus the other two, which saves an acos and stays within ~4e-16 rad, and each other
    one's cosine divides by one square root of the product of its edges' squared lengths.
    Degenerate faces have a zero normal, so their angle weighs nothing and is 0.  Returns the
    number of degenerate faces."""
    degenerate = 0
    for f in range(f0, f1):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        if welded:
            a, b, c = vertex_class[a], vertex_class[b], vertex_class[c]
        # edge k leaves corner k: ab = b - a, bc = c - b, ca = a - c
        abx, aby, abz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
        bcx, bcy, bcz = pos[c, 0] - pos[b, 0], pos[c, 1] - pos[b, 1], pos[c, 2] - pos[b, 2]
        cax, cay, caz = pos[a, 0] - pos[c, 0], pos[a, 1] - pos[c, 1], pos[a, 2] - pos[c, 2]
        # face normal from e1 = b - a, e2 = c - a = -ca exactly (as np.cross(b - a, c - a))
        cx = abz * cay - aby * caz
        cy = abx * caz - abz * cax
        cz = aby * cax - abx * cay
        length = math.sqrt(cx * cx + cy * cy + cz * cz)
        ab2 = abx * abx + aby * aby + abz * abz
        ca2 = cax * cax + cay * cay + caz * caz
        scale = ab2 + ca2
        ux = uy = uz = w0 = w1 = w2 = 0.0
        if length > 1e-12 * scale:
            ux, uy, uz = cx / length, cy / length, cz / length
            bc2 = bcx * bcx + bcy * bcy + bcz * bcz
            # the angle at corner k lies between edge k and the reversed edge k-1
            if bc2 >= ca2 and bc2 >= ab2:
                w1 = _angle(-(bcx * abx + bcy * aby + bcz * abz), math.sqrt(bc2 * ab2))
                w2 = _angle(-(cax * bcx + cay * bcy + caz * bcz), math.sqrt(ca2 * bc2))
                w0 = math.pi - w1 - w2
            elif ca2 >= ab2:
                w0 = _angle(-(abx * cax + aby * cay + abz * caz), math.sqrt(ab2 * ca2))
                w2 = _angle(-(cax * bcx + cay * bcy + caz * bcz), math.sqrt(ca2 * bc2))
                w1 = math.pi - w0 - w2
            else:
                w0 = _angle(-(abx * cax + aby * cay + abz * caz), math.sqrt(ab2 * ca2))
                w1 = _angle(-(bcx * abx + bcy * aby + bcz * abz), math.sqrt(bc2 * ab2))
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
def _set_normal(record, s, ax, ay, az, length, sx, sy, sz):
    """record[s]'s normal = (ax, ay, az) normalised (length: its length); where that has no
    length (a group of degenerate faces) the vertex's smooth sum (sx, sy, sz) normalised, or
    +Y."""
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
def _pairwise_vertex(s, k, record, rep, cos_crease, lf, lw, mask):
    """One vertex of valence k <= 64, slots s..s+k: every corner's normal is the angle-weighted
    sum over the corners whose face normal is within the crease of its own; corners with the
    same set of such partners share the first one's vertex copy: rep[slot] = the slot of its
    group's first corner, whose record's normal becomes the group's.  lf (64,3), lw, mask
    (64,) are scratch."""
    for i in range(k):
        lf[i, 0] = record[s + i, 0]
        lf[i, 1] = record[s + i, 1]
        lf[i, 2] = record[s + i, 2]
        lw[i] = record[s + i, 3]
        mask[i] = np.uint64(0)
    # close(i, j) is symmetric: each pair's dot product is computed once, and only the partner
    # sets are built here (without branches); the sums are made once per group below.
    for i in range(k):
        xi, yi, zi = lf[i, 0], lf[i, 1], lf[i, 2]
        row = mask[i] | (np.uint64(xi * xi + yi * yi + zi * zi > cos_crease) << np.uint64(i))
        for j in range(i + 1, k):
            close = np.uint64(xi * lf[j, 0] + yi * lf[j, 1] + zi * lf[j, 2] > cos_crease)
            row |= close << np.uint64(j)
            mask[j] |= close << np.uint64(i)
        mask[i] = row
    smooth_done = False
    sx = sy = sz = 0.0
    for i in range(k):
        j = 0
        while mask[j] != mask[i]:
            j += 1
        rep[s + i] = s + j
        if j == i:
            # the group's partners in increasing order: the summation order of the numpy code
            ax = ay = az = 0.0
            partners = mask[i]
            for q in range(k):
                if (partners >> np.uint64(q)) & np.uint64(1):
                    ax += lf[q, 0] * lw[q]
                    ay += lf[q, 1] * lw[q]
                    az += lf[q, 2] * lw[q]
            length = math.sqrt(ax * ax + ay * ay + az * az)
            if not smooth_done and not length > 1e-30:
                # from the scratch copy: earlier groups' normals have overwritten records
                for q in range(k):
                    sx += lf[q, 0] * lw[q]
                    sy += lf[q, 1] * lw[q]
                    sz += lf[q, 2] * lw[q]
                smooth_done = True
            _set_normal(record, s + i, ax, ay, az, length, sx, sy, sz)


@njit(cache=True, error_model="numpy", nogil=True)
def _fan_vertex(s, k, record, rep):
    """One vertex of high valence, slots s..s+k: its corners grouped by face direction rounded
    to 1/40 (about 1.5 degrees; round half to even as np.round), each group sharing one normal
    and copy (rep, the record's normal: as `_pairwise_vertex`)."""
    keys = np.empty(k, dtype=np.int64)
    for i in range(k):
        key = 0
        for a in range(3):
            key = key * 81 + (np.int64(np.rint(record[s + i, a] * 40.0)) + 40)
        keys[i] = key
    by_key = np.argsort(keys, kind="mergesort")   # stable: a group's first is its lowest slot
    sx, sy, sz = _smooth_sum(record, s, k)
    sums = np.empty((k, 3))
    first_of = np.empty(k, dtype=np.int64)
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
            first_of[by_key[g]] = first
        g0 = g1
    # the normals overwrite the records only now: the sums above read them
    for i in range(k):
        rep[s + i] = s + first_of[i]
        if first_of[i] == i:
            ax, ay, az = sums[i, 0], sums[i, 1], sums[i, 2]
            _set_normal(record, s + i, ax, ay, az, math.sqrt(ax * ax + ay * ay + az * az),
                        sx, sy, sz)


@njit(cache=True, error_model="numpy", nogil=True)
def split_normals(pos, tri, vertex_class, welded, cos_crease, max_pairwise, work):
    """Split the vertices of triangles tri (M,3) int64 over pos (N,3) float64 at hard edges, all
    passes on this thread (one part); returns (the number K of output vertices, the number of
    zero-area faces), or (-1, 0) when an index is outside pos.  ``welded``: vertex i is read as
    vertex_class[i] (int32 (N,), from `weld_classes`; ignored otherwise); max_pairwise <= 64;
    3M < 2**31.  ``work`` = `split_work` (N, M, 1): (cursor (1,N) int64, record (3M,4)
    float64, corner (3M,) int32, first_vertex (3M,) int64, normal (3M,3) float64, rep (3M,)
    int32, position (3M,3) float64), allocated by the caller (numpy asks the kernel for huge
    pages, which makes first touching them far cheaper than numba's own allocations).
    Results: first_vertex[:K] the input vertex of each output vertex, position[:K] its
    position (pos[first_vertex[:K]]), normal[:K] its unit normal, corner (as uint32) the
    output vertex of each corner, numbered in the order of their first corners.  The same
    results as the passes run in parts on several threads (`archwalk.loaders.normals`)."""
    cursor, record, corner, first_vertex, normal, rep, position = work
    m = tri.shape[0]
    if not count_corners(tri, 0, m, vertex_class, welded, cursor[0]):
        return -1, 0
    part_starts(cursor)
    degenerate = face_records(pos, tri, 0, m, vertex_class, welded, cursor[0], record, corner)
    firsts = np.zeros(1, dtype=np.int64)
    group_vertices(cursor, 0, cursor.shape[1], record, rep, cos_crease, max_pairwise, firsts)
    count, _ = number_corners(tri, 0, 3 * m, vertex_class, welded, cursor, 0, corner, record,
                              rep, first_vertex, normal, 0)
    gather_positions(pos, first_vertex, 0, count, position)
    return count, degenerate


@njit(cache=True, error_model="numpy", nogil=True)
def group_vertices(cursor, v0, v1, record, rep, cos_crease, max_pairwise, firsts):
    """Pass 3 for the vertices v0..v1 (any range: vertices are independent): their smoothing
    groups.  cursor (P,N) as `face_records` left it, its last row each vertex's end (its start
    is the previous vertex's end).  rep[slot] (int32) = the slot of its group's first corner,
    whose record's normal becomes the group's normal (the other records are only read: a
    separate 4-byte rep, not the angle's field, keeps their cache lines clean and pass 4's
    reads small).  firsts (P,) int64 += the number of groups whose first corner is in each
    part (pass 4 numbers each part's from the sum of the earlier parts')."""
    lf = np.empty((64, 3))
    lw = np.empty(64)
    mask = np.empty(64, dtype=np.uint64)
    parts = cursor.shape[0]
    end = cursor[parts - 1]
    begin = end[v0 - 1] if v0 > 0 else 0
    for v in range(v0, v1):
        k = end[v] - begin
        if 0 < k <= max_pairwise:
            _pairwise_vertex(begin, k, record, rep, cos_crease, lf, lw, mask)
        elif k > max_pairwise:
            _fan_vertex(begin, k, record, rep)
        p = 0
        for s in range(begin, end[v]):
            if rep[s] == s:
                while s >= cursor[p, v]:
                    p += 1
                firsts[p] += 1
        begin = end[v]


@njit(cache=True, error_model="numpy", nogil=True)
def number_corners(tri, c0, c1, vertex_class, welded, cursor, part, corner, record, rep,
                   first_vertex, normal, offset):
    """Pass 4 for the corners c0..c1 of part ``part``, in corner order: corner[c] (the slot of
    corner c) becomes its output vertex, the part's output vertices numbered from ``offset``;
    first_vertex, normal as `split_normals`.  A numbered group's first slot's rep holds -(its
    output vertex + 1) where its own slot was, so one read answers both questions.  A corner
    whose group's first corner is in an earlier part (its slot below that part's end at the
    vertex, cursor[part - 1]) may not be numbered yet (another thread's): it is left as
    -(its slot + 1) for `deferred_corners`.  Returns (offset + the part's output vertices,
    the number of corners left)."""
    # part 0 leaves none: its own loop without the test (which slowed the loop by ~25 %)
    if part == 0:
        return _number_range(tri, c0, c1, vertex_class, welded, cursor[0], False, corner,
                             record, rep, first_vertex, normal, offset)
    return _number_range(tri, c0, c1, vertex_class, welded, cursor[part - 1], True, corner,
                         record, rep, first_vertex, normal, offset)


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _number_range(tri, c0, c1, vertex_class, welded, earlier_end, may_leave, corner, record,
                  rep, first_vertex, normal, offset):
    """`number_corners`' loop; earlier_end (N,): the end of the earlier parts' slots at each
    vertex, read only where ``may_leave``."""
    flat = tri.reshape(corner.shape[0])
    count = offset
    left = 0
    for c in range(c0, c1):
        s = corner[c]
        r = rep[s]
        if r == s:
            rep[s] = -(count + 1)
            v = flat[c]
            first_vertex[count] = vertex_class[v] if welded else v
            normal[count, 0] = record[s, 0]
            normal[count, 1] = record[s, 1]
            normal[count, 2] = record[s, 2]
            corner[c] = count
            count += 1
        elif may_leave and r < earlier_end[vertex_class[flat[c]] if welded else flat[c]]:
            corner[c] = -(s + 1)
            left += 1
        else:
            corner[c] = -rep[r] - 1   # r's corner comes before c in this part: numbered
    return count, left


@njit(cache=True, error_model="numpy", nogil=True)
def gather_positions(pos, first_vertex, k0, k1, position):
    """position[k] = pos[first_vertex[k]] for k in k0..k1 (after pass 4; a loop of its own:
    written inside pass 4 the copies made that pass slower than this and it together)."""
    for k in range(k0, k1):
        v = first_vertex[k]
        position[k, 0] = pos[v, 0]
        position[k, 1] = pos[v, 1]
        position[k, 2] = pos[v, 2]


@njit(cache=True, error_model="numpy", nogil=True)
def deferred_corners(corner, c0, c1, rep):
    """After every part's `number_corners`: the corners c0..c1 they left (-(slot + 1)) take
    their group's output vertex."""
    for c in range(c0, c1):
        if corner[c] < 0:
            r = rep[-corner[c] - 1]
            corner[c] = -rep[r] - 1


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
    """The number of faces of tri (M,3) int64 over pos (N,3) float64 whose normal the split's
    face pass (`face_records`) sets to zero (the same test, for meshes that keep their own
    normals and so are never split)."""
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


_KERNELS = ("split_normals", "count_corners", "part_starts", "face_records", "group_vertices",
            "number_corners", "gather_positions", "deferred_corners", "weld_classes",
            "degenerate_faces")


def split_work(n_vertices: int, n_triangles: int, parts: int = 1) -> tuple:
    """The ``work`` arrays of `split_normals` (parts = 1) or of the passes run in ``parts``
    parts (uninitialised numpy arrays; the cursor is (parts, N))."""
    nc = 3 * n_triangles
    return (np.empty((parts, n_vertices), dtype=np.int64), np.empty((nc, 4)),
            np.empty(nc, dtype=np.int32), np.empty(nc, dtype=np.int64), np.empty((nc, 3)),
            np.empty(nc, dtype=np.int32), np.empty((nc, 3)))


def weld_table(n_rows: int) -> np.ndarray:
    """The empty hash table of `weld_classes` for ``n_rows`` rows."""
    size = 16
    while size < 2 * n_rows:
        size *= 2
    return np.full(size, -1, dtype=np.int64)


def serially(calls) -> list:
    """The results of ``calls`` (functions of no arguments), called in order on this thread:
    `split_in_parts`' runner where no other thread helps."""
    return [call() for call in calls]


def split_in_parts(pos, tri, vertex_class, welded, cos_crease, max_pairwise, work, run=serially):
    """`split_normals` with each pass cut into P parts (P = work's cursor rows, `split_work`):
    the faces and corners in P consecutive ranges, the vertices in P ranges of about equal
    slots; ``run`` calls a pass's P kernel calls (functions of no arguments; the kernels
    release the interpreter lock, so a runner that calls them on P threads runs them at once)
    and returns their results in order.  Bit for bit the same results as `split_normals`."""
    cursor, record, corner, first_vertex, normal, rep, position = work
    parts, n_vertices = cursor.shape
    m, nc = len(tri), 3 * len(tri)
    face_cut = [m * p // parts for p in range(parts + 1)]
    if not all(run([lambda p=p: count_corners(tri, face_cut[p], face_cut[p + 1], vertex_class,
                                              welded, cursor[p]) for p in range(parts)])):
        return -1, 0
    part_starts(cursor)
    degenerate = sum(run([lambda p=p: face_records(pos, tri, face_cut[p], face_cut[p + 1],
                                                   vertex_class, welded, cursor[p], record,
                                                   corner) for p in range(parts)]))
    vertex_cut = [0, *np.searchsorted(cursor[parts - 1], [nc * p // parts
                                                           for p in range(1, parts)]).tolist(),
                  n_vertices]
    firsts = np.zeros((parts, parts), dtype=np.int64)   # [vertex range, part of the corner]
    run([lambda p=p: group_vertices(cursor, vertex_cut[p], vertex_cut[p + 1], record, rep,
                                    cos_crease, max_pairwise, firsts[p]) for p in range(parts)])
    offset = np.concatenate([[0], np.cumsum(firsts.sum(axis=0))]).tolist()
    numbered = run([lambda p=p: number_corners(tri, 3 * face_cut[p], 3 * face_cut[p + 1],
                                               vertex_class, welded, cursor, p, corner, record,
                                               rep, first_vertex, normal, offset[p])
                    for p in range(parts)])
    left = [p for p in range(1, parts) if numbered[p][1]]

    def last_pass(p):
        # each part's own output vertices' positions, and the corners it left
        gather_positions(pos, first_vertex, offset[p], offset[p + 1], position)
        if p in left:
            deferred_corners(corner, 3 * face_cut[p], 3 * face_cut[p + 1], rep)
    run([lambda p=p: last_pass(p) for p in range(parts)])
    return offset[parts], degenerate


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
    work = split_work(4, 4, 2)
    split_in_parts(pos, tri, vertex_class, True, 0.5, 2, work)
    deferred_corners(work[2], 0, 0, work[5])   # (the tetrahedron leaves no corner to it)
    degenerate_faces(pos, tri)


def kernels_cached() -> bool:
    """True when every kernel has an entry in numba's disk cache for this CPU and their current
    source (so the first call loads instead of compiling); False when one has none or numba's
    cache cannot be inspected."""
    from archwalk.loaders.numba_cache import disk_cached

    return disk_cached(globals()[name] for name in _KERNELS)
