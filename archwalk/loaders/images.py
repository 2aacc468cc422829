"""Decoding texture images safely: bounded size, no decompression bombs, never an exception
that escapes as a traceback.  A texture that cannot be decoded becomes a warning and the material
falls back to its base colour (the caller decides)."""

from __future__ import annotations

import io
import os
import warnings

import numpy as np

from archwalk.scene import Texture

MAX_TEXTURE_PIXELS = 8192 * 8192  # refuse larger images before decoding them
MAX_TEXTURE_SIDE = 4096            # larger images are downscaled after decoding


class TextureError(Exception):
    """The image could not be used; the message says why (one line)."""


def decode_texture(data: bytes, name: str, source_path: str | None = None) -> Texture:
    """Decode PNG/JPEG/... bytes into an RGBA8 `Texture` (row 0 = top of the image)."""
    from PIL import Image

    try:
        # Between PIL's warning and error limits, PIL prints a DecompressionBombWarning on
        # stderr; our own MAX_TEXTURE_PIXELS (lower) refuses such images just below.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data))
        with img:
            w, h = img.size
            if w <= 0 or h <= 0 or w * h > MAX_TEXTURE_PIXELS:
                raise TextureError(f"image is {w}x{h} pixels, more than the {MAX_TEXTURE_PIXELS} allowed")
            img = img.convert("RGBA")
            if max(w, h) > MAX_TEXTURE_SIDE:
                scale = MAX_TEXTURE_SIDE / max(w, h)
                img = img.resize((max(1, round(w * scale)), max(1, round(h * scale))), Image.LANCZOS)
            rgba = np.array(img, dtype=np.uint8)
    except TextureError:
        raise
    except Image.UnidentifiedImageError:
        # PIL's message names the BytesIO object's address: useless to a user, and not stable.
        raise TextureError("not a readable image (unknown or corrupt image format)") from None
    except Exception as exc:  # PIL raises many types for bad data (incl. DecompressionBombError)
        raise TextureError(f"not a readable image ({type(exc).__name__}: {exc})") from None
    return Texture(name=name, rgba=np.ascontiguousarray(rgba), source_path=source_path)


def read_texture_file(path: str) -> Texture:
    """Read and decode an image file; raises `TextureError` with the reason."""
    try:
        size = os.path.getsize(path)
        if size > 512 * 1024 * 1024:
            raise TextureError(f"image file is {size} bytes")
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise TextureError(exc.strerror or str(exc)) from None
    return decode_texture(data, os.path.basename(path), source_path=path)
