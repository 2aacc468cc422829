"""three.js JSON geometries (format 4) -> numpy arrays in the geometry's own frame.

Reads ``BufferGeometry`` (plain and interleaved attributes, with or without an index, groups)
and the parametric types of the three.js editor that architecture uses (``BoxGeometry``,
``PlaneGeometry``, ``SphereGeometry``, ``CylinderGeometry``), built as three.js builds them,
vertex order, uvs and groups included.  Texture coordinates are returned in three.js's
convention (v = 0 at the image's bottom when ``texture.flipY``); `archwalk.loaders.threejs`
converts them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from archwalk.loaders.gltf_uri import describe

ARRAY_TYPES = {
    "Int8Array": np.int8, "Uint8Array": np.uint8, "Uint8ClampedArray": np.uint8,
    "Int16Array": np.int16, "Uint16Array": np.uint16, "Int32Array": np.int32,
    "Uint32Array": np.uint32, "Float32Array": np.float32, "Float64Array": np.float64,
}
MAX_SEGMENTS = 1024  # parametric geometries: more segments than this are refused


class GeometryError(Exception):
    """The geometry is malformed; ``str(exc)`` says how (one line, without the geometry name)."""


@dataclass
class LocalGeometry:
    positions: np.ndarray                 # (N, 3) float64, geometry frame
    normals: np.ndarray | None            # (N, 3) float32
    uvs: np.ndarray | None                # (N, 2) float64, three.js convention
    index: np.ndarray | None              # (K,) uint32, validated < N; None = non-indexed
    groups: list[tuple[int, int, int]] = field(default_factory=list)  # (start, count, material)


def parse_geometry(geo: dict) -> LocalGeometry | None:
    """The geometry, or None for a type that is not read (the caller warns)."""
    kind = geo.get("type")
    if kind in ("BufferGeometry", None):
        data = geo.get("data")
        if not isinstance(data, dict):
            raise GeometryError("BufferGeometry has no 'data' object")
        return _buffer_geometry(data)
    if kind in ("BoxGeometry", "BoxBufferGeometry"):
        return _box(geo)
    if kind in ("PlaneGeometry", "PlaneBufferGeometry"):
        return _plane(geo)
    if kind in ("SphereGeometry", "SphereBufferGeometry"):
        return _sphere(geo)
    if kind in ("CylinderGeometry", "CylinderBufferGeometry"):
        return _cylinder(geo)
    return None


# --- BufferGeometry ---------------------------------------------------------------------------
def typed_array(values, type_name, what: str) -> np.ndarray:
    """A JSON array of numbers as a flat numpy array of the named JavaScript typed array
    (``"Float32Array"``...); `GeometryError` naming ``what`` if it is not one."""
    if not isinstance(type_name, str) or type_name not in ARRAY_TYPES:
        raise GeometryError(f"{what}: unknown array type {type_name!r}")
    if not isinstance(values, list):
        raise GeometryError(f"{what}: 'array' must be a JSON array of numbers")
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise GeometryError(f"{what}: 'array' contains something that is not a number") from None
    if arr.ndim != 1:
        raise GeometryError(f"{what}: 'array' must be a flat array of numbers")
    dtype = np.dtype(ARRAY_TYPES[type_name])
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        if len(arr) and (not np.all(np.isfinite(arr)) or arr.min() < info.min
                         or arr.max() > info.max or np.any(arr != np.round(arr))):
            raise GeometryError(f"{what}: values do not fit a {type_name}")
        return arr.astype(dtype)
    return arr.astype(dtype)


def _to_float(arr: np.ndarray, normalized: bool) -> np.ndarray:
    out = arr.astype(np.float64)
    if normalized and arr.dtype.kind in "iu":
        info = np.iinfo(arr.dtype)
        out /= float(info.max)
        if info.min < 0:
            np.maximum(out, -1.0, out=out)
    return out


def _attribute(data: dict, attr, name: str, size: int) -> np.ndarray:
    """An attribute as (N, size) float64."""
    what = f"attribute '{name}'"
    if not isinstance(attr, dict):
        raise GeometryError(f"{what} must be a JSON object")
    item = attr.get("itemSize")
    if item != size:
        raise GeometryError(f"{what}: itemSize must be {size}, not {item!r}")
    normalized = bool(attr.get("normalized", False))
    if attr.get("isInterleavedBufferAttribute"):
        return _interleaved(data, attr, what, size, normalized)
    arr = typed_array(attr.get("array"), attr.get("type"), what)
    if len(arr) % size:
        raise GeometryError(f"{what}: {len(arr)} values is not a multiple of itemSize {size}")
    return _to_float(arr, normalized).reshape(-1, size)


def _interleaved(data: dict, attr: dict, what: str, size: int, normalized: bool) -> np.ndarray:
    buffers = data.get("interleavedBuffers", {})
    arrays = data.get("arrayBuffers", {})
    ib = buffers.get(attr.get("data")) if isinstance(buffers, dict) else None
    if not isinstance(ib, dict):
        raise GeometryError(f"{what}: interleaved buffer {attr.get('data')!r} is missing")
    words = arrays.get(ib.get("buffer")) if isinstance(arrays, dict) else None
    if not isinstance(words, list):
        raise GeometryError(f"{what}: array buffer {ib.get('buffer')!r} is missing")
    raw = typed_array(words, "Uint32Array", what).tobytes()
    type_name = ib.get("type")
    if not isinstance(type_name, str) or type_name not in ARRAY_TYPES:
        raise GeometryError(f"{what}: unknown array type {type_name!r}")
    dtype = np.dtype(ARRAY_TYPES[type_name]).newbyteorder("<")
    flat = np.frombuffer(raw[: len(raw) - len(raw) % dtype.itemsize], dtype=dtype)
    stride, offset = ib.get("stride"), attr.get("offset", 0)
    if (not isinstance(stride, int) or not isinstance(offset, int) or stride < 1 or offset < 0
            or offset + size > stride):
        raise GeometryError(f"{what}: bad interleaving (stride {stride!r}, offset {offset!r})")
    rows = flat[: len(flat) - len(flat) % stride].reshape(-1, stride)
    return _to_float(rows[:, offset:offset + size], normalized)


def _buffer_geometry(data: dict) -> LocalGeometry:
    attrs = data.get("attributes")
    if not isinstance(attrs, dict) or "position" not in attrs:
        raise GeometryError("BufferGeometry has no 'position' attribute")
    positions = _attribute(data, attrs["position"], "position", 3)
    n = len(positions)
    normals = uvs = None
    if "normal" in attrs:
        normals = _attribute(data, attrs["normal"], "normal", 3).astype(np.float32)
        if len(normals) != n:
            raise GeometryError(f"attribute 'normal' has {len(normals)} items but 'position' "
                                f"has {n}")
    if "uv" in attrs:
        uvs = _attribute(data, attrs["uv"], "uv", 2)
        if len(uvs) != n:
            raise GeometryError(f"attribute 'uv' has {len(uvs)} items but 'position' has {n}")
    index = None
    if data.get("index") is not None:
        spec = data["index"]
        if not isinstance(spec, dict):
            raise GeometryError("'index' must be a JSON object")
        index = typed_array(spec.get("array"), spec.get("type"), "index")
        if index.dtype.kind == "f":
            raise GeometryError(f"index: type {spec.get('type')} is not an integer array")
        if len(index) and (index.min() < 0 or index.max() >= n):
            bad = int(index.max()) if index.max() >= n else int(index.min())
            raise GeometryError(f"index {bad} is out of range for {n} vertices")
        index = index.astype(np.uint32)
    groups = []
    if not isinstance(data.get("groups") or [], list):
        raise GeometryError("'groups' must be an array")
    for g in data.get("groups") or []:
        if not isinstance(g, dict):
            raise GeometryError("each of 'groups' must be a JSON object")
        start, count, mat = g.get("start", 0), g.get("count"), g.get("materialIndex", 0)
        # JSON.stringify writes Infinity as null: "to the end".
        if count is None or count == float("inf"):
            count = 1 << 62
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                   and v >= 0 for v in (start, count, mat)):
            raise GeometryError(f"bad group {describe(json.dumps(g))}")
        groups.append((int(start), int(count), int(mat)))
    return LocalGeometry(positions, normals, uvs, index, groups)


# --- parametric geometries (three.js's own construction) --------------------------------------
def _param(geo: dict, key: str, default: float, integer: bool = False) -> float:
    value = geo.get(key, default)
    if value is None:
        value = default
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not np.isfinite(value):
        raise GeometryError(f"parameter '{key}' must be a number, not {value!r}")
    if integer:
        value = max(1, int(value))
        if value > MAX_SEGMENTS:
            raise GeometryError(f"parameter '{key}' is {value}, more than {MAX_SEGMENTS}")
    return value


def _grid(u, v, w, udir, vdir, width, height, depth, grid_x, grid_y, base):
    """three.js BoxGeometry.buildPlane: one face grid; returns (pos, normal, uv, index)."""
    ix, iy = np.meshgrid(np.arange(grid_x + 1), np.arange(grid_y + 1))
    ix, iy = ix.ravel(), iy.ravel()
    x = ix * (width / grid_x) - width / 2
    y = iy * (height / grid_y) - height / 2
    pos = np.zeros((len(ix), 3))
    pos[:, u] = x * udir
    pos[:, v] = y * vdir
    pos[:, w] = depth / 2
    normal = np.zeros((len(ix), 3), np.float32)
    normal[:, w] = 1.0 if depth > 0 else -1.0
    uv = np.stack([ix / grid_x, 1.0 - iy / grid_y], axis=1)
    cx, cy = np.meshgrid(np.arange(grid_x), np.arange(grid_y))
    cx, cy = cx.ravel(), cy.ravel()
    row = grid_x + 1
    a = base + cx + row * cy
    b = base + cx + row * (cy + 1)
    c = base + (cx + 1) + row * (cy + 1)
    d = base + (cx + 1) + row * cy
    index = np.stack([a, b, d, b, c, d], axis=1).ravel()
    return pos, normal, uv, index


def _plane(geo: dict) -> LocalGeometry:
    w, h = _param(geo, "width", 1), _param(geo, "height", 1)
    gx, gy = _param(geo, "widthSegments", 1, True), _param(geo, "heightSegments", 1, True)
    # PlaneGeometry is buildPlane('x', 'y', 'z', 1, -1, width, height, 0) facing +z.
    pos, normal, uv, index = _grid(0, 1, 2, 1, -1, w, h, 0.0, gx, gy, 0)
    normal[:, 2] = 1.0
    return LocalGeometry(pos, normal, uv, index.astype(np.uint32))


def _box(geo: dict) -> LocalGeometry:
    w, h, d = _param(geo, "width", 1), _param(geo, "height", 1), _param(geo, "depth", 1)
    sw = _param(geo, "widthSegments", 1, True)
    sh = _param(geo, "heightSegments", 1, True)
    sd = _param(geo, "depthSegments", 1, True)
    faces = [  # the order and arguments of three.js BoxGeometry (px, nx, py, ny, pz, nz)
        (2, 1, 0, -1, -1, d, h, w, sd, sh), (2, 1, 0, 1, -1, d, h, -w, sd, sh),
        (0, 2, 1, 1, 1, w, d, h, sw, sd), (0, 2, 1, 1, -1, w, d, -h, sw, sd),
        (0, 1, 2, 1, -1, w, h, d, sw, sh), (0, 1, 2, -1, -1, w, h, -d, sw, sh),
    ]
    parts, groups, base, start = [], [], 0, 0
    for material, args in enumerate(faces):
        part = _grid(*args, base)
        parts.append(part)
        groups.append((start, len(part[3]), material))
        base += len(part[0])
        start += len(part[3])
    pos, normal, uv, index = (np.concatenate([p[k] for p in parts]) for k in range(4))
    return LocalGeometry(pos, normal, uv, index.astype(np.uint32), groups)


def _sphere(geo: dict) -> LocalGeometry:
    r = _param(geo, "radius", 1)
    gx, gy = _param(geo, "widthSegments", 32, True), _param(geo, "heightSegments", 16, True)
    gx, gy = max(3, gx), max(2, gy)
    phi0, phi_len = _param(geo, "phiStart", 0), _param(geo, "phiLength", 2 * math.pi)
    theta0, theta_len = _param(geo, "thetaStart", 0), _param(geo, "thetaLength", math.pi)
    theta_end = min(theta0 + theta_len, math.pi)
    ix, iy = np.meshgrid(np.arange(gx + 1), np.arange(gy + 1))
    u, v = (ix / gx).ravel(), (iy / gy).ravel()
    phi, theta = phi0 + u * phi_len, theta0 + v * theta_len
    pos = np.stack([-r * np.cos(phi) * np.sin(theta), r * np.cos(theta),
                    r * np.sin(phi) * np.sin(theta)], axis=1)
    length = np.linalg.norm(pos, axis=1, keepdims=True)
    normal = np.divide(pos, length, out=np.zeros_like(pos), where=length > 0).astype(np.float32)
    # three.js shifts the pole rows' u by half a segment so the pole texels are centred.
    offset = np.zeros(gy + 1)
    if theta0 == 0:
        offset[0] = 0.5 / gx
    if theta_end == math.pi:
        offset[gy] = -0.5 / gx
    uv = np.stack([u + np.repeat(offset, gx + 1), 1 - v], axis=1)
    grid = np.arange((gx + 1) * (gy + 1)).reshape(gy + 1, gx + 1)
    a, b = grid[:-1, 1:], grid[:-1, :-1]
    c, d = grid[1:, :-1], grid[1:, 1:]
    rows = np.arange(gy)[:, None] * np.ones(gx, int)
    keep_top = (rows != 0) | (theta0 > 0)
    keep_bottom = (rows != gy - 1) | (theta_end < math.pi)
    first = np.stack([a, b, d], axis=-1)[keep_top]
    second = np.stack([b, c, d], axis=-1)[keep_bottom]
    # three.js pushes each cell's two triangles in turn; keep that order.
    tris = np.full((gy, gx, 2, 3), -1)
    tris[:, :, 0][keep_top] = first
    tris[:, :, 1][keep_bottom] = second
    tris = tris.reshape(-1, 3)
    index = tris[tris[:, 0] >= 0].ravel()
    return LocalGeometry(pos, normal, uv, index.astype(np.uint32))


def _cylinder(geo: dict) -> LocalGeometry:
    r_top, r_bottom = _param(geo, "radiusTop", 1), _param(geo, "radiusBottom", 1)
    height = _param(geo, "height", 1)
    radial, hseg = _param(geo, "radialSegments", 32, True), _param(geo, "heightSegments", 1, True)
    open_ended = bool(geo.get("openEnded", False))
    theta0, theta_len = _param(geo, "thetaStart", 0), _param(geo, "thetaLength", 2 * math.pi)
    half = height / 2
    parts, groups = [], []
    # The side ("torso"), three.js generateTorso.
    xs, ys = np.meshgrid(np.arange(radial + 1), np.arange(hseg + 1))
    u, v = (xs / radial).ravel(), (ys / hseg).ravel()
    radius = v * (r_bottom - r_top) + r_top
    theta = u * theta_len + theta0
    slope = (r_bottom - r_top) / height if height else 0.0
    pos = np.stack([radius * np.sin(theta), -v * height + half, radius * np.cos(theta)], axis=1)
    normal = np.stack([np.sin(theta), np.full_like(theta, slope), np.cos(theta)], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    grid = np.arange(len(pos)).reshape(hseg + 1, radial + 1)
    a, b = grid[:-1, :-1], grid[1:, :-1]
    c, d = grid[1:, 1:], grid[:-1, 1:]
    cells = np.stack([a, b, d, b, c, d], axis=-1).transpose(1, 0, 2)  # x outer, y inner
    parts.append((pos, normal, np.stack([u, 1 - v], axis=1), cells.ravel()))
    groups.append(0)
    for top, r in ((True, r_top), (False, r_bottom)):
        if open_ended or r <= 0:
            continue
        sign = 1.0 if top else -1.0
        t = np.arange(radial + 1) / radial * theta_len + theta0
        centre = np.tile([0.0, half * sign, 0.0], (radial, 1))
        rim = np.stack([r * np.sin(t), np.full_like(t, half * sign), r * np.cos(t)], axis=1)
        cap_pos = np.concatenate([centre, rim])
        cap_normal = np.tile([0.0, sign, 0.0], (len(cap_pos), 1))
        cap_uv = np.concatenate([np.full((radial, 2), 0.5),
                                 np.stack([np.cos(t) * 0.5 + 0.5,
                                           np.sin(t) * 0.5 * sign + 0.5], axis=1)])
        c_idx = np.arange(radial)
        i_idx = radial + np.arange(radial)
        tri = (np.stack([i_idx, i_idx + 1, c_idx], axis=1) if top
               else np.stack([i_idx + 1, i_idx, c_idx], axis=1))
        parts.append((cap_pos, cap_normal, cap_uv, tri.ravel()))
        groups.append(1 if top else 2)
    positions, normals, uvs, indices, group_list = [], [], [], [], []
    base = start = 0
    for (p, n, uv, idx), material in zip(parts, groups):
        positions.append(p)
        normals.append(n)
        uvs.append(uv)
        indices.append(idx + base)
        group_list.append((start, len(idx), material))
        base += len(p)
        start += len(idx)
    return LocalGeometry(np.concatenate(positions), np.concatenate(normals).astype(np.float32),
                         np.concatenate(uvs), np.concatenate(indices).astype(np.uint32),
                         group_list)
