"""From a reader's `RawScene` (file units, file axes, float64) to the normalised `Scene`
(metres, +Y up, float32 positions in the scene frame around a float64 origin).

Steps, in order:

1. **Validation.**  Positions with NaN/inf are an `InputError` naming the object; indices must be
   in range; coordinates beyond ``MAX_FILE_COORD`` (1e11 file units: a UTM
   northing in millimetres is ~5e9, and float64 still resolves 1e-5 units there) are refused; a model with no
   triangles at all is refused.  NaN/inf or zero-length normals and NaN/inf uvs are repaired
   (normals recomputed, uvs set to 0) with a warning.  Degenerate (zero-area) triangles are kept:
   the renderer draws nothing for them and the ray caster never hits them; more than
   ``DEGENERATE_WARN_FRACTION`` of them get a warning, as they hint at a broken export.
2. **Units** (metres per file unit).  ``options.units`` wins; else the format's own unit
   (glTF: m, 3MF: mm); else guessed from the largest bounding-box extent ``E`` (file units):
   if ``E`` metres is a plausible building or site (``PLAUSIBLE_M`` = 2..500 m) the file is
   metres; otherwise m, cm or mm is chosen whose result lies nearest, on a log scale, to a house
   (``HOUSE_M`` = 5..50 m), preferring mm over cm over m on a tie (CAD exports are mostly mm).
   In effect: E <= 500 is m, 500 < E < 5000 is cm, E >= 5000 is mm; so 300 units is m,
   1200 is cm (12 m), 5000 is mm (5 m; 50 m in cm ties and mm wins), 30000 is mm (30 m).
   A 2.8 m object in mm (E = 2800) comes out 28 m: such small single objects need ``--units``.
   Inches and feet are never guessed: the user says ``--units in|ft``.
3. **Up axis.**  ``options.up`` wins; else the reader's ``native_up`` (glTF, OBJ, three.js: y;
   STL, 3MF: z; DAE: what the file declares).  PLY and OFF have no convention (scanners and CAD
   write Z-up, Blender Y-up): when their reader says "y", the model is taken as Z-up if its Z
   extent is the smallest and under ``Z_UP_GUESS_RATIO`` (0.9) of its Y extent — buildings are
   wider than tall, so the smallest extent is the height.  Z-up becomes Y-up by the rotation
   (x, y, z) -> (x, z, -y) (a proper rotation, so winding and handedness are kept), applied to
   positions, normals and the objects' world transforms.
4. **Origin.**  Bounds are computed in float64 after scaling and rotation; ``origin_m`` is their
   centre rounded to a whole metre; positions are stored as float32 ``file - origin``, so a
   georeferenced model at x ~ 5e5 m keeps sub-millimetre precision.
5. **Normals.**  File normals are rotated and renormalised; missing ones are computed with hard
   edges split at ``options.crease_angle_deg`` (`archwalk.loaders.normals`), after welding
   bit-identical vertices (`normals.weld`) so that triangle soups such as STL can be smoothed.
6. **Instance groups.**  Primitives a reader tagged as copies of one local geometry
   (``RawPrimitive.instance_key``) become `archwalk.scene.InstanceGroup`s: each copy's matrix
   relative to the first, in the scene frame (``A W_k W_0^-1 A^-1`` with ``A`` this scaling,
   rotation and origin shift).  Copies whose relative matrix mirrors or shears are left out
   (the renderer draws them as they are); a group needs two members.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from archwalk.errors import InputError
from archwalk.loaders.normals import (degenerate_count, scene_normals,
                                      smooth_vertex_normals, use_compiled)
from archwalk.loaders.options import LoadOptions
from archwalk.loaders.raw import Progress, RawScene
from archwalk.loaders.split_budget import SplitBudget
from archwalk.scene import (InstanceGroup, Material, Primitive, Room, Scene, SceneObject,
                            Storey)

UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
GUESSED_UNITS = ("mm", "cm", "m")  # tie-break order: first wins
PLAUSIBLE_M = (2.0, 500.0)
HOUSE_M = (5.0, 50.0)
MAX_FILE_COORD = 1e11
MAX_SIZE_M = 1e7
DEGENERATE_WARN_FRACTION = 0.01
# Formats whose specification fixes the up axis; for the others it is a convention (guessed).
FORMATS_WITH_DEFINED_UP = {"gltf", "threejs", "3mf", "dae", "ifc"}
# Formats without an up convention: the up axis is guessed from the model's shape.
UP_GUESSED_FROM_SHAPE = {"ply", "off"}
Z_UP_GUESS_RATIO = 0.9
# (x, y, z) -> (x, z, -y): file Z-up to +Y up.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def guess_units(largest_extent: float) -> str:
    """The unit name ("m", "cm" or "mm") guessed from the model's largest bounding-box extent in
    file units (rule and thresholds in the module docstring)."""
    extent = float(largest_extent)
    if not np.isfinite(extent) or extent <= 0.0:
        return "m"
    if PLAUSIBLE_M[0] <= extent <= PLAUSIBLE_M[1]:
        return "m"
    lo, hi = np.log10(HOUSE_M[0]), np.log10(HOUSE_M[1])

    def distance(unit: str) -> float:
        size = np.log10(extent * UNIT_SCALES[unit])
        return max(lo - size, size - hi, 0.0)

    best = min(distance(u) for u in GUESSED_UNITS)
    # 1e-9 decades absorbs rounding, e.g. 5000 * 0.01 = 50.000000000000007.
    return next(u for u in GUESSED_UNITS if distance(u) <= best + 1e-9)


def guess_up(extent) -> str:
    """"z" when the Z extent (file units) is the smallest of the three and under
    ``Z_UP_GUESS_RATIO`` of the Y extent (a building lying on its side if read as +Y up), else
    "y"."""
    x, y, z = (float(v) for v in extent)
    return "z" if z <= x and z < Z_UP_GUESS_RATIO * y else "y"


def _check_choice(value, allowed, flag):
    if value is not None and value not in allowed:
        raise InputError(flag, f"'{value}' is not one of {', '.join(allowed)}")


def normalize(raw: RawScene, path, options: LoadOptions | None = None,
              progress: Progress = None) -> Scene:
    """Normalise ``raw`` (read from ``path``) into a `Scene` (see the module docstring).

    Raises `InputError` (source = ``path``) for a model that cannot be shown.
    """
    options = options or LoadOptions()
    _check_choice(options.units, tuple(UNIT_SCALES), "--units")
    _check_choice(options.up, ("y", "z"), "--up")
    crease = float(options.crease_angle_deg)
    if not 0.0 <= crease <= 180.0:
        raise InputError("crease_angle_deg", f"{crease} is not an angle between 0 and 180 degrees")
    source = os.fspath(path)
    warnings = list(raw.warnings)
    materials = list(raw.materials)
    prims = _validated_primitives(raw, source, materials, warnings)
    if not prims:
        raise InputError(source, "the model has no triangles")

    # column by column: 6x faster than min(axis=0) over (N,3) rows
    lo = np.array([min(float(p[1][:, k].min()) for p in prims) for k in range(3)])
    hi = np.array([max(float(p[1][:, k].max()) for p in prims) for k in range(3)])
    if max(np.abs(lo).max(), np.abs(hi).max()) > MAX_FILE_COORD:
        raise InputError(source, f"coordinates reach {max(np.abs(lo).max(), np.abs(hi).max()):.3g} "
                         f"file units (more than {MAX_FILE_COORD:.0g}); the file looks corrupt")

    if options.units is not None:
        units, guessed_units = options.units, False
    elif raw.native_units is not None and raw.native_units in UNIT_SCALES:
        units, guessed_units = raw.native_units, False
    else:
        units, guessed_units = guess_units(float((hi - lo).max())), True
    scale = UNIT_SCALES[units]

    up = options.up or (raw.native_up if raw.native_up in ("y", "z") else "y")
    if options.up is None and raw.format in UP_GUESSED_FROM_SHAPE and up == "y":
        up = guess_up(hi - lo)
    up_guessed = options.up is None and raw.format not in FORMATS_WITH_DEFINED_UP
    rotation = Z_UP_TO_Y_UP if up == "z" else np.eye(3)
    linear = scale * rotation

    # Bounds after scaling/rotation, in float64: the corners of the file-unit box map exactly
    # (an axis permutation with sign and a positive scale).
    corners = np.array([lo, hi]) @ linear.T
    lo_m, hi_m = corners.min(axis=0), corners.max(axis=0)
    size_m = float((hi_m - lo_m).max())
    if size_m > MAX_SIZE_M:
        raise InputError(source, f"the model is {size_m:.3g} m across in {units} "
                         f"(more than {MAX_SIZE_M:.0g} m); try --units")
    origin = np.round((lo_m + hi_m) / 2.0).astype(np.float64)

    objects = [SceneObject(name=o.name, world_transform=_world(o.world_transform, linear))
               for o in raw.objects]
    total = sum(len(p[2]) for p in prims)
    # One choice for the whole model: the compiled kernels' fixed cost is paid once.
    compiled = use_compiled(sum(len(p[2]) for p in prims if p[3].normals is None))
    done = degenerate = 0
    copies: dict[tuple, list] = {}   # instance key -> [(object, primitive index, file world)]
    names = [objects[item[0]].name for item in prims]
    for item, (primitive, prim_degenerate, prim_warnings) in zip(
            prims, _normalised_primitives(prims, names, linear, rotation, origin, crease,
                                          compiled)):
        obj_index, rprim = item[0], item[3]
        warnings.extend(prim_warnings)
        degenerate += prim_degenerate
        objects[obj_index].primitives.append(primitive)
        if rprim.instance_key is not None and rprim.instance_world is not None:
            copies.setdefault(rprim.instance_key, []).append(
                (obj_index, len(objects[obj_index].primitives) - 1, rprim.instance_world))
        done += len(primitive.indices)
        if progress is not None:
            progress(done / total, "computing normals")

    if degenerate == total:
        # Nothing would be drawn and nothing collides: as useless as an empty file.
        raise InputError(source, f"the model has no surface: all {total} triangles have zero "
                                 "area")
    if degenerate and degenerate >= DEGENERATE_WARN_FRACTION * total:
        warnings.append(f"{degenerate} of {total} triangles have zero area (kept; they draw nothing)")
    storeys = sorted((Storey(name=st.name, elevation_m=float(st.elevation) * scale)
                      for st in raw.storeys), key=lambda st: st.elevation_m)
    return Scene(objects=objects, materials=materials, origin_m=origin, source_path=source,
                 source_format=raw.format, unit_scale=scale, units=units,
                 units_guessed=guessed_units, up_axis=up, up_guessed=up_guessed,
                 warnings=_dedupe(warnings), storeys=storeys,
                 rooms=_rooms(raw, linear, origin), site=raw.site,
                 instance_groups=_instance_groups(copies, linear, origin))


SIMILARITY_TOLERANCE = 1e-6   # relative: |L^T L - s^2 I| below this x s^2 counts as a similarity


def _instance_groups(copies: dict, linear: np.ndarray, origin: np.ndarray) -> list[InstanceGroup]:
    """`InstanceGroup`s from {key: [(object index, primitive index, file-unit world 4x4)]}."""
    to_scene = np.eye(4)
    to_scene[:3, :3] = linear
    to_scene[:3, 3] = -origin
    from_scene = np.linalg.inv(to_scene)
    groups = []
    for members in copies.values():
        if len(members) < 2:
            continue
        base = np.asarray(members[0][2], np.float64)
        if not abs(np.linalg.det(base[:3, :3])) > 1e-300:
            continue
        base_inv = np.linalg.inv(base)
        keep, mats = [], []
        for obj, prim, world in members:
            rel = to_scene @ np.asarray(world, np.float64) @ base_inv @ from_scene
            if _is_similarity(rel[:3, :3]):
                keep.append((obj, prim))
                mats.append(rel)
        if len(keep) >= 2:
            mats[0] = np.eye(4)   # exactly: member 0 is drawn from its own arrays
            groups.append(InstanceGroup(members=np.asarray(keep, np.int64).reshape(-1, 2),
                                        transforms=np.asarray(mats, np.float64)))
    return groups


def _is_similarity(m3: np.ndarray) -> bool:
    """A rotation times a positive uniform scale (what per-instance matrices may hold)."""
    gram = m3.T @ m3
    s2 = float(np.trace(gram)) / 3.0
    return bool(np.linalg.det(m3) > 0.0 and s2 > 0.0
                and np.abs(gram - s2 * np.eye(3)).max() <= SIMILARITY_TOLERANCE * s2)


def _rooms(raw: RawScene, linear: np.ndarray, origin: np.ndarray) -> list[Room]:
    """The raw room volumes as triangles in the scene frame (same scale, rotation and origin as
    the drawn geometry); rooms with no triangles or non-finite vertices are dropped."""
    out = []
    for room in raw.rooms:
        positions = np.asarray(room.positions, dtype=np.float64).reshape(-1, 3)
        indices = np.asarray(room.indices, dtype=np.int64).reshape(-1, 3)
        if not len(indices) or not np.all(np.isfinite(positions)) \
                or indices.min() < 0 or indices.max() >= len(positions):
            continue
        local = positions @ linear.T - origin
        out.append(Room(name=room.name, long_name=room.long_name, storey=room.storey,
                        triangles=np.ascontiguousarray(local[indices], dtype=np.float32)))
    return out


def _validated_primitives(raw: RawScene, source: str, materials: list[Material],
                          warnings: list[str]):
    """[(object index, positions (N,3) float32 or float64, indices (M,3) of an integer type,
    raw primitive, material index)] for every primitive with triangles; raises `InputError` for
    NaN positions and bad indices.  The reader's arrays as they are where their types will do:
    each primitive's float64 / int64 copies are made only while it is normalised, so a big
    model does not hold them all at once."""
    out = []
    fallback_material = None
    for obj_index, obj in enumerate(raw.objects):
        for rprim in obj.primitives:
            positions = np.asarray(rprim.positions)
            if positions.dtype not in (np.float32, np.float64):
                positions = positions.astype(np.float64)
            indices = np.asarray(rprim.indices)
            if indices.size == 0:
                continue
            if positions.ndim != 2 or positions.shape[1] != 3 or indices.ndim != 2 \
                    or indices.shape[1] != 3:
                # A reader broke the RawPrimitive contract: our bug, not the user's file.
                raise RuntimeError(f"{raw.format} reader gave object '{obj.name}' positions "
                                   f"{positions.shape} and indices {indices.shape}")
            # the quick test first: counting per row costs 20x more
            bad = 0 if np.isfinite(positions).all() else \
                int(np.count_nonzero(~np.all(np.isfinite(positions), axis=1)))
            if bad:
                raise InputError(source, f"object '{obj.name}' has {bad} "
                                 f"vert{'ex' if bad == 1 else 'ices'} with NaN or infinite coordinates")
            if not np.issubdtype(indices.dtype, np.integer):
                raise InputError(source, f"object '{obj.name}' has non-integer face indices")
            if indices.min() < 0 or indices.max() >= len(positions):
                raise InputError(source, f"object '{obj.name}' has face indices outside its "
                                 f"{len(positions)} vertices")
            material = int(rprim.material)
            if not 0 <= material < len(materials):
                if fallback_material is None:
                    fallback_material = len(materials)
                    materials.append(Material(name="default"))
                    warnings.append(f"object '{obj.name}' refers to a material that does not "
                                    "exist; using a default grey")
                material = fallback_material
            out.append((obj_index, positions, indices, rprim, material))
    return out


def _rows_times(rows: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``rows @ m.T`` in float64 for (N,3) float32 or float64 rows and a 3x3 ``m`` that is a
    scaled signed axis permutation (what units and the up axis make): one product per
    coordinate, the same values (up to the sign of a zero), always in a new array.  A 900k x 3 matmul took 0.5 s
    on the shared 2-core machine (OpenBLAS's threads stall when the cores are busy), this
    ~0.02 s.  Other matrices take the matmul."""
    column = np.argmax(np.abs(m), axis=1)
    factor = m[np.arange(3), column]
    if np.count_nonzero(m) != 3 or len(set(column.tolist())) != 3:
        return np.asarray(rows, dtype=np.float64) @ m.T
    if np.array_equal(column, [0, 1, 2]):
        return rows * factor if np.any(factor != 1.0) else rows.astype(np.float64)
    return rows[:, column] * factor     # float64: factor is


def _world(transform, linear: np.ndarray) -> np.ndarray:
    """A node's world transform (file units/axes) into the file frame (metres, +Y up)."""
    m = np.asarray(transform, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        m = np.eye(4)
    a = np.eye(4)
    a[:3, :3] = linear
    return a @ m


# Models at least this big (triangles) normalise their primitives on two threads: the compiled
# kernels and numpy's array loops release the interpreter lock, so two meshes go at once.
PARALLEL_MIN_TRIANGLES = 1_000_000
_PARALLEL_WORKERS = 2


def _normalised_primitives(prims, names, linear, rotation, origin, crease: float,
                           compiled: bool):
    """(Primitive, zero-area triangles, warnings) of each of ``prims`` (`_validated_primitives`
    items), in their order; ``names`` the objects' names for the warnings.  Positions go to the
    scene frame (``linear`` then minus ``origin``, metres).  Meshes whose normals are computed
    are split within one `split_budget.SplitBudget` (what runs at once, and its scratch)."""
    pooled = len(prims) >= 2 and sum(len(item[2]) for item in prims) >= PARALLEL_MIN_TRIANGLES
    # largest first on the pool, so that the threads end together (the results still come
    # back in file order)
    order = (sorted(range(len(prims)), key=lambda k: -len(prims[k][2])) if pooled
             else range(len(prims)))
    split = [k for k in order if prims[k][3].normals is None]    # meshes whose normals are made
    ticket = {k: i for i, k in enumerate(split)}
    budget = SplitBudget([len(prims[k][2]) for k in split])

    def one(k: int):
        _, positions, indices, rprim, material = prims[k]
        workspace, alone = budget.take(ticket[k]) if k in ticket else (None, True)
        try:
            # a mesh split beside another splits on one thread: the meshes take both cores
            # (with its passes on two as well, the 5 M estate's first load was slower)
            return _normalised_primitive(positions, indices, rprim, material, names[k], linear,
                                         rotation, origin, crease, compiled, workspace,
                                         None if alone or not pooled else 1)
        finally:
            if k in ticket:
                budget.give_back(ticket[k], workspace)

    if not pooled:
        return map(one, range(len(prims)))
    pool = ThreadPoolExecutor(max_workers=_PARALLEL_WORKERS,
                              thread_name_prefix="archwalk-normalise")
    futures = {k: pool.submit(one, k) for k in order}
    pool.shutdown(wait=False)
    return (futures[k].result() for k in range(len(prims)))


def _normalised_primitive(positions, indices, rprim, material, name: str, linear, rotation,
                          origin, crease: float, compiled: bool, workspace, split_threads):
    """One primitive of `normalize`: (Primitive, zero-area triangles, its warnings);
    ``split_threads`` as `normals.scene_normals`' ``threads``."""
    warnings: list[str] = []
    local = _rows_times(positions, linear)   # a new array: shifted in place
    local -= origin
    uvs = _clean_uvs(rprim.uvs, len(local), name, warnings)
    normals = _clean_normals(rprim.normals, rotation, local, indices, name, warnings)
    if normals is None:
        # the split counts the zero-area triangles on its way
        local, normals, uvs, indices, degenerate = scene_normals(
            local, indices, crease, uvs, compiled, workspace, split_threads)
    else:
        degenerate = degenerate_count(local, indices, compiled)
    primitive = Primitive(
        positions=np.ascontiguousarray(local, dtype=np.float32),
        normals=np.ascontiguousarray(normals, dtype=np.float32),
        uvs=None if uvs is None else np.ascontiguousarray(uvs, dtype=np.float32),
        indices=np.ascontiguousarray(indices, dtype=np.uint32).reshape(-1, 3),
        material=material,
    )
    return primitive, degenerate, warnings


def _clean_uvs(uvs, count: int, name: str, warnings: list[str]):
    if uvs is None:
        return None
    with np.errstate(invalid="ignore"):  # a signalling NaN in the file warns when cast
        uvs = np.asarray(uvs, dtype=np.float64)
    if uvs.shape != (count, 2):
        warnings.append(f"object '{name}': texture coordinates do not match its vertices; ignored")
        return None
    bad = ~np.all(np.isfinite(uvs), axis=1)
    if np.any(bad):
        uvs = uvs.copy()
        uvs[bad] = 0.0
        warnings.append(f"object '{name}': {int(bad.sum())} texture coordinates were NaN or "
                        "infinite; set to 0")
    return uvs


def _clean_normals(normals, rotation, local, indices, name: str, warnings: list[str]):
    """The file's normals rotated to +Y up and renormalised, repaired where NaN or zero; None
    when the file gave none (or unusable ones) and they must be computed."""
    if normals is None:
        return None
    # NaN/inf (even signalling NaN) normals from the file are repaired below, without numpy
    # printing RuntimeWarnings on the way.
    with np.errstate(invalid="ignore", over="ignore"):
        normals = np.asarray(normals, dtype=np.float64)
        if normals.shape != local.shape:
            warnings.append(f"object '{name}': normals do not match its vertices; recomputed")
            return None
        normals = _rows_times(normals, rotation)
        length = np.linalg.norm(normals, axis=1)
    bad = ~np.isfinite(length) | (length < 1e-12)
    out = np.zeros_like(normals)
    np.divide(normals, length[:, None], out=out, where=~bad[:, None])
    if np.any(bad):
        out[bad] = smooth_vertex_normals(local, indices)[bad]
        warnings.append(f"object '{name}': {int(bad.sum())} normals were NaN, infinite or zero; "
                        "recomputed")
    return out


def _dedupe(items: list[str]) -> list[str]:
    seen, out = set(), []
    for item in items:
        if item not in seen:
            seen.add(item)
            out.append(item)
    return out
