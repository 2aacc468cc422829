"""glTF accessors: typed, strided, optionally sparse views of bufferViews, read with numpy.

Every byte range is checked against the bufferView before an array is made, so a file that
claims more data than it has gets an `InputError` naming the accessor and the ranges, and a
header claim never makes us allocate memory the file does not back (except the zero-filled base
of a sparse accessor without a bufferView, which is capped at `MAX_VIRTUAL_BYTES`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.loaders.gltf_container import GltfDocument

# componentType -> (numpy dtype, glTF name)
COMPONENTS = {
    5120: (np.dtype("i1"), "BYTE"),
    5121: (np.dtype("u1"), "UNSIGNED_BYTE"),
    5122: (np.dtype("<i2"), "SHORT"),
    5123: (np.dtype("<u2"), "UNSIGNED_SHORT"),
    5125: (np.dtype("<u4"), "UNSIGNED_INT"),
    5126: (np.dtype("<f4"), "FLOAT"),
}
TYPES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Zero-filled sparse accessors (no bufferView) larger than this are refused: the count is only
# a claim in the JSON, not backed by bytes in the file.
MAX_VIRTUAL_BYTES = 256 * 1024 * 1024


@dataclass
class Accessor:
    data: np.ndarray        # (count, components) in the file's component dtype (read-only view)
    component_type: int
    type: str
    normalized: bool

    @property
    def component_name(self) -> str:
        return COMPONENTS[self.component_type][1]

    def as_float64(self, dtype=np.float64) -> np.ndarray:
        """The values as a new float64 (or ``dtype``) array, applying the glTF ``normalized``
        mapping for integers."""
        out = self.data.astype(dtype)
        if self.normalized and self.component_type != 5126:
            info = np.iinfo(self.data.dtype)
            out /= float(info.max)
            if info.min < 0:  # signed: -128 and -127 both map to -1
                np.maximum(out, -1.0, out=out)
        return out


class AccessorReader:
    """Reads and caches accessors of one document."""

    def __init__(self, doc: GltfDocument):
        self.doc = doc
        self._cache: dict[int, Accessor] = {}

    def read(self, index: int, referrer: str) -> Accessor:
        if index in self._cache:
            return self._cache[index]
        acc = self.doc.item("accessors", index, referrer)
        where = f"accessor {index}"
        ctype, atype, count, normalized = self.header(index, referrer)
        dtype, ncomp = COMPONENTS[ctype][0], TYPES[atype]
        doc = self.doc
        offset = doc.opt_int(acc, "byteOffset", where, 0)
        if "bufferView" in acc:
            view_index = doc.req_int(acc, "bufferView", where)
            data = self._strided(view_index, offset, dtype, count, ncomp, where)
        else:
            nbytes = count * ncomp * dtype.itemsize
            if nbytes > MAX_VIRTUAL_BYTES:
                raise doc.error(f"{where} has no bufferView and claims {count} elements "
                                f"({nbytes} bytes); refusing to allocate that much")
            data = np.zeros((count, ncomp), dtype)
        if "sparse" in acc:
            data = self._apply_sparse(acc["sparse"], data, dtype, count, ncomp, where)
        result = Accessor(data, ctype, atype, normalized)
        self._cache[index] = result
        return result

    def header(self, index: int, referrer: str) -> tuple[int, str, int, bool]:
        """(componentType, type, count, normalized) of an accessor, checked, without reading
        its data (a Draco-compressed primitive's accessors have none)."""
        doc = self.doc
        acc = doc.item("accessors", index, referrer)
        where = f"accessor {index}"
        ctype = doc.req_int(acc, "componentType", where)
        if ctype not in COMPONENTS:
            raise doc.error(f"{where}: unknown componentType {ctype} (glTF 2.0 allows "
                            f"{', '.join(str(c) for c in COMPONENTS)})")
        atype = acc.get("type")
        if not isinstance(atype, str) or atype not in TYPES:
            raise doc.error(f"{where}: 'type' must be one of {', '.join(TYPES)}, not {atype!r}")
        if atype.startswith("MAT"):
            # Matrices only appear in skins and instancing, which are not read as geometry.
            raise doc.error(f"{where}: matrix accessors ({atype}) cannot be used here")
        count = doc.req_int(acc, "count", where, minimum=1)
        normalized = acc.get("normalized", False)
        if not isinstance(normalized, bool):
            raise doc.error(f"{where}: 'normalized' must be true or false")
        if normalized and ctype in (5125, 5126):
            raise doc.error(f"{where}: 'normalized' is not allowed with {COMPONENTS[ctype][1]}")
        return ctype, atype, count, normalized

    def _strided(self, view_index: int, offset: int, dtype: np.dtype, count: int, ncomp: int,
                 where: str) -> np.ndarray:
        doc = self.doc
        view, stride = doc.buffer_view(view_index, where)
        elem = dtype.itemsize * ncomp
        if stride is None:
            stride = elem
        elif stride < elem:
            raise doc.error(f"{where}: bufferView {view_index} byteStride {stride} is smaller "
                            f"than the element size {elem}")
        end = offset + stride * (count - 1) + elem
        if end > len(view):
            raise doc.error(f"{where} reads bytes {offset}..{end} of bufferView {view_index} "
                            f"which has {len(view)}")
        if stride == elem:
            flat = np.frombuffer(view, dtype=dtype, count=count * ncomp, offset=offset)
            return flat.reshape(count, ncomp)
        return np.ndarray((count, ncomp), dtype=dtype, buffer=view, offset=offset,
                          strides=(stride, dtype.itemsize))

    def _tight(self, part: dict, dtype: np.dtype, count: int, ncomp: int, where: str) -> np.ndarray:
        """A tightly packed array from a sparse ``indices`` or ``values`` object."""
        doc = self.doc
        view_index = doc.req_int(part, "bufferView", where)
        offset = doc.opt_int(part, "byteOffset", where, 0)
        view, _ = doc.buffer_view(view_index, where)
        end = offset + count * ncomp * dtype.itemsize
        if end > len(view):
            raise doc.error(f"{where} reads bytes {offset}..{end} of bufferView {view_index} "
                            f"which has {len(view)}")
        return np.frombuffer(view, dtype=dtype, count=count * ncomp, offset=offset).reshape(
            count, ncomp)

    def _apply_sparse(self, sparse, base: np.ndarray, dtype: np.dtype, count: int, ncomp: int,
                      where: str) -> np.ndarray:
        doc = self.doc
        if not isinstance(sparse, dict):
            raise doc.error(f"{where}: 'sparse' must be a JSON object")
        swhere = f"{where} sparse"
        n = doc.req_int(sparse, "count", swhere, minimum=1)
        if n > count:
            raise doc.error(f"{swhere}: count {n} is larger than the accessor's count {count}")
        indices = sparse.get("indices")
        values = sparse.get("values")
        if not isinstance(indices, dict) or not isinstance(values, dict):
            raise doc.error(f"{swhere}: missing required field 'indices' or 'values'")
        ictype = doc.req_int(indices, "componentType", f"{swhere} indices")
        if ictype not in (5121, 5123, 5125):
            raise doc.error(f"{swhere} indices: componentType {ictype} is not UNSIGNED_BYTE, "
                            "UNSIGNED_SHORT or UNSIGNED_INT")
        idx = self._tight(indices, COMPONENTS[ictype][0], n, 1, f"{swhere} indices")[:, 0]
        if int(idx.max()) >= count:
            raise doc.error(f"{swhere}: index {int(idx.max())} >= the accessor's count {count}")
        vals = self._tight(values, dtype, n, ncomp, f"{swhere} values")
        out = np.array(base, copy=True)
        out[idx.astype(np.int64)] = vals
        return out
