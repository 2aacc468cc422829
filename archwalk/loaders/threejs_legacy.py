"""three.js legacy JSON (r5x-r7x exporters for Blender, 3ds Max and Maya): JSON Model format 3
(``metadata.formatVersion`` 3 or 3.1, files named ``.js`` or ``.json``) here, JSON Scene format
3.2 (``metadata.type == "scene"``) in `archwalk.loaders.threejs_legacy_scene`.
`archwalk.loaders.threejs` recognises both by their metadata and hands them over.

A model is read as ``THREE.JSONLoader`` reads it:

* ``vertices`` (x, y, z triples) times ``1 / scale`` (``scale`` defaults to 1); ``normals``;
  ``uvs`` (a list of layers; the first is the one drawn); ``faces`` (the type-bitmask stream of
  `archwalk.loaders.threejs_legacy_faces`).  Given normals are used per corner, so a face normal
  gives a hard-edged face; a face without normals in a model where others have them is drawn
  flat (three.js's computed face normal); a model without any normals gets the normaliser's.
* ``materials`` (`archwalk.loaders.threejs_legacy_materials`) as ``THREE.Loader.createMaterial``
  maps them: ``DbgName`` (name),
  ``colorDiffuse`` (sRGB, else ``DbgColor``), ``transparency``/``opacity`` with ``transparent``
  (blend), ``doubleSided``, ``flipSided`` (back side: winding and normals reversed),
  ``shading`` ``"phong"`` (``specularCoef`` -> roughness), ``mapDiffuse`` with
  ``mapDiffuseRepeat``/``mapDiffuseOffset`` baked into the uvs (``mapDiffuseWrap``: repeat;
  mirrored repeat is shown as repeat).  ``colorAmbient``/``colorSpecular`` are checked, not
  used (the lighting is a matte sun + sky).  A face's material index past the list gets a
  default material, with a warning.
* Ignored with a warning: face and vertex colours (archwalk's materials have none), face uvs,
  uv layers after the first, morph targets, skin weights and bones (the rest pose is shown).
* No units (``native_units`` None: the normaliser guesses, as for OBJ), +Y up.  Texture
  coordinates have v up (``flipY``) and are converted to the glTF convention as in format 4.
"""

from __future__ import annotations

import numpy as np

from archwalk.loaders.gltf_mesh import MAX_SCENE_VERTICES, rows_times, transform_geometry
from archwalk.loaders.raw import RawPrimitive
from archwalk.loaders.threejs_legacy_faces import FaceSoup, FaceStreamError, parse_faces
from archwalk.loaders.threejs_legacy_materials import LegacyContext, MaterialRef

FORMAT = "threejs3"
IGNORED_ANIMATION = ("morphTargets", "morphColors", "skinWeights", "skinIndices", "bones",
                     "animation", "animations")


class LegacyModel:
    """A decoded format-3 model in its own frame (vertices already times ``1 / scale``)."""

    def __init__(self, positions, normals, uvs, soup: FaceSoup, material_specs: list):
        self.positions: np.ndarray = positions        # (N, 3) float64
        self.normals: np.ndarray | None = normals     # (K, 3) float64, as written
        self.uvs: np.ndarray | None = uvs             # (U, 2) float64, first layer, v up
        self.soup = soup
        self.material_specs: list[dict] = material_specs


def _numbers(context: LegacyContext, doc: dict, key: str, width: int, where: str) -> np.ndarray:
    values = doc.get(key, [])
    if values is None:
        values = []
    if not isinstance(values, list):
        raise context.error(f"{where}: '{key}' must be an array of numbers")
    try:
        arr = np.array(values) if values else np.zeros(0)
    except (TypeError, ValueError, OverflowError):  # ragged nesting
        arr = np.zeros((0, 0))
    if arr.ndim != 1 or arr.dtype.kind not in "iuf":  # strings, null, booleans, nested, bignums
        raise context.error(f"{where}: '{key}' must be a flat array of numbers")
    arr = arr.astype(np.float64)
    if len(arr) % width:
        raise context.error(f"{where}: '{key}' has {len(arr)} numbers, not a multiple of {width}")
    if not np.all(np.isfinite(arr)):
        raise context.error(f"{where}: '{key}' holds NaN or infinity")
    return arr.reshape(-1, width)


def parse_model(context: LegacyContext, doc, where: str) -> LegacyModel:
    """Decode a format-3 model document (a whole file, or a scene's embedded model)."""
    if not isinstance(doc, dict):
        raise context.error(f"{where} must be a JSON object")
    scale = context.number(doc, "scale", 1.0, where)
    if not scale > 0:
        raise context.error(f"{where}: 'scale' must be a positive number, not {scale!r}")
    positions = _numbers(context, doc, "vertices", 3, where) * (1.0 / scale)
    normals = _numbers(context, doc, "normals", 3, where)
    layers = doc.get("uvs", [])
    if layers is None:
        layers = []
    if not isinstance(layers, list) or not all(isinstance(layer, list) for layer in layers):
        raise context.error(f"{where}: 'uvs' must be an array of uv layers (arrays)")
    n_layers = sum(1 for layer in layers if layer)  # JSONLoader counts non-empty layers
    uv_layers = [_numbers(context, {"uvs": layer}, "uvs", 2, where) for layer in
                 layers[:n_layers]]
    colors = doc.get("colors", [])
    if colors is not None and not isinstance(colors, list):
        raise context.error(f"{where}: 'colors' must be an array")
    try:
        soup = parse_faces(doc.get("faces", []), len(positions), len(normals),
                           [len(layer) for layer in uv_layers], len(colors or []))
    except FaceStreamError as exc:
        raise context.error(f"{where}: {exc}") from None
    if not len(soup.vertex):
        raise context.error(f"{where} has no faces")
    materials = doc.get("materials", [])
    if materials is None:
        materials = []
    if not isinstance(materials, list):
        raise context.error(f"{where}: 'materials' must be an array")
    if soup.has_color:
        context.warn("face and vertex colours are not shown (archwalk's materials have none)")
    if soup.has_face_uv:
        context.warn("face uvs (face type bit 2) are not drawn (three.js ignores them too)")
    if soup.extra_uv_layers:
        context.warn("uv layers after the first are not used")
    if any(doc.get(key) for key in IGNORED_ANIMATION):
        context.warn("morph targets, skin weights and bones are ignored: the model is shown in "
                     "its rest pose")
    return LegacyModel(positions, normals if len(normals) else None,
                       uv_layers[0] if uv_layers else None, soup, materials)


def check_vertex_budget(context: LegacyContext, vertices: int) -> None:
    """Refuse, before copying, a scene whose placements copy more than `MAX_SCENE_VERTICES`
    vertices in all.  ``vertices`` is a placement's triangle corners (3 a triangle): an upper
    bound of the vertices it makes, known before the corners are welded."""
    context.placed_vertices += vertices
    if context.placed_vertices > MAX_SCENE_VERTICES:
        raise context.error(f"the meshes place more than {MAX_SCENE_VERTICES} vertices in all "
                            "(models reused by many objects), more than archwalk holds")


def place_model(context: LegacyContext, model: LegacyModel, refs: list[MaterialRef],
                override: MaterialRef | None, world: np.ndarray) -> list[RawPrimitive]:
    """The model's triangles placed by ``world`` (4x4, file frame), one primitive per
    material: ``override`` for every face if given, else ``refs[face material index]``."""
    soup = model.soup
    groups: dict[int, tuple[MaterialRef, np.ndarray]] = {}
    for face_material in np.unique(soup.material).tolist():
        if override is not None:
            ref = override
        elif 0 <= face_material < len(refs):
            ref = refs[face_material]
        elif not refs:  # a model without materials: three.js draws it with a default one
            ref = context.default_material()
        else:
            context.warn(f"faces use material {face_material}, but the model has "
                         f"{len(refs)}; a default material is used")
            ref = context.default_material()
        mask = soup.material == face_material
        if ref.index in groups:
            mask = mask | groups[ref.index][1]
        groups[ref.index] = (ref, mask)
    return [_primitive(model, mask, ref, world) for ref, mask in groups.values()]


def _primitive(model: LegacyModel, mask: np.ndarray, ref: MaterialRef,
               world: np.ndarray) -> RawPrimitive:
    vertex, uv, normal = model.soup.vertex[mask], model.soup.uv[mask], model.soup.normal[mask]
    normal_table = None
    if model.normals is not None and (normal >= 0).any():
        normal_table = model.normals
        missing = np.nonzero((normal < 0).any(axis=1))[0]
        if len(missing):  # drawn flat, as three.js draws a face without vertex normals
            p = model.positions[vertex[missing]]
            flat = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            normal = normal.copy()
            normal[missing] = (len(normal_table) + np.arange(len(missing)))[:, None]
            normal_table = np.concatenate([normal_table, flat])
    uv_table = None
    if model.uvs is not None and (uv >= 0).any():
        uv_table = np.concatenate([model.uvs, np.zeros((1, 2))])  # the last row: no uv given
        uv = np.where(uv < 0, len(model.uvs), uv)
    corners = np.stack([vertex.ravel(), np.maximum(uv, 0).ravel(),
                        np.maximum(normal, 0).ravel()], axis=1)
    unique, inverse = _unique_rows(corners)
    positions = model.positions[unique[:, 0]]
    normals = normal_table[unique[:, 2]].astype(np.float32) if normal_table is not None else None
    uvs = None
    if uv_table is not None:
        m = ref.uv_matrix
        uvs = (rows_times(uv_table[unique[:, 1]], m[:2, :2]) + m[:2, 2]).astype(np.float32)
    indices = inverse.reshape(-1, 3).astype(np.uint32)
    out_pos, out_n, indices = transform_geometry(positions, normals, indices, world,
                                                 flip=ref.back_side)
    if out_n is not None and ref.back_side:
        out_n = -out_n
    return RawPrimitive(positions=out_pos, indices=indices, material=ref.index, normals=out_n,
                        uvs=uvs)


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (vertex, uv, normal) corner rows and each row's index among them; one int64
    key per row when the ranges allow it (sorting scalars is ~10x faster than rows)."""
    spans = rows.max(axis=0) + 1 if len(rows) else np.ones(3, np.int64)
    if int(spans[0]) * int(spans[1]) * int(spans[2]) < (1 << 62):
        keys = (rows[:, 0] * int(spans[1]) + rows[:, 1]) * int(spans[2]) + rows[:, 2]
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        return rows[first], inverse.ravel()
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    return unique, inverse.ravel()
