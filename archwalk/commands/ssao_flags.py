"""The SSAO command-line flags, shared by ``archwalk render`` and the viewer:
``--no-ssao``, ``--ssao-samples N`` (4..64) and ``--ssao-radius M`` (metres, > 0, <= 10).

Values are checked with the same one-line `InputError` messages as the other render flags;
flags not given keep the options' values (defaults, a preset or saved settings)."""

from __future__ import annotations

import argparse
import dataclasses

from archwalk.errors import InputError
from archwalk.render.passes.ssao import MAX_SAMPLES, MIN_SAMPLES

MAX_RADIUS_M = 10.0


def add_ssao_arguments(parser) -> None:
    """Add the SSAO flags to ``parser`` (an ArgumentParser or an argument group)."""
    parser.add_argument("--no-ssao", dest="ssao", action="store_false", default=None,
                        help="no screen-space ambient occlusion")
    parser.add_argument("--ssao-samples", metavar="N", default=None,
                        help=f"SSAO samples per pixel, {MIN_SAMPLES}..{MAX_SAMPLES} (default 16)")
    parser.add_argument("--ssao-radius", metavar="M", default=None,
                        help="SSAO radius in metres, > 0 and <= 10 (default 0.5)")


def apply_ssao_arguments(args: argparse.Namespace, options):
    """A copy of ``options`` (a `RenderOptions`) with the SSAO flags in ``args`` applied.
    Raises `InputError` naming the flag for a bad value."""
    changes = {}
    if getattr(args, "ssao", None) is False:
        changes["ssao"] = False
    text = getattr(args, "ssao_samples", None)
    if text is not None:
        try:
            samples = int(str(text).strip())
        except ValueError:
            raise InputError("--ssao-samples", f"{text!r} is not a whole number") from None
        if not MIN_SAMPLES <= samples <= MAX_SAMPLES:
            raise InputError("--ssao-samples", f"{samples} must be {MIN_SAMPLES}..{MAX_SAMPLES}")
        changes["ssao_samples"] = samples
    text = getattr(args, "ssao_radius", None)
    if text is not None:
        from archwalk.commands.common import parse_number

        changes["ssao_radius_m"] = parse_number(text, "--ssao-radius", 0.5, lo=0.0,
                                                hi=MAX_RADIUS_M, open_lo=True)
    return dataclasses.replace(options, **changes)
