"""`archwalk bench` section ``frame``: whole-frame time per quality preset, and the idle frame.

On the sample house (default exterior view) and a generated 500 000-triangle grid of subdivided
boxes, at 640x360 and 1280x720, for each preset of `archwalk.render.presets`: the median wall
time of ``Renderer.render`` + ``ctx.finish()``, the presets' frames interleaved round-robin
(the shadow map is cached after the first frame, as in a walk with a fixed sun).  The idle
frame (nothing changed) is ``Renderer.present`` of the last image into a window-sized
framebuffer + ``ctx.finish()``.  Baseline measured in the same run:
one depth-only draw of the same mesh (back faces culled), as in benchmarks/bench_render.py; the
ratio frame / depth-only is the number to compare between machines.  There is no approximation
here, so no error column.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from archwalk.bench.measure import interleaved, row, spread, wall_ms

SECTION = "frame"
SIZES = ((640, 360), (1280, 720))
REFERENCE = "none (timing only)"


def subdivided_box(lo, hi, n: int, material: int):
    """A closed box, each face an n x n grid of quads (12 n^2 triangles), outward normals."""
    from archwalk.scene import Primitive

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    positions, normals, indices = [], [], []
    t = np.linspace(-1.0, 1.0, n + 1)
    uu, vv = np.meshgrid(t, t, indexing="xy")
    for axis in range(3):
        for sign in (1.0, -1.0):
            a, b = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                a, b = b, a
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis] = sign
            p[..., a] = uu
            p[..., b] = vv
            base = sum(len(x) for x in positions)
            positions.append((c + p.reshape(-1, 3) * h).astype(np.float32))
            nrm = np.zeros(3, np.float32)
            nrm[axis] = sign
            normals.append(np.tile(nrm, ((n + 1) ** 2, 1)))
            i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
            quads = np.stack([i, i + 1, i + n + 2, i + n + 1], axis=-1).reshape(-1, 4) + base
            indices.append(np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]))
    return Primitive(np.concatenate(positions), np.concatenate(normals), None,
                     np.concatenate(indices).astype(np.uint32), material)


def synthetic_scene(target_triangles: int = 500_000):
    """A grid of 1200-triangle boxes of random heights, about ``target_triangles`` in all."""
    from archwalk.scene import Material, Scene, SceneObject

    n = 10
    count = int(np.ceil(target_triangles / (12 * n * n)))
    side = int(np.ceil(np.sqrt(count)))
    rng = np.random.default_rng(7)
    objects = []
    for k in range(count):
        i, j = divmod(k, side)
        x, z = (i - side / 2) * 4.0, -(j + 2) * 4.0
        height = float(rng.uniform(1.0, 6.0))
        objects.append(SceneObject(f"box_{k}", [subdivided_box((x, 0, z), (x + 3, height, z + 3),
                                                               n, k % 3)]))
    materials = [Material("a", (0.7, 0.6, 0.5, 1)), Material("b", (0.4, 0.5, 0.6, 1)),
                 Material("c", (0.6, 0.6, 0.6, 1))]
    return Scene(objects, materials)


def live_binding(ctx):
    """The framebuffer bound now (or framebuffer 0), to bind again before releasing one of
    ours: moderngl re-binds the bound framebuffer when another is created, and a deleted one
    there is GL_INVALID_OPERATION, which ARCHWALK_DEBUG=1 pins on the next renderer's pass."""
    return ctx.fbo if ctx.fbo is not None else ctx.detect_framebuffer(0)


def depth_only_ms(ctx, renderer, camera, size, repeats, program) -> list[float]:
    """Times (ms) of one depth-only draw of the whole mesh (same buffers, back faces culled)
    with ``program`` (mesh.vert + depth_only.frag)."""
    from archwalk.render.frame import Frame

    scene = renderer.gpu_scene
    vao = scene.vertex_array(program, textured=False)
    depth = ctx.depth_texture(size)
    fbo = ctx.framebuffer(depth_attachment=depth)
    previous = live_binding(ctx)   # bound again before ours is deleted (see live_binding)
    try:
        near, far = renderer.near_far(camera)
        frame = Frame.build(size, camera, scene, renderer.options, False, near, far)
        common = frame.common_uniforms()
        program["u_view_proj_rot"].write(common["u_view_proj_rot"])
        program["u_eye_offset"].value = common["u_eye_offset"]
        # every index range once (instanced members share their source's)
        count = sum(d.count for d in scene.draws
                    if d.instanced is None or d is d.instanced.source)
        times = []
        for _ in range(repeats + 1):
            ctx.finish()
            t0 = time.perf_counter()
            fbo.use()
            fbo.clear(depth=1.0)
            ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
            scene.draw(vao, 0, count)
            ctx.finish()
            times.append((time.perf_counter() - t0) * 1000.0)
            ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        return times[1:]
    finally:
        previous.use()
        fbo.release()
        depth.release()            # the scene's VAO cache releases the VAO with the scene


def _scene_rows(ctx, name, scene, camera, repeats, log, program) -> list[dict]:
    from archwalk.render.options import RenderOptions
    from archwalk.render.presets import PRESET_NAMES, apply_preset
    from archwalk.render.renderer import Renderer

    rows = []
    for size in SIZES:
        case = f"{name} {size[0]}x{size[1]}"
        renderers = {}
        previous = live_binding(ctx)
        target = ctx.texture(size, 4)
        window = ctx.framebuffer(color_attachments=[target])   # stands in for the window
        try:
            for preset in PRESET_NAMES:
                r = renderers[preset] = Renderer(ctx, apply_preset(RenderOptions(), preset))
                r.set_scene(scene)
                r.render(camera, size)            # compile, allocate, draw the shadow map
            first = renderers[PRESET_NAMES[0]]
            base = statistics.median(depth_only_ms(ctx, first, camera, size, 3 * repeats,
                                                   program))
            samplers = {p: wall_ms(lambda r=r: r.render(camera, size), ctx.finish)
                        for p, r in renderers.items()}
            # the idle frame: nothing changed, so the viewer only presents the last image
            samplers["idle"] = wall_ms(lambda: renderers["high"].present(window), ctx.finish)
            times = interleaved(samplers, repeats)
        finally:
            previous.use()
            window.release()
            target.release()
            for r in renderers.values():
                r.release()
        for preset in PRESET_NAMES:
            rows.append(row(SECTION, case, f"preset {preset}", spread(times[preset]), "ms", {},
                            REFERENCE, "depth-only draw", base, triangles=scene.triangle_count))
        rows.append(row(SECTION, case, "idle frame (present only)", spread(times["idle"]), "ms",
                        {}, REFERENCE, "depth-only draw", base, triangles=scene.triangle_count))
        log(f"  frame {case}: done")
    return rows


def run(ctx, house, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.camera import Camera
    from archwalk.views import default_exterior_camera

    from archwalk.render.shaders import build_program

    repeats = 5 if quick else 9
    program = build_program(ctx, "mesh.vert.glsl", "depth_only.frag.glsl")
    try:
        rows = _scene_rows(ctx, "sample house", house, default_exterior_camera(house), repeats,
                           log, program)
        synth = synthetic_scene()
        rows += _scene_rows(ctx, f"synthetic {synth.triangle_count // 1000}k tris", synth,
                            Camera.look_at([0.0, 25.0, 15.0], [0.0, 0.0, -40.0]), repeats, log,
                            program)
    finally:
        program.release()
    return rows, ["frame = Renderer.render + ctx.finish(), shadow map cached after the first "
                  "frame; motion blur off in every preset (its default)"]
