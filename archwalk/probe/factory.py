"""The one collider factory: a collision method name (``WalkOptions.collision``) to a collider.

Used by the viewer (`archwalk.app.actions.ViewerActions.set_collision`, asynchronous probe) and
by ``archwalk walk`` (`archwalk.commands.walk`, synchronous probe on an offscreen context).
"""

from __future__ import annotations

from archwalk.walk.collide import BothCollider, RayCollider

KINDS = ("ray", "idbuffer", "both")
MIN_RESOLUTION, MAX_RESOLUTION = 4, 512


def probe_resolution(walk_options) -> int:
    """``walk_options.idprobe_resolution`` clamped to what a probe is built with (pixels)."""
    return min(max(int(walk_options.idprobe_resolution), MIN_RESOLUTION), MAX_RESOLUTION)


def make_collider(kind: str, scene, caster, walk_options, ctx=None, *, asynchronous: bool = True):
    """(collider, objects to ``release()``) for collision method ``kind``.

    "ray": the exact CPU caster (``caster``, the scene's `RayCaster`).  "idbuffer": an
    object-ID probe rendered with the moderngl context ``ctx`` — `AsyncIdProbeCollider` (never
    waits for the GPU; answers 2 frames late, made safe by holding still where no probe has
    looked) when ``asynchronous``, else `IdProbeCollider` (reads back every query at once: exact
    per-step answers, a stall each).  "both": moves with the rays and compares the ID buffer
    every step through the probe's ring (no stall).  ValueError for another kind or an
    ID-buffer method without a context."""
    ray = RayCollider(caster, max_slope_deg=walk_options.max_slope_deg)
    if kind == "ray":
        return ray, []
    if kind not in KINDS:
        raise ValueError(f"unknown collision method {kind!r} (ray, idbuffer or both)")
    if ctx is None:
        raise ValueError(f"collision {kind!r} needs a GL context")
    slope = walk_options.max_slope_deg
    if kind == "idbuffer" and asynchronous:
        from archwalk.probe.async_collider import AsyncIdProbeCollider

        collider = AsyncIdProbeCollider(ctx, scene, resolution=probe_resolution(walk_options),
                                        max_slope_deg=slope)
        collider.doors = ray.doors   # the door leaves of a `DoorCaster`, drawn where they are
        return collider, [collider]
    from archwalk.probe.idprobe import IdProbe
    from archwalk.probe.sync_collider import IdProbeCollider

    probe = IdProbe(ctx, scene, resolution=probe_resolution(walk_options))
    idc = IdProbeCollider(probe, max_slope_deg=slope, doors=ray.doors)
    return (idc if kind == "idbuffer" else BothCollider(ray, idc)), [probe]


def describe(collider) -> tuple[str, float | None]:
    """(which probe runs, its latency in frames) for the viewer's stats: the collider's
    ``label`` ("ray", "idbuffer (async, 2-frame latency)", ...) and the latency measured at its
    last read-back (``stats["measured_latency_frames"]``, None before the first), else its
    fixed ``latency_frames`` (0 for answers in the step that asked).  ("none", None) without a
    collider."""
    if collider is None:
        return "none", None
    label = str(getattr(collider, "label", getattr(collider, "name", type(collider).__name__)))
    stats = getattr(collider, "stats", None)
    if isinstance(stats, dict) and "measured_latency_frames" in stats:
        return label, stats["measured_latency_frames"]
    return label, getattr(collider, "latency_frames", None)
