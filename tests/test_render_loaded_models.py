"""Models loaded from files render as the file means them: a Z-up OBJ stands upright (with
``--up z``), and a georeferenced copy 1e6 m from the origin renders the same image as the
original.  The references are the same model written in the plain frame, so nothing here
depends on a number produced by the code under test."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer

W, H = 160, 120
MTL = "newmtl wall\nKd 0.7 0.7 0.7\nnewmtl roof\nKd 0.8 0.05 0.05\n"


def _box(lo, hi):
    """Corners and outward quads (1-based, counter-clockwise seen from outside) of a box in a
    Y-up frame."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    return v, quads


def _write_house(path, to_file_frame, offset=(0.0, 0.0, 0.0)):
    """A 10 x 8 m block, 6 m tall, with a red 1 m slab on top, authored Y-up and written through
    ``to_file_frame`` (Y-up point -> the file's axes), shifted by ``offset`` (file axes)."""
    lines = [f"mtllib {path.with_suffix('.mtl').name}"]
    count = 0
    for name, material, lo, hi in (("Walls", "wall", (0, 0, 0), (10, 6, 8)),
                                   ("Roof", "roof", (-0.5, 6, -0.5), (10.5, 7, 8.5))):
        verts, quads = _box(lo, hi)
        lines += [f"o {name}", f"usemtl {material}"]
        for p in verts:
            q = np.asarray(to_file_frame(np.array(p, float))) + np.asarray(offset)
            lines.append("v %.6f %.6f %.6f" % tuple(q))
        lines += ["f " + " ".join(str(count + i) for i in quad) for quad in quads]
        count += len(verts)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".mtl").write_text(MTL)
    return path


def _render(ctx, scene, eye, target):
    renderer = Renderer(ctx, RenderOptions())
    try:
        renderer.set_scene(scene)
        renderer.render(Camera.look_at(eye, target, fov_y_deg=60.0), (W, H))
        return renderer.read_aov("beauty"), renderer.read_aov("id")
    finally:
        renderer.release()



def test_z_up_obj_stands_upright(ctx, tmp_path):
    y_up = _write_house(tmp_path / "y_up.obj", lambda p: p)
    # Y-up (x, y, z) is Z-up (x, -z, y): height along the file's +Z
    z_up = _write_house(tmp_path / "z_up.obj", lambda p: np.array([p[0], -p[2], p[1]]))
    opts = LoadOptions(use_cache=False, units="m")
    reference = load_scene(str(y_up), opts)
    standing = load_scene(str(z_up), LoadOptions(use_cache=False, units="m", up="z"))
    lo, hi = standing.bounds_file()
    assert hi[1] - lo[1] == pytest.approx(7.0, abs=1e-5)      # 7 m tall along +Y
    eye, target = (5.0, 1.7, 25.0), (5.0, 3.5, 4.0)
    expected, _ = _render(ctx, reference, eye, target)
    image, ids = _render(ctx, standing, eye, target)
    imgcheck.assert_close(image, expected, 2.0, "z_up_obj_upright")
    # and "upright" in the picture itself: the red roof is above the grey walls
    roof = standing.objects.index(standing.find_object("Roof")) + 1
    walls = standing.objects.index(standing.find_object("Walls")) + 1
    roof_rows, wall_rows = np.nonzero(ids == roof)[0], np.nonzero(ids == walls)[0]
    assert len(roof_rows) > 50 and len(wall_rows) > 500
    assert roof_rows.mean() < wall_rows.mean() - 10


def test_georeferenced_copy_renders_the_same_image(ctx, tmp_path):
    offset = np.array([1.0e6, 0.0, -1.0e6])
    plain = _write_house(tmp_path / "plain.obj", lambda p: p)
    geo = _write_house(tmp_path / "geo.obj", lambda p: p, offset=offset)
    opts = LoadOptions(use_cache=False, units="m")
    plain_scene, geo_scene = load_scene(str(plain), opts), load_scene(str(geo), opts)
    # the file frame keeps the georeferenced coordinates to the millimetre
    np.testing.assert_allclose(geo_scene.bounds_file()[0], plain_scene.bounds_file()[0] + offset,
                               atol=1e-3)
    eye, target = np.array([-6.0, 1.7, 20.0]), np.array([5.0, 3.0, 4.0])
    expected, _ = _render(ctx, plain_scene, eye, target)
    image, _ = _render(ctx, geo_scene, eye + offset, target + offset)
    imgcheck.assert_close(image, expected, 2.0, "georeferenced_1e6")
