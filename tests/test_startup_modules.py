"""What the viewer does not load (docs/benchmarks.md, "Memory"): numba stays out of the process
until walking's preparation starts after the first frame, and numba's BLAS probe never loads
scipy.linalg (17 MiB and 250 modules: numpy.testing, numpy.f2py, unittest, ...), checked in a
fresh interpreter each, since this one has imported both long ago."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# a kernel of the collision code runs (numba's CPU target loads its registries, the BLAS probe
# among them); then what that left imported, and whether scipy.linalg still imports on request
_KERNEL_RUN = """
import json, sys
import numpy as np
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import quad_triangles

floor = quad_triangles([-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0])
caster = RayCaster(floor, np.zeros(len(floor), np.int32))
hit = caster.cast([0.25, 1.0, 0.25], [0.0, -1.0, 0.0], 10.0)
loaded = "scipy.linalg" in sys.modules
registries_loaded = "numba.np.arraymath" in sys.modules
import numba.np.arraymath
try:
    import scipy.linalg
    later = hasattr(scipy.linalg, "solve")
except ImportError:
    later = None
print(json.dumps({"dist": hit.distance_m, "scipy_linalg": loaded, "probed": registries_loaded,
                  "have_blas": numba.np.arraymath._HAVE_BLAS, "later_import": later}))
"""

# the viewer opens the sample house (a GLB) with walking held back until the test lets it go
_VIEWER_RUN = """
import json, sys, threading
from archwalk.app.viewer import RunOptions, Viewer
from archwalk.loaders import load_scene
from archwalk.settings import Settings

scene = load_scene(sys.argv[1])
settings = Settings()
settings.viewer.width, settings.viewer.height = 160, 120
settings.viewer.vsync = False
gate = threading.Event()
run = RunOptions(gamepad=False, ui=False, wait_for_walking=False, collision_gate=gate)
with Viewer(scene, settings, run) as v:
    while v.first_frame_s is None:
        assert v.step()
    numba_at_first_frame = "numba" in sys.modules
    gate.set()
    # minutes only where numba's cache is cold (the collision kernels are compiled first)
    assert v.collision_job.wait(300.0), "collision was not ready in 300 s"
    while not v.walkable:
        assert v.step()
    print(json.dumps({"numba_at_first_frame": numba_at_first_frame,
                      "numba_when_walkable": "numba" in sys.modules,
                      "scipy_linalg": "scipy.linalg" in sys.modules}))
"""


def _run(code: str, env: dict, *args: str, timeout_s: float = 180.0) -> dict:
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                          text=True, timeout=timeout_s)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_running_a_kernel_does_not_load_scipy_linalg_which_still_imports_on_request(
        subprocess_env):
    out = _run(_KERNEL_RUN, subprocess_env)
    assert out["dist"] == pytest.approx(1.0, abs=1e-5)      # the floor 1 m under the origin
    assert out["probed"] is True                              # the kernel ran numba's probe
    assert out["scipy_linalg"] is False
    assert out["have_blas"] is False                          # numba's probe answered "no BLAS"
    if out["later_import"] is not None:                       # scipy installed: still usable
        assert out["later_import"] is True


@pytest.mark.window
def test_the_viewer_opens_a_glb_without_numba_before_its_first_frame_or_scipy_linalg(
        xvfb_display, subprocess_env, repo_root):
    env = dict(subprocess_env, DISPLAY=xvfb_display)
    out = _run(_VIEWER_RUN, env, str(repo_root / "assets" / "house.glb"), timeout_s=420.0)
    assert out["numba_at_first_frame"] is False
    assert out["numba_when_walkable"] is True      # walking's kernels did load, after the frame
    assert out["scipy_linalg"] is False
