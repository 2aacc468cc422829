"""The ``gi_quality`` option's levels (`archwalk.render.options.RenderOptions`) as bake settings:
rows of the bench table in docs/algorithms.md, "Bounce light (baked)": the sample house baked
over its building (`archwalk.gi.extent.bake_bounds`, 4256 probes), 2 shared cores, load 1.3,
``PYTHONPATH=. python benchmarks/bench_gi.py --triangles 500000``: low 1.1 s (mean rel. error
0.121), medium 2.5 s (0.100), high 3.8 s (0.084, no measurable leak).  8 bounces: 16 cost
0.6 s (medium) to 4 s (high) more and change the error by under 0.005.  A spacing of 1 m is
no cheaper level: over the building its probes fall badly for the house's windows (error
0.26)."""

from __future__ import annotations

from .bake import BakeSettings

QUALITY_SETTINGS = {
    "low": BakeSettings(spacing_m=0.75, rays_per_probe=128, bounces=8),
    "medium": BakeSettings(spacing_m=0.75, rays_per_probe=256, bounces=8),
    "high": BakeSettings(spacing_m=0.75, rays_per_probe=512, bounces=8),
}


def settings_for(quality: str) -> BakeSettings:
    """The `BakeSettings` of quality ``low``, ``medium`` or ``high`` (KeyError otherwise)."""
    return QUALITY_SETTINGS[quality]
