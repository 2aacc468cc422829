"""The flags that shape the image, shared by ``archwalk render`` and the viewer so both accept
the same options with the same checks and messages: ``--fov``, ``--exposure``,
``--auto-exposure``, ``--sun-azimuth``, ``--sun-elevation``, the SSAO flags
(`archwalk.commands.ssao_flags`) and the preset and effect flags (`archwalk.commands.effects`).
Ranges, defaults and help come from the declarations in
`archwalk.render.options.RenderOptions`."""

from __future__ import annotations

import argparse

from archwalk import options_schema as schema
from archwalk.commands.effects import add_effect_arguments, effect_options_from_args
from archwalk.commands.ssao_flags import add_ssao_arguments, apply_ssao_arguments
from archwalk.render.options import RenderOptions

IMAGE_FLAGS = ("fov_y_deg", "exposure", "auto_exposure", "sun_azimuth_deg", "sun_elevation_deg")


def add_image_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("image")
    schema.add_flags(group, RenderOptions, IMAGE_FLAGS)
    add_ssao_arguments(parser)
    add_effect_arguments(parser)


def image_options_from_args(args: argparse.Namespace, options):
    """A copy of ``options`` (`RenderOptions`) with the flags the user gave applied: the preset
    first, then the flags that override it.  Raises `InputError` for a bad value."""
    from archwalk.commands.common import options_from_args

    options = effect_options_from_args(args, options)
    options = apply_ssao_arguments(args, options)
    return options_from_args(args, options, IMAGE_FLAGS)
