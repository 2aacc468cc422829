"""Door leaves: which triangles of a scene are doors that swing, and about which hinge.

Pure CPU (numpy), scene frame, metres, +Y up.

Which triangles are candidates
------------------------------
An object is a door candidate when it is an IFC door (its name starts with ``"IfcDoor "``, as
`archwalk.loaders.ifc` names objects) or when a *whole word* of its name is in the word list
(`WalkOptions.door_words`, comma-separated, matched case-insensitively); a primitive is one when
a whole word of its material's name is.  Words are the runs of letters of a name, camelCase split
(``"IfcDoor"`` -> ``ifc``, ``door``; ``"Door_01"``, ``"door.001"`` -> ``door``); so
``"Doorbell panel"`` and ``"Outdoor lamp"`` are not doors, ``"Front door"`` and ``"Tür EG"`` are.

Which of them is a leaf
-----------------------
Candidate triangles are split into connected pieces (vertices welded at 0.1 mm).  A piece is a
leaf when it is a solid thin upright slab: its area-weighted horizontal face normals have one
dominant direction (the *thin axis* ``t``: at least 60 % of its area faces +-t), it is at most
`MAX_THICKNESS_M` thick and ``WIDTH_RANGE_M`` x ``HEIGHT_RANGE_M`` in size, and its faces facing
+-t cover at least 70 % of two width x height rectangles (a lining or frame, a U of thin bars, does
not).  That is how an IfcDoor that carries its lining keeps the lining static and only the panel
swings.  Small pieces (under `ATTACHMENT_MAX_M` across) inside a leaf's box grown by
`ATTACHMENT_REACH_M` are its handles and move with it; every other piece stays static.

The hinge
---------
The hinge is a vertical edge of the leaf's box, at one end of the width axis ``w = up x t``.  The
side is chosen by, in this order:

1. **a handle**: attached pieces whose centre is off the leaf's middle by more than 10 % of its
   width mark the free edge; the hinge is the other end ("handle");
2. **the frame gap**: short rays (`GAP_REACH_M`) from the middle of each end, at a quarter, half
   and three quarters of the height, outwards along -+w against the static geometry; the end with
   the smaller median gap to the frame is the hinge ("frame gap"), when the gaps differ by at least
   `GAP_TIE_M`;
3. otherwise the end at -w ("default"), with ``t`` signed so that its largest component is
   positive (deterministic, not meaningful).

A leaf swings to either side, whichever is away from the visitor (`archwalk.walk.door_motion`);
for a swing towards side ``s`` (+1 along +t, -1 along -t) the axis is the hinge edge on that face
of the leaf, so the opened leaf lies beside the frame instead of cutting through it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

DEFAULT_DOOR_WORDS = ("door, doors, tür, türe, türen, porte, portes, puerta, puertas, porta, "
                      "portas, deur, deuren, dør, dörr, ovi, drzwi, dveře, dvere, ajtó, kapı, "
                      "дверь, двери")
IFC_DOOR_PREFIX = "IfcDoor "
MAX_THICKNESS_M = 0.15
WIDTH_RANGE_M = (0.3, 2.5)
HEIGHT_RANGE_M = (1.0, 4.0)
SLAB_AREA_SHARE = 0.6       # share of the area facing +-t
SLAB_FILL = 0.7             # faces facing +-t / (2 width height)
ATTACHMENT_MAX_M = 0.4
ATTACHMENT_REACH_M = 0.15
HANDLE_OFFSET_SHARE = 0.1
GAP_REACH_M = 0.3
GAP_TIE_M = 0.002
WELD_M = 1e-4
UP = np.array([0.0, 1.0, 0.0])


@dataclass
class DoorLeaf:
    """One swinging leaf, scene frame, metres.

    name / object_index: the object it belongs to.  rows: the rows of ``Scene.triangle_soup()``
    that move with it (leaf and handles).  triangles: those triangles (R, 3, 3) float64, closed.
    thin_axis ``t`` and width_axis ``w`` (unit, horizontal, ``w = up x t``); centre: the middle
    of its box; thickness_m, width_m, height_m: the box's size; bottom_y_m: its lowest point.
    hinge_end: -1 (hinge at the -w end) or +1; hinge_rule: "handle", "frame gap" or "default".
    max_open_deg: {+1: .., -1: ..} how far it may swing towards +t / -t before it would hit
    static geometry (filled in by `archwalk.walk.door_motion.DoorSet`)."""

    name: str
    object_index: int
    rows: np.ndarray
    triangles: np.ndarray
    thin_axis: np.ndarray
    width_axis: np.ndarray
    centre: np.ndarray
    thickness_m: float
    width_m: float
    height_m: float
    bottom_y_m: float
    hinge_end: int
    hinge_rule: str
    max_open_deg: dict = field(default_factory=dict)

    def hinge_point(self, side: int) -> np.ndarray:
        """(3,) the hinge axis for a swing towards ``side`` (+1: +t, -1: -t), at the leaf's
        bottom: the hinge end's edge on that face."""
        p = (self.centre + self.hinge_end * 0.5 * self.width_m * self.width_axis
             + side * 0.5 * self.thickness_m * self.thin_axis)
        return np.array([p[0], self.bottom_y_m, p[2]])

    def free_edge_point(self) -> np.ndarray:
        """(3,) middle of the free edge (the end opposite the hinge) on the leaf's mid-plane,
        at its bottom, closed."""
        p = self.centre - self.hinge_end * 0.5 * self.width_m * self.width_axis
        return np.array([p[0], self.bottom_y_m, p[2]])


def parse_words(text: str) -> frozenset[str]:
    """The comma-separated word list of `WalkOptions.door_words`, case-folded."""
    return frozenset(w.strip().casefold() for w in str(text).split(",") if w.strip())


def name_words(name: str) -> list[str]:
    """The words of a name: runs of letters, camelCase split, case-folded."""
    out = []
    for run in re.findall(r"[^\W\d_]+", name):
        start = 0
        for i in range(1, len(run)):
            if run[i - 1].islower() and run[i].isupper():
                out.append(run[start:i])
                start = i
        out.append(run[start:])
    return [w.casefold() for w in out]


def is_door_name(name: str, words: frozenset[str]) -> bool:
    """Whether an object or material name names a door (see the module's rule)."""
    return name.startswith(IFC_DOOR_PREFIX) or any(w in words for w in name_words(name))


def find_leaves(scene, door_words: str = DEFAULT_DOOR_WORDS, soup=None) -> list[DoorLeaf]:
    """The door leaves of ``scene`` (an `archwalk.scene.Scene`), in object order, their hinge
    chosen by rules 1 and 3 of the module; `settle_hinges` applies rule 2.  ``soup``: the
    scene's ``triangle_soup()`` if the caller has it (it is made only when some name matches)."""
    words = parse_words(door_words)
    door_mats = {i for i, m in enumerate(scene.materials) if is_door_name(m.name, words)}
    named = [is_door_name(obj.name, words) for obj in scene.objects]
    wanted = door_candidates(scene, door_words)
    if not wanted:
        return []
    mat_is_door = np.zeros(max(len(scene.materials), 1), bool)
    mat_is_door[sorted(door_mats)] = True
    # The soup lists objects in order, so an object's rows are one run, from its first row.
    first_row = np.concatenate([[0], np.cumsum([sum(p.triangle_count for p in obj.primitives)
                                                for obj in scene.objects])]).astype(np.int64)
    leaves = []
    for index in wanted:
        if soup is None:
            # only this object's rows of the soup: never the whole scene's float64 soup (72
            # bytes a triangle) for a few doors
            tris, mat_ids = _object_soup(scene.objects[index])
            row0 = int(first_row[index])
        else:
            tris, mat_ids, row0 = soup[0], soup[2], 0
        lo, hi = int(first_row[index]) - row0, int(first_row[index + 1]) - row0
        rows = np.arange(lo, hi)
        if not named[index]:
            rows = rows[mat_is_door[np.clip(mat_ids[rows], 0, len(mat_is_door) - 1)]]
        if rows.size:
            found = _object_leaves(scene.objects[index].name, index, tris, rows)
            leaves.extend(replace(leaf, rows=leaf.rows + row0) for leaf in found)
    return leaves


def door_candidates(scene, door_words: str = DEFAULT_DOOR_WORDS) -> list[int]:
    """The objects `find_leaves` looks at for ``door_words``, in order: those named as doors
    and those with a primitive of a door-named material.  Every leaf is part of one of them."""
    words = parse_words(door_words)
    door_mats = {i for i, m in enumerate(scene.materials) if is_door_name(m.name, words)}
    return [i for i, obj in enumerate(scene.objects)
            if is_door_name(obj.name, words) or any(p.material in door_mats
                                                    for p in obj.primitives)]


def _object_soup(obj) -> tuple[np.ndarray, np.ndarray]:
    """The rows of ``Scene.triangle_soup()`` of one object: (vertices float64 (T, 3, 3) scene
    frame, metres; material index (T,) int32)."""
    prims = [p for p in obj.primitives if p.triangle_count]
    if not prims:
        return np.zeros((0, 3, 3)), np.zeros(0, np.int32)
    tris = np.concatenate([p.positions[p.indices].astype(np.float64) for p in prims])
    mats = np.concatenate([np.full(p.triangle_count, p.material, np.int32) for p in prims])
    return tris, mats


def settle_hinges(leaves: list[DoorLeaf], static_caster) -> None:
    """Rule 2 of the module (the end nearer the frame is the hinge) for the leaves no handle
    decided; ``static_caster``: a ray caster over everything that does not move."""
    for leaf in leaves:
        if leaf.hinge_rule == "default":
            _hinge_by_gap(leaf, static_caster)


def leaf_rows(leaves) -> np.ndarray:
    """Every soup row that belongs to a leaf (sorted)."""
    if not leaves:
        return np.zeros(0, np.int64)
    return np.unique(np.concatenate([leaf.rows for leaf in leaves]))


def _pieces(tris: np.ndarray) -> np.ndarray:
    """Connected-piece label per triangle (vertices welded at `WELD_M`)."""
    keys = np.round(tris.reshape(-1, 3) / WELD_M).astype(np.int64)
    _, vertex = np.unique(keys, axis=0, return_inverse=True)
    vertex = vertex.reshape(-1, 3)
    n = int(vertex.max()) + 1
    a = np.concatenate([vertex[:, 0], vertex[:, 1]])
    b = np.concatenate([vertex[:, 1], vertex[:, 2]])
    return components(n, a, b)[vertex[:, 0]]


def components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) label per node of the undirected graph with edges (a[i], b[i]): the smallest node
    index of its connected component.  Each round hooks every edge's larger root under the
    smaller one, then jumps every node to its root, until nothing changes (a few rounds for
    meshes: the rounds grow with the log of a component's diameter)."""
    labels = np.arange(n)
    while True:
        la, lb = labels[a], labels[b]
        hooked = labels.copy()
        np.minimum.at(hooked, np.maximum(la, lb), np.minimum(la, lb))
        while True:
            jumped = hooked[hooked]
            if np.array_equal(jumped, hooked):
                break
            hooked = jumped
        if np.array_equal(hooked, labels):
            return labels
        labels = hooked


def _slab(tris: np.ndarray):
    """(t, w, centre, (thickness, width, height), bottom) of a thin upright slab, else None."""
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    cross = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    total = float(area.sum())
    if total <= 0.0:
        return None
    n = cross / np.maximum(2.0 * area[:, None], 1e-30)
    h = n[:, [0, 2]]
    tensor = (h * area[:, None]).T @ h
    vals, vecs = np.linalg.eigh(tensor)
    t2 = vecs[:, 1]
    t = np.array([t2[0], 0.0, t2[1]])
    t /= np.linalg.norm(t)
    if t[int(np.argmax(np.abs(t)))] < 0:
        t = -t
    facing = np.abs(n @ t) > 0.9
    if float(area[facing].sum()) < SLAB_AREA_SHARE * total:
        return None
    w = np.cross(UP, t)
    pts = tris.reshape(-1, 3)
    along_t, along_w, ys = pts @ t, pts @ w, pts[:, 1]
    size = (float(np.ptp(along_t)), float(np.ptp(along_w)), float(np.ptp(ys)))
    thickness, width, height = size
    if not (thickness <= MAX_THICKNESS_M and thickness <= 0.25 * width
            and WIDTH_RANGE_M[0] <= width <= WIDTH_RANGE_M[1]
            and HEIGHT_RANGE_M[0] <= height <= HEIGHT_RANGE_M[1]):
        return None
    if float((area * np.abs(n @ t))[facing].sum()) < SLAB_FILL * 2.0 * width * height:
        return None
    mid_t = 0.5 * (along_t.min() + along_t.max())
    mid_w = 0.5 * (along_w.min() + along_w.max())
    mid_y = 0.5 * (ys.min() + ys.max())
    centre = mid_t * t + mid_w * w + mid_y * UP
    return t, w, centre, size, float(ys.min())


def _object_leaves(name: str, index: int, tris: np.ndarray, rows: np.ndarray) -> list[DoorLeaf]:
    labels = _pieces(tris[rows])
    slabs, small = [], []
    for label in np.unique(labels):
        piece = rows[labels == label]
        found = _slab(tris[piece])
        if found is not None:
            slabs.append((piece, found))
        elif np.ptp(tris[piece].reshape(-1, 3), axis=0).max() < ATTACHMENT_MAX_M:
            small.append(piece)
    leaves = []
    for piece, (t, w, centre, (thick, width, height), bottom) in slabs:
        half = np.array([thick, width, height]) * 0.5 + ATTACHMENT_REACH_M
        axes = np.stack([t, w, UP])
        attached = [p for p in small
                    if np.all(np.abs((tris[p].reshape(-1, 3) - centre) @ axes.T) <= half)]
        hinge_end, rule = -1, "default"
        if attached:
            pts = tris[np.concatenate(attached)].reshape(-1, 3)
            offset = float(((pts - centre) @ w).mean())
            if abs(offset) > HANDLE_OFFSET_SHARE * width:
                hinge_end, rule = (-1 if offset > 0 else 1), "handle"
        moving = np.sort(np.concatenate([piece] + attached))
        leaves.append(DoorLeaf(name=name, object_index=index, rows=moving,
                               triangles=tris[moving].copy(), thin_axis=t, width_axis=w,
                               centre=centre, thickness_m=thick, width_m=width, height_m=height,
                               bottom_y_m=bottom, hinge_end=hinge_end, hinge_rule=rule))
    return leaves


def _hinge_by_gap(leaf: DoorLeaf, caster) -> None:
    gaps = {}
    for end in (-1, 1):
        edge = leaf.centre + end * 0.5 * leaf.width_m * leaf.width_axis
        heights = leaf.bottom_y_m + leaf.height_m * np.array([0.25, 0.5, 0.75])
        origins = np.repeat(edge[None, :], 3, axis=0)
        origins[:, 1] = heights
        dirs = np.repeat((end * leaf.width_axis)[None, :], 3, axis=0)
        dist, _, _ = caster.cast_batch(np.ascontiguousarray(origins), np.ascontiguousarray(dirs),
                                       GAP_REACH_M)
        gaps[end] = float(np.median(dist))
    if math.isfinite(min(gaps.values())) and abs(gaps[-1] - gaps[1]) >= GAP_TIE_M:
        leaf.hinge_end = -1 if gaps[-1] < gaps[1] else 1
        leaf.hinge_rule = "frame gap"
