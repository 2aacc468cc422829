"""Builds the visitor's controller for the viewer: spawn pose, collisions, mouse settings."""

from __future__ import annotations

import dataclasses

from archwalk.settings import Settings


def make_controller(scene, settings: Settings, replayer=None, caster=None, spawn=None):
    """A `archwalk.walk.controller.Controller` colliding with the scene through the exact CPU
    ray caster, turning by ``settings.viewer.mouse_sensitivity_deg_px`` degrees per pixel.

    It starts at the scene's spawn (``spawn``, an `archwalk.walk.spawn.Spawn`; searched with
    `find_spawn` when None) in ``settings.walk.mode`` — or, with a ``replayer``
    (`archwalk.walk.recording.Replayer`) whose recording saved its start state, in exactly that
    state and with the recorded settings, so the replay retraces the recorded walk.
    "teleport_spawn" always returns to the spawn pose.  The controller's ``spawn`` attribute
    keeps the `Spawn` (its reason and the exterior doors found, for the panel)."""
    from archwalk.walk.controller import Controller
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.spawn import find_spawn

    walk = dataclasses.replace(settings.walk)
    if caster is None:
        caster = RayCaster.from_scene(scene)  # scene frame; shared by the spawn search and walking
    if spawn is None:
        spawn = find_spawn(scene, walk, caster)
    eye_m, yaw_deg = spawn.eye_m, spawn.yaw_deg
    if replayer is not None and replayer.header.get("start_eye_m") is not None:
        controller = replayer.make_controller(caster, origin_m=scene.origin_m)
    else:
        controller = Controller(walk, caster, eye_m=eye_m, yaw_deg=yaw_deg, pitch_deg=0.0,
                                look_deg_per_px=settings.viewer.mouse_sensitivity_deg_px,
                                invert_y=settings.viewer.invert_y, origin_m=scene.origin_m)
    controller.set_spawn(eye_m, yaw_deg, 0.0)
    controller.spawn = spawn
    return controller


def with_collider(controller, collider):
    """A new `Controller` like ``controller`` (options, exact pose, mode, spawn, mouse settings)
    that collides with ``collider``."""
    from archwalk.walk.controller import Controller

    state = controller.snapshot()
    new = Controller(controller.options, collider, eye_m=controller.eye_m,
                     yaw_deg=controller.yaw_deg, pitch_deg=controller.pitch_deg,
                     look_deg_per_px=controller.look_deg_per_px, invert_y=controller.invert_y,
                     origin_m=controller.origin_m)
    new.restore(state)
    new.spawn = controller.spawn
    return new
