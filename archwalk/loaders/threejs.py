"""three.js JSON Object Scene reader (format 4: what the three.js editor's "Export Scene" and
``Object3D.toJSON()`` write).

The file is recognised by its content: ``metadata.type == "Object"`` and ``metadata.version``
4.x.  The legacy formats (``metadata.formatVersion`` 3.x: JSON Model format 3 and JSON Scene
format 3.2) go to `archwalk.loaders.threejs_legacy`; other JSON is refused.

* The object tree (``object``, ``children``) with each ``matrix`` (16 numbers, column-major).
  Every ``Mesh`` becomes one `RawObject` named by its ``name`` (else its geometry's name, else
  ``object_<k>``), made unique with ``.1``, ``.2``...; an ``InstancedMesh`` gives one primitive
  per instance (``instanceMatrix``) and part, each tagged with ``RawPrimitive.instance_key`` and
  its world matrix as glTF's ``EXT_mesh_gpu_instancing`` copies are, so the normaliser makes them
  an `archwalk.scene.InstanceGroup` (drawn instanced), and so are the parts of ``Mesh``es that
  share one geometry and material (as glTF nodes sharing a mesh are); named non-mesh objects
  (groups, cameras, a ``spawn`` marker; not the root ``Scene``) are kept without primitives,
  for their ``world_transform``.  Objects with ``visible: false`` (and their children) are
  kept but not drawn.  Lines, points and sprites are skipped with a warning.
* Geometries: see `archwalk.loaders.threejs_geometry`.  A mesh with a material array and
  geometry groups gives one primitive per group.
* Materials (MeshStandard/Physical/Phong/Lambert/Basic...): ``color`` is 0xRRGGBB sRGB,
  converted to linear; ``opacity`` + ``transparent`` -> BLEND, ``alphaTest`` -> MASK,
  ``side`` 2 -> double-sided, 1 (back side) -> winding and normals reversed; ``map`` ->
  ``textures`` -> ``images`` (a data URI or a path relative to the file, as a string or an
  object ``{"url": ...}``).  The texture's offset/repeat/rotation/center are baked into the uvs,
  and ``flipY`` (three.js's default) is converted to the glTF uv convention.  ``emissive``
  (0xRRGGBB sRGB, to linear as ``color``) times ``emissiveIntensity`` (default 1) is the
  emission; ``emissiveMap`` is not read (it may have its own offset/repeat; a warning).
* three.js has no units (``native_units`` None: the normaliser guesses) and is +Y up.

Image paths follow `archwalk.loaders.gltf_uri`: no remote fetches, nothing outside the file's
folder; an image that cannot be read is a warning and the material keeps its colour.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf import unique_name
from archwalk.loaders.gltf_mesh import (MAX_INSTANCED_VERTICES, MAX_SCENE_VERTICES,
                                        compact_vertices, rows_times, transform_geometry)
from archwalk.loaders.gltf_uri import UriError, describe
from archwalk.loaders.images import TextureError
from archwalk.loaders.raw import Progress, RawObject, RawPrimitive, RawScene
from archwalk.loaders.texture_files import texture_from_uri
from archwalk.loaders.threejs_legacy_materials import json_number
from archwalk.loaders.threejs_legacy_read import is_legacy
from archwalk.loaders.threejs_legacy_read import read_document as read_legacy
from archwalk.loaders.threejs_geometry import (GeometryError, LocalGeometry, typed_array,
                                               parse_geometry)
from archwalk.scene import AlphaMode, Material, Texture

MAX_FILE_BYTES = 2 * 1024 * 1024 * 1024
NOT_FORMAT_4 = "not a three.js JSON Object Scene (format 4) file"
MESH_TYPES = {"Mesh", "SkinnedMesh", "InstancedMesh"}
UNDRAWN_TYPES = {"Line", "LineSegments", "LineLoop", "Points", "Sprite"}
TRANSMISSION_ALPHA_LOSS = 0.8  # as in gltf_materials: no refraction, so show glass blended


def srgb_to_linear(c: float) -> float:
    """The sRGB transfer function inverted (c in [0, 1])."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def read(path: str, progress: Progress = None) -> RawScene:
    """Read a three.js JSON Object Scene into a `RawScene` (file units unknown, +Y up)."""
    if progress:
        progress(0.0, "reading three.js JSON")
    doc = _load_json(path)
    # Huge numbers in a file overflow to inf; the normaliser reports non-finite positions.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if is_legacy(doc):
            scene = read_legacy(path, doc, progress)
        else:
            scene = _Reader(path, doc).run(progress)
    if progress:
        progress(1.0, "three.js JSON read")
    return scene


def _load_json(path: str) -> dict:
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise InputError(path, f"the file is {size} bytes, more than {MAX_FILE_BYTES} allowed")
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    try:
        doc = json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise InputError(path, f"{NOT_FORMAT_4}: it is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON (line {exc.lineno} column {exc.colno}: "
                         f"{exc.msg})") from None
    except RecursionError:
        raise InputError(path, "JSON is nested too deeply") from None
    if is_legacy(doc):
        return doc  # format 3.x: read by archwalk.loaders.threejs_legacy
    meta = doc.get("metadata") if isinstance(doc, dict) else None
    if not isinstance(meta, dict):
        raise InputError(path, f"{NOT_FORMAT_4}: it has no 'metadata' object")
    version, kind = meta.get("version"), meta.get("type")
    if kind != "Object":
        raise InputError(path, f"{NOT_FORMAT_4}: its metadata type is {kind!r}, not 'Object'")
    if (not isinstance(version, (int, float)) or isinstance(version, bool)
            or not math.isfinite(version) or int(version) != 4):
        raise InputError(path, f"{NOT_FORMAT_4}: metadata version is {version!r}")
    if not isinstance(doc.get("object"), dict):
        raise InputError(path, "three.js scene has no 'object' (the root of the object tree)")
    return doc


class _Reader:
    def __init__(self, path: str, doc: dict):
        self.path = path
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.doc = doc
        self.warnings: list[str] = []
        self.dependencies: list[str] = []
        self.materials: list[Material] = []
        self._material_info: dict[str, tuple[int, np.ndarray, bool]] = {}  # uuid -> (idx, uv, back)
        self._images: dict[str, tuple[Texture | None, str]] = {}
        self._geometries: dict[str, LocalGeometry | None] = {}
        self._default: int | None = None
        self._instanced_meshes = 0     # numbers the InstancedMeshes: their instance keys
        self.geometry_specs = self._by_uuid("geometries")
        self.texture_specs = self._by_uuid("textures")
        self.image_specs = self._by_uuid("images")
        for uuid, spec in self._by_uuid("materials").items():
            self._material(uuid, spec)

    def error(self, message: str) -> InputError:
        return InputError(self.path, message)

    def warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)

    def _by_uuid(self, key: str) -> dict[str, dict]:
        items = self.doc.get(key, [])
        if not isinstance(items, list):
            raise self.error(f"'{key}' must be an array")
        out = {}
        for i, item in enumerate(items):
            if not isinstance(item, dict) or not isinstance(item.get("uuid"), str):
                raise self.error(f"{key}[{i}] must be an object with a 'uuid' string")
            out.setdefault(item["uuid"], item)
        return out

    # --- materials ----------------------------------------------------------------------------
    def _material(self, uuid: str, spec: dict) -> None:
        name = spec.get("name") if isinstance(spec.get("name"), str) and spec.get("name") else \
            f"material_{len(self.materials)}"
        where = f"material '{name}'"
        kind = str(spec.get("type", "MeshStandardMaterial"))
        color = spec.get("color", 0xFFFFFF)
        if not isinstance(color, int) or isinstance(color, bool) or not 0 <= color <= 0xFFFFFF:
            raise self.error(f"{where}: 'color' must be an integer 0xRRGGBB, not {color!r}")
        rgb = [srgb_to_linear(((color >> s) & 255) / 255.0) for s in (16, 8, 0)]
        opacity = self._num(spec, "opacity", 1.0, where)
        alpha_test = self._num(spec, "alphaTest", 0.0, where)
        transparent = bool(spec.get("transparent", False))
        transmission = self._num(spec, "transmission", 0.0, where)
        if transmission > 0:
            transparent = True
            opacity *= 1.0 - TRANSMISSION_ALPHA_LOSS * min(1.0, transmission)
        if transparent and opacity < 1.0:
            mode = AlphaMode.BLEND
        elif alpha_test > 0:
            mode = AlphaMode.MASK
        elif transparent:
            mode = AlphaMode.BLEND
        else:
            mode = AlphaMode.OPAQUE
        if kind in ("MeshStandardMaterial", "MeshPhysicalMaterial"):
            roughness = self._num(spec, "roughness", 1.0, where)
            metallic = self._num(spec, "metalness", 0.0, where)
        elif kind == "MeshPhongMaterial":
            # Blinn-Phong exponent -> roughness through the usual alpha = sqrt(2 / (n + 2)).
            shininess = max(0.0, self._num(spec, "shininess", 30.0, where))
            roughness, metallic = math.sqrt(2.0 / (shininess + 2.0)), 0.0
        else:
            roughness, metallic = 1.0, 0.0
        side = spec.get("side", 0)
        material = Material(
            name=name,
            base_color=(rgb[0], rgb[1], rgb[2], min(1.0, max(0.0, opacity))),
            alpha_mode=mode,
            alpha_cutoff=alpha_test if alpha_test > 0 else 0.5,
            double_sided=side == 2,
            roughness=min(1.0, max(0.0, roughness)),
            metallic=min(1.0, max(0.0, metallic)),
        )
        material.emissive_rgb = self._emission(spec, where)
        if spec.get("emissiveMap") is not None and material.emissive:
            self.warn(f"{where}: its emissiveMap is not read; it glows in its emissive colour")
        uv_matrix = _uv_matrix({})
        if spec.get("map") is not None:
            texture_spec = self.texture_specs.get(spec["map"]) if isinstance(spec["map"], str) \
                else None
            if texture_spec is None:
                self.warn(f"{where}: its map {spec['map']!r} is not in 'textures'; the base "
                          "colour is used")
                material.missing_texture = str(spec["map"])
            else:
                uv_matrix = _uv_matrix(texture_spec)
                texture, label = self._image(texture_spec.get("image"), where)
                material.base_color_texture = texture
                if texture is None:
                    material.missing_texture = label
        self._material_info[uuid] = (len(self.materials), uv_matrix, side == 1)
        self.materials.append(material)

    def _emission(self, spec: dict, where: str) -> tuple[float, float, float]:
        """``emissive`` (0xRRGGBB, sRGB, default black) -> linear, times ``emissiveIntensity``
        (a number >= 0: three.js's scale of the emitted radiance)."""
        emissive = spec.get("emissive", 0)
        if not isinstance(emissive, int) or isinstance(emissive, bool) or \
                not 0 <= emissive <= 0xFFFFFF:
            raise self.error(f"{where}: 'emissive' must be an integer 0xRRGGBB, not "
                             f"{emissive!r}")
        intensity = self._num(spec, "emissiveIntensity", 1.0, where)
        if intensity < 0:
            raise self.error(f"{where}: 'emissiveIntensity' must be >= 0, not {intensity:g}")
        return tuple(srgb_to_linear(((emissive >> s) & 255) / 255.0) * intensity
                     for s in (16, 8, 0))

    def _num(self, spec: dict, key: str, default: float, where: str) -> float:
        return json_number(spec, key, default, where, self.error)

    def _image(self, uuid, where: str) -> tuple[Texture | None, str]:
        if not isinstance(uuid, str):
            uuid = repr(uuid)  # a malformed reference: reported below as not in 'images'
        if uuid in self._images:
            return self._images[uuid]
        spec = self.image_specs.get(uuid)
        label, texture = f"image {uuid!r}", None
        try:
            if spec is None:
                raise UriError("is not in 'images'")
            url = spec.get("url")
            if isinstance(url, dict):
                url = url.get("url", url)
            if not isinstance(url, str):
                raise UriError("has no url string (raw pixel data and cube maps are not read)")
            label = describe(url) if not url.lower().startswith("data:") else \
                str(spec.get("name") or f"image {uuid}")
            texture = texture_from_uri(url, self.base_dir, label, self.dependencies)
        except (UriError, TextureError) as exc:
            self.warn(f"texture '{label}' ({where}): {exc}; materials using it show their base "
                      "colour")
        self._images[uuid] = (texture, label)
        return texture, label

    def _material_for(self, uuid) -> tuple[int, np.ndarray, bool]:
        if isinstance(uuid, str) and uuid in self._material_info:
            return self._material_info[uuid]
        if uuid is not None:
            self.warn(f"material {uuid!r} is not in 'materials'; a default material is used")
        if self._default is None:
            self._default = len(self.materials)
            self.materials.append(Material(name="default"))
        return self._default, _uv_matrix({}), False

    # --- objects ------------------------------------------------------------------------------
    def _check_scene_size(self, root) -> None:
        """Refuse, before placing anything, a tree whose meshes copy more than
        `MAX_SCENE_VERTICES` vertices in all: each mesh object gets its own copy of its
        geometry, so a small file with many objects reusing one geometry would otherwise expand
        to gigabytes.  Counts hidden objects too (an upper bound)."""
        total, stack = 0, [(root, 0)]
        while stack:
            obj, depth = stack.pop()
            if not isinstance(obj, dict) or depth > 10000:
                continue  # reported by the walk in `run`
            if str(obj.get("type")) in MESH_TYPES:  # as `run` reads it
                spec = self.geometry_specs.get(obj.get("geometry")) if isinstance(
                    obj.get("geometry"), str) else None
                if spec is not None:
                    geometry, _ = self._geometry(obj.get("geometry"), "")
                    copies = 1
                    matrices = obj.get("instanceMatrix")
                    if obj.get("type") == "InstancedMesh" and isinstance(matrices, dict) and \
                            isinstance(matrices.get("array"), list):
                        copies = max(1, len(matrices["array"]) // 16)
                    total += copies * (len(geometry.positions) if geometry is not None else 0)
                    if total > MAX_SCENE_VERTICES:
                        raise self.error(f"the meshes place more than {MAX_SCENE_VERTICES} "
                                         "vertices in all (geometries reused by many objects), "
                                         "more than archwalk holds")
            children = obj.get("children", [])
            if isinstance(children, list):
                stack.extend((c, depth + 1) for c in children)

    def run(self, progress: Progress) -> RawScene:
        root = self.doc["object"]
        self._check_scene_size(root)
        objects: list[RawObject] = []
        names: set[str] = set()
        stack = [(root, np.eye(4), True, 0)]
        counter = 0
        while stack:
            obj, parent_world, visible, depth = stack.pop()
            if not isinstance(obj, dict):
                raise self.error("each object and child must be a JSON object")
            if depth > 10000:
                raise self.error("the object tree is nested more than 10000 levels deep")
            kind = str(obj.get("type", "Object3D"))
            world = parent_world @ self._matrix(obj, counter)
            visible = visible and obj.get("visible", True) is not False
            name = obj.get("name") if isinstance(obj.get("name"), str) else ""
            if kind in MESH_TYPES:
                prims, geo_name = self._mesh(obj, world, visible, name or f"object_{counter}")
                label = name or geo_name or f"object_{counter}"
                objects.append(RawObject(unique_name(label, names), prims, world))
            elif kind in UNDRAWN_TYPES:
                self.warn(f"{kind} objects are not drawn (only meshes)")
                if name:
                    objects.append(RawObject(unique_name(name, names), [], world))
            elif name and not (obj is root and kind == "Scene"):  # the Scene is no marker
                objects.append(RawObject(unique_name(name, names), [], world))
            counter += 1
            if progress and counter % 256 == 0:
                progress(0.5, f"objects ({counter})")
            children = obj.get("children", [])
            if not isinstance(children, list):
                raise self.error(f"object '{name or counter}': 'children' must be an array")
            stack.extend((c, world, visible, depth + 1) for c in reversed(children))
        return RawScene(objects=objects, materials=self.materials, format="threejs",
                        native_units=None, native_up="y", warnings=self.warnings,
                        dependencies=self.dependencies)

    def _matrix(self, obj: dict, counter: int) -> np.ndarray:
        values = obj.get("matrix")
        if values is None:
            return np.eye(4)
        if (not isinstance(values, list) or len(values) != 16
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           for v in values)):
            raise self.error(f"object '{obj.get('name') or counter}': 'matrix' must be 16 numbers")
        m = np.array(values, dtype=np.float64).reshape(4, 4).T  # three.js stores column-major
        if not np.all(np.isfinite(m)):
            raise self.error(f"object '{obj.get('name') or counter}': 'matrix' is not finite")
        return m

    def _geometry(self, uuid, label: str) -> tuple[LocalGeometry | None, str]:
        spec = self.geometry_specs.get(uuid) if isinstance(uuid, str) else None
        if spec is None:
            raise self.error(f"object '{label}' refers to geometry {uuid!r}, which is not in "
                             "'geometries'")
        geo_name = spec.get("name") if isinstance(spec.get("name"), str) else ""
        if uuid not in self._geometries:
            try:
                geometry = parse_geometry(spec)
            except GeometryError as exc:
                raise self.error(f"geometry '{geo_name or uuid}': {exc}") from None
            if geometry is None:
                self.warn(f"geometry type {spec.get('type')!r} is not supported; objects using "
                          "it are not drawn")
            self._geometries[uuid] = geometry
        return self._geometries[uuid], geo_name

    def _mesh(self, obj: dict, world: np.ndarray, visible: bool, label: str):
        geometry, geo_name = self._geometry(obj.get("geometry"), label)
        if geometry is None or not visible:
            return [], geo_name
        worlds = world[None]
        if obj.get("type") == "InstancedMesh":
            instances = self._instance_matrices(obj, label)
            if len(geometry.positions) * len(instances) > MAX_INSTANCED_VERTICES:
                raise self.error(f"object '{label}': {len(instances)} instances of "
                                 f"{len(geometry.positions)} vertices are more than archwalk "
                                 f"holds ({MAX_INSTANCED_VERTICES} vertices)")
            worlds = world[None] @ instances
        material = obj.get("material")
        n_index = len(geometry.index) if geometry.index is not None else len(geometry.positions)
        if isinstance(material, list):
            ranges = geometry.groups or [(0, n_index, 0)]
            parts = [(s, c, material[m]) for s, c, m in ranges if m < len(material)]
        else:
            parts = [(0, n_index, material)]
        prims = []
        copies = len(worlds) > 1
        if copies:
            self._instanced_meshes += 1
        for part, (start, count, mat_uuid) in enumerate(parts):
            local = self._local_part(geometry, start, count, mat_uuid)
            if local is None or not len(worlds):
                continue
            if not copies:
                # Meshes sharing one geometry and material are copies too: the normaliser groups
                # the keys it meets twice or more and ignores the others
                prim = _placed(local, worlds)
                prim.instance_key = ("geometry", obj.get("geometry"), part, str(mat_uuid))
                prim.instance_world = worlds[0]
                prims.append(prim)
                continue
            # one primitive per instance, tagged: the renderer draws them instanced
            for world_k in worlds:
                prim = _placed(local, world_k[None])
                prim.instance_key = ("InstancedMesh", self._instanced_meshes, part)
                prim.instance_world = world_k
                prims.append(prim)
        return prims, geo_name

    def _instance_matrices(self, obj: dict, label: str) -> np.ndarray:
        """(K, 4, 4) instance matrices of an InstancedMesh (``instanceMatrix``, ``count``)."""
        spec = obj.get("instanceMatrix")
        if not isinstance(spec, dict):
            raise self.error(f"object '{label}': InstancedMesh has no 'instanceMatrix'")
        try:
            values = typed_array(spec.get("array"), spec.get("type", "Float32Array"),
                                 "instanceMatrix")
        except GeometryError as exc:
            raise self.error(f"object '{label}': {exc}") from None
        mats = values[: len(values) - len(values) % 16].astype(np.float64).reshape(-1, 16)
        count = obj.get("count", len(mats))
        if isinstance(count, int) and not isinstance(count, bool) and 0 <= count < len(mats):
            mats = mats[:count]
        return mats.reshape(-1, 4, 4).transpose(0, 2, 1)  # each one column-major

    def _local_part(self, geo: LocalGeometry, start: int, count: int, mat_uuid):
        """The triangles [start, start + count) of ``geo``'s index list with their own
        vertices, in the geometry's local frame, as a `_LocalPart`; None when there are none."""
        mat_index, uv_matrix, back_side = self._material_for(mat_uuid)
        if geo.index is not None:
            flat = geo.index[start:start + count]
        else:
            flat = np.arange(start, min(start + count, len(geo.positions)), dtype=np.uint32)
        flat = flat[: len(flat) - len(flat) % 3]
        if not len(flat):
            return None
        indices = np.ascontiguousarray(flat.reshape(-1, 3), dtype=np.uint32)
        indices, positions, normals, uvs = compact_vertices(indices, geo.positions, geo.normals,
                                                            geo.uvs)
        if uvs is not None:
            uvs = (rows_times(uvs, uv_matrix[:2, :2]) + uv_matrix[:2, 2]).astype(np.float32)
        return _LocalPart(positions, normals, indices, uvs, mat_index, back_side)


@dataclass
class _LocalPart:
    """One material's triangles of a geometry, in its local frame (file units)."""

    positions: np.ndarray          # (N, 3)
    normals: np.ndarray | None     # (N, 3)
    indices: np.ndarray            # (M, 3) uint32
    uvs: np.ndarray | None         # (N, 2) float32, glTF convention
    material: int                  # index into the reader's materials
    back_side: bool                # three.js BackSide: winding and normals reversed


def _placed(local: _LocalPart, worlds: np.ndarray) -> RawPrimitive:
    """``local`` placed by each of ``worlds`` ((K, 4, 4), file units), the K copies in one
    primitive."""
    # BackSide: three.js draws the back faces lit from behind; reversing the winding and
    # the normals gives the same picture with front faces.
    out_pos, out_n, indices = transform_geometry(local.positions, local.normals, local.indices,
                                                 worlds, flip=local.back_side)
    if out_n is not None and local.back_side:
        out_n = -out_n
    out_uv = None if local.uvs is None else np.tile(local.uvs, (len(worlds), 1))
    return RawPrimitive(positions=out_pos, indices=indices, material=local.material,
                        normals=out_n, uvs=out_uv)


def _uv_matrix(texture: dict) -> np.ndarray:
    """three.js uv -> glTF uv as a 3x3 affine matrix: the texture's offset/repeat/rotation/
    center (``Matrix3.setUvTransform``), then ``v' = 1 - v`` when ``flipY`` (the default)."""
    def pair(key, default):
        v = texture.get(key, default)
        ok = isinstance(v, list) and len(v) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        return [float(x) for x in v] if ok else default
    ox, oy = pair("offset", [0.0, 0.0])
    sx, sy = pair("repeat", [1.0, 1.0])
    cx, cy = pair("center", [0.0, 0.0])
    rot = texture.get("rotation", 0.0)
    rot = float(rot) if isinstance(rot, (int, float)) and not isinstance(rot, bool) else 0.0
    c, s = math.cos(rot), math.sin(rot)
    m = np.array([
        [sx * c, sx * s, -sx * (c * cx + s * cy) + cx + ox],
        [-sy * s, sy * c, -sy * (-s * cx + c * cy) + cy + oy],
        [0.0, 0.0, 1.0],
    ])
    if texture.get("flipY", True) is not False:
        m = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]]) @ m
    return m
