"""Nearest-hit traversal of a group of rays taken in turns: each ray visits one node or leaf, then
the next ray does, round robin, until every ray is done.  Scene frame, metres, float64; the same
per-ray algorithm and tie rule as `archwalk.walk._wide_traversal.closest_hit`, so every answer is
identical.

Why in turns: a query on a big scene waits on one cache miss after another, because a ray cannot
ask for its next node before it has read the current one.  Each ray prefetches the entry it will
visit next as it pops it, and the turns of the other rays give that line time to arrive, so the
misses of different rays overlap instead of queueing.  Children are pushed in order without
branches (`push_sorted`), as in `closest_hit`.  Costs: each ray's state is stored and reloaded at every turn.

Memory: two flat buffers, float64 and int64, of ``GROUP`` rows of ``row_size(depth)`` values; a
row is the ray's state (``STATE`` columns, below) followed by its stack (entry distances in the
float row, entries in the int row), and the stack pointer is an absolute index.  Two buffers
instead of a dozen small arrays, and no per-row views: numba allocates each array and counts
references on every view, which a 9-ray query would feel.

Numba's disk cache checks only the source file of each cached function, not of what it inlines:
after editing this file, delete the cached kernels (``archwalk/walk/__pycache__/*.nbi`` and
``*.nbc``, or the folder NUMBA_CACHE_DIR names), or the range kernels keep the old code.
"""

from __future__ import annotations

from numba import njit

from ._wide_traversal import (_ROBUST, box4_enter, leaf_nearest, prefetch_entry,
                              prefetch_leaf_vertices, push_sorted, stack_size, traversal_setup)

GROUP = 16   # rays taken in turns per group (a 9-ray query is one group)
# Rays still running from which a leaf takes two turns (see `closest_hits`).  Measured (house and
# house split, one thread, same process against one turn): batches of 50k rays 6-10 % faster
# with it, 9-ray collision queries 3-7 % slower, so a 9-ray query never uses it.
_SPLIT_LEAVES_MIN = 10
STATE = 16   # state columns at the start of each row of both buffers
# float row: origin, permuted origin, shear, inverse direction, nearest distance, unit direction
_OX, _OY, _OZ, _OKX, _OKY, _OKZ, _SX, _SY, _SZ, _IX, _IY, _IZ, BEST_T, DIR_X, DIR_Y, DIR_Z = \
    range(STATE)
# int row: permutation, slab column bases, current entry, stack pointer, nearest slot (-1: none),
# still running (1/0), the ray's index in the caller's arrays, whether the current entry (a leaf)
# has had its vertices asked for (1/0)
_KX, _KY, _KZ, _BX, _BY, _BZ, _ENTRY, _SP, BEST_J, _LIVE, RAY, _ASKED = range(12)


@njit(cache=True, error_model="numpy", inline="always")
def row_size(depth):
    """Values per row for a wide tree ``depth`` nodes deep: the state, then the stack."""
    return STATE + stack_size(depth)


@njit(cache=True, error_model="numpy", inline="always")
def start_ray(buf_f, buf_i, r, row, ray, ox, oy, oz, dx, dy, dz, t_max):
    """Set row r (``row`` values per row) for ray number ``ray``, the unit-direction ray
    o + t d, 0 <= t <= t_max, starting at the root."""
    kx, ky, kz, sx, sy, sz, okx, oky, okz, ix, iy, iz, bx, by, bz = traversal_setup(
        ox, oy, oz, dx, dy, dz)
    f = r * row
    buf_f[f + _OX] = ox
    buf_f[f + _OY] = oy
    buf_f[f + _OZ] = oz
    buf_f[f + _OKX] = okx
    buf_f[f + _OKY] = oky
    buf_f[f + _OKZ] = okz
    buf_f[f + _SX] = sx
    buf_f[f + _SY] = sy
    buf_f[f + _SZ] = sz
    buf_f[f + _IX] = ix
    buf_f[f + _IY] = iy
    buf_f[f + _IZ] = iz
    buf_f[f + BEST_T] = t_max
    buf_f[f + DIR_X] = dx
    buf_f[f + DIR_Y] = dy
    buf_f[f + DIR_Z] = dz
    buf_i[f + _KX] = kx
    buf_i[f + _KY] = ky
    buf_i[f + _KZ] = kz
    buf_i[f + _BX] = bx
    buf_i[f + _BY] = by
    buf_i[f + _BZ] = bz
    buf_i[f + _ENTRY] = 0
    buf_i[f + _SP] = f + STATE
    buf_i[f + BEST_J] = -1
    buf_i[f + _LIVE] = 1
    buf_i[f + RAY] = ray
    buf_i[f + _ASKED] = 0


@njit(cache=True, error_model="numpy", inline="always")
def closest_hits(nodes, nodes_i, verts, slots, buf_f, buf_i, row, n):
    """Run rows 0 .. n-1 (set by `start_ray`) to the end; afterwards row r's nearest hit is
    buf_f[r * row + BEST_T], buf_i[r * row + BEST_J]: (t, slot), slot -1 for a miss.  Of equally
    near hits the lowest input index (``slots``' last column) wins."""
    if nodes.shape[0] == 0:
        for r in range(n):
            buf_i[r * row + BEST_J] = -1
        return
    live = n
    while live > 0:
        for r in range(n):
            f = r * row
            if buf_i[f + _LIVE] == 0:
                continue
            entry = buf_i[f + _ENTRY]
            sp = buf_i[f + _SP]
            best_t = buf_f[f + BEST_T]
            best_j = buf_i[f + BEST_J]
            if entry >= 0:
                ox = buf_f[f + _OX]
                oy = buf_f[f + _OY]
                oz = buf_f[f + _OZ]
                ix = buf_f[f + _IX]
                iy = buf_f[f + _IY]
                iz = buf_f[f + _IZ]
                bx = buf_i[f + _BX]
                by = buf_i[f + _BY]
                bz = buf_i[f + _BZ]
                base = sp
                t0, t1, t2, t3 = box4_enter(nodes, entry, ox, oy, oz, ix, iy, iz, bx, by, bz,
                                            best_t)
                sp = push_sorted(nodes_i, buf_i, buf_f, entry, sp, f + row - 1, t0, t1, t2, t3)
                if live <= 2:
                    # Too few rays left to hide a miss behind: ask for every child now.
                    for e in range(base, sp - 1):
                        prefetch_entry(nodes, slots, buf_i[e])
            elif buf_i[f + _ASKED] == 0 and live >= _SPLIT_LEAVES_MIN:
                # A leaf takes two turns: this one reads its slot rows (prefetched when it was
                # popped) and asks for the vertex rows they name, the next one tests it, so the
                # other rays' turns hide the vertices' misses as they hide the nodes'.
                prefetch_leaf_vertices(verts, slots, entry)
                buf_i[f + _ASKED] = 1
                continue
            else:
                buf_i[f + _ASKED] = 0
                okx = buf_f[f + _OKX]
                oky = buf_f[f + _OKY]
                okz = buf_f[f + _OKZ]
                sx = buf_f[f + _SX]
                sy = buf_f[f + _SY]
                sz = buf_f[f + _SZ]
                kx = buf_i[f + _KX]
                ky = buf_i[f + _KY]
                kz = buf_i[f + _KZ]
                best_t, best_j = leaf_nearest(verts, slots, entry, okx, oky, okz, kx, ky, kz, sx,
                                              sy, sz, best_t, best_j)
                buf_f[f + BEST_T] = best_t
                buf_i[f + BEST_J] = best_j
            # Pop the next entry that may still hold a nearer hit, and ask for its memory now:
            # it is read at this ray's next turn.
            bottom = f + STATE
            found = False
            while sp > bottom:
                sp -= 1
                if buf_f[sp] <= best_t * _ROBUST:
                    entry = buf_i[sp]
                    found = True
                    break
            buf_i[f + _ENTRY] = entry
            buf_i[f + _SP] = sp
            if found:
                prefetch_entry(nodes, slots, entry)
            else:
                buf_i[f + _LIVE] = 0
                live -= 1
