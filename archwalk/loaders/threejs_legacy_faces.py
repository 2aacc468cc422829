"""The face stream of three.js JSON Model format 3 (``faces``: what ``THREE.JSONLoader`` of
r5x-r7x reads) -> triangles with per-corner vertex, uv and normal indices.

Each face is a type integer followed by its fields, in this order (the exporters and
JSONLoader agree on it):

=====  ===========================  =========================================================
bit    meaning                      indices that follow
=====  ===========================  =========================================================
0      quad (else triangle)         4 vertex indices (else 3); always present
1      material                     1 material index
2      face uv                      1 uv index per uv layer (never drawn by three.js)
3      face-vertex uvs              3 (4) uv indices per uv layer, layer after layer
4      face normal                  1 normal index
5      face-vertex normals          3 (4) normal indices
6      face colour                  1 colour index
7      face-vertex colours          3 (4) colour indices
=====  ===========================  =========================================================

A quad (a, b, c, d) becomes the triangles (a, b, d) and (b, c, d), as JSONLoader splits it.
The number of uv layers is the number of non-empty arrays in ``uvs`` (as JSONLoader counts
them).  Every index is checked against the array it indexes; a type with bits above 7, a
stream that ends inside a face or a non-integer is a `FaceStreamError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

QUAD, MATERIAL, FACE_UV, VERTEX_UV, FACE_NORMAL, VERTEX_NORMAL, FACE_COLOR, VERTEX_COLOR = (
    1 << b for b in range(8))
MAX_FACE_TYPE = 255
# Corners of a quad's two triangles (JSONLoader's split).
QUAD_SPLIT = np.array([[0, 1, 3], [1, 2, 3]], dtype=np.int64)


class FaceStreamError(Exception):
    """The face stream is malformed; ``str(exc)`` says where (one line)."""


@dataclass
class FaceSoup:
    """Triangles of a model, in file order.  Index arrays are int64; -1 = not given."""

    vertex: np.ndarray     # (T, 3) vertex indices
    material: np.ndarray   # (T,) material index (0 where the face names none, as three.js)
    uv: np.ndarray         # (T, 3) indices into the first uv layer, -1 = no uv
    normal: np.ndarray     # (T, 3) indices into ``normals``, -1 = no normal
    has_face_uv: bool      # bit 2 seen (read and checked, not drawn)
    has_color: bool        # bit 6 or 7 seen (read and checked, not drawn)
    extra_uv_layers: bool  # face-vertex uvs of layers after the first were given


def _record_layout(face_type: int, n_layers: int) -> dict[str, tuple[int, int]]:
    """field -> (offset after the type integer, count) for one face type."""
    corners = 4 if face_type & QUAD else 3
    layout, at = {"vertex": (0, corners)}, corners
    for bit, name, count in ((MATERIAL, "material", 1), (FACE_UV, "face_uv", n_layers),
                             (VERTEX_UV, "uv", n_layers * corners),
                             (FACE_NORMAL, "face_normal", 1),
                             (VERTEX_NORMAL, "normal", corners),
                             (FACE_COLOR, "face_color", 1),
                             (VERTEX_COLOR, "color", corners)):
        if face_type & bit:
            layout[name] = (at, count)
            at += count
    layout["length"] = (at + 1, 0)
    return layout


def _integers(faces) -> np.ndarray:
    if not isinstance(faces, list):
        raise FaceStreamError(f"'faces' must be an array of integers, not "
                              f"{type(faces).__name__}")
    if set(map(type, faces)) - {int}:  # a C-speed pass; the slow one only to name the culprit
        bad = next(i for i, x in enumerate(faces) if type(x) is not int)
        raise FaceStreamError(f"'faces' must hold integers only; item {bad} is {faces[bad]!r}")
    try:
        stream = np.fromiter(faces, dtype=np.int64, count=len(faces))
    except OverflowError:
        raise FaceStreamError("'faces' holds an integer too large for an index") from None
    return stream


def _record_starts(values: list[int], n_layers: int) -> tuple[np.ndarray, dict]:
    """Where each face starts, walking the variable-length records (on the Python list: ~10x
    faster than indexing numpy scalars; ~1 us a face)."""
    lengths = {}
    starts = []
    at, end = 0, len(values)
    while at < end:
        face_type = values[at]
        length = lengths.get(face_type)
        if length is None:
            if not 0 <= face_type <= MAX_FACE_TYPE:
                raise FaceStreamError(f"face {len(starts)} (faces[{at}]) has type {face_type}: "
                                      "bits above 7 are not defined by format 3")
            length = lengths[face_type] = _record_layout(face_type, n_layers)["length"][0]
        if at + length > end:
            raise FaceStreamError(f"the face stream ends inside face {len(starts)} (type "
                                  f"{face_type} at faces[{at}] needs {length} integers, "
                                  f"{end - at} are left)")
        starts.append(at)
        at += length
    return np.array(starts, dtype=np.int64), lengths


def _checked(values: np.ndarray, limit: int, what: str, first_face: np.ndarray) -> np.ndarray:
    bad = (values < 0) | (values >= limit)
    if bad.any():
        row = int(np.nonzero(bad.any(axis=1) if bad.ndim > 1 else bad)[0][0])
        value = int(values[row].ravel()[np.nonzero(bad[row].ravel())[0][0]]) \
            if bad.ndim > 1 else int(values[row])
        raise FaceStreamError(f"face {int(first_face[row])} refers to {what} {value}, but there "
                              f"are only {limit}")
    return values


def parse_faces(faces, n_vertices: int, n_normals: int, uv_layer_sizes: list[int],
                n_colors: int) -> FaceSoup:
    """Decode ``faces`` against the sizes of the arrays it indexes (``uv_layer_sizes``: uvs in
    each layer that JSONLoader reads, i.e. the first ``n_layers`` entries of ``uvs``)."""
    stream = _integers(faces)
    n_layers = len(uv_layer_sizes)
    starts, lengths = _record_starts(faces, n_layers)
    face_types = stream[starts] if len(starts) else np.zeros(0, dtype=np.int64)
    face_ids = np.arange(len(starts), dtype=np.int64)
    parts = []
    seen_bits = 0
    for face_type in sorted(lengths):
        mask = face_types == face_type
        seen_bits |= face_type
        parts.append(_decode_type(stream, starts[mask] + 1, face_ids[mask], face_type,
                                  n_layers, n_vertices, n_normals, uv_layer_sizes, n_colors))
    if parts:
        order = np.argsort(np.concatenate([p[0] for p in parts]), kind="stable")
        vertex, material, uv, normal = (np.concatenate([p[k] for p in parts])[order]
                                        for k in range(1, 5))
    else:
        vertex = uv = normal = np.zeros((0, 3), dtype=np.int64)
        material = np.zeros(0, dtype=np.int64)
    return FaceSoup(vertex=vertex, material=material, uv=uv, normal=normal,
                    has_face_uv=bool(seen_bits & FACE_UV) and n_layers > 0,
                    has_color=bool(seen_bits & (FACE_COLOR | VERTEX_COLOR)),
                    extra_uv_layers=bool(seen_bits & VERTEX_UV) and n_layers > 1)


def _decode_type(stream, bodies, face_ids, face_type, n_layers, n_vertices, n_normals,
                 uv_layer_sizes, n_colors):
    """(triangle sort keys, vertex, material, uv, normal) for the faces of one type, whose
    fields start at ``bodies`` (just after the type integer)."""
    layout = _record_layout(face_type, n_layers)
    corners = layout["vertex"][1]

    def field(name, count=None, skip=0):
        at, n = layout[name]
        n = n if count is None else count
        return stream[(bodies + at + skip)[:, None] + np.arange(n)]

    vertex = _checked(field("vertex"), n_vertices, "vertex", face_ids)
    faces = len(bodies)
    material = field("material")[:, 0] if "material" in layout else np.zeros(faces, np.int64)
    uv = np.full((faces, corners), -1, dtype=np.int64)
    normal = np.full((faces, corners), -1, dtype=np.int64)
    if "face_uv" in layout:
        for layer in range(n_layers):
            _checked(field("face_uv", 1, layer), uv_layer_sizes[layer], f"uv (layer {layer})",
                     face_ids)
    if "uv" in layout:
        for layer in range(n_layers):
            values = _checked(field("uv", corners, layer * corners), uv_layer_sizes[layer],
                              f"uv (layer {layer})", face_ids)
            if layer == 0:
                uv = values
    if "face_normal" in layout:
        normal = np.repeat(_checked(field("face_normal"), n_normals, "normal", face_ids),
                           corners, axis=1)
    if "normal" in layout:  # per-corner normals win over the face normal, as in three.js
        normal = _checked(field("normal"), n_normals, "normal", face_ids)
    for name in ("face_color", "color"):
        if name in layout:
            _checked(field(name), n_colors, "colour", face_ids)
    if corners == 4:
        keys = (face_ids[:, None] * 2 + np.arange(2)).ravel()
        split = lambda a: a[:, QUAD_SPLIT].reshape(-1, 3)  # noqa: E731
        return keys, split(vertex), np.repeat(material, 2), split(uv), split(normal)
    return face_ids * 2, vertex, material, uv, normal
