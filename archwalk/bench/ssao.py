"""`archwalk bench` section ``ssao``: screen-space AO against ray-traced AO on the sample house.

Reference: per pixel, the surface point and normal from the renderer's depth and normal AOVs
(SSAO off); ``rays`` cosine-weighted hemisphere rays (stratified, fixed seed) cast with the
project's BVH (`RayCaster.occluded_batch`) up to the SSAO radius; AO = the fraction that
escapes.  Errors are mean |SSAO - reference|, its 95th percentile, the mean within 2 px of a
depth edge and the bias (mean SSAO - reference: < 0 is too dark), each averaged over three
fixed views (interior corner, doorway, exterior eaves); sky pixels are left out.  Time: the SSAO + blur passes (``profile=True``: ctx.finish() before
and after each pass) in the interior-corner view, the settings' frames interleaved round-robin;
ratio to the median G-buffer pass of all those frames.
"""

from __future__ import annotations

import math
import time

import numpy as np

from archwalk.bench.measure import interleaved, row, spread

SECTION = "ssao"
VIEWS = {   # name: (eye, target), file frame, metres (the sample house)
    "interior_corner": ((-2.0, 1.6, 3.2), (-5.2, 0.3, 0.1)),
    "doorway": ((0.3, 1.5, 2.2), (-4.0, 1.1, 1.9)),
    "exterior_eaves": ((3.0, 1.7, 10.0), (2.0, 5.3, 4.5)),
}
SAMPLES = (4, 8, 16, 32, 64)
SEED = 12345


def pixel_rays(camera, size) -> np.ndarray:
    """(H, W, 3) world directions through pixel centres (rows top-first), scaled so that
    ``eye + depth * d`` is the point at view-axis distance ``depth`` (metres)."""
    w, h = size
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    xs = ((np.arange(w) + 0.5) / w * 2.0 - 1.0) * t * w / h
    ys = (1.0 - (np.arange(h) + 0.5) / h * 2.0) * t
    view = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((h, w))), axis=-1)
    return view @ camera.rotation_matrix()[:3, :3]     # world -> view; transpose goes back


def reference_ao(caster, points: np.ndarray, normals: np.ndarray, radius_m: float, rays: int,
                 seed: int = SEED) -> np.ndarray:
    """(N,) fraction of ``rays`` cosine-weighted rays from each point (scene frame, metres)
    that travel ``radius_m`` without a hit.  Stratified over a sqrt(rays)^2 grid."""
    rng = np.random.default_rng(seed)
    k = max(1, int(round(math.sqrt(rays))))
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)      # orthonormal basis (Duff et al. 2017)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    b1 = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    b2 = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    origins = points + n * 2e-3        # off the surface: the hit at t = 0 would count
    open_count = np.zeros(len(points))
    for i in range(k):
        for j in range(k):
            u1 = (i + rng.random(len(points))) / k
            u2 = (j + rng.random(len(points))) / k
            r, phi = np.sqrt(u1), 2.0 * math.pi * u2       # Malley: cosine-weighted
            x, y, z = r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - u1))
            d = b1 * x[:, None] + b2 * y[:, None] + n * z[:, None]
            open_count += ~caster.occluded_batch(origins, d, radius_m)
    return open_count / (k * k)


def edge_mask(depth: np.ndarray, px: int = 2, jump: float = 0.1) -> np.ndarray:
    """Pixels within ``px`` of a neighbour pair whose depths differ by more than ``jump``
    relative (sky counts as infinitely far)."""
    d = np.where(np.isfinite(depth), depth, 1e9)
    e = np.zeros(d.shape, bool)
    for axis in (0, 1):
        a = np.take(d, range(d.shape[axis] - 1), axis=axis)
        c = np.take(d, range(1, d.shape[axis]), axis=axis)
        big = np.abs(a - c) > jump * np.minimum(a, c)
        for pad_side in ((0, 1), (1, 0)):
            pad = [(0, 0), (0, 0)]
            pad[axis] = pad_side
            e |= np.pad(big, pad)
    for _ in range(px):
        g = e.copy()
        g[1:] |= e[:-1]
        g[:-1] |= e[1:]
        g[:, 1:] |= e[:, :-1]
        g[:, :-1] |= e[:, 1:]
        e = g
    return e


def _cameras():
    from archwalk.camera import Camera

    return {n: Camera.look_at(np.array(e), np.array(t)) for n, (e, t) in VIEWS.items()}


def _render_views(ctx, scene, size, options, outputs):
    from archwalk.render.renderer import Renderer

    r = Renderer(ctx, options)
    try:
        r.set_scene(scene)
        out = {}
        for name, cam in _cameras().items():
            r.render(cam, size, output=outputs[0], extra_outputs=tuple(outputs[1:]))
            out[name] = {o: r.read_aov(o) for o in outputs}
        return out
    finally:
        r.release()


def _pass_times(ctx, scene, size, variants, repeats) -> dict:
    """{variant: [pass_ms dict per frame]} of the interior-corner view at ``size``, the variants'
    frames interleaved (see `interleaved`), ``profile=True``."""
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    cam = _cameras()["interior_corner"]
    renderers = {}
    try:
        for v in variants:
            n, half, blur = v
            r = renderers[v] = Renderer(ctx, RenderOptions(ssao_samples=n, ssao_half_res=half,
                                                           ssao_blur=blur))
            r.set_scene(scene)
        samplers = {v: (lambda r=r: r.render(cam, size, profile=True).pass_ms)
                    for v, r in renderers.items()}
        return interleaved(samplers, repeats)
    finally:
        for r in renderers.values():
            r.release()


def run(ctx, scene, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.render.options import RenderOptions
    from archwalk.walk.raycast import RayCaster

    size = (160, 90) if quick else (320, 180)
    rays = 144 if quick else 256
    repeats = 5 if quick else 9
    time_sizes = ((640, 360),) if quick else ((640, 360), (1280, 720))
    radius = RenderOptions().ssao_radius_m
    caster = RayCaster.from_scene(scene)
    base = _render_views(ctx, scene, size, RenderOptions(ssao=False), ("depth", "normal"))
    refs, ref_s, noise = {}, [], []
    for name, cam in _cameras().items():
        t0 = time.perf_counter()
        depth, normal = base[name]["depth"], base[name]["normal"]
        surf = np.isfinite(depth)
        points = (cam.position_m - scene.origin_m) + pixel_rays(cam, size)[surf] \
            * depth[surf][:, None]
        normals = normal[surf].astype(np.float64)
        ao = np.ones(depth.shape)
        ao[surf] = reference_ao(caster, points, normals, radius, rays)
        ref_s.append(time.perf_counter() - t0)
        # The reference's own noise: a second estimate with another seed; the mean |a - b|
        # of two independent estimates is sqrt(2) times each one's mean error.
        again = reference_ao(caster, points, normals, radius, rays, seed=SEED + 1)
        noise.append(float(np.abs(again - ao[surf]).mean() / math.sqrt(2.0)))
        refs[name] = (ao, surf, edge_mask(depth) & surf)
    notes = [f"accuracy at {size[0]}x{size[1]}, reference {rays} rays/pixel, radius {radius} m; "
             f"the ray-traced reference took {np.mean(ref_s):.1f} s per view on the CPU; its own "
             f"noise (mean |error| per pixel, from a second estimate with another seed) is "
             f"{np.mean(noise):.4f}, against which the SSAO errors below are measured",
             "time = SSAO + blur passes; ratio = that over the median G-buffer pass time of "
             "every frame timed in this section at the same size (one pooled baseline: the "
             "G-buffer pass does not depend on the SSAO setting, and pooling removes its noise)"]
    variants = [(n, True, blur) for blur in (True, False) for n in SAMPLES]
    if not quick:
        variants += [(n, False, blur) for blur in (True, False) for n in (8, 16, 32, 64)]
    errors = {}
    for n, half, blur in variants:
        opts = RenderOptions(ssao_samples=n, ssao_half_res=half, ssao_blur=blur)
        got = _render_views(ctx, scene, size, opts, ("ao",))
        errs = {"mean_abs": [], "p95": [], "edge_mean_abs": [], "bias": []}
        for name, (ref, surf, edges) in refs.items():
            errs["bias"].append(float(np.mean(got[name]["ao"][surf] - ref[surf])))
            err = np.abs(got[name]["ao"] - ref)
            errs["mean_abs"].append(err[surf].mean())
            errs["p95"].append(np.percentile(err[surf], 95))
            errs["edge_mean_abs"].append(err[edges].mean() if edges.any() else math.nan)
        errors[n, half, blur] = {k: float(np.nanmean(v)) for k, v in errs.items()}
        log(f"  ssao {n} samples half={half} blur={blur}: mean abs "
            f"{errors[n, half, blur]['mean_abs']:.3f}")
    off = {"mean_abs": [], "p95": [], "edge_mean_abs": [], "bias": []}
    for ref, surf, edges in refs.values():            # no SSAO: AO = 1 everywhere
        off["bias"].append(float(np.mean(1.0 - ref[surf])))
        err = np.abs(1.0 - ref)
        off["mean_abs"].append(err[surf].mean())
        off["p95"].append(np.percentile(err[surf], 95))
        off["edge_mean_abs"].append(err[edges].mean() if edges.any() else math.nan)
    rows: list[dict] = []
    for ts in time_sizes:
        rows.append(row(SECTION, f"timed at {ts[0]}x{ts[1]}", "SSAO off (AO = 1)", spread([0.0]),
                        "ms", {k: float(np.nanmean(v)) for k, v in off.items()},
                        f"ray-traced AO ({rays} cosine-weighted BVH rays/pixel, radius "
                        f"{radius} m)", "G-buffer pass (pooled)", None, time_size=list(ts)))
        frames = _pass_times(ctx, scene, ts, variants, repeats)
        base = spread([f["gbuffer"] for v in variants for f in frames[v]])["median"]
        for v in variants:
            n, half, blur = v
            ao_t = spread([f.get("ssao", 0.0) + f.get("ssao_blur", 0.0) for f in frames[v]])
            setting = f"{n} samples, {'half' if half else 'full'} res, blur {'on' if blur else 'off'}"
            rows.append(row(SECTION, f"timed at {ts[0]}x{ts[1]}", setting, ao_t, "ms", errors[v],
                            f"ray-traced AO ({rays} cosine-weighted BVH rays/pixel, radius "
                            f"{radius} m)", "G-buffer pass (pooled)", base,
                            frame_ms=spread([sum(f.values()) for f in frames[v]])["median"],
                            samples=n, half_res=half, blur=blur, accuracy_size=list(size),
                            reference_rays=rays, reference_noise=float(np.mean(noise)),
                            time_size=list(ts)))
        log(f"  ssao timing at {ts[0]}x{ts[1]}: done")
    return rows, notes
