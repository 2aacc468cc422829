"""``archwalk walk FILE [--start X,Y,Z] [--dir X,Y,Z] [--distance M] [--mode walk|fly]
[--collision ray|idbuffer|both] [--doors auto|key|off] [--speed M_PER_S] [--fps N] [--json]
[--replay FILE]``.

Simulates a visitor walking through the model with the same `Controller` the viewer uses: from
``--start`` (the eye, file frame, metres; default: the spawn point, `archwalk.walk.spawn`)
along ``--dir`` (file frame; its y is ignored in walk mode; default: the spawn facing) for
``--distance`` metres of path, one `FrameInput` per frame at ``--fps``, holding "forward".  The
walk ends when the path is that long, or when the body has made no progress for half a second
(blocked).  ``--replay`` instead feeds a recorded walk (`archwalk.walk.recording`).

Prints (``--json``: one object with these keys): ``start_m`` / ``end_m`` (eye, file frame),
``travelled_m`` (path length: horizontal in walk mode, 3-D in fly mode), ``requested_m``,
``blocked`` (bool), ``blocked_at_m`` (eye where it stopped, or null), ``blocked_by`` (the name of
the object in the way, or null), ``floor_y_m`` (file-frame height of the last floor stood on, or
null), ``min_clearance_m`` (the smallest distance between the body above step height and any
triangle along the path; null when nothing came within 2 m), ``steps``, ``simulated_s``,
``mode``, ``collision``, ``disagreements`` and ``compared`` (ray vs ID buffer, "both" only),
``rooms`` (the rooms passed through, in order: `archwalk.walk.room_lookup.rooms_along` at
``ROOM_PROBE_M`` above the feet; empty for models without rooms, i.e. all but IFC),
``doors_opened`` (the names of the objects whose door leaves opened, in order; ``--doors``:
`WalkOptions.door_opening`, default "auto": a leaf swings open as the walk comes up to it,
`archwalk.walk.door_motion`; the ID-buffer probe draws the leaves where they swung).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from archwalk.commands.common import add_load_arguments, load_scene_for_cli
from archwalk.errors import InputError
from archwalk.options_schema import spec_of
from archwalk.walk.options import WalkOptions

CLEARANCE_REACH_M = 2.0
STUCK_WINDOW_S = 0.5
STUCK_PROGRESS_M = 0.01
ROOM_PROBE_M = 0.5  # rooms are looked up this far above the feet (inside a room's volume)


def _vector(text: str, flag: str) -> np.ndarray:
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
        raise InputError(flag, f"expected three finite numbers X,Y,Z, got {text!r}")
    return np.array(parts, dtype=np.float64)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="the model file")
    parser.add_argument("--start", metavar="X,Y,Z", help="eye position, file frame, metres; write --start=-1,1.7,2 when X is negative "
                        "(default: the model's spawn point)")
    parser.add_argument("--dir", metavar="X,Y,Z", help="walking direction, file frame "
                        "(y ignored in walk mode; default: the spawn facing)")
    parser.add_argument("--distance", type=float, default=10.0, metavar="M",
                        help="path length to walk, metres (default 10)")
    parser.add_argument("--mode", choices=["walk", "fly"], default="walk")
    parser.add_argument("--collision", choices=["ray", "idbuffer", "both"], default="ray",
                        help="CPU ray casts, the GPU object-ID buffer, or both compared")
    parser.add_argument("--doors", choices=spec_of(WalkOptions, "door_opening").choices,
                        default=None, help="door leaves: open as the walk comes up to them "
                        "(auto, the default), only on E (key; a straight walk presses none), "
                        "or never (off: doors are walls)")
    parser.add_argument("--speed", type=float, default=None, metavar="M_PER_S",
                        help="walking speed (default: the settings' walk speed, 1.4)")
    parser.add_argument("--fps", type=float, default=60.0, metavar="N",
                        help="frames per second simulated (default 60)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--replay", metavar="FILE", help="replay a recorded walk instead")
    add_load_arguments(parser)


def _check(args) -> None:
    if not (math.isfinite(args.distance) and 0.0 < args.distance <= 100_000.0):
        raise InputError("--distance", f"must be between 0 and 100000 metres, got {args.distance}")
    if args.speed is not None and not (math.isfinite(args.speed) and 0.0 < args.speed <= 1000.0):
        raise InputError("--speed", f"must be between 0 and 1000 m/s, got {args.speed}")
    if not (math.isfinite(args.fps) and 1.0 <= args.fps <= 1000.0):
        raise InputError("--fps", f"must be between 1 and 1000, got {args.fps}")


def _offscreen_collider(kind: str, scene, caster, options):
    """`archwalk.probe.factory.make_collider` for ``--collision``, on an offscreen EGL context of
    its own (released with the rest), with the synchronous ID-buffer probe: exact per-step
    answers, and a simulated walk draws no frames a late read-back could overlap with."""
    from archwalk.probe.factory import make_collider as make

    if kind == "ray":
        return make(kind, scene, caster, options)
    from archwalk.render.context import create_offscreen_context

    ctx = create_offscreen_context()
    try:
        collider, resources = make(kind, scene, caster, options, ctx, asynchronous=False)
    except BaseException:
        ctx.release()
        raise
    return collider, resources + [ctx]


def _clearance(controller, caster) -> float:
    body = controller.body
    a, b, _ = body._segment(lifted=True)
    _, _, _, dist = caster.capsule_contacts(a, b, body.radius + CLEARANCE_REACH_M)
    return float(np.min(dist)) - body.radius if len(dist) else math.inf


def run(args: argparse.Namespace) -> int:
    from archwalk import settings as settings_mod
    from archwalk.walk.door_caster import walk_caster
    from archwalk.walk.input import FrameInput
    from archwalk.walk.recording import Replayer
    from archwalk.walk.spawn import spawn_pose

    _check(args)
    replay = Replayer(args.replay) if args.replay else None
    scene = load_scene_for_cli(args.file, args)
    options = replay.options if replay else settings_mod.Settings().walk
    if args.doors is not None:
        options.door_opening = args.doors
    caster = walk_caster(scene, options)  # scene frame; door leaves swing unless "off"
    options.mode = args.mode if not replay else options.mode
    options.collision = args.collision
    if args.speed is not None:
        options.walk_speed_m_s = float(args.speed)
    collider, resources = _offscreen_collider(args.collision, scene, caster, options)
    try:
        if replay:
            ctrl = replay.make_controller(collider, origin_m=scene.origin_m)
            frames, vertical = list(replay), 0.0
        else:
            ctrl, vertical = _straight_walk(args, scene, caster, collider, options, spawn_pose)
            frames = None
        report = _simulate(ctrl, frames, vertical, caster, args, scene, options, FrameInput)
    finally:
        for res in resources:
            res.release()
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(format_text(report))
    return 0


def _straight_walk(args, scene, caster, collider, options, spawn_pose):
    from archwalk.walk.controller import Controller

    if args.start is None or args.dir is None:
        spawn_eye, spawn_yaw = spawn_pose(scene, options, caster)
    start = _vector(args.start, "--start") if args.start else spawn_eye
    if args.dir:
        d = _vector(args.dir, "--dir")
    else:
        y = math.radians(spawn_yaw)
        d = np.array([math.sin(y), 0.0, -math.cos(y)])
    horiz = math.hypot(d[0], d[2])
    if args.mode == "walk" and horiz < 1e-9:
        raise InputError("--dir", "needs a horizontal component in walk mode (its y is ignored)")
    if np.linalg.norm(d) < 1e-12:
        raise InputError("--dir", "must not be zero")
    yaw = math.degrees(math.atan2(d[0], -d[2])) if horiz > 1e-12 else 0.0
    pitch = 0.0 if args.mode == "walk" else math.degrees(math.atan2(d[1], horiz))
    vertical_only = args.mode == "fly" and horiz < 1e-9
    ctrl = Controller(options, collider, eye_m=start, yaw_deg=yaw,
                      pitch_deg=0.0 if vertical_only else pitch, origin_m=scene.origin_m)
    return ctrl, (float(np.sign(d[1])) if vertical_only else 0.0)


def _simulate(ctrl, frames, vertical, caster, args, scene, options, FrameInput) -> dict:
    """Run the frames (or the straight walk when ``frames`` is None; ``vertical`` +-1 for a
    straight up/down flight) and build the report."""
    start = ctrl.eye_m
    frame_s = 1.0 / float(args.fps)
    fly = ctrl.mode == "fly"
    travelled = 0.0
    clearance = _clearance(ctrl, caster)
    history = [(0.0, 0.0)]  # (simulated time, path length) for the stuck test
    sim_t = 0.0
    blocked = False
    speed = float(options.walk_speed_m_s)
    if frames is None:
        max_t = args.distance / speed * 4.0 + 2.0
    prev = ctrl.eye_m
    path = [ctrl.feet_m]
    index = 0
    while True:
        if frames is not None:
            if index >= len(frames):
                break
            frame = frames[index]
            index += 1
        else:
            remaining = args.distance - travelled
            if remaining <= 1e-9 or sim_t >= max_t:
                break
            amount = min(1.0, remaining / (speed * frame_s))
            frame = (FrameInput(frame_s=frame_s, up=amount * vertical) if vertical
                     else FrameInput(frame_s=frame_s, forward=amount))
        ctrl.update(frame)
        sim_t += min(max(frame.frame_s if math.isfinite(frame.frame_s) else 0.0, 0.0),
                     options.max_frame_s)
        eye = ctrl.eye_m
        delta = eye - prev
        travelled += float(np.linalg.norm(delta if fly else delta[[0, 2]]))
        prev = eye
        path.append(ctrl.feet_m)
        clearance = min(clearance, _clearance(ctrl, caster))
        history.append((sim_t, travelled))
        if frames is None:
            old = [h for h in history if h[0] <= sim_t - STUCK_WINDOW_S]
            if old and travelled - old[-1][1] < STUCK_PROGRESS_M:
                blocked = True
                break
    finish = getattr(ctrl.collider, "finish", None)
    if finish is not None:
        finish()  # "both": compare the ID-buffer probes still in flight
    stats = ctrl.stats
    if frames is None and not blocked and travelled < args.distance - 1e-3:
        blocked = True  # ran out of time (sliding along a wall, falling, ...)
    by = stats.get("blocked_by")
    name = scene.objects[by].name if blocked and by is not None and 0 <= by < len(scene.objects) else None
    return {
        "file": args.file, "mode": ctrl.mode, "collision": args.collision,
        "start_m": [float(v) for v in start], "end_m": [float(v) for v in ctrl.eye_m],
        "requested_m": None if frames is not None else float(args.distance),
        "travelled_m": travelled, "blocked": blocked,
        "blocked_at_m": [float(v) for v in ctrl.eye_m] if blocked else None,
        "blocked_by": name, "floor_y_m": stats.get("floor_y_m"),
        "min_clearance_m": None if not math.isfinite(clearance) else clearance,
        "steps": stats["steps"], "simulated_s": sim_t,
        "disagreements": stats.get("disagreements", 0), "compared": stats.get("compared", 0),
        "rooms": _rooms_passed(scene, path),
        "doors_opened": list(stats.get("doors_opened", [])),
    }


def _rooms_passed(scene, feet_path) -> list[str]:
    from archwalk.walk.room_lookup import rooms_along

    if not getattr(scene, "rooms", None):
        return []
    return rooms_along(scene, np.asarray(feet_path) + np.array([0.0, ROOM_PROBE_M, 0.0]))


def format_text(r: dict) -> str:
    def v(p):
        return "-" if p is None else "(" + ", ".join(f"{x:.3f}" for x in p) + ")"

    lines = [
        f"file        {r['file']}",
        f"mode        {r['mode']}, collision {r['collision']}",
        f"start       {v(r['start_m'])} eye, file frame, m",
        f"end         {v(r['end_m'])}",
        f"travelled   {r['travelled_m']:.3f} m" + (
            f" of {r['requested_m']:.3f} m requested" if r["requested_m"] is not None else ""),
        "blocked     " + (f"yes, at {v(r['blocked_at_m'])} by "
                          f"{r['blocked_by'] if r['blocked_by'] else 'an unnamed object'}"
                          if r["blocked"] else "no"),
        "floor       " + ("-" if r["floor_y_m"] is None else f"{r['floor_y_m']:.3f} m"),
        "clearance   " + ("> 2 m" if r["min_clearance_m"] is None
                          else f"{r['min_clearance_m']:.3f} m (minimum along the path)"),
        f"steps       {r['steps']} ({r['simulated_s']:.2f} s simulated)",
    ]
    if r.get("rooms"):
        lines.append("rooms       " + ", ".join(r["rooms"]))
    if r.get("doors_opened"):
        lines.append("doors       opened " + ", ".join(r["doors_opened"]))
    if r["collision"] == "both":
        lines.append(f"id buffer   {r['disagreements']} disagreements in {r['compared']} compared steps")
    return "\n".join(lines) + "\n"
