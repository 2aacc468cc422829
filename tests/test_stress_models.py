"""Stress: very small and very large models after unit normalisation — a 10 cm dollhouse and a
2 km campus, written as OBJ files in millimetres and in metres, loaded through
`archwalk.loaders.load_scene`.  Checks the unit guess (the documented rule of
archwalk/loaders/normalize.py, including where it needs ``--units``), the sizes in metres, that
positions far from the file origin keep sub-millimetre precision, and that walking and
rendering stay finite.  ARCHWALK_STRESS_SCALE (default 1) lengthens the walks.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import imgcheck
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.views import default_exterior_camera
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster

SCALE = max(1, int(os.environ.get("ARCHWALK_STRESS_SCALE", "1")))
pytestmark = pytest.mark.stress

# (lo, hi) boxes in metres, +Y up: a slab and buildings
DOLLHOUSE_M = [((0.0, -0.005, 0.0), (0.10, 0.0, 0.08)),          # 10 x 8 cm floor
               ((0.0, 0.0, 0.0), (0.10, 0.06, 0.003)),            # walls 3 mm thick, 6 cm high
               ((0.0, 0.0, 0.077), (0.10, 0.06, 0.08)),
               ((0.0, 0.0, 0.0), (0.003, 0.06, 0.08))]
CAMPUS_M = [((0.0, -0.2, 0.0), (2000.0, 0.0, 1500.0))] + [
    ((x, 0.0, z), (x + 60.0, h, z + 40.0))
    for x, z, h in ((200, 300, 20), (900, 200, 45), (1500, 1100, 12), (400, 1200, 30))]
CAMPUS_OFFSET_M = np.array([512_000.0, 0.0, -410_000.0])   # georeferenced: 512 km east


def write_obj(path, boxes, unit_per_m: float, offset_m=(0.0, 0.0, 0.0)) -> None:
    """Closed boxes (lo, hi in metres, shifted by ``offset_m``) as OBJ in file units of
    1/``unit_per_m`` m (1000: millimetres)."""
    lines, base = [], 1
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    for n, (lo, hi) in enumerate(boxes):
        lines.append(f"o box_{n}")         # one object per box, as an exporter writes them
        lo, hi = np.asarray(lo) + offset_m, np.asarray(hi) + offset_m
        for c in corners:
            v = (lo + c * (hi - lo)) * unit_per_m
            lines.append(f"v {v[0]:.6f} {v[1]:.6f} {v[2]:.6f}")
        lines += ["f " + " ".join(str(base + i) for i in q) for q in quads]
        base += 8
    path.write_text("\n".join(lines) + "\n")


def _size(scene) -> np.ndarray:
    lo, hi = scene.bounds_file()
    return hi - lo


@pytest.mark.parametrize("name,boxes,unit_per_m,offset,guess_units,guess_size_m", [
    # 0.1 m in metres: E = 0.1 is no plausible building; "m" lies nearest a house: right.
    ("dollhouse_m", DOLLHOUSE_M, 1.0, (0, 0, 0), "m", 0.10),
    # 100 mm: E = 100 reads as a 100 m building — the documented case that needs --units mm.
    ("dollhouse_mm", DOLLHOUSE_M, 1000.0, (0, 0, 0), "m", 100.0),
    # 2000 m: 500 < E < 5000 is guessed cm (a 20 m house) — needs --units m.
    ("campus_m", CAMPUS_M, 1.0, CAMPUS_OFFSET_M, "cm", 20.0),
    # 2e6 mm: E >= 5000 is mm: right.
    ("campus_mm", CAMPUS_M, 1000.0, CAMPUS_OFFSET_M, "mm", 2000.0),
])
def test_unit_guess_and_explicit_units(tmp_path, name, boxes, unit_per_m, offset, guess_units,
                                       guess_size_m):
    path = tmp_path / f"{name}.obj"
    write_obj(path, boxes, unit_per_m, offset)
    guessed = load_scene(str(path), LoadOptions(use_cache=False))
    assert guessed.units_guessed and guessed.units == guess_units
    assert _size(guessed)[0] == pytest.approx(guess_size_m, rel=1e-6)
    true_units = "m" if unit_per_m == 1.0 else "mm"
    scene = load_scene(str(path), LoadOptions(use_cache=False, units=true_units))
    lo_true = np.min([b[0] for b in boxes], axis=0) + offset
    hi_true = np.max([b[1] for b in boxes], axis=0) + offset
    lo, hi = scene.bounds_file()
    # float32 positions around a float64 origin: sub-millimetre even 500 km from the origin
    assert np.abs(lo - lo_true).max() < 1e-3 and np.abs(hi - hi_true).max() < 1e-3
    assert np.abs(scene.bounds_scene()[0]).max() < 2e3        # stored near the scene origin


def test_georeferenced_millimetres_load_to_the_millimetre(tmp_path):
    # A UTM northing of 4100 km is 4.1e9 mm: such files exist (CAD exports in mm, georeferenced)
    # and must load as precisely as the same model in metres.
    path = tmp_path / "utm_mm.obj"
    offset = np.array([512_000.0, 0.0, -4_100_000.0])
    write_obj(path, CAMPUS_M, 1000.0, tuple(offset))
    scene = load_scene(str(path), LoadOptions(use_cache=False, units="mm"))
    lo_true = np.min([b[0] for b in CAMPUS_M], axis=0) + offset
    hi_true = np.max([b[1] for b in CAMPUS_M], axis=0) + offset
    lo, hi = scene.bounds_file()
    assert np.abs(lo - lo_true).max() < 1e-3 and np.abs(hi - hi_true).max() < 1e-3


def _loaded(tmp_path, name, boxes, unit_per_m, offset, units):
    path = tmp_path / f"{name}.obj"
    write_obj(path, boxes, unit_per_m, offset)
    return load_scene(str(path), LoadOptions(use_cache=False, units=units))


def _walk(scene, eye, seconds):
    c = Controller(WalkOptions(), RayCaster.from_scene(scene), eye_m=eye,
                   origin_m=scene.origin_m, yaw_deg=30.0)
    rng = np.random.default_rng(3)
    for _ in range(int(seconds * 60)):
        c.update(FrameInput(frame_s=1 / 60, forward=1.0, right=float(rng.uniform(-0.5, 0.5)),
                            look_dx_px=float(rng.normal(0, 20))))
        assert np.all(np.isfinite(c.eye_m))
    return c


def test_campus_walk_and_render_stay_finite(tmp_path):
    scene = _loaded(tmp_path, "campus", CAMPUS_M, 1000.0, CAMPUS_OFFSET_M, None)   # mm, guessed
    eye = CAMPUS_OFFSET_M + [100.0, 1.7, 100.0]
    c = _walk(scene, eye, 4 * SCALE)
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-3)        # on the ground, 4100 km out
    assert np.linalg.norm((c.eye_m - eye)[[0, 2]]) > 2.0      # and it moved
    _render_check(scene)


def test_dollhouse_walk_and_render_stay_finite(tmp_path):
    scene = _loaded(tmp_path, "dollhouse", DOLLHOUSE_M, 1000.0, (0, 0, 0), "mm")
    # A person on a 10 cm floor: stands on it, then walks off its edge and falls; all finite.
    c = Controller(WalkOptions(), RayCaster.from_scene(scene), eye_m=(0.05, 1.7, 0.04),
                   origin_m=scene.origin_m)
    c.update(FrameInput(frame_s=1 / 60))
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-4)
    _walk(scene, (0.05, 1.7, 0.04), 2 * SCALE)
    # default_exterior_camera stands at eye height (1.7 m) and a minimum standoff, which
    # leaves a 10 cm model a few pixels; look at it from 25 cm instead.
    from archwalk.camera import Camera

    centre = np.mean(scene.bounds_file(), axis=0)
    _render_check(scene, Camera.look_at(centre + [0.0, 0.12, 0.2], centre, fov_y_deg=60.0))


def _render_check(scene, cam=None):
    ctx = imgcheck.offscreen_context()
    r = Renderer(ctx, RenderOptions())
    try:
        r.set_scene(scene)
        cam = cam or default_exterior_camera(scene)
        r.render(cam, (160, 120), extra_outputs=("depth", "id"))
        beauty, depth, ids = r.read_aov("beauty"), r.read_aov("depth"), r.read_aov("id")
        hit = ids > 0
        assert hit.mean() > 0.02, "the model is not in the default view"
        assert np.all(np.isfinite(depth[hit])) and np.all(depth[hit] > 0)
        size = float(np.max(_size(scene)))
        distance = np.linalg.norm(cam.position_m - np.mean(scene.bounds_file(), axis=0))
        assert depth[hit].max() < 2.0 * (distance + size)
        assert beauty[hit].std() > 0.0 or beauty[hit].mean() > 0.0   # something was shaded
    finally:
        r.release()
        ctx.release()
