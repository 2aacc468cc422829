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
from test_loaders_threejs import rot_y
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
    # 16 bytes a vertex, 2 an index (16-bit chunks, render.index_chunks)
    ground_bytes = 4 * 16 + 6 * 2
    box_bytes = 24 * 16 + 36 * 2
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


# -- three.js JSON 4 InstancedMesh ------------------------------------------------------------

def threejs_instanced_file(tmp_path) -> str:
    """A ground and one InstancedMesh of a 1 x 2 x 0.5 m box (three.js BoxGeometry, centred)
    placed 5 times: moved, turned 90 degrees, turned 30 degrees, and mirrored in x."""
    from test_loaders_threejs import column_major, geometry, material, mesh, scene, translation, \
        write

    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    placements = [translation(-5.0, 1.0, -1.0), translation(-2.5, 1.0, -1.5),
                  translation(0.0, 1.0, -1.0) @ rot_y(90), translation(2.5, 1.0, -1.0) @ rot_y(30),
                  translation(5.0, 1.0, -1.5) @ mirror]
    box = {"uuid": "box", "type": "BoxGeometry", "width": 1.0, "height": 2.0, "depth": 0.5}
    quad = [-20, 0, -20, 20, 0, -20, 20, 0, 20, -20, 0, 20]
    ground_geo = geometry("ground", quad, index=[0, 2, 1, 0, 3, 2], normals=[0, 1, 0] * 4)
    boxes = mesh("boxes", "box", "m", type="InstancedMesh", count=len(placements),
                 instanceMatrix={"type": "Float32Array", "itemSize": 16,
                                 "array": np.concatenate([column_major(m) for m in placements])
                                 .tolist()})
    doc = scene([mesh("ground", "ground", "m"), boxes], [ground_geo, box], [material("m")])
    return write(tmp_path, doc, "instanced.json")


def assert_nearly_same(a, b, name: str, max_share: float = 0.002) -> None:
    """At most ``max_share`` of the pixels more than 2 levels apart: the instance matrices turn
    by 30 degrees in float32 on the GPU, the expanded copy was turned in float64 on the CPU, so
    a pixel centre on an edge may fall on either side."""
    diff = np.abs(a.astype(np.int32) - b.astype(np.int32)).max(axis=-1)
    share = float(np.count_nonzero(diff > 2)) / diff.size
    if share > max_share:
        paths = imgcheck.write_failure_images(name, a, b)
        raise AssertionError(f"{name}: {share:.4f} of the pixels differ by more than 2 levels "
                             f"(allowed {max_share}); see {', '.join(map(str, paths))}")


def test_threejs_instanced_mesh_is_one_group_drawn_like_expanded(ctx, tmp_path):
    scene = load_scene(threejs_instanced_file(tmp_path), LoadOptions(use_cache=False, units="m"))
    (group,) = scene.instance_groups
    # the mirrored copy is left out of the group (drawn as it is); the other four are rigid
    assert group.count == 4
    np.testing.assert_array_equal(group.transforms[0], np.eye(4))
    boxes = scene.find_object("boxes")
    assert len(boxes.primitives) == 5
    np.testing.assert_allclose(group.transforms[2][:3, :3], rot_y(90)[:3, :3], atol=1e-6)
    first = boxes.primitives[group.members[0][1]]
    for (o, p), m in zip(group.members, group.transforms):
        np.testing.assert_allclose(first.positions @ m[:3, :3].T + m[:3, 3],
                                   scene.objects[o].primitives[p].positions, atol=1e-5)
    inst, flat = render(ctx, scene), render(ctx, expanded(scene))
    assert np.count_nonzero(inst[2] == boxes_id(scene)) > 500      # the boxes are in view
    assert_nearly_same(inst[0], flat[0], "threejs_instanced_beauty")
    # ground, one instanced draw, the mirrored copy; against ground and five copies
    assert inst[3].draw_calls == 3 and flat[3].draw_calls == 6
    assert inst[3].triangles == flat[3].triangles == 2 + 5 * 12


def test_threejs_meshes_sharing_a_geometry_are_one_group_drawn_like_expanded(ctx, tmp_path):
    from test_loaders_threejs import geometry, material, mesh, scene as doc_scene, translation, \
        write

    box = {"uuid": "box", "type": "BoxGeometry", "width": 1.0, "height": 2.0, "depth": 0.5}
    quad = [-20, 0, -20, 20, 0, -20, 20, 0, 20, -20, 0, 20]
    ground_geo = geometry("ground", quad, index=[0, 2, 1, 0, 3, 2], normals=[0, 1, 0] * 4)
    # three Meshes share the box and its material (moved, turned 90 and 30 degrees); a fourth
    # shares the box with another material, so it is not one of them
    placed = [("a", translation(-4.0, 1.0, -1.0), "m"),
              ("b", translation(-1.5, 1.0, -1.5) @ rot_y(90), "m"),
              ("c", translation(1.0, 1.0, -1.0) @ rot_y(30), "m"),
              ("d", translation(4.0, 1.0, -1.0), "red")]
    doc = doc_scene([mesh("ground", "ground", "m")]
                    + [mesh(name, "box", mat, matrix) for name, matrix, mat in placed],
                    [ground_geo, box], [material("m"), material("red", color=0xCC2222)])
    scene = load_scene(write(tmp_path, doc, "shared.json"), LoadOptions(use_cache=False, units="m"))
    (group,) = scene.instance_groups
    assert sorted(scene.objects[o].name for o, _ in group.members) == ["a", "b", "c"]
    np.testing.assert_allclose(group.transforms[1][:3, :3], rot_y(90)[:3, :3], atol=1e-6)
    first = scene.objects[group.members[0][0]].primitives[group.members[0][1]]
    for (o, p), m in zip(group.members, group.transforms):
        np.testing.assert_allclose(first.positions @ m[:3, :3].T + m[:3, 3],
                                   scene.objects[o].primitives[p].positions, atol=1e-5)
    inst, flat = render(ctx, scene), render(ctx, expanded(scene))
    assert np.count_nonzero(inst[2] > 1) > 500                       # the boxes are in view
    assert_nearly_same(inst[0], flat[0], "threejs_shared_geometry_beauty")
    # ground, one instanced draw, the red box; against ground and four boxes
    assert inst[3].draw_calls == 3 and flat[3].draw_calls == 5
    assert inst[3].triangles == flat[3].triangles == 2 + 4 * 12


def boxes_id(scene) -> int:
    return next(i for i, o in enumerate(scene.objects) if o.name == "boxes") + 1


# -- instanced glass ---------------------------------------------------------------------------

def glass_file(tmp_path) -> str:
    """A ground, a wall behind, and overlapping glass panes seen one behind the other: one
    blue pane mesh placed by three nodes (z = 0, -1, -3) and a red pane of its own at z = -2,
    so that back to front the copies are split by the red one: C, red, B, A."""
    b = GltfBuilder()
    ground(b)
    blue = b.material(name="blue glass", alphaMode="BLEND", doubleSided=True,
                      pbrMetallicRoughness={"baseColorFactor": [0.1, 0.3, 0.9, 0.4]})
    red = b.material(name="red glass", alphaMode="BLEND", doubleSided=True,
                     pbrMetallicRoughness={"baseColorFactor": [0.9, 0.1, 0.1, 0.5]})
    quad = [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0], [-1.0, 2.0, 0.0]]
    up = [[0.0, 0.0, 1.0]] * 4
    pane = b.mesh([b.primitive(quad, [0, 1, 2, 0, 2, 3], normals=up, material=blue)],
                  name="pane")
    for name, x, z in (("A", 0.0, 0.0), ("B", 0.5, -1.0), ("C", -0.5, -3.0)):
        b.node(name=name, mesh=pane, translation=[x, 0.0, z])
    b.node(name="red", mesh=b.mesh([b.primitive(quad, [0, 1, 2, 0, 2, 3], normals=up,
                                                material=red)]), translation=[0.0, 0.5, -2.0])
    wall = [[-20, 0, -8], [20, 0, -8], [20, 10, -8], [-20, 10, -8]]
    b.node(name="wall", mesh=b.mesh([b.primitive(wall, [0, 1, 2, 0, 2, 3],
                                                 normals=[[0, 0, 1]] * 4)]))
    return str(b.write_glb(tmp_path / "glass.glb"))


def instanced_glass_runs(monkeypatch, scene) -> list:
    """Record the object names of each run of instances the glass pass draws."""
    from archwalk.render.instancing import GpuInstanceGroup

    runs = []
    original = GpuInstanceGroup.set_order

    def spy(group, members):
        runs.append([scene.objects[group.items[k].object_index].name for k in members])
        return original(group, members)

    monkeypatch.setattr(GpuInstanceGroup, "set_order", spy)
    return runs


@pytest.mark.parametrize("eye, target, order, opaque_draws", [
    # from +z: back to front C, red, then B and A in one instanced draw; ground and wall
    ([0.3, 1.2, 6.0], [0.0, 1.0, -3.0], [["C"], ["B", "A"]], 2),
    # from between the wall and C, looking at +z: A, B in one draw, red, then C; the ground
    ([-0.2, 1.2, -6.0], [0.0, 1.0, 0.0], [["A", "B"], ["C"]], 1)])
def test_instanced_glass_blends_back_to_front_like_expanded(ctx, tmp_path, monkeypatch, eye,
                                                            target, order, opaque_draws):
    scene = load_scene(glass_file(tmp_path), NO_CACHE)
    (group,) = scene.instance_groups
    assert group.count == 3
    cam = Camera.look_at(eye, target)
    flat = render(ctx, expanded(scene), cam)
    runs = instanced_glass_runs(monkeypatch, scene)
    inst = render(ctx, scene, cam)
    assert runs == order
    assert_same_images(inst, flat, f"instanced_glass_{order[0][0]}")
    # the three copies uploaded once (4 quads of 4 x 16 + 6 x 2 = 76 bytes and 2 x 3 instance
    # rows) against 6
    assert (inst[4], flat[4]) == (4 * 76 + 2 * 3 * 68, 6 * 76)
    # glass: 3 draws against the 4 panes one by one
    assert flat[3].draw_calls == opaque_draws + 4
    assert inst[3].draw_calls == opaque_draws + 3
    assert inst[3].triangles == flat[3].triangles
