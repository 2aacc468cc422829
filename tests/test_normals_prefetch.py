"""numba's import and the normals kernels' load started beside the reading of a glTF
(`normals.prefetch_compiled`, called by the glTF reader with `gltf.triangles_without_normals`):
the estimate from the JSON, when a prefetch starts, and that the kernels are loaded by it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from archwalk.loaders import normals as N
from archwalk.loaders.gltf import triangles_without_normals
from test_loaders_gltf import GltfBuilder

ROOT = Path(__file__).resolve().parents[1]


def test_triangles_without_normals_counts_the_primitives_that_lack_them():
    gltf_json = {
        "accessors": [{"count": 300}, {"count": 90}, {"count": 12}, {"count": 50}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 3}, "indices": 0},            # 100
                            {"attributes": {"POSITION": 3, "NORMAL": 2}, "indices": 1}]},
            {"primitives": [{"attributes": {"POSITION": 1}},                          # 30
                            {"attributes": {"POSITION": 2}, "mode": 5},               # 10
                            {"attributes": {"POSITION": 2}, "mode": 6},               # 10
                            {"attributes": {"POSITION": 3}, "mode": 1}]},             # lines
        ],
    }
    assert triangles_without_normals(gltf_json) == 100 + 30 + 10 + 10


@pytest.mark.parametrize("broken", [
    {"meshes": [{"primitives": [{"attributes": {"POSITION": 7}}]}], "accessors": []},
    {"meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
     "accessors": [{"count": "many"}]},
    {"meshes": "none"},
    {"meshes": [{"primitives": [None]}]},
])
def test_a_malformed_json_estimates_nothing_instead_of_failing(broken):
    assert triangles_without_normals(broken) == 0


def test_no_prefetch_below_the_compiled_threshold():
    assert N.prefetch_compiled(N.COMPILED_MIN_TRIANGLES - 1) is None


_CHILD = """
import sys
from archwalk.loaders import gltf, normals
normals.COMPILED_MIN_TRIANGLES = int(sys.argv[2])   # a tiny file stands for a big one
raw = gltf.read(sys.argv[1])
thread = normals._prefetch_thread
started = thread is not None
if started:
    thread.join()
kernels = sys.modules.get("archwalk.loaders._normals_kernel")
loaded = kernels is not None and bool(kernels.split_normals.signatures)
# once loaded, another model of the process starts no second prefetch
again = normals.prefetch_compiled(int(sys.argv[2])) if loaded else "-"
print(started, loaded, "numba" in sys.modules, again)
"""


def _read_in_child(path: str, threshold: int) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _CHILD, path, str(threshold)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_reading_a_glb_without_normals_loads_the_kernels_on_a_thread(tmp_path):
    pytest.importorskip("numba")
    N._kernel_module().compile_kernels()   # numba's disk cache holds them (as after warm-up)
    b = GltfBuilder()
    grid = np.array([[x, 0.0, z] for x in range(3) for z in range(3)], np.float32)
    triangles = [[i * 3 + j, i * 3 + j + 1, i * 3 + j + 3] for i in range(2) for j in range(2)]
    b.node(mesh=b.mesh([b.primitive(grid, triangles)]))
    path = b.write_glb(tmp_path / "bare.glb")
    # 4 triangles without normals: a prefetch from a threshold of 4, none from 5
    assert _read_in_child(path, 4) == ["True", "True", "True", "None"]
    assert _read_in_child(path, 5) == ["False", "False", "False", "-"]


def test_a_glb_with_normals_starts_no_prefetch(tmp_path):
    b = GltfBuilder()
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    b.node(mesh=b.mesh([b.primitive(tri, [0, 1, 2], normals=[[0, 0, 1]] * 3)]))
    path = b.write_glb(tmp_path / "normals.glb")
    assert _read_in_child(path, 1) == ["False", "False", "False", "-"]
