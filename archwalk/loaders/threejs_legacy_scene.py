"""three.js JSON Scene format 3.2 (``metadata.type == "scene"``: the r6x Blender exporter's
"Export scene", read by ``THREE.SceneLoader``) -> `RawObject` list.

* ``objects``: an object (id -> object) of objects, each with ``children`` of the same shape
  (an array is accepted too).  The local transform is ``matrix`` (16 numbers, row by row as
  ``Matrix4.set`` takes them), else ``position``, ``quaternion`` ([x, y, z, w]) or ``rotation``
  (Euler XYZ radians: R = Rx Ry Rz) or, for a camera, ``target`` (looked at along -Z), and
  ``scale``; the top-level ``transform`` (position/rotation/scale) places the whole scene.
  Objects are named by their id, made unique with ``.1``, ``.2``...
* A mesh is an object with a ``geometry``: its ``material`` names a scene material (used for
  every face; a ``MeshFaceMaterial`` gives one per face material index) or is empty, and then
  the model's own materials are used.  ``doubleSided`` on the object draws both sides;
  ``visible: false`` hides it (and its children), which are kept as undrawn nodes.
* ``geometries``: ``"ascii"`` with a ``url`` (a format-3 model file beside the scene; its
  ``mapDiffuse`` paths are relative to that file), ``"embedded"`` (the model in
  ``embeds[id]``), and the primitives ``cube``, ``plane``, ``sphere``, ``cylinder`` (built as
  the format-4 reader builds BoxGeometry...).  Other types (``binary``, ``torus``...) and model
  files that cannot be read are warnings: the objects using them are not drawn.
* ``materials``: ``type`` + ``parameters`` (``color`` 0xRRGGBB sRGB, ``opacity``,
  ``transparent``, ``side`` "double"/"back", ``shininess`` for Phong, ``map`` -> a texture id);
  ``textures``: ``url``, ``repeat``, ``offset`` (``wrap`` "mirror" shows as repeat; cube maps
  are not read).
* Cameras and empties become undrawn nodes (a camera named "Camera" is a spawn marker); the
  camera that ``defaults.camera`` names also gives a node "spawn", so the visit starts where
  the scene's default view stood.  Lights are skipped with a warning; ``defaults`` colours and
  fog are not used.

Every referenced file follows `archwalk.loaders.gltf_uri`: no remote fetches, nothing outside
the scene file's folder.
"""

from __future__ import annotations

import json
import math
import posixpath

import numpy as np

from archwalk.loaders.gltf import unique_name
from archwalk.loaders.gltf_uri import UriError, describe, read_uri
from archwalk.loaders.raw import Progress, RawObject
from archwalk.loaders.threejs_geometry import GeometryError, parse_geometry
from archwalk.loaders.threejs_legacy import (LegacyModel, check_vertex_budget, parse_model,
                                             place_model)
from archwalk.loaders.threejs_legacy_faces import FaceSoup
from archwalk.loaders.threejs_legacy_materials import LegacyContext, SceneMaterials, type_of

MAX_MODEL_BYTES = 2 * 1024 * 1024 * 1024  # as threejs.MAX_FILE_BYTES
MAX_DEPTH = 10000
LIGHT_TYPES = {"AmbientLight", "PointLight", "DirectionalLight", "SpotLight",
               "HemisphereLight", "AreaLight"}
CAMERA_TYPES = {"PerspectiveCamera", "OrthographicCamera"}
# Scene-format primitive geometry -> the format-4 type and parameter names that build it.
PRIMITIVES = {
    "cube": ("BoxGeometry", {"width": "width", "height": "height", "depth": "depth",
                             "widthSegments": "widthSegments",
                             "heightSegments": "heightSegments",
                             "depthSegments": "depthSegments"}),
    "plane": ("PlaneGeometry", {"width": "width", "height": "height",
                                "widthSegments": "widthSegments",
                                "heightSegments": "heightSegments"}),
    "sphere": ("SphereGeometry", {"radius": "radius", "widthSegments": "widthSegments",
                                  "heightSegments": "heightSegments"}),
    "cylinder": ("CylinderGeometry", {"topRad": "radiusTop", "botRad": "radiusBottom",
                                      "height": "height", "radSegs": "radialSegments",
                                      "heightSegs": "heightSegments"}),
}


def read_scene(context: LegacyContext, doc: dict, progress: Progress) -> list[RawObject]:
    return _SceneReader(context, doc).run(progress)


def _section(context: LegacyContext, doc: dict, key: str) -> dict:
    items = doc.get(key, {})
    if items is None:
        return {}
    if not isinstance(items, dict) or not all(isinstance(v, dict) for v in items.values()):
        raise context.error(f"'{key}' must be an object of objects (id -> object)")
    return items


def _children(context: LegacyContext, items, where: str) -> list[tuple[str, object]]:
    if items is None:
        return []
    if isinstance(items, dict):
        return list(items.items())
    if isinstance(items, list):
        return [(f"object_{i}", item) for i, item in enumerate(items)]
    raise context.error(f"{where}: 'children' must be an object (id -> object) or an array")


def euler_xyz(angles) -> np.ndarray:
    """3x3 rotation of three.js Euler angles (radians) in order 'XYZ': R = Rx Ry Rz."""
    x, y, z = angles
    rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
    return rx @ ry @ rz


def quaternion_matrix(q) -> np.ndarray:
    """3x3 rotation of a quaternion [x, y, z, w] (normalised first; zero -> identity)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0:
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """3x3 rotation whose -Z axis points from ``eye`` to ``target`` (+Y up), as three.js turns
    a camera."""
    z = eye - target
    if not np.linalg.norm(z) > 0:
        return np.eye(3)
    z = z / np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    if not np.linalg.norm(x) > 1e-12:  # looking straight up or down
        x = np.cross([0.0, 0.0, 1.0], z)
    x = x / np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


class _SceneReader:
    def __init__(self, context: LegacyContext, doc: dict):
        self.context = context
        self.doc = doc
        self.objects_spec = _section(context, doc, "objects")
        self.geometry_specs = _section(context, doc, "geometries")
        self.embeds = _section(context, doc, "embeds")
        self.defaults = doc.get("defaults") or {}
        if not isinstance(self.defaults, dict):
            raise context.error("'defaults' must be a JSON object")
        self.materials = SceneMaterials(context, _section(context, doc, "materials"),
                                        _section(context, doc, "textures"))
        self._models: dict[str, LegacyModel | None] = {}
        self._model_refs: dict[str, list] = {}  # geometry id -> the model's own MaterialRefs

    # --- transforms ---------------------------------------------------------------------------
    def _vector(self, spec: dict, key: str, size: int, default, where: str):
        value = spec.get(key)
        if value is None:
            return default
        if (not isinstance(value, list) or len(value) != size or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value)):
            raise self.context.error(f"{where}: '{key}' must be {size} finite numbers, not "
                                     f"{value!r}"[:300])
        return np.array(value, dtype=np.float64)

    def _local(self, spec: dict, where: str) -> np.ndarray:
        matrix = self._vector(spec, "matrix", 16, None, where)
        if matrix is not None:
            return matrix.reshape(4, 4)  # Matrix4.set takes the rows in order
        position = self._vector(spec, "position", 3, np.zeros(3), where)
        quaternion = self._vector(spec, "quaternion", 4, None, where)
        rotation = self._vector(spec, "rotation", 3, None, where)
        target = self._vector(spec, "target", 3, None, where)
        if quaternion is not None:
            rot = quaternion_matrix(quaternion)
        elif rotation is not None:
            rot = euler_xyz(rotation)
        elif target is not None and type_of(spec) in CAMERA_TYPES:
            rot = look_at(position, target)
        else:
            rot = np.eye(3)
        out = np.eye(4)
        out[:3, :3] = rot * self._vector(spec, "scale", 3, np.ones(3), where)[None, :]
        out[:3, 3] = position
        return out

    # --- geometries ---------------------------------------------------------------------------
    def _model(self, geometry_id) -> LegacyModel | None:
        if not isinstance(geometry_id, str) or geometry_id not in self.geometry_specs:
            raise self.context.error(f"an object refers to geometry {geometry_id!r}, which is "
                                     "not in 'geometries'"[:300])
        if geometry_id not in self._models:
            self._models[geometry_id] = self._load_geometry(geometry_id)
        return self._models[geometry_id]

    def _load_geometry(self, geometry_id: str) -> LegacyModel | None:
        spec, context = self.geometry_specs[geometry_id], self.context
        kind, where = type_of(spec), f"geometry '{geometry_id}'"
        rel_dir = ""
        if kind == "ascii":
            url = spec.get("url")
            label = describe(url) if isinstance(url, str) else repr(url)
            try:
                data, path = read_uri(url, context.base_dir, max_bytes=MAX_MODEL_BYTES)
                model_doc = json.loads(data.decode("utf-8-sig"))
            except UriError as exc:
                context.warn(f"{where} ({label}): {exc}; objects using it are not drawn")
                return None
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
                context.warn(f"{where} ({label}): not a JSON model file; objects using it are "
                             "not drawn")
                return None
            if path is not None:
                context.dependencies.append(path)
                rel_dir = posixpath.dirname(posixpath.normpath(url.replace("\\", "/")))
            where = f"{where} ({label})"
        elif kind == "embedded":
            model_doc = self.embeds.get(spec.get("id")) if isinstance(spec.get("id"), str) \
                else None
            if model_doc is None:
                context.warn(f"{where}: embedded model {spec.get('id')!r} is not in 'embeds'; "
                             "objects using it are not drawn")
                return None
        elif kind in PRIMITIVES:
            return self._primitive_geometry(spec, where)
        else:
            context.warn(f"geometry type {spec.get('type')!r} is not supported; objects using "
                         "it are not drawn")
            return None
        model = parse_model(context, model_doc, where)
        self._model_refs[geometry_id] = [context.material(m, i, rel_dir)
                                         for i, m in enumerate(model.material_specs)]
        return model

    def _primitive_geometry(self, spec: dict, where: str) -> LegacyModel:
        kind, names = PRIMITIVES[type_of(spec)]
        params = {"type": kind, **{new: spec[old] for old, new in names.items() if old in spec}}
        try:
            local = parse_geometry(params)
        except GeometryError as exc:
            raise self.context.error(f"{where}: {exc}") from None
        index = local.index if local.index is not None else np.arange(len(local.positions))
        tris = index[: len(index) - len(index) % 3].astype(np.int64).reshape(-1, 3)
        soup = FaceSoup(vertex=tris, material=np.zeros(len(tris), np.int64), uv=tris,
                        normal=tris, has_face_uv=False, has_color=False, extra_uv_layers=False)
        return LegacyModel(local.positions, local.normals, local.uvs, soup, [])

    def _mesh(self, spec: dict, world: np.ndarray):
        model = self._model(spec.get("geometry"))
        if model is None:
            return []
        refs = self._model_refs.get(spec.get("geometry"), [])
        override = None
        if spec.get("material") not in (None, ""):
            material = self.materials.get(spec["material"]) \
                if isinstance(spec["material"], str) else self.materials.as_ref(None)
            if isinstance(material, list):
                refs = material
            else:
                override = material
        if spec.get("doubleSided") is True:
            refs = [self.materials.double_sided(r) for r in refs]
            override = self.materials.double_sided(override) if override is not None else None
        check_vertex_budget(self.context, len(model.soup.vertex) * 3)
        return place_model(self.context, model, refs, override, world)

    def run(self, progress: Progress) -> list[RawObject]:
        context = self.context
        transform = self.doc.get("transform") or {}
        if not isinstance(transform, dict):
            raise context.error("'transform' must be a JSON object")
        root = self._local({k: v for k, v in transform.items() if k != "matrix"}, "transform")
        objects, names, cameras = [], set(), {}
        stack = [(oid, spec, root, True, 0) for oid, spec in
                 reversed(_children(context, self.objects_spec, "objects"))]
        while stack:
            oid, spec, parent, visible, depth = stack.pop()
            where = f"object '{oid}'"
            if not isinstance(spec, dict):
                raise context.error(f"{where} must be a JSON object")
            if depth > MAX_DEPTH:
                raise context.error(f"the object tree is nested more than {MAX_DEPTH} levels")
            world = parent @ self._local(spec, where)
            visible = visible and spec.get("visible") is not False
            kind = type_of(spec)
            if kind in LIGHT_TYPES:
                context.warn("lights are not used (archwalk lights the scene by its sun and sky)")
                continue
            prims = self._mesh(spec, world) if "geometry" in spec and visible else []
            if "geometry" in spec and not visible:
                self._model(spec.get("geometry"))  # a dangling reference is still an error
            name = unique_name(str(oid) or "object", names)
            objects.append(RawObject(name, prims, world))
            if kind in CAMERA_TYPES:
                cameras[oid] = world
            if progress and len(objects) % 256 == 0:
                progress(0.5, f"objects ({len(objects)})")
            stack.extend((cid, child, world, visible, depth + 1) for cid, child in
                         reversed(_children(context, spec.get("children"), where)))
        default_camera = self.defaults.get("camera")
        if isinstance(default_camera, str) and default_camera in cameras and \
                "spawn" not in {n.lower() for n in names}:
            objects.append(RawObject(unique_name("spawn", names), [], cameras[default_camera]))
        return objects
