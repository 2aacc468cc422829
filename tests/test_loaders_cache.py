"""The scene cache: bit-identical round trip, invalidation (content, dependencies, options),
corrupt entries, eviction."""

from __future__ import annotations

import importlib.util
import os
import sys
import types

import numpy as np
import pytest

import archwalk.loaders as loaders
from archwalk import scene as scene_module
from archwalk.loaders import cache
from archwalk.loaders.normalize import normalize
from archwalk.loaders.options import LoadOptions
from archwalk.loaders.raw import RawObject, RawPrimitive, RawScene
from archwalk.scene import AlphaMode, Material, Texture

from test_loaders_normalize import CUBE_CORNERS, CUBE_FACES, box


def textured_scene():
    rng = np.random.default_rng(7)
    brick = Texture(name="brick.png", rgba=rng.integers(0, 256, (4, 6, 4), dtype=np.uint8),
                    source_path="/models/tex/brick.png")
    mats = [
        Material(name="brick", base_color=(1.0, 1.0, 1.0, 1.0), base_color_texture=brick),
        Material(name="brick_dark", base_color=(0.5, 0.4, 0.3, 1.0), base_color_texture=brick,
                 roughness=0.7),
        Material(name="glass", base_color=(0.6, 0.7, 0.8, 0.25), alpha_mode=AlphaMode.BLEND,
                 double_sided=True, metallic=0.1),
        Material(name="tiles", missing_texture="tiles.jpg", alpha_mode=AlphaMode.MASK,
                 alpha_cutoff=0.3),
    ]
    walls = RawPrimitive(positions=box((12, 3, 8), (500000.0, 0, 5000000.0)),
                         indices=CUBE_FACES.copy(), material=0,
                         uvs=rng.random((8, 2)))
    glass = RawPrimitive(positions=box((2, 2, 0.01), (500001.0, 0, 5000000.0)),
                         indices=CUBE_FACES.copy(), material=2,
                         normals=CUBE_CORNERS - 0.5)
    raw = RawScene(objects=[RawObject("Walls", [walls]), RawObject("Window", [glass]),
                            RawObject("spawn", [], np.diag([1.0, 1.0, 1.0, 1.0]))],
                   materials=mats, format="gltf", native_units="m",
                   warnings=["texture 'tiles.jpg' not found"])
    raw.objects[2].world_transform[:3, 3] = [500003.0, 1.7, 5000002.0]
    return normalize(raw, "/models/house.glb", LoadOptions())


def assert_same_scene(a, b):
    for name in ("source_path", "source_format", "unit_scale", "units", "units_guessed",
                 "up_axis", "up_guessed", "warnings"):
        assert getattr(a, name) == getattr(b, name), name
    assert a.origin_m.dtype == b.origin_m.dtype and np.array_equal(a.origin_m, b.origin_m)
    assert [o.name for o in a.objects] == [o.name for o in b.objects]
    for oa, ob in zip(a.objects, b.objects):
        assert np.array_equal(oa.world_transform, ob.world_transform)
        assert len(oa.primitives) == len(ob.primitives)
        for pa, pb in zip(oa.primitives, ob.primitives):
            assert pa.material == pb.material
            for name in ("positions", "normals", "uvs", "indices"):
                xa, xb = getattr(pa, name), getattr(pb, name)
                if xa is None:
                    assert xb is None
                    continue
                assert xa.dtype == xb.dtype and xa.shape == xb.shape and xb.flags.c_contiguous
                assert xa.tobytes() == xb.tobytes(), name  # bit-identical
    assert len(a.materials) == len(b.materials)
    for ma, mb in zip(a.materials, b.materials):
        for name in ("name", "base_color", "alpha_mode", "alpha_cutoff", "double_sided",
                     "roughness", "metallic", "missing_texture"):
            assert getattr(ma, name) == getattr(mb, name), name
        assert type(mb.base_color) is tuple and isinstance(mb.alpha_mode, AlphaMode)
        ta, tb = ma.base_color_texture, mb.base_color_texture
        assert (ta is None) == (tb is None)
        if ta is not None:
            assert (ta.name, ta.source_path) == (tb.name, tb.source_path)
            assert tb.rgba.dtype == np.uint8 and np.array_equal(ta.rgba, tb.rgba)


def test_round_trip_is_bit_identical(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    scene = textured_scene()
    entry = cache.store("k1", scene, [])
    assert entry == tmp_path / "k1.npz" and entry.is_file()
    assert not list(tmp_path.glob("*.tmp"))
    back = cache.load("k1")
    assert back is not None
    assert_same_scene(scene, back)
    # One decoded texture shared by two materials stays shared.
    assert back.materials[0].base_color_texture is back.materials[1].base_color_texture


def test_a_cached_scene_has_its_primitives_bounds_without_a_pass_over_their_vertices(
        tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    cache.store("kb", textured_scene(), [])
    back = cache.load("kb")
    prims = [p for _, p in back.primitives()]
    expected = [(p.positions.astype(np.float64).min(axis=0),
                 p.positions.astype(np.float64).max(axis=0)) for p in prims]

    def a_pass(*args, **kwargs):
        raise AssertionError("a pass over a primitive's vertices")

    monkeypatch.setattr(scene_module, "point_bounds", a_pass)
    for prim, (lo, hi) in zip(prims, expected):
        got_lo, got_hi = back.primitive_bounds(prim)
        assert np.array_equal(got_lo, lo) and np.array_equal(got_hi, hi)
    lo, hi = back.bounds_scene()
    assert np.array_equal(lo, np.min([e[0] for e in expected], axis=0))
    assert np.array_equal(hi, np.max([e[1] for e in expected], axis=0))


def test_missing_entry_is_none(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    assert cache.load("nothing") is None


@pytest.mark.parametrize("damage", ["garbage", "truncate", "empty"])
def test_corrupt_entry_is_ignored_and_removed(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    entry = cache.store("k2", textured_scene(), [])
    data = entry.read_bytes()
    entry.write_bytes({"garbage": b"not a zip" * 100, "truncate": data[: len(data) // 2],
                       "empty": b""}[damage])
    assert cache.load("k2") is None
    assert not entry.exists()


def test_eviction_keeps_the_newest(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    scene = textured_scene()
    first = cache.store("old", scene, [])
    size = first.stat().st_size
    os.utime(first, ns=(1_000_000_000, 1_000_000_000))  # long ago
    second = cache.store("new", scene, [], max_bytes=int(size * 1.5))
    assert second.is_file() and not first.exists()


class CountingReader:
    """A reader stand-in reading 'width' (first line of the file) and listing a dependency."""

    def __init__(self, dependency):
        self.calls = 0
        self.dependency = dependency

    def read(self, path, progress):
        self.calls += 1
        width = float(open(path).read().split()[0])
        prim = RawPrimitive(positions=box((width, 3, 8)), indices=CUBE_FACES.copy(), material=0)
        return RawScene(objects=[RawObject("Box", [prim])], materials=[Material("m")],
                        format="fake", dependencies=[str(self.dependency)])


@pytest.fixture
def counting(tmp_path, monkeypatch):
    dep = tmp_path / "house.mtl"
    dep.write_text("newmtl m\n")
    reader = CountingReader(dep)
    module = types.ModuleType("archwalk_test_counting_reader")
    module.read = reader.read
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(loaders.READERS, ".fake", module.__name__)
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    model = tmp_path / "house.fake"
    model.write_text("12\n")
    return reader, model, dep


def test_second_load_comes_from_the_cache(counting):
    reader, model, _ = counting
    first = loaders.load_scene(model)
    second = loaders.load_scene(model)
    assert reader.calls == 1
    assert_same_scene(first, second)
    loaders.load_scene(model, LoadOptions(use_cache=False))
    assert reader.calls == 2


def test_file_change_invalidates(counting):
    reader, model, _ = counting
    loaders.load_scene(model)
    model.write_text("20\n")
    scene = loaders.load_scene(model)
    assert reader.calls == 2
    lo, hi = scene.bounds_file()
    assert hi[0] - lo[0] == pytest.approx(20.0)


def test_dependency_change_invalidates(counting):
    reader, model, dep = counting
    loaders.load_scene(model)
    dep.write_text("newmtl m\nKd 1 0 0\n")
    loaders.load_scene(model)
    assert reader.calls == 2
    loaders.load_scene(model)
    assert reader.calls == 2
    dep.unlink()
    loaders.load_scene(model)
    assert reader.calls == 3


def test_options_are_part_of_the_key(counting):
    reader, model, _ = counting
    a = loaders.load_scene(model)
    b = loaders.load_scene(model, LoadOptions(units="cm"))
    c = loaders.load_scene(model, LoadOptions(up="z"))
    assert reader.calls == 3
    assert a.units == "m" and b.units == "cm" and c.up_axis == "z"


def test_corrupt_entry_is_rewritten_by_load_scene(counting, tmp_path):
    reader, model, _ = counting
    loaders.load_scene(model)
    (entry,) = (tmp_path / "cache").glob("*.npz")
    entry.write_bytes(b"PK\x03\x04 broken")
    scene = loaders.load_scene(model)
    assert reader.calls == 2 and scene.triangle_count == 12
    loaders.load_scene(model)
    assert reader.calls == 2  # rewritten and used again


def test_unwritable_cache_folder_is_not_an_error(counting, tmp_path, monkeypatch):
    reader, model, _ = counting
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(blocker / "cache"))
    assert loaders.load_scene(model).triangle_count == 12
    assert loaders.load_scene(model).triangle_count == 12
    assert reader.calls == 2


def test_real_obj_reader_round_trip(tmp_path, monkeypatch):
    if importlib.util.find_spec("archwalk.loaders.obj") is None:
        pytest.skip("archwalk.loaders.obj is not written yet")
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "column.obj"
    seg = 24
    angle = 2 * np.pi * np.arange(seg) / seg
    lines = [f"v {np.cos(a) * 300:.4f} {y} {-np.sin(a) * 300:.4f}" for y in (0, 6000) for a in angle]
    lines += [f"f {i + 1} {(i + 1) % seg + 1} {(i + 1) % seg + seg + 1} {i + seg + 1}"
              for i in range(seg)]
    path.write_text("o Column\n" + "\n".join(lines) + "\n")
    first = loaders.load_scene(path)
    second = loaders.load_scene(path)
    assert_same_scene(first, second)
    assert first.units == "mm" and first.triangle_count == 2 * seg
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 1
