"""glTF 2.0 reader (.gltf with external or embedded data, and binary .glb): our own parser on
json + struct + numpy, so that every malformed file gets a precise one-line `InputError`.

What is read
* The node hierarchy of ``scenes[scene]`` (default scene 0; all root nodes when the file has no
  scenes), with ``matrix`` or ``translation``/``rotation``/``scale``.  Nodes must form trees: a
  node that is the child of two nodes, or a cycle, is refused.
* Each node with a mesh becomes one `RawObject` named by the node's name, else the mesh's name,
  else ``node_<i>``; names are made unique by appending ``.1``, ``.2``...  Nodes without a mesh
  but with a name (``spawn``, ``Camera``) are kept as objects with no primitives, for their
  ``world_transform``.
* Primitives of mode TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN, indexed or not; POSITION,
  NORMAL and the TEXCOORD_n set that the material's base colour texture uses.  All accessor
  component types, the ``normalized`` flag, byteStride, sparse accessors, KHR_mesh_quantization.
* Positions are float64 with the node's world transform applied (glTF is metres, +Y up);
  normals use the inverse transpose and are renormalised; a mirroring transform (negative
  determinant) reverses the triangle winding so that front faces stay counter-clockwise.
* EXT_mesh_gpu_instancing: every instance becomes a primitive of the node's object, its
  transform baked in.  Copies of one mesh primitive (several nodes using the mesh, or several
  instances) carry ``RawPrimitive.instance_key`` = (mesh, primitive) and their world matrix,
  which the normaliser turns into `archwalk.scene.InstanceGroup`s (drawn instanced).
* Materials: see `archwalk.loaders.gltf_materials`; a KHR_texture_transform on the base
  colour texture is baked into that primitive's uvs.
* Compressed geometry with optional decoders (`archwalk.loaders.gltf_codecs`):
  KHR_draco_mesh_compression (`gltf_draco`, DracoPy) and EXT_meshopt_compression
  (`gltf_meshopt`, the meshopt package).  Without the decoder a file that needs it is refused
  with the install command; one that also holds the uncompressed data reads that.

What is not read: skins and morph targets (the rest pose is shown), points and lines (skipped
with a warning), cameras and lights (their named nodes are kept).

URIs (buffers and images; see `archwalk.loaders.gltf_uri`): ``data:`` URIs are decoded; http(s)
and other schemes are never fetched; relative paths are read only inside the model's folder —
absolute paths and paths leaving it through ``..`` are refused.  A buffer that cannot be read
stops the load with an `InputError` naming it; an image that cannot be read is a warning and
the material keeps its base colour (``Material.missing_texture``).
"""

from __future__ import annotations

import os

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf_accessors import AccessorReader
from archwalk.loaders.gltf_container import GltfDocument
from archwalk.loaders.gltf_materials import MaterialReader
from archwalk.loaders.gltf_mesh import (MAX_INSTANCED_VERTICES, MAX_SCENE_VERTICES,
                                        LocalPrimitive, MeshReader, transform_geometry)
from archwalk.loaders.normals import prefetch_compiled
from archwalk.loaders.raw import Progress, RawObject, RawPrimitive, RawScene
from archwalk.scene import Material

MAX_FILE_BYTES = 4 * 1024 * 1024 * 1024


def read(path: str, progress: Progress = None) -> RawScene:
    """Read a .gltf or .glb file into a `RawScene` (metres, +Y up, file frame)."""
    # Huge numbers in a file overflow to inf; the normaliser reports non-finite positions.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _read(path, progress)


def _read(path: str, progress: Progress) -> RawScene:
    _report(progress, 0.0, "reading glTF")
    doc = GltfDocument(path, _read_file(path))
    # numba's import and the normals kernels' load, where the normaliser will want them, run
    # beside the reading of the accessors
    prefetch_compiled(triangles_without_normals(doc.json))
    _report(progress, 0.05, "reading materials")
    materials_reader = MaterialReader(doc)
    materials = materials_reader.read_all()
    accessors = AccessorReader(doc)
    meshes = MeshReader(doc, accessors, materials_reader.texcoord_sets,
                        materials_reader.uv_transforms)
    order = _scene_nodes(doc)
    _check_scene_size(doc, accessors, meshes, order)
    objects: list[RawObject] = []
    names: set[str] = set()
    uses = _mesh_uses(doc, order)
    default_material: list[int] = []  # index of the default material once one is needed
    for k, (node_index, world) in enumerate(order):
        node = doc.json["nodes"][node_index]
        where = f"node {node_index}"
        name = node.get("name") if isinstance(node.get("name"), str) else ""
        if "mesh" not in node:
            if name:
                objects.append(RawObject(unique_name(name, names), [], world))
            continue
        mesh_index = doc.req_int(node, "mesh", where)
        locals_ = meshes.primitives(mesh_index, where)
        if not name:
            mesh_name = doc.json["meshes"][mesh_index].get("name")
            name = mesh_name if isinstance(mesh_name, str) and mesh_name else f"node_{node_index}"
        if "skin" in node:
            doc.warn(f"node '{name}': skinning is not supported; the mesh is shown in its "
                     "rest pose")
        vertices = sum(len(local.positions) for local in locals_)
        worlds = _instances(doc, accessors, node, world, vertices, where)
        prims = []
        shared = uses.get(mesh_index, 0) > 1 or len(worlds) > 1
        for p, local in enumerate(locals_):
            if local.material is None:
                if not default_material:
                    default_material.append(len(materials))
                    materials.append(Material(name="default"))
                mat = default_material[0]
            else:
                mat = local.material
            if shared:
                # one primitive per copy, each tagged: the renderer draws them instanced
                for world_k in worlds:
                    prim = _place(local, world_k[None], mat)
                    prim.instance_key, prim.instance_world = (mesh_index, p), world_k
                    prims.append(prim)
            else:
                prims.append(_place(local, worlds, mat))
        objects.append(RawObject(unique_name(name, names), prims, world))
        if k % 64 == 0:
            _report(progress, 0.1 + 0.9 * k / max(1, len(order)), f"meshes ({k}/{len(order)})")
    _report(progress, 1.0, "glTF read")
    return RawScene(objects=objects, materials=materials, format="gltf", native_units="m",
                    native_up="y", warnings=doc.warnings, dependencies=doc.dependencies)


def triangles_without_normals(gltf_json) -> int:
    """About how many triangles the meshes of a parsed glTF (its JSON) have without a NORMAL
    attribute, each mesh counted once, from its accessors' counts; 0 where the JSON is
    malformed (the reader reports that, this estimate only decides `prefetch_compiled`)."""
    try:
        accessors = gltf_json.get("accessors", [])
        total = 0
        for mesh in gltf_json.get("meshes", []):
            for prim in mesh.get("primitives", []):
                attributes = prim.get("attributes", {})
                mode = prim.get("mode", 4)
                if "NORMAL" in attributes or mode not in (4, 5, 6):
                    continue
                count = int(accessors[prim.get("indices", attributes.get("POSITION"))]["count"])
                total += count // 3 if mode == 4 else max(0, count - 2)
        return total
    except (AttributeError, KeyError, IndexError, TypeError, ValueError, OverflowError):
        return 0


def _check_scene_size(doc: GltfDocument, accessors: AccessorReader, meshes: MeshReader,
                      order: list[tuple[int, np.ndarray]]) -> None:
    """Refuse, before placing anything, a scene whose nodes copy more than
    `MAX_SCENE_VERTICES` vertices in all: each node gets its own copy of its mesh, so a small
    file with many nodes reusing one mesh would otherwise expand to gigabytes."""
    total = 0
    for node_index, world in order:
        node = doc.json["nodes"][node_index]
        if "mesh" not in node:
            continue
        where = f"node {node_index}"
        locals_ = meshes.primitives(doc.req_int(node, "mesh", where), where)
        vertices = sum(len(local.positions) for local in locals_)
        total += vertices * len(_instances(doc, accessors, node, world, vertices, where))
        if total > MAX_SCENE_VERTICES:
            raise doc.error(f"{where}: the nodes place more than {MAX_SCENE_VERTICES} vertices "
                            "in all (meshes reused by many nodes), more than archwalk can hold")


def _mesh_uses(doc: GltfDocument, order: list[tuple[int, np.ndarray]]) -> dict[int, int]:
    """{mesh index: how many nodes of the displayed scene use it}."""
    uses: dict[int, int] = {}
    for node_index, _ in order:
        mesh = doc.json["nodes"][node_index].get("mesh")
        if isinstance(mesh, int) and not isinstance(mesh, bool):
            uses[mesh] = uses.get(mesh, 0) + 1
    return uses


def _report(progress: Progress, fraction: float, message: str) -> None:
    if progress is not None:
        progress(fraction, message)


def _read_file(path: str) -> bytes:
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise InputError(path, f"the file is {size} bytes, more than the {MAX_FILE_BYTES} "
                             "allowed")
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except IsADirectoryError:
        raise InputError(path, "is a directory, not a glTF file") from None
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    if not data:
        raise InputError(path, "the file is empty")
    return data


def unique_name(name: str, taken: set[str]) -> str:
    """``name``, or ``name.1``, ``name.2``... if taken; records the result in ``taken``."""
    if name not in taken:
        taken.add(name)
        return name
    k = 1
    while f"{name}.{k}" in taken:
        k += 1
    unique = f"{name}.{k}"
    taken.add(unique)
    return unique


# --- node hierarchy ---------------------------------------------------------------------------
def _local_matrix(doc: GltfDocument, node: dict, where: str) -> np.ndarray:
    """The node's transform relative to its parent (4x4 float64)."""
    if "matrix" in node:
        values = doc.opt_numbers(node, "matrix", where, None, 16)
        m = np.array(values, dtype=np.float64).reshape(4, 4).T  # glTF is column-major
    else:
        t = doc.opt_numbers(node, "translation", where, [0, 0, 0], 3)
        x, y, z, w = doc.opt_numbers(node, "rotation", where, [0, 0, 0, 1], 4)
        s = doc.opt_numbers(node, "scale", where, [1, 1, 1], 3)
        norm = (x * x + y * y + z * z + w * w) ** 0.5
        if not norm > 0:
            raise doc.error(f"{where}: 'rotation' is a zero quaternion")
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        rot = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        m = np.eye(4)
        m[:3, :3] = rot * np.array(s)[None, :]
        m[:3, 3] = t
    if not np.all(np.isfinite(m)):
        raise doc.error(f"{where}: its transform contains non-finite numbers")
    return m


def _scene_nodes(doc: GltfDocument) -> list[tuple[int, np.ndarray]]:
    """(node index, world matrix) for every node of the displayed scene, parents first."""
    nodes = doc.array("nodes")
    parent = [-1] * len(nodes)
    children: list[list[int]] = []
    for i, node in enumerate(nodes):
        if not isinstance(node, dict):
            raise doc.error(f"node {i} must be a JSON object, not {type(node).__name__}")
        kids = node.get("children", [])
        if not isinstance(kids, list):
            raise doc.error(f"node {i}: 'children' must be an array")
        for c in kids:
            doc.item("nodes", c, f"node {i} children")
            if c == i:
                raise doc.error(f"node hierarchy has a cycle: node {i} is its own child")
            if parent[c] != -1:
                raise doc.error(f"node {c} is a child of both node {parent[c]} and node {i} "
                                "(nodes must form trees)")
            parent[c] = i
        children.append(kids)
    _check_cycles(doc, parent)
    scenes = doc.array("scenes")
    if scenes:
        scene_index = doc.json.get("scene", 0)
        scene = doc.item("scenes", scene_index, "'scene'")
        roots = scene.get("nodes", [])
        if not isinstance(roots, list):
            raise doc.error(f"scene {scene_index}: 'nodes' must be an array")
        for r in roots:
            doc.item("nodes", r, f"scene {scene_index}")
            if parent[r] != -1:
                raise doc.error(f"scene {scene_index} lists node {r} as a root, but it is a "
                                f"child of node {parent[r]}")
        roots = list(dict.fromkeys(roots))
    else:
        roots = [i for i in range(len(nodes)) if parent[i] == -1]
    order = []
    stack = [(r, np.eye(4)) for r in reversed(roots)]
    while stack:
        index, parent_world = stack.pop()
        world = parent_world @ _local_matrix(doc, nodes[index], f"node {index}")
        order.append((index, world))
        stack.extend((c, world) for c in reversed(children[index]))
    return order


def _check_cycles(doc: GltfDocument, parent: list[int]) -> None:
    """With at most one parent per node, a cycle shows up as a parent chain that returns."""
    state = [0] * len(parent)  # 0 unseen, 1 on the current chain, 2 known to reach a root
    for start in range(len(parent)):
        chain, v = [], start
        while v != -1 and state[v] == 0:
            state[v] = 1
            chain.append(v)
            v = parent[v]
        if v != -1 and state[v] == 1:
            loop = chain[chain.index(v):][::-1]  # parent -> child order
            first = loop.index(min(loop))          # start at the lowest index: stable text
            loop = loop[first:] + loop[:first]
            text = " -> ".join(f"node {n}" for n in loop + [loop[0]])
            raise doc.error(f"node hierarchy has a cycle: {text}")
        for n in chain:
            state[n] = 2


# --- placing a primitive in the world ---------------------------------------------------------
def _place(local: LocalPrimitive, worlds: np.ndarray, material: int) -> RawPrimitive:
    """The primitive with ``worlds`` ((K, 4, 4): one per instance) applied, as fresh arrays (a
    mesh can be used by many nodes)."""
    positions, normals, indices = transform_geometry(local.positions, local.normals,
                                                     local.indices, worlds)
    uvs = None if local.uvs is None else np.tile(local.uvs, (len(worlds), 1))
    return RawPrimitive(positions=positions, indices=indices, material=material,
                        normals=normals, uvs=uvs)


def _instances(doc: GltfDocument, accessors: AccessorReader, node: dict, world: np.ndarray,
               vertices: int, where: str) -> np.ndarray:
    """(K, 4, 4) world matrices: the node's, or one per EXT_mesh_gpu_instancing instance
    (instance transforms apply in the node's frame, before its world transform).  ``vertices``
    is the mesh's vertex count, to refuse instancing that would not fit in memory."""
    ext = doc.opt_dict(node, "extensions", where).get("EXT_mesh_gpu_instancing")
    if not isinstance(ext, dict):
        return world[None]
    iwhere = f"{where} EXT_mesh_gpu_instancing"
    attrs = doc.opt_dict(ext, "attributes", iwhere)
    parts, count = {}, None
    for name, size in (("TRANSLATION", 3), ("ROTATION", 4), ("SCALE", 3)):
        if name not in attrs:
            continue
        acc = accessors.read(doc.req_int(attrs, name, iwhere), f"{iwhere} {name}")
        ok = acc.component_type == 5126 or (name == "ROTATION" and acc.normalized
                                            and acc.component_type in (5120, 5122))
        if acc.data.shape[1] != size or not ok:
            raise doc.error(f"{iwhere}: {name} is {acc.type} of {acc.component_name}")
        if count is not None and len(acc.data) != count:
            raise doc.error(f"{iwhere}: {name} has {len(acc.data)} instances, not {count}")
        count = len(acc.data)
        parts[name] = acc.as_float64()
    if count is None:
        return world[None]
    if count * max(1, vertices) > MAX_INSTANCED_VERTICES:
        raise doc.error(f"{where}: {count} instances of {vertices} vertices are more than "
                        f"archwalk holds ({MAX_INSTANCED_VERTICES} vertices)")
    local = np.tile(np.eye(4), (count, 1, 1))
    if "ROTATION" in parts:
        q = parts["ROTATION"]
        norm = np.linalg.norm(q, axis=1)
        if not np.all(norm > 0):
            raise doc.error(f"{iwhere}: ROTATION holds a zero quaternion")
        x, y, z, w = (q / norm[:, None]).T
        local[:, :3, :3] = np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ], axis=1)
    if "SCALE" in parts:
        local[:, :3, :3] *= parts["SCALE"][:, None, :]
    if "TRANSLATION" in parts:
        local[:, :3, 3] = parts["TRANSLATION"]
    return world[None] @ local
