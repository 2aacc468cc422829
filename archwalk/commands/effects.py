"""Command-line flags for the pipeline's effects, shared by ``archwalk render`` and the viewer:

``--preset low|medium|high|ultra`` (archwalk.render.presets), then per-effect flags that
override it: ``--no-shadows``, ``--shadow-map-size N``, ``--no-fxaa``, ``--motion-blur``,
``--motion-blur-samples N`` (choices and ranges: their declarations in `RenderOptions`).
``archwalk render`` also takes ``--prev-eye X,Y,Z`` / ``--prev-target X,Y,Z``: the previous
frame's camera, so that a motion-blurred still can be rendered offscreen.
"""

from __future__ import annotations

import argparse

from archwalk import options_schema as schema
from archwalk.render.options import RenderOptions

EFFECT_FLAGS = ("shadows", "shadow_map_size", "fxaa", "motion_blur", "motion_blur_samples")


def add_effect_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the preset and per-effect flags to ``parser`` (values are validated in
    `effect_options_from_args`, so bad ones give one-line errors)."""
    from archwalk.render.presets import PRESET_NAMES

    group = parser.add_argument_group("effects")
    group.add_argument("--preset", metavar="NAME", default=None,
                       help=f"quality preset: {', '.join(PRESET_NAMES)} (default high); "
                            "the flags below override it")
    schema.add_flags(group, RenderOptions, EFFECT_FLAGS)


def effect_options_from_args(args: argparse.Namespace, options):
    """A copy of ``options`` (`RenderOptions`) with ``--preset`` applied, then the per-effect
    flags the user gave.  Raises `InputError` for a bad value."""
    from archwalk.commands.common import options_from_args
    from archwalk.render.presets import apply_preset

    if getattr(args, "preset", None) is not None:
        options = apply_preset(options, args.preset)
    return options_from_args(args, options, EFFECT_FLAGS)


def add_previous_camera_arguments(parser: argparse.ArgumentParser) -> None:
    """``--prev-eye`` / ``--prev-target`` for ``archwalk render`` (a motion-blurred still)."""
    group = parser.add_argument_group("motion blur still")
    group.add_argument("--prev-eye", metavar="X,Y,Z", default=None,
                       help="previous frame's eye, metres, file frame (default: --eye)")
    group.add_argument("--prev-target", metavar="X,Y,Z", default=None,
                       help="previous frame's target point (default: --target)")
