"""Where screenshots go and how they are named.

Folder: ``$ARCHWALK_SCREENSHOT_DIR`` if set (created if missing), else the user's Pictures
folder (``platformdirs.user_pictures_dir()``) if it exists, else the current folder.
Name: ``archwalk-YYYYmmdd-HHMMSS.png`` in local time; a second screenshot in the same second
gets ``-2``, ``-3``, ... so none is overwritten.
"""

from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path

import numpy as np

from archwalk.errors import InputError


def screenshot_dir() -> Path:
    override = os.environ.get("ARCHWALK_SCREENSHOT_DIR")
    if override:
        path = Path(override)
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError("ARCHWALK_SCREENSHOT_DIR", f"cannot create {path}: {exc.strerror}")
        return path
    try:
        import platformdirs

        pictures = Path(platformdirs.user_pictures_dir())
        if pictures.is_dir():
            return pictures
    except Exception:  # noqa: BLE001 - platformdirs may not know this desktop: use the cwd
        pass
    return Path.cwd()


def screenshot_path(directory: Path, when: _dt.datetime | None = None) -> Path:
    """A new, unused file name in ``directory`` for a screenshot taken at ``when`` (local)."""
    stamp = (when or _dt.datetime.now()).strftime("%Y%m%d-%H%M%S")
    path = directory / f"archwalk-{stamp}.png"
    n = 2
    while path.exists():
        path = directory / f"archwalk-{stamp}-{n}.png"
        n += 1
    return path


def save_png(rgb: np.ndarray, path: Path) -> Path:
    """Write an (H, W, 3) uint8 image, row 0 at the top, as a PNG."""
    from PIL import Image

    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 3) image, got shape {rgb.shape}")
    Image.fromarray(rgb).save(path)
    return path


def take_screenshot(rgb: np.ndarray, directory: Path | None = None) -> Path:
    """Save ``rgb`` under a fresh screenshot name and return the path."""
    return save_png(rgb, screenshot_path(directory or screenshot_dir()))
