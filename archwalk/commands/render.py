"""``archwalk render FILE -o OUT.png``: render one frame offscreen (EGL, no display needed).

Options: ``--size WxH`` (default 1280x720, each side 1..8192, at most 4096x4096 pixels), ``--eye X,Y,Z`` and
``--target X,Y,Z`` (metres, file frame; without ``--eye`` the default exterior view of
`archwalk.views.default_exterior_camera`; with ``--eye`` alone it looks at the centre of the
scene's bounds; with ``--target`` alone the default eye looks at it), ``--fov DEG`` (vertical),
``--exposure E``, ``--sun-azimuth DEG`` (clockwise from north = -Z), ``--sun-elevation DEG``,
``--aov``, ``--stats`` and the loading flags (``--units``, ``--up``, ``--no-cache``).

What the file holds, by ``--aov``:

* ``beauty`` / ``albedo``: 8-bit RGB PNG (sRGB).  ``normal``: 8-bit RGB PNG of the world-space
  normal mapped [-1, 1] -> [0, 255] (sky = (0, 0, 0) -> 0).
* ``depth``: 16-bit greyscale PNG of millimetres along the view axis; 0 = sky *and* anything
  beyond 65.535 m.  If OUT ends with .tif/.tiff: a float32 TIFF in metres instead (sky = inf).
* ``id``: 16-bit greyscale PNG of object index + 1 (0 = sky; ids above 65535 are written as
  65535); a table ``id<TAB>name`` of the objects in the image goes to stdout (in the
  ``--stats`` JSON as ``ids`` instead).
* ``irradiance`` (OUT must end with .tif/.tiff): float32 TIFF of three pages R, G, B — the
  linear irradiance in E / pi units lighting each pixel's surface besides the direct sun
  (before SSAO): the baked bounce light with ``--gi``, else the hemisphere ambient; sky = 0
  (`archwalk.commands.gi_render`).
* ``ao``: 8-bit greyscale PNG of the blurred ambient occlusion, 255 = unoccluded (all 255 with
  ``--no-ssao``).  ``ao-raw``: the same before the blur — at half width and height unless
  full-resolution SSAO is set.

SSAO flags (`archwalk.commands.ssao_flags`): ``--no-ssao``, ``--ssao-samples N`` (4..64),
``--ssao-radius M`` (metres).
Effect flags (`archwalk.commands.effects`): ``--preset low|medium|high|ultra`` (the other flags
override it), ``--no-shadows``, ``--shadow-map-size N``, ``--no-fxaa``, ``--motion-blur``,
``--motion-blur-samples N``; ``--prev-eye X,Y,Z`` / ``--prev-target X,Y,Z`` give the previous
frame's camera (defaults: ``--eye`` / ``--target``) and turn motion blur on for a blurred still.

Bounce light (`archwalk.commands.gi_render`): ``--gi`` bakes the probe grid for the scene and
the sun (through the cache in ``<cache>/gi``; ``--no-cache`` bakes afresh) and lights the frame
with it instead of the hemisphere ambient; ``--gi-quality low|medium|high``.  Not without
``--gi``: the default mode, ``window``, bakes in the viewer only, so that images stay those of
the analytic ambient unless asked (`archwalk.render.options.gi_bakes`).

``--stats`` prints the frame's `FrameStats` as one JSON object on stdout (per-pass times measured
with ctx.finish() bracketing), plus ``gi`` with ``--gi`` (bake_s, cached, probes,
active_probes, rays, mrays_per_s), ``camera`` (eye, forward direction, fov) and ``image`` (the path written).
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from archwalk.commands.common import add_load_arguments, load_scene_for_cli, parse_size
from archwalk.commands.effects import add_previous_camera_arguments
from archwalk.commands.gi_render import add_gi_arguments, gi_options_from_args
from archwalk.commands.image_flags import add_image_arguments, image_options_from_args
from archwalk.errors import InputError

AOV_CHOICES = ("beauty", "albedo", "normal", "depth", "id", "ao", "ao-raw", "irradiance")
MAX_SIDE = 8192
MAX_PIXELS = 4096 * 4096   # the G-buffer takes ~36 bytes a pixel: 0.6 GB at this size
IMAGE_EXTENSIONS = (".png", ".tif", ".tiff")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="the model file (.glb .gltf .obj ...)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="image to write (.png; .tif/.tiff for float32 depth)")
    parser.add_argument("--size", default="1280x720", metavar="WxH",
                        help=f"image size in pixels, each side 1..{MAX_SIDE} (default 1280x720)")
    parser.add_argument("--eye", metavar="X,Y,Z", help="eye position, metres, file frame")
    parser.add_argument("--target", metavar="X,Y,Z", help="point looked at, metres, file frame")
    parser.add_argument("--aov", choices=AOV_CHOICES, default="beauty",
                        help="what to write (default beauty)")
    parser.add_argument("--stats", action="store_true", help="print frame statistics as JSON")
    add_image_arguments(parser)
    add_gi_arguments(parser)
    add_previous_camera_arguments(parser)
    add_load_arguments(parser)


# -- argument validation -------------------------------------------------------------------
def parse_point(text: str | None, option: str) -> np.ndarray | None:
    if text is None:
        return None
    parts = text.split(",")
    if len(parts) != 3:
        raise InputError(option, f"{text!r} is not X,Y,Z (three numbers separated by commas)")
    try:
        point = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        raise InputError(option, f"{text!r} is not X,Y,Z (three numbers separated by commas)") from None
    if not np.all(np.isfinite(point)):
        raise InputError(option, f"{text!r} has a non-finite coordinate")
    return point


def check_output(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in IMAGE_EXTENSIONS:
        raise InputError("-o", f"{path}: the image must end with .png (or .tif/.tiff)")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise InputError("-o", f"{path}: the folder {parent} does not exist")
    return ext


# -- camera --------------------------------------------------------------------------------
def build_camera(scene, eye, target, fov):
    from archwalk.camera import Camera
    from archwalk.views import default_exterior_camera, far_plane_for

    if eye is None:
        default = default_exterior_camera(scene, fov_y_deg=fov)
        if target is None:
            return default
        eye = default.position_m
    if target is None:
        lo, hi = scene.bounds_file()
        target = 0.5 * (lo + hi)
    if np.linalg.norm(target - eye) < 1e-6:
        raise InputError("--target", "must differ from the eye position (--eye or the default)")
    camera = Camera.look_at(eye, target, fov_y_deg=fov)
    camera.far_m = far_plane_for(scene, camera)
    return camera


# -- writing -------------------------------------------------------------------------------
def encode_aov(name: str, data: np.ndarray, ext: str):
    """A PIL image for AOV ``name`` as documented in the module docstring."""
    from PIL import Image

    if name in ("beauty", "albedo"):
        return Image.fromarray(np.ascontiguousarray(data), "RGB")
    if name == "normal":
        rgb = np.clip(np.round((data + 1.0) * 127.5), 0, 255).astype(np.uint8)
        rgb[np.all(data == 0.0, axis=-1)] = 0
        return Image.fromarray(rgb, "RGB")
    if name == "depth":
        if ext in (".tif", ".tiff"):
            return Image.fromarray(data.astype(np.float32), "F")
        mm = np.round(np.where(np.isfinite(data), data, 0.0) * 1000.0)
        mm = np.where((mm > 65535) | (mm < 0), 0, mm).astype(np.uint16)
        return Image.fromarray(mm)
    if name in ("ao", "ao-raw"):
        return Image.fromarray(np.clip(np.round(data * 255.0), 0, 255).astype(np.uint8), "L")
    ids = np.minimum(data, 65535).astype(np.uint16)
    return Image.fromarray(ids)


def save_image(image, path: str) -> None:
    try:
        image.save(path)
    except (OSError, ValueError) as exc:
        raise InputError("-o", f"{path}: cannot write the image ({exc})") from None


def run(args: argparse.Namespace) -> int:
    from archwalk.render.options import RenderOptions, gi_bakes

    size = parse_size(args.size, MAX_SIDE, MAX_PIXELS)
    options = image_options_from_args(args, RenderOptions())   # bad flags fail before the load
    options = gi_options_from_args(args, options)
    fov = options.fov_y_deg
    eye = parse_point(args.eye, "--eye")
    target = parse_point(args.target, "--target")
    if eye is not None and target is not None and np.linalg.norm(target - eye) < 1e-6:
        raise InputError("--target", "must differ from --eye")
    ext = check_output(args.output)
    if args.aov == "irradiance" and ext not in (".tif", ".tiff"):
        raise InputError("-o", f"{args.output}: --aov irradiance is written as a float32 TIFF "
                               "(.tif/.tiff)")
    prev_eye = parse_point(args.prev_eye, "--prev-eye")
    prev_target = parse_point(args.prev_target, "--prev-target")

    scene = load_scene_for_cli(args.file, args)
    camera = build_camera(scene, eye, target, fov)
    previous = None
    if prev_eye is not None or prev_target is not None:
        previous = build_camera(scene, prev_eye if prev_eye is not None else eye,
                                prev_target if prev_target is not None else target, fov)
        options.motion_blur = True        # a previous camera asks for a blurred still

    from archwalk.render.context import create_offscreen_context
    from archwalk.render.renderer import Renderer

    grid, gi_stats = None, None
    if gi_bakes(options, live=False):      # `window` (the default) is the viewer's alone
        from archwalk.commands.gi_render import bake_for_render

        grid, gi_stats = bake_for_render(scene, options, use_cache=args.use_cache is not False)
    ctx = create_offscreen_context()
    renderer = Renderer(ctx, options)
    try:
        renderer.set_scene(scene)
        renderer.set_irradiance(grid)
        if previous is not None:
            renderer.pass_named("motion_blur").previous_camera = previous
        if args.aov == "irradiance":
            stats = renderer.render(camera, size, output="depth", extra_outputs=("normal",),
                                    profile=args.stats)
            depth, normal = renderer.read_aov("depth"), renderer.read_aov("normal")
        else:
            aov = args.aov.replace("-", "_")      # the renderer's name: ao-raw -> ao_raw
            stats = renderer.render(camera, size, output=aov, profile=args.stats)
            data = renderer.read_aov(aov)
    finally:
        renderer.release()
        ctx.release()
    if args.aov == "irradiance":
        from archwalk.commands.gi_render import pixel_irradiance, save_irradiance_tiff
        from archwalk.render.frame import sun_direction

        sun = sun_direction(options.sun_azimuth_deg, options.sun_elevation_deg)
        save_irradiance_tiff(pixel_irradiance(grid, camera, depth, normal, scene.origin_m, sun),
                             args.output)
    else:
        save_image(encode_aov(args.aov, data, ext), args.output)

    ids = {}
    if args.aov == "id":
        for value in np.unique(data):
            if value > 0:
                ids[int(value)] = scene.objects[int(value) - 1].name
    if args.stats:
        out = stats.to_dict()
        out["image"] = os.path.abspath(args.output)
        if gi_stats is not None:
            out["gi"] = gi_stats
        out["camera"] = {"eye_m": [float(c) for c in camera.position_m],
                         "forward": [float(c) for c in camera.forward()],
                         "fov_y_deg": camera.fov_y_deg}
        if args.aov == "id":
            out["ids"] = {str(k): v for k, v in ids.items()}
        print(json.dumps(out, indent=2))
    elif ids:
        for value, name in ids.items():
            print(f"{value}\t{name}")
    return 0
