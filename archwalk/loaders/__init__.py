"""Loading a model file into a normalised `archwalk.scene.Scene`.

``load_scene(path)`` checks the file, picks a reader by extension, consults the cache, reads
(``archwalk/loaders/<format>.py``, ``read(path, progress) -> RawScene``), normalises to metres,
+Y up and the scene frame (`archwalk.loaders.normalize`) and stores the result in the cache.
"""

from __future__ import annotations

import importlib
import os

from archwalk.errors import InputError
from archwalk.loaders.options import LoadOptions
from archwalk.loaders.raw import Progress, RawScene
from archwalk.scene import Scene

# Lower-case extension -> reader module (imported only when a file of that kind is opened).
READERS: dict[str, str] = {
    ".glb": "archwalk.loaders.gltf",
    ".gltf": "archwalk.loaders.gltf",
    ".obj": "archwalk.loaders.obj",
    ".json": "archwalk.loaders.threejs",
    ".js": "archwalk.loaders.threejs",  # three.js JSON format 3 (the r6x exporters' name)
    ".ply": "archwalk.loaders.trimesh_formats",
    ".stl": "archwalk.loaders.trimesh_formats",
    ".off": "archwalk.loaders.trimesh_formats",
    ".3mf": "archwalk.loaders.trimesh_formats",
    ".dae": "archwalk.loaders.trimesh_formats",
    ".ifc": "archwalk.loaders.ifc",
    ".ifczip": "archwalk.loaders.ifc",
}

# Share of the progress bar for each stage (reading dominates; hashing is ~0.1 s per 100 MB).
_READ_SHARE, _NORMALIZE_SHARE = 0.85, 0.14


def supported_extensions() -> list[str]:
    """The file extensions `load_scene` accepts, lower case with the dot, e.g. ``".glb"``."""
    return sorted(READERS)


def check_input_file(path) -> str:
    """Raise `InputError` naming ``path`` unless it is an existing, readable, non-empty file with
    a supported extension; returns its lower-case extension."""
    name = os.fspath(path)
    if not os.path.lexists(name):
        raise InputError(name, "no such file")
    if os.path.isdir(name):
        raise InputError(name, "is a directory, not a model file")
    if not os.path.exists(name):
        raise InputError(name, "is a broken symbolic link")
    if not os.path.isfile(name):
        raise InputError(name, "is not a regular file")
    ext = os.path.splitext(name)[1].lower()
    if ext not in READERS:
        shown = f"'{ext}'" if ext else "no extension"
        raise InputError(name, f"unsupported file type ({shown}); supported: "
                         f"{' '.join(supported_extensions())}")
    if not os.access(name, os.R_OK):
        raise InputError(name, "permission denied (cannot read the file)")
    try:
        with open(name, "rb") as fh:
            first = fh.read(1)
    except OSError as exc:
        raise InputError(name, f"cannot read the file ({exc.strerror or exc})") from None
    if not first:
        raise InputError(name, "the file is empty")
    return ext


def _reader(ext: str):
    module_name = READERS[ext]
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # a broken install or reader is our fault, not the user's
        raise RuntimeError(f"the reader for {ext} files ({module_name}) could not be imported: "
                           f"{type(exc).__name__}: {exc}") from exc
    if not callable(getattr(module, "read", None)):
        raise RuntimeError(f"the reader module {module_name} has no read(path, progress)")
    return module


def _scaled(progress: Progress, start: float, share: float):
    def report(fraction: float, message: str = "") -> None:
        if progress is not None:
            try:
                fraction = min(1.0, max(0.0, float(fraction)))
            except (TypeError, ValueError):
                return
            progress(start + share * fraction, message)
    return report


def load_scene(path, options: LoadOptions | None = None, progress: Progress = None) -> Scene:
    """Load ``path`` (any of `supported_extensions`) into a normalised `Scene`: metres, +Y up,
    float32 positions in the scene frame around ``Scene.origin_m`` (see `archwalk.scene`).

    ``options`` picks units, up axis and caching (default `LoadOptions()`); ``progress`` is
    called as ``progress(fraction, message)`` while reading big files and with 1.0 at the end.
    Raises `InputError` (source = ``path``) for a missing, unreadable, empty, unsupported or
    malformed file; other exceptions are internal errors.
    """
    from archwalk.loaders import cache
    from archwalk.loaders.normalize import normalize

    options = options or LoadOptions()
    name = os.fspath(path)
    ext = check_input_file(name)
    reader = _reader(ext)

    key = None
    if options.use_cache:
        _scaled(progress, 0.0, 1.0)(0.0, "checking the cache")
        try:
            key = cache.cache_key(name, options)
        except OSError as exc:
            raise InputError(name, f"cannot read the file ({exc.strerror or exc})") from None
        cached = cache.load(key)
        if cached is not None:
            cached.source_path = name
            _scaled(progress, 0.0, 1.0)(1.0, "done")
            return cached

    raw = reader.read(name, _scaled(progress, 0.0, _READ_SHARE))
    if not isinstance(raw, RawScene):
        raise RuntimeError(f"{reader.__name__}.read returned {type(raw).__name__}, not RawScene")
    scene = normalize(raw, name, options, _scaled(progress, _READ_SHARE, _NORMALIZE_SHARE))
    if key is not None:
        _scaled(progress, 0.0, 1.0)(_READ_SHARE + _NORMALIZE_SHARE, "writing the cache")
        cache.store(key, scene, raw.dependencies)
    _scaled(progress, 0.0, 1.0)(1.0, "done")
    return scene
