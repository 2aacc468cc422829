"""The two inner tests of the ray traversal written as 4-wide LLVM vector code (numba intrinsics):
a wide node's 4 child boxes at once (`box4_enter`), and a leaf's up to 4 triangles at once
(`leaf4_test`).  Scene frame, metres, float64 arithmetic.

Why by hand: numba does not vectorise the scalar forms (its SLP vectoriser is off by default,
and switched on it produced 2-wide code with shuffles), and on a big scene these two tests are
most of a query's instructions.  Each function performs the IEEE operations the scalar form in
`archwalk.walk._kernels` / the slab test would, in the same order, without fused or reassociated
arithmetic, and with ordered comparisons (false on NaN, as Python's are), so every answer is
bit-identical to the scalar code; tests/test_raycast_simd.py checks that.

Numba's disk cache checks only the source file of each cached function, not of what it inlines:
after editing this file, delete the cached kernels (``archwalk/walk/__pycache__/*.nbi`` and
``*.nbc``, or the folder NUMBA_CACHE_DIR names), or the range kernels keep the old code.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._bvh4 import WIDE_COLUMNS
from ._kernels import _NOISE, WIDE_SLOT

_EPS = 2.0 ** -53
# Ize's conservative factor for the far slab distance: 1 + 2 * gamma(3).
ROBUST = 1.0 + 2.0 * (3.0 * _EPS) / (1.0 - 3.0 * _EPS)

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_DBL = ir.DoubleType()
_V4D = ir.VectorType(_DBL, 4)
_V4B = ir.VectorType(ir.IntType(1), 4)


def _const(value):
    return ir.Constant(_V4D, [value] * 4)


def _as_i64(builder, value):
    return builder.sext(value, _I64) if value.type.width < 64 else value


def _splat(builder, scalar):
    vec = ir.Constant(_V4D, ir.Undefined)
    for k in range(4):
        vec = builder.insert_element(vec, scalar, _I32(k))
    return vec


def _lanes(builder, vec):
    return [builder.extract_element(vec, _I32(k)) for k in range(4)]


def _bits(builder, mask):
    """A <4 x i1> mask as an int64 with bit k set for lane k."""
    return builder.zext(builder.bitcast(mask, ir.IntType(4)), _I64)


def _fabs(builder, vec):
    fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_V4D, [_V4D]),
                                        "llvm.fabs.v4f64")
    return builder.call(fn, [vec])


@intrinsic
def box4_enter(typingctx, nodes, node, ox, oy, oz, ix, iy, iz, bx, by, bz, t_max):
    """Entry distances (t0, t1, t2, t3) of the ray into the 4 child boxes of wide node ``node``
    within [0, t_max], inf for a child it misses: the slab test with Ize's correction, each
    slab distance ``(float64(bound) - o) * inv``, ``t_near`` the largest of 0 and the near slabs,
    ``t_far`` the smallest of t_max and the far slabs, entered when ``t_near <= t_far * ROBUST``.
    A NaN slab (origin exactly on a slab with a zero direction component) is ignored, which keeps
    the test conservative; an empty slot's inverted box (+inf .. -inf) is never entered.
    ``bx, by, bz`` are the near-slab column bases of `slab_setup`.  The 4 children's bounds of
    one axis are adjacent float32s, so each slab is one load and one widening."""
    if not (isinstance(nodes, types.Array) and nodes.dtype == types.float32
            and isinstance(node, types.Integer) and isinstance(bx, types.Integer)):
        return None
    f64 = types.float64
    sig = types.UniTuple(f64, 4)(nodes, node, f64, f64, f64, f64, f64, f64, bx, by, bz, f64)
    v4f = ir.VectorType(ir.FloatType(), 4)

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        row = builder.mul(_as_i64(builder, args[1]), _I64(WIDE_COLUMNS))
        origin, inverse, bases = args[2:5], args[5:8], args[8:11]

        def slab(column, k):
            ptr = builder.gep(data, [builder.add(row, _as_i64(builder, column))])
            bound = builder.fpext(builder.load(builder.bitcast(ptr, v4f.as_pointer()), align=4),
                                  _V4D)
            return builder.fmul(builder.fsub(bound, _splat(builder, origin[k])),
                                _splat(builder, inverse[k]))

        t_near = _const(0.0)
        t_far = _splat(builder, args[11])
        for k in range(3):
            t = slab(bases[k], k)
            t_near = builder.select(builder.fcmp_ordered(">", t, t_near), t, t_near)
        for k, top in enumerate((12, 20, 28)):
            t = slab(builder.sub(ir.Constant(bases[k].type, top), bases[k]), k)
            t_far = builder.select(builder.fcmp_ordered("<", t, t_far), t, t_far)
        enter = builder.fcmp_ordered("<=", t_near, builder.fmul(t_far, _const(ROBUST)))
        out = builder.select(enter, t_near, _const(float("inf")))
        return context.make_tuple(builder, signature.return_type, _lanes(builder, out))

    return sig, codegen


@intrinsic
def leaf4_test(typingctx, verts, slots, first, count, okx, oky, okz, kx, ky, kz, sx, sy, sz,
               t_max):
    """The watertight test of `archwalk.walk._kernels.tri_intersect` for triangle slots
    first .. first + count - 1 (count 1..4) at once, against the same limit ``t_max``; the
    corners of slot j are the rows ``slots[j, 0:3]`` of ``verts`` (C-contiguous (V, 3) float32
    or float64, and (P, 4) int32).

    Returns (hits, exact, t0, t1, t2, t3): bit k of ``hits`` is set when slot first + k is hit at
    0 <= t <= t_max, at distance tk (the other tk are meaningless); bit k of ``exact`` is set
    when one of that triangle's edge functions rounded to exactly 0, which the scalar test then
    re-evaluates exactly: the caller must run `tri_intersect` on such a slot instead.  Lanes
    past ``count`` read the last slot again and are never set in either mask."""
    if not (isinstance(verts, types.Array) and verts.ndim == 2 and verts.layout == "C"
            and verts.dtype in (types.float32, types.float64)
            and isinstance(slots, types.Array) and slots.ndim == 2 and slots.layout == "C"
            and slots.dtype == types.int32):
        return None
    f64 = types.float64
    sig = types.Tuple((types.int64, types.int64, f64, f64, f64, f64))(
        verts, slots, first, count, f64, f64, f64, kx, ky, kz, f64, f64, f64, f64)
    wide = verts.dtype == types.float32

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        slot_data = context.make_array(signature.args[1])(context, builder, args[1]).data
        first_v = _as_i64(builder, args[2])
        count_v = _as_i64(builder, args[3])
        origin = args[4:7]
        perm = [_as_i64(builder, a) for a in args[7:10]]
        sx_v, sy_v, sz_v = (_splat(builder, a) for a in args[10:13])
        last = builder.sub(builder.add(first_v, count_v), _I64(1))
        slots = []
        for k in range(4):
            slot = builder.add(first_v, _I64(k))
            inside = builder.icmp_signed("<", slot, builder.add(first_v, count_v))
            slots.append(builder.select(inside, slot, last))

        # The vertex row of each corner of the 4 slots, rows[k][vertex]: each slot row is one
        # 16-byte load (its 4 int32), the first 3 of which are the corners' rows.
        v4i = ir.VectorType(_I32, WIDE_SLOT)
        rows = []
        for k in range(4):
            ptr = builder.gep(slot_data, [builder.mul(slots[k], _I64(WIDE_SLOT))])
            row = builder.load(builder.bitcast(ptr, v4i.as_pointer()), align=4)
            rows.append([builder.mul(builder.sext(builder.extract_element(row, _I32(vertex)),
                                                  _I64), _I64(3)) for vertex in range(3)])

        def coordinate(vertex, axis, o):
            """float64(verts[slots[slot, vertex], axis]) - o for the 4 slots."""
            vec = ir.Constant(_V4D, ir.Undefined)
            for k in range(4):
                flat = builder.add(rows[k][vertex], axis)
                value = builder.load(builder.gep(data, [flat]))
                if wide:
                    value = builder.fpext(value, _DBL)
                vec = builder.insert_element(vec, value, _I32(k))
            return builder.fsub(vec, _splat(builder, o))

        fsub, fmul, fadd = builder.fsub, builder.fmul, builder.fadd

        def cmp(op, a, b):
            return builder.fcmp_ordered(op, a, b)

        zero = _const(0.0)
        a = [coordinate(0, perm[k], origin[k]) for k in range(3)]
        b = [coordinate(1, perm[k], origin[k]) for k in range(3)]
        c = [coordinate(2, perm[k], origin[k]) for k in range(3)]
        a_x = fsub(a[0], fmul(sx_v, a[2]))
        a_y = fsub(a[1], fmul(sy_v, a[2]))
        b_x = fsub(b[0], fmul(sx_v, b[2]))
        b_y = fsub(b[1], fmul(sy_v, b[2]))
        c_x = fsub(c[0], fmul(sx_v, c[2]))
        c_y = fsub(c[1], fmul(sy_v, c[2]))
        p_u, q_u = fmul(c_x, b_y), fmul(c_y, b_x)
        p_v, q_v = fmul(a_x, c_y), fmul(a_y, c_x)
        p_w, q_w = fmul(b_x, a_y), fmul(b_y, a_x)
        u, v, w = fsub(p_u, q_u), fsub(p_v, q_v), fsub(p_w, q_w)
        exact = builder.or_(builder.or_(cmp("==", u, zero), cmp("==", v, zero)),
                            cmp("==", w, zero))
        below = builder.or_(builder.or_(cmp("<", u, zero), cmp("<", v, zero)), cmp("<", w, zero))
        above = builder.or_(builder.or_(cmp(">", u, zero), cmp(">", v, zero)), cmp(">", w, zero))
        outside = builder.and_(below, above)
        det = fadd(fadd(u, v), w)
        scale = _fabs(builder, p_u)
        for term in (q_u, p_v, q_v, p_w, q_w):
            scale = fadd(scale, _fabs(builder, term))
        flat = builder.or_(cmp("==", det, zero),
                           cmp("<=", _fabs(builder, det), fmul(_const(_NOISE), scale)))
        t_num = fadd(fadd(fmul(u, fmul(sz_v, a[2])), fmul(v, fmul(sz_v, b[2]))),
                     fmul(w, fmul(sz_v, c[2])))
        t_lim = fmul(_splat(builder, args[13]), det)
        beyond = builder.select(
            cmp(">", det, zero),
            builder.or_(cmp("<", t_num, zero), cmp(">", t_num, t_lim)),
            builder.or_(cmp(">", t_num, zero), cmp("<", t_num, t_lim)))
        t = builder.fdiv(t_num, det)
        valid = ir.Constant(_V4B, ir.Undefined)
        for k in range(4):
            valid = builder.insert_element(
                valid, builder.icmp_signed("<", _I64(k), count_v), _I32(k))
        miss = builder.or_(builder.or_(outside, flat), beyond)
        hits = builder.and_(builder.and_(builder.not_(miss), valid), builder.not_(exact))
        exact = builder.and_(exact, valid)
        values = [_bits(builder, hits), _bits(builder, exact)] + _lanes(builder, t)
        return context.make_tuple(builder, signature.return_type, values)

    return sig, codegen
