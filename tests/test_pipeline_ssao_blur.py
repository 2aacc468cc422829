"""SSAO blur and upsampling keep depth edges; switching SSAO or its blur off.

The door-frame test renders a jamb 3 m in front of a far wall twice: with and without a side
wall behind it whose crease darkens the far wall right next to the jamb's silhouette.  The
jamb's own raw AO is the same in both (the crease is metres behind it), so any change of its
blurred AO near the silhouette is AO bleeding across the depth edge.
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



def render_ao(ctx, scene, camera, output="ao", **opts):
    """(ao, ao_raw, id, stats) of one frame; AO (H, W) float32, 1 = unoccluded."""
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        stats = r.render(camera, (W, H), output=output, extra_outputs=("id",), profile=True)
        return r.read_aov("ao"), r.read_aov("ao_raw"), r.read_aov("id"), stats
    finally:
        r.release()


def door_frame(with_floor: bool):
    # the jamb's face at z=-3 covers the view's left up to x=-0.2; the far wall at z=-6 runs
    # down to y=-10.  The floor (second scene) meets the far wall in a crease at y=0 that crosses
    # the jamb's silhouette; at the jamb it is 0.75 m below the rows compared (> the radius).
    jamb = quad((-2.2, 2.5, -3.0), (2.0, 0, 0), (0, 2.5, 0), 0, uv=False)
    wall = quad((0, 0, -6.0), (20, 0, 0), (0, 10, 0), 0, uv=False)
    objects = [("jamb", [jamb]), ("wall", [wall])]
    if with_floor:
        objects.append(("floor", [quad((0, 0, -3.0), (20, 0, 0), (0, 0, -3.0), 0, uv=False)]))
    return scene_of(objects, GREY)


@pytest.mark.parametrize("half_res", [False, True])
def test_blur_does_not_mix_ao_across_a_door_frame_edge(ctx, half_res):
    cam = Camera(position_m=[0.0, 1.5, 0.0])
    # intensity 3: the crease 6 m away is only a few pixels wide; make it clearly dark
    plain = render_ao(ctx, door_frame(False), cam, ssao_half_res=half_res, ssao_intensity=3.0)
    crease = render_ao(ctx, door_frame(True), cam, ssao_half_res=half_res, ssao_intensity=3.0)
    ids = crease[2]
    jamb_cols = np.flatnonzero(np.all(ids[20:100] == 1, axis=0))
    edge = int(jamb_cols.max()) + 1                    # first column right of the silhouette
    # rows where the far wall next to the silhouette is darkened by the floor crease
    wall_side = crease[0][:, edge:edge + 2].mean(axis=1)
    dark_rows = np.flatnonzero((wall_side < 0.85) & np.all(ids[:, edge:edge + 2] == 2, axis=1))
    assert dark_rows.size >= 2, "the crease should darken the far wall next to the silhouette"
    rows = slice(int(dark_rows.min()) - 2, int(dark_rows.max()) + 3)
    assert np.all(ids[rows, :edge] == 1) and np.all(plain[2][rows, :edge] == 1)
    # ... and the jamb next to the silhouette sees none of it
    jamb_plain = plain[0][rows, edge - 4:edge]
    jamb_crease = crease[0][rows, edge - 4:edge]
    assert jamb_plain.min() > 0.97
    imgcheck.assert_close(jamb_crease, jamb_plain, 0.01, f"ssao_blur_edge_{half_res}")


def test_blur_smooths_the_noise_pattern(ctx):
    # a crease seen head-on: the raw AO alternates with the 4x4 rotation tile, the blur evens it
    scene = scene_of([("room", [quad((0, 0, 0), (6, 0, 0), (0, 0, -6), 0, uv=False),
                                quad((0, 1.5, -3), (6, 0, 0), (0, 1.5, 0), 0, uv=False)])], GREY)
    cam = Camera.look_at([0.0, 1.2, 0.0], [0.0, 0.3, -3.0])
    ao, raw, ids, _ = render_ao(ctx, scene, cam, ssao_samples=8, ssao_half_res=False)
    band = np.flatnonzero((raw[:, 40:120] < 0.97).mean(axis=1) > 0.3)
    assert band.size >= 2
    row = int(band[len(band) // 2])
    raw_var = float(np.std(raw[row, 40:120]))
    ao_var = float(np.std(ao[row, 40:120]))
    assert ao_var < 0.5 * raw_var, (ao_var, raw_var)
    # the average darkness around the crease is kept (a blur, not a brightening)
    region = (slice(int(band.min()) - 4, int(band.max()) + 5), slice(40, 120))
    assert abs(float(ao[region].mean()) - float(raw[region].mean())) < 0.03


def test_disabled_ssao_skips_both_passes_and_ao_is_one(ctx):
    cam = Camera(position_m=[0.0, 1.5, 0.0])
    ao, raw, _, stats = render_ao(ctx, door_frame(True), cam, output="beauty", ssao=False)
    assert stats.passes_skipped.get("ssao") == "disabled", stats.passes_skipped
    assert stats.passes_skipped.get("ssao_blur") == "disabled", stats.passes_skipped
    assert "ssao" not in stats.passes_run and "ssao_blur" not in stats.passes_run
    assert "ssao" not in stats.pass_ms
    assert ao.shape == (H, W) and np.all(ao == 1.0) and np.all(raw == 1.0)
    on = render_ao(ctx, door_frame(True), cam, output="beauty")[3]
    order = [on.passes_run.index(n) for n in ("gbuffer", "ssao", "ssao_blur", "lighting")]
    assert order == sorted(order), on.passes_run
    assert on.pass_ms["ssao"] >= 0.0 and on.pass_ms["ssao_blur"] >= 0.0


def test_ssao_darkens_the_beauty_image_only_in_creases(ctx):
    cam = Camera(position_m=[0.0, 1.5, 0.0])
    scene = door_frame(True)

    def beauty(**opts):
        r = Renderer(ctx, RenderOptions(**opts))
        try:
            r.set_scene(scene)
            r.render(cam, (W, H))
            return r.read_aov("beauty").astype(int), r.read_aov("ao")
        finally:
            r.release()

    on, ao = beauty(ssao_intensity=3.0)
    off, _ = beauty(ssao=False)
    dark = ao < 0.8
    lit = ao > 0.999
    assert dark.sum() > 10 and lit.sum() > 1000
    assert np.all(on[lit] == off[lit])                       # AO 1 changes nothing
    assert on[dark].sum() < off[dark].sum() - 5 * dark.sum()    # AO < 1 darkens


def test_blur_off_gives_the_raw_ao_and_skips_the_blur_pass(ctx):
    cam = Camera(position_m=[0.0, 1.5, 0.0])
    ao, raw, _, stats = render_ao(ctx, door_frame(True), cam, ssao_blur=False, ssao_half_res=False)
    assert stats.passes_skipped.get("ssao_blur") == "disabled", stats.passes_skipped
    assert "ssao" in stats.passes_run
    # the same value stored twice: 8 bits (0.5 / 255 from rounding) and float16 (one ulp, 2^-11
    # below 1; llvmpipe's two conversions differ by up to 0.61 / 255)
    np.testing.assert_allclose(ao, raw, atol=0.5 / 255 + 2.0 ** -11)
    assert raw.min() < 0.9        # there is AO to compare
    # at half size the AO AOV is the raw AO upsampled by depth (2x2 taps), with no blur pass
    ao, raw, _, stats = render_ao(ctx, door_frame(True), cam, ssao_blur=False, ssao_half_res=True)
    assert "ao_upsample" in stats.passes_run and "ssao_blur" not in stats.passes_run
    assert raw.shape == ((H + 1) // 2, (W + 1) // 2)
    assert ao.shape == (H, W)
