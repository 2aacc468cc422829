"""Builds the visitor's controller for the viewer: spawn pose, collisions, mouse settings.

The controller reads ``settings.walk`` and the mouse settings of ``settings.viewer`` by
reference, so an option changed in the settings tree (a ``set:`` event, the panel) applies at
once without being copied anywhere (`archwalk.app.actions.ViewerActions.assign_options`).
"""

from __future__ import annotations

from archwalk.settings import Settings


def make_controller(scene, settings: Settings, replayer=None, caster=None, spawn=None):
    """A `archwalk.walk.controller.Controller` colliding with the scene through the exact CPU
    ray caster, turning by ``settings.viewer.mouse_sensitivity_deg_px`` degrees per pixel.

    It starts at the scene's spawn (``spawn``, an `archwalk.walk.spawn.Spawn`; searched with
    `find_spawn` when None) in ``settings.walk.mode`` — or, with a ``replayer``
    (`archwalk.walk.recording.Replayer`) whose recording saved its start state, in exactly that
    state (the viewer has put the recorded settings into ``settings`` first, with
    `Replayer.apply_settings`), so the replay retraces the recorded walk.
    "teleport_spawn" always returns to the spawn pose.  The controller's ``spawn`` attribute
    keeps the `Spawn` (its reason and the exterior doors found, for the panel)."""
    from archwalk.walk.controller import Controller
    from archwalk.walk.door_caster import walk_caster, without_doors
    from archwalk.walk.spawn import find_spawn

    walk = settings.walk
    if caster is None:
        caster = walk_caster(scene, walk)  # scene frame; shared by the spawn search and walking
    if spawn is None:
        spawn = find_spawn(scene, walk, without_doors(caster))  # a closed door is an entrance
    eye_m, yaw_deg = spawn.eye_m, spawn.yaw_deg
    if replayer is not None and replayer.header.get("start_eye_m") is not None:
        controller = replayer.make_controller(caster, origin_m=scene.origin_m, options=walk,
                                              look=settings.viewer)
    else:
        controller = Controller(walk, caster, eye_m=eye_m, yaw_deg=yaw_deg, pitch_deg=0.0,
                                look=settings.viewer, origin_m=scene.origin_m)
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
                     look=controller.look, origin_m=controller.origin_m)
    new.restore(state)
    new.spawn = controller.spawn
    return new
