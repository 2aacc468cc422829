"""Command-line flags for the pipeline's effects, shared by ``archwalk render`` and the viewer:

``--preset low|medium|high|ultra`` (archwalk.render.presets), then per-effect flags that
override it: ``--no-shadows``, ``--shadow-map-size N`` (512/1024/2048/4096), ``--no-fxaa``,
``--motion-blur``, ``--motion-blur-samples N`` (2..64).
``archwalk render`` also takes ``--prev-eye X,Y,Z`` / ``--prev-target X,Y,Z``: the previous
frame's camera, so that a motion-blurred still can be rendered offscreen.
"""

from __future__ import annotations

import argparse
import dataclasses

from archwalk.errors import InputError
from archwalk.render.options import RenderOptions

SHADOW_MAP_SIZES = (512, 1024, 2048, 4096)
MOTION_BLUR_SAMPLES = (2, 64)


def add_effect_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the preset and per-effect flags to ``parser`` (values are validated in
    `effect_options_from_args`, so bad ones give one-line errors)."""
    from archwalk.render.presets import PRESET_NAMES

    group = parser.add_argument_group("effects")
    group.add_argument("--preset", metavar="NAME", default=None,
                       help=f"quality preset: {', '.join(PRESET_NAMES)} (default high); "
                            "the flags below override it")
    group.add_argument("--no-shadows", dest="shadows", action="store_false", default=None,
                       help="no sun shadows")
    group.add_argument("--shadow-map-size", metavar="N", default=None,
                       help=f"sun shadow map side in texels: {', '.join(map(str, SHADOW_MAP_SIZES))}")
    group.add_argument("--no-fxaa", dest="fxaa", action="store_false", default=None,
                       help="no FXAA anti-aliasing")
    group.add_argument("--motion-blur", dest="motion_blur", action="store_true", default=None,
                       help="camera motion blur (off by default)")
    group.add_argument("--motion-blur-samples", metavar="N", default=None,
                       help=f"motion blur samples per pixel, {MOTION_BLUR_SAMPLES[0]}.."
                            f"{MOTION_BLUR_SAMPLES[1]} (default {RenderOptions.motion_blur_samples})")


def _int_in(text: str, option: str, allowed=None, lo=None, hi=None) -> int:
    try:
        value = int(str(text).strip())
    except ValueError:
        raise InputError(option, f"{text!r} is not a whole number") from None
    if allowed is not None and value not in allowed:
        raise InputError(option, f"{value} must be one of {', '.join(map(str, allowed))}")
    if lo is not None and not lo <= value <= hi:
        raise InputError(option, f"{value} must be {lo}..{hi}")
    return value


def effect_options_from_args(args: argparse.Namespace, options):
    """A copy of ``options`` (`RenderOptions`) with ``--preset`` applied, then the per-effect
    flags the user gave.  Raises `InputError` for a bad value."""
    from archwalk.render.presets import apply_preset

    if getattr(args, "preset", None) is not None:
        options = apply_preset(options, args.preset)
    changes = {}
    if getattr(args, "shadows", None) is not None:
        changes["shadows"] = bool(args.shadows)
    if getattr(args, "shadow_map_size", None) is not None:
        changes["shadow_map_size"] = _int_in(args.shadow_map_size, "--shadow-map-size",
                                             allowed=SHADOW_MAP_SIZES)
    if getattr(args, "fxaa", None) is not None:
        changes["fxaa"] = bool(args.fxaa)
    if getattr(args, "motion_blur", None) is not None:
        changes["motion_blur"] = bool(args.motion_blur)
    if getattr(args, "motion_blur_samples", None) is not None:
        changes["motion_blur_samples"] = _int_in(args.motion_blur_samples, "--motion-blur-samples",
                                                 lo=MOTION_BLUR_SAMPLES[0], hi=MOTION_BLUR_SAMPLES[1])
    return dataclasses.replace(options, **changes)


def add_previous_camera_arguments(parser: argparse.ArgumentParser) -> None:
    """``--prev-eye`` / ``--prev-target`` for ``archwalk render`` (a motion-blurred still)."""
    group = parser.add_argument_group("motion blur still")
    group.add_argument("--prev-eye", metavar="X,Y,Z", default=None,
                       help="previous frame's eye, metres, file frame (default: --eye)")
    group.add_argument("--prev-target", metavar="X,Y,Z", default=None,
                       help="previous frame's target point (default: --target)")
