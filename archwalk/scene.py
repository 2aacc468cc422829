"""The scene model: plain numpy arrays and dataclasses, no GL objects.

Coordinate frames
-----------------
* **file frame** — the model file's own coordinates after normalisation to metres and +Y up.
  Every coordinate a user types or reads (CLI, JSON, panel) is in this frame.
* **scene frame** — the file frame shifted by ``Scene.origin_m`` (float64) so that the numbers
  stored in float32 stay small, even for georeferenced models at x ~ 5e5, z ~ 5e6 m:
  ``file_point = scene_point + scene.origin_m``.  All vertex positions in this module are in the
  scene frame, in metres, with the node hierarchy's transforms already applied (baked).

Instancing: primitives that are rigid copies of one another (one glTF mesh primitive placed by
several nodes, or by EXT_mesh_gpu_instancing; the instances of a three.js InstancedMesh) stay
expanded here — every copy is a `Primitive` with its own scene-frame positions, so collision,
GI, doors and spawn read them as before — and `Scene.instance_groups` records which ones they
are (`InstanceGroup`), so that the renderer can upload one copy and draw the others with
per-instance matrices.  No extra CPU copy is kept: the group's geometry is its first member's
primitive.

Loaders build a `Scene` through `archwalk.loaders.load_scene`, which normalises once at load;
the renderer and the ray caster only ever read it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


def _positions_key(prim) -> tuple:
    """What the scene's bounds memos are kept under: ``prim``'s position array, as an object
    and a shape (the memos hold while the array is not replaced)."""
    return id(prim.positions), prim.positions.shape


def point_bounds(points, where=None) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) float64 (3,) of the rows of ``points`` (N, 3) — of those where the (N,) bool
    ``where`` is true, if given; (inf, -inf) when there are none.  One reduction per column:
    numpy's ``min(axis=0)`` over a narrow (N, 3) array runs about 20x slower (0.2 s on 5 M
    vertices)."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    if len(points) == 0 or (where is not None and not where.any()):
        return lo, hi
    for k in range(3):
        col = points[:, k]
        if where is not None:
            col = col[where]
        lo[k], hi[k] = col.min(), col.max()
    return lo, hi


class AlphaMode(str, enum.Enum):
    """How a material's alpha is used (the glTF 2.0 meaning)."""

    OPAQUE = "OPAQUE"  # alpha ignored
    MASK = "MASK"      # fragments with alpha < alpha_cutoff are discarded (leaves, fences)
    BLEND = "BLEND"    # blended over what is behind (glass)


@dataclass
class Texture:
    """A decoded image: ``rgba`` is (H, W, 4) uint8, sRGB-encoded colour, linear alpha, row 0 =
    top of the image.  Texture coordinates everywhere follow glTF: uv (0, 0) is the image's
    top-left corner (OBJ loaders convert with v' = 1 - v)."""

    name: str
    rgba: np.ndarray
    source_path: str | None = None


@dataclass
class Material:
    """Surface description.  Colours are linear RGB in [0, 1], except ``emissive_rgb``."""

    name: str
    base_color: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    base_color_texture: Texture | None = None
    alpha_mode: AlphaMode = AlphaMode.OPAQUE
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    roughness: float = 1.0
    metallic: float = 0.0
    # Name of a texture the file referred to but that could not be read (warned at load).
    missing_texture: str | None = None
    # Light the surface gives off itself, added to the light it reflects and never shadowed or
    # occluded: linear RGB radiance, >= 0 and not bounded by 1, in the unit of the lighting
    # pass's HDR output, where 1 is the radiance a white Lambertian surface reflects under an
    # irradiance of pi (E / pi = 1; the sun at full strength gives 1.8 of it, render/sky.py),
    # so an emission of 1.8 is as bright as white paper in full sun.  (0, 0, 0) = none.
    emissive_rgb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # sRGB-encoded image multiplied with emissive_rgb, sampled with the primitive's uvs (the
    # ones the base colour texture uses; loaders drop an emissive texture that needs others).
    emissive_texture: Texture | None = None

    @property
    def emissive(self) -> bool:
        """True when the surface gives off light (a nonzero ``emissive_rgb``)."""
        return any(c > 0.0 for c in self.emissive_rgb)


@dataclass
class Primitive:
    """A triangle mesh with one material, in the scene frame (metres, +Y up, baked transforms).

    positions: (N, 3) float32, metres, scene frame
    normals:   (N, 3) float32, unit length
    uvs:       (N, 2) float32 or None
    indices:   (M, 3) uint32, counter-clockwise front faces
    material:  index into ``Scene.materials``
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    indices: np.ndarray
    material: int

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0])


@dataclass
class InstanceGroup:
    """Primitives that are the same geometry placed several times.

    members:    (K, 2) int64, (object index, primitive index within ``objects[i].primitives``)
                of each copy; member 0 is the source whose arrays a renderer uploads.
    transforms: (K, 4, 4) float64, scene frame, metres, column vectors: ``transforms[k]`` maps
                member 0's positions to member k's (``p_k = M_k[:3, :3] @ p_0 + M_k[:3, 3]``
                to float32 rounding); ``transforms[0]`` is the identity.  Each one's 3x3 part is
                a rotation times a positive uniform scale (no mirroring, no shear), so normals
                transform by it and are renormalised, and the winding is kept.
    """

    members: np.ndarray
    transforms: np.ndarray

    @property
    def count(self) -> int:
        return int(len(self.members))


@dataclass
class SceneObject:
    """A named object: a node of the file with its primitives.

    ``world_transform`` is the node's transform into the file frame (float64 4x4, metres, +Y up),
    kept for nodes that are markers (a ``spawn`` or ``Camera`` node) and for inspection; the
    primitives' positions already have it applied.  An object may have no primitives.
    """

    name: str
    primitives: list[Primitive] = field(default_factory=list)
    world_transform: np.ndarray = field(default_factory=lambda: np.eye(4))

    @property
    def triangle_count(self) -> int:
        return sum(p.triangle_count for p in self.primitives)


@dataclass
class Storey:
    """A building storey (IFC IfcBuildingStorey): ``name`` and ``elevation_m``, the height of its
    placement in the file frame (metres, +Y up: the file-frame y of its floor level)."""

    name: str
    elevation_m: float


@dataclass
class Room:
    """A room's volume (IFC IfcSpace): never drawn, never collided with.

    name / long_name: the file's short name ("101") and long name ("Bedroom"), "" if none.
    storey:    the name of the storey it belongs to, "" if none.
    triangles: (T, 3, 3) float32, its closed surface in the scene frame (metres, +Y up);
               `archwalk.walk.room_lookup` tests points against it.
    """

    name: str
    long_name: str
    storey: str
    triangles: np.ndarray

    @property
    def label(self) -> str:
        """What a user reads: the long name when there is one, else the name."""
        return self.long_name or self.name


@dataclass
class SitePlace:
    """Where the model stands on Earth (IFC IfcSite / TrueNorth / IfcMapConversion); a field the
    file does not give is None.  latitude_deg north positive, longitude_deg east positive;
    north_deg: where true north lies in the model, degrees clockwise seen from above from the
    file frame's -Z axis (the meaning of `archwalk.app.options.SunOptions.north_deg`)."""

    latitude_deg: float | None = None
    longitude_deg: float | None = None
    north_deg: float | None = None


@dataclass
class Scene:
    """A loaded, normalised model.

    origin_m:     float64 (3,), the scene frame's origin in the file frame (metres).
    objects:      object ids used by the renderer's id buffer are ``index + 1`` (0 = nothing).
    source_path:  the file it came from.
    source_format: loader key, e.g. "gltf", "obj".
    unit_scale:   metres per file unit applied at load; ``units`` its name ("m", "mm", ...),
                  ``units_guessed`` whether it was guessed from the model's size.
    up_axis:      "y" or "z" — the file's up axis before normalisation; ``up_guessed`` likewise.
    warnings:     problems that did not stop the load (missing MTL, missing texture, ...).
    storeys:      the building's storeys, lowest first (IFC only; empty for other formats).
    rooms:        room volumes, not drawn, not collided with (IFC IfcSpace; else empty).
    site:         the model's place on Earth and its true north, or None (IFC only).
    instance_groups: rigid copies among the primitives (`InstanceGroup`; glTF and three.js
                  format 4 only, else empty).
    """

    objects: list[SceneObject]
    materials: list[Material]
    origin_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    source_path: str = ""
    source_format: str = ""
    unit_scale: float = 1.0
    units: str = "m"
    units_guessed: bool = False
    up_axis: str = "y"
    up_guessed: bool = False
    warnings: list[str] = field(default_factory=list)
    storeys: list[Storey] = field(default_factory=list)
    rooms: list[Room] = field(default_factory=list)
    site: SitePlace | None = None
    instance_groups: list[InstanceGroup] = field(default_factory=list)

    @property
    def triangle_count(self) -> int:
        return sum(o.triangle_count for o in self.objects)

    def primitives(self):
        """Yield (object_index, primitive) for every primitive."""
        for i, obj in enumerate(self.objects):
            for prim in obj.primitives:
                yield i, prim

    def bounds_scene(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) float64 corners in the scene frame; zeros for an empty scene.  Kept
        between calls while the primitives' position arrays are the same objects of the same
        shapes (a pass over every vertex of a big model is slow, and the first frame asks
        several times); positions are not edited in place once loaded."""
        key = tuple(_positions_key(p) for _, p in self.primitives())
        memo = self.__dict__.get("_bounds_memo")
        if memo is None or memo[0] != key:
            memo = (key, self._compute_bounds())
            self.__dict__["_bounds_memo"] = memo
        lo, hi = memo[1]
        return lo.copy(), hi.copy()

    def primitive_bounds(self, prim: "Primitive") -> tuple[np.ndarray, np.ndarray]:
        """(min, max) float64 (3,) of ``prim``'s positions (scene frame; (inf, -inf) with
        none), kept while its position array is the same object of the same shape: the GPU
        upload's draw boxes, `bounds_scene` and the default view all need them.  As in
        `bounds_scene`, positions are not edited in place once loaded."""
        memo = self.__dict__.setdefault("_primitive_bounds_memo", {})
        key = _positions_key(prim)
        if key not in memo:
            memo[key] = point_bounds(prim.positions)
        lo, hi = memo[key]
        return lo.copy(), hi.copy()

    def keep_primitive_bounds(self, prim: "Primitive", lo, hi) -> None:
        """Take ``lo``, ``hi`` (float64 (3,), scene frame) as `primitive_bounds` of ``prim``
        without a pass over its vertices: a reader that has them already (the scene cache
        stores them) hands them over, and they are kept on the same terms."""
        memo = self.__dict__.setdefault("_primitive_bounds_memo", {})
        memo[_positions_key(prim)] = (
            np.array(lo, np.float64).reshape(3), np.array(hi, np.float64).reshape(3))

    def _compute_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for _, prim in self.primitives():
            p_lo, p_hi = self.primitive_bounds(prim)
            lo, hi = np.minimum(lo, p_lo), np.maximum(hi, p_hi)
        if not np.all(np.isfinite(lo)):
            return np.zeros(3), np.zeros(3)
        return lo.astype(np.float64), hi.astype(np.float64)

    def bounds_file(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) float64 corners in the file frame (metres, +Y up)."""
        lo, hi = self.bounds_scene()
        return lo + self.origin_m, hi + self.origin_m

    def to_scene_frame(self, point_file) -> np.ndarray:
        return np.asarray(point_file, dtype=np.float64) - self.origin_m

    def to_file_frame(self, point_scene) -> np.ndarray:
        return np.asarray(point_scene, dtype=np.float64) + self.origin_m

    def find_object(self, *names: str) -> SceneObject | None:
        """The first object whose name equals one of ``names`` (case-insensitive)."""
        wanted = [n.lower() for n in names]
        for want in wanted:
            for obj in self.objects:
                if obj.name.lower() == want:
                    return obj
        return None

    def triangle_soup(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All triangles as (vertices float64 (T,3,3) scene frame, object index (T,) int32,
        material index (T,) int32) — what the ray caster and the tests consume.

        Filled primitive by primitive into arrays made at their full size: no per-primitive
        float64 copies kept for a concatenation, which doubled the peak (72 bytes a triangle)."""
        total = sum(p.triangle_count for _, p in self.primitives())
        tris = np.empty((total, 3, 3), np.float64)
        obj_ids = np.empty(total, np.int32)
        mat_ids = np.empty(total, np.int32)
        row = 0
        for i, prim in self.primitives():
            n = prim.triangle_count
            if n == 0:
                continue
            tris[row:row + n] = prim.positions[prim.indices]   # float32 -> float64 is exact
            obj_ids[row:row + n] = i
            mat_ids[row:row + n] = prim.material
            row += n
        return tris, obj_ids, mat_ids
