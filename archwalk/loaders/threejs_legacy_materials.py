"""Materials and textures of the three.js legacy formats (see `archwalk.loaders.threejs_legacy`):
the state one load shares (`LegacyContext`: warnings, dependencies, materials, decoded
textures), a format-3 model material as ``THREE.Loader.createMaterial`` maps it, and a
Scene-format-3.2 material (``type`` + ``parameters``, textures by id) as ``SceneLoader`` builds
it.  Colours are sRGB in the files and linear in `archwalk.scene.Material`."""

from __future__ import annotations

import math
import os

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf_uri import UriError, describe, is_data_uri
from archwalk.loaders.images import TextureError
from archwalk.loaders.mtl import srgb_to_linear
from archwalk.loaders.texture_files import texture_from_uri
from archwalk.scene import AlphaMode, Material, Texture

def json_number(spec: dict, key: str, default: float, where: str, error) -> float:
    """``spec[key]`` as a finite float (``default`` when absent or null); ``error(message)``
    makes the exception raised for anything else (both three.js readers use it)."""
    value = spec.get(key, default)
    if value is None:
        return default
    if (not isinstance(value, (int, float)) or isinstance(value, bool)
            or not math.isfinite(value)):
        raise error(f"{where}: '{key}' must be a number, not {value!r}")
    return float(value)


class MaterialRef:
    """A material of the RawScene as a mesh uses it: index, uv transform (3x3, three.js uv ->
    glTF uv) and whether three.js draws its back side."""

    def __init__(self, index: int, uv_matrix: np.ndarray, back_side: bool):
        self.index, self.uv_matrix, self.back_side = index, uv_matrix, back_side


class LegacyContext:
    """What one load shares: the file, warnings, dependencies, the materials and textures."""

    def __init__(self, path: str):
        self.path = path
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.warnings: list[str] = []
        self.dependencies: list[str] = []
        self.materials: list[Material] = []
        self.placed_vertices = 0
        self._textures: dict[str, tuple[Texture | None, str]] = {}
        self._default: MaterialRef | None = None

    def error(self, message: str) -> InputError:
        return InputError(self.path, message)

    def warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)

    def default_material(self) -> MaterialRef:
        if self._default is None:
            self._default = MaterialRef(len(self.materials), texture_uv_matrix(), False)
            self.materials.append(Material(name="default"))
        return self._default

    def add_material(self, material: Material, uv_matrix: np.ndarray, back: bool) -> MaterialRef:
        self.materials.append(material)
        return MaterialRef(len(self.materials) - 1, uv_matrix, back)

    def texture(self, uri, rel_dir: str, where: str) -> tuple[Texture | None, str]:
        """The decoded image ``uri`` names (relative to the folder ``rel_dir`` inside the
        file's folder), or None with a warning; and its label for messages."""
        if not isinstance(uri, str):
            self.warn(f"{where}: its texture {uri!r} is not a file name; the colour is used")
            return None, repr(uri)
        resolved = scene_relative(uri, rel_dir)
        if resolved in self._textures:
            return self._textures[resolved]
        label, texture = describe(uri), None
        try:
            texture = texture_from_uri(resolved, self.base_dir, label, self.dependencies)
        except (UriError, TextureError) as exc:
            self.warn(f"texture '{label}' ({where}): {exc}; materials using it show their "
                      "colour")
        self._textures[resolved] = (texture, label)
        return texture, label

    def number(self, spec: dict, key: str, default: float, where: str) -> float:
        return json_number(spec, key, default, where, self.error)

    def pair(self, spec: dict, key: str, where: str):
        value = spec.get(key)
        if value is None:
            return None
        if (not isinstance(value, list) or len(value) != 2 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value)):
            raise self.error(f"{where}: '{key}' must be two numbers, not {value!r}")
        return [float(v) for v in value]

    def material(self, spec, index: int, rel_dir: str) -> MaterialRef:
        """A format-3 model material (``THREE.Loader.createMaterial``'s fields)."""
        if not isinstance(spec, dict):
            raise self.error(f"materials[{index}] must be a JSON object")
        name = spec.get("DbgName") if isinstance(spec.get("DbgName"), str) and \
            spec.get("DbgName") else f"material_{index}"
        where = f"material '{name}'"
        rgb = (1.0, 1.0, 1.0)
        for key in ("colorAmbient", "colorSpecular", "colorEmissive", "colorDiffuse"):
            value = spec.get(key)
            if value is not None and (not isinstance(value, list) or len(value) != 3 or not all(
                    isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                    for c in value)):
                raise self.error(f"{where}: '{key}' must be three numbers, not {value!r}")
        if spec.get("colorDiffuse") is not None:
            rgb = tuple(srgb_to_linear(float(c)) for c in spec["colorDiffuse"])
        elif spec.get("DbgColor") is not None:
            rgb = hex_color(self, spec["DbgColor"], where, "DbgColor")
        opacity = self.number(spec, "opacity", 1.0, where)
        opacity = self.number(spec, "transparency", opacity, where)
        transparent = spec.get("transparent", False) is True
        roughness = 1.0
        if str(spec.get("shading", "")).lower() == "phong":
            shininess = max(0.0, self.number(spec, "specularCoef", 30.0, where))
            roughness = math.sqrt(2.0 / (shininess + 2.0))  # as the format-4 reader maps Phong
        material = Material(
            name=name, base_color=(rgb[0], rgb[1], rgb[2], min(1.0, max(0.0, opacity))),
            alpha_mode=AlphaMode.BLEND if transparent else AlphaMode.OPAQUE,
            double_sided=spec.get("doubleSided") is True, roughness=min(1.0, roughness))
        if spec.get("colorEmissive") is not None:
            # display values as colorDiffuse (checked above); Loader.createMaterial's emissive
            material.emissive_rgb = tuple(srgb_to_linear(float(c))
                                          for c in spec["colorEmissive"])
        uv_matrix = texture_uv_matrix(self.pair(spec, "mapDiffuseOffset", where),
                                      self.pair(spec, "mapDiffuseRepeat", where))
        wrap = spec.get("mapDiffuseWrap")
        if isinstance(wrap, list) and "mirror" in wrap:
            self.warn(f"{where}: mirrored texture repeat is shown as plain repeat")
        image = spec.get("mapDiffuse")
        if image not in (None, ""):
            texture, label = self.texture(image, rel_dir, where)
            material.base_color_texture = texture
            if texture is None:
                material.missing_texture = label
        return self.add_material(material, uv_matrix, spec.get("flipSided") is True)


def hex_color(context: LegacyContext, value, where: str, key: str) -> tuple:
    """0xRRGGBB (sRGB) -> linear RGB."""
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 0xFFFFFF:
        raise context.error(f"{where}: '{key}' must be an integer 0xRRGGBB, not {value!r}")
    return tuple(srgb_to_linear(((value >> s) & 255) / 255.0) for s in (16, 8, 0))


def scene_relative(uri: str, rel_dir: str) -> str:
    """``uri`` as written in a file inside the folder ``rel_dir`` (relative to the loaded file's
    folder, "" for that folder), as a URI relative to the loaded file's folder.  Data URIs,
    absolute paths and URLs are left as they are, for `read_uri` to decode or refuse."""
    text = uri.strip().replace("\\", "/")
    if not rel_dir or is_data_uri(text) or text.startswith("/") or ":" in text.split("/")[0]:
        return uri
    return f"{rel_dir}/{text}"


def texture_uv_matrix(offset=None, repeat=None) -> np.ndarray:
    """three.js legacy uv -> glTF uv: ``uv * repeat + offset`` (the legacy shaders'
    ``offsetRepeat``), then ``v' = 1 - v`` (``flipY``), as a 3x3 affine matrix: the format-4
    reader's ``threejs._uv_matrix`` without rotation (which the legacy formats do not have)."""
    ox, oy = offset or (0.0, 0.0)
    sx, sy = repeat or (1.0, 1.0)
    return np.array([[sx, 0.0, ox], [0.0, -sy, 1.0 - oy], [0.0, 0.0, 1.0]])


def type_of(spec: dict) -> str | None:
    """The ``type`` string of an object, geometry or material (None if absent or not text)."""
    kind = spec.get("type")
    return kind if isinstance(kind, str) else None


class SceneMaterials:
    """The scene's ``materials`` (id -> material) and ``textures`` (id -> texture), built once
    each, as a mesh uses them."""

    def __init__(self, context: LegacyContext, material_specs: dict, texture_specs: dict):
        self.context = context
        self.material_specs, self.texture_specs = material_specs, texture_specs
        self._materials: dict[str, MaterialRef | list[MaterialRef]] = {}
        self._double: dict[int, MaterialRef] = {}
    def get(self, material_id, depth: int = 0):
        """A scene material as a `MaterialRef`, a list of them (MeshFaceMaterial), or None."""
        if material_id in self._materials:
            return self._materials[material_id]
        spec = self.material_specs.get(material_id)
        context = self.context
        if spec is None:
            context.warn(f"material {material_id!r} is not in 'materials'; a default material "
                         "is used")
            return context.default_material()
        params = spec.get("parameters", {})
        where = f"material '{material_id}'"
        if not isinstance(params, dict):
            raise context.error(f"{where}: 'parameters' must be a JSON object")
        if type_of(spec) == "MeshFaceMaterial":
            ids = params.get("materials", [])
            if not isinstance(ids, list) or depth > 0:
                raise context.error(f"{where}: 'materials' must be an array of material ids")
            result = [self.as_ref(self.get(i, depth + 1)) if isinstance(i, str)
                      else context.default_material() for i in ids]
        else:
            result = self._plain_material(material_id, type_of(spec), params, where)
        self._materials[material_id] = result
        return result

    def as_ref(self, material) -> MaterialRef:
        return material if isinstance(material, MaterialRef) else self.context.default_material()

    def _plain_material(self, name: str, kind, params: dict, where: str) -> MaterialRef:
        context = self.context
        rgb = hex_color(context, params.get("color", 0xFFFFFF), where, "color")
        opacity = context.number(params, "opacity", 1.0, where)
        transparent = params.get("transparent") is True or opacity < 1.0  # as SceneLoader
        roughness = 1.0
        if kind == "MeshPhongMaterial":
            shininess = max(0.0, context.number(params, "shininess", 30.0, where))
            roughness = math.sqrt(2.0 / (shininess + 2.0))
        side = params.get("side")
        material = Material(
            name=name, base_color=(rgb[0], rgb[1], rgb[2], min(1.0, max(0.0, opacity))),
            alpha_mode=AlphaMode.BLEND if transparent else AlphaMode.OPAQUE,
            double_sided=side == "double", roughness=min(1.0, roughness))
        uv_matrix = texture_uv_matrix()
        texture_id = params.get("map")
        if texture_id is not None:
            texture_spec = self.texture_specs.get(texture_id) if isinstance(texture_id, str) \
                else None
            if texture_spec is None:
                context.warn(f"{where}: its map {texture_id!r} is not in 'textures'; the colour "
                             "is used")
                material.missing_texture = str(texture_id)
            else:
                tex_where = f"texture '{texture_id}'"
                uv_matrix = texture_uv_matrix(context.pair(texture_spec, "offset", tex_where),
                                              context.pair(texture_spec, "repeat", tex_where))
                wrap = texture_spec.get("wrap")
                if isinstance(wrap, list) and "mirror" in wrap:
                    context.warn(f"{tex_where}: mirrored repeat is shown as plain repeat")
                url = texture_spec.get("url")
                if isinstance(url, list):
                    context.warn(f"{tex_where}: cube map textures are not read; the colour is "
                                 "used")
                    material.missing_texture = str(texture_id)
                else:
                    texture, label = context.texture(url, "", where)
                    material.base_color_texture = texture
                    if texture is None:
                        material.missing_texture = label
        return context.add_material(material, uv_matrix, side == "back")

    def double_sided(self, ref: MaterialRef) -> MaterialRef:
        """``ref``'s material drawn from both sides (an object's ``doubleSided``)."""
        material = self.context.materials[ref.index]
        if material.double_sided:
            return ref
        if ref.index not in self._double:
            copy = Material(**{**material.__dict__, "double_sided": True})
            self._double[ref.index] = self.context.add_material(copy, ref.uv_matrix,
                                                                ref.back_side)
        return self._double[ref.index]

    # --- objects ------------------------------------------------------------------------------
