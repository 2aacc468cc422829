"""Wavefront OBJ (+ MTL) reader: ``read(path, progress) -> RawScene``.

Our own parser rather than trimesh's: that one fan-triangulates n-gons (filling in the door
openings Blender writes as concave U-shaped n-gons) and is slow.  Here the bulk lines are parsed
vectorised (`archwalk.loaders.obj_parse`), or for big files by compiled kernels that give the
same result (`archwalk.loaders.obj_fast`), and polygons are ear-clipped
(`archwalk.loaders.polygons`).

Semantics: 'o' and 'g' start objects named after them (faces under the same name are kept
together; before any, the object is named after the file); 'usemtl' switches material, giving one
RawPrimitive per material per object; each primitive holds only its own vertices, one per distinct
(v, vt, vn) corner.  Positions are float64 in the file's units and axes (OBJ has neither: the
normaliser guesses units; Blender writes +Y up).  UVs are converted to glTF's convention
(v' = 1 - v), with the MTL's ``-s``/``-o`` texture transform applied.  'v' colours, 's', 'l',
'p' and free-form geometry are ignored.
"""

from __future__ import annotations

import os

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders import mtl as mtl_mod
from archwalk.loaders import obj_fast
from archwalk.loaders.obj_parse import (LineMap, ParseError, classify, gather, parse_faces,
                                        parse_floats, prepare, resolve_indices)
from archwalk.loaders.polygons import triangulate_faces
from archwalk.loaders.raw import Progress, RawObject, RawPrimitive, RawScene
from archwalk.scene import Material

MAX_OBJ_BYTES = 4 * 1024 ** 3
# Statements we know and deliberately ignore (no warning for them).
_IGNORED = {"s", "l", "p", "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf",
            "parm", "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel", "c_interp",
            "d_interp", "lod", "usemap", "maplib", "shadow_obj", "trace_obj", "ctech", "stech",
            "call", "csh", "fo", "vc"}


def _report(progress: Progress, fraction: float, message: str) -> None:
    if progress is not None:
        progress(fraction, message)


def read(path: str, progress: Progress = None, compiled: bool | None = None) -> RawScene:
    """Read an OBJ file and the MTL files and textures it names.

    Raises InputError for a file that is missing, not text, or malformed (the message names the
    line).  Missing MTL files, materials and textures are warnings in ``RawScene.warnings``.
    ``compiled``: True for the numba kernels, False for the numpy code, None to let
    `obj_fast.use_compiled` decide (the results are the same).
    """
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_OBJ_BYTES:
            raise InputError(path, f"file is {size} bytes; OBJ files over 4 GiB are not read")
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    _report(progress, 0.05, "parsing OBJ")
    if compiled is None:
        compiled = obj_fast.use_compiled(data)
    kernels = obj_fast._kernel_module() if compiled else None
    line_map = None
    try:
        scanned = obj_fast.scan(kernels, data) if kernels is not None else None
        if scanned is not None:
            text, starts, ends, kinds = scanned
            line_map = LineMap(np.zeros(0, dtype=np.int64))
        else:
            (text, starts, ends, line_map), kinds = prepare(data), None
        del data
        # inf/NaN coordinates (reported by the normaliser) must not print numpy RuntimeWarnings
        # while n-gons are triangulated, as the glTF and three.js readers do.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _build(path, text, starts, ends, progress, kernels, kinds)
    except ParseError as exc:
        line = line_map.physical(exc.line) if line_map is not None else exc.line + 1
        raise InputError(path, f"line {line}: {exc.message}") from None


def _statements(text: bytes, starts, ends, other: np.ndarray, stem: str):
    """Walk the non-bulk lines in order.  Returns (event_lines, event_state, states, mtllibs,
    unknown) where states[i] = (object name, material name or None)."""
    obj_name = grp_name = None
    material = None
    states: list[tuple[str, str | None]] = [(stem, None)]
    state_ids = {states[0]: 0}
    event_lines, event_state = [], []
    mtllibs: list[tuple[int, str]] = []
    unknown: dict[str, int] = {}
    for line in other.tolist():
        raw = text[starts[line]:ends[line]].decode("utf-8", errors="replace").strip()
        if not raw:
            continue
        parts = raw.split(None, 1)
        key = parts[0]
        rest = parts[1].strip() if len(parts) > 1 else ""
        lowered = key.lower()
        if lowered in ("v", "vt", "vn"):
            raise ParseError(line, f"'{key}' has no coordinates")
        if lowered == "f":
            raise ParseError(line, "'f' has no corners")
        if lowered == "o":
            obj_name, grp_name = (rest or None), None
        elif lowered == "g":
            grp_name = None if rest in ("", "default") else rest
        elif lowered == "usemtl":
            material = rest or None
        elif lowered == "mtllib":
            if rest:
                mtllibs.append((line, rest))
            continue
        elif lowered not in _IGNORED:
            unknown.setdefault(key[:20], line)
            continue
        else:
            continue
        if obj_name and grp_name and grp_name != obj_name:
            name = f"{obj_name}/{grp_name}"
        else:
            name = grp_name or obj_name or stem
        state = (name, material)
        if state not in state_ids:
            state_ids[state] = len(states)
            states.append(state)
        event_lines.append(line)
        event_state.append(state_ids[state])
    return (np.array(event_lines, dtype=np.int64), np.array(event_state, dtype=np.int64),
            states, mtllibs, unknown)


def _build(path: str, text: bytes, starts, ends, progress: Progress, kernels, kinds) -> RawScene:
    """The scene from prepared text; ``kernels``: `archwalk.loaders._obj_kernel` or None for the
    numpy code; ``kinds``: `obj_parse.classify`'s result when known already."""
    if kinds is None:
        kinds = classify(text, starts)
    text_arr = np.frombuffer(text, dtype=np.uint8) if kernels is not None else None
    stem = os.path.splitext(os.path.basename(path))[0] or "object"
    event_lines, event_state, states, mtllibs, unknown = _statements(
        text, starts, ends, kinds["other"], stem)
    warnings: list[str] = []
    if unknown:
        names = ", ".join(f"'{k}'" for k in list(unknown)[:5])
        warnings.append(f"{os.path.basename(path)}: ignored unknown statements {names}")

    arrays = {}
    for fraction, (kind, want, least) in zip((0.15, 0.25, 0.3), (("v", 3, 3), ("vt", 2, 1),
                                                                    ("vn", 3, 3))):
        _report(progress, fraction, f"parsing '{kind}' lines")
        if kernels is not None:
            arrays[kind] = obj_fast.read_floats(kernels, text_arr, text, starts, ends, kinds[kind],
                                                len(kind), want, least, kind)
            continue
        arr, newlines, lines = gather(text, starts, ends, kinds[kind], len(kind))
        arrays[kind] = parse_floats(arr, newlines, lines, want, least, kind)
        del arr
    _report(progress, 0.35, "parsing faces")
    face_lines = kinds["f"]
    compiled_faces = None
    if kernels is not None and len(face_lines):
        compiled_faces = obj_fast.read_faces(kernels, text_arr, text, starts, ends, face_lines,
                                             kinds, [len(arrays[k]) for k in ("v", "vt", "vn")])
    if compiled_faces is not None:
        vi, ti, ni, counts, corner_face = compiled_faces
    else:
        vi, ti, ni, counts, corner_face = _read_faces(path, text, starts, ends, face_lines,
                                                      kinds, arrays)

    _report(progress, 0.55, "triangulating")
    tri_corners, tri_face, skipped = triangulate_faces(arrays["v"], vi, counts)
    if skipped:
        warnings.append(f"{os.path.basename(path)}: skipped {skipped} degenerate face(s) "
                        "(fewer than 3 distinct corners or no area)")
    if len(tri_corners) == 0:
        raise InputError(path, f"no triangles: all {len(face_lines)} faces are degenerate")

    # State (object, material) of each face: that of the last o/g/usemtl line before it.
    last_event = np.searchsorted(event_lines, face_lines, side="right") - 1
    state_after = np.concatenate([[0], event_state])  # index 0: no event yet
    face_state = state_after[last_event + 1]
    tri_state = face_state[tri_face]

    _report(progress, 0.7, "reading materials")
    used_states = [int(s) for s in np.unique(tri_state)]
    used_materials = []
    for s in used_states:
        if states[s][1] not in used_materials:
            used_materials.append(states[s][1])
    library = _MaterialLibrary(path, mtllibs, warnings)
    materials: list[Material] = []
    material_index: dict[str | None, int] = {}
    transforms: dict[int, tuple] = {}
    for name in used_materials:
        mat, transform = library.material(name)
        material_index[name] = len(materials)
        transforms[len(materials)] = transform
        materials.append(mat)

    _report(progress, 0.8, "building primitives")
    objects: dict[str, RawObject] = {}
    if kernels is not None:
        welded = obj_fast.weld(kernels, tri_corners.reshape(-1), vi, ti, ni, tri_state,
                               len(arrays["v"]))
    else:
        welded = _deduplicate(tri_corners, tri_state, vi, ti, ni, len(arrays["vn"]))
    for state, corners, vertex in welded:
        obj_name, mat_name = states[state]
        mat = material_index[mat_name]
        prim = _primitive(corners, vertex, vi, ti, ni, arrays, mat, transforms[mat])
        objects.setdefault(obj_name, RawObject(name=obj_name)).primitives.append(prim)
    _report(progress, 1.0, "done")
    return RawScene(objects=list(objects.values()), materials=materials, format="obj",
                    native_units=None, native_up="y", warnings=warnings,
                    dependencies=library.dependencies)


def _read_faces(path: str, text: bytes, starts, ends, face_lines, kinds, arrays):
    """(vi, ti, ni, counts, corner_face) of the 'f' lines by the numpy code: 0-based indices
    (-1 where absent), corners per face, each corner's face."""
    arr, newlines, _ = gather(text, starts, ends, face_lines, 1)
    v_raw, t_raw, n_raw, counts, corner_face = parse_faces(arr, newlines, face_lines)
    del arr, newlines
    if len(face_lines) == 0:
        raise InputError(path, "no faces (only points or lines: nothing to walk in)")

    vi = resolve_indices(v_raw, np.searchsorted(kinds["v"], face_lines), len(arrays["v"]),
                         corner_face, face_lines, "vertices")
    ti = resolve_indices(t_raw, np.searchsorted(kinds["vt"], face_lines), len(arrays["vt"]),
                         corner_face, face_lines, "texture coordinates")
    ni = resolve_indices(n_raw, np.searchsorted(kinds["vn"], face_lines), len(arrays["vn"]),
                         corner_face, face_lines, "normals")
    return vi, ti, ni, counts, corner_face


def _deduplicate(tri_corners, tri_state, vi, ti, ni, n_normals):
    """Group triangles by state (object + material) and number each state's distinct
    (v, vt, vn) corners from 0, all in two sorts over the whole file.

    Yields (state, local (T, 3) vertex numbers, (N,) corner number of each vertex's first use).
    """
    flat = tri_corners.reshape(-1)
    v, t, n = vi[flat], ti[flat], ni[flat]
    # Mix (vt, vn) into one id first, then v, so that every key stays well inside int64.
    _, tn_id = np.unique((t + 1) * (n_normals + 1) + (n + 1), return_inverse=True)
    n_tn = int(tn_id.max()) + 1 if len(tn_id) else 1
    _, vtn_id = np.unique(v * n_tn + tn_id.reshape(-1), return_inverse=True)
    n_vtn = int(vtn_id.max()) + 1 if len(vtn_id) else 1
    corner_state = np.repeat(tri_state, 3)
    # Sorted by state first: each state's vertices are one contiguous run of the unique keys.
    keys, first, inverse = np.unique(corner_state * n_vtn + vtn_id.reshape(-1),
                                     return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    key_state = keys // n_vtn
    tri_order = np.argsort(tri_state, kind="stable")
    sorted_state = tri_state[tri_order]
    for state in np.unique(tri_state).tolist():
        lo, hi = np.searchsorted(key_state, [state, state + 1])
        t_lo, t_hi = np.searchsorted(sorted_state, [state, state + 1])
        tris = tri_order[t_lo:t_hi]
        local = inverse.reshape(-1, 3)[tris] - lo
        yield state, local, flat[first[lo:hi]]


def _primitive(local, vertex_corner, vi, ti, ni, arrays, material: int, transform) -> RawPrimitive:
    """One primitive from its triangles (local vertex numbers) and the corner each of its
    vertices comes from: it holds only the vertices it uses."""
    v_u, t_u, n_u = vi[vertex_corner], ti[vertex_corner], ni[vertex_corner]
    positions = arrays["v"][v_u]
    uvs = None
    if np.any(t_u >= 0) and len(arrays["vt"]):
        raw_uv = np.where((t_u >= 0)[:, None], arrays["vt"][np.maximum(t_u, 0)], 0.0)
        scale, offset = transform
        u = raw_uv[:, 0] * scale[0] + offset[0]
        vv = raw_uv[:, 1] * scale[1] + offset[1]
        uvs = np.stack([u, 1.0 - vv], axis=1)
    normals = arrays["vn"][n_u] if len(n_u) and np.all(n_u >= 0) else None
    return RawPrimitive(positions=positions, indices=local.astype(np.uint32), material=material,
                        normals=normals, uvs=uvs)


class _MaterialLibrary:
    """The MTL files of one OBJ, read lazily and once each; materials built on first use."""

    def __init__(self, obj_path: str, mtllibs: list[tuple[int, str]], warnings: list[str]):
        self.obj_dir = os.path.dirname(os.path.abspath(obj_path))
        self.warnings = warnings
        self.dependencies: list[str] = []
        self.records: dict[str, tuple[mtl_mod.MtlRecord, str]] = {}  # name -> (record, MTL path)
        self.textures = mtl_mod.TextureLoader(self.dependencies)
        self.mtl_missing = False
        self._built: dict[str | None, tuple[Material, tuple]] = {}
        seen: set[str] = set()
        for _, rest in mtllibs:
            for reference in self._references(rest):
                self._read_library(reference, seen)

    def _references(self, rest: str) -> list[str]:
        # "mtllib a.mtl b.mtl" names several files, but file names may contain spaces:
        # the whole rest is one name if such a file exists.
        if mtl_mod.resolve_asset_path(rest, self.obj_dir) or mtl_mod.is_url(rest):
            return [rest]
        names = rest.split()
        return names if len(names) > 1 else [rest]

    def _read_library(self, reference: str, seen: set[str]) -> None:
        if mtl_mod.is_url(reference):
            self.warnings.append(f"material library '{reference}' is a URL; not fetched")
            self.mtl_missing = True
            return
        found = mtl_mod.resolve_asset_path(reference, self.obj_dir)
        if found is None:
            self.warnings.append(f"material library '{reference}' not found; "
                                 "faces use a grey material")
            self.mtl_missing = True
            return
        real = os.path.realpath(found)
        if real in seen:
            return  # named twice: read once
        seen.add(real)
        try:
            records, problems = mtl_mod.read_mtl(found)
        except (OSError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            self.warnings.append(f"material library '{reference}': {reason}; "
                                 "faces use a grey material")
            self.mtl_missing = True
            return
        self.dependencies.append(found)
        for problem in problems[:5]:
            self.warnings.append(f"{os.path.basename(found)}: {problem}")
        for name, rec in records.items():
            self.records.setdefault(name, (rec, found))

    def material(self, name: str | None) -> tuple[Material, tuple]:
        """(Material, (uv scale, uv offset)) for a usemtl name (None = no usemtl)."""
        if name not in self._built:
            identity = ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
            if name is None:
                self._built[name] = (mtl_mod.fallback_material("default"), identity)
            elif name in self.records:
                rec, mtl_path = self.records[name]
                mtl_dir = os.path.dirname(mtl_path)
                dirs = [mtl_dir] + ([self.obj_dir] if self.obj_dir != mtl_dir else [])
                mat = mtl_mod.build_material(rec, dirs, self.textures, self.warnings,
                                             where=os.path.basename(mtl_path))
                transform = identity
                if rec.map_kd is not None and mat.base_color_texture is not None:
                    transform = (rec.map_kd.scale, rec.map_kd.offset)
                elif rec.map_ke is not None and mat.emissive_texture is not None:
                    transform = (rec.map_ke.scale, rec.map_ke.offset)
                self._built[name] = (mat, transform)
            else:
                if not self.mtl_missing:
                    self.warnings.append(f"material '{name}' is not defined in any material "
                                         "library; using grey")
                self._built[name] = (mtl_mod.fallback_material(name), identity)
        return self._built[name]
