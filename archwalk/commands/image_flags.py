"""The flags that shape the image, shared by ``archwalk render`` and the viewer so both accept
the same options with the same checks and messages: ``--fov``, ``--exposure``,
``--sun-azimuth``, ``--sun-elevation``, the SSAO flags (`archwalk.commands.ssao_flags`) and the
preset and effect flags (`archwalk.commands.effects`)."""

from __future__ import annotations

import argparse
import dataclasses

from archwalk.commands.effects import add_effect_arguments, effect_options_from_args
from archwalk.commands.ssao_flags import add_ssao_arguments, apply_ssao_arguments


def add_image_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("image")
    group.add_argument("--fov", metavar="DEG", default=None,
                       help="vertical field of view, 1..170 degrees (default 60)")
    group.add_argument("--exposure", metavar="E", default=None,
                       help="linear exposure multiplier before tone mapping (default 1)")
    group.add_argument("--sun-azimuth", metavar="DEG", default=None,
                       help="sun direction, degrees clockwise from north (-Z) (default 135)")
    group.add_argument("--sun-elevation", metavar="DEG", default=None,
                       help="sun height above the horizon, -90..90 degrees (default 40)")
    add_ssao_arguments(parser)
    add_effect_arguments(parser)


def image_options_from_args(args: argparse.Namespace, options):
    """A copy of ``options`` (`RenderOptions`) with the flags the user gave applied: the preset
    first, then the flags that override it.  Raises `InputError` for a bad value."""
    from archwalk.commands.common import parse_number

    options = effect_options_from_args(args, options)
    options = apply_ssao_arguments(args, options)
    return dataclasses.replace(
        options,
        fov_y_deg=parse_number(args.fov, "--fov", options.fov_y_deg, lo=1.0, hi=170.0),
        exposure=parse_number(args.exposure, "--exposure", options.exposure, lo=0.0,
                              open_lo=True),
        sun_azimuth_deg=parse_number(args.sun_azimuth, "--sun-azimuth", options.sun_azimuth_deg),
        sun_elevation_deg=parse_number(args.sun_elevation, "--sun-elevation",
                                       options.sun_elevation_deg, lo=-90.0, hi=90.0),
    )
