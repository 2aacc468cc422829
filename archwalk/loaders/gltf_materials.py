"""glTF materials and base-colour textures -> `archwalk.scene.Material`.

Only what archwalk renders is read: base colour (factor, linear RGBA, and texture), alpha mode
and cutoff, double-sidedness, roughness and metallic factors; KHR_materials_transmission makes
glass (blended, see `TRANSMISSION_ALPHA_LOSS`), tinted by KHR_materials_volume's attenuation;
KHR_texture_transform on the base colour texture becomes a uv matrix that the mesh reader
bakes into the uvs.  Emission: ``emissiveFactor`` times KHR_materials_emissive_strength's
``emissiveStrength`` becomes ``Material.emissive_rgb`` (glTF's emission is linear radiance,
taken in the renderer's HDR unit as it is), ``emissiveTexture`` its texture; a primitive has
one set of uvs, so an emissive texture that needs other uvs (texCoord, KHR_texture_transform)
than the base colour texture is dropped with a warning.  A malformed emissive value is a
warning and no emission (strength: 1), never a refused file.  Textures that cannot be read
(missing file, remote URL, refused path, undecodable image) become warnings naming the image and
the reason; the material keeps its base colour and records ``missing_texture``.
"""

from __future__ import annotations

import json
import math

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf_container import GltfDocument
from archwalk.loaders.gltf_uri import UriError, describe, read_uri
from archwalk.loaders.images import TextureError, decode_texture
from archwalk.scene import AlphaMode, Material, Texture

# How much of a transmissive (KHR_materials_transmission) surface's alpha to keep: archwalk has
# no refraction, so glass exported as "transmission" is shown as blended instead of opaque.
TRANSMISSION_ALPHA_LOSS = 0.8


class MaterialReader:
    def __init__(self, doc: GltfDocument):
        self.doc = doc
        self._images: dict[int, tuple[Texture | None, str]] = {}
        self.texcoord_sets: list[int] = []  # per material: TEXCOORD_n of its base colour texture
        # per material: KHR_texture_transform of its base colour texture as a 3x3 uv matrix
        self.uv_transforms: list[np.ndarray | None] = []

    def read_all(self) -> list[Material]:
        materials = []
        for i, _ in enumerate(self.doc.array("materials")):
            material, texcoord, uv_transform = self._material(i)
            materials.append(material)
            self.texcoord_sets.append(texcoord)
            self.uv_transforms.append(uv_transform)
        return materials

    def _material(self, index: int) -> tuple[Material, int, np.ndarray | None]:
        doc = self.doc
        mat = doc.item("materials", index, "materials")
        where = f"material {index}"
        name = mat.get("name")
        if not isinstance(name, str) or not name:
            name = f"material_{index}"
        ext = doc.opt_dict(mat, "extensions", where)
        pbr = doc.opt_dict(mat, "pbrMetallicRoughness", where)
        spec_gloss = ext.get("KHR_materials_pbrSpecularGlossiness")
        if "pbrMetallicRoughness" not in mat and isinstance(spec_gloss, dict):
            # The older workflow (still written by some 3ds Max / SketchUp exporters).
            color = doc.opt_numbers(spec_gloss, "diffuseFactor", where, [1, 1, 1, 1], 4)
            tex_info = spec_gloss.get("diffuseTexture")
            roughness = 1.0 - doc.opt_num(spec_gloss, "glossinessFactor", where, 1.0)
            metallic = 0.0
        else:
            color = doc.opt_numbers(pbr, "baseColorFactor", where, [1, 1, 1, 1], 4)
            tex_info = pbr.get("baseColorTexture")
            # glTF's defaults are 1.0 for both (a rough metal) when the factors are absent.
            roughness = doc.opt_num(pbr, "roughnessFactor", where, 1.0)
            metallic = doc.opt_num(pbr, "metallicFactor", where, 1.0)
        alpha_text = mat.get("alphaMode", "OPAQUE")
        try:
            alpha_mode = AlphaMode(alpha_text)
        except (ValueError, TypeError):
            raise doc.error(f"{where}: alphaMode must be OPAQUE, MASK or BLEND, not "
                            f"{alpha_text!r}") from None
        double_sided = mat.get("doubleSided", False)
        if not isinstance(double_sided, bool):
            raise doc.error(f"{where}: 'doubleSided' must be true or false")
        transmission = ext.get("KHR_materials_transmission")
        if isinstance(transmission, dict):
            factor = doc.opt_num(transmission, "transmissionFactor", where, 0.0)
            if factor > 0:
                alpha_mode = AlphaMode.BLEND
                color[3] *= 1.0 - TRANSMISSION_ALPHA_LOSS * min(1.0, factor)
                volume = ext.get("KHR_materials_volume")
                if isinstance(volume, dict):
                    color[:3] = self._volume_tint(volume, color[:3], where)
        material = Material(
            name=name,
            base_color=tuple(min(1.0, max(0.0, c)) for c in color),
            alpha_mode=alpha_mode,
            alpha_cutoff=doc.opt_num(mat, "alphaCutoff", where, 0.5),
            double_sided=double_sided,
            roughness=min(1.0, max(0.0, roughness)),
            metallic=min(1.0, max(0.0, metallic)),
        )
        texcoord, uv_transform = 0, None
        if tex_info is not None:
            texcoord, uv_transform, tex_index = self._texture_ref(tex_info, where,
                                                                  "base colour")
            texture, image_name = self._texture(tex_index, where)
            if texture is None:
                material.missing_texture = image_name
            material.base_color_texture = texture
        material.emissive_rgb = self._emission(mat, ext, where)
        emissive_info = mat.get("emissiveTexture")
        if emissive_info is not None and material.emissive:
            texcoord, uv_transform = self._emissive_texture(material, emissive_info, tex_info,
                                                            texcoord, uv_transform, where)
        return material, texcoord, uv_transform

    def _emissive_texture(self, material: Material, info, base_info, texcoord: int,
                          uv_transform: np.ndarray | None, where: str):
        """Set ``material.emissive_texture`` from textureInfo ``info``; returns the uv set and
        transform the primitive's uvs are baked with (the emissive texture's when there is no
        base colour texture).  Emission only decorates: a malformed reference or one that needs
        other uvs than the base colour texture is a warning and no emissive texture."""
        doc = self.doc
        try:
            emissive_texcoord, emissive_transform, index = self._texture_ref(info, where,
                                                                             "emissive")
            if base_info is None:
                texcoord, uv_transform = emissive_texcoord, emissive_transform
            if emissive_texcoord != texcoord or not _same_transform(emissive_transform,
                                                                    uv_transform):
                doc.warn(f"{where}: its emissive texture uses other uvs than its base colour "
                         "texture (texCoord or KHR_texture_transform); it glows in its "
                         "emissive colour without the texture")
            else:
                material.emissive_texture = self._texture(index, where)[0]
        except InputError as exc:
            doc.warn(f"{exc.message}; it glows in its emissive colour without the texture")
        return texcoord, uv_transform

    def _texture_ref(self, tex_info, where: str, what: str) -> tuple[int, np.ndarray | None, int]:
        """(TEXCOORD set, KHR_texture_transform uv matrix or None, texture index) of a
        textureInfo; ``what`` names it in messages ("base colour", "emissive")."""
        doc = self.doc
        if not isinstance(tex_info, dict):
            raise doc.error(f"{where}: {what} texture info must be a JSON object")
        texcoord = doc.opt_int(tex_info, "texCoord", where, 0)
        uv_transform = None
        tex_ext = doc.opt_dict(tex_info, "extensions", where)
        transform = tex_ext.get("KHR_texture_transform")
        if isinstance(transform, dict):
            uv_transform = self._uv_transform(transform, where)
            texcoord = doc.opt_int(transform, "texCoord", where, texcoord)
        return texcoord, uv_transform, doc.req_int(tex_info, "index", where)

    def _emission(self, mat: dict, ext: dict, where: str) -> tuple[float, float, float]:
        """``emissiveFactor`` (linear RGB, default black) times KHR_materials_emissive_strength's
        ``emissiveStrength`` (default 1).  Emission only decorates, so a malformed value is one
        warning and the default rather than a refused file."""
        doc = self.doc
        factor = mat.get("emissiveFactor", [0.0, 0.0, 0.0])
        if not (isinstance(factor, list) and len(factor) == 3
                and all(_finite_non_negative(v) for v in factor)):
            doc.warn(f"{where}: 'emissiveFactor' must be an array of 3 numbers >= 0, not "
                     f"{describe(json.dumps(factor))}; the material gives off no light")
            return (0.0, 0.0, 0.0)
        strength = 1.0
        strength_ext = ext.get("KHR_materials_emissive_strength")
        if isinstance(strength_ext, dict) and "emissiveStrength" in strength_ext:
            value = strength_ext["emissiveStrength"]
            if _finite_non_negative(value):
                strength = float(value)
            else:
                doc.warn(f"{where}: 'emissiveStrength' must be a finite number >= 0, not "
                         f"{describe(json.dumps(value))}; 1 is used")
        return tuple(float(v) * strength for v in factor)

    def _volume_tint(self, volume: dict, rgb: list[float], where: str) -> list[float]:
        """Base colour seen through a KHR_materials_volume glass: Beer-Lambert transmittance
        ``attenuationColor ** (thicknessFactor / attenuationDistance)`` (its spec; metres,
        channel-wise).  Thickness 0 (thin-walled) or an infinite distance leaves it unchanged;
        KHR_materials_ior has no effect here (no refraction)."""
        doc = self.doc
        thickness_m = doc.opt_num(volume, "thicknessFactor", where, 0.0)
        distance_m = doc.opt_num(volume, "attenuationDistance", where, math.inf)
        tint = doc.opt_numbers(volume, "attenuationColor", where, [1, 1, 1], 3)
        if not (thickness_m > 0 and 0 < distance_m < math.inf):
            return rgb
        exponent = thickness_m / distance_m
        return [c * max(0.0, t) ** exponent for c, t in zip(rgb, tint)]

    def _uv_transform(self, ext: dict, where: str) -> np.ndarray:
        """KHR_texture_transform as the 3x3 matrix translation * rotation * scale (its spec)."""
        doc = self.doc
        ox, oy = doc.opt_numbers(ext, "offset", where, [0, 0], 2)
        sx, sy = doc.opt_numbers(ext, "scale", where, [1, 1], 2)
        r = doc.opt_num(ext, "rotation", where, 0.0)
        c, s = math.cos(r), math.sin(r)
        return np.array([[c * sx, s * sy, ox], [-s * sx, c * sy, oy], [0.0, 0.0, 1.0]])

    def _texture(self, index: int, referrer: str) -> tuple[Texture | None, str]:
        doc = self.doc
        tex = doc.item("textures", index, referrer)
        where = f"texture {index}"
        ext = doc.opt_dict(tex, "extensions", where)
        webp = ext.get("EXT_texture_webp")
        if isinstance(webp, dict) and "source" in webp:
            source = doc.req_int(webp, "source", where)
        elif "source" in tex:
            source = doc.req_int(tex, "source", where)
        else:
            label = f"texture {index}"
            why = ("is stored only as KTX2/Basis (KHR_texture_basisu), which is not read"
                   if "KHR_texture_basisu" in ext else "has no image source")
            doc.warn(f"{label} {why}; materials using it show their base colour")
            return None, label
        return self._image(source, where)

    def _image(self, index: int, referrer: str) -> tuple[Texture | None, str]:
        if index in self._images:
            return self._images[index]
        doc = self.doc
        img = doc.item("images", index, referrer)
        where = f"image {index}"
        uri = img.get("uri")
        label = img.get("name") if isinstance(img.get("name"), str) and img.get("name") else where
        path = None
        try:
            if uri is not None:
                label = describe(str(uri)) if not str(uri).lower().startswith("data:") else label
                data, path = read_uri(uri, doc.base_dir)
            elif "bufferView" in img:
                view_index = doc.req_int(img, "bufferView", where)
                data = bytes(doc.buffer_view(view_index, where)[0])
            else:
                raise UriError("has neither a uri nor a bufferView")
            if path is not None:
                doc.dependencies.append(path)
            texture = decode_texture(data, label, source_path=path)
        except (UriError, TextureError, InputError) as exc:
            reason = exc.message if isinstance(exc, InputError) else str(exc)
            doc.warn(f"texture '{label}' ({where}): {reason}; materials using it show their "
                     "base colour")
            texture = None
        result = (texture, label)
        self._images[index] = result
        return result


def _same_transform(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Whether two KHR_texture_transform matrices (None = identity) map uvs alike."""
    identity = np.eye(3)
    return bool(np.allclose(identity if a is None else a, identity if b is None else b,
                            rtol=0.0, atol=1e-9))


def _finite_non_negative(value) -> bool:
    """A JSON number (not a boolean) that is finite and >= 0."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value >= 0)
