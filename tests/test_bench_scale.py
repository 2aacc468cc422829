"""The scale benchmark's model generator and rows (archwalk.bench.scale), on a tiny estate: the
files it writes hold the geometry placed where it says, with normals exactly when asked."""

from __future__ import annotations

import numpy as np

from archwalk.bench import scale
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.scene import Material


def _box():
    v = np.array([[x, y, z] for x in (0.0, 4.0) for y in (0.0, 3.0) for z in (0.0, 5.0)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return {0: (v, f)}


def test_estate_places_copies_on_a_grid():
    meshes = scale.estate(_box(), 5)
    v, f = meshes[0]
    assert len(f) == 5 * 12 and len(v) == 5 * 8
    # 5 copies on a 3-wide grid: x offsets 0, 60, 120 m; z offsets 0 and 60 m
    assert v[:, 0].max() == 2 * scale.SPACING_M + 4.0 and v[:, 2].max() == scale.SPACING_M + 5.0
    assert f.max() == len(v) - 1


def test_written_files_load_with_and_without_normals(tmp_path):
    meshes = scale.estate(_box(), 4)
    materials = [Material(name="wall")]
    for with_normals in (False, True):
        glb = tmp_path / f"e{with_normals}.glb"
        obj = tmp_path / f"e{with_normals}.obj"
        scale.write_glb(meshes, materials, glb, with_normals)
        scale.write_obj(meshes, obj, with_normals)
        # the glTF JSON chunk names a NORMAL attribute, the OBJ has vn lines, exactly when asked
        assert (b'"NORMAL"' in glb.read_bytes()) == with_normals
        assert ("\nvn " in obj.read_text()) == with_normals
        for path in (glb, obj):
            loaded = load_scene(path, LoadOptions(use_cache=False, units="m"))
            assert loaded.triangle_count == 4 * 12
            lo = np.min([p.positions.min(axis=0) for _, p in loaded.primitives()], axis=0)
            hi = np.max([p.positions.max(axis=0) for _, p in loaded.primitives()], axis=0)
            np.testing.assert_allclose(hi - lo, [scale.SPACING_M + 4.0, 3.0,
                                                 scale.SPACING_M + 5.0], atol=1e-4)
    assert (tmp_path / "eFalse.glb").stat().st_size < (tmp_path / "eTrue.glb").stat().st_size


def test_normals_rows_compare_both_paths():
    rows = scale._normals_rows(scale.estate(_box(), 2), "tiny")
    assert [r["setting"] for r in rows] == ["normals: numpy reference",
                                            "normals: compiled (numba)"]
    assert rows[1]["errors"]["max_normal_diff"] <= 1e-12
    assert rows[1]["errors"]["split_differs"] == 0.0
    assert all(r["triangles"] == 24 for r in rows)
