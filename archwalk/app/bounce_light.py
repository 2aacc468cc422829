"""Bounce light in the viewer: baked in a background process while the visitor walks, shown when
it is ready, baked again when the sun moves or the model changes.

`BounceLight.poll` runs once per frame on the main thread and costs nothing while nothing
changes.  A bake runs in ``python -m archwalk.gi.worker --serve`` (numba's kernels hold the
interpreter lock, so on a thread they would stall the frames); a daemon thread writes the job,
sends it and reads the progress lines.  The process is started before it is needed (`prestart`:
``archwalk`` does before it reads the model, the viewer when it opens) so that its interpreter,
numba and the kernels load meanwhile, and it waits for the next job when a bake ends; the first
bake of a model starts at once (the viewer asks before its window opens).  It runs at the
viewer's priority (`WORKER_NICE`): at a lower one it got only what the viewer and every other
process on the machine left, and under a turning view on a busy machine never finished
(docs/benchmarks.md, "Bounce light at model open").  While the sun moves the last grid stays
shown; a new bake starts once the sun has held still for ``SETTLE_S`` (or, while
the day is animated, as soon as the previous bake ends), so the picture catches up every few
seconds and the frame rate is never held up.  A bake that fails shows its one-line reason and is
not tried again for the same model, sun and quality.

In mode ``window`` (the default, `archwalk.render.options.RenderOptions.gi`) the first bake
waits until the viewer has started (``starting`` of `BounceLight.poll`: its first frame shown and
walking prepared), and no process is started before: the bake's process and its cores' share
would delay both (the sample house under load 10: first frame 3.3 -> 6.5 s, walking 5.8 ->
11.6 s); mode ``on`` (``--gi``) starts the process before the model is read and bakes at once,
for the light soonest.  In mode ``window`` a model of more than `GI_WINDOW_MAX_TRIANGLES`
light-scattering triangles is not baked unasked: its BVH alone would keep the bake's process
busy for several times the sample house's whole bake (the constant's comment); the panel says
why and offers `BounceLight.bake_anyway`.  Mode ``on`` bakes whatever the size.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

SETTLE_S = 0.3           # the sun holds still this long before a new bake starts
WORKER_NICE = 0          # os.nice increment of the bake's process (see the module)
_SUN_DIGITS = 4          # sun directions equal to this many decimals are the same bake


@dataclass(frozen=True)
class BakeTarget:
    """What a bake is for: the scene (``id``; the viewer calls `BounceLight.new_scene` when it
    changes, so an id used again is never mistaken for the old model), the direction towards the sun (file frame, unit,
    rounded) and the quality level."""

    scene_id: int
    sun_dir: tuple[float, float, float]
    quality: str


@dataclass(frozen=True)
class BounceStatus:
    """For the panel: ``state`` is off, skipped (``window`` mode, a model too big to bake
    unasked: ``message`` says why), queued (``window`` mode, the viewer still starting),
    waiting (the sun is moving), baking, ready or failed;
    ``fraction`` / ``message`` the running bake's progress; ``stats`` the last finished one's
    (probes, active_probes, spacing_m, rays, seconds, cached, mrays_per_s)."""

    state: str = "off"
    fraction: float = 0.0
    message: str = ""
    error: str = ""
    stats: dict = field(default_factory=dict)


def too_big_reason(scene, render_options) -> str:
    """Why ``scene`` is not baked unasked under ``render_options`` (one line), or "" when it is
    (mode ``on``, or ``window`` and at most `GI_WINDOW_MAX_TRIANGLES` light-scattering
    triangles).  Cheap: it counts the primitives' triangles, builds nothing."""
    from archwalk.gi.surfaces import scattering_triangle_count
    from archwalk.render import options as render_options_module

    if render_options.gi != "window":
        return ""
    limit = render_options_module.GI_WINDOW_MAX_TRIANGLES
    count = scattering_triangle_count(scene)
    if count <= limit:
        return ""
    spaced = [f"{n:,}".replace(",", " ") for n in (count, limit)]
    return f"too big to bake unasked: {spaced[0]} light-scattering triangles (limit {spaced[1]})"


def target_for(scene, render_options) -> BakeTarget:
    from archwalk.render.frame import sun_direction

    d = sun_direction(render_options.sun_azimuth_deg, render_options.sun_elevation_deg)
    return BakeTarget(id(scene), tuple(round(float(v), _SUN_DIGITS) for v in d),
                      str(render_options.gi_quality))


class _Worker:
    """A ``python -m archwalk.gi.worker --serve`` process, at `WORKER_NICE`: it loads numba and
    the bake's kernels as soon as it starts, then bakes the jobs it is sent one after another.
    Its standard error goes to a file (the reason of a failure is its last line)."""

    def __init__(self):
        self._dir = tempfile.mkdtemp(prefix="archwalk-gi-worker-")
        self._errors = open(os.path.join(self._dir, "errors.txt"), "w+", encoding="utf-8",
                            errors="replace")
        nice = (lambda: os.nice(WORKER_NICE)) if hasattr(os, "nice") and WORKER_NICE else None
        from archwalk.app.loading import _warmup_env

        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "archwalk.gi.worker", "--serve"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._errors, text=True,
                env=_warmup_env(), preexec_fn=nice,
                creationflags=getattr(subprocess, "CREATE_NO_WINDOW", 0))
        except BaseException:
            self.close()
            raise

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def send(self, job_path: str, out_path: str) -> None:
        self.proc.stdin.write(json.dumps([job_path, out_path]) + "\n")
        self.proc.stdin.flush()

    def last_error(self) -> str:
        self._errors.seek(0)
        lines = self._errors.read().strip().splitlines()
        return lines[-1] if lines else f"exit code {self.proc.returncode}"

    def kill(self) -> None:
        if self.alive:
            self.proc.kill()

    def close(self) -> None:
        """Kill the process (if it runs) and remove its files."""
        proc = getattr(self, "proc", None)
        if proc is not None:
            self.kill()
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                pass
            for pipe in (proc.stdin, proc.stdout):
                try:
                    pipe.close()
                except OSError:
                    pass
        self._errors.close()
        shutil.rmtree(self._dir, ignore_errors=True)


_EARLY: list = []            # the worker `prestart` started before any viewer took it
_EARLY_LOCK = threading.Lock()


def prestart() -> None:
    """Start a bake worker now (``archwalk`` calls this before it reads the model when bounce
    light is on), so that its interpreter, numba and kernels load while the model is read and
    the window opens; the next `BounceLight` bakes with it."""
    with _EARLY_LOCK:
        if not _EARLY:
            _EARLY.append(_Worker())
            atexit.register(_close_early)


def _take_early() -> "_Worker | None":
    with _EARLY_LOCK:
        return _EARLY.pop() if _EARLY else None


def _close_early() -> None:
    worker = _take_early()
    if worker is not None:
        worker.close()


class _Bake:
    """One bake: a daemon thread that writes the job, sends it to ``worker`` and follows its
    output.  ``worker`` is given back for the next bake unless the bake failed or was
    cancelled (`reusable`)."""

    def __init__(self, target: BakeTarget, scene, use_cache: bool, worker: _Worker):
        self.target = target
        self.fraction, self.message = 0.0, "starting"
        self.done, self.error, self.stats, self.out_path = False, "", {}, ""
        self.worker = worker
        self._cancelled = False
        self._finished = False           # the worker answered ``done``
        self._dir = tempfile.mkdtemp(prefix="archwalk-gi-")
        self._thread = threading.Thread(target=self._run, args=(scene, use_cache),
                                        name="archwalk-bounce-light", daemon=True)
        self._thread.start()

    @property
    def reusable(self) -> bool:
        return self.done and self._finished and not self._cancelled and self.worker.alive

    def _run(self, scene, use_cache: bool) -> None:
        try:
            self._bake(scene, use_cache)
        except Exception as exc:  # noqa: BLE001 - shown in the panel; the view carries on
            self.error = f"bounce light: {type(exc).__name__}: {exc}"
        finally:
            if self._cancelled or not self._finished or self.error:
                self.worker.close()      # killed, dead or confused: the next bake starts one
            if not self.out_path:
                self.cleanup()           # nothing to read: the files can go now
            self.done = True

    def _bake(self, scene, use_cache: bool) -> None:
        from archwalk.gi.surfaces import scattering_triangles
        from archwalk.gi.worker import write_job

        triangles, albedo = scattering_triangles(scene)
        job, out = os.path.join(self._dir, "job.npz"), os.path.join(self._dir, "grid.npz")
        write_job(job, triangles, albedo, self.target.sun_dir, self.target.quality, use_cache)
        if self._cancelled:
            return
        try:
            self.worker.send(job, out)
        except OSError:
            pass                         # the process is gone: its exit code says why
        for line in self.worker.proc.stdout:
            if self._line(line.rstrip("\n")):
                break
        if self._cancelled:
            return
        if not self._finished:
            code = self.worker.proc.wait()
            if code < 0:
                self.error = f"bounce light could not be baked: its process was stopped " \
                             f"(signal {-code}; out of memory?)"
            else:
                last = self.worker.last_error()
                self.error = f"bounce light could not be baked: {last[:200]}"
        elif not self.error:
            self.out_path = out

    def _line(self, line: str) -> bool:
        """Follow one line of the worker; True at the job's last line (``done``)."""
        word, _, rest = line.partition(" ")
        if word == "progress":
            fraction, _, message = rest.partition(" ")
            try:
                self.fraction = min(max(float(fraction), 0.0), 1.0)
            except ValueError:
                return False
            self.message = message
        elif word == "done":
            self._finished = True
            try:
                self.stats = json.loads(rest)
            except ValueError:
                self.error = "bounce light: the bake process answered nonsense"
            return True
        return False

    def cancel(self) -> None:
        self._cancelled = True
        self.worker.kill()

    def cleanup(self) -> None:
        shutil.rmtree(self._dir, ignore_errors=True)


class BounceLight:
    """The viewer's bounce light: which grid is shown, which bake runs."""

    def __init__(self):
        self.shown: BakeTarget | None = None    # the target of the grid on screen
        self._bake: _Bake | None = None
        self._failed: BakeTarget | None = None
        self._wanted: BakeTarget | None = None  # None: bounce light is off
        self._wanted_since_s = 0.0
        self._last_stats: dict = {}
        self._error = ""
        self._too_big = None        # (scene id, gi mode, reason): `too_big_reason`, kept
        self._asked_scene_id = None  # the scene `bake_anyway` asked for
        self._queued = False         # a bake waits for the viewer's start-up (`poll`)
        self._spare: _Worker | None = _take_early()   # a worker waiting for the next bake

    def prestart(self) -> None:
        """Start the worker of the next bake now (the viewer does at its start when bounce
        light is on), unless one waits already."""
        if self._spare is None or not self._spare.alive:
            self._close_spare()
            self._spare = _Worker()

    def _take_worker(self) -> _Worker:
        self.prestart()
        worker, self._spare = self._spare, None
        return worker

    def _close_spare(self) -> None:
        spare, self._spare = self._spare, None
        if spare is not None:
            spare.close()

    def poll(self, scene, render_options, use_cache: bool, animating: bool = False,
             now_s: float | None = None, starting: bool = False):
        """(changed, grid): when ``changed``, the viewer sets ``grid`` (None: back to the
        hemisphere ambient) with `Renderer.set_irradiance` and renders again.  ``animating``:
        the sun moves on its own (animate day), so bakes follow each other without settling.
        ``starting``: the viewer has not yet shown its first frame or prepared walking; in mode
        ``window`` no bake starts until it has (the module)."""
        now_s = time.perf_counter() if now_s is None else now_s
        # (the reason first: it notes the mode, so that a mode switched off shows as off)
        if self._reason_not_baked(scene, render_options) or render_options.gi == "off":
            self._stop()
            changed, self.shown = self.shown is not None, None
            return changed, None
        target = target_for(scene, render_options)
        if target != self._wanted:
            # The first target (bounce light just on, or a model just shown) bakes at once;
            # a changed one (the sun moved) waits until it holds still.
            settled = self._wanted is None or self._wanted.scene_id != target.scene_id
            self._wanted = target
            self._wanted_since_s = now_s - (SETTLE_S if settled else 0.0)
        if self._bake is not None and self._bake.target.scene_id != target.scene_id:
            self._stop_bake()             # baking for a model no longer shown
        result = self._collect()
        if result is not None:
            return result
        if self.shown is not None and self.shown.scene_id != target.scene_id:
            self.shown = None             # another model: its grid does not fit
            return True, None
        self._queued = False
        if (self._bake is None and target not in (self.shown, self._failed)
                and (animating or now_s - self._wanted_since_s >= SETTLE_S)):
            if starting and render_options.gi == "window":
                self._queued = True
                return False, None
            self._error = ""
            self._bake = _Bake(target, scene, use_cache, self._take_worker())
        return False, None

    def _reason_not_baked(self, scene, render_options) -> str:
        """`too_big_reason` of ``scene``, counted once per scene and mode; "" once
        `bake_anyway` asked for this scene."""
        key = (id(scene), render_options.gi)
        if self._too_big is None or self._too_big[:2] != key:
            self._too_big = (*key, too_big_reason(scene, render_options))
        return "" if self._asked_scene_id == id(scene) else self._too_big[2]

    def bake_anyway(self) -> None:
        """Bake the model that `too_big_reason` left unbaked (the panel's *Bake anyway*):
        the next `poll` starts its bake, and this model stays baked until another opens."""
        if self._too_big is not None:
            self._asked_scene_id = self._too_big[0]

    def _collect(self):
        """The finished bake's (changed, grid), or None while none has finished."""
        bake = self._bake
        if bake is None or not bake.done:
            return None
        # imported once a bake has finished, not on the first poll: the GI modules import numba
        # (0.5 s on the window's thread before the first frame, which needs no kernel)
        from archwalk.gi.cache import read_grid

        self._bake = None
        if bake.reusable and self._spare is None:
            self._spare = bake.worker    # it waits for the next job: no new process to load
        elif bake.reusable:
            bake.worker.close()
        if bake.error:
            self._error, self._failed = bake.error, bake.target
            print(f"archwalk: warning: {bake.error}", file=sys.stderr)
            return None
        grid = read_grid(bake.out_path)
        bake.cleanup()
        if grid is None:
            self._error = "bounce light: the baked grid could not be read"
            self._failed = bake.target
            return None
        stats = dict(bake.stats)
        seconds, rays = float(stats.get("bake_s") or 0.0), int(stats.get("rays") or 0)
        stats["mrays_per_s"] = round(rays / seconds / 1e6, 3) if rays and seconds > 0 else None
        self._last_stats, self.shown = stats, bake.target
        return True, grid

    def status(self) -> BounceStatus:
        """What the panel's Bounce light section shows."""
        bake = self._bake
        skipped = self._too_big is not None and self._too_big[2] and \
            self._asked_scene_id != self._too_big[0]
        if self._wanted is None and skipped:
            return BounceStatus("skipped", message=self._too_big[2], stats=self._last_stats)
        if self._wanted is None:
            return BounceStatus("off", stats=self._last_stats)
        if bake is not None:
            return BounceStatus("baking", bake.fraction, bake.message, "", self._last_stats)
        if self._queued:
            return BounceStatus("queued", stats=self._last_stats)
        if self._error:
            return BounceStatus("failed", 0.0, "", self._error, self._last_stats)
        if self.shown == self._wanted:
            return BounceStatus("ready", 1.0, "", "", self._last_stats)
        return BounceStatus("waiting", 0.0, "", "", self._last_stats)

    @property
    def baking(self) -> bool:
        return self._bake is not None

    def new_scene(self) -> None:
        """Another model is shown (call before the next `poll`): its bake starts afresh and the
        old grid is no longer shown (the viewer clears it from the renderer)."""
        self._stop_bake()
        self.shown, self._failed, self._error = None, None, ""
        self._too_big = self._asked_scene_id = None

    def _stop_bake(self) -> None:
        if self._bake is not None:
            self._bake.cancel()           # its process is killed: the next bake needs another
            self._bake = None
            if self._wanted is not None:
                self.prestart()

    def _stop(self) -> None:
        self._wanted = None
        self._stop_bake()
        self._close_spare()               # bounce light is off: no process waits for it
        self._wanted, self._error, self._failed, self._queued = None, "", None, False

    def close(self) -> None:
        """Stop a running bake (its process is killed; its thread removes its files) and the
        waiting worker."""
        bake, self._bake = self._bake, None
        if bake is not None:
            bake.cancel()
            bake._thread.join(timeout=5.0)
        self._close_spare()
