"""Readers for the less common mesh formats, through trimesh: PLY, STL (ASCII and binary), OFF,
3MF (needs lxml: the ``3mf`` extra) and COLLADA (.dae, needs pycollada: the ``dae`` extra).  ``read(path, progress) -> RawScene``.

trimesh raises all kinds of exceptions (with tracebacks) on malformed files and silently accepts
others, so every call is wrapped (any exception -> InputError with a one-line reason) and what it
returns is validated (faces are (M, 3) indices inside their vertex array).  Node transforms of
the scene graph are applied in float64; object names come from the graph's nodes.  Each mesh
gets one material: its trimesh material's colour (and texture, if it has one), else grey.

Units: PLY/STL/OFF are unitless (native_units None: the normaliser guesses); 3MF defines its unit
(millimetres by default); COLLADA declares one in ``<unit meter=...>`` (metres by default) and an
up axis (``<up_axis>``).  Up axis: 3MF and STL (CAD, 3D printing) are +Z up; the rest +Y.
"""

from __future__ import annotations

import importlib
import os
import re

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf_mesh import MAX_SCENE_VERTICES
from archwalk.loaders.images import MAX_TEXTURE_PIXELS, MAX_TEXTURE_SIDE
from archwalk.loaders.mtl import DEFAULT_GREY, srgb_to_linear
from archwalk.loaders.raw import Progress, RawObject, RawPrimitive, RawScene, checked_file_size
from archwalk.scene import AlphaMode, Material, Texture

FORMATS = {".ply": "ply", ".stl": "stl", ".off": "off", ".3mf": "3mf", ".dae": "dae"}
NATIVE_UP = {"ply": "y", "stl": "z", "off": "y", "3mf": "z", "dae": "y"}
# 3MF unit attribute values (3MF core spec) -> (our unit name, extra scale to reach it).
_3MF_UNITS = {"micron": ("mm", 0.001), "millimeter": ("mm", 1.0), "centimeter": ("cm", 1.0),
              "inch": ("in", 1.0), "foot": ("ft", 1.0), "meter": ("m", 1.0)}
# Metres per unit -> unit name, for COLLADA's <unit meter="...">.
_METRE_UNITS = {1.0: "m", 0.01: "cm", 0.001: "mm", 0.0254: "in", 0.3048: "ft"}
# Format -> (module trimesh's reader imports, its PyPI name); the extra of the same name in
# pyproject.toml installs it.
OPTIONAL_PACKAGES = {"3mf": ("lxml", "lxml"), "dae": ("collada", "pycollada")}


def read(path: str, progress: Progress = None) -> RawScene:
    """Read a PLY/STL/OFF/3MF/DAE file (chosen by extension) into a RawScene.

    Positions are float64 in the file's units with the scene graph's transforms applied.
    Raises InputError for anything that cannot be read or holds no triangles.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    fmt = FORMATS.get(ext)
    if fmt is None:
        raise InputError(path, f"'{ext}' is not a format this reader knows "
                               f"({', '.join(sorted(FORMATS))})")
    size = checked_file_size(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    if fmt == "stl":
        _check_binary_stl(path, head, size)
    if fmt == "ply":
        _check_ascii_ply_rows(path, head)
    _require_extra(path, fmt)
    if progress is not None:
        progress(0.1, f"reading {fmt.upper()}")
    scene = _load_with_trimesh(path, fmt)
    if progress is not None:
        progress(0.7, "converting")
    raw = _convert(path, fmt, scene)
    _apply_units(raw, fmt, scene, head)
    if progress is not None:
        progress(1.0, "done")
    return raw


def _require_extra(path: str, fmt: str) -> None:
    """Refuse in one line, naming the install command, when the optional package that trimesh's
    reader for ``fmt`` imports is missing (trimesh would raise a bare ImportError mid-read)."""
    needed = OPTIONAL_PACKAGES.get(fmt)
    if needed is None:
        return
    module, package = needed
    try:
        importlib.import_module(module)
    except ImportError:
        raise InputError(path, f"reading .{fmt} files needs the optional package {package}: "
                               f'pip install "archwalk[{fmt}]"') from None


def _check_binary_stl(path: str, head: bytes, size: int) -> None:
    """A binary STL's header states its triangle count; a file shorter than that is truncated
    (trimesh would fall back to the ASCII parser and find nothing)."""
    looks_ascii = head[:5].lower() == b"solid" and b"\x00" not in head[:1024]
    if looks_ascii or size < 84:
        return
    count = int.from_bytes(head[80:84], "little")
    expected = 84 + 50 * count
    if size < expected:
        raise InputError(path, f"binary STL is truncated: its header says {count} triangles "
                               f"({expected} bytes) but the file has {size} bytes")


def _check_ascii_ply_rows(path: str, head: bytes) -> None:
    """An ASCII PLY holds one line per element; a header that declares more rows than the file
    has lines is a truncated or lying file (trimesh would silently read what is there, or
    misread faces as vertices).  Binary PLYs are length-checked by trimesh."""
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return  # not PLY, or a header over 64 KiB: trimesh reports what it finds
    declared, ascii_format = {}, False
    for line in head[:end].decode("latin-1").splitlines():
        words = line.split()
        if words[:2] == ["format", "ascii"]:
            ascii_format = True
        elif len(words) == 3 and words[0] == "element" and re.fullmatch(r"[0-9]+", words[2]):
            declared[words[1]] = declared.get(words[1], 0) + int(words[2])
    if not ascii_format or not declared:
        return
    newline = head.find(b"\n", end)
    if newline < 0:
        return
    lines, last = 0, b"\n"
    try:
        with open(path, "rb") as fh:
            fh.seek(newline + 1)
            while block := fh.read(4 * 1024 * 1024):
                lines += block.count(b"\n")
                last = block[-1:]
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    lines += last != b"\n"
    rows = sum(declared.values())
    if lines < rows:
        counts = ", ".join(f"{n} {name}" for name, n in declared.items())
        raise InputError(path, f"truncated PLY: the header declares {rows} rows ({counts}) but "
                               f"the file has {lines} lines of data")


def _load_with_trimesh(path: str, fmt: str):
    import trimesh

    try:
        # process=False: keep the file's vertices as they are (no merging, no reordering);
        # allow_remote is off by default, so a file never makes us fetch anything.
        # errstate: trimesh computes face normals on load; inf/NaN coordinates (reported by the
        # normaliser) would otherwise print numpy RuntimeWarnings on stderr.
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            if hasattr(trimesh, "load_scene"):
                return trimesh.load_scene(path, file_type=fmt, process=False)
            return trimesh.load(path, file_type=fmt, force="scene", process=False)
    except MemoryError:
        raise InputError(path, "the file asks for more memory than there is "
                               "(a corrupt header?)") from None
    except ImportError as exc:  # a package trimesh imports only for this format
        missing = getattr(exc, "name", None) or "a package"
        extra = f'"archwalk[{fmt}]"' if fmt in OPTIONAL_PACKAGES else missing
        raise InputError(path, f"reading .{fmt} files needs the optional package {missing}, "
                               f"which is not installed: pip install {extra}") from None
    except Exception as exc:  # trimesh and its parsers raise anything; never a traceback
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise InputError(path, f"not a readable {fmt.upper()} file ({reason})") from None


def _convert(path: str, fmt: str, scene) -> RawScene:
    import trimesh

    warnings: list[str] = []
    materials: list[Material] = []
    material_keys: dict = {}
    objects: list[RawObject] = []
    used_names: dict[str, int] = {}
    skipped: dict[str, int] = {}
    try:
        instances = list(scene.graph.nodes_geometry)
    except Exception as exc:
        raise InputError(path, f"broken scene graph ({' '.join(str(exc).split())[:200]})") from None
    _check_scene_size(path, scene, instances)
    for node in instances:
        try:
            transform, geom_name = scene.graph[node]
            geom = scene.geometry[geom_name]
        except Exception as exc:
            raise InputError(path, f"broken scene graph at node '{node}' "
                                   f"({' '.join(str(exc).split())[:200]})") from None
        if not isinstance(geom, trimesh.Trimesh):
            kind = type(geom).__name__
            skipped[kind] = skipped.get(kind, 0) + 1
            continue
        prim = _primitive(path, geom, np.asarray(transform, dtype=np.float64), node)
        if prim is None:
            continue
        prim.material = _material_index(geom, materials, material_keys, warnings)
        name = str(node) if node is not None else os.path.basename(path)
        if name == os.path.basename(path):  # trimesh names a single mesh after the file
            name = os.path.splitext(name)[0] or name
        name = _unique(name, used_names)
        objects.append(RawObject(name=name, primitives=[prim],
                                 world_transform=np.asarray(transform, dtype=np.float64)))
    for kind, count in skipped.items():
        what = {"PointCloud": "point cloud"}.get(kind, "line/path" if "Path" in kind else kind)
        warnings.append(f"{os.path.basename(path)}: skipped {count} {what} "
                        f"geometr{'y' if count == 1 else 'ies'} (no triangles)")
    if not objects:
        raise InputError(path, "no triangles (only points, lines or empty meshes)")
    return RawScene(objects=objects, materials=materials, format=fmt, native_units=None,
                    native_up=NATIVE_UP[fmt], warnings=warnings)


def _check_scene_size(path: str, scene, instances: list) -> None:
    """Each node gets its own copy of its mesh: a 3MF/DAE that places one mesh many times is
    refused before any copy is made (a 135 kB 3MF placing one 30000-vertex mesh 1200 times)."""
    import trimesh

    placed = 0
    for node in instances:
        try:
            geom = scene.geometry[scene.graph[node][1]]
        except Exception:  # noqa: BLE001 - reported with its reason by the conversion loop
            continue
        if isinstance(geom, trimesh.Trimesh):
            placed += len(geom.vertices)
    if placed > MAX_SCENE_VERTICES:
        raise InputError(path, f"the scene places {placed} vertices (meshes reused by many "
                               f"nodes), more than the {MAX_SCENE_VERTICES} archwalk can hold")


def _primitive(path: str, geom, transform: np.ndarray, node) -> RawPrimitive | None:
    vertices = np.asarray(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces)
    if faces.size == 0 or vertices.size == 0:
        return None
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(path, f"mesh '{node}' has malformed arrays "
                               f"(vertices {vertices.shape}, faces {faces.shape})")
    if not np.issubdtype(faces.dtype, np.integer):
        raise InputError(path, f"mesh '{node}' has non-integer face indices")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise InputError(path, f"mesh '{node}' has a face index out of range "
                               f"({len(vertices)} vertices)")
    if transform.shape != (4, 4):
        raise InputError(path, f"node '{node}' has a malformed transform")
    # NaN/inf coordinates are reported by the normaliser; no RuntimeWarning on the way there.
    with np.errstate(invalid="ignore", over="ignore"):
        positions = vertices @ transform[:3, :3].T + transform[:3, 3]
    uvs = None
    visual = getattr(geom, "visual", None)
    uv = getattr(visual, "uv", None) if getattr(visual, "kind", None) == "texture" else None
    if uv is not None:
        uv = np.asarray(uv, dtype=np.float64)
        if uv.shape == (len(vertices), 2):
            uvs = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1)  # trimesh keeps OBJ's v-up
    return RawPrimitive(positions=positions, indices=faces.astype(np.uint32), material=0,
                        normals=None, uvs=uvs)


def _unique(name: str, used: dict[str, int]) -> str:
    if name not in used:
        used[name] = 0
        return name
    while True:
        used[name] += 1
        candidate = f"{name}.{used[name]:03d}"
        if candidate not in used:
            used[candidate] = 0
            return candidate


def _material_index(geom, materials: list[Material], keys: dict, warnings: list[str]) -> int:
    """The mesh's material: its trimesh material's base colour (and image), a uniform colour of
    ColorVisuals, or grey; meshes sharing a material share the index."""
    visual = getattr(geom, "visual", None)
    kind = getattr(visual, "kind", None)
    source = getattr(visual, "material", None) if kind == "texture" else None
    key = ("material", id(source)) if source is not None else None
    color = None
    if source is None and kind in ("face", "vertex"):
        try:
            rgba = np.asarray(visual.main_color, dtype=np.float64) / 255.0
            color = (srgb_to_linear(rgba[0]), srgb_to_linear(rgba[1]), srgb_to_linear(rgba[2]),
                     float(rgba[3]))
            key = ("color", color)
        except Exception:
            color = None
    if key is None:
        key = ("grey",)
    if key in keys:
        return keys[key]
    if source is not None:
        mat = _from_trimesh_material(source, warnings)
    elif color is not None:
        mat = Material(name=f"color_{len(materials)}", base_color=color)
    else:
        mat = Material(name="default", base_color=DEFAULT_GREY)
    if mat.base_color[3] < 1.0:
        mat.alpha_mode = AlphaMode.BLEND
    keys[key] = len(materials)
    materials.append(mat)
    return keys[key]


def _from_trimesh_material(source, warnings: list[str]) -> Material:
    name = str(getattr(source, "name", None) or "material")
    rgb, alpha, image = None, 1.0, None
    try:
        if hasattr(source, "baseColorFactor"):  # PBRMaterial: linear factors (glTF meaning)
            factor = source.baseColorFactor
            image = getattr(source, "baseColorTexture", None)
            if factor is not None:
                f = np.asarray(factor, dtype=np.float64).reshape(-1)
                if f.max() > 1.0 or np.issubdtype(np.asarray(factor).dtype, np.integer):
                    f = f / 255.0  # trimesh stores factors as uint8
                rgb, alpha = tuple(float(c) for c in f[:3]), float(f[3]) if len(f) > 3 else 1.0
        else:  # SimpleMaterial: diffuse is a display (sRGB) colour
            diffuse = getattr(source, "diffuse", None)
            if diffuse is not None:
                d = np.asarray(diffuse, dtype=np.float64).reshape(-1) / 255.0
                rgb = tuple(srgb_to_linear(c) for c in d[:3])
                alpha = float(d[3]) if len(d) > 3 else 1.0
            image = getattr(source, "image", None)
    except Exception:
        rgb, alpha = None, 1.0
    untinted = rgb is None and image is not None
    if rgb is None:  # no colour given: the image as it is, or grey without one
        rgb = (1.0, 1.0, 1.0) if image is not None else DEFAULT_GREY[:3]
    color = np.clip(np.nan_to_num(np.array([*rgb, alpha], dtype=np.float64), nan=0.0), 0.0, 1.0)
    mat = Material(name=name, base_color=tuple(float(c) for c in color))
    if image is not None:
        texture, reason = _texture_from_pil(image, name)
        if texture is None:
            warnings.append(f"texture of material '{name}': {reason}; using the base colour")
            mat.missing_texture = name
            if untinted:
                mat.base_color = (*DEFAULT_GREY[:3], mat.base_color[3])
        else:
            mat.base_color_texture = texture
    return mat


def _texture_from_pil(image, name: str) -> tuple[Texture | None, str | None]:
    """An already-decoded PIL image -> Texture, with the limits of archwalk.loaders.images."""
    try:
        from PIL import Image

        w, h = image.size
        if w <= 0 or h <= 0 or w * h > MAX_TEXTURE_PIXELS:
            return None, f"image is {w}x{h} pixels"
        img = image.convert("RGBA")
        if max(w, h) > MAX_TEXTURE_SIDE:
            scale = MAX_TEXTURE_SIDE / max(w, h)
            img = img.resize((max(1, round(w * scale)), max(1, round(h * scale))), Image.LANCZOS)
        return Texture(name=name, rgba=np.ascontiguousarray(np.array(img, dtype=np.uint8))), None
    except Exception as exc:
        return None, f"not a usable image ({type(exc).__name__})"


def _apply_units(raw: RawScene, fmt: str, scene, head: bytes) -> None:
    """Set native_units (and, for DAE, native_up) from what the file declares."""
    if fmt == "3mf":
        declared = str((getattr(scene, "metadata", None) or {}).get("units") or "millimeter")
        unit, scale = _3MF_UNITS.get(declared.lower().rstrip("s"), ("mm", 1.0))
        if declared.lower().rstrip("s") not in _3MF_UNITS:
            raw.warnings.append(f"3MF unit '{declared}' unknown; assuming millimetres")
        raw.native_units = unit
        if scale != 1.0:
            for obj in raw.objects:
                for prim in obj.primitives:
                    prim.positions = prim.positions * scale
    elif fmt == "dae":
        text = head.decode("utf-8", errors="replace")
        up = re.search(r"<up_axis>\s*([XYZ])_UP\s*</up_axis>", text)
        if up and up.group(1) == "Z":
            raw.native_up = "z"
        elif up and up.group(1) == "X":
            raw.warnings.append("COLLADA X_UP is not supported; treating it as Y up")
        unit = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']", text)
        metres = 1.0
        if unit:
            try:
                metres = float(unit.group(1))
            except ValueError:
                metres = 1.0
            if not np.isfinite(metres) or metres <= 0:
                metres = 1.0
        named = next((n for m, n in _METRE_UNITS.items() if abs(m - metres) <= 1e-9 * m), None)
        if named is None:  # an unusual unit: scale to metres here
            for obj in raw.objects:
                for prim in obj.primitives:
                    prim.positions = prim.positions * metres
            named = "m"
        raw.native_units = named
