"""Opening a model while the window keeps running: read and prepare it on a worker thread, hand
the result to the main thread, which uploads it to the GPU (GL calls stay on the thread that owns
the context).

The worker does everything that is CPU work: the loader (with its progress callback), the exact
ray caster's BVH and the spawn search.  A bad file ends the job with the loader's one-line
message and leaves whatever the viewer shows untouched.

The first model of a session is shown before its collision is ready: `start_collision` builds
the caster and the walking controller in the background.  Both kinds of job first make sure the
collision kernels are compiled (`precompile`): on a first start that happens in a process of its
own (``python -m archwalk.walk.warmup``), because numba's compiler holds the interpreter lock for
much of its minute or more and would freeze the window; this process then loads the kernels from
numba's disk cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass, field


@dataclass
class LoadedModel:
    """A scene ready to show: ``scene``, its ``caster`` (`archwalk.walk.raycast.RayCaster`,
    scene frame), the spawn pose (``eye_m`` file frame, ``yaw_deg``) and the whole ``spawn``
    (`archwalk.walk.spawn.Spawn`: why it was chosen, the exterior doors found)."""

    path: str
    scene: object
    caster: object
    eye_m: object
    yaw_deg: float
    spawn: object = None


class _WorkerProgress:
    """Progress of a job on a worker thread: ``fraction`` (0..1), ``message``, ``done``; the
    main thread polls them."""

    def progress(self, fraction: float, message: str = "") -> None:
        """The ``progress(fraction, message)`` callback (called on the worker)."""
        try:
            self.fraction = min(1.0, max(0.0, float(fraction)))
        except (TypeError, ValueError):
            return
        if message:
            self.message = str(message)

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the job ends (tests, scripted runs; the viewer only polls); True if it
        did."""
        if self._thread is not None:
            self._thread.join(timeout_s)
        return self.done


@dataclass
class LoadJob(_WorkerProgress):
    """One background load.  Poll ``done``; then ``result`` (a `LoadedModel`) or ``error`` (a
    one-line message).  ``fraction`` (0..1) and ``message`` follow the loader's progress."""

    path: str
    fraction: float = 0.0
    message: str = "starting"
    done: bool = False
    result: LoadedModel | None = None
    error: str = ""
    seconds: float = 0.0
    _thread: threading.Thread | None = field(default=None, repr=False)


def prepare_model(path: str, load_options, walk_options, progress=None) -> LoadedModel:
    """Load and prepare ``path`` on the calling thread (InputError for a bad file)."""
    from archwalk.loaders import load_scene
    from archwalk.walk.door_caster import walk_caster, without_doors
    from archwalk.walk.spawn import find_spawn

    scene = load_scene(path, load_options, progress=progress)
    precompile(None if progress is None else
               (lambda fraction, message: progress(1.0, f"preparing collision: {message}")))
    if progress is not None:
        progress(1.0, "building the collision structure")
    caster = walk_caster(scene, walk_options)  # door leaves swing unless door_opening is "off"
    spawn = find_spawn(scene, walk_options, without_doors(caster))
    return LoadedModel(os.fspath(path), scene, caster, spawn.eye_m, float(spawn.yaw_deg), spawn)


def start_load(path, load_options, walk_options) -> LoadJob:
    """Start loading ``path`` on a daemon thread (the window may close mid-load)."""
    job = LoadJob(path=os.fspath(path))

    def work() -> None:
        job.result = prepare_model(job.path, load_options, walk_options, job.progress)

    return _run_job(job, "archwalk-load", work, f"{job.path}: not enough memory to load this model",
                    f"{job.path}: internal error while loading")


def _run_job(job, thread_name: str, work, memory_line: str, internal: str):
    """Run ``work()`` for ``job`` on a daemon thread: a bad file (`InputError`), too little
    memory or an internal error end it with one line in ``job.error`` (the viewer carries on);
    ``job.seconds`` is how long it ran, ``job.done`` is set last."""
    import time

    from archwalk.errors import InputError

    def run() -> None:
        t0 = time.perf_counter()
        try:
            work()
        except InputError as exc:
            job.error = exc.one_line()
        except MemoryError:
            job.error = memory_line
        except Exception as exc:  # noqa: BLE001 - shown in the window; the view carries on
            job.error = f"{internal}: {type(exc).__name__}: {exc}"
        finally:
            job.seconds = time.perf_counter() - t0
            job.done = True

    job._thread = threading.Thread(target=run, name=thread_name, daemon=True)
    job._thread.start()
    return job


def _warmup_env() -> dict:
    """This environment, with the folder holding the running archwalk package first on
    PYTHONPATH: the warm-up process must compile these very sources (numba's cache is keyed by
    the source file)."""
    import archwalk

    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(archwalk.__file__)))
    rest = [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []
    env["PYTHONPATH"] = os.pathsep.join([root] + rest)
    return env


_PRECOMPILE_LOCK = threading.Lock()   # one warm-up process at a time (a load and a start)


def precompile(progress=None) -> bool:
    """Make sure the collision kernels a scene needs are in numba's disk cache, compiling them
    in a separate process when they are not (`archwalk.walk.warmup`); ``progress(fraction,
    message)`` follows its steps.  True when the kernels are cached; False when that process
    could not run or failed (the kernels then compile here, on first use)."""
    with _PRECOMPILE_LOCK:
        return _precompile(progress)


def _precompile(progress) -> bool:
    from archwalk.walk.warmup import kernels_cached

    if kernels_cached():
        return True
    flags = getattr(subprocess, "CREATE_NO_WINDOW", 0)   # Windows: no console flashing up
    errors = tempfile.TemporaryFile(mode="w+", encoding="utf-8", errors="replace")
    try:
        proc = subprocess.Popen([sys.executable, "-m", "archwalk.walk.warmup"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=errors,
                                text=True, env=_warmup_env(), creationflags=flags)
    except OSError as exc:
        errors.close()
        print(f"archwalk: warning: cannot start the collision compiler process ({exc}); "
              "compiling in the viewer", file=sys.stderr)
        return False
    for line in proc.stdout:
        parts = line.split(" ", 3)
        if parts[0] == "step" and len(parts) == 4 and parts[1].isdigit() and parts[2].isdigit():
            step, steps = int(parts[1]), int(parts[2])
            if progress is not None:
                progress(step / max(steps, 1), parts[3].strip())
    return _finished(proc, errors)


def _finished(proc, errors) -> bool:
    ok = proc.wait() == 0
    if not ok:
        errors.seek(0)
        last = (errors.read().strip().splitlines() or [f"exit code {proc.returncode}"])[-1]
        print(f"archwalk: warning: the collision compiler process failed ({last[:200]}); "
              "compiling in the viewer", file=sys.stderr)
    errors.close()
    return ok


@dataclass
class CollisionJob(_WorkerProgress):
    """Walking being prepared for a scene that is already shown.  Poll ``done``; then
    ``caster`` (`archwalk.walk.raycast.RayCaster`, scene frame) and ``controller`` (at the spawn
    pose, or a replay's recorded start), or ``error`` (one line; walking stays off).
    ``fraction`` (0..1) and ``message`` follow the progress; ``seconds`` is how long it took."""

    fraction: float = 0.0
    message: str = "starting"
    done: bool = False
    caster: object = None
    controller: object = None
    error: str = ""
    seconds: float = 0.0
    _thread: threading.Thread | None = field(default=None, repr=False)


def start_collision(scene, settings, replayer=None, gate=None) -> CollisionJob:
    """Build the caster and the controller for ``scene`` on a daemon thread (see
    `archwalk.app.walker.make_controller` for ``settings`` and ``replayer``).  ``gate``: a
    `threading.Event` the job waits for before it starts (tests: a first start held as long as
    they need)."""
    job = CollisionJob()

    def work() -> None:
        if gate is not None:
            gate.wait()
        precompile(lambda fraction, message: job.progress(0.9 * fraction, message))
        job.progress(0.9, "building the collision structure")
        job.caster, job.controller = _walking(scene, settings, replayer)

    return _run_job(job, "archwalk-collision", work,
                    "not enough memory for the collision structure: walking is off",
                    "internal error while preparing collision")


def _walking(scene, settings, replayer):
    """(caster, controller) for ``scene``; also compiles, here, what the warm-up process could
    not (the picking query is called once so that the first click does not compile it)."""
    import numpy as np

    from archwalk.app.walker import make_controller
    from archwalk.walk.door_caster import walk_caster

    from archwalk.app.heap import release_free_heap

    caster = walk_caster(scene, settings.walk)  # door leaves swing unless door_opening is "off"
    release_free_heap()     # the build's temporaries: freed, not yet given back
    controller = make_controller(scene, settings, replayer, caster=caster)
    caster.cast(np.zeros(3), np.array([0.0, -1.0, 0.0]))
    release_free_heap()     # the spawn search's
    return caster, controller


@dataclass
class CasterJob(CollisionJob):
    """The caster walking uses, built again for ``scene`` (door opening switched on, other door
    names) while the visitor walks on with the old one.  Poll ``done``; then ``caster`` or
    ``error`` (one line); ``controller`` stays None (the viewer keeps its own)."""

    scene: object = None


def start_caster(scene, walk_options) -> CasterJob:
    """Build `archwalk.walk.door_caster.walk_caster` for ``scene`` on a daemon thread."""
    from archwalk.walk.door_caster import walk_caster

    job = CasterJob(scene=scene)

    def work() -> None:
        job.caster = walk_caster(scene, walk_options)

    return _run_job(job, "archwalk-caster", work, "not enough memory for the collision structure",
                    "internal error while building collision")
