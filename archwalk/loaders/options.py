"""Options for loading a model (shared by the CLI flags, the panel and the settings file).

Each field is declared once with `archwalk.options_schema.option` (choices, help, flag).
"""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.options_schema import option


@dataclass
class LoadOptions:
    """How a file is read and normalised."""

    units: str | None = option(
        None, choices=("m", "cm", "mm", "in", "ft"), flag="--units", metavar="UNIT",
        label="File units",
        help='metres per file unit by name: "m", "cm", "mm", "in", "ft"; None = guess from '
             "the model's size (glTF is metres by specification and is never guessed).")
    up: str | None = option(
        None, choices=("y", "z"), flag="--up", metavar="AXIS", label="Up axis",
        help="the file's up axis, \"y\" or \"z\"; None = the format's convention (glTF, OBJ "
             "from Blender: +Y).")
    use_cache: bool = option(
        True, flag="--no-cache", label="Cache",
        help="keep a binary copy of the normalised scene in the user cache directory, keyed "
             "by the file's content, so the second load is fast.")
    crease_angle_deg: float = option(
        40.0, lo=0.0, hi=180.0, unit="deg", label="Crease angle",
        help="where a file has no normals, faces meeting at more than this angle get a hard "
             "edge (separate normals), smaller angles are smoothed (see "
             "`archwalk.loaders.normals.DEFAULT_CREASE_DEG`).")
