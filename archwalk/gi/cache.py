"""Baked bounce light on disk, next to the normalised scenes (`archwalk.loaders.cache`).

Where: ``<scene cache folder>/gi`` (``ARCHWALK_CACHE_DIR`` moves both).  Key: blake2b over
``GI_CACHE_VERSION``, the visibility field's ``visfield.FIELD_VERSION``, the package version,
the bake code's fingerprint (size and mtime of ``archwalk/gi/*.py``), the model (a digest of
the scattering triangles and their albedo, so a changed material or a moved wall re-bakes while
an unchanged reopen of the same file hits), the sun and sky (`SunSky.key`: direction and
colours, rounded to 1e-6), the bake settings and the bounds.  One ``<key>.npz`` per bake,
written to a temp file and moved into place; an entry that cannot be read is deleted and baked
again.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

import archwalk
from archwalk.loaders import cache as scene_cache

from . import visfield
from .bake import BakeResult, BakeSettings, bake
from .probes import ProbeGrid

GI_CACHE_VERSION = 3   # 2: grids keep the ambient they hand over to outside their box;
#                        3: and the renderer's visibility field (vis_cells, vis_bricks)
_FIELDS = ("origin_m", "counts", "positions", "active", "sh", "moments", "ambient_sky",
           "ambient_ground")
_OPTIONAL = ("vis_cells", "vis_bricks")   # None in a grid is left out of the file


def cache_dir() -> Path:
    return scene_cache.cache_dir() / "gi"


def _code_fingerprint() -> list:
    here = Path(__file__).resolve().parent
    return [[p.name, p.stat().st_size, p.stat().st_mtime_ns] for p in sorted(here.glob("*.py"))]


def bake_key(light_scene, light, settings: BakeSettings, bounds=None) -> str:
    h = hashlib.blake2b(digest_size=20)
    h.update(json.dumps([GI_CACHE_VERSION, visfield.FIELD_VERSION, archwalk.__version__,
                         _code_fingerprint(),
                         light.key(), settings.key(),
                         None if bounds is None else np.asarray(bounds, float).tolist()]).encode())
    h.update(np.ascontiguousarray(light_scene.triangles).tobytes())
    h.update(np.ascontiguousarray(light_scene.albedo).tobytes())
    return h.hexdigest()


def write_grid(path, grid: ProbeGrid) -> None:
    """Write ``grid`` to ``path`` (.npz) through a temp file moved into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as f:
        np.savez(f, spacing_m=grid.spacing_m, normal_bias_m=grid.normal_bias_m,
                 **{name: getattr(grid, name) for name in _FIELDS},
                 **{name: getattr(grid, name) for name in _OPTIONAL
                    if getattr(grid, name) is not None})
    os.replace(tmp, path)


def read_grid(path) -> ProbeGrid | None:
    """The grid in ``path``; None when it is missing or unreadable (an unreadable file is
    deleted)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            return ProbeGrid(spacing_m=float(data["spacing_m"]),
                             normal_bias_m=float(data["normal_bias_m"]),
                             **{name: data[name] for name in _FIELDS},
                             **{name: data[name] for name in _OPTIONAL if name in data})
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError):
        path.unlink(missing_ok=True)
        return None


def bake_or_load(light_scene, light, settings: BakeSettings = BakeSettings(), bounds=None,
                 progress=None) -> tuple[ProbeGrid, BakeResult | None]:
    """(the probe grid, the `BakeResult` if it was baked now / None if it came from the cache)."""
    path = cache_dir() / f"{bake_key(light_scene, light, settings, bounds)}.npz"
    grid = read_grid(path)
    if grid is not None:
        return grid, None
    result = bake(light_scene, light, settings, bounds, progress)
    write_grid(path, result.grid)
    return result.grid, result


def baked_grid(light_scene, light, settings: BakeSettings = BakeSettings(), bounds=None,
               progress=None) -> tuple[ProbeGrid, bool]:
    """(the probe grid, True if it was baked now / False if it came from the cache)."""
    grid, result = bake_or_load(light_scene, light, settings, bounds, progress)
    return grid, result is not None
