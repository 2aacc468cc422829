"""Keeps the renderer's door leaves where the walking controller's doors have them.

The controller's `archwalk.walk.door_motion.DoorSet` moves the leaves (collision); the
renderer's `archwalk.render.moving_parts.MovingParts` draws them moved.  `DoorView.sync` is the
one hook between them: the viewer calls it after ``controller.update`` and redraws when it says
the leaves moved (the viewer otherwise renders only when the camera or an option changed).
"""

from __future__ import annotations


class DoorView:
    """The moving parts of the renderer's current GPU scene, for the current controller."""

    def __init__(self):
        self._parts = None
        self._key = None       # (GpuScene, DoorSet) the parts were made for
        self._moves = None     # DoorSet.moves when the parts were last posed

    def sync(self, controller, renderer) -> bool:
        """Pose the leaves of ``renderer.gpu_scene`` as ``controller.doors`` has them; True
        when something was rewritten (the caller redraws), False when nothing changed or there
        are no doors."""
        from archwalk.render.moving_parts import MovingParts

        doors, gpu_scene = controller.doors, renderer.gpu_scene
        if doors is None or gpu_scene is None or not len(doors):
            self._parts = self._key = None
            return False
        if self._key is None or self._key[0] is not gpu_scene or self._key[1] is not doors:
            self._parts = MovingParts(gpu_scene, [leaf.rows for leaf in doors.leaves])
            self._key, self._moves = (gpu_scene, doors), None
        if doors.moves == self._moves:
            return False
        self._parts.set_poses(doors.model_matrices())
        self._moves = doors.moves
        return True
