"""The glTF 2.0 container: GLB framing or .gltf JSON, buffers, bufferViews, and checked access
to JSON fields so that every malformed file gets a precise one-line `InputError`.

GLB layout (little-endian): a 12-byte header ``magic 'glTF', version 2, total length``, then
chunks ``length, type, data``: first JSON (type 0x4E4F534A), then optionally BIN (0x004E4942).
Every length is checked against the bytes actually present before anything is allocated.
"""

from __future__ import annotations

import json
import os
import struct

from archwalk.errors import InputError
from archwalk.loaders import gltf_meshopt
from archwalk.loaders.gltf_codecs import CODECS, MESHOPT, require_codec
from archwalk.loaders.gltf_uri import UriError, describe, read_uri

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

# Extensions we read directly.  The compressed-geometry ones (`gltf_codecs.CODECS`) need an
# optional decoder package: a file that requires one is refused when it is not installed.
SUPPORTED_EXTENSIONS = {"KHR_mesh_quantization", "KHR_materials_pbrSpecularGlossiness",
                        "EXT_texture_webp", "KHR_texture_transform", "EXT_mesh_gpu_instancing",
                        "KHR_materials_transmission", "KHR_materials_volume",
                        "KHR_materials_ior", "KHR_materials_emissive_strength"} | set(CODECS)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_num(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class GltfDocument:
    """A parsed glTF: its JSON, the GLB BIN chunk, and lazily loaded buffers.

    ``warnings`` and ``dependencies`` collect what the reader reports in the `RawScene`.
    """

    def __init__(self, path: str, data: bytes):
        self.path = path
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.warnings: list[str] = []
        self.dependencies: list[str] = []
        self.glb_bin: memoryview | None = None
        self._buffers: dict[int, memoryview] = {}
        self._decoded_views: dict[int, memoryview] = {}  # EXT_meshopt_compression bufferViews
        if data[:4] == GLB_MAGIC:
            json_bytes = self._split_glb(data)
        elif path.lower().endswith(".glb"):
            raise self.error(f"not a binary glTF (GLB) file: it starts with {bytes(data[:4])!r}, "
                             f"not {GLB_MAGIC!r}")
        else:
            json_bytes = data
        self.json = self._parse_json(json_bytes)
        self._check_asset()

    # --- errors and checked JSON access -------------------------------------------------------
    def error(self, message: str) -> InputError:
        return InputError(self.path, message)

    def warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)

    def array(self, key: str) -> list:
        """A top-level array such as ``"nodes"``; [] when absent."""
        value = self.json.get(key, [])
        if not isinstance(value, list):
            raise self.error(f"'{key}' must be an array, not {type(value).__name__}")
        return value

    def item(self, key: str, index, referrer: str) -> dict:
        """``json[key][index]`` as a dict; ``referrer`` says who refers to it in messages."""
        items = self.array(key)
        what = {"meshes": "mesh"}.get(key, key[:-1] if key.endswith("s") else key)
        if not _is_int(index) or index < 0:
            raise self.error(f"{referrer} refers to {what} {index!r}, which is not a valid index")
        if index >= len(items):
            raise self.error(f"{referrer} refers to {what} {index}, but the file has "
                             f"{len(items)} {key}")
        obj = items[index]
        if not isinstance(obj, dict):
            raise self.error(f"{what} {index} must be a JSON object, not {type(obj).__name__}")
        return obj

    def req_int(self, obj: dict, key: str, where: str, minimum: int = 0) -> int:
        if key not in obj:
            raise self.error(f"{where}: missing required field '{key}'")
        return self.opt_int(obj, key, where, 0, minimum)

    def opt_int(self, obj: dict, key: str, where: str, default: int, minimum: int = 0,
                maximum: int | None = None) -> int:
        value = obj.get(key, default)
        if not _is_int(value) or value < minimum or (maximum is not None and value > maximum):
            bound = f" and <= {maximum}" if maximum is not None else ""
            raise self.error(f"{where}: '{key}' must be an integer >= {minimum}{bound}, "
                             f"not {value!r}")
        return value

    def opt_num(self, obj: dict, key: str, where: str, default: float) -> float:
        value = obj.get(key, default)
        if not _is_num(value):
            raise self.error(f"{where}: '{key}' must be a number, not {value!r}")
        return float(value)

    def opt_numbers(self, obj: dict, key: str, where: str, default, length: int) -> list[float]:
        value = obj.get(key, default)
        if (not isinstance(value, list) or len(value) != length
                or not all(_is_num(v) for v in value)):
            raise self.error(f"{where}: '{key}' must be an array of {length} numbers, "
                             f"not {describe(json.dumps(value))}")
        return [float(v) for v in value]

    def opt_dict(self, obj: dict, key: str, where: str) -> dict:
        value = obj.get(key, {})
        if not isinstance(value, dict):
            raise self.error(f"{where}: '{key}' must be a JSON object, not {type(value).__name__}")
        return value

    # --- framing ------------------------------------------------------------------------------
    def _split_glb(self, data: bytes) -> bytes:
        size = len(data)
        if size < 12:
            raise self.error(f"truncated GLB: the file is {size} bytes, shorter than the "
                             "12-byte header")
        _, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise self.error(f"GLB version {version} is not supported (only glTF 2.0)")
        if length > size:
            raise self.error(f"truncated GLB: the header says {length} bytes but the file has "
                             f"{size}")
        if length < 12:
            raise self.error(f"bad GLB header: total length {length} is shorter than the header")
        if length < size:
            self.warn(f"{size - length} bytes after the end of the GLB were ignored")
        view = memoryview(data)[:length]
        offset, index, json_bytes = 12, 0, None
        while offset < length:
            if offset + 8 > length:
                raise self.error(f"truncated GLB: chunk {index} header at byte {offset} runs past "
                                 f"the end ({length} bytes)")
            chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
            start = offset + 8
            if chunk_len > length - start:
                raise self.error(f"bad GLB chunk length: chunk {index} at byte {offset} claims "
                                 f"{chunk_len} bytes but only {length - start} remain")
            chunk = view[start:start + chunk_len]
            if index == 0:
                if chunk_type != CHUNK_JSON:
                    raise self.error(f"the first GLB chunk must be JSON (type 0x4E4F534A), "
                                     f"not 0x{chunk_type:08X}")
                json_bytes = bytes(chunk)
            elif chunk_type == CHUNK_BIN:
                if self.glb_bin is None:
                    self.glb_bin = chunk
                else:
                    self.warn("a second GLB BIN chunk was ignored")
            # Other chunk types are reserved for extensions: skipped, as the spec requires.
            offset = start + chunk_len
            index += 1
        if json_bytes is None:
            raise self.error("GLB has no JSON chunk")
        return json_bytes

    def _parse_json(self, raw: bytes) -> dict:
        try:
            # Some writers pad the GLB JSON chunk with NULs instead of spaces.
            text = bytes(raw).rstrip(b"\x00").decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise self.error(f"glTF JSON is not valid UTF-8 (byte {exc.start})") from None
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise self.error(f"glTF JSON is not valid JSON (line {exc.lineno} column "
                             f"{exc.colno}: {exc.msg})") from None
        except RecursionError:
            raise self.error("glTF JSON is nested too deeply") from None
        if not isinstance(doc, dict):
            raise self.error(f"glTF JSON must be an object, not {type(doc).__name__}")
        return doc

    def _check_asset(self) -> None:
        asset = self.json.get("asset")
        if not isinstance(asset, dict):
            raise self.error("missing required field 'asset': not a glTF 2.0 file")
        version = asset.get("version")
        if not isinstance(version, str):
            raise self.error("asset: missing required field 'version'")
        major = version.split(".", 1)[0].strip()
        if major == "1":
            raise self.error("glTF 1.0 is not supported: re-export the model as glTF 2.0")
        if major != "2":
            raise self.error(f"glTF version {version!r} is not supported (only 2.x)")
        minimum = asset.get("minVersion")
        if isinstance(minimum, str) and minimum.strip() not in ("2.0", "2"):
            raise self.error(f"the file needs glTF {minimum}, newer than the 2.0 supported here")
        required = self.json.get("extensionsRequired", [])
        if not isinstance(required, list):
            raise self.error("'extensionsRequired' must be an array")
        for ext in required:
            if not isinstance(ext, str):
                raise self.error("'extensionsRequired' must hold extension names")
            if ext in CODECS:
                require_codec(self.path, ext)  # refused up front when its decoder is absent
            elif ext not in SUPPORTED_EXTENSIONS:
                self.warn(f"required extension {ext} is not supported; it is ignored")

    def extension_used(self, name: str) -> bool:
        used = self.json.get("extensionsUsed", [])
        return isinstance(used, list) and name in used

    def extension_required(self, name: str) -> bool:
        required = self.json.get("extensionsRequired", [])
        return isinstance(required, list) and name in required

    # --- buffers ------------------------------------------------------------------------------
    def buffer(self, index: int, referrer: str) -> memoryview:
        """The bytes of ``buffers[index]``, exactly ``byteLength`` long."""
        if index in self._buffers:
            return self._buffers[index]
        buf = self.item("buffers", index, referrer)
        where = f"buffer {index}"
        length = self.req_int(buf, "byteLength", where, minimum=1)
        uri = buf.get("uri")
        if uri is None:
            if self.glb_bin is None:
                raise self.error(f"{where} has no uri and the file has no GLB BIN chunk")
            data = self.glb_bin
            source = "the GLB BIN chunk"
        else:
            try:
                raw, path = read_uri(uri, self.base_dir)
            except UriError as exc:
                raise self.error(f"{where} '{describe(str(uri))}': {exc}") from None
            if path is not None:
                self.dependencies.append(path)
            data = memoryview(raw)
            source = f"'{describe(uri)}'" if path else "its data URI"
        if len(data) < length:
            raise self.error(f"{where} declares {length} bytes but {source} has {len(data)}")
        view = data[:length]
        self._buffers[index] = view
        return view

    def buffer_view(self, index: int, referrer: str) -> tuple[memoryview, int | None]:
        """(bytes of ``bufferViews[index]``, byteStride or None)."""
        view = self.item("bufferViews", index, referrer)
        where = f"bufferView {index}"
        buf_index = self.req_int(view, "buffer", where)
        offset = self.opt_int(view, "byteOffset", where, 0)
        length = self.req_int(view, "byteLength", where, minimum=1)
        stride = view.get("byteStride")
        if stride is not None:
            stride = self.opt_int(view, "byteStride", where, 0, minimum=4, maximum=252)
        meshopt = self.opt_dict(view, "extensions", where).get(MESHOPT)
        if isinstance(meshopt, dict):
            decoded = self._meshopt_view(index, view, meshopt, stride, length, where)
            if decoded is not None:
                return decoded, stride
        data = self.buffer(buf_index, where)
        if offset + length > len(data):
            raise self.error(f"{where} reads bytes {offset}..{offset + length} of buffer "
                             f"{buf_index} which has {len(data)}")
        return data[offset:offset + length], stride

    def _meshopt_view(self, index: int, view: dict, ext: dict, stride: int | None, length: int,
                      where: str) -> memoryview | None:
        """The decoded bytes of an EXT_meshopt_compression bufferView; None when the decoder is
        not installed but the view's own buffer holds the uncompressed fallback data."""
        if index in self._decoded_views:
            return self._decoded_views[index]
        if not gltf_meshopt.decoder_available():
            if self.has_data(self.req_int(view, "buffer", where)):
                return None
            require_codec(self.path, MESHOPT)
        decoded = gltf_meshopt.decode_view(self, ext, stride, length, where)
        self._decoded_views[index] = decoded
        return decoded

    def has_data(self, index: int) -> bool:
        """Whether ``buffers[index]`` holds bytes: it has a uri, or it is the GLB BIN chunk and
        not an EXT_meshopt_compression placeholder ("fallback" buffer without data)."""
        buf = self.item("buffers", index, f"buffer {index}")
        if "uri" in buf:
            return True
        ext = self.opt_dict(buf, "extensions", f"buffer {index}").get(MESHOPT)
        fallback = isinstance(ext, dict) and ext.get("fallback") is True
        return self.glb_bin is not None and index == 0 and not fallback
