"""Without meshoptimizer (the ``lod`` extra) the viewer draws full detail and says how to get the
levels: one line with the install command, never an exception text."""

from __future__ import annotations

import sys

import numpy as np

from imgcheck import scene_of
from archwalk.render.lod import LodJob, status_text
from archwalk.scene import Material, Primitive


def _big_plane(n: int = 40) -> Primitive:
    s = np.linspace(-2.0, 2.0, n + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    pos = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()]).astype(np.float32)
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    tri = np.concatenate([np.stack([i, i + 1, i + n + 2], -1),
                          np.stack([i, i + n + 2, i + n + 1], -1)]).astype(np.uint32)
    return Primitive(pos, np.tile(np.float32([0, 1, 0]), (len(pos), 1)), None, tri, 0)


def test_without_meshoptimizer_the_status_names_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "meshoptimizer", None)     # import fails as if missing
    scene = scene_of([("floor", [_big_plane()])], [Material("grey")])
    job = LodJob(scene, use_cache=False)
    assert job.wait(30.0)
    assert job.result is None
    line = status_text(job, None, 1.0)
    assert line.startswith("level of detail off: ")
    assert 'pip install "archwalk[lod]"' in line
    assert "Error" not in line and "Traceback" not in line and "No module" not in line
    assert status_text(job, None, 0.0).startswith("level of detail: off (pixel error 0)")


def test_a_model_too_small_for_levels_needs_no_meshoptimizer(monkeypatch):
    monkeypatch.setitem(sys.modules, "meshoptimizer", None)
    scene = scene_of([("floor", [_big_plane(8)])], [Material("grey")])    # 128 triangles
    job = LodJob(scene, use_cache=False)
    assert job.wait(30.0)
    assert job.error is None and len(job.result.lo) == 0
    assert status_text(job, None, 1.0) == ("level of detail: none needed (no primitive is big "
                                           "enough)")
