"""A stand-in for the viewer that the panel's state and commands read (no window, no GL), for
tests that draw panel sections through a fake ImGui."""

from __future__ import annotations

from types import SimpleNamespace

from archwalk.app.bounce_light import BounceLight
from archwalk.app.panel_state import PanelCommands, panel_state, scene_summary
from archwalk.app.stats import LoopStats
from archwalk.app.sun_control import compute
from archwalk.settings import Settings
from archwalk.walk.storeys import RoomLine


def fake_viewer(scene, controller, caster=None, settings: Settings | None = None, events=None):
    """What `archwalk.app.panel_state` reads from a `Viewer`, with ``events`` (a list)
    collecting what is pushed."""
    settings = settings or Settings()
    events = [] if events is None else events
    return SimpleNamespace(
        scene=scene, controller=controller, caster=caster, settings=settings, sun=settings.sun,
        sun_state=compute(settings.sun), current_path="", recent_files=[], load_job=None,
        load_error="", collision_error="", walkable=caster is not None, room_line=RoomLine(),
        pick_mode=None, pick_message="", frame_times_ms=[], stats=LoopStats(), profile=False,
        last_frame_stats=None, bounce=BounceLight(), inspect_wanted=False, inspected=None, tape_points=[],
        renderer=None,
        events=events, push=events.append, invalidate=lambda: None)


def state_of(viewer):
    """The `PanelState` the panel would draw ``viewer`` from."""
    return panel_state(viewer, scene_summary(viewer.scene), 0.0)


def commands_of(viewer) -> PanelCommands:
    return PanelCommands(viewer)
