"""Baked bounce light on the GPU: a `archwalk.gi.probes.ProbeGrid` as textures for the lighting
pass (inc_gi.glsl evaluates `archwalk.gi.probes.sample` from them, per pixel).

Three float32 textures, probe ``p`` at row ``p // PROBES_PER_ROW``, column ``p % PROBES_PER_ROW``
of a block layout (so thousands of probes stay far inside GL's texture size limit):

* ``probes`` (RGBA32F, one texel per probe): relocated position (scene frame, metres) and 1 / 0
  for active / switched off;
* ``sh`` (RGBA32F, 9 texels per probe): the cosine-convolved L2 SH coefficients, RGB in E / pi
  units (`archwalk.gi.lights`);
* ``moments`` (RG32F, an M x M tile per probe): mean and mean-square hit distance (m, m^2) over
  the probe's octahedral map, texel (u, v) of the tile = ``moments[p, v, u]``.

And the visibility field (`archwalk.gi.visfield`; a grid without one uploads one cell without a
brick, "all seen"):

* ``vis_cells`` (R32I, the same block layout, one texel per grid cell): the cell's brick, -1
  for none;
* ``vis_lo`` / ``vis_hi`` (RGBA8 3D textures, the brick atlas): brick b's node (kx, ky, kz) at
  texel ``brick_origin(b) + (kx, ky, kz)``, ``brick_origin(b) = NODES * (b % bx, b // bx % by,
  b // (bx * by))`` for the atlas's ``(bx, by)`` bricks per row and layer; vis_lo holds the
  visibility of cage corners 0-3, vis_hi of 4-7, as unorm8 (the field's own bytes).

The shader reads them with texelFetch and does `sample`'s clamped bilinear moment lookup and
the field's trilinear node blend itself,
so it needs no border texels and its answer is the numpy one up to float32 rounding.  Outside
the grid box it hands over to the hemisphere ambient from the lighting pass's own
``u_ambient_sky`` / ``u_ambient_ground`` (the grid's ``ambient_sky`` / ``ambient_ground`` are the
same colours for the same sun, so they are not uploaded).  Only attributes of the grid are used:
the renderer does not import ``archwalk.gi``.
"""

from __future__ import annotations

import numpy as np

PROBES_PER_ROW = 128      # keep equal to GI_PROBES_PER_ROW in inc_gi.glsl
SH_COUNT = 9
ATLAS_BRICKS = 32         # at most this many bricks per atlas row and per layer


def _rows(count: int) -> int:
    return max(1, -(-count // PROBES_PER_ROW))


def probe_texels(grid) -> np.ndarray:
    """(rows, PROBES_PER_ROW, 4) float32: position xyz + active flag per probe."""
    count = grid.positions.shape[0]
    out = np.zeros((_rows(count) * PROBES_PER_ROW, 4), np.float32)
    out[:count, :3] = grid.positions
    out[:count, 3] = np.asarray(grid.active, bool)
    return out.reshape(-1, PROBES_PER_ROW, 4)


def sh_texels(grid) -> np.ndarray:
    """(rows, PROBES_PER_ROW * 9, 4) float32: the 9 RGB coefficients of each probe side by side."""
    count = grid.sh.shape[0]
    out = np.zeros((_rows(count) * PROBES_PER_ROW, SH_COUNT, 4), np.float32)
    out[:count, :, :3] = grid.sh
    return out.reshape(-1, PROBES_PER_ROW * SH_COUNT, 4)


def moment_texels(grid) -> np.ndarray:
    """(rows * M, PROBES_PER_ROW * M, 2) float32: each probe's M x M moment tile."""
    count, m = grid.moments.shape[0], grid.moments.shape[1]
    out = np.zeros((_rows(count) * PROBES_PER_ROW, m, m, 2), np.float32)
    out[:count] = grid.moments
    tiles = out.reshape(-1, PROBES_PER_ROW, m, m, 2)             # (row, col, v, u, 2)
    return np.ascontiguousarray(tiles.transpose(0, 2, 1, 3, 4)).reshape(-1, PROBES_PER_ROW * m, 2)


def visibility_cell_texels(grid) -> np.ndarray:
    """(rows, PROBES_PER_ROW) int32: each grid cell's brick, -1 for none (also for every cell
    of a grid without a field)."""
    cells = getattr(grid, "vis_cells", None)
    if cells is None or getattr(grid, "vis_bricks", None) is None:
        cells = np.full(1, -1, np.int32)
    out = np.full(_rows(cells.shape[0]) * PROBES_PER_ROW, -1, np.int32)
    out[:cells.shape[0]] = cells
    return out.reshape(-1, PROBES_PER_ROW)


def visibility_atlas(grid) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """(vis_lo, vis_hi) (depth, height, width, 4) uint8 brick atlases and their (bricks per
    row, bricks per layer in y): the module's layout."""
    bricks = getattr(grid, "vis_bricks", None)
    if bricks is None or getattr(grid, "vis_cells", None) is None or bricks.shape[0] == 0:
        bricks = np.full((1, 2, 2, 2, 8), 255, np.uint8)
    count, nodes = bricks.shape[0], bricks.shape[1]
    bx = min(count, ATLAS_BRICKS)
    by = min(-(-count // bx), ATLAS_BRICKS)
    bz = -(-count // (bx * by))
    padded = np.zeros((bx * by * bz,) + bricks.shape[1:], np.uint8)
    padded[:count] = bricks
    # (bz, by, bx, kz, ky, kx, 8) -> (bz, kz, by, ky, bx, kx, 8)
    atlas = padded.reshape(bz, by, bx, nodes, nodes, nodes, 8).transpose(0, 3, 1, 4, 2, 5, 6)
    atlas = np.ascontiguousarray(atlas).reshape(bz * nodes, by * nodes, bx * nodes, 8)
    return (np.ascontiguousarray(atlas[..., :4]), np.ascontiguousarray(atlas[..., 4:]),
            (bx, by))


class GpuIrradiance:
    """The textures and uniforms of one baked grid; `release` frees the textures."""

    def __init__(self, ctx, grid):
        self.probe_count = int(grid.positions.shape[0])
        self.textures = {
            "u_gi_probes": self._texture(ctx, probe_texels(grid)),
            "u_gi_sh": self._texture(ctx, sh_texels(grid)),
            "u_gi_moments": self._texture(ctx, moment_texels(grid)),
            "u_gi_vis_cells": self._texture(ctx, visibility_cell_texels(grid)[..., None], "i4"),
        }
        vis_lo, vis_hi, atlas_bricks = visibility_atlas(grid)
        for name, texels in (("u_gi_vis_lo", vis_lo), ("u_gi_vis_hi", vis_hi)):
            d, h, w, _ = texels.shape
            tex = ctx.texture3d((w, h, d), 4, texels.tobytes(), dtype="f1")
            tex.filter = (ctx.NEAREST, ctx.NEAREST)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            self.textures[name] = tex
        # the field's GPU memory: the cells' R32I texels and the two RGBA8 atlases
        self.visibility_bytes = int(visibility_cell_texels(grid).nbytes + vis_lo.nbytes
                                    + vis_hi.nbytes)
        counts = np.asarray(grid.counts, np.int64)
        self.uniforms = {
            "u_gi_origin": tuple(float(c) for c in grid.origin_m),
            "u_gi_counts": tuple(int(c) for c in counts),
            "u_gi_spacing": float(grid.spacing_m),
            "u_gi_bias": float(grid.normal_bias_m),
            "u_gi_moment_res": int(grid.moments.shape[1]),
            "u_gi_vis_atlas": atlas_bricks,
        }

    @staticmethod
    def _texture(ctx, texels: np.ndarray, dtype: str = "f4"):
        h, w, components = texels.shape
        tex = ctx.texture((w, h), components, np.ascontiguousarray(texels).tobytes(), dtype=dtype)
        tex.filter = (ctx.NEAREST, ctx.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        return tex

    def release(self) -> None:
        for tex in self.textures.values():
            tex.release()
        self.textures = {}
