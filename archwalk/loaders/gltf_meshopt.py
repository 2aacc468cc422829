"""EXT_meshopt_compression: bufferViews whose bytes are stored compressed by meshoptimizer's
codecs, decoded with the ``meshopt`` package (optional extra ``archwalk[meshopt]``).

The extension object names the compressed bytes (``buffer``, ``byteOffset``, ``byteLength``) and
the decoded layout (``count`` elements of ``byteStride`` bytes, ``mode`` ATTRIBUTES / TRIANGLES /
INDICES, ``filter`` NONE / OCTAHEDRAL / QUATERNION / EXPONENTIAL).  Every rule of the
extension's spec is checked before decoding, and the first byte of the stream is checked against
the mode's header, so a malformed view gets a precise one-line `InputError`; the decoded bytes
then replace the bufferView's and are read by the accessors like any other view.
"""

from __future__ import annotations

import numpy as np

from archwalk.loaders.gltf_codecs import MESHOPT, codec_module

# ``doc`` below is the `archwalk.loaders.gltf_container.GltfDocument` being read (not imported:
# the container calls this module when it reads a bufferView).

MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")
# First byte of each mode's stream: 0xa0 | version (vertex codec versions 0 and 1), 0xe0 |
# version (index codec 0 and 1), 0xd1 (index sequence version 1).
HEADERS = {"ATTRIBUTES": (0xA0, 0xA1), "TRIANGLES": (0xE0, 0xE1), "INDICES": (0xD1,)}
# The most elements a stream of N bytes can hold, so that a lying ``count`` is refused before
# the decoder allocates its output: an attribute block of up to 256 elements needs at least
# byteStride / 4 control bytes (version 1; version 0 needs more), a triangle at least one code
# byte, an index at least one varint byte.
MAX_DECODED_PER_BYTE = {"ATTRIBUTES": 1024, "TRIANGLES": 3 * 4, "INDICES": 4}
# A decoded view larger than this is refused: ``count`` is only a claim of the JSON, and the
# decoder allocates the output before it finds out that the stream is too short.
MAX_DECODED_BYTES = 1 << 30


def decoder_available() -> bool:
    return codec_module(MESHOPT) is not None


def decode_view(doc, ext: dict, view_stride: int | None, view_length: int,
                where: str) -> memoryview:
    """The ``count * byteStride`` decoded bytes of a bufferView with the extension ``ext``.
    ``view_stride`` and ``view_length`` are the bufferView's own byteStride and byteLength."""
    ewhere = f"{where} {MESHOPT}"
    mode, filter_, count, stride = _layout(doc, ext, view_stride, view_length, ewhere)
    data = _compressed(doc, ext, ewhere)
    if count * stride > MAX_DECODED_PER_BYTE[mode] * len(data):
        raise doc.error(f"{ewhere}: {len(data)} compressed bytes cannot hold {count} elements "
                        f"of {stride} bytes ({mode}): the count is wrong or the data truncated")
    header = HEADERS[mode]
    if data[0] not in header:
        expected = " or ".join(f"0x{h:02x}" for h in header)
        raise doc.error(f"{ewhere}: the {mode} stream starts with byte 0x{data[0]:02x}, not "
                        f"{expected}: it is not meshopt data, or is damaged")
    meshopt = codec_module(MESHOPT)
    try:
        decoded = meshopt.decode_gltf_buffer(data, count, stride, mode,
                                             None if filter_ == "NONE" else filter_)
    except (ValueError, RuntimeError):
        raise doc.error(f"{ewhere}: the compressed data ({len(data)} bytes) does not decode to "
                        f"{count} elements of {stride} bytes ({mode}): it is truncated or "
                        "damaged") from None
    flat = np.ascontiguousarray(decoded).view(np.uint8).reshape(-1)
    if len(flat) != count * stride:
        raise doc.error(f"{ewhere}: decoded {len(flat)} bytes instead of {count * stride}")
    return memoryview(flat)


def _layout(doc, ext: dict, view_stride: int | None, view_length: int,
            where: str) -> tuple[str, str, int, int]:
    """(mode, filter, count, byteStride), checked against the rules of the extension's spec."""
    mode = ext.get("mode")
    if mode not in MODES:
        raise doc.error(f"{where}: 'mode' must be one of {', '.join(MODES)}, not {mode!r}")
    filter_ = ext.get("filter", "NONE")
    if filter_ not in FILTERS:
        raise doc.error(f"{where}: 'filter' must be one of {', '.join(FILTERS)}, not "
                        f"{filter_!r}")
    count = doc.req_int(ext, "count", where, minimum=1)
    stride = doc.req_int(ext, "byteStride", where, minimum=1)
    if view_stride is not None and view_stride != stride:
        raise doc.error(f"{where}: byteStride {stride} does not match the bufferView's "
                        f"byteStride {view_stride}")
    if mode == "ATTRIBUTES" and (stride % 4 or stride > 256):
        raise doc.error(f"{where}: ATTRIBUTES need a byteStride divisible by 4 and at most "
                        f"256, not {stride}")
    if mode != "ATTRIBUTES":
        if stride not in (2, 4):
            raise doc.error(f"{where}: {mode} need a byteStride of 2 or 4, not {stride}")
        if filter_ != "NONE":
            raise doc.error(f"{where}: {mode} allow no filter, not {filter_}")
        if mode == "TRIANGLES" and count % 3:
            raise doc.error(f"{where}: TRIANGLES need a count divisible by 3, not {count}")
    allowed = {"OCTAHEDRAL": (4, 8), "QUATERNION": (8,)}.get(filter_)
    if allowed is not None and stride not in allowed:
        raise doc.error(f"{where}: the {filter_} filter needs a byteStride of "
                        f"{' or '.join(map(str, allowed))}, not {stride}")
    if count * stride != view_length:
        raise doc.error(f"{where}: count {count} times byteStride {stride} is "
                        f"{count * stride} bytes, but the bufferView's byteLength is "
                        f"{view_length}")
    if count * stride > MAX_DECODED_BYTES:
        raise doc.error(f"{where}: decodes to {count * stride} bytes, more than the "
                        f"{MAX_DECODED_BYTES} allowed for one bufferView")
    return mode, filter_, count, stride


def _compressed(doc, ext: dict, where: str) -> bytes:
    """The compressed bytes that ``ext`` names."""
    buf_index = doc.req_int(ext, "buffer", where)
    offset = doc.opt_int(ext, "byteOffset", where, 0)
    length = doc.req_int(ext, "byteLength", where, minimum=1)
    data = doc.buffer(buf_index, where)
    if offset + length > len(data):
        raise doc.error(f"{where} reads bytes {offset}..{offset + length} of buffer "
                        f"{buf_index} which has {len(data)}")
    return bytes(data[offset:offset + length])
