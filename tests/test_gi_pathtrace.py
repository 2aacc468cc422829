"""The reference path tracer (archwalk/gi/pathtrace.py) against analytic answers."""

from __future__ import annotations

import numpy as np

from archwalk.gi import pathtrace
from archwalk.gi.lights import SunSky
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.walk.shapes import box_triangles

from imgcheck import GROUND_ALBEDO, GROUND_BOUNCE, SKY_AMBIENT, ambient, sky_colours, sun_radiance


def _environment_irradiance(n, s, steps=720):
    """(1/pi) * integral of the sky/ground radiance * max(n.w, 0) over the sphere, by a midpoint
    rule in (cos theta, phi): the sky written again from imgcheck's constants."""
    zen, hor = sky_colours(s)
    sky = SKY_AMBIENT * 0.5 * (zen + hor)
    ground = GROUND_BOUNCE * GROUND_ALBEDO * (sky + sun_radiance(s) * max(s, 0.0))
    y = -1.0 + (np.arange(steps) + 0.5) * (2.0 / steps)
    phi = (np.arange(2 * steps) + 0.5) * (np.pi / steps)
    yy, pp = np.meshgrid(y, phi, indexing="ij")
    r = np.sqrt(1.0 - yy * yy)
    w = np.stack([r * np.cos(pp), yy, r * np.sin(pp)], axis=-1)
    cos = np.maximum(w @ np.asarray(n, float), 0.0)
    d_omega = (2.0 / steps) * (np.pi / steps)
    up = (yy >= 0.0)[..., None]
    radiance = np.where(up, sky, ground)
    return (radiance * cos[..., None]).sum(axis=(0, 1)) * d_omega / np.pi


def _far_speck():
    # One tiny triangle far below: the caster gets a BVH, no path can reach it in practice.
    return LightScene(np.array([[[1e4, -1e4, 1e4], [1e4 + 1e-3, -1e4, 1e4],
                                 [1e4, -1e4, 1e4 + 1e-3]]]), np.full((1, 3), 0.8))


def test_open_sky_point_gets_the_sky_integral_plus_the_sun_cosine():
    sun = sun_direction(135.0, 40.0)
    light = SunSky.from_sun(sun)
    s = sun[1]
    normals = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, -0.8], [0.0, -1.0, 0.0],
                        [0.3, 0.4, np.sqrt(1 - 0.25)]])
    est = pathtrace.irradiance(_far_speck(), light, np.zeros((4, 3)), normals, paths=4000,
                               include_direct_sun=True)
    for n, got, err in zip(normals, est.irradiance, est.stderr):
        expected = _environment_irradiance(n, s) + sun_radiance(s) * max(float(n @ sun), 0.0)
        # The sky model is the renderer's hemisphere ambient: same numbers as imgcheck.ambient.
        np.testing.assert_allclose(_environment_irradiance(n, s), ambient(n, s), rtol=2e-3)
        assert np.all(np.abs(got - expected) <= 4.0 * err + 2e-3), (n, got, expected, err)


def test_closed_box_without_openings_is_black():
    ls = LightScene(box_triangles((-2, -1, -2), (2, 2, 2)), np.full((12, 3), 0.9))
    light = SunSky.from_sun(sun_direction(180.0, 50.0))
    pts = np.array([[0.0, -1.0, 0.0], [1.9, 0.5, 0.0], [0.0, 0.5, 0.0]])
    nrm = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    est = pathtrace.irradiance(ls, light, pts, nrm, paths=256, max_bounces=8,
                               include_direct_sun=True)
    assert np.all(est.irradiance == 0.0)


def test_standard_error_shrinks_like_one_over_root_paths():
    # A floor point beside a wall: light from sky, ground and the wall's bounce, noisy.
    tris = np.concatenate([box_triangles((-5, -0.1, -5), (5, 0, 5)),
                           box_triangles((1, 0, -5), (1.2, 3, 5))])
    ls = LightScene(tris, np.full((24, 3), 0.7))
    light = SunSky.from_sun(sun_direction(90.0, 30.0))
    pts, nrm = np.array([[0.5, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]])
    small = pathtrace.irradiance(ls, light, pts, nrm, paths=400, seed=1)
    large = pathtrace.irradiance(ls, light, pts, nrm, paths=6400, seed=2)
    ratio = small.stderr / large.stderr
    assert np.all((ratio > 2.5) & (ratio < 6.0)), ratio
    assert np.all(np.abs(small.irradiance - large.irradiance)
                  <= 4.0 * np.hypot(small.stderr, large.stderr))
