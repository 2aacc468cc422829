"""Quality presets: one table of `RenderOptions` values per level (low / medium / high / ultra).

Why these numbers (llvmpipe, see /work/shared/FACTS.md and benchmarks/): full-resolution SSAO
at 720p costs about as much as the G-buffer, half resolution a quarter of that, so only
``ultra`` runs it at full resolution; a 4096^2 shadow map is re-drawn only when the sun moves,
but then costs ~4x a 2048^2 one; FXAA is ~1 ms at 640x360, so every level but ``low`` has it;
motion blur stays off in every preset (it makes some users sick: `--motion-blur` turns it on)
and the presets only set how many samples it takes when it is on.

``high`` equals the `RenderOptions` defaults.  A preset sets only the fields listed; a field
that `RenderOptions` does not have (yet) is ignored, so the table can name the SSAO fields
before and after that pass exists.
"""

from __future__ import annotations

import dataclasses

from archwalk.errors import InputError

PRESETS: dict[str, dict[str, object]] = {
    "low": {
        "ssao_samples": 8, "ssao_half_res": True,
        "shadows": True, "shadow_map_size": 1024,
        "fxaa": False,
        "motion_blur_samples": 8,
    },
    "medium": {
        "ssao_samples": 12, "ssao_half_res": True,
        "shadows": True, "shadow_map_size": 2048,
        "fxaa": True,
        "motion_blur_samples": 12,
    },
    "high": {
        "ssao_samples": 16, "ssao_half_res": True,
        "shadows": True, "shadow_map_size": 2048,
        "fxaa": True,
        "motion_blur_samples": 20,
    },
    "ultra": {
        "ssao_samples": 32, "ssao_half_res": False,
        "shadows": True, "shadow_map_size": 4096,
        "fxaa": True,
        "motion_blur_samples": 32,
    },
}
PRESET_NAMES = tuple(PRESETS)


def preset_values(name: str, options_class=None) -> dict[str, object]:
    """The fields preset ``name`` sets that ``options_class`` (default `RenderOptions`) has.
    Raises `InputError` for an unknown name."""
    if options_class is None:
        from archwalk.render.options import RenderOptions as options_class
    key = str(name).strip().lower()
    if key not in PRESETS:
        raise InputError("--preset", f"{name!r} is not a quality preset (one of {', '.join(PRESET_NAMES)})")
    known = {f.name for f in dataclasses.fields(options_class)}
    return {k: v for k, v in PRESETS[key].items() if k in known}


def apply_preset(options, name: str):
    """A copy of ``options`` (a `RenderOptions`) with preset ``name``'s values."""
    return dataclasses.replace(options, **preset_values(name, type(options)))
