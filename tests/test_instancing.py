"""Instanced drawing of glTF meshes used by many nodes and of EXT_mesh_gpu_instancing.

The reference is the same scene drawn expanded (its ``instance_groups`` emptied: every copy
uploaded and drawn by itself, as before instancing).  Boxes sit at half-metre positions with
axis-aligned faces and exact 90-degree turns, so the instance matrices move every vertex exactly
in float32: beauty, depth and id AOVs must be bit-identical.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import imgcheck
from test_loaders_gltf import FLOAT, GltfBuilder
from archwalk.camera import Camera
from archwalk.loaders import cache, load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render.moving_parts import MovingParts
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Primitive, SceneObject
from archwalk.walk.raycast import RayCaster

W, H = 160, 120
NO_CACHE = LoadOptions(use_cache=False)
COPIES = 6
# turn 90 degrees about +Y (x -> -z, z -> x), as a column-major glTF matrix
TURN_Y = [0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1]


def box_primitive(b: GltfBuilder, size=(1.0, 2.0, 0.5)) -> dict:
    """A box from the origin to ``size`` (m): 24 vertices, face normals, CCW from outside."""
    positions, normals, indices = [], [], []
    for axis in range(3):
        for side in (0.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            quad = []
            for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = [0.0, 0.0, 0.0]
                p[axis], p[u], p[v] = side * size[axis], du * size[u], dv * size[v]
                quad.append(p)
            n = [0.0, 0.0, 0.0]
            n[axis] = 1.0 if side else -1.0
            q = np.array(quad)
            tri = [0, 1, 2, 0, 2, 3]
            if np.dot(np.cross(q[1] - q[0], q[2] - q[0]), n) < 0:
                tri = [0, 2, 1, 0, 3, 2]
            indices += [len(positions) + t for t in tri]
            positions += quad
            normals += [n] * 4
    return b.primitive(positions, indices, normals=normals)


def ground(b: GltfBuilder) -> None:
    quad = [[-20, 0, -20], [20, 0, -20], [20, 0, 20], [-20, 0, 20]]
    b.node(name="ground", mesh=b.mesh([b.primitive(quad, [0, 2, 1, 0, 3, 2],
                                                   normals=[[0, 1, 0]] * 4)]))


def nodes_file(tmp_path) -> str:
    """One box mesh placed by COPIES nodes (one of them turned), plus a ground."""
    b = GltfBuilder()
    ground(b)
    box = b.mesh([box_primitive(b)], name="box")
    for k in range(COPIES - 1):
        b.node(name=f"box {k}", mesh=box, translation=[-5.0 + 2.5 * k, 0.0, -1.5 * (k % 2)])
    b.node(name="turned box", mesh=box, matrix=TURN_Y[:12] + [3.5, 0.0, 2.0, 1.0])
    return str(b.write_glb(tmp_path / "nodes.glb"))


def ext_file(tmp_path) -> str:
    """One node drawing the box COPIES times through EXT_mesh_gpu_instancing, plus a ground."""
    b = GltfBuilder()
    ground(b)
    b.json["extensionsUsed"] = ["EXT_mesh_gpu_instancing"]
    t = np.array([[-5.0 + 2.0 * k, 0.0, -1.0 - 0.5 * k] for k in range(COPIES)], np.float32)
    box = b.mesh([box_primitive(b)], name="box")
    b.node(name="boxes", mesh=box, translation=[0.5, 0.0, 0.0], extensions={
        "EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": b.accessor(t, FLOAT, "VEC3")}}})
    return str(b.write_glb(tmp_path / "ext.glb"))


def expanded(scene):
    """The same scene without instance groups: every copy drawn by itself."""
    return dataclasses.replace(scene, instance_groups=[])


def render(ctx, scene, camera=None, parts=None):
    """(beauty, depth, id, stats, GPU geometry bytes) of ``scene`` at W x H; ``parts``: soup
    rows made moving parts (posed where they are)."""
    r = Renderer(ctx, RenderOptions())
    r.set_scene(scene)
    try:
        if parts is not None:
            MovingParts(r.gpu_scene, parts).set_poses({})
        cam = camera or Camera.look_at([0.5, 5.0, 9.0], [0.0, 0.5, -0.5])
        stats = r.render(cam, (W, H), extra_outputs=("depth", "id"))
        return (r.read_aov("beauty"), r.read_aov("depth"), r.read_aov("id"), stats,
                r.gpu_scene.buffer_bytes)
    finally:
        r.release()


def assert_same_images(a, b, name: str) -> None:
    imgcheck.assert_close(a[0], b[0], 0, f"{name}_beauty")
    finite = np.isfinite(b[1])            # sky: infinite depth in both
    assert np.array_equal(np.isfinite(a[1]), finite), f"{name}: sky pixels differ"
    imgcheck.assert_close(a[1][finite], b[1][finite], 0, f"{name}_depth")
    imgcheck.assert_close(a[2], b[2], 0, f"{name}_id")


@pytest.fixture(scope="module", params=["nodes", "ext"])
def scene(request, tmp_path_factory):
    make = nodes_file if request.param == "nodes" else ext_file
    return load_scene(make(tmp_path_factory.mktemp(request.param)), NO_CACHE)


def test_loader_groups_the_copies(scene):
    (group,) = scene.instance_groups
    assert group.count == COPIES
    np.testing.assert_array_equal(group.transforms[0], np.eye(4))
    first = scene.objects[group.members[0][0]].primitives[group.members[0][1]]
    for (o, p), m in zip(group.members, group.transforms):
        prim = scene.objects[o].primitives[p]
        # each copy's own (expanded) positions are the source's moved by its matrix
        np.testing.assert_allclose(first.positions @ m[:3, :3].T + m[:3, 3], prim.positions,
                                   atol=1e-6)


def test_instanced_renders_like_expanded(ctx, scene):
    inst, flat = render(ctx, scene), render(ctx, expanded(scene))
    assert np.count_nonzero(inst[2] > 1) > 500          # the boxes are in view
    assert len(np.unique(inst[2])) >= (3 if len(scene.objects) == 2 else COPIES)
    assert_same_images(inst, flat, f"instanced_{len(scene.objects)}")
    # G-buffer: ground + one instanced draw, against ground + one draw per copy
    assert inst[3].draw_calls == 2 and flat[3].draw_calls == COPIES + 1
    assert inst[3].triangles == flat[3].triangles
    ground_bytes = 4 * 16 + 6 * 4
    box_bytes = 24 * 16 + 36 * 4
    assert flat[4] == ground_bytes + COPIES * box_bytes
    # one box, plus two instance buffers of 68-byte rows
    assert inst[4] == ground_bytes + box_bytes + 2 * COPIES * 68


def test_frustum_culls_each_instance(ctx, scene):
    # looking along +x from the far left: only some boxes are in view
    cam = Camera.look_at([-7.0, 1.0, 4.0], [-4.0, 1.0, -1.0], fov_y_deg=40.0)
    inst, flat = render(ctx, scene, cam), render(ctx, expanded(scene), cam)
    assert_same_images(inst, flat, f"culled_{len(scene.objects)}")
    assert 0 < inst[3].triangles - 2 < COPIES * 12


def test_moving_part_expands_its_group(ctx, scene):
    tris, obj_ids, _ = scene.triangle_soup()
    (group,) = scene.instance_groups
    # the soup rows of member 2 (primitive order = soup order)
    start = 0
    for i, obj in enumerate(scene.objects):
        for j, prim in enumerate(obj.primitives):
            if (i, j) == tuple(group.members[2]):
                rows = np.arange(start, start + prim.triangle_count)
            start += prim.triangle_count
    inst = render(ctx, scene, parts=[rows])
    flat = render(ctx, expanded(scene), parts=[rows])
    assert_same_images(inst, flat, f"expanded_{len(scene.objects)}")
    assert inst[3].draw_calls == COPIES + 1


def test_collision_hits_every_copy(scene):
    tris, obj_ids, _ = scene.triangle_soup()
    caster = RayCaster(tris, obj_ids)
    (group,) = scene.instance_groups
    for o, p in group.members:
        prim = scene.objects[o].primitives[p]
        top = prim.positions.max(axis=0)
        centre = 0.5 * (prim.positions.min(axis=0) + top)
        hit = caster.cast([centre[0], top[1] + 1.0, centre[2]], [0.0, -1.0, 0.0])
        assert hit is not None and hit.object_index == o
        assert hit.distance_m == pytest.approx(1.0, abs=1e-5)


def test_cache_round_trips_instance_groups(scene):
    key = f"instancing-test-{len(scene.objects)}"
    cache.store(key, scene)
    back = cache.load(key)
    assert back is not None and len(back.instance_groups) == len(scene.instance_groups)
    for a, b in zip(back.instance_groups, scene.instance_groups):
        np.testing.assert_array_equal(a.members, b.members)
        np.testing.assert_array_equal(a.transforms, b.transforms)


def with_wall(scene):
    """``scene`` with a 40 x 10 m wall at file z = 5 facing +z (its own object, last)."""
    corners = np.array([[-20, 0, 5], [20, 0, 5], [20, 10, 5], [-20, 10, 5]], np.float64)
    wall = Primitive(positions=(corners - scene.origin_m).astype(np.float32),
                     normals=np.tile(np.float32([0, 0, 1]), (4, 1)), uvs=None,
                     indices=np.array([[0, 1, 2], [0, 2, 3]], np.uint32), material=0)
    return dataclasses.replace(scene, objects=scene.objects + [SceneObject("wall", [wall])])


def test_occlusion_culls_instances_by_object(ctx, scene, monkeypatch):
    from archwalk.render import occlusion

    monkeypatch.setattr(occlusion, "MIN_TRIANGLES", 0)    # the test scene is small
    cam = Camera.look_at([0.0, 1.5, 10.0], [0.0, 1.5, 0.0])     # the wall hides every box
    walled = with_wall(scene)
    results = []
    for s in (walled, expanded(walled)):
        r = Renderer(ctx, RenderOptions())
        r.set_scene(s)
        try:
            r.render(cam, (W, H))                       # phase 1 draws all: nothing known yet
            stats = r.render(cam, (W, H), extra_outputs=("depth", "id"))
            results.append((r.read_aov("beauty"), r.read_aov("depth"), r.read_aov("id"), stats))
        finally:
            r.release()
    (inst, flat) = results
    assert_same_images(inst, flat, f"occluded_{len(scene.objects)}")
    # ground and wall drawn (4 triangles), every box's object found hidden, in both
    assert inst[3].triangles == flat[3].triangles == 4
    assert inst[3].objects_occluded == flat[3].objects_occluded >= 1


def test_near_shadow_map_draws_the_instances_in_its_window(ctx, tmp_path):
    # copies 60 m apart over 300 m: the sun's near map covers the one beside the visitor
    b = GltfBuilder()
    ground(b)
    b.json["nodes"][0]["scale"] = [10.0, 1.0, 10.0]
    box = b.mesh([box_primitive(b)], name="box")
    for k in range(COPIES):
        b.node(name=f"box {k}", mesh=box, translation=[-150.0 + 60.0 * k, 0.0, -2.0])
    scene = load_scene(str(b.write_glb(tmp_path / "spread.glb")), NO_CACHE)
    cam = Camera.look_at([31.0, 1.5, 3.0], [30.5, 0.5, -2.0])
    shots = []
    for s in (scene, expanded(scene)):
        r = Renderer(ctx, RenderOptions())
        r.set_scene(s)
        try:
            stats = r.render(cam, (W, H), extra_outputs=("depth", "id"))
            assert r.shadow_pass.near.fit is not None        # two maps: whole and near
            shots.append((r.read_aov("beauty"), r.read_aov("depth"), r.read_aov("id"), stats))
        finally:
            r.release()
    inst, flat = shots
    assert_same_images(inst, flat, "near_shadow")
    # whole map: ground + all 6 boxes; near map: ground + the boxes reaching its window only
    assert inst[3].shadow_triangles == flat[3].shadow_triangles < 2 * (2 + COPIES * 12)
