"""glTF materials and base-colour textures -> `archwalk.scene.Material`.

Only what archwalk renders is read: base colour (factor, linear RGBA, and texture), alpha mode
and cutoff, double-sidedness, roughness and metallic factors; KHR_materials_transmission makes
glass (blended, see `TRANSMISSION_ALPHA_LOSS`), tinted by KHR_materials_volume's attenuation;
KHR_texture_transform on the base colour texture becomes a uv matrix that the mesh reader
bakes into the uvs.  Emission (KHR_materials_emissive_strength) is not read: `Material` has no
emissive colour.  Textures that cannot be read
(missing file, remote URL, refused path, undecodable image) become warnings naming the image and
the reason; the material keeps its base colour and records ``missing_texture``.
"""

from __future__ import annotations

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
            if not isinstance(tex_info, dict):
                raise doc.error(f"{where}: base colour texture info must be a JSON object")
            texcoord = doc.opt_int(tex_info, "texCoord", where, 0)
            tex_ext = doc.opt_dict(tex_info, "extensions", where)
            transform = tex_ext.get("KHR_texture_transform")
            if isinstance(transform, dict):
                uv_transform = self._uv_transform(transform, where)
                texcoord = doc.opt_int(transform, "texCoord", where, texcoord)
            tex_index = doc.req_int(tex_info, "index", where)
            texture, image_name = self._texture(tex_index, where)
            if texture is None:
                material.missing_texture = image_name
            material.base_color_texture = texture
        return material, texcoord, uv_transform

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
