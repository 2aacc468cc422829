"""The optional decoders of compressed glTF geometry, and the one-line refusal when one is absent.

``KHR_draco_mesh_compression`` is decoded with DracoPy (``pip install "archwalk[draco]"``),
``EXT_meshopt_compression`` with the ``meshopt`` bindings of meshoptimizer
(``pip install "archwalk[meshopt]"``, wheels for Python 3.11 and newer).  Both are optional
extras: without them a file that needs them is refused with a message that says what to
install, never Python's "No module named".
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType

from archwalk.errors import InputError

DRACO = "KHR_draco_mesh_compression"
MESHOPT = "EXT_meshopt_compression"

# extension -> (module to import, what it is, the extra that installs it)
CODECS = {
    DRACO: ("DracoPy", "Draco mesh compression", "draco"),
    MESHOPT: ("meshopt", "meshoptimizer compression", "meshopt"),
}
# The meshopt package has wheels only for these Pythons.
MESHOPT_MIN_PYTHON = (3, 11)


def missing_message(extension: str) -> str:
    """The one-line reason given when the decoder of ``extension`` is not installed."""
    _, what, extra = CODECS[extension]
    message = f'uses {what} ({extension}); install it with: pip install "archwalk[{extra}]"'
    if extension == MESHOPT and sys.version_info[:2] < MESHOPT_MIN_PYTHON:
        message += " (needs Python 3.11 or newer)"
    return message


def codec_module(extension: str) -> ModuleType | None:
    """The decoder module of ``extension``, or None when it is not installed (or fails to
    import: a broken install is as unusable as a missing one)."""
    try:
        return importlib.import_module(CODECS[extension][0])
    except ImportError:
        return None


def require_codec(path: str, extension: str) -> ModuleType:
    """The decoder module of ``extension``; `InputError` naming ``path`` when it is absent."""
    module = codec_module(extension)
    if module is None:
        raise InputError(path, missing_message(extension))
    return module
