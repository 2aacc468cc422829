"""Quality presets: one table of `RenderOptions` values per level (low / medium / high / ultra).

Why these numbers (llvmpipe; measured by `archwalk bench`, see docs/benchmarks.md, "How the
defaults were chosen"): with SSAO calibrated (``ssao_intensity`` at 4, before its default
became 5) its error is lowest at 16 samples at half resolution -- 32 and 64 samples are no
more accurate, 8 costs 23 % more error for ~10 % less SSAO time, so ``low``/``medium`` take 8
and ``high`` 16; full resolution at 16 samples only lowers the near-edge error (-5 %) for ~2.5x
the SSAO time, so only ``ultra`` runs it; the 4x4 blur stays on everywhere (it is both more
accurate and hides the noise tile); a 4096^2 shadow map is re-drawn only when the sun moves,
but then costs ~4x a 2048^2 one; FXAA closes 35-83 % of the edge gap to 2x2 SSAA for a few
ms, so every level but ``low`` has it;
motion blur stays off in every preset (it makes some users sick: `--motion-blur` turns it on)
and the presets only set how many samples it takes when it is on: 16 is within 3 % of 20..32
against accumulation, 8 within ~35 % (turns) and 3 % (walks).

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
        "ssao_samples": 8, "ssao_half_res": True,
        "shadows": True, "shadow_map_size": 2048,
        "fxaa": True,
        "motion_blur_samples": 8,
    },
    "high": {
        "ssao_samples": 16, "ssao_half_res": True,
        "shadows": True, "shadow_map_size": 2048,
        "fxaa": True,
        "motion_blur_samples": 16,
    },
    "ultra": {
        "ssao_samples": 16, "ssao_half_res": False,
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
