"""Recordable commands: everything the panel (or a drop on the window) does is sent as a text
event in the frame's `FrameInput.events`, so recordings capture it and replays repeat it.

Events the viewer understands besides the controller's ("toggle_fly", "toggle_noclip",
"teleport_spawn") and "screenshot":

* ``toggle_panel`` (F1), ``toggle_help`` (H), ``toggle_fullscreen`` (F11);
* ``set:SECTION.FIELD=VALUE`` — set one option: SECTION is ``render``, ``walk``, ``viewer``,
  ``sun`` (`archwalk.app.options.SunOptions`) or ``load`` (for the next model opened); VALUE is ``true``/``false`` for a switch, a
  number, or text (the rest of the line), checked against the option's declared range or
  choices (`archwalk.options_schema`).  Example: ``set:render.ssao=false``;
* ``open:PATH`` / ``drop:PATH`` — load a model in the background (File > Open, a file dropped
  on the window); a bad file shows its error in the panel, the current model stays;
* ``reload`` — load the current model again;
* ``teleport:X,Y,Z`` — put the eye at that point (file frame, metres);
* ``start_at:X,Y,Z,YAW`` — put the eye there facing ``YAW`` degrees, level (the Walk
  section's "start at" an exterior door; the pose travels in the event, so a replay repeats it
  without searching for doors again);
* ``reset_settings`` — every option back to its default (window size kept);
* ``bake_anyway`` — bake the bounce light of a model too big to bake unasked (the Bounce light
  section's *Bake anyway*, `archwalk.app.bounce_light.BounceLight.bake_anyway`).
"""

from __future__ import annotations

import dataclasses
import math

from archwalk import options_schema as schema
from archwalk.errors import InputError

SECTIONS = ("render", "walk", "viewer", "sun", "load")


def set_event(section: str, name: str, value) -> str:
    """The event text that sets ``section.name`` to ``value``."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value)
    else:
        text = str(value)
    return f"set:{section}.{name}={text}"


def parse_set(event: str, sections: dict) -> tuple[str, str, object]:
    """Parse ``set:SECTION.FIELD=VALUE`` against ``sections`` (name -> options dataclass) and
    return (section, field, value), changing nothing.  The value is parsed and checked by the
    field's declaration (`archwalk.options_schema`: type, range, choices); InputError (one
    line) for anything malformed or out of range."""
    body = event[len("set:"):]
    key, sep, text = body.partition("=")
    section, dot, name = key.strip().partition(".")
    if not sep or not dot:
        raise InputError("event", f"{event!r}: expected set:SECTION.FIELD=VALUE")
    target = sections.get(section)
    if target is None:
        raise InputError("event", f"{event!r}: unknown section {section!r} "
                                  f"(one of {', '.join(sorted(sections))})")
    if name not in {f.name for f in dataclasses.fields(target)}:
        raise InputError("event", f"{event!r}: {section} has no option {name!r}")
    try:
        value = schema.parse_text(schema.spec_of(type(target), name), text)
    except ValueError as exc:
        raise InputError("event", f"{event!r}: {section}.{name} = {text.strip()!r} {exc}") from None
    return section, name, value


def apply_set(event: str, sections: dict) -> tuple[str, str, object]:
    """`parse_set`, then set the option in ``sections``; an event that does not parse leaves
    every option as it was."""
    section, name, value = parse_set(event, sections)
    setattr(sections[section], name, value)
    return section, name, value


def parse_point(text: str) -> tuple[float, float, float]:
    """"X,Y,Z" (metres) -> a finite point; InputError otherwise."""
    try:
        x, y, z = (float(p) for p in text.split(","))
    except ValueError:
        raise InputError("event", f"expected X,Y,Z in metres, got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise InputError("event", f"expected finite coordinates, got {text!r}")
    return x, y, z


def start_at_event(eye_m, yaw_deg: float) -> str:
    """The event text that puts the eye at ``eye_m`` (file frame, metres) facing ``yaw_deg``."""
    return "start_at:" + ",".join(repr(float(v)) for v in (*eye_m, yaw_deg))


def parse_pose(text: str) -> tuple[float, float, float, float]:
    """"X,Y,Z,YAW" (metres, degrees) -> a finite pose; InputError otherwise."""
    try:
        x, y, z, yaw = (float(p) for p in text.split(","))
    except ValueError:
        raise InputError("event",
                         f"expected X,Y,Z,YAW in metres and degrees, got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, z, yaw)):
        raise InputError("event", f"expected finite numbers, got {text!r}")
    return x, y, z, yaw
