"""What light sees of a `Scene`: the triangles that scatter it, their albedo, their winding.

Glass follows the shadow map (archwalk/render/passes/shadow_map.py): BLEND materials cast no
shadow there, so they are left out here too and sun and sky pass through them unchanged; MASK
materials whose base alpha is below their cutoff are left out likewise (their texture-cut holes
are not: the shadow map tests those per texel, this treats such a surface as solid).
Albedo is the material's linear ``base_color`` times the mean linear colour of its base-colour
texture (a diffuse surface's bounce depends on its average reflectance, not on the pattern).
"""

from __future__ import annotations

import numpy as np

from archwalk.scene import AlphaMode, Scene, point_bounds


def _srgb_decode(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def material_albedo(material) -> np.ndarray:
    """(3,) linear diffuse albedo of a `Material`, clipped to [0, 1]."""
    albedo = np.asarray(material.base_color[:3], np.float64)
    tex = material.base_color_texture
    if tex is not None and tex.rgba is not None and np.size(tex.rgba):
        rgb = np.asarray(tex.rgba)[..., :3].reshape(-1, 3)
        scale = 255.0 if rgb.dtype == np.uint8 else 1.0
        step = max(1, rgb.shape[0] // 65536)  # a strided subset is as good a mean
        albedo = albedo * _srgb_decode(rgb[::step].astype(np.float64) / scale).mean(axis=0)
    return np.clip(albedo, 0.0, 1.0)


def _scatters(material) -> bool:
    if material.alpha_mode == AlphaMode.BLEND:
        return False
    if material.alpha_mode == AlphaMode.MASK and material.base_color[3] < material.alpha_cutoff:
        return False
    return True


def scattering_triangles(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """((K, 3, 3) triangles, scene frame, metres; (K, 3) linear albedo) of the triangles of
    ``scene`` that scatter light (glass left out, as the module says)."""
    tris, _, mat_ids = scene.triangle_soup()
    table = np.array([material_albedo(m) for m in scene.materials] or [[0.8] * 3])
    keep_mat = np.array([_scatters(m) for m in scene.materials] or [True])
    keep = keep_mat[mat_ids] if len(mat_ids) else np.zeros(0, bool)
    return tris[keep], table[mat_ids[keep]]


def scattering_triangle_count(scene: Scene) -> int:
    """How many triangles `scattering_triangles` gives for ``scene``, counted from its
    primitives without building them (the viewer asks before it decides to bake)."""
    keep_mat = [_scatters(m) for m in scene.materials] or [True]
    return sum(p.triangle_count for _, p in scene.primitives() if keep_mat[p.material])


class LightScene:
    """The scattering triangles of a scene with a ray caster over them.

    caster:        `RayCaster` over the kept triangles (scene frame, metres).
    albedo:        (K, 3) linear albedo per kept triangle (indexed by the caster's triangle).
    face_normals:  (K, 3) unit normals from the triangles' winding (counter-clockwise front),
                   used to tell a probe inside a solid from one in a room.
    """

    def __init__(self, triangles: np.ndarray, albedo: np.ndarray):
        self.triangles = np.ascontiguousarray(triangles, np.float64).reshape(-1, 3, 3)
        self.albedo = np.ascontiguousarray(albedo, np.float64).reshape(-1, 3)
        # imported here: the viewer counts scattering triangles on its main thread before the
        # window opens (`scattering_triangle_count`), where numba's import would cost 0.3 s
        from archwalk.walk.raycast import RayCaster

        self.caster = RayCaster(self.triangles)
        n = np.cross(self.triangles[:, 1] - self.triangles[:, 0],
                     self.triangles[:, 2] - self.triangles[:, 0])
        self.face_normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)

    @classmethod
    def from_scene(cls, scene: Scene) -> "LightScene":
        return cls(*scattering_triangles(scene))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) corners of the kept triangles, scene frame, metres."""
        if self.triangles.shape[0] == 0:
            return np.zeros(3), np.zeros(3)
        return point_bounds(self.triangles.reshape(-1, 3))
