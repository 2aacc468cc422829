"""Reader for IFC building models (IFC2X3, IFC4, IFC4X3; ``.ifc`` STEP files and ``.ifczip``)
through ifcopenshell (the optional ``ifc`` extra).  ``read(path, progress) -> RawScene``.

Geometry comes from ifcopenshell's geometry iterator (multi-threaded, openings already cut,
world coordinates): it converts the file's IfcUnitAssignment length unit and every placement to
metres, so the RawScene is metres, +Z up (IFC's frame; the normaliser turns it +Y up).  One
RawObject per element ("<IfcClass> <Name>"), one RawPrimitive per surface style it uses.
A style with transparency (IfcSurfaceStyleRendering.Transparency, or ifcopenshell's default for
unstyled IfcWindow panels) becomes a blended, double-sided glass material.

Building data: every IfcBuildingStorey (name, placement height in metres), every IfcSpace as a
room volume (kept out of the drawn and collided geometry), and the site's place: IfcSite's
RefLatitude/RefLongitude and the model context's TrueNorth (else IfcMapConversion's x axis).

Bad input: a file that is not STEP, a truncated one (no ``END-ISO-10303-21;``) or one naming
an unknown schema is refused before ifcopenshell parses it; an element whose geometry fails to
build, or that lies absurdly far away, is skipped with one warning naming its GlobalId and
class; a model where nothing is left is refused.
"""

from __future__ import annotations

import importlib
import math
import os
import re
import zipfile

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.gltf_mesh import MAX_SCENE_VERTICES
from archwalk.loaders.raw import (MAX_FILE_BYTES, Progress, RawObject, RawPrimitive, RawRoom,
                                  RawScene, RawStorey, checked_file_size)
from archwalk.scene import AlphaMode, Material, SitePlace

SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3")
# An element beyond this distance from the origin (metres) is a broken placement: Earth's
# projected coordinates (UTM northings) stay under 1e7 m.
MAX_COORD_M = 2e7
MAX_WARNED_ELEMENTS = 20
# Classes the iterator is not asked to build: voids (already cut) and non-physical helpers.
_NOT_BUILT = ("IfcOpeningElement", "IfcVirtualElement", "IfcAnnotation", "IfcGrid")
_BODY_IDENTIFIERS = (None, "Body", "Facetation")
_THREADS_MAX = 8
_GLASS_ROUGHNESS = 0.05


def _require_ifcopenshell(path: str):
    try:
        return importlib.import_module("ifcopenshell")
    except ImportError:
        raise InputError(path, "reading .ifc files needs the optional package ifcopenshell: "
                               'pip install "archwalk[ifc]"') from None


def read(path: str, progress: Progress = None) -> RawScene:
    """Read an IFC file into a RawScene in metres, +Z up (see the module docstring).

    Raises InputError for anything that cannot be read or has no buildable geometry.
    """
    path = os.fspath(path)
    checked_file_size(path)
    is_zip = path.lower().endswith(".ifczip")
    head, tail = _zip_ends(path) if is_zip else _file_ends(path)
    schema = _check_step(path, head, tail)
    ifcopenshell = _require_ifcopenshell(path)
    if progress is not None:
        progress(0.02, f"parsing {schema}")
    try:
        model = ifcopenshell.open(path)
    except Exception as exc:  # noqa: BLE001 - the parser's errors are about the file
        raise InputError(path, f"not a readable IFC file ({_reason(exc)})") from None
    scale = _unit_scale(path, model)
    warnings: list[str] = []
    objects, materials, rooms, tried = _build_geometry(path, model, progress, warnings)
    if not objects:
        if tried == 0:
            raise InputError(path, "the IFC file has no elements with 3D geometry")
        raise InputError(path, f"no element's geometry could be built ({tried} tried)")
    return RawScene(objects=objects, materials=materials, format="ifc", native_units="m",
                    native_up="z", warnings=warnings, storeys=_storeys(model, scale),
                    rooms=rooms, site=_site(model, warnings))


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:200]


def _file_ends(path: str) -> tuple[bytes, bytes]:
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
            fh.seek(max(0, os.path.getsize(path) - 4096))
            tail = fh.read()
    except OSError as exc:
        raise InputError(path, exc.strerror or str(exc)) from None
    return head, tail


def _zip_ends(path: str) -> tuple[bytes, bytes]:
    """The first 64 KiB and last 4 KiB of the .ifc inside an .ifczip."""
    try:
        with zipfile.ZipFile(path) as archive:
            names = [n for n in archive.namelist() if n.lower().endswith(".ifc")]
            if not names:
                raise InputError(path, "the .ifczip archive holds no .ifc file")
            info = archive.getinfo(names[0])
            if info.file_size > MAX_FILE_BYTES:
                raise InputError(path, f"the .ifc inside is {info.file_size} bytes; files over "
                                       "4 GiB are not read")
            with archive.open(info) as fh:
                head = fh.read(65536)
                tail = head[-4096:]
                while block := fh.read(4 * 1024 * 1024):
                    tail = (tail + block)[-4096:]
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError) as exc:
        raise InputError(path, f"not a readable .ifczip archive ({_reason(exc)})") from None
    return head, tail


def _check_step(path: str, head: bytes, tail: bytes) -> str:
    """The schema named in the STEP header; InputError for a non-STEP, truncated or
    unknown-schema file (ifcopenshell would parse what is there, or crash on it)."""
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if not text.startswith(b"ISO-10303-21"):
        raise InputError(path, "not an IFC STEP file (it does not start with ISO-10303-21)")
    if b"END-ISO-10303-21" not in tail:
        raise InputError(path, "the IFC file is truncated (no END-ISO-10303-21; at its end)")
    found = re.search(rb"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", head)
    if found is None:
        raise InputError(path, "the IFC header names no schema (FILE_SCHEMA)")
    name = found.group(1).decode("latin-1").strip().upper()
    known = next((s for s in sorted(SCHEMAS, key=len, reverse=True) if name.startswith(s)), None)
    if known is None:
        raise InputError(path, f"unknown IFC schema '{name[:40]}'; supported: "
                               f"{', '.join(SCHEMAS)}")
    return known


def _unit_scale(path: str, model) -> float:
    """Metres per file length unit, from IfcUnitAssignment (1 when the file gives none)."""
    import ifcopenshell.util.unit

    try:
        scale = float(ifcopenshell.util.unit.calculate_unit_scale(model))
    except Exception:  # noqa: BLE001 - a broken unit assignment: say so below
        scale = float("nan")
    if not (math.isfinite(scale) and 1e-9 < scale < 1e9):
        raise InputError(path, "the IFC file's length unit (IfcUnitAssignment) is not usable")
    return scale


# -- geometry ----------------------------------------------------------------------------------

def _settings():
    import ifcopenshell.geom

    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    return settings


def _expected_products(model) -> dict[int, object]:
    """id -> product for the elements the iterator should build (those with a body)."""
    out = {}
    for product in model.by_type("IfcProduct"):
        if any(product.is_a(c) for c in _NOT_BUILT):
            continue
        shape = getattr(product, "Representation", None)
        if shape is None:
            continue
        try:
            reps = shape.Representations or ()
            if any(getattr(r, "RepresentationIdentifier", None) in _BODY_IDENTIFIERS
                   for r in reps):
                out[product.id()] = product
        except Exception:  # noqa: BLE001 - a missing referenced entity: counted as failed
            out[product.id()] = product
    return out


def _build_geometry(path: str, model, progress: Progress, warnings: list[str]):
    """(objects, materials, rooms, elements tried) from ifcopenshell's geometry iterator."""
    import ifcopenshell.geom

    expected = _expected_products(model)
    if not expected:
        return [], [], [], 0
    exclude = [e for c in _NOT_BUILT for e in model.by_type(c)]
    threads = max(1, min(_THREADS_MAX, os.cpu_count() or 1))
    try:
        iterator = ifcopenshell.geom.iterator(_settings(), model, threads, exclude=exclude)
        started = iterator.initialize()
    except Exception as exc:  # noqa: BLE001 - the geometry kernel's errors are about the file
        raise InputError(path, f"the IFC geometry could not be built ({_reason(exc)})") from None
    objects, rooms = [], []
    materials: list[Material] = []
    material_index: dict[tuple, int] = {}
    built: set[int] = set()
    skipped: list[str] = []
    vertices = 0
    while started:
        shape = iterator.get()
        built.add(shape.id)
        element = _shape_arrays(shape)
        problem = _placement_problem(element[0])
        if problem:
            skipped.append(f"{shape.type} {shape.guid}: {problem}")
        elif shape.type == "IfcSpace":
            rooms.append((shape.id, _room(model, shape, element)))
        elif len(element[1]):
            vertices += len(element[0])
            if vertices > MAX_SCENE_VERTICES:
                raise InputError(path, f"the model has more than {MAX_SCENE_VERTICES} vertices")
            objects.append((shape.id, _object(model, shape, element, materials, material_index)))
        if progress is not None:
            progress(0.05 + 0.9 * iterator.progress() / 100.0, "building IFC geometry")
        if not iterator.next():
            break
    for pid, product in expected.items():
        if pid not in built:
            skipped.append(f"{_safe(product.is_a)} {_safe(lambda: product.GlobalId)}: "
                           "its geometry could not be built")
    for line in skipped[:MAX_WARNED_ELEMENTS]:
        warnings.append(f"skipped {line}")
    if len(skipped) > MAX_WARNED_ELEMENTS:
        warnings.append(f"skipped {len(skipped) - MAX_WARNED_ELEMENTS} more IFC elements")
    objects, materials = _in_file_order(objects, materials)
    return objects, materials, [room for _, room in sorted(rooms, key=lambda r: r[0])], \
        len(expected)


def _in_file_order(objects: list, materials: list[Material]):
    """(objects, materials) in the order of the entities' ids in the file, materials numbered
    by first use in that order: the iterator's threads hand shapes over in any order, and a
    model must read the same every time (names, the cache, ``info``)."""
    ordered = [obj for _, obj in sorted(objects, key=lambda o: o[0])]
    renumber: dict[int, int] = {}
    for obj in ordered:
        for prim in obj.primitives:
            renumber.setdefault(prim.material, len(renumber))
            prim.material = renumber[prim.material]
    kept = sorted(renumber, key=renumber.get)
    return ordered, [materials[i] for i in kept]


def _safe(getter) -> str:
    try:
        return str(getter())
    except Exception:  # noqa: BLE001 - a broken entity still gets named
        return "?"


def _shape_arrays(shape):
    """(positions (N,3) float64 m, faces (M,3) int64, per-face style id (M,) int64, normals or
    None) of one iterator shape."""
    geometry = shape.geometry
    # Copies: the buffers belong to the iterator's current shape, freed by its next().
    positions = np.array(geometry.verts, dtype=np.float64).reshape(-1, 3)
    faces = np.array(geometry.faces, dtype=np.int64).reshape(-1, 3)
    styles = np.array(geometry.material_ids, dtype=np.int64).reshape(-1)
    normals = np.array(geometry.normals, dtype=np.float64).reshape(-1, 3)
    if len(styles) != len(faces):
        styles = np.full(len(faces), -1, dtype=np.int64)
    if len(faces) and (faces.min() < 0 or faces.max() >= len(positions)):
        faces = faces[:0]
    return positions, faces, styles, normals if normals.shape == positions.shape else None


def _placement_problem(positions: np.ndarray) -> str:
    if not len(positions):
        return ""
    if not np.all(np.isfinite(positions)):
        return "its geometry has NaN or infinite coordinates"
    far = float(np.abs(positions).max())
    if far > MAX_COORD_M:
        return f"it is placed {far:.3g} m from the origin (more than {MAX_COORD_M:.0g} m)"
    return ""


def _object(model, shape, element, materials: list[Material], material_index: dict) -> RawObject:
    positions, faces, styles, normals = element
    style_list = list(shape.geometry.materials)
    obj = RawObject(name=f"{shape.type} {shape.name or shape.guid}")
    for style_id in np.unique(styles):
        style = style_list[style_id] if 0 <= style_id < len(style_list) else None
        mat = _material(model, style, shape.type, materials, material_index)
        obj.primitives.append(RawPrimitive(positions=positions, indices=faces[styles == style_id],
                                           material=mat, normals=normals))
    return obj


def _material(model, style, ifc_type: str, materials: list[Material], material_index: dict) -> int:
    """Index of the material for an iterator style (deduplicated by name, colour, alpha)."""
    name, rgb, transparency = ifc_type, (0.8, 0.8, 0.8), 0.0
    if style is not None:
        # style.instance is unsafe to touch for ifcopenshell's default styles (id 0).
        style_id = int(style.instance_id())
        named = _text(lambda: model.by_id(style_id).Name) if style_id > 0 else ""
        name = named or style.name
        rgb = tuple(float(c) for c in style.diffuse.components)
        transparency = float(style.transparency)
    if not math.isfinite(transparency):
        transparency = 0.0
    alpha = min(1.0, max(0.0, 1.0 - transparency))
    key = (name, rgb, round(alpha, 4))
    if key not in material_index:
        glass = alpha < 1.0
        material_index[key] = len(materials)
        materials.append(Material(
            name=name, base_color=(*_clamped(rgb), alpha),
            alpha_mode=AlphaMode.BLEND if glass else AlphaMode.OPAQUE,
            double_sided=glass, roughness=_GLASS_ROUGHNESS if glass else 1.0))
    return material_index[key]


def _clamped(rgb) -> tuple[float, float, float]:
    return tuple(min(1.0, max(0.0, c)) if math.isfinite(c) else 0.8 for c in rgb)


# -- building data -----------------------------------------------------------------------------

def _container_name(product) -> str:
    """The name of the storey a space belongs to (through IfcRelAggregates), else ""."""
    try:
        for rel in product.Decomposes or ():
            parent = rel.RelatingObject
            if parent.is_a("IfcBuildingStorey"):
                return parent.Name or ""
    except Exception:  # noqa: BLE001
        pass
    return ""


def _room(model, shape, element) -> RawRoom:
    positions, faces, _, _ = element
    product = model.by_id(shape.id)
    return RawRoom(name=_text(lambda: product.Name), long_name=_text(lambda: product.LongName),
                   storey=_container_name(product), positions=positions.copy(),
                   indices=faces.copy())


def _text(getter) -> str:
    try:
        value = getter()
    except Exception:  # noqa: BLE001
        return ""
    return "" if value is None else str(value)


def _storeys(model, scale: float) -> list[RawStorey]:
    """Each IfcBuildingStorey: its placement's world height (metres), else its Elevation."""
    import ifcopenshell.util.placement

    out = []
    for storey in model.by_type("IfcBuildingStorey"):
        height = None
        try:
            if storey.ObjectPlacement is not None:
                matrix = ifcopenshell.util.placement.get_local_placement(storey.ObjectPlacement)
                height = float(matrix[2, 3]) * scale
        except Exception:  # noqa: BLE001 - a broken placement: fall back on Elevation
            height = None
        if height is None or not math.isfinite(height) or abs(height) > MAX_COORD_M:
            elevation = getattr(storey, "Elevation", None)
            height = float(elevation) * scale if elevation is not None else None
        if height is not None and math.isfinite(height) and abs(height) <= MAX_COORD_M:
            out.append(RawStorey(name=_text(lambda: storey.Name), elevation=height))
    return out


def _degrees(compound) -> float | None:
    """IfcCompoundPlaneAngleMeasure (deg, min, sec[, millionths]) -> decimal degrees."""
    if compound is None:
        return None
    try:
        parts = [float(p) for p in compound]
    except (TypeError, ValueError):
        return None
    weights = (1.0, 1 / 60.0, 1 / 3600.0, 1 / 3.6e9)
    value = sum(p * w for p, w in zip(parts, weights))
    return value if math.isfinite(value) else None


def _north_deg(model) -> float | None:
    """Where true north lies, degrees clockwise seen from above from the model's +Y (which
    becomes the file frame's -Z): the model context's TrueNorth, else IfcMapConversion."""
    for context in model.by_type("IfcGeometricRepresentationContext"):
        if context.is_a("IfcGeometricRepresentationSubContext"):
            continue
        north = getattr(context, "TrueNorth", None)
        if north is not None:
            ratios = [float(v) for v in (north.DirectionRatios or ())][:2]
            if len(ratios) == 2 and math.hypot(*ratios) > 1e-12:
                return math.degrees(math.atan2(ratios[0], ratios[1])) % 360.0
    if model.schema != "IFC2X3":
        for conversion in model.by_type("IfcMapConversion"):
            a = getattr(conversion, "XAxisAbscissa", None)
            b = getattr(conversion, "XAxisOrdinate", None)
            if a is not None and b is not None and math.hypot(a, b) > 1e-12:
                return math.degrees(math.atan2(float(b), float(a))) % 360.0
    return None


def _site(model, warnings: list[str]) -> SitePlace | None:
    lat = lon = None
    for site in model.by_type("IfcSite"):
        lat = _degrees(getattr(site, "RefLatitude", None))
        lon = _degrees(getattr(site, "RefLongitude", None))
        if lat is not None or lon is not None:
            break
    if lat is not None and not -90.0 <= lat <= 90.0:
        warnings.append(f"IfcSite RefLatitude {lat:.6g} is not a latitude; ignored")
        lat = None
    if lon is not None and not -180.0 <= lon <= 180.0:
        warnings.append(f"IfcSite RefLongitude {lon:.6g} is not a longitude; ignored")
        lon = None
    if lat is None or lon is None:
        lat = lon = None
    try:
        north = _north_deg(model)
    except Exception:  # noqa: BLE001 - a broken TrueNorth: no north, not a failed load
        north = None
    if lat is None and north is None:
        return None
    return SitePlace(latitude_deg=lat, longitude_deg=lon, north_deg=north)
