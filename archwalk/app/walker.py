"""Builds the visitor's controller for the viewer: spawn pose, collisions, mouse settings."""

from __future__ import annotations

import dataclasses

from archwalk.settings import Settings


def make_controller(scene, settings: Settings, replayer=None):
    """A `archwalk.walk.controller.Controller` colliding with the scene through the exact CPU
    ray caster, turning by ``settings.viewer.mouse_sensitivity_deg_px`` degrees per pixel.

    It starts at the scene's spawn pose (`archwalk.walk.spawn.spawn_pose`) in
    ``settings.walk.mode`` — or, with a ``replayer`` (`archwalk.walk.recording.Replayer`) whose
    recording saved its start state, in exactly that state and with the recorded settings, so
    the replay retraces the recorded walk.  "teleport_spawn" always returns to the spawn pose."""
    from archwalk.walk.controller import Controller
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.spawn import spawn_pose

    walk = dataclasses.replace(settings.walk)
    caster = RayCaster.from_scene(scene)  # scene frame; shared by the spawn search and walking
    eye_m, yaw_deg = spawn_pose(scene, walk, caster)
    if replayer is not None and replayer.header.get("start_eye_m") is not None:
        controller = replayer.make_controller(caster, origin_m=scene.origin_m)
    else:
        controller = Controller(walk, caster, eye_m=eye_m, yaw_deg=yaw_deg, pitch_deg=0.0,
                                look_deg_per_px=settings.viewer.mouse_sensitivity_deg_px,
                                invert_y=settings.viewer.invert_y, origin_m=scene.origin_m)
    controller.set_spawn(eye_m, yaw_deg, 0.0)
    return controller
