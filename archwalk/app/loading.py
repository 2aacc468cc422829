"""Opening a model while the window keeps running: read and prepare it on a worker thread, hand
the result to the main thread, which uploads it to the GPU (GL calls stay on the thread that owns
the context).

The worker does everything that is CPU work: the loader (with its progress callback), the exact
ray caster's BVH and the spawn search.  A bad file ends the job with the loader's one-line
message and leaves whatever the viewer shows untouched.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass, field


@dataclass
class LoadedModel:
    """A scene ready to show: ``scene``, its ``caster`` (`archwalk.walk.raycast.RayCaster`,
    scene frame) and the spawn pose (``eye_m`` file frame, ``yaw_deg``)."""

    path: str
    scene: object
    caster: object
    eye_m: object
    yaw_deg: float


@dataclass
class LoadJob:
    """One background load.  Poll ``done``; then ``result`` (a `LoadedModel`) or ``error`` (a
    one-line message).  ``fraction`` (0..1) and ``message`` follow the loader's progress."""

    path: str
    fraction: float = 0.0
    message: str = "starting"
    done: bool = False
    result: LoadedModel | None = None
    error: str = ""
    _thread: threading.Thread | None = field(default=None, repr=False)

    def progress(self, fraction: float, message: str = "") -> None:
        """The loader's ``progress(fraction, message)`` callback (called on the worker)."""
        try:
            self.fraction = min(1.0, max(0.0, float(fraction)))
        except (TypeError, ValueError):
            return
        if message:
            self.message = str(message)

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the job ends (tests; the viewer only polls); True if it did."""
        if self._thread is not None:
            self._thread.join(timeout_s)
        return self.done


def prepare_model(path: str, load_options, walk_options, progress=None) -> LoadedModel:
    """Load and prepare ``path`` on the calling thread (InputError for a bad file)."""
    from archwalk.loaders import load_scene
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.spawn import spawn_pose

    scene = load_scene(path, load_options, progress=progress)
    if progress is not None:
        progress(1.0, "building the collision structure")
    caster = RayCaster.from_scene(scene)
    eye_m, yaw_deg = spawn_pose(scene, walk_options, caster)
    return LoadedModel(os.fspath(path), scene, caster, eye_m, float(yaw_deg))


def start_load(path, load_options, walk_options) -> LoadJob:
    """Start loading ``path`` on a daemon thread (the window may close mid-load)."""
    from archwalk.errors import InputError

    job = LoadJob(path=os.fspath(path))

    def work() -> None:
        try:
            job.result = prepare_model(job.path, load_options, walk_options, job.progress)
        except InputError as exc:
            job.error = exc.one_line()
        except MemoryError:
            job.error = f"{job.path}: not enough memory to load this model"
        except Exception as exc:  # noqa: BLE001 - shown in the panel; the viewer carries on
            job.error = f"{job.path}: internal error while loading: {type(exc).__name__}: {exc}"
        finally:
            job.done = True

    job._thread = threading.Thread(target=work, name="archwalk-load", daemon=True)
    job._thread.start()
    return job
