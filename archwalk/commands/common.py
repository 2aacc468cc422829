"""Command-line pieces shared by the sub-commands (info, render, walk, view): the loading flags
``--units``, ``--up`` and ``--no-cache``, and loading a model with a progress bar."""

from __future__ import annotations

import argparse
import dataclasses
import math

from archwalk.errors import InputError
from archwalk.loaders.normalize import UNIT_SCALES
from archwalk.loaders.options import LoadOptions


def add_load_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--units m|cm|mm|in|ft``, ``--up y|z`` and ``--no-cache`` to ``parser``."""
    group = parser.add_argument_group("loading")
    group.add_argument("--units", choices=list(UNIT_SCALES), default=None,
                       help="the file's length unit (default: the format's own unit; for "
                            "unitless formats guessed from the model's size among m, cm, mm)")
    group.add_argument("--up", choices=["y", "z"], default=None,
                       help="the file's up axis (default: the format's convention, "
                            "+Y for glTF/OBJ/three.js)")
    group.add_argument("--no-cache", dest="use_cache", action="store_false", default=True,
                       help="do not read or write the cache of normalised scenes")


def load_options_from_args(args: argparse.Namespace, base: LoadOptions | None = None) -> LoadOptions:
    """`LoadOptions` from parsed flags; values the user did not give keep ``base``'s (default:
    the dataclass defaults)."""
    options = LoadOptions() if base is None else dataclasses.replace(base)
    units = getattr(args, "units", None)
    up = getattr(args, "up", None)
    if units is not None:
        options.units = units
    if up is not None:
        options.up = up
    if getattr(args, "use_cache", True) is False:
        options.use_cache = False
    return options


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


def parse_number(text: str | None, option: str, default: float, lo: float | None = None,
                 hi: float | None = None, open_lo: bool = False) -> float:
    """The number a flag was given (``default`` when absent), checked against ``lo``/``hi``
    (inclusive; ``open_lo``: exclusive below); InputError naming ``option`` otherwise."""
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise InputError(option, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(option, f"{text!r} is not a finite number")
    if lo is not None and (value < lo or (open_lo and value == lo)):
        raise InputError(option, f"{value:g} must be {'>' if open_lo else '>='} {lo:g}")
    if hi is not None and value > hi:
        raise InputError(option, f"{value:g} must be <= {hi:g}")
    return value
