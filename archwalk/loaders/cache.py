"""A binary cache of normalised scenes, so the second load of a big OBJ takes a fraction of a
second instead of seconds.

Where: ``platformdirs.user_cache_dir("archwalk")/scenes``; ``ARCHWALK_CACHE_DIR`` overrides
(the entries go straight into that folder).

Key: blake2b over ``CACHE_FORMAT_VERSION``, the package version, a fingerprint of the loader
code (size and mtime of ``archwalk/loaders/*.py``, so a fixed reader never serves stale
results), the file's absolute path (its MTL/.bin/textures are found relative to it), the size
and CRC-32 of the file's bytes (streamed; `file_digest`), and every `LoadOptions` field that
changes the result (all but ``use_cache``).  The entry also records each dependency's (path, size, mtime_ns) — MTL,
.bin, texture files — and is dropped when any of them changed, appeared or vanished.

Format: one uncompressed ``<key>.npz`` (``np.savez``; loaded with ``allow_pickle=False``) holding
the primitives' arrays concatenated (positions, normals, uvs, indices) and each primitive's
bounds (handed to `Scene.keep_primitive_bounds`, so that the first frame of a cached model
needs no pass over its vertices for its boxes), the textures' pixels
concatenated, the objects' world transforms, the origin, the rooms' triangles concatenated,
and a JSON ``meta`` document (as a uint8 array) with names, materials, counts, warnings,
storeys and site.  Written to a temp file and moved into
place with ``os.replace`` so a crash never leaves half an entry; an entry that cannot be read is
deleted and rebuilt, never an error.  Beyond ``CACHE_MAX_BYTES`` the least recently used entries
are deleted.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import os
import tempfile
import time
import typing
import zlib
from pathlib import Path

import numpy as np

import archwalk
from archwalk import scene as scene_module
from archwalk.loaders.options import LoadOptions
from archwalk.scene import (InstanceGroup, Material, Primitive, Room, Scene, SceneObject,
                            Texture)

CACHE_FORMAT_VERSION = 5  # 2: storeys, rooms (their triangles) and site; 3: emission;
# 4: instance groups; 5: each primitive's bounds
CACHE_MAX_BYTES = 2 * 1024**3
_HASH_BLOCK = 4 * 1024 * 1024
_OPTIONS_NOT_IN_KEY = {"use_cache"}


def cache_dir() -> Path:
    """The folder holding the entries (not created here)."""
    override = os.environ.get("ARCHWALK_CACHE_DIR")
    if override:
        return Path(override)
    import platformdirs

    return Path(platformdirs.user_cache_dir("archwalk")) / "scenes"


def file_digest(path) -> str:
    """``"<size>:<crc32>"`` of a file's bytes, read in 4 MiB blocks.  CRC-32 is no cryptographic
    digest, but it catches every change a cache of one's own files meets (any edit, any burst
    error; the length is in the key as well) at ~4 GB/s, 5x blake2b's ~0.8 GB/s on the 2-core
    machine: hashing an 88 MB OBJ took 0.13 s of a 0.25 s cached load with blake2b."""
    crc = size = 0
    with open(path, "rb") as fh:
        while block := fh.read(_HASH_BLOCK):
            crc = zlib.crc32(block, crc)
            size += len(block)
    return f"{size}:{crc:08x}"


def _code_fingerprint() -> list:
    here = Path(__file__).resolve().parent
    out = []
    for py in sorted(here.glob("*.py")):
        try:
            st = py.stat()
        except OSError:
            continue
        out.append([py.name, st.st_size, st.st_mtime_ns])
    return out


def cache_key(path, options: LoadOptions | None = None) -> str:
    """The entry name for loading ``path`` with ``options`` (reads the whole file once)."""
    options = options or LoadOptions()
    affecting = {k: v for k, v in dataclasses.asdict(options).items() if k not in _OPTIONS_NOT_IN_KEY}
    material = {
        "format": CACHE_FORMAT_VERSION,
        "package": archwalk.__version__,
        "code": _code_fingerprint(),
        "path": os.path.abspath(os.fspath(path)),
        "content": file_digest(path),
        "options": affecting,
    }
    blob = json.dumps(material, sort_keys=True, default=str).encode()
    return hashlib.blake2b(blob, digest_size=20).hexdigest()


def _stat_record(path: str) -> list:
    path = os.path.abspath(path)
    try:
        st = os.stat(path)
        return [path, st.st_size, st.st_mtime_ns]
    except OSError:
        return [path, -1, -1]


def entry_path(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


# ----------------------------------------------------------------------------------------------
# Encoding of dataclass fields to JSON (generic, so new fields on the scene model round-trip).

def _encode(value, textures: dict[int, int]):
    if isinstance(value, Texture):
        return {"$texture": textures[id(value)]}
    if isinstance(value, enum.Enum):
        return {"$enum": type(value).__name__, "value": value.value}
    if dataclasses.is_dataclass(value) and not isinstance(value, type) \
            and getattr(scene_module, type(value).__name__, None) is type(value):
        # Plain-data records of the scene model (Storey, SitePlace): their fields by name.
        return {"$dataclass": type(value).__name__,
                "fields": _plain_fields(value, set(), textures)}
    if isinstance(value, tuple):
        return {"$tuple": [_encode(v, textures) for v in value]}
    if isinstance(value, list):
        return [_encode(v, textures) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    raise TypeError(f"cannot cache a {type(value).__name__}")


def _decode(value, textures: list[Texture]):
    if isinstance(value, dict):
        if "$texture" in value:
            return textures[value["$texture"]]
        if "$enum" in value:
            return getattr(scene_module, value["$enum"])(value["value"])
        if "$tuple" in value:
            return tuple(_decode(v, textures) for v in value["$tuple"])
        if "$dataclass" in value:
            cls = getattr(scene_module, value["$dataclass"])
            if not dataclasses.is_dataclass(cls):
                raise ValueError("unknown record type")
            return _build(cls, value["fields"], textures)
        raise ValueError("unknown tagged value")
    if isinstance(value, list):
        return [_decode(v, textures) for v in value]
    return value


def _plain_fields(obj, skip: set[str], textures: dict[int, int]) -> dict:
    return {f.name: _encode(getattr(obj, f.name), textures)
            for f in dataclasses.fields(obj) if f.name not in skip}


def _build(cls, data: dict, textures: list[Texture], **arrays):
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {k: _decode(v, textures) for k, v in data.items() if k in names}
    kwargs.update(arrays)
    return cls(**kwargs)


# ----------------------------------------------------------------------------------------------

def store(key: str, scene: Scene, dependencies: typing.Iterable[str] = (),
          max_bytes: int = CACHE_MAX_BYTES) -> Path | None:
    """Write ``scene`` as entry ``key``; returns the entry's path, or None when the cache
    folder is not writable (caching is best effort, never an error)."""
    try:
        arrays, meta = _pack(scene)
    except (TypeError, ValueError):
        return None
    meta["dependencies"] = [_stat_record(d) for d in dependencies]
    meta["key"] = key
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    target = write_npz(entry_path(key), arrays)
    if target is None:
        return None
    evict(max_bytes, keep=target)
    return target


def write_npz(target: Path, arrays: dict) -> Path | None:
    """Write ``arrays`` (name -> numpy array) as the uncompressed .npz ``target``: to a temp
    file in its folder, then moved into place, so a reader never sees half an entry.  Returns
    ``target``, or None when the folder is not writable (caching is best effort)."""
    tmp_name = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=target.parent, prefix=".", suffix=".tmp",
                                         delete=False) as fh:
            tmp_name = fh.name
            np.savez(fh, **arrays)
        os.replace(tmp_name, target)
        tmp_name = None
        return target
    except OSError:
        return None
    finally:
        if tmp_name is not None:
            try:
                os.unlink(tmp_name)
            except OSError:
                pass

def _pack(scene: Scene):
    textures: list[Texture] = []
    texture_index: dict[int, int] = {}
    for mat in scene.materials:
        for f in dataclasses.fields(mat):
            value = getattr(mat, f.name)
            if isinstance(value, Texture) and id(value) not in texture_index:
                texture_index[id(value)] = len(textures)
                textures.append(value)
    prims = [p for _, p in scene.primitives()]
    with_uv = [p for p in prims if p.uvs is not None]
    arrays = {
        "positions": _concat([p.positions for p in prims], (0, 3), np.float32),
        "normals": _concat([p.normals for p in prims], (0, 3), np.float32),
        "uvs": _concat([p.uvs for p in with_uv], (0, 2), np.float32),
        "indices": _concat([p.indices for p in prims], (0, 3), np.uint32),
        # (min, max) per primitive: the first frame needs them all, and on a big model a pass
        # over every vertex is a large part of the time to it
        "primitive_bounds": np.array([scene.primitive_bounds(p) for p in prims],
                                     np.float64).reshape(-1, 2, 3),
        "pixels": _concat([t.rgba.reshape(-1) for t in textures], (0,), np.uint8),
        "transforms": np.array([o.world_transform for o in scene.objects], dtype=np.float64
                               ).reshape(-1, 4, 4),
        "origin": np.asarray(scene.origin_m, dtype=np.float64).reshape(3),
        "room_triangles": _concat([r.triangles for r in scene.rooms], (0, 3, 3), np.float32),
        # instance groups: members' (object, primitive) rows and matrices, concatenated
        "instance_members": _concat([g.members for g in scene.instance_groups], (0, 2),
                                    np.int64),
        "instance_transforms": _concat([g.transforms for g in scene.instance_groups],
                                       (0, 4, 4), np.float64),
    }
    meta = {
        "version": CACHE_FORMAT_VERSION,
        "scene": _plain_fields(scene, {"objects", "materials", "origin_m", "rooms",
                                       "instance_groups"}, texture_index),
        "instance_counts": [g.count for g in scene.instance_groups],
        "rooms": [dict(_plain_fields(r, {"triangles"}, texture_index), t=len(r.triangles))
                  for r in scene.rooms],
        "textures": [dict(_plain_fields(t, {"rgba"}, texture_index), shape=list(t.rgba.shape))
                     for t in textures],
        "materials": [_plain_fields(m, set(), texture_index) for m in scene.materials],
        "objects": [dict(_plain_fields(o, {"primitives", "world_transform"}, texture_index),
                         primitives=[dict(_plain_fields(p, {"positions", "normals", "uvs",
                                                            "indices"}, texture_index),
                                          n=len(p.positions), m=len(p.indices),
                                          uv=p.uvs is not None)
                                     for p in o.primitives])
                    for o in scene.objects],
    }
    return arrays, meta


def _concat(parts, empty_shape, dtype):
    if not parts:
        return np.zeros(empty_shape, dtype=dtype)
    return np.ascontiguousarray(np.concatenate([np.asarray(p, dtype=dtype) for p in parts]))


def load(key: str) -> Scene | None:
    """The cached scene for ``key``, or None when there is none, it is unreadable (then it is
    deleted) or a dependency changed since it was written."""
    path = entry_path(key)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = json.loads(arrays.pop("meta").tobytes().decode("utf-8"))
        if meta.get("version") != CACHE_FORMAT_VERSION or meta.get("key") != key:
            raise ValueError("entry written by another version")
        if any(_stat_record(dep[0]) != list(dep) for dep in meta.get("dependencies", [])):
            _remove(path)
            return None
        scene = _unpack(arrays, meta)
    except Exception:  # noqa: BLE001 - any damage to an entry means: rebuild it
        _remove(path)
        return None
    try:
        os.utime(path)  # least-recently-used order for eviction
    except OSError:
        pass
    return scene


_ARRAY_LAYOUT = {"positions": (np.float32, 2, 3), "normals": (np.float32, 2, 3),
                 "uvs": (np.float32, 2, 2), "indices": (np.uint32, 2, 3),
                 "primitive_bounds": (np.float64, 3, 3),
                 "pixels": (np.uint8, 1, None), "transforms": (np.float64, 3, 4),
                 "origin": (np.float64, 1, 3), "room_triangles": (np.float32, 3, 3),
                 "instance_members": (np.int64, 2, 2), "instance_transforms": (np.float64, 3, 4)}


def _unpack(arrays: dict, meta: dict) -> Scene:
    for name, (dtype, ndim, last) in _ARRAY_LAYOUT.items():
        arr = arrays[name]
        if arr.dtype != dtype or arr.ndim != ndim or (last is not None and arr.shape[-1] != last):
            raise ValueError(f"array {name} has the wrong layout")
    if arrays["normals"].shape != arrays["positions"].shape:
        raise ValueError("normals do not match positions")
    textures, offset = [], 0
    pixels = arrays["pixels"]
    for t in meta["textures"]:
        shape = tuple(t.pop("shape"))
        size = int(np.prod(shape))
        if offset + size > len(pixels):
            raise ValueError("texture data truncated")
        rgba = pixels[offset:offset + size].reshape(shape)
        offset += size
        textures.append(_build(Texture, t, [], rgba=rgba))
    materials = [_build(Material, m, textures) for m in meta["materials"]]
    positions, normals = arrays["positions"], arrays["normals"]
    uvs, indices = arrays["uvs"], arrays["indices"]
    transforms = arrays["transforms"]
    if len(transforms) != len(meta["objects"]):
        raise ValueError("object count mismatch")
    bounds = arrays["primitive_bounds"]
    if bounds.shape != (sum(len(o["primitives"]) for o in meta["objects"]), 2, 3):
        raise ValueError("primitive bounds do not match the primitives")
    v = uv = t = 0
    objects = []
    for obj_meta, transform in zip(meta["objects"], transforms):
        prims = []
        for pm in obj_meta.pop("primitives"):
            n, m, has_uv = int(pm.pop("n")), int(pm.pop("m")), bool(pm.pop("uv"))
            if v + n > len(positions) or t + m > len(indices) or (has_uv and uv + n > len(uvs)):
                raise ValueError("array data truncated")
            prim = _build(Primitive, pm, textures, positions=positions[v:v + n],
                          normals=normals[v:v + n],
                          uvs=uvs[uv:uv + n] if has_uv else None, indices=indices[t:t + m])
            if m and int(prim.indices.max()) >= n:
                raise ValueError("index out of range")
            prims.append(prim)
            v, t, uv = v + n, t + m, uv + (n if has_uv else 0)
        objects.append(_build(SceneObject, obj_meta, textures, primitives=prims,
                              world_transform=transform))
    scene = _build(Scene, meta["scene"], textures, objects=objects, materials=materials,
                   origin_m=arrays["origin"], rooms=_unpack_rooms(arrays, meta),
                   instance_groups=_unpack_instances(arrays, meta, objects))
    for (_, prim), (lo, hi) in zip(scene.primitives(), bounds):
        scene.keep_primitive_bounds(prim, lo, hi)
    return scene


def _unpack_instances(arrays: dict, meta: dict, objects: list) -> list[InstanceGroup]:
    members, transforms = arrays["instance_members"], arrays["instance_transforms"]
    if len(members) != len(transforms) or sum(meta["instance_counts"]) != len(members):
        raise ValueError("instance groups do not match their arrays")
    groups, row = [], 0
    for count in meta["instance_counts"]:
        rows = members[row:row + count]
        for obj, prim in rows:
            if not (0 <= obj < len(objects) and 0 <= prim < len(objects[obj].primitives)):
                raise ValueError("instance member out of range")
        groups.append(InstanceGroup(members=rows, transforms=transforms[row:row + count]))
        row += count
    return groups


def _unpack_rooms(arrays: dict, meta: dict) -> list[Room]:
    triangles, t, rooms = arrays["room_triangles"], 0, []
    for room_meta in meta.get("rooms", []):
        count = int(room_meta.pop("t"))
        if t + count > len(triangles):
            raise ValueError("room data truncated")
        rooms.append(_build(Room, room_meta, [], triangles=triangles[t:t + count]))
        t += count
    return rooms


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def evict(max_bytes: int = CACHE_MAX_BYTES, keep: Path | None = None) -> None:
    """Delete least recently used entries until the folder holds at most ``max_bytes`` (the
    entry ``keep`` is never deleted), and temp files left by crashed writers."""
    folder = cache_dir()
    entries = []
    try:
        for item in os.scandir(folder):
            try:
                st = item.stat()
            except OSError:
                continue
            if item.name.endswith(".tmp") and st.st_mtime < time.time() - 3600:
                _remove(Path(item.path))
            elif item.name.endswith(".npz"):
                entries.append((st.st_mtime_ns, st.st_size, Path(item.path)))
    except OSError:
        return
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= max_bytes:
            break
        if keep is not None and path == keep:
            continue
        _remove(path)
        total -= size
