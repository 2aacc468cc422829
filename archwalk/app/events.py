"""Recordable commands: everything the panel (or a drop on the window) does is sent as a text
event in the frame's `FrameInput.events`, so recordings capture it and replays repeat it.

Events the viewer understands besides the controller's ("toggle_fly", "toggle_noclip",
"teleport_spawn") and "screenshot":

* ``toggle_panel`` (F1), ``toggle_help`` (H), ``toggle_fullscreen`` (F11);
* ``set:SECTION.FIELD=VALUE`` — set one option: SECTION is ``render``, ``walk``, ``viewer`` or
  ``sun`` (`archwalk.app.options.SunOptions`); VALUE is ``true``/``false`` for a switch, a
  number, or text (the rest of the line).  Example: ``set:render.ssao=false``;
* ``open:PATH`` / ``drop:PATH`` — load a model in the background (File > Open, a file dropped
  on the window); a bad file shows its error in the panel, the current model stays;
* ``reload`` — load the current model again;
* ``teleport:X,Y,Z`` — put the eye at that point (file frame, metres);
* ``start_at:X,Y,Z,YAW`` — put the eye there facing ``YAW`` degrees, level (the Walk
  section's "start at" an exterior door; the pose travels in the event, so a replay repeats it
  without searching for doors again);
* ``reset_settings`` — every option back to its default (window size kept).
"""

from __future__ import annotations

import dataclasses
import math
import typing

from archwalk.errors import InputError

SECTIONS = ("render", "walk", "viewer", "sun")


def set_event(section: str, name: str, value) -> str:
    """The event text that sets ``section.name`` to ``value``."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value)
    else:
        text = str(value)
    return f"set:{section}.{name}={text}"


def parse_value(text: str, current, hint):
    """``text`` as the type of the field (``hint``; ``current`` its present value)."""
    kinds = typing.get_args(hint) or (hint,)
    if bool in kinds or isinstance(current, bool):
        low = text.strip().lower()
        if low in ("true", "1", "on", "yes"):
            return True
        if low in ("false", "0", "off", "no"):
            return False
        raise ValueError(f"expected true or false, got {text!r}")
    if int in kinds or (isinstance(current, int) and float not in kinds):
        return int(text.strip())
    if float in kinds or isinstance(current, float):
        value = float(text.strip())
        if not math.isfinite(value):
            raise ValueError(f"expected a finite number, got {text!r}")
        return value
    return text


def apply_set(event: str, sections: dict) -> tuple[str, str, object]:
    """Apply ``set:SECTION.FIELD=VALUE`` to ``sections`` (name -> options dataclass);
    returns (section, field, new value).  InputError (one line) for anything malformed."""
    body = event[len("set:"):]
    key, sep, text = body.partition("=")
    section, dot, name = key.strip().partition(".")
    if not sep or not dot:
        raise InputError("event", f"{event!r}: expected set:SECTION.FIELD=VALUE")
    target = sections.get(section)
    if target is None:
        raise InputError("event", f"{event!r}: unknown section {section!r} "
                                  f"(one of {', '.join(sorted(sections))})")
    fields = {f.name: f for f in dataclasses.fields(target)}
    if name not in fields:
        raise InputError("event", f"{event!r}: {section} has no option {name!r}")
    hints = typing.get_type_hints(type(target))
    try:
        value = parse_value(text, getattr(target, name), hints[name])
    except ValueError as exc:
        raise InputError("event", f"{event!r}: {exc}") from None
    setattr(target, name, value)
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
