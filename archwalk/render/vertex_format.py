"""The GPU scene's compact vertex: position 3 x float32 (scene frame, metres) and the unit normal
in octahedral encoding as 2 x int16 (16 bytes a vertex, half the 32 of position 3f + normal 3f +
uv 2f); uvs travel in a buffer of their own (2 x float32), made only when some primitive has
them.

Octahedral encoding (Meyer et al. 2010, "On floating-point normal vectors"; Cigolle et al. 2014,
"A survey of efficient representations for independent unit vectors"): the unit sphere is
projected onto the octahedron |x| + |y| + |z| = 1, whose lower half is folded over the upper
one, giving a point of the square [-1, 1]^2; that point is stored as snorm16 (value * 32767).
The largest angle between a unit normal and its decoded vector is below 7e-5 rad (0.004 deg;
`tests/test_vertex_format.py` checks 1e-4 rad) — far below what a shaded pixel can show.  Positions stay float:
quantising them would move geometry by up to half a step of the object's extent.

mesh.vert.glsl decodes it (`oct_decode`, the same arithmetic as `octahedral_decode`); a zero
normal (degenerate triangles) is stored as +Y, which gbuffer.frag.glsl puts in its place anyway.
"""

from __future__ import annotations

import numpy as np

OCT_SCALE = 32767.0      # snorm16: the shader reads the ints as floats and divides by this
VERTEX_DTYPE = np.dtype([("position", "<f4", 3), ("normal", "<i2", 2)])
VERTEX_FORMAT = "3f 2i2"   # moderngl: i2 is converted to float without normalising
BYTES_PER_VERTEX = VERTEX_DTYPE.itemsize   # 16
UV_FORMAT = "2f"
BYTES_PER_UV = 8


def octahedral_encode(normals) -> np.ndarray:
    """(N, 3) normals (any length > 0; float32 or float64) -> (N, 2) int16 octahedral code.
    Works in float32 on the given rows only (callers pass chunks, not the whole scene); one
    column at a time with no boolean gathers, since it runs on the window's thread before the
    first frame."""
    n = np.asarray(normals, dtype=np.float32).reshape(-1, 3)
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    l1 = np.abs(x)
    l1 += np.abs(y)
    l1 += np.abs(z)
    zero = l1 == 0.0          # a zero normal: +Y, what the G-buffer uses for it
    l1[zero] = 1.0
    px = x / l1
    py = y / l1
    py[zero] = 1.0
    lower = z < 0.0           # the lower half folds over the upper one
    out = np.empty((len(n), 2), np.int16)
    for col, a, b in ((0, px, py), (1, py, px)):
        folded = 1.0 - np.abs(b)
        folded *= np.where(a >= 0.0, np.float32(1.0), np.float32(-1.0))
        v = np.where(lower, folded, a)
        np.clip(v, -1.0, 1.0, out=v)
        v *= np.float32(OCT_SCALE)
        np.rint(v, out=v)
        out[:, col] = v
    return out


def octahedral_decode(code) -> np.ndarray:
    """(N, 2) int16 octahedral code -> (N, 3) float32 unit vectors (mesh.vert.glsl's oct_decode)."""
    f = np.asarray(code, dtype=np.float32).reshape(-1, 2) / np.float32(OCT_SCALE)
    n = np.empty((len(f), 3), np.float32)
    n[:, :2] = f
    n[:, 2] = 1.0 - np.abs(f).sum(axis=1)
    t = np.maximum(-n[:, 2], 0.0)[:, None]
    n[:, :2] += np.where(n[:, :2] >= 0.0, -t, t)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def pack_vertices(positions, normals) -> np.ndarray:
    """(N,) `VERTEX_DTYPE` records of (N, 3) scene-frame positions (m) and normals."""
    out = np.empty(len(positions), VERTEX_DTYPE)
    out["position"] = positions
    out["normal"] = octahedral_encode(normals)
    return out
