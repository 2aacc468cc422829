"""Options for loading a model (shared by the CLI flags, the panel and the settings file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class LoadOptions:
    """How a file is read and normalised.

    units:     metres per file unit by name: "m", "cm", "mm", "in", "ft"; None = guess from
               the model's size (glTF is metres by specification and is never guessed).
               Default None.
    up:        the file's up axis, "y" or "z"; None = the format's convention (glTF, OBJ
               from Blender: +Y).  Default None.
    use_cache: keep a binary copy of the normalised scene in the user cache directory, keyed by
               the file's content, so the second load is fast.  Default True.
    crease_angle_deg: where a file has no normals, faces meeting at more than this angle get a
               hard edge (separate normals), smaller angles are smoothed; degrees, 0..180.
               Default 40 (see `archwalk.loaders.normals.DEFAULT_CREASE_DEG`).
    """

    units: str | None = None
    up: str | None = None
    use_cache: bool = True
    crease_angle_deg: float = 40.0
