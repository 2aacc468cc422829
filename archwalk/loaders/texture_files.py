"""A texture named by a URI in a model file: read (no remote fetches, nothing outside the model's
folder: `archwalk.loaders.gltf_uri`) and decoded (`archwalk.loaders.images`)."""

from __future__ import annotations

from archwalk.loaders.gltf_uri import read_uri
from archwalk.loaders.images import decode_texture
from archwalk.scene import Texture


def texture_from_uri(uri: str, base_dir: str, label: str, dependencies: list) -> Texture:
    """The decoded image ``uri`` (relative to ``base_dir``, or a data URI); the file read is
    appended to ``dependencies`` (for the cache).  Raises `UriError` or `TextureError` with the
    reason, for the caller's one-line warning."""
    data, path = read_uri(uri, base_dir)
    if path is not None:
        dependencies.append(path)
    return decode_texture(data, label, source_path=path)
