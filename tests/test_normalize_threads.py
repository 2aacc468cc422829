"""`normalize` on two threads (models of `PARALLEL_MIN_TRIANGLES` or more): every primitive's
arrays, the warnings and their order, and the first error are those of one thread.  The
one-thread results themselves are checked against analytic ones in test_loaders_normalize.py
and test_normals_compiled.py; here the threshold is lowered so that small scenes take the
threaded path, with the compiled kernels (two splits at once) and with numpy."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.loaders import normalize as normalize_module
from archwalk.loaders.normalize import normalize
from archwalk.loaders.raw import RawObject, RawPrimitive, RawScene
from archwalk.scene import Material


def _sphere(rings: int, segments: int, centre):
    """A UV sphere soup of radius 1 m, counter-clockwise seen from outside (no shared vertices,
    no normals): the split must weld."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    grid = np.stack([np.sin(theta)[:, None] * np.cos(phi)[None, :],
                     np.cos(theta)[:, None] * np.ones_like(phi)[None, :],
                     np.sin(theta)[:, None] * np.sin(phi)[None, :]], axis=-1)
    a = grid[:-1, :-1].reshape(-1, 3)
    b = grid[1:, :-1].reshape(-1, 3)
    c = grid[1:, 1:].reshape(-1, 3)
    d = grid[:-1, 1:].reshape(-1, 3)
    soup = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)]).reshape(-1, 3)
    return soup + np.asarray(centre, float), np.arange(len(soup)).reshape(-1, 3)


def _scene(bad_uvs_on: int | None = None, nan_on: int | None = None) -> RawScene:
    objects = []
    for k in range(7):
        pos, idx = _sphere(12 + 3 * k, 20 + 5 * k, (3.0 * k, 0.0, 0.0))
        uvs = None
        if bad_uvs_on == k:
            uvs = np.zeros((len(pos) - 1, 2))          # the wrong count: dropped, with a warning
        if nan_on == k:
            pos = pos.copy()
            pos[5] = np.nan
        objects.append(RawObject(name=f"ball_{k}", primitives=[
            RawPrimitive(positions=pos, indices=idx, material=0, uvs=uvs)]))
    return RawScene(objects=objects, materials=[Material(name="plaster")], format="obj",
                    native_units="m", native_up="y")


def _normalised(monkeypatch, raw, threaded: bool, compiled: bool):
    monkeypatch.setattr(normalize_module, "PARALLEL_MIN_TRIANGLES", 0 if threaded else 10**12)
    monkeypatch.setattr(normalize_module, "use_compiled", lambda triangles: compiled)
    return normalize(raw, "balls.obj")


@pytest.mark.parametrize("compiled", [True, False])
def test_two_threads_give_the_one_thread_scene(monkeypatch, compiled):
    one = _normalised(monkeypatch, _scene(bad_uvs_on=4), threaded=False, compiled=compiled)
    two = _normalised(monkeypatch, _scene(bad_uvs_on=4), threaded=True, compiled=compiled)
    prims_one = [p for _, p in one.primitives()]
    prims_two = [p for _, p in two.primitives()]
    assert len(prims_one) == len(prims_two) == 7
    for a, b in zip(prims_one, prims_two):
        for name in ("positions", "normals", "indices"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert a.uvs is None and b.uvs is None
    for k, prim in enumerate(prims_two):
        # welded (the soup has 3 vertices a triangle), smooth normals pointing away from the
        # ball's centre (3k, 0, 0) m
        assert len(prim.positions) < 1.5 * len(prim.indices)
        # (the vertices of triangles with area: the poles' zero-area slivers have no normal)
        tri = prim.positions[prim.indices].astype(np.float64)
        area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        used = np.unique(prim.indices[area > 1e-9])
        radial = prim.positions[used] + (one.origin_m - [3.0 * k, 0.0, 0.0])
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        assert float((radial * prim.normals[used]).sum(axis=1).min()) > 0.95
    assert one.warnings == two.warnings and any("ball_4" in w for w in two.warnings)


def test_two_threads_raise_the_error_of_the_first_bad_primitive(monkeypatch):
    with pytest.raises(InputError) as one:
        _normalised(monkeypatch, _scene(nan_on=2), threaded=False, compiled=True)
    with pytest.raises(InputError) as two:
        _normalised(monkeypatch, _scene(nan_on=2), threaded=True, compiled=True)
    assert str(one.value) == str(two.value)


def _with_positions(raw: RawScene, dtype) -> RawScene:
    """``raw`` with every primitive's positions cast to ``dtype`` (the same values when the
    cast is exact)."""
    objects = [RawObject(name=o.name, primitives=[
        RawPrimitive(positions=np.asarray(p.positions).astype(dtype), indices=p.indices,
                     material=p.material, uvs=p.uvs) for p in o.primitives]) for o in raw.objects]
    return RawScene(objects=objects, materials=raw.materials, format=raw.format,
                    native_units=raw.native_units, native_up=raw.native_up)


@pytest.mark.parametrize("units,up", [("cm", "z"), ("m", "y"), ("mm", "y")])
def test_float32_positions_normalise_in_float64(monkeypatch, units, up):
    """A reader's float32 positions (glTF's) are scaled, rotated and shifted in float64, as
    float64 ones of the same values are: the scenes are identical bit for bit (a float32
    product or shift rounds differently)."""
    rng = np.random.default_rng(7)
    single = _with_positions(_scene(), np.float32)
    for obj in single.objects:       # far from the origin, off the float32 grid of 0.01 m
        obj.primitives[0].positions += np.float32(3.0e4) + rng.random(3).astype(np.float32)
    single.native_units, single.native_up = units, up
    double = _with_positions(single, np.float64)
    a = _normalised(monkeypatch, single, threaded=True, compiled=True)
    b = _normalised(monkeypatch, double, threaded=True, compiled=True)
    np.testing.assert_array_equal(a.origin_m, b.origin_m)
    for (_, pa), (_, pb) in zip(a.primitives(), b.primitives()):
        for name in ("positions", "normals", "indices"):
            np.testing.assert_array_equal(getattr(pa, name), getattr(pb, name))


def test_validation_keeps_the_readers_float32_and_uint32_arrays():
    """The float64 / int64 copies of a primitive are made only while it is normalised: the
    validated list holds the reader's own arrays (a 20 M triangle model held all its copies at
    once before)."""
    raw = _with_positions(_scene(), np.float32)
    for obj in raw.objects:
        obj.primitives[0].indices = obj.primitives[0].indices.astype(np.uint32)
    items = normalize_module._validated_primitives(raw, "balls.obj", list(raw.materials), [])
    for (_, positions, indices, rprim, _), obj in zip(items, raw.objects):
        assert positions is obj.primitives[0].positions and positions.dtype == np.float32
        assert indices is obj.primitives[0].indices and indices.dtype == np.uint32
