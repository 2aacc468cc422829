"""Compiling the collision kernels ahead of their first use, and telling whether that is needed.

Every numba kernel of the ray caster is compiled on its first call and kept in numba's disk
cache (``cache=True``): next to the sources in ``archwalk/walk/__pycache__`` when that folder is
writable, else in the user's cache folder (``~/.cache/numba`` on Linux, platformdirs'
``user_cache_dir("numba")``), or in ``NUMBA_CACHE_DIR`` when that is set.  A cold cache costs
a minute or more of compilation on a 2-core machine; a warm one about 0.5 s of loading.

`compile_kernels` makes every query the viewer, the spawn search and walking make on a
synthetic scene — the parallel BVH build, nearest hits of one ray, of up to 64 and of bigger
batches (also the coherent order of batches of 8192 and more), the capsule contacts — so that
afterwards a scene's collision loads from the cache.  Scenes' BVHs store float32 vertices (see
`archwalk.walk.bvh.BVH`), so only that storage is compiled, from float32 input (a scene's) and
float64 input (door leaves); the any-hit queries (`RayCaster.occluded_batch`, used by
`archwalk bench`) and float64 storage compile on their first use as before.  Its last step compiles the loader's normals and OBJ kernels
(`archwalk.loaders._normals_kernel`, `archwalk.loaders._obj_kernel`), which loading takes only
once they are cached (`archwalk.loaders.normals.use_compiled`, `archwalk.loaders.obj_fast.use_compiled`); `kernels_cached` counts them too.  ``python -m archwalk.walk.warmup`` runs it in a process of its own and
prints one progress line per step (``step K N what``, then ``done``): the viewer does that on a
first start so that compilation, which holds the interpreter lock for much of its time, never
freezes the window (`archwalk.app.loading.precompile`).  `kernels_cached` answers, without compiling
anything, whether every kernel already has a cache entry for this machine.
"""

from __future__ import annotations

import sys

import numpy as np

# Enough triangles for the parallel BVH build (archwalk.walk.bvh._PARALLEL_MIN) and enough
# rays for the coherent ray order of big batches (archwalk.walk.raycast._SORT_MIN).
_BIG_TRIANGLES = 70_000
_BIG_RAYS = 8192
_MODULES = ("archwalk.walk.bvh", "archwalk.walk._bvh_build", "archwalk.walk._bvh4",
            "archwalk.walk._batches", "archwalk.walk._contacts", "archwalk.walk._kernels")


def _triangles(count: int) -> np.ndarray:
    """(count, 3, 3) float32 small triangles scattered in a 20 m cube, scene frame, metres (as
    `archwalk.walk.raycast.scene_triangles` gives a scene's)."""
    rng = np.random.default_rng(7)
    centres = rng.uniform(-10.0, 10.0, (count, 1, 3))
    tris = centres + rng.uniform(-0.3, 0.3, (count, 3, 3))
    return tris.astype(np.float32)


def _scene(triangles: np.ndarray):
    """A one-primitive `archwalk.scene.Scene` whose triangles are ``triangles`` (T, 3, 3)
    float32 (unshared vertices)."""
    from archwalk.scene import Material, Primitive, Scene, SceneObject

    positions = triangles.reshape(-1, 3)
    indices = np.arange(len(positions), dtype=np.uint32).reshape(-1, 3)
    return Scene([SceneObject("warm-up", [Primitive(positions, np.zeros_like(positions), None,
                                                    indices, 0)])], [Material("warm-up")])


# Kernels `compile_kernels` leaves to their first use (see the module docstring).
NOT_PRECOMPILED = frozenset({"occluded_rays", "occluded_parallel"})


def _queries(caster) -> None:
    """Every query the viewer, the spawn search and walking make."""
    one_o = np.array([[0.0, 5.0, 0.0]])
    one_d = np.array([[0.0, -1.0, 0.0]])
    caster.cast_batch(one_o, one_d, 10.0)                       # 1-64 rays, one limit
    caster.cast_batch(one_o, one_d, np.array([10.0]))
    caster.cast_batch(np.repeat(one_o, 2, 0), np.repeat(one_d, 2, 0), np.array([3.0, 10.0]))
    many_o = np.repeat(one_o, 100, 0)
    many_d = np.repeat(one_d, 100, 0)
    caster.cast_batch(many_o, many_d, 10.0)                     # the parallel batch
    caster.cast(one_o[0], one_d[0])                             # one ray (picking)
    caster.capsule_contacts(np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.5)
    caster.sphere_contacts(np.zeros(3), 0.5)


STEPS = ("importing numba", "building a collision tree", "ray queries", "big ray batches",
         "loader kernels")


def compile_kernels(progress=None) -> None:
    """Compile (or load from numba's cache) the kernels the viewer needs; ``progress(k, n, what)``
    is called before each of the n steps (`STEPS`)."""
    def step(k: int) -> None:
        if progress is not None:
            progress(k, len(STEPS), STEPS[k])

    step(0)
    from archwalk.walk.raycast import RayCaster

    step(1)
    big = RayCaster(_triangles(_BIG_TRIANGLES))
    # A scene's caster is built from its indexed vertices (RayCaster.from_scene).
    RayCaster.from_scene(_scene(_triangles(_BIG_TRIANGLES)))
    # Door leaves' casters get float64 triangles (the float64 soup's rows).
    RayCaster(_triangles(256).astype(np.float64))
    step(2)
    _queries(big)
    step(3)
    rng = np.random.default_rng(3)
    o = rng.uniform(-10.0, 10.0, (_BIG_RAYS, 3))
    d = rng.normal(size=(_BIG_RAYS, 3))
    big.cast_batch(o, d, 30.0)
    step(4)
    # The loader's normals and OBJ kernels (archwalk.loaders.normals.use_compiled and
    # archwalk.loaders.obj_fast.use_compiled take them only once they are cached, for big
    # models): compiled here so that the next start has them.
    from archwalk.loaders._normals_kernel import compile_kernels as compile_normals
    from archwalk.loaders._obj_kernel import compile_kernels as compile_obj

    compile_normals()
    compile_obj()


def _dispatchers() -> list:
    """The numba kernels of the caster that are compiled on their own (not inlined) and that
    `compile_kernels` compiles."""
    import importlib

    from numba.core.registry import CPUDispatcher

    found = []
    for name in _MODULES:
        module = importlib.import_module(name)
        for value in vars(module).values():
            if (isinstance(value, CPUDispatcher) and value.py_func.__module__ == name
                    and value.targetoptions.get("inline", "never") == "never"
                    and value.py_func.__name__ not in NOT_PRECOMPILED):
                found.append(value)
    return found


def kernels_cached() -> bool:
    """True when every collision and loader kernel has an entry in numba's disk cache for this
    machine's CPU and its current source (so the first query loads instead of compiling);
    False when one has none, or when numba's cache cannot be inspected (then assume the
    worst)."""
    from archwalk.loaders import _normals_kernel, _obj_kernel
    from archwalk.loaders.numba_cache import disk_cached

    try:
        dispatchers = _dispatchers()
    except Exception:  # noqa: BLE001 - numba cannot be imported: nothing is cached
        return False
    return (disk_cached(dispatchers) and _normals_kernel.kernels_cached()
            and _obj_kernel.kernels_cached())


def main() -> int:
    def say(line: str) -> None:
        try:
            print(line, flush=True)
        except (BrokenPipeError, OSError):
            pass   # the viewer that asked has quit: finish anyway, for the next start

    compile_kernels(lambda k, n, what: say(f"step {k} {n} {what}"))
    say("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
