"""The architecture scenes of `archwalk bench --only raycast` (archwalk/bench/raycast_arch.py):
the scene builders against their geometry, and the rows of the house beside Embree (hits
compared ray by ray, distances against brute force).  Timings are never asserted."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from archwalk.bench import raycast_arch as arch


def _area(tris):
    return float(np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                axis=1).sum() / 2)


def test_split_in_four_keeps_the_surface_and_reaches_the_count():
    rng = np.random.default_rng(0)
    tris = rng.uniform(-5, 5, size=(7, 3, 3))
    out = arch.split_in_four(tris, 400)
    assert out.shape == (7 * 4 ** 3, 3, 3)       # 7 * 4^2 = 112 < 400 <= 7 * 4^3 = 448
    assert out.shape[0] >= 400
    assert _area(out) == pytest.approx(_area(tris), rel=1e-5)


def test_site_is_nine_houses_apart_on_one_ground_plane():
    tris = np.array([[[0, 0, 0], [4, 0, 0], [0, 3, 5]]], float)
    rooms = np.array([[[0.5, 0.0, 0.5], [3.5, 2.5, 4.5]]])
    out, site_rooms = arch.site(tris, rooms, side=3, gap_m=10.0)
    assert out.shape == (9 + 2, 3, 3) and site_rooms.shape == (9, 2, 3)
    ground = out[-2:]
    assert np.allclose(ground[..., 1], -0.01)
    normal = np.cross(ground[:, 1] - ground[:, 0], ground[:, 2] - ground[:, 0])
    assert np.all(normal[:, 1] > 0)                         # facing up
    # the ground covers every house plus the gap: 3 boxes of 4 m and 2 gaps of 10 m, + 10 m
    assert _area(ground) == pytest.approx((3 * 4 + 2 * 10 + 20) * (3 * 5 + 2 * 10 + 20))
    xs = sorted({float(r[0, 0]) for r in site_rooms})
    assert xs == pytest.approx([0.5, 14.5, 28.5])            # box width 4 + gap 10


def test_house_rows_beside_embree(monkeypatch):
    from archwalk.bench import raycast
    from archwalk.gi.bake import BakeSettings

    monkeypatch.setattr(raycast, "ARCH_BATCH", 20_000)
    monkeypatch.setattr(raycast, "ARCH_QUERIES", 20)
    monkeypatch.setattr(raycast, "BAKE_SETTINGS", BakeSettings(spacing_m=2.0, rays_per_probe=32,
                                                               bounces=1))
    rows = arch.architecture_rows(("house",), quick=True, log=lambda msg: None)
    ours = rows[0]
    assert ours["setting"] == "archwalk BVH, 9-ray query" and ours["case"] == "house"
    assert ours["triangles"] > 5000 and ours["rooms"] == 10 and ours["unit"] == "us"
    assert 0 < ours["p25"] <= ours["median"] <= ours["p75"]
    # nearest hits agree with brute force on the rays it evaluated
    assert ours["errors"]["max_rel_dist_err"] < 1e-5
    assert ours["batch_rays_per_s"] > 0 and ours["bake_rays_per_s"] > 0
    if importlib.util.find_spec("embreex") is None:
        assert len(rows) == 1 and ours["baseline"] is None
        return
    theirs = rows[1]
    assert theirs["setting"] == "Embree (embreex, direct), 9-ray query"
    assert ours["baseline"] == theirs["setting"] and theirs["ratio"] == pytest.approx(1.0)
    assert math.isfinite(ours["ratio"]) and ours["ratio"] > 0
    assert ours["batch_vs_embree"] > 0 and theirs["batch_vs_embree"] == 1.0
    # rays from inside the rooms: Embree (float32) and archwalk find the same nearest surface
    assert theirs["errors"]["hit_mismatch"] < 0.01, theirs["errors"]
    assert 0 <= theirs["errors"]["other_triangle"] < 0.05
    assert theirs["errors"]["max_rel_dist_err"] < 1e-4
