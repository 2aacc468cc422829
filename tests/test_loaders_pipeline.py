"""load_scene's checks and registry, and compute_normals (hard edges, smooth cylinders,
degenerate triangles).  A fake reader stands in for the format readers."""

from __future__ import annotations

import io
import os
import sys
import types

import numpy as np
import pytest

import archwalk.loaders as loaders
from archwalk.errors import InputError
from archwalk.loaders.normals import DEFAULT_CREASE_DEG, compute_normals
from archwalk.loaders.options import LoadOptions
from archwalk.loaders.progress import TerminalProgress, no_progress, progress_for_file
from archwalk.loaders.raw import RawObject, RawPrimitive, RawScene
from archwalk.scene import Material

from test_loaders_normalize import CUBE_CORNERS, CUBE_FACES


def cylinder(segments=64, radius=0.3, height=3.0):
    """A closed cylinder along +Y: two rings plus cap centres, counter-clockwise outward."""
    angle = 2 * np.pi * np.arange(segments) / segments
    ring = np.column_stack([radius * np.cos(angle), np.zeros(segments), -radius * np.sin(angle)])
    top = ring + [0, height, 0]
    pos = np.vstack([ring, top, [[0, 0, 0], [0, height, 0]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    bottom_c, top_c = 2 * segments, 2 * segments + 1
    side = np.vstack([np.column_stack([i, j, j + segments]), np.column_stack([i, j + segments, i + segments])])
    caps = np.vstack([np.column_stack([np.full(segments, bottom_c), j, i]),
                      np.column_stack([np.full(segments, top_c), i + segments, j + segments])])
    return pos, np.vstack([side, caps])


def test_cube_gets_24_vertices_with_axis_normals():
    pos, normals, uvs, idx = compute_normals(CUBE_CORNERS, CUBE_FACES)
    assert len(pos) == 24 and uvs is None and idx.dtype == np.uint32 and idx.shape == (12, 3)
    np.testing.assert_array_equal(pos[idx], CUBE_CORNERS[CUBE_FACES])  # same triangles
    axes = np.abs(normals).max(axis=1)
    np.testing.assert_allclose(axes, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    # Every corner's normal is its own face's normal.
    tri = pos[idx]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    face_n /= np.linalg.norm(face_n, axis=1)[:, None]
    for k in range(3):
        np.testing.assert_allclose(normals[idx[:, k]], face_n, atol=1e-12)


def test_cylinder_sides_are_smooth_and_caps_hard():
    pos, tri = cylinder(64)
    out_pos, normals, _, idx = compute_normals(pos, tri)
    # 128 smooth side vertices + 2 caps of 64 ring copies and a centre each.
    assert len(out_pos) == 128 + 2 * 65
    side_faces = idx[:128]
    side_vertices = np.unique(side_faces)
    assert len(side_vertices) == 128
    radial = out_pos[side_vertices] * [1, 0, 1]
    radial /= np.linalg.norm(radial, axis=1)[:, None]
    np.testing.assert_allclose(normals[side_vertices], radial, atol=1e-9)
    bottom, top = np.unique(idx[128:192]), np.unique(idx[192:])
    np.testing.assert_allclose(normals[bottom], np.tile([0, -1, 0], (65, 1)), atol=1e-12)
    np.testing.assert_allclose(normals[top], np.tile([0, 1, 0], (65, 1)), atol=1e-12)


def test_coarse_prism_stays_faceted():
    # 6 segments turn 60 degrees per facet, beyond the 40-degree crease: hard edges.
    assert DEFAULT_CREASE_DEG < 60
    pos, tri = cylinder(6)
    out_pos, normals, _, idx = compute_normals(pos, tri)
    assert len(np.unique(idx[:12])) == 24


def test_degenerate_triangles_get_finite_normals():
    pos = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1], [5, 5, 5.0]])
    tri = np.array([[0, 1, 2], [0, 3, 1], [4, 4, 4], [1, 1, 3]])
    out_pos, normals, _, idx = compute_normals(pos, tri)
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    # The only real triangle (0, 3, 1) faces +Y.
    np.testing.assert_allclose(normals[idx[1]], np.tile([0, 1, 0], (3, 1)), atol=1e-12)


def test_uvs_follow_the_split_vertices():
    uvs = CUBE_CORNERS[:, :2] * 0.5
    pos, normals, out_uvs, idx = compute_normals(CUBE_CORNERS, CUBE_FACES, uvs=uvs)
    np.testing.assert_array_equal(out_uvs[idx], uvs[CUBE_FACES])


def test_high_valence_fan_is_flat():
    # A 200-sided disc: its centre touches 200 coplanar triangles (the bucketed path).
    n = 200
    angle = 2 * np.pi * np.arange(n) / n
    pos = np.vstack([[[0, 0, 0]], np.column_stack([np.cos(angle), np.zeros(n), -np.sin(angle)])])
    tri = np.column_stack([np.zeros(n, int), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n])
    out_pos, normals, _, idx = compute_normals(pos, tri)
    assert len(out_pos) == n + 1
    np.testing.assert_allclose(normals, np.tile([0, 1, 0], (n + 1, 1)), atol=1e-12)


# ---- load_scene: checks, registry, reader wiring -----------------------------------------------

def test_supported_extensions():
    exts = loaders.supported_extensions()
    for ext in (".glb", ".gltf", ".obj", ".json", ".ply", ".stl", ".off", ".3mf", ".dae"):
        assert ext in exts


def expect_input_error(path, text, **kw):
    with pytest.raises(InputError) as info:
        loaders.load_scene(path, LoadOptions(use_cache=False), **kw)
    assert info.value.source == os.fspath(path)
    assert text in info.value.message
    return info.value


def test_missing_file(tmp_path):
    expect_input_error(tmp_path / "nope.glb", "no such file")


def test_directory(tmp_path):
    folder = tmp_path / "model.obj"
    folder.mkdir()
    expect_input_error(folder, "is a directory")


def test_empty_file(tmp_path):
    path = tmp_path / "empty.obj"
    path.write_bytes(b"")
    expect_input_error(path, "the file is empty")


def test_unknown_extension_lists_the_supported_ones(tmp_path):
    path = tmp_path / "house.skp"
    path.write_bytes(b"data")
    err = expect_input_error(path, "unsupported file type ('.skp')")
    assert ".glb" in err.message and ".obj" in err.message


def test_unreadable_file_via_mocked_access(tmp_path, monkeypatch):
    path = tmp_path / "house.obj"
    path.write_bytes(b"v 0 0 0\n")
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False)
    expect_input_error(path, "permission denied")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root reads anything")
def test_unreadable_file_chmod(tmp_path):
    path = tmp_path / "house.obj"
    path.write_bytes(b"v 0 0 0\n")
    path.chmod(0)
    try:
        expect_input_error(path, "permission denied")
    finally:
        path.chmod(0o644)


def test_missing_reader_module_is_an_internal_error(tmp_path, monkeypatch):
    path = tmp_path / "house.xyz"
    path.write_bytes(b"data")
    monkeypatch.setitem(loaders.READERS, ".xyz", "archwalk.loaders.no_such_reader")
    with pytest.raises(RuntimeError, match="could not be imported"):
        loaders.load_scene(path, LoadOptions(use_cache=False))


class FakeReader:
    """A reader module stand-in: returns a 6 x 3 x 12 m box in mm, counting its calls."""

    def __init__(self):
        self.calls = 0
        self.dependencies: list[str] = []

    def read(self, path, progress):
        self.calls += 1
        progress(0.5, "reading")
        size = np.array([6000.0, 3000.0, 12000.0])
        prim = RawPrimitive(positions=CUBE_CORNERS * size, indices=CUBE_FACES.copy(), material=0)
        return RawScene(objects=[RawObject("Box", [prim])], materials=[Material("concrete")],
                        format="fake", dependencies=list(self.dependencies))


@pytest.fixture
def fake_reader(monkeypatch, tmp_path):
    reader = FakeReader()
    module = types.ModuleType("archwalk_test_fake_reader")
    module.read = reader.read
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(loaders.READERS, ".fake", module.__name__)
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    return reader


def test_load_scene_reads_and_normalises(tmp_path, fake_reader):
    path = tmp_path / "box.FAKE"  # extensions are matched case-insensitively
    path.write_bytes(b"box")
    seen = []
    scene = loaders.load_scene(path, LoadOptions(use_cache=False), progress=lambda f, m: seen.append(f))
    assert fake_reader.calls == 1
    assert scene.units == "mm" and scene.units_guessed and scene.source_format == "fake"
    lo, hi = scene.bounds_file()
    np.testing.assert_allclose(hi - lo, [6, 3, 12], rtol=1e-6)
    assert seen and seen[-1] == 1.0 and all(0 <= f <= 1 for f in seen)
    assert seen == sorted(seen)
    assert not (tmp_path / "cache").exists()  # use_cache=False writes nothing


# ---- progress bar ------------------------------------------------------------------------------

class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_draws_throttles_and_clears():
    stream = FakeTerminal()
    bar = TerminalProgress("loading x.obj", stream=stream, min_interval_s=3600.0, width=10)
    bar(0.5, "parsing")
    assert "[#####-----]  50% parsing" in stream.getvalue()
    drawn = stream.getvalue()
    bar(0.6, "parsing")  # within the interval: not redrawn
    assert stream.getvalue() == drawn
    bar(1.0, "done")  # erased: the line ends blank with the cursor at its start
    assert stream.getvalue().endswith("\r" + " " * len(drawn.strip("\r")) + "\r")


def test_progress_bar_is_silent_off_a_terminal(tmp_path):
    stream = io.StringIO()
    bar = TerminalProgress("x", stream=stream, min_interval_s=0.0)
    bar(0.3, "a")
    bar.close()
    assert stream.getvalue() == ""
    no_progress(0.5, "nothing happens")
    small = tmp_path / "small.obj"
    small.write_text("v 0 0 0\n")
    assert progress_for_file(small, stream=FakeTerminal()).enabled is False
    assert progress_for_file(small, stream=FakeTerminal(), min_bytes=1).enabled is True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compute_normals_on_random_meshes_keeps_triangles(seed):
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(60, 3))
    pos[:5] = pos[5]  # repeated vertices make some triangles degenerate
    tri = rng.integers(0, 60, size=(400, 3))
    tri[:20, 1] = tri[:20, 0]  # and some with a repeated corner
    out_pos, normals, _, idx = compute_normals(pos, tri)
    np.testing.assert_array_equal(out_pos[idx], pos[tri])  # same triangles, same order
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)
    assert len(np.unique(idx)) == len(out_pos)  # no unused vertices
