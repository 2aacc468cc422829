"""What a format reader hands to the normaliser: the file's geometry in the file's own units and
axes (before metres / +Y up), with node transforms applied, positions in float64.

Readers (``archwalk/loaders/<format>.py``) each expose ``read(path, progress) -> RawScene`` and
raise `archwalk.errors.InputError` for a file they cannot read.  They validate what they index
(face indices in range, accessors inside their buffers) but leave units, up axis, NaN checks,
missing normals and the float64 offset to `archwalk.loaders.normalize`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from archwalk.errors import InputError
from archwalk.scene import Material, SitePlace

MAX_FILE_BYTES = 4 * 1024 ** 3     # larger files are refused before anything is read


def checked_file_size(path: str) -> int:
    """The size in bytes of the model file ``path``; InputError (one line) when it cannot be
    read, is empty or is larger than `MAX_FILE_BYTES`."""
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    if size == 0:
        raise InputError(path, "the file is empty")
    if size > MAX_FILE_BYTES:
        raise InputError(path, f"file is {size} bytes; files over 4 GiB are not read")
    return size

# progress(fraction in [0, 1], message) — called now and then by slow readers.
Progress = Optional[Callable[[float, str], None]]


@dataclass
class RawPrimitive:
    positions: np.ndarray            # (N, 3) float64, file units, file axes, transforms applied
    indices: np.ndarray              # (M, 3) uint32/int64, validated < N
    material: int                    # index into RawScene.materials
    normals: np.ndarray | None = None  # (N, 3), transformed with the inverse transpose; None = compute
    uvs: np.ndarray | None = None    # (N, 2), glTF convention (v = 0 at the image's top)
    # Rigid copies (glTF mesh reuse, EXT_mesh_gpu_instancing): primitives with the same
    # ``instance_key`` are one local geometry, each placed by its ``instance_world`` (4x4 float64,
    # file units and axes, column vectors); the normaliser turns them into `InstanceGroup`s.
    instance_key: tuple | None = None
    instance_world: np.ndarray | None = None


@dataclass
class RawObject:
    name: str
    primitives: list[RawPrimitive] = field(default_factory=list)
    world_transform: np.ndarray = field(default_factory=lambda: np.eye(4))  # file units/axes


@dataclass
class RawRoom:
    """A room volume (IFC IfcSpace), kept out of the drawn and collided geometry."""

    name: str
    long_name: str
    storey: str
    positions: np.ndarray            # (N, 3) float64, file units, file axes
    indices: np.ndarray              # (M, 3) int, validated < N


@dataclass
class RawStorey:
    name: str
    elevation: float                 # file units, along the file's up axis


@dataclass
class RawScene:
    objects: list[RawObject]
    materials: list[Material]
    format: str                      # loader key: "gltf", "obj", "threejs", "ply", ...
    native_units: str | None = None  # "m" when the format defines units (glTF), None = unitless
    native_up: str = "y"             # the format's convention when the user gives no --up
    warnings: list[str] = field(default_factory=list)
    # Other files the scene was read from (MTL, .bin, textures): the cache checks them too.
    dependencies: list[str] = field(default_factory=list)
    # Building data (IFC): storeys, room volumes and the site's place; empty for other formats.
    storeys: list[RawStorey] = field(default_factory=list)
    rooms: list[RawRoom] = field(default_factory=list)
    site: SitePlace | None = None
