"""``archwalk info FILE [--json] [--units ...] [--up y|z] [--no-cache]``: describe a model.

Prints the objects and their triangle counts, materials, textures (found or missing), the
bounds and size in metres in the file frame (metres, +Y up, see `archwalk.scene`), the units and
up axis (and whether they were guessed), the load warnings, and where the visitor starts
(`archwalk.walk.spawn`: eye, facing, why, the exterior doors found).  Exit 0; bad input exits 2.

``--json`` prints one JSON object instead; its keys are stable:

* ``file`` (str): the path as given.   ``format`` (str): reader key ("gltf", "obj", ...).
* ``units`` (str): "m", "cm", "mm", "in" or "ft"; ``unit_scale_m`` (float): metres per file
  unit; ``units_guessed`` (bool).
* ``up_axis`` (str): the file's up axis, "y" or "z"; ``up_guessed`` (bool).
* ``triangle_count``, ``vertex_count``, ``object_count`` (int).
* ``bounds_m``: {"min": [x, y, z], "max": [x, y, z]} and ``size_m``: [dx, dy, dz], metres,
  file frame;  ``origin_m``: [x, y, z], the scene frame's origin in the file frame.
* ``objects``: [{"name", "triangle_count", "primitive_count", "materials": [material index]}].
* ``materials``: [{"index", "name", "base_color": [r, g, b, a] linear, "alpha_mode"
  ("OPAQUE"|"MASK"|"BLEND"), "alpha_cutoff", "double_sided", "roughness", "metallic",
  "texture": null | {"name", "status": "found"|"missing", "path": str|null}}].
* ``textures``: [{"name", "status": "found"|"missing", "path": str|null, "width": int|null,
  "height": int|null, "materials": [material names using it]}] — one per distinct texture.
* ``warnings``: [str].
* ``storeys``: [{"name", "elevation_m"}] lowest first (file-frame height of each storey's
  level, metres); ``rooms``: [{"name", "long_name", "storey"}]; ``site``: null or
  {"latitude_deg", "longitude_deg", "north_deg"} (each may be null).  IFC models only; other
  formats give [] and null.
* ``spawn``: where the visitor starts (`archwalk.walk.spawn`), or null for a model of more than
  ``INFO_SPAWN_MAX_TRIANGLES`` triangles (the search needs the collision structure, seconds to
  build there): {"eye_m": [x, y, z] file frame metres, "yaw_deg" (0 looks north along -Z, 90
  east along +X), "facing" (compass word), "rule" ("marker", "entrance", "facade", "room" or
  "empty"), "reason" (one line), "entrances": [{"door_m": [x, y, z] the middle of the door's
  opening on the facade at threshold level, "width_m", "height_m", "facade" (compass word),
  "eye_m", "yaw_deg" (where to stand outside it, facing it), "standoff_m"}]}.
* ``door_leaves``: the door leaves that swing (`archwalk.walk.doors`, default door words), or
  null when the spawn is not searched: [{"name" (the object's), "width_m", "height_m",
  "thickness_m", "hinge_m": [x, y, z] file frame, the bottom of the hinge edge on the leaf's
  middle plane, "hinge_rule" ("handle", "frame gap" or "default"), "max_open_deg":
  [towards +t, towards -t]}].
"""

from __future__ import annotations

import argparse
import json
import sys

from archwalk.commands.common import add_load_arguments, load_scene_for_cli

INFO_SPAWN_MAX_TRIANGLES = 1_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from archwalk.loaders import supported_extensions

    parser.add_argument("file", metavar="FILE",
                        help=f"the model file ({' '.join(supported_extensions())})")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object with stable keys (documented in "
                             "archwalk/commands/info.py)")
    add_load_arguments(parser)


def run(args: argparse.Namespace) -> int:
    scene = load_scene_for_cli(args.file, args, print_warnings=False)  # listed in the report
    info = describe(scene, args.file)
    caster = _caster(scene)
    info["spawn"] = None if caster is None else _spawn(scene, caster)
    info["door_leaves"] = None if caster is None else _door_leaves(scene, caster)
    if args.json:
        json.dump(info, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(format_text(info))
    return 0


def _texture_entries(scene) -> tuple[list[dict], dict[int, dict]]:
    """Distinct textures (found ones by identity, missing ones by name) and each material's."""
    entries: list[dict] = []
    by_key: dict = {}
    per_material: dict[int, dict] = {}
    for index, mat in enumerate(scene.materials):
        tex = mat.base_color_texture
        if tex is not None:
            key = ("found", id(tex))
            entry = {"name": tex.name, "status": "found", "path": tex.source_path,
                     "width": int(tex.rgba.shape[1]), "height": int(tex.rgba.shape[0])}
        elif mat.missing_texture:
            key = ("missing", mat.missing_texture)
            entry = {"name": mat.missing_texture, "status": "missing",
                     "path": mat.missing_texture, "width": None, "height": None}
        else:
            continue
        if key not in by_key:
            entry["materials"] = []
            by_key[key] = entry
            entries.append(entry)
        by_key[key]["materials"].append(mat.name)
        per_material[index] = {k: by_key[key][k] for k in ("name", "status", "path")}
    return entries, per_material


def describe(scene, file) -> dict:
    """The JSON-ready description of ``scene`` (keys in the module docstring)."""
    lo, hi = scene.bounds_file()
    textures, per_material = _texture_entries(scene)
    materials = []
    for index, mat in enumerate(scene.materials):
        materials.append({
            "index": index,
            "name": mat.name,
            "base_color": [round(float(c), 6) for c in mat.base_color],
            "alpha_mode": getattr(mat.alpha_mode, "value", str(mat.alpha_mode)),
            "alpha_cutoff": float(mat.alpha_cutoff),
            "double_sided": bool(mat.double_sided),
            "roughness": float(mat.roughness),
            "metallic": float(mat.metallic),
            "texture": per_material.get(index),
        })
    objects = [{
        "name": obj.name,
        "triangle_count": obj.triangle_count,
        "primitive_count": len(obj.primitives),
        "materials": sorted({int(p.material) for p in obj.primitives}),
    } for obj in scene.objects]
    return {
        "file": str(file),
        "format": scene.source_format,
        "units": scene.units,
        "unit_scale_m": float(scene.unit_scale),
        "units_guessed": bool(scene.units_guessed),
        "up_axis": scene.up_axis,
        "up_guessed": bool(scene.up_guessed),
        "triangle_count": scene.triangle_count,
        "vertex_count": sum(len(p.positions) for _, p in scene.primitives()),
        "object_count": len(scene.objects),
        "bounds_m": {"min": [float(v) for v in lo], "max": [float(v) for v in hi]},
        "size_m": [float(v) for v in hi - lo],
        "origin_m": [float(v) for v in scene.origin_m],
        "objects": objects,
        "materials": materials,
        "textures": textures,
        "warnings": list(scene.warnings),
        "storeys": [{"name": st.name, "elevation_m": float(st.elevation_m)}
                    for st in getattr(scene, "storeys", [])],
        "rooms": [{"name": r.name, "long_name": r.long_name, "storey": r.storey}
                  for r in getattr(scene, "rooms", [])],
        "site": _site(getattr(scene, "site", None)),
    }


def _site(site) -> dict | None:
    if site is None:
        return None
    return {"latitude_deg": site.latitude_deg, "longitude_deg": site.longitude_deg,
            "north_deg": site.north_deg}


def _building_lines(info: dict) -> list[str]:
    """Storeys, rooms and site (IFC); nothing for models without them."""
    lines = []
    if info["storeys"]:
        lines.append(f"storeys ({len(info['storeys'])}):")
        lines.extend(f"  {st['name']}: elevation {st['elevation_m']:.3f} m"
                     for st in info["storeys"])
    if info["rooms"]:
        lines.append(f"rooms ({len(info['rooms'])}):")
        lines.extend(f"  {r['name']} {r['long_name']}".rstrip()
                     + (f" ({r['storey']})" if r["storey"] else "") for r in info["rooms"])
    site = info["site"]
    if site is not None:
        place = ("-" if site["latitude_deg"] is None
                 else f"{site['latitude_deg']:.6f}, {site['longitude_deg']:.6f}")
        north = "-" if site["north_deg"] is None else f"{site['north_deg']:.2f} deg"
        lines.append(f"site:      latitude, longitude {place}; true north {north}")
    return lines


def _caster(scene):
    """The walking caster (door leaves apart, `archwalk.walk.door_caster.walk_caster`) for the
    spawn search and the door list, or None for a very big model."""
    if scene.triangle_count > INFO_SPAWN_MAX_TRIANGLES:
        return None
    from archwalk.walk.door_caster import walk_caster
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.warmup import kernels_cached

    if sys.stderr.isatty() and not kernels_cached():
        # The spawn search casts rays: on a fresh machine that first compiles the collision
        # code (cached afterwards), which takes long enough that a silent wait looks hung.
        # Like the progress bars, only for a person at a terminal.
        print("archwalk: preparing the collision code for the spawn search (first run on this "
              "machine only; about a minute)", file=sys.stderr, flush=True)
    return walk_caster(scene, WalkOptions())


def _spawn(scene, caster) -> dict:
    """The spawn search's answer (JSON-ready)."""
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.spawn import find_spawn

    return find_spawn(scene, WalkOptions(), caster).to_json()


def _door_leaves(scene, caster) -> list[dict]:
    """The swinging door leaves ``caster`` found (JSON-ready, file frame)."""
    doors = getattr(caster, "doors", None)
    out = []
    for leaf in [] if doors is None else doors.leaves:
        edge = leaf.centre + leaf.hinge_end * 0.5 * leaf.width_m * leaf.width_axis
        edge[1] = leaf.bottom_y_m
        out.append({"name": leaf.name, "width_m": leaf.width_m, "height_m": leaf.height_m,
                    "thickness_m": leaf.thickness_m,
                    "hinge_m": [float(v) for v in scene.to_file_frame(edge)],
                    "hinge_rule": leaf.hinge_rule,
                    "max_open_deg": [leaf.max_open_deg[1], leaf.max_open_deg[-1]]})
    return out


def _door_lines(leaves: list[dict] | None) -> list[str]:
    if not leaves:
        return []
    lines = [f"door leaves ({len(leaves)}):"]
    for leaf in leaves:
        lines.append(f"  {leaf['name']}: {leaf['width_m']:.2f} x {leaf['height_m']:.2f} m, "
                     f"hinge at {_vec(leaf['hinge_m'])} m ({leaf['hinge_rule']})")
    return lines


def _spawn_lines(spawn: dict | None, triangles: int) -> list[str]:
    if spawn is None:
        return [f"spawn:     not searched ({triangles} triangles; more than "
                f"{INFO_SPAWN_MAX_TRIANGLES})"]
    lines = [f"spawn:     eye {_vec(spawn['eye_m'])} m (file frame), facing "
             f"{spawn['facing']} (yaw {spawn['yaw_deg']:.1f} deg)",
             f"           {spawn['reason']}",
             f"exterior doors ({len(spawn['entrances'])}):"]
    for door in spawn["entrances"]:
        lines.append(f"  {door['width_m']:.2f} m wide, {door['facade']} facade, at "
                     f"{_vec(door['door_m'])} m; start {_vec(door['eye_m'])} m, yaw "
                     f"{door['yaw_deg']:.1f} deg")
    return lines


def _vec(values, digits=3) -> str:
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def format_text(info: dict) -> str:
    """The human-readable report of a `describe` result."""
    guessed = lambda flag: " (guessed)" if flag else ""  # noqa: E731
    lines = [
        f"file:      {info['file']}",
        f"format:    {info['format']}",
        f"units:     {info['units']} ({info['unit_scale_m']:g} m per unit){guessed(info['units_guessed'])}",
        f"up axis:   +{info['up_axis'].upper()}{guessed(info['up_guessed'])}",
        f"triangles: {info['triangle_count']}   vertices: {info['vertex_count']}",
        f"bounds:    min {_vec(info['bounds_m']['min'])} m  max {_vec(info['bounds_m']['max'])} m"
        "  (file frame, +Y up)",
        f"size:      {_vec(info['size_m'], 2)} m",
        f"objects ({info['object_count']}):",
    ]
    width = max([len(o["name"]) for o in info["objects"]] + [4])
    for obj in info["objects"]:
        lines.append(f"  {obj['name']:<{width}}  {obj['triangle_count']:>9} triangles")
    lines.append(f"materials ({len(info['materials'])}):")
    for mat in info["materials"]:
        colour = ", ".join(f"{c:.3f}" for c in mat["base_color"])
        tex = mat["texture"]
        tex_text = "" if tex is None else f"  texture {tex['name']} ({tex['status']})"
        lines.append(f"  {mat['name']}: base colour ({colour}) {mat['alpha_mode']}{tex_text}")
    lines.append(f"textures ({len(info['textures'])}):")
    for tex in info["textures"]:
        size = f" {tex['width']}x{tex['height']}" if tex["width"] else ""
        lines.append(f"  {tex['status']:<7} {tex['path'] or tex['name']}{size}")
    lines.append(f"warnings ({len(info['warnings'])}):")
    lines.extend(f"  {w}" for w in info["warnings"])
    lines.extend(_building_lines(info))
    if "spawn" in info:
        lines.extend(_spawn_lines(info["spawn"], info["triangle_count"]))
    lines.extend(_door_lines(info.get("door_leaves")))
    return "\n".join(lines) + "\n"
