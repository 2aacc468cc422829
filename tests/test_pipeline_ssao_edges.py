"""SSAO at a silhouette: neither side of a depth edge takes the other side's occlusion.

A thin slab floats 0.8 m (1.6 SSAO radii), 0.6 m or 0.55 m (1.1 radii) in front of a wall,
seen head-on.  Analytically nothing lies within the radius of any point of either surface across
the gap, so the ray-traced AO is exactly 1 on both, next to the silhouette included.  An
occluder 0.3 m deep darkens one side right at the silhouette: a box on the slab's face (near
side) in one scene, a box on the wall (far side) in the other.  The other side must stay at 1
beyond ``BAND_PX`` of the silhouette, at full and half AO resolution, blur on (the defaults).
Before the range check took the 3D distance (ssao.frag.glsl), the wall next to the slab 0.8 m
in front took AO down to 0.80; before the check on the occluder's own plane, the wall next to
the slab 0.6 m in front took it down to 0.69 and 0.55 m in front to 0.58 (the slab's face is
within the range check's 1.5 radii of the wall, and every sample behind it counted).
"""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 160, 120
GREY = [Material("grey", (0.7, 0.7, 0.7, 1.0))]
WALL_Z_M = -6.0                      # the SSAO radius is 0.5 m
GAPS_M = (0.8, 0.6, 0.55)            # the slab's face in front of the wall
SLAB_EDGE_X_M = -0.2                 # the slab covers x < -0.2: its right edge is the silhouette
BAND_PX = 0                          # pixels next to the silhouette let off: none
TOLERANCE = 0.02                     # 8-bit AO; the expected value is exactly 1
WALL, SLAB = 1, 2                    # object ids (order in scene_of; the occluder is 3)


def slab_scene(fin: str, gap_m: float):
    """The slab's face ``gap_m`` in front of the wall.  ``fin`` "near": a box 0.4 m wide on the
    slab's face, its right side 0.25 m inside the slab's edge, reaching 0.3 m towards the
    camera (a fin alone is under a pixel wide seen this nearly edge-on).  "far": a box 0.4 m
    wide and 0.3 m deep on the wall, its left side 0.22-0.23 m right of where the silhouette's
    line of sight meets the wall: the wall between them is darkened, and every part of the box
    is behind the slab's face (outside its hemisphere)."""
    slab_z = WALL_Z_M + gap_m
    wall = quad((0, 1.5, WALL_Z_M), (20, 0, 0), (0, 10, 0), 0, uv=False)
    slab = quad((SLAB_EDGE_X_M - 2.0, 1.5, slab_z), (2.0, 0, 0), (0, 1.0, 0), 0, uv=False)
    if fin == "near":     # its side faces +x, the side the camera (x = 0) sees
        x_m = SLAB_EDGE_X_M - 0.45
        parts = [quad((SLAB_EDGE_X_M - 0.25, 1.5, slab_z + 0.15), (0, 0, -0.15), (0, 1.0, 0), 0,
                      uv=False),
                 quad((x_m, 1.5, slab_z + 0.3), (0.2, 0, 0), (0, 1.0, 0), 0, uv=False),
                 quad((x_m, 2.5, slab_z + 0.15), (0.2, 0, 0), (0, 0, -0.15), 0, uv=False),
                 quad((x_m, 0.5, slab_z + 0.15), (0.2, 0, 0), (0, 0, 0.15), 0, uv=False)]
    else:
        front_z = WALL_Z_M + 0.3
        parts = [quad((0.2, 1.5, front_z), (0.2, 0, 0), (0, 1.0, 0), 0, uv=False),
                 quad((0.0, 1.5, WALL_Z_M + 0.15), (0, 0, -0.15), (0, 1.0, 0), 0, uv=False,
                      flip=True),
                 quad((0.2, 2.5, WALL_Z_M + 0.15), (0.2, 0, 0), (0, 0, -0.15), 0, uv=False),
                 quad((0.2, 0.5, WALL_Z_M + 0.15), (0.2, 0, 0), (0, 0, 0.15), 0, uv=False)]
    return scene_of([("wall", [wall]), ("slab", [slab]), ("fin", parts)], GREY)


def render(ctx, scene, half_res: bool):
    r = Renderer(ctx, RenderOptions(ssao_half_res=half_res))
    try:
        r.set_scene(scene)
        r.render(Camera(position_m=[0.0, 1.5, 0.0]), (W, H), output="ao", extra_outputs=("id",))
        return r.read_aov("ao"), r.read_aov("id")
    finally:
        r.release()


def columns_from_silhouette(ids: np.ndarray) -> np.ndarray:
    """(H, W) signed pixel columns from the silhouette on each row that crosses the slab's
    right edge: 0 = the first wall pixel right of it, -1 = the slab's last; NaN elsewhere."""
    out = np.full(ids.shape, np.nan)
    for y in range(ids.shape[0]):
        slab_cols = np.flatnonzero(ids[y] == SLAB)
        if slab_cols.size:
            out[y] = np.arange(ids.shape[1]) - (int(slab_cols.max()) + 1)
    return out


@pytest.mark.parametrize("half_res", [False, True])
@pytest.mark.parametrize("fin", ["near", "far"])
@pytest.mark.parametrize("gap_m", GAPS_M)
def test_ao_does_not_cross_a_silhouette(ctx, gap_m, fin, half_res):
    ao, ids = render(ctx, slab_scene(fin, gap_m), half_res)
    side = columns_from_silhouette(ids)
    rows = np.zeros(ids.shape, bool)
    rows[46:74] = True          # the slab spans rows 40..79: away from its top and bottom
    # the fin darkens its own side right at the silhouette (else there is nothing to take)
    dark_side = (ids == SLAB) & (side >= -6) if fin == "near" else (ids == WALL) & (side < 6)
    assert float(ao[dark_side & rows].min()) < 0.9, "the fin should darken its side"
    # ... and the other side, where the analytic AO is 1, takes none of it
    if fin == "near":
        other = (ids == WALL) & (side >= BAND_PX) & (side < 24)
    else:
        other = (ids == SLAB) & (side < -BAND_PX) & (side >= -24)
    mask = other & rows
    assert mask.sum() > 100
    imgcheck.assert_close(ao, 1.0, TOLERANCE,
                          f"ssao_silhouette_{fin}_fin_gap{gap_m}_half{half_res}", mask=mask)
