"""The one typed options tree, shared by the CLI, the panel and the saved state file.

Each section is a dataclass owned by the module it configures (units and defaults are in each
one's docstring); this module composes them and turns the tree into JSON and back.  Unknown keys
in a saved file are ignored and wrongly typed values fall back to the default, so an old or
hand-edited settings file never stops the viewer from starting.
"""

from __future__ import annotations

import dataclasses
import json
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path

from archwalk.app.options import SunOptions, ViewerOptions
from archwalk.loaders.options import LoadOptions
from archwalk.render.options import RenderOptions
from archwalk.walk.options import WalkOptions


@dataclass
class Settings:
    load: LoadOptions = field(default_factory=LoadOptions)
    render: RenderOptions = field(default_factory=RenderOptions)
    walk: WalkOptions = field(default_factory=WalkOptions)
    viewer: ViewerOptions = field(default_factory=ViewerOptions)
    sun: SunOptions = field(default_factory=SunOptions)


def to_dict(obj) -> dict:
    return dataclasses.asdict(obj)


def _coerce(value, default, hint):
    """Return ``value`` if it fits the field's type, else ``default``."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if dataclasses.is_dataclass(default):
        return from_dict(type(default), value) if isinstance(value, dict) else default
    if value is None:
        return None if (origin is typing.Union or type(None) in args) else default
    kinds = tuple(a for a in args if a is not type(None)) or (hint,)
    for kind in kinds:
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if kind in (str, bool) and isinstance(value, kind):
            return value
    return default


def from_dict(cls, data: dict):
    """Build dataclass ``cls`` from a dict, keeping defaults for missing or malformed entries."""
    obj = cls()
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in data:
            setattr(obj, f.name, _coerce(data[f.name], getattr(obj, f.name), hints[f.name]))
    return obj


def default_path() -> Path:
    """``settings.json`` in the user config directory (``ARCHWALK_CONFIG_DIR`` overrides)."""
    override = os.environ.get("ARCHWALK_CONFIG_DIR")
    if override:
        return Path(override) / "settings.json"
    import platformdirs

    return Path(platformdirs.user_config_dir("archwalk")) / "settings.json"


def load(path: Path | None = None) -> Settings:
    """Read saved settings; a missing or unreadable file gives the defaults."""
    path = path or default_path()
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return Settings()
    return from_dict(Settings, data) if isinstance(data, dict) else Settings()


def save(settings: Settings, path: Path | None = None) -> Path:
    path = Path(path or default_path())
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(to_dict(settings), indent=2), encoding="utf-8")
    os.replace(tmp, path)
    return path
