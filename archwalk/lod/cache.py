"""Cache of `SceneLod`s beside the scene cache (`archwalk.loaders.cache.cache_dir`).

Key: blake2b over ``LOD_FORMAT_VERSION``, the build parameters, the CRC-32 of the builder's
source (`archwalk.lod.build`, so a changed simplification never serves stale levels) and of
meshoptimizer's version, and the shape and CRC-32 of every drawable primitive's positions and
indices, so any change of the geometry (whatever file
or option produced it) gives a new entry; about 30 ms for a 5 M-triangle scene.  Entry:
``lod-<key>.npz`` (uncompressed, read with ``allow_pickle=False``), written to a temp file and
moved into place; one that cannot be read is deleted and rebuilt.  The two big arrays (the
triangle order and the level rows, 8 bytes a triangle) are read through a memory map of the
entry (`_mapped_members`: no copy; their pages are read where they are used, and the map goes
with them once the levels are attached); the small ones are copied.  The scene cache's eviction
counts these entries too (least recently used first).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import mmap
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from archwalk.loaders.cache import cache_dir, evict, write_npz
from archwalk.lod.build import (CELL_M, ESTIMATE_TO_MAX, LEVEL_FRACTIONS, MIN_REDUCTION, MIN_TRIANGLES,
                                SLOPPY_FRACTION, SceneLod,
                                drawable_primitives)

LOD_FORMAT_VERSION = 1


def lod_key(scene) -> str:
    """The entry name of ``scene``'s levels (hashes its geometry, ~6 ms per 1 M triangles)."""
    digest = []
    for prim in drawable_primitives(scene):
        for arr in (prim.positions, prim.indices):
            data = np.ascontiguousarray(arr)
            digest.append([str(data.dtype), list(data.shape), zlib.crc32(memoryview(data).cast("B"))])
    material = {"format": LOD_FORMAT_VERSION, "code": _code_digest(),
                "cell_m": CELL_M, "fractions": LEVEL_FRACTIONS,
                "min_triangles": MIN_TRIANGLES, "min_reduction": MIN_REDUCTION,
                "sloppy": SLOPPY_FRACTION, "estimate_to_max": ESTIMATE_TO_MAX,
                "geometry": digest,
                # instance-group members get no levels (lod.build): the groups change the entry
                "instances": [g.members.tolist() for g in scene.instance_groups]}
    blob = json.dumps(material, sort_keys=True).encode()
    return hashlib.blake2b(blob, digest_size=20).hexdigest()


def _code_digest() -> list:
    from archwalk.lod import build

    try:
        code = zlib.crc32(Path(build.__file__).read_bytes())
    except OSError:
        code = 0
    try:
        from importlib.metadata import version
        simplifier = version("meshoptimizer")
    except Exception:  # noqa: BLE001 - not installed: no levels are built anyway
        simplifier = None
    return [code, simplifier]


def entry_path(key: str):
    return cache_dir() / f"lod-{key}.npz"


def store(key: str, lod: SceneLod):
    """Write ``lod`` as entry ``key``; the path, or None when the folder is not writable."""
    # the fields themselves: ``dataclasses.asdict`` would deep-copy every array first (the
    # whole entry twice in memory while it is written)
    fields = {f.name: getattr(lod, f.name) for f in dataclasses.fields(lod)}
    target = write_npz(entry_path(key), fields)
    if target is None:
        return None
    evict(keep=target)
    return target


def load(key: str) -> SceneLod | None:
    """The cached levels for ``key``, or None (none, or unreadable: then deleted)."""
    path = entry_path(key)
    if not path.is_file():
        return None
    names = [f.name for f in dataclasses.fields(SceneLod)]
    try:
        fields = _mapped_members(path, names)
        if fields is None:
            with np.load(path, allow_pickle=False) as data:
                fields = {name: data[name] for name in names}
    except Exception:  # noqa: BLE001 - a damaged entry is rebuilt, never an error
        try:
            path.unlink()
        except OSError:
            pass
        return None
    return SceneLod(**fields)


MAPPED_FIELDS = ("order", "level_indices")   # read through the memory map; the rest copied
_LOCAL_HEADER = struct.Struct("<4s22xHH")     # a zip member's local header: signature, lengths


def _mapped_members(path, names) -> dict | None:
    """{name: array} of the uncompressed .npz ``path``'s members ``names``: `MAPPED_FIELDS`
    as read-only views of a memory map of the file, the others copied out of it; None when the
    entry is not laid out so (compressed, another format), and `np.load` reads it instead."""
    with open(path, "rb") as f:
        mapped = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    with zipfile.ZipFile(path) as archive:
        infos = {info.filename: info for info in archive.infolist()}
    out = {}
    for name in names:
        info = infos.get(name + ".npy")
        if info is None or info.compress_type != zipfile.ZIP_STORED:
            return None
        at = info.header_offset
        signature, name_len, extra_len = _LOCAL_HEADER.unpack_from(mapped, at)
        if signature != b"PK\x03\x04":
            return None
        start = at + _LOCAL_HEADER.size + name_len + extra_len
        header = io.BytesIO(mapped[start:start + min(info.file_size, 1 << 16)])
        version = np.lib.format.read_magic(header)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(header)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(header)
        else:
            return None
        count = int(np.prod(shape, dtype=np.int64))
        if dtype.hasobject or fortran or header.tell() + count * dtype.itemsize > info.file_size:
            return None
        array = np.frombuffer(mapped, dtype, count, start + header.tell()).reshape(shape)
        out[name] = array if name in MAPPED_FIELDS else array.copy()
    return out


def cached_scene_lod(scene, build, use_cache: bool = True,
                     looked_up=None) -> tuple[SceneLod, bool]:
    """(levels of ``scene``, whether they came from the cache); ``build(scene)`` makes them
    when there is no entry (and they are stored).  ``looked_up(found)``, when given, is told
    as soon as it is known whether the cache has an entry (before it is read or built)."""
    if not use_cache:
        if looked_up is not None:
            looked_up(False)
        return build(scene), False
    key = lod_key(scene)
    if looked_up is not None:
        looked_up(entry_path(key).is_file())
    lod = load(key)
    if lod is not None:
        return lod, True
    lod = build(scene)
    store(key, lod)
    return lod, False
