"""The ``gi_quality`` option's levels (`archwalk.render.options.RenderOptions`) as bake settings:
rows of the bench table in docs/algorithms.md, "Bounce light (baked)" (sample house, 2 shared
cores): low 1.2 s (mean rel. error 0.117), medium = `BakeSettings()` 3.3 s (0.112), high 6.3 s
(0.097, no measurable leak)."""

from __future__ import annotations

from .bake import BakeSettings

QUALITY_SETTINGS = {
    "low": BakeSettings(spacing_m=1.0, rays_per_probe=256, bounces=16),
    "medium": BakeSettings(),
    "high": BakeSettings(spacing_m=0.75, rays_per_probe=512, bounces=16),
}


def settings_for(quality: str) -> BakeSettings:
    """The `BakeSettings` of quality ``low``, ``medium`` or ``high`` (KeyError otherwise)."""
    return QUALITY_SETTINGS[quality]
