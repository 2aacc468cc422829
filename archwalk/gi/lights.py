"""The sun and sky as light sources for bounce light, in the lighting pass's units.

The lighting pass shades ``albedo * (sun_radiance * max(n.l, 0) * shadow + ambient(n) * ao)``
(inc_sky.glsl).  For a Lambertian surface outgoing radiance is ``albedo / pi * E``, so the
bracket is ``E / pi``: every "irradiance" in `archwalk.gi` is E / pi, and a "radiance" L
contributes ``(1 / pi) * integral L cos`` to it.  In these units:

* the sun is a directional light of strength ``sun_radiance(s)`` (archwalk/render/sky.py): an
  unshadowed surface facing it receives exactly that;
* the renderer's ambient ``mix(ground, sky, 0.5 + 0.5 n.y)`` is exactly the irradiance under
  an environment of uniform radiance ``sky`` over the upper hemisphere and ``ground`` over the
  lower one (the hemisphere-light identity), so that environment is the sky used here.  An
  unoccluded point therefore bakes to ``ambient(n, s)`` (before its night floor), and the bake
  can replace ``ambient_irradiance(n)`` term for term.  The background gradient, glow and disc
  of ``sky_radiance`` are what the eye sees, not what the ambient lights with, and are not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.render import sky as sky_model


@dataclass(frozen=True)
class SunSky:
    """sun_dir: unit (3,) towards the sun, scene frame (+Y up; the same axes as the file
    frame).  sun_radiance, sky_radiance, ground_radiance: linear RGB (3,) in the units above."""

    sun_dir: np.ndarray
    sun_radiance: np.ndarray
    sky_radiance: np.ndarray
    ground_radiance: np.ndarray

    @classmethod
    def from_sun(cls, sun_dir) -> "SunSky":
        """The renderer's sun and sky for the unit direction towards the sun."""
        d = np.asarray(sun_dir, np.float64).reshape(3)
        d = d / np.linalg.norm(d)
        s = float(np.clip(d[1], -1.0, 1.0))
        sky, ground = sky_model.ambient_colours(s)
        return cls(d, np.asarray(sky_model.sun_radiance(s), np.float64),
                   np.asarray(sky, np.float64), np.asarray(ground, np.float64))

    def environment(self, directions: np.ndarray) -> np.ndarray:
        """(N, 3) radiance arriving from unit directions (N, 3) that escape the scene."""
        up = directions[:, 1:2] >= 0.0
        return np.where(up, self.sky_radiance[None, :], self.ground_radiance[None, :])

    def key(self) -> list[float]:
        """Everything that changes the light, for cache keys (rounded: float noise is no move)."""
        return [round(float(v), 6) for v in np.concatenate(
            [self.sun_dir, self.sun_radiance, self.sky_radiance, self.ground_radiance])]
