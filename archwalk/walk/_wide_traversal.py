"""Traversal of the 4-wide BVH (layout in `archwalk.walk._bvh4`) for one ray: nearest hit and
any hit.  Scene frame, metres, float64 arithmetic on float32 boxes and on triangles given as
vertex rows in leaf-slot order over float32 or float64 vertices (``verts``, ``slots``: see
`archwalk.walk._kernels`).

Each visit of a wide node tests its 4 child boxes at once with the slab test and Ize's
correction ("Robust BVH Ray Traversal", JCGT 2013; `archwalk.walk._simd.box4_enter`): the far
distance is scaled by 1 + 2*gamma(3) so rounding can never cull a box the ray really enters; the
boxes themselves are rounded outward, so they always contain their triangles.  A leaf's
triangles are tested at once too (`archwalk.walk._simd.leaf4_test`).  The children the ray
enters go on the stack with their entry distances, sorted without branches (`push_sorted`) so
the nearest is visited next; popped entries farther than the best hit so far are dropped.  A
stack entry >= 0 is a wide node, < 0 a leaf: ``-1 - (first * 8 + count)``.

Every pushed entry is prefetched into L2 (``llvm.prefetch``: both lines of a node; the first and last
line of a leaf's slot rows for the nearest hit, the first for any hit) as it is pushed: a cold
query otherwise waits on one cache miss after another, and the siblings' lines can arrive while
the nearest child is being visited.  Batches use `archwalk.walk._group_traversal`, which hides
the misses better by taking several rays in turns.  Functions are
``inline="always"`` so each range kernel of `archwalk.walk._batches` gets its own copy without
per-call array reference counting.

Numba's disk cache checks only the source file of each cached function, not of what it inlines:
after editing this file, delete the cached kernels (``archwalk/walk/__pycache__/*.nbi`` and
``*.nbc``, or the folder NUMBA_CACHE_DIR names), or the range kernels keep the old code.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._bvh4 import COL_CHILD, COL_COUNT, WIDE, WIDE_COLUMNS
from ._bvh_build import LEAF_SIZE
from ._kernels import WIDE_SLOT, input_index, ray_setup, tri_intersect
from ._simd import ROBUST as _ROBUST
from ._simd import box4_enter, leaf4_test
if LEAF_SIZE > 4:
    raise ImportError("leaf4_test tests at most 4 triangles per leaf; LEAF_SIZE is "
                      f"{LEAF_SIZE}")
_LEAF_SHIFT = 3          # a leaf entry packs (first << 3) | count, count <= LEAF_SIZE < 8
_LEAF_MASK = 7
_LINE = 64               # bytes per cache line


@intrinsic
def prefetch(typingctx, arr, index):
    """Hint the CPU to fetch the cache line holding element ``index`` of the C-contiguous array
    ``arr`` (flat element index).  No effect on results; an out-of-range address is harmless."""
    if not isinstance(arr, types.Array) or not isinstance(index, types.Integer):
        return None
    sig = types.void(arr, index)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        # Read access, data cache, locality 2 (x86 prefetcht1: into L2, not L1).  Measured on the
        # 500k sphere, same-process A/B: 9-ray queries 15.5-18.4 us against 17.8-19.7 with
        # prefetcht0 (locality 3) and 19.9 with prefetchnta; batches 4-15 % faster.  Nine rays
        # in turns ask for ~20 lines at once, more than L1's fill buffers hold.
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(2), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def prefetch_node(nodes, node):
    """Both cache lines of wide node ``node``."""
    prefetch(nodes, node * WIDE_COLUMNS)
    prefetch(nodes, node * WIDE_COLUMNS + WIDE_COLUMNS // 2)


@njit(cache=True, error_model="numpy", inline="always")
def prefetch_leaf(slots, first, count):
    """Every cache line of the rows of triangle slots first .. first + count - 1."""
    step = _LINE // slots.itemsize
    end = (first + count) * WIDE_SLOT
    for e in range(first * WIDE_SLOT, end, step):
        prefetch(slots, e)
    prefetch(slots, end - 1)


@njit(cache=True, error_model="numpy", inline="always")
def prefetch_leaf_vertices(verts, slots, entry):
    """The vertex rows of the triangles of leaf entry ``entry`` (< 0), read from their slot
    rows."""
    first, count = leaf_range(entry)
    for j in range(first, first + count):
        for v in range(3):
            prefetch(verts, slots[j, v] * 3)


@njit(cache=True, error_model="numpy", inline="always")
def leaf_entry(first, count):
    return -1 - ((first << _LEAF_SHIFT) | count)


@njit(cache=True, error_model="numpy", inline="always")
def leaf_range(entry):
    """(first slot, count) of a leaf stack entry (< 0)."""
    code = -1 - entry
    return code >> _LEAF_SHIFT, code & _LEAF_MASK


@njit(cache=True, error_model="numpy", inline="always")
def slab_setup(dx, dy, dz):
    """Inverse direction and each axis's near-slab column base in a wide node (min x / y / z at
    columns 0 / 4 / 8, max at 12 / 16 / 20), by the sign of the direction."""
    ix = 1.0 / dx
    iy = 1.0 / dy
    iz = 1.0 / dz
    bx = 0 if ix >= 0.0 else 12
    by = 4 if iy >= 0.0 else 16
    bz = 8 if iz >= 0.0 else 20
    return ix, iy, iz, bx, by, bz


@njit(cache=True, error_model="numpy", inline="always")
def push_child(nodes, nodes_i, slots, node, c, hit, stack_n, sp):
    """Push child ``c`` of wide node ``node`` if ``hit``, and prefetch what it points to; returns
    the new stack pointer (the caller stores the entry distance beside it).  Written without
    branches (the entry is stored either way and the pointer advances by ``hit``; a prefetch that
    is not needed goes to the current node or the first slot row, already in cache): whether a
    ray enters a box is a coin toss to the branch predictor, and a mispredicted branch costs as
    much as the arithmetic of a whole box test."""
    link = nodes_i[node, COL_CHILD + c]
    count = nodes_i[node, COL_COUNT + c]
    leaf = count > 0
    stack_n[sp] = leaf_entry(link, count) if leaf else link
    # The first line of a leaf only: prefetching each of its 2-3 lines in a loop cost more on
    # warm queries than it saved on cold ones (measured).
    prefetch_node(nodes, link if (hit and not leaf) else node)
    prefetch(slots, link * WIDE_SLOT if (hit and leaf) else 0)
    return sp + (1 if hit else 0)


@njit(cache=True, error_model="numpy", inline="always")
def prefetch_entry(nodes, slots, entry):
    """The memory a stack entry points to: both lines of a node, or the first and last line of
    a leaf's slot rows.  Without branches (the prefetches the entry does not need go to element
    0, already in cache): whether the next entry is a node or a leaf is a coin toss to the
    branch predictor."""
    leaf = entry < 0
    node = 0 if leaf else entry
    first, count = leaf_range(entry)
    first_e = first * WIDE_SLOT if leaf else 0
    last_e = (first + count) * WIDE_SLOT - 1 if leaf else 0
    prefetch(nodes, node * WIDE_COLUMNS)
    prefetch(nodes, node * WIDE_COLUMNS + WIDE_COLUMNS // 2)
    prefetch(slots, first_e)
    prefetch(slots, last_e)


@njit(cache=True, error_model="numpy", inline="always")
def _put(nodes_i, stack_n, stack_t, node, c, t, slot):
    link = nodes_i[node, COL_CHILD + c]
    count = nodes_i[node, COL_COUNT + c]
    stack_n[slot] = leaf_entry(link, count) if count > 0 else link
    stack_t[slot] = t


@njit(cache=True, error_model="numpy", inline="always")
def push_sorted(nodes_i, stack_n, stack_t, node, sp, spare, t0, t1, t2, t3):
    """Push the children of ``node`` the ray enters (entry distance < inf) farthest first, so the
    nearest pops next, and return the new stack pointer.  Without branches: each child's slot is
    its rank among the 4 distances, computed from the 6 pairwise comparisons (the misses, at inf,
    rank first and are shifted out); a missed child is written to ``spare``, a slot no entry
    uses.  How many children a ray enters is a coin toss to the branch predictor, and a sorting
    network that branches on it mispredicts about once per node."""
    b01 = 1 if t0 >= t1 else 0
    b02 = 1 if t0 >= t2 else 0
    b03 = 1 if t0 >= t3 else 0
    b12 = 1 if t1 >= t2 else 0
    b13 = 1 if t1 >= t3 else 0
    b23 = 1 if t2 >= t3 else 0
    h0 = t0 < np.inf
    h1 = t1 < np.inf
    h2 = t2 < np.inf
    h3 = t3 < np.inf
    hits = (1 if h0 else 0) + (1 if h1 else 0) + (1 if h2 else 0) + (1 if h3 else 0)
    low = sp - (WIDE - hits)
    _put(nodes_i, stack_n, stack_t, node, 0, t0, low + 3 - b01 - b02 - b03 if h0 else spare)
    _put(nodes_i, stack_n, stack_t, node, 1, t1, low + 2 + b01 - b12 - b13 if h1 else spare)
    _put(nodes_i, stack_n, stack_t, node, 2, t2, low + 1 + b02 + b12 - b23 if h2 else spare)
    _put(nodes_i, stack_n, stack_t, node, 3, t3, low + b03 + b13 + b23 if h3 else spare)
    return sp + hits


@njit(cache=True, error_model="numpy", inline="always")
def stack_size(depth):
    """Entries a traversal stack needs for a wide tree ``depth`` nodes deep: at most 3 pending
    siblings per level on the current path plus the 4 children just pushed, and the spare slot
    `push_sorted` writes missed children to (the last one)."""
    return 3 * depth + 5


@njit(cache=True, error_model="numpy", inline="always")
def traversal_setup(ox, oy, oz, dx, dy, dz):
    """What both traversals need per ray: the watertight test's axis permutation and shear
    (`ray_setup`), the origin in the permuted axes, and the slab test's inverse direction and
    column bases (`slab_setup`)."""
    kx, ky, kz, sx, sy, sz = ray_setup(dx, dy, dz)
    ix, iy, iz, bx, by, bz = slab_setup(dx, dy, dz)
    o = (ox, oy, oz)
    return kx, ky, kz, sx, sy, sz, o[kx], o[ky], o[kz], ix, iy, iz, bx, by, bz


@njit(cache=True, error_model="numpy", inline="always")
def _nearer(slots, t, j, best_t, best_j):
    """Whether a hit at t on slot j replaces the nearest so far.  A hit exactly at t_max counts;
    a miss (inf) never does.  Of hits at the same distance (a ray through a shared edge or
    vertex) the lowest input index wins, so the answer does not depend on the tree's layout or
    visiting order."""
    return t < best_t or (t == best_t and t < np.inf
                          and (best_j < 0 or input_index(slots, j) < input_index(slots, best_j)))


@njit(cache=True, error_model="numpy", inline="always")
def _leaf_nearest_scalar(verts, slots, first, count, okx, oky, okz, kx, ky, kz, sx, sy, sz,
                         best_t, best_j):
    """`leaf_nearest` one triangle at a time, each against the nearest hit so far."""
    for j in range(first, first + count):
        t = tri_intersect(verts, slots, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, best_t)
        if _nearer(slots, t, j, best_t, best_j):
            best_t = t
            best_j = j
    return best_t, best_j


@njit(cache=True, error_model="numpy", inline="always")
def leaf_nearest(verts, slots, entry, okx, oky, okz, kx, ky, kz, sx, sy, sz, best_t, best_j):
    """The nearest hit so far, (t, slot), after testing the triangles of leaf entry ``entry``.

    The leaf's triangles are tested at once against the current nearest (`leaf4_test`).  When
    at most one of them is hit that is the answer the one-by-one loop would give: a triangle
    beyond the current nearest is beyond any nearer limit too.  When several are hit (a ray
    through a shared edge or vertex) or one needs the exact edge re-evaluation, the loop runs
    (`_leaf_nearest_scalar`), so ties and exact decisions are the scalar code's."""
    first, count = leaf_range(entry)
    hits, exact, t0, t1, t2, t3 = leaf4_test(verts, slots, first, count, okx, oky, okz, kx, ky,
                                             kz, sx, sy, sz, best_t)
    if exact != 0 or (hits & (hits - 1)) != 0:
        return _leaf_nearest_scalar(verts, slots, first, count, okx, oky, okz, kx, ky, kz, sx,
                                    sy, sz, best_t, best_j)
    if hits != 0:
        lane = 0 if hits == 1 else (1 if hits == 2 else (2 if hits == 4 else 3))
        t = t0 if hits == 1 else (t1 if hits == 2 else (t2 if hits == 4 else t3))
        j = first + lane
        if _nearer(slots, t, j, best_t, best_j):
            best_t = t
            best_j = j
    return best_t, best_j


@njit(cache=True, error_model="numpy", inline="always")
def closest_hit(nodes, nodes_i, verts, slots, stack_n, stack_t, ox, oy, oz, dx, dy, dz, t_max):
    """Nearest hit of a unit-direction ray at 0 <= t <= t_max: (t, slot) or (inf, -1); of equally
    near hits the lowest input index (``slots``' last column) wins."""
    if nodes.shape[0] == 0:
        return np.inf, -1
    kx, ky, kz, sx, sy, sz, okx, oky, okz, ix, iy, iz, bx, by, bz = traversal_setup(
        ox, oy, oz, dx, dy, dz)
    best_t = t_max
    best_j = -1
    entry = 0
    sp = 0
    spare = stack_n.shape[0] - 1
    while True:
        if entry >= 0:
            base = sp
            t0, t1, t2, t3 = box4_enter(nodes, entry, ox, oy, oz, ix, iy, iz, bx, by, bz,
                                        best_t)
            sp = push_sorted(nodes_i, stack_n, stack_t, entry, sp, spare, t0, t1, t2, t3)
            # Ask for every pushed child's memory now: the siblings' lines can arrive while the
            # nearest child is being visited.
            for e in range(base, sp):
                prefetch_entry(nodes, slots, stack_n[e])
        else:
            best_t, best_j = leaf_nearest(verts, slots, entry, okx, oky, okz, kx, ky, kz, sx, sy,
                                          sz, best_t, best_j)
        # Pop the next entry that may still hold a nearer hit.
        found = False
        while sp > 0:
            sp -= 1
            if stack_t[sp] <= best_t * _ROBUST:
                entry = stack_n[sp]
                found = True
                break
        if not found:
            break
    if best_j < 0:
        return np.inf, -1
    return best_t, best_j


@njit(cache=True, error_model="numpy", inline="always")
def any_hit(nodes, nodes_i, verts, slots, stack_n, ox, oy, oz, dx, dy, dz, t_max):
    """True if the unit-direction ray hits anything at 0 <= t <= t_max."""
    if nodes.shape[0] == 0:
        return False
    kx, ky, kz, sx, sy, sz, okx, oky, okz, ix, iy, iz, bx, by, bz = traversal_setup(
        ox, oy, oz, dx, dy, dz)
    entry = 0
    sp = 0
    while True:
        if entry >= 0:
            t0, t1, t2, t3 = box4_enter(nodes, entry, ox, oy, oz, ix, iy, iz, bx, by, bz,
                                        t_max)
            sp = push_child(nodes, nodes_i, slots, entry, 0, t0 < np.inf, stack_n, sp)
            sp = push_child(nodes, nodes_i, slots, entry, 1, t1 < np.inf, stack_n, sp)
            sp = push_child(nodes, nodes_i, slots, entry, 2, t2 < np.inf, stack_n, sp)
            sp = push_child(nodes, nodes_i, slots, entry, 3, t3 < np.inf, stack_n, sp)
        else:
            first, count = leaf_range(entry)
            hits, exact, _, _, _, _ = leaf4_test(verts, slots, first, count, okx, oky, okz, kx,
                                                 ky, kz, sx, sy, sz, t_max)
            if hits != 0:
                return True
            for k in range(count if exact != 0 else 0):
                if (exact >> k) & 1 and tri_intersect(verts, slots, first + k, okx, oky, okz,
                                                      kx, ky, kz, sx, sy, sz, t_max) != np.inf:
                    return True
        if sp == 0:
            break
        sp -= 1
        entry = stack_n[sp]
    return False
