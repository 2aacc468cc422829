"""Helpers of the three.js legacy (format 3) tests: write the same authored triangles as an OBJ
(independently of the reader under test), compare loaded triangle soups, render depth."""

from __future__ import annotations

import json

import numpy as np

from archwalk.camera import Camera
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer

W, H = 96, 72
OPTIONS = LoadOptions(use_cache=False, units="m")


def load(path):
    return load_scene(str(path), OPTIONS)


def write_json(path, doc) -> str:
    path.write_text(json.dumps(doc))
    return str(path)


def write_obj(path, triangles) -> str:
    """``triangles``: [(material name, (r, g, b) Kd, ((p0, p1, p2), uvs or None))] in file
    axes; each corner gets its own ``v`` (and ``vt``, uvs as written: v up)."""
    lines, mtl, seen = [f"mtllib {path.stem}.mtl"], [], {}
    n_v = n_vt = 0
    for name, kd, (corners, uvs) in triangles:
        if name not in seen:
            seen[name] = kd
            mtl.append(f"newmtl {name}\nKd {kd[0]:.6f} {kd[1]:.6f} {kd[2]:.6f}")
        lines.append(f"usemtl {name}")
        lines += ["v %.9f %.9f %.9f" % tuple(p) for p in corners]
        if uvs is not None:
            lines += ["vt %.9f %.9f" % tuple(uv) for uv in uvs]
            lines.append("f " + " ".join(f"{n_v + k + 1}/{n_vt + k + 1}" for k in range(3)))
            n_vt += 3
        else:
            lines.append("f " + " ".join(str(n_v + k + 1) for k in range(3)))
        n_v += 3
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".mtl").write_text("\n".join(mtl) + "\n")
    return str(path)


def canonical_soup(scene) -> np.ndarray:
    """(T, 9) triangles in the file frame, each rotated to start at its smallest corner (the
    winding kept), rows sorted: comparable whatever order and vertex sharing a reader uses."""
    tris, _, _ = scene.triangle_soup()
    tris = np.asarray(tris, np.float64) + scene.origin_m
    out = []
    for tri in np.round(tris, 5):
        k = min(range(3), key=lambda i: tuple(tri[i]))
        out.append(np.roll(tri, -k, axis=0).ravel())
    out = np.array(out).reshape(-1, 9)
    return out[np.lexsort(out.T[::-1])]


def corner_attributes(scene) -> dict:
    """{rounded corner positions of a triangle (file frame): (normals (3, 3), uvs (3, 2) or
    None, material name)} over every primitive."""
    out = {}
    for _, prim in scene.primitives():
        pos = prim.positions.astype(np.float64) + scene.origin_m
        for tri in prim.indices:
            key = tuple(np.round(pos[tri], 4).ravel())
            out[key] = (prim.normals[tri], None if prim.uvs is None else prim.uvs[tri],
                        scene.materials[prim.material].name)
    return out


def render_depth(ctx, scene, eye, target) -> np.ndarray:
    renderer = Renderer(ctx, RenderOptions())
    try:
        renderer.set_scene(scene)
        renderer.render(Camera.look_at(eye, target, fov_y_deg=60.0), (W, H))
        return renderer.read_aov("depth")
    finally:
        renderer.release()


def assert_same_depth(actual, expected, name: str, tol_m: float = 1e-4) -> None:
    """Same sky pixels, and depth within ``tol_m`` elsewhere (diff PNGs on failure)."""
    sky_a, sky_e = np.isinf(actual), np.isinf(expected)
    import imgcheck

    imgcheck.assert_close(sky_a.astype(np.uint8), sky_e.astype(np.uint8), 0, name + "_sky")
    imgcheck.assert_close(np.where(sky_a, 0.0, actual), np.where(sky_e, 0.0, expected), tol_m,
                          name)
