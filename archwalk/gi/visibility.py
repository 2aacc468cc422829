"""The bake's lookup at its rays' hits, with real visibility rays where the moments cannot tell.

`probes.cage` weighs a probe by DDGI's Chebyshev test on its distance moments: a probe whose
filtered distances towards the lookup point are all shorter than the point is behind a wall,
one whose distances are all longer sees it.  Between the two the moments guess, and they guess
wrong where a texel mixes near and far surfaces: a probe just outside a wall, beside a corner or
above an eave sees the wall a few centimetres away and open sky at grazing angles, so its
variance is large and a room point behind the wall passes.  And where every probe fails (a
lookup point inside a solid, where a ceiling slab runs into an exterior wall), the 1e-6 floor of
each weight and the normalisation hand the point the average of the probes around it, outdoor
light included.  In a sealed room that light, spread by the bounces, is all the room gets,
where the answer is exactly 0 (tests/test_gi_sealed.py).

`traced_cage` therefore sorts each tap of each hit (its 8 cage probes) by the moments, with
the one-sided Chebyshev (Cantelli) bound on the share of the texel's distances that lie on the
other side of the point:

* surely seen: the point is nearer than the mean distance and at most ``UNSURE_SHARE`` of the
  distances can be shorter: the moment weight, as `probes.sample` gives it;
* surely hidden: the point is farther than the mean and at most ``UNSURE_SHARE`` of them can
  be longer: weight 0 (not `sample`'s floored, crushed weight, which the normalisation can
  raise to a full probe's when every tap is hidden);
* unsure, the rest: a shadow ray from the lookup point to the probe
  (`RayCaster.occluded_batch`) decides when the tap's weight (facing x trilinear, before
  normalisation) is at least ``MIN_TRACED_WEIGHT``: free, that weight (the ray has answered
  what the Chebyshev factor estimates); blocked, 0.  A lighter unsure tap is left out (0)
  where the point has weight from other taps: it changes the point's light little, and three
  unsure taps in four are that light; where the point has none, it is traced too.

A hit whose taps are all 0 gets 0 irradiance: it sees no probe (a crevice, or a sealed space).
This is the gather that fills the probes, so what it stops is light carried into a sealed room
by the probes inside it; the renderer's per-pixel lookup (`sample`, no rays on the GPU) reads
the visibility field the bake traces for it instead (archwalk/gi/visfield.py).
"""

from __future__ import annotations

import numba
import numpy as np

from ._sampling import SURFACE_OFFSET_M
from .probes import ProbeGrid, _inside_weight, _unit_rows, cell_base, corner_probe, \
    moment_weight, tap_terms

# The Cantelli bound under which the moments' answer is taken as it is, and the lightest
# unsure tap that gets a ray.  On the sample house (medium) 0.5 and 0.1 add one visibility ray
# for every seven probe and shadow rays; every unsure tap traced (floor 0) cost 2.7x as many
# for no less leak; a share of 0.85 (floor 0) left 4.5x the light in a sealed room of another
# model (the webgl-building-test house), a floor of 0.35 made the sample house's error 17 %
# larger.
UNSURE_SHARE = 0.5
MIN_TRACED_WEIGHT = 0.1

_SEEN, _HIDDEN, _UNSURE, _LIGHT = 0, 1, 2, 3   # _LIGHT: unsure and lighter than the floor


@numba.njit(cache=True, inline="always")
def _tap_kind(dist, mean, mean2, share):
    """_SEEN, _HIDDEN or _UNSURE for a point ``dist`` from a probe whose moments towards it
    are (mean, mean2): the module's rule."""
    var = abs(mean2 - mean * mean)
    gap = dist - mean
    bound = var / (var + gap * gap) if var + gap * gap > 0.0 else 1.0
    if bound > share:
        return _UNSURE
    return _HIDDEN if gap > 0.0 else _SEEN


@numba.njit(cache=True, parallel=True)
def _sort_taps_kernel(points, normals, origin, spacing, counts, positions, active, moments,
                      bias, share, min_weight, out_index, out_weight, out_kind, out_inside,
                      out_lookup):
    """Per point: the cage probes, the weight of each tap (moment weight x trilinear for a
    surely seen one, facing x trilinear for an unsure one, 0 for a hidden or switched-off one;
    not normalised; an unsure one lighter than ``min_weight`` is of kind _LIGHT), its kind,
    the inside share and the lookup point."""
    for i in numba.prange(points.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        px, py, pz = points[i, 0] + nx * bias, points[i, 1] + ny * bias, points[i, 2] + nz * bias
        out_lookup[i, 0], out_lookup[i, 1], out_lookup[i, 2] = px, py, pz
        g = ((px - origin[0]) / spacing, (py - origin[1]) / spacing, (pz - origin[2]) / spacing)
        inside = _inside_weight(g, counts)
        out_inside[i] = inside
        base = np.empty(3, np.int64)
        alpha = np.empty(3)
        cell_base(g, counts, base, alpha)
        for corner in range(8):
            p, tri = corner_probe(base, alpha, counts, corner)
            out_index[i, corner] = p if inside > 0.0 else 0
            out_weight[i, corner] = 0.0
            out_kind[i, corner] = _HIDDEN
            if inside == 0.0 or not active[p]:
                continue
            w, dist, mean, mean2 = tap_terms(positions, moments, p, px, py, pz, nx, ny, nz)
            kind = _tap_kind(dist, mean, mean2, share)
            out_kind[i, corner] = kind
            if kind == _SEEN:
                out_weight[i, corner] = moment_weight(w, dist, mean, mean2) * tri
            elif kind == _UNSURE:
                out_weight[i, corner] = w * tri
                if w * tri < min_weight:
                    out_kind[i, corner] = _LIGHT


def traced_cage(grid: ProbeGrid, caster, points, normals):
    """(probe index (N, 8) int64, normalised weight (N, 8), inside share (N,)) like
    `probes.cage`, with the module's visibility rays for the unsure taps (points, unit normals
    (N, 3), scene frame, metres; ``caster``: the scene's `RayCaster`).  Also returns the number
    of visibility rays traced."""
    pts, nrm = _unit_rows(points, normals)
    n = pts.shape[0]
    index = np.empty((n, 8), np.int64)
    weight = np.empty((n, 8))
    kind = np.empty((n, 8), np.int8)
    inside = np.empty(n)
    lookup = np.empty((n, 3))
    if n == 0:
        return index, weight, inside, 0
    _sort_taps_kernel(pts, nrm, np.asarray(grid.origin_m, np.float64), float(grid.spacing_m),
                      np.asarray(grid.counts, np.int64), np.asarray(grid.positions, np.float64),
                      np.asarray(grid.active, np.bool_), np.asarray(grid.moments, np.float32),
                      float(grid.normal_bias_m), UNSURE_SHARE, MIN_TRACED_WEIGHT, index, weight,
                      kind, inside, lookup)
    positions = np.asarray(grid.positions, np.float64)
    row, corner = np.nonzero(kind == _UNSURE)
    traced = _trace_taps(caster, positions, index, weight, lookup, row, corner)
    # Light unsure taps are left out where the point has other weight; where it has none
    # (its heavier taps all hidden or blocked), they are traced too rather than leave a point
    # that may see probes dark.
    again = np.zeros(n, np.bool_)
    _settle_kernel(weight, kind, again)
    rows = np.flatnonzero(again)
    if rows.size:
        sub, corner = np.nonzero(kind[rows] == _LIGHT)
        traced += _trace_taps(caster, positions, index, weight, lookup, rows[sub], corner)
        total = weight[rows].sum(axis=1, keepdims=True)
        weight[rows] = np.where(total > 0.0, weight[rows] / np.where(total > 0.0, total, 1.0), 0.0)
    return index, weight, inside, traced


@numba.njit(cache=True, parallel=True)
def _settle_kernel(weight, kind, again):
    """Per point: drop its light taps (weight 0) and normalise its weights, or, where only
    light taps could weigh, keep them and flag the point ``again`` (normalised after their rays)."""
    for i in numba.prange(weight.shape[0]):
        heavy = 0.0
        light = False
        for c in range(8):
            if kind[i, c] == _LIGHT:
                light = True
            else:
                heavy += weight[i, c]
        if heavy == 0.0 and light:
            again[i] = True
            continue
        for c in range(8):
            if kind[i, c] == _LIGHT:
                weight[i, c] = 0.0
            weight[i, c] = weight[i, c] / heavy if heavy > 0.0 else 0.0


def _trace_taps(caster, positions, index, weight, lookup, row, corner) -> int:
    """Zero ``weight[row, corner]`` where the segment from point row's lookup point to that
    tap's probe is blocked; returns the number of rays traced."""
    if row.size:
        origins = np.ascontiguousarray(lookup[row])
        to_probe = positions[index[row, corner]] - origins
        dist = np.linalg.norm(to_probe, axis=1)
        dirs = np.ascontiguousarray(to_probe / np.maximum(dist, 1e-12)[:, None])
        blocked = caster.occluded_batch(origins, dirs, np.maximum(dist - SURFACE_OFFSET_M, 0.0))
        weight[row[blocked], corner[blocked]] = 0.0
    return int(row.size)
