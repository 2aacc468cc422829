"""The one typed options tree, shared by the CLI, the panel and the saved state file.

Each section is a dataclass owned by the module it configures (units and defaults are in each
one's declarations, `archwalk.options_schema`); this module composes them and turns the tree
into JSON and back.  Unknown keys in a saved file are ignored and wrongly typed or out-of-range
values fall back to the default with one warning line, so an old or hand-edited settings file
never stops the viewer from starting.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from archwalk import options_schema as schema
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


def from_dict(cls, data: dict, warn=None, section: str = ""):
    """Build dataclass ``cls`` from a dict, keeping defaults for missing entries; a wrongly
    typed or out-of-range value (by its `archwalk.options_schema` declaration) keeps the
    default too, and ``warn("SECTION.FIELD = VALUE <problem>; using DEFAULT")`` is called for
    it.  For `Settings`, each section is read the same way."""
    obj = cls()
    if cls is Settings:
        for f in dataclasses.fields(cls):
            part = data.get(f.name, {})
            if isinstance(part, dict):
                setattr(obj, f.name, from_dict(type(getattr(obj, f.name)), part, warn, f.name))
            elif warn is not None:
                warn(f"{f.name} = {part!r} is not an object of settings; using the defaults")
        return obj
    for name, spec in schema.specs(cls):
        if name in data:
            value, problem = schema.from_json(spec, data[name])
            if problem is None:
                setattr(obj, name, value)
            elif warn is not None:
                warn(f"{section}.{name} = {json.dumps(data[name])} {problem}; "
                     f"using {json.dumps(spec.default)}")
    return obj


def default_path() -> Path:
    """``settings.json`` in the user config directory (``ARCHWALK_CONFIG_DIR`` overrides)."""
    override = os.environ.get("ARCHWALK_CONFIG_DIR")
    if override:
        return Path(override) / "settings.json"
    import platformdirs

    return Path(platformdirs.user_config_dir("archwalk")) / "settings.json"


def load(path: Path | None = None, warn=None) -> Settings:
    """Read saved settings; a missing or unreadable file gives the defaults, and each wrongly
    typed or out-of-range value its default with one line through ``warn`` (default:
    ``archwalk: warning: settings.json: ...`` on stderr)."""
    path = Path(path or default_path())
    if warn is None:
        def warn(line):
            print(f"archwalk: warning: {path.name}: {line}", file=sys.stderr)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return Settings()
    return from_dict(Settings, data, warn) if isinstance(data, dict) else Settings()


def save(settings: Settings, path: Path | None = None) -> Path:
    path = Path(path or default_path())
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(to_dict(settings), indent=2), encoding="utf-8")
    os.replace(tmp, path)
    return path
