"""glTF mesh primitives -> triangle lists in the mesh's own (local) frame.

Triangles (mode 4), strips (5) and fans (6) become (M, 3) index arrays, validated against the
vertex count; points and lines are skipped with a warning.  A primitive that uses only part of a
shared vertex array keeps only the vertices it uses, so instancing one big accessor from many
primitives does not copy it many times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.loaders.gltf_accessors import Accessor, AccessorReader
from archwalk.loaders.gltf_codecs import DRACO, codec_module, require_codec
from archwalk.loaders.gltf_container import GltfDocument
from archwalk.loaders.gltf_draco import decode_primitive

MODE_NAMES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
              5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
INDEX_TYPES = (5121, 5123, 5125)
# Instancing (EXT_mesh_gpu_instancing, three.js InstancedMesh) copies every vertex per instance:
# more vertices than this in one primitive are refused instead of exhausting memory.
MAX_INSTANCED_VERTICES = 1 << 25  # 33M vertices: ~0.8 GB of float64 positions
# All primitives of a file together, counting a mesh once per node (object) that uses it: a
# 500 kB file whose 30000 nodes reuse one 3000-vertex mesh would otherwise expand to 9e7
# vertices (gigabytes) before anything could refuse it.
MAX_SCENE_VERTICES = 1 << 25


@dataclass
class LocalPrimitive:
    positions: np.ndarray          # (N, 3) float64, mesh frame
    normals: np.ndarray | None     # (N, 3) float32, mesh frame
    uvs: np.ndarray | None         # (N, 2) float32, glTF convention
    indices: np.ndarray            # (M, 3) uint32, counter-clockwise in the mesh frame
    material: int | None           # glTF material index, None = the default material


class MeshReader:
    """Decodes and caches the primitives of each mesh (a mesh may be used by many nodes)."""

    def __init__(self, doc: GltfDocument, accessors: AccessorReader, texcoord_sets: list[int],
                 uv_transforms: list[np.ndarray | None]):
        self.doc = doc
        self.accessors = accessors
        self.texcoord_sets = texcoord_sets
        self.uv_transforms = uv_transforms
        self.quantized = doc.extension_used("KHR_mesh_quantization")
        self._cache: dict[int, list[LocalPrimitive]] = {}
        # Vertices decoded so far: every primitive gets its own copy, even of a shared accessor.
        self._decoded_vertices = 0

    def primitives(self, mesh_index: int, referrer: str) -> list[LocalPrimitive]:
        if mesh_index in self._cache:
            return self._cache[mesh_index]
        doc = self.doc
        mesh = doc.item("meshes", mesh_index, referrer)
        prims = mesh.get("primitives")
        if not isinstance(prims, list) or not prims:
            raise doc.error(f"mesh {mesh_index}: missing required field 'primitives' "
                            "(a non-empty array)")
        out = []
        for p, prim in enumerate(prims):
            where = f"mesh {mesh_index} primitive {p}"
            if not isinstance(prim, dict):
                raise doc.error(f"{where} must be a JSON object")
            local = self._primitive(prim, where)
            if local is not None and len(local.indices):
                self._decoded_vertices += len(local.positions)
                if self._decoded_vertices > MAX_SCENE_VERTICES:
                    raise doc.error(f"{where}: the primitives hold more than "
                                    f"{MAX_SCENE_VERTICES} vertices in all (accessors reused by "
                                    "many primitives), more than archwalk can hold")
                out.append(local)
        self._cache[mesh_index] = out
        return out

    # --- attributes ---------------------------------------------------------------------------
    def _attribute(self, attrs: dict, name: str, where: str,
                   decoded: dict[str, Accessor]) -> Accessor:
        if name in decoded:  # from the primitive's Draco stream
            return decoded[name]
        return self.accessors.read(self.doc.req_int(attrs, name, f"{where} attributes"),
                                   f"{where} attribute {name}")

    def _positions(self, acc: Accessor, where: str) -> np.ndarray:
        ok_int = self.quantized and acc.component_type != 5125
        if acc.type != "VEC3" or not (acc.component_type == 5126 or ok_int):
            hint = "" if self.quantized else " (integer positions need KHR_mesh_quantization)"
            raise self.doc.error(f"{where}: POSITION must be a VEC3 of FLOAT, not {acc.type} of "
                                 f"{acc.component_name}{hint}")
        return acc.as_float64()

    def _normals(self, acc: Accessor, where: str) -> np.ndarray | None:
        ok_int = self.quantized and acc.normalized and acc.component_type in (5120, 5122)
        if acc.type != "VEC3" or not (acc.component_type == 5126 or ok_int):
            self.doc.warn(f"{where}: NORMAL is {acc.type} of {acc.component_name}, not a VEC3 of "
                          "FLOAT; normals are recomputed")
            return None
        return acc.as_float64(np.float32)

    def _uvs(self, acc: Accessor, name: str, where: str) -> np.ndarray | None:
        core_int = acc.normalized and acc.component_type in (5121, 5123)
        ok_int = self.quantized and acc.component_type != 5125
        if acc.type != "VEC2" or not (acc.component_type == 5126 or core_int or ok_int):
            self.doc.warn(f"{where}: {name} is {acc.type} of {acc.component_name}, not a VEC2 of "
                          "FLOAT; texture coordinates are ignored")
            return None
        return acc.as_float64(np.float32)

    # --- one primitive ------------------------------------------------------------------------
    def _primitive(self, prim: dict, where: str) -> LocalPrimitive | None:
        doc = self.doc
        mode = doc.opt_int(prim, "mode", where, 4, maximum=6)
        if mode < 4:
            doc.warn(f"{where}: {MODE_NAMES[mode]} primitives are not drawn (only triangles)")
            return None
        attrs = doc.opt_dict(prim, "attributes", where)
        material = prim.get("material")
        if material is not None:
            doc.item("materials", material, where)  # validates the index
        if "POSITION" not in attrs:
            doc.warn(f"{where} has no POSITION attribute and is skipped")
            return None
        decoded, decoded_indices = {}, None
        draco = doc.opt_dict(prim, "extensions", where).get(DRACO)
        if isinstance(draco, dict) and self._use_draco(prim, attrs, draco, where):
            decoded, decoded_indices = decode_primitive(doc, self.accessors, prim, draco, where)
            mode = 4  # the Draco stream holds a triangle list, whatever the primitive's mode
        positions = self._positions(self._attribute(attrs, "POSITION", where, decoded), where)
        count = len(positions)
        normals = uvs = None
        if "NORMAL" in attrs:
            normals = self._normals(self._checked(attrs, "NORMAL", count, where, decoded), where)
        texcoord = self.texcoord_sets[material] if material is not None else 0
        uv_name = f"TEXCOORD_{texcoord}"
        if uv_name in attrs:
            uvs = self._uvs(self._checked(attrs, uv_name, count, where, decoded), uv_name, where)
            transform = self.uv_transforms[material] if material is not None else None
            if uvs is not None and transform is not None:
                uvs = rows_times(uvs, transform[:2, :2]) + transform[:2, 2].astype(np.float32)
        indices = self._triangles(prim, mode, count, where, decoded_indices)
        if len(indices):
            indices, positions, normals, uvs = compact_vertices(indices, positions, normals, uvs)
        return LocalPrimitive(positions, normals, uvs, indices, material)

    def _use_draco(self, prim: dict, attrs: dict, draco: dict, where: str) -> bool:
        """Whether to decode the primitive's Draco stream: always when DracoPy is installed;
        without it, the primitive is read from its uncompressed accessors if the file has them
        (the extension is not required and every accessor has a bufferView), else refused."""
        if codec_module(DRACO) is not None:
            return True
        doc = self.doc
        used = [attrs.get(name) for name in doc.opt_dict(draco, "attributes", where)]
        for index in used + [prim.get("indices")]:
            if index is not None and "bufferView" not in doc.item("accessors", index, where):
                require_codec(doc.path, DRACO)
        if doc.extension_required(DRACO):
            require_codec(doc.path, DRACO)
        return False

    def _checked(self, attrs: dict, name: str, count: int, where: str,
                 decoded: dict[str, Accessor]) -> Accessor:
        acc = self._attribute(attrs, name, where, decoded)
        if len(acc.data) != count:
            raise self.doc.error(f"{where}: {name} has {len(acc.data)} elements but POSITION has "
                                 f"{count}")
        return acc

    def _triangles(self, prim: dict, mode: int, count: int, where: str,
                   decoded: Accessor | None) -> np.ndarray:
        doc = self.doc
        if decoded is not None or "indices" in prim:
            index = doc.req_int(prim, "indices", where) if decoded is None else "(Draco stream)"
            acc = decoded or self.accessors.read(index, f"{where} indices")
            if acc.type != "SCALAR" or acc.component_type not in INDEX_TYPES or acc.normalized:
                raise doc.error(f"{where}: indices accessor {index} is {acc.type} of "
                                f"{acc.component_name}; indices must be a SCALAR of "
                                "UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT")
            idx = acc.data[:, 0]
            top = int(idx.max())
            if top >= count:
                at = int(np.argmax(idx >= count))
                raise doc.error(f"{where}: index {int(idx[at])} (at position {at} of accessor "
                                f"{index}) >= vertex count {count}")
            idx = idx.astype(np.uint32, copy=False)
        else:
            idx = np.arange(count, dtype=np.uint32)
        n = len(idx)
        if mode == 4:
            if n % 3:
                doc.warn(f"{where}: {n} indices is not a multiple of 3; the last {n % 3} "
                         "are ignored")
            return np.ascontiguousarray(idx[: n - n % 3].reshape(-1, 3))
        if n < 3:
            return np.zeros((0, 3), np.uint32)
        if mode == 5:
            # Strip triangle i is (i, i+1, i+2), with odd ones swapped to keep the winding.
            i = np.arange(n - 2)
            odd = i & 1
            tris = np.stack([idx[i], idx[i + 1 + odd], idx[i + 2 - odd]], axis=1)
        else:
            tris = np.stack([idx[1:-1], idx[2:], np.full(n - 2, idx[0], np.uint32)], axis=1)
        # Strips are often stitched with repeated indices: drop those zero-area triangles.
        keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
        return np.ascontiguousarray(tris[keep], dtype=np.uint32)


def compact_vertices(indices, positions, normals, uvs):
    """Keep only the vertices the triangles use (renumbering the indices)."""
    used = np.zeros(len(positions), dtype=bool)
    used[indices.ravel()] = True
    if used.all():
        return indices, positions, normals, uvs
    remap = (np.cumsum(used, dtype=np.int64) - 1).astype(np.uint32)
    indices = remap[indices]
    positions = positions[used]
    normals = normals[used] if normals is not None else None
    uvs = uvs[used] if uvs is not None else None
    return indices, positions, normals, uvs


def rows_times(rows: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``rows @ m.T`` for (N, D) rows and a small (D', D) matrix, without BLAS: OpenBLAS's
    threads stall when the cores are busy (a 250k x 3 matmul measured 1 ms idle, up to 300 ms
    while other processes ran); einsum's own loop takes a steady ~3.5 ms."""
    return np.einsum("ij,kj->ik", rows, m.astype(rows.dtype))


def transform_geometry(positions: np.ndarray, normals: np.ndarray | None, indices: np.ndarray,
                       worlds: np.ndarray, flip: bool = False):
    """Apply each 4x4 of ``worlds`` ((K, 4, 4) float64, or one (4, 4)) to a triangle list and
    concatenate the K copies (K > 1: instancing).  Returns fresh (positions float64 (K*N, 3),
    normals float32 or None, indices uint32 (K*M, 3)).

    Normals use the inverse transpose and are renormalised (None if a matrix is singular).  A
    copy whose matrix mirrors (negative determinant) has its winding reversed so that front
    faces stay counter-clockwise; ``flip`` reverses all of them once more (three.js BackSide).
    Callers check ``K * N`` against `MAX_INSTANCED_VERTICES` first.
    """
    worlds = np.asarray(worlds, dtype=np.float64).reshape(-1, 4, 4)
    k, n = len(worlds), len(positions)
    m3, t = worlds[:, :3, :3], worlds[:, :3, 3]
    det = np.linalg.det(m3)
    if k == 1:
        out_pos = rows_times(positions, m3[0])
        out_pos += t[0]
    else:
        out_pos = (np.einsum("kij,nj->kni", m3, positions) + t[:, None, :]).reshape(-1, 3)
    out_n = None
    if normals is not None and np.all(np.abs(det) > 1e-300):
        inv = np.linalg.inv(m3).astype(np.float32)  # n' = inv(M)^T n, i.e. row n @ inv(M)
        if k == 1:
            out_n = rows_times(normals, inv[0].T)
        else:
            out_n = np.einsum("nj,kji->kni", normals, inv).reshape(-1, 3)
        length = np.sqrt(np.einsum("ij,ij->i", out_n, out_n))
        np.divide(out_n, length[:, None], out=out_n, where=length[:, None] > 0)
    reverse = (det < 0) != flip
    if k == 1:
        out_i = indices[:, ::-1] if reverse[0] else indices
        return out_pos, out_n, np.array(out_i, dtype=np.uint32, order="C", copy=True)
    tris = np.broadcast_to(indices.astype(np.uint32), (k,) + indices.shape).copy()
    tris[reverse] = tris[reverse][:, :, ::-1]
    tris += (np.arange(k, dtype=np.uint32) * np.uint32(n))[:, None, None]
    return out_pos, out_n, tris.reshape(-1, 3)
