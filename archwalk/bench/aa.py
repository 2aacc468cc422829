"""`archwalk bench` sections ``aa`` (FXAA vs supersampling) and ``motion`` (reprojection motion
blur vs accumulation), after benchmarks/bench_aa_motion.py.

AA reference: the frame rendered at 8x the width and height without AA and box-downsampled 8x8
in display (sRGB) values.  Methods: no AA, FXAA (the pipeline's pass), 2x2 SSAA (rendered at 2x,
box-downsampled).  Error: mean |difference| in 8-bit levels on *edge* pixels (no-AA differs from
the reference by > 4 levels) and on the rest (flat and textured regions, where an AA filter
should change nothing).  Time: frame (render + ctx.finish(), the methods interleaved), ratio
to the no-AA frame; beside it the FXAA pass's own time (``profile=True``).

Motion reference: the average of 32 sub-frames rendered at camera poses evenly spaced along the
path from the previous to the current camera (both ends included), shutter 1.  The pass at
4/8/16/20/32 samples (clamp 64 px); error on all pixels and on pixels the motion changed.
Time: the frame with blur (sum of its passes, each bracketed by ctx.finish()), ratio to the
same frame without blur, the settings' frames interleaved round-robin; beside it the blur
pass's own time.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.bench.measure import interleaved, row, spread, wall_ms

AA_REFERENCE = "8x8 supersampled frame (rendered at 8x width and height, box-downsampled)"
MB_REFERENCE = "mean of 32 sub-frames along the camera path (accumulation, shutter 1)"
MB_SAMPLES = (4, 8, 16, 20, 32)


def _quad(center, right, up, material):
    from archwalk.scene import Primitive

    c, r, u = (np.asarray(v, np.float64) for v in (center, right, up))
    pos = np.array([c - r - u, c + r - u, c + r + u, c - r + u], np.float32)
    n = np.cross(r, u)
    n /= np.linalg.norm(n)
    return Primitive(pos, np.tile(n, (4, 1)).astype(np.float32), None,
                     np.array([[0, 1, 2], [0, 2, 3]], np.uint32), material)


def panel_scene():
    """A white square tilted 25 degrees, 9 m ahead of a dark wall (pure geometric edges)."""
    from archwalk.scene import Material, Scene, SceneObject

    a = math.radians(25.0)
    c, s = math.cos(a), math.sin(a)
    return Scene([SceneObject("wall", [_quad((0, 1.7, -10), (50, 0, 0), (0, 50, 0), 0)]),
                  SceneObject("panel", [_quad((0, 1.7, -9), (2 * c, 2 * s, 0),
                                              (-2 * s, 2 * c, 0), 1)])],
                 [Material("dark", (0.05, 0.05, 0.05, 1)), Material("white", (0.9, 0.9, 0.9, 1))])


def _beauty(renderer, camera, size, previous=None) -> np.ndarray:
    renderer.pass_named("motion_blur").previous_camera = previous
    renderer.render(camera, size)
    renderer.ctx.finish()
    return renderer.read_aov("beauty").astype(np.float64)


def box_down(img: np.ndarray, k: int) -> np.ndarray:
    h, w = img.shape[0] // k, img.shape[1] // k
    return img.reshape(h, k, w, k, -1).mean(axis=(1, 3))


def lerp_camera(a, b, t: float):
    """The camera a fraction ``t`` of the way from ``a`` to ``b`` (yaw along the short way)."""
    from archwalk.camera import Camera

    yaw = a.yaw_deg + (((b.yaw_deg - a.yaw_deg) + 180.0) % 360.0 - 180.0) * t
    return Camera(position_m=a.position_m + (b.position_m - a.position_m) * t, yaw_deg=yaw,
                  pitch_deg=a.pitch_deg + (b.pitch_deg - a.pitch_deg) * t,
                  fov_y_deg=a.fov_y_deg, near_m=a.near_m, far_m=a.far_m)


def _aa_case(ctx, name, scene, camera, size, repeats):
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    w, h = size
    plain_r = Renderer(ctx, RenderOptions(fxaa=False, motion_blur=False))
    fxaa_r = Renderer(ctx, RenderOptions(fxaa=True, motion_blur=False))
    ssaa_r = Renderer(ctx, RenderOptions(fxaa=False, motion_blur=False))  # its own 2x targets
    try:
        for r in (plain_r, fxaa_r, ssaa_r):
            r.set_scene(scene)
        reference = box_down(_beauty(plain_r, camera, (w * 8, h * 8)), 8)
        images = {"no AA": _beauty(plain_r, camera, size), "FXAA": _beauty(fxaa_r, camera, size),
                  "SSAA 2x2": box_down(_beauty(ssaa_r, camera, (w * 2, h * 2)), 2)}
        samples = interleaved({
            "no AA": wall_ms(lambda: plain_r.render(camera, size), ctx.finish),
            "FXAA": wall_ms(lambda: fxaa_r.render(camera, size), ctx.finish),
            "SSAA 2x2": wall_ms(lambda: box_down(_beauty(ssaa_r, camera, (w * 2, h * 2)), 2),
                                ctx.finish)}, repeats)
        times = {k: spread(v) for k, v in samples.items()}
        fxaa_ms = spread([fxaa_r.render(camera, size, profile=True).pass_ms.get("fxaa", 0.0)
                          for _ in range(repeats)])["median"]
    finally:
        for r in (plain_r, fxaa_r, ssaa_r):
            r.release()
    edge = np.abs(images["no AA"] - reference).max(axis=-1) > 4.0
    rows = []
    for label, img in images.items():
        err = np.abs(img - reference)
        rows.append(row("aa", f"{name} {w}x{h}", label, times[label], "ms", {
            "edge_err_levels": err[edge].mean() if edge.any() else math.nan,
            "rest_err_levels": err[~edge].mean()}, AA_REFERENCE, "no AA",
            times["no AA"]["median"], edge_pixels=int(edge.sum()),
            pass_ms=fxaa_ms if label == "FXAA" else None))
    return rows


def _motion_case(ctx, name, scene, previous, camera, size, repeats, log):
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    r = Renderer(ctx, RenderOptions(motion_blur=False, fxaa=False))
    try:
        r.set_scene(scene)
        sharp = _beauty(r, camera, size)
        reference = np.mean([_beauty(r, lerp_camera(previous, camera, i / 31.0), size)
                             for i in range(32)], axis=0)
    finally:
        r.release()
    moving = np.abs(sharp - reference).max(axis=-1) > 4.0
    case = f"{name} {size[0]}x{size[1]}"

    def errors(img):
        err = np.abs(img - reference)
        return {"all_err_levels": err.mean(),
                "moving_err_levels": err[moving].mean() if moving.any() else math.nan}

    renderers = {}
    try:
        for samples in MB_SAMPLES:
            r = renderers[samples] = Renderer(ctx, RenderOptions(
                motion_blur=True, motion_blur_samples=samples, fxaa=False,
                motion_blur_shutter=1.0, motion_blur_max_px=64.0))
            r.set_scene(scene)
        images = {n: _beauty(r, camera, size, previous) for n, r in renderers.items()}
        sharp_r = renderers["sharp"] = Renderer(ctx, RenderOptions(motion_blur=False, fxaa=False))
        sharp_r.set_scene(scene)

        def frame(r, prev):
            r.pass_named("motion_blur").previous_camera = prev
            return r.render(camera, size, profile=True).pass_ms
        samplers = {n: (lambda r=r: frame(r, previous)) for n, r in renderers.items()}
        samplers["sharp"] = lambda: frame(sharp_r, None)
        passes = interleaved(samplers, repeats)
        times = {n: [sum(p.values()) for p in ps] for n, ps in passes.items()}
    finally:
        for r in renderers.values():
            r.release()
    base = spread(times["sharp"])["median"]
    rows = [row("motion", case, "no blur (sharp)", spread(times["sharp"]), "ms", errors(sharp),
                MB_REFERENCE, "no blur (sharp)", base, moving_pixels=int(moving.sum()))]
    for samples in MB_SAMPLES:
        rows.append(row("motion", case, f"reprojection {samples} samples",
                        spread(times[samples]), "ms", errors(images[samples]), MB_REFERENCE,
                        "no blur (sharp)", base, samples=samples, pass_ms=spread(
                            [p.get("motion_blur", 0.0) for p in passes[samples]])["median"]))
    log(f"  motion {case}: done")
    return rows


def run_aa(ctx, house, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.camera import Camera
    from archwalk.views import default_exterior_camera

    size = (160, 90) if quick else (320, 180)
    repeats = 5 if quick else 9
    cases = [("tilted square", panel_scene(), Camera(position_m=[0, 1.7, 0])),
             ("house exterior", house, default_exterior_camera(house))]
    if not quick:
        cases.append(("house interior", house,
                      Camera.look_at([-1.7, 1.6, 2.8], [-1.0, 0.0, 0.0], fov_y_deg=75)))
    rows = []
    for name, scene, cam in cases:
        rows += _aa_case(ctx, name, scene, cam, size, repeats)
        log(f"  aa {name}: done")
    return rows, ["FXAA has one quality setting in RenderOptions (fxaa on/off); "
                  "SSAA time includes the 2x render and the CPU downsample"]


def run_motion(ctx, house, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.camera import Camera
    from archwalk.views import default_exterior_camera

    size = (320, 180) if quick else (640, 360)
    repeats = 5 if quick else 9
    ext = default_exterior_camera(house)
    turned = Camera(position_m=ext.position_m.copy(), yaw_deg=ext.yaw_deg + 3.0,
                    pitch_deg=ext.pitch_deg, fov_y_deg=ext.fov_y_deg)
    fwd = Camera.look_at([-1.7, 1.6, 2.8], [-1.7, 1.2, 0.0], fov_y_deg=75)
    back = Camera(position_m=fwd.position_m - 0.4 * fwd.forward_flat(), yaw_deg=fwd.yaw_deg,
                  pitch_deg=fwd.pitch_deg, fov_y_deg=75)
    rows = _motion_case(ctx, "turn 3 deg (exterior)", house, turned, ext, size, repeats, log)
    rows += _motion_case(ctx, "walk 0.4 m forward (interior)", house, back, fwd, size, repeats,
                         log)
    return rows, ["the previous camera is one frame (shutter 1) before the current one"]
