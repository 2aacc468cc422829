"""Command-line pieces shared by the sub-commands (info, render, walk, view): the loading flags
``--units``, ``--up`` and ``--no-cache``, flags declared by `archwalk.options_schema`, ``--size``,
and loading a model with a progress bar."""

from __future__ import annotations

import argparse
import dataclasses
import re

from archwalk import options_schema as schema
from archwalk.errors import InputError
from archwalk.loaders.options import LoadOptions

LOAD_FLAGS = ("units", "up", "use_cache")


def add_load_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--units m|cm|mm|in|ft``, ``--up y|z`` and ``--no-cache`` to ``parser``."""
    schema.add_flags(parser.add_argument_group("loading"), LoadOptions, LOAD_FLAGS)


def options_from_args(args: argparse.Namespace, base, names):
    """A copy of ``base`` (an options dataclass) with the flags of fields ``names`` that the
    user gave applied (`archwalk.options_schema`); `InputError` naming the flag for a bad
    value."""
    try:
        changes = schema.values_from_args(args, type(base), names)
    except schema.FlagError as exc:
        raise InputError(exc.flag, exc.message) from None
    return dataclasses.replace(base, **changes)


def load_options_from_args(args: argparse.Namespace, base: LoadOptions | None = None) -> LoadOptions:
    """`LoadOptions` from parsed flags; values the user did not give keep ``base``'s (default:
    the dataclass defaults)."""
    return options_from_args(args, LoadOptions() if base is None else base, LOAD_FLAGS)


def parse_size(text: str, max_side: int, max_pixels: int | None = None,
               option: str = "--size") -> tuple[int, int]:
    """``"1280x720"`` -> (1280, 720) pixels: each side 1..``max_side``, and at most
    ``max_pixels`` in all when given; `InputError` naming ``option`` otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", text or "")
    if not m:
        raise InputError(option, f"{text!r} is not WIDTHxHEIGHT in pixels, e.g. 1280x720")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= max_side and 1 <= h <= max_side):
        raise InputError(option, f"{w}x{h}: each side must be 1..{max_side} pixels")
    if max_pixels is not None and w * h > max_pixels:
        raise InputError(option, f"{w}x{h} is {w * h} pixels, more than the "
                         f"{max_pixels} allowed")
    return w, h


def load_scene_for_cli(path, args: argparse.Namespace, base: LoadOptions | None = None,
                       print_warnings: bool = True):
    """Load ``path`` with the flags in ``args``, showing a progress bar on stderr for big files
    when stderr is a terminal, and each load warning as ``archwalk: warning: ...`` on stderr
    (unless the command reports them itself).  Raises `archwalk.errors.InputError` for bad
    input."""
    import sys

    from archwalk.loaders import load_scene
    from archwalk.loaders.progress import progress_for_file

    with progress_for_file(path) as bar:
        scene = load_scene(path, load_options_from_args(args, base), progress=bar)
    if print_warnings:
        for warning in scene.warnings:
            print(f"archwalk: warning: {warning}", file=sys.stderr)
    return scene
