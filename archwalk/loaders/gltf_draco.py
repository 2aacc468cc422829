"""KHR_draco_mesh_compression: a primitive whose vertices and triangles are one Draco stream,
decoded with DracoPy (optional extra ``archwalk[draco]``).

The extension object names the stream's bufferView and maps glTF attribute names to Draco
attribute ids (``{"POSITION": 0, "NORMAL": 1}``).  The primitive's own accessors (without
bufferViews) still give each attribute's componentType, type and count: the decoded arrays are
checked against them and become `Accessor` objects that the mesh reader uses in their place.
Draco dequantises what it quantised, so positions come back within ``extent / 2**bits`` of the
original.
"""

from __future__ import annotations

import numpy as np

from archwalk.loaders.gltf_accessors import COMPONENTS, TYPES, Accessor, AccessorReader
from archwalk.loaders.gltf_codecs import DRACO, require_codec
from archwalk.loaders.gltf_container import GltfDocument


def decode_primitive(doc: GltfDocument, accessors: AccessorReader, prim: dict, ext: dict,
                     where: str) -> tuple[dict[str, Accessor], Accessor]:
    """({glTF attribute name: decoded accessor}, decoded triangle indices) of a primitive with
    the Draco extension object ``ext``."""
    ewhere = f"{where} {DRACO}"
    draco = require_codec(doc.path, DRACO)
    view_index = doc.req_int(ext, "bufferView", ewhere)
    ids = doc.opt_dict(ext, "attributes", ewhere)
    data = bytes(doc.buffer_view(view_index, ewhere)[0])
    try:
        mesh = draco.decode(data)
    except Exception:  # DracoPy raises bare Exception subclasses and ValueError for bad bytes
        raise doc.error(f"{ewhere}: bufferView {view_index} ({len(data)} bytes) is not a "
                        "valid Draco mesh: it is truncated or damaged") from None
    faces = getattr(mesh, "faces", None)
    if faces is None:
        raise doc.error(f"{ewhere}: bufferView {view_index} holds a Draco point cloud, not a "
                        "triangle mesh")
    attrs = doc.opt_dict(prim, "attributes", where)
    decoded = {}
    for name, draco_id in ids.items():
        if name not in attrs:
            continue  # the spec lets the stream hold attributes the primitive does not use
        decoded[name] = _attribute(doc, accessors, mesh, name, draco_id, attrs, where)
    triangles = np.ascontiguousarray(np.asarray(faces).reshape(-1, 1), dtype=np.uint32)
    if not len(triangles):
        raise doc.error(f"{ewhere}: the Draco mesh in bufferView {view_index} has no triangles")
    if "indices" in prim:
        count = accessors.header(doc.req_int(prim, "indices", where), f"{where} indices")[2]
        if count != len(triangles):
            raise doc.error(f"{ewhere}: the Draco mesh has {len(triangles)} indices but the "
                            f"indices accessor says {count}")
    return decoded, Accessor(triangles, 5125, "SCALAR", False)


def _attribute(doc: GltfDocument, accessors: AccessorReader, mesh, name: str, draco_id,
               attrs: dict, where: str) -> Accessor:
    ewhere = f"{where} {DRACO}"
    if not isinstance(draco_id, int) or isinstance(draco_id, bool) or draco_id < 0:
        raise doc.error(f"{ewhere}: attribute {name} must name a Draco attribute id (an "
                        f"integer >= 0), not {draco_id!r}")
    index = doc.req_int(attrs, name, f"{where} attributes")
    ctype, atype, count, normalized = accessors.header(index, f"{where} attribute {name}")
    found = mesh.get_attribute_by_unique_id(draco_id)
    if found is None:
        raise doc.error(f"{ewhere}: attribute {name} names Draco attribute {draco_id}, which "
                        "the Draco mesh does not have")
    values = np.asarray(found["data"])
    values = values.reshape(len(values), -1)
    ncomp = TYPES[atype]
    if values.shape != (count, ncomp):
        raise doc.error(f"{ewhere}: Draco attribute {draco_id} ({name}) holds "
                        f"{values.shape[0]} x {values.shape[1]} values but accessor {index} "
                        f"says {count} x {ncomp}")
    dtype = COMPONENTS[ctype][0]
    if values.dtype.kind == "f" and dtype.kind != "f":
        raise doc.error(f"{ewhere}: Draco attribute {draco_id} ({name}) holds floats but "
                        f"accessor {index} is {COMPONENTS[ctype][1]}")
    return Accessor(np.ascontiguousarray(values, dtype=dtype), ctype, atype, normalized)
