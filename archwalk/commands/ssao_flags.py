"""The SSAO command-line flags, shared by ``archwalk render`` and the viewer:
``--no-ssao``, ``--ssao-samples N`` and ``--ssao-radius M`` (metres), with the ranges of their
declarations in `archwalk.render.options.RenderOptions`.

Values are checked with the same one-line `InputError` messages as the other render flags;
flags not given keep the options' values (defaults, a preset or saved settings)."""

from __future__ import annotations

import argparse

from archwalk import options_schema as schema
from archwalk.render.options import RenderOptions

SSAO_FLAGS = ("ssao", "ssao_samples", "ssao_radius_m")


def add_ssao_arguments(parser) -> None:
    """Add the SSAO flags to ``parser`` (an ArgumentParser or an argument group)."""
    schema.add_flags(parser, RenderOptions, SSAO_FLAGS)


def apply_ssao_arguments(args: argparse.Namespace, options):
    """A copy of ``options`` (a `RenderOptions`) with the SSAO flags in ``args`` applied.
    Raises `InputError` naming the flag for a bad value."""
    from archwalk.commands.common import options_from_args

    return options_from_args(args, options, SSAO_FLAGS)
