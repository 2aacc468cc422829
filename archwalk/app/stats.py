"""Counters for the viewer loop: how many frames were shown, rendered or only re-presented."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field


@dataclass
class LoopStats:
    """Frame counters since the window opened.

    frames:      loop iterations (frame numbers run 1..frames).
    rendered:    frames where the scene was rendered (camera, size or settings changed).
    presented:   frames where an image reached the window (rendered ones plus re-presented ones).
    skipped:     frames with a 0x0 framebuffer (minimised): nothing drawn.
    screenshots: paths written, in order.
    fps:         presented frames per second over the last measuring interval (about 0.5 s).
    rendered_fps: rendered frames per second over that interval: 0 while the view stands still
                 (the loop keeps waking to read input, but draws nothing).
    collision:   which collider moves the visitor ("ray", "idbuffer (async, 2-frame latency)",
                 ...; "none" while collision is prepared), `archwalk.probe.factory.describe`.
    collision_latency_frames: how many frames late its answers are, as measured at its last
                 read-back (0: answers in the step that asks; None: not known yet).
    """

    frames: int = 0
    rendered: int = 0
    presented: int = 0
    skipped: int = 0
    screenshots: list[str] = field(default_factory=list)
    fps: float = 0.0
    rendered_fps: float = 0.0
    collision: str = "none"
    collision_latency_frames: float | None = None
    _interval_start_s: float = field(default_factory=time.perf_counter, repr=False)
    _interval_frames: int = field(default=0, repr=False)
    _interval_rendered: int = field(default=0, repr=False)

    def count_rendered(self) -> None:
        """Count one frame whose scene was rendered (call before `count_presented`)."""
        self.rendered += 1
        self._interval_rendered += 1

    def count_presented(self, now_s: float | None = None, interval_s: float = 0.5) -> bool:
        """Count one presented frame; returns True when ``fps`` was just updated."""
        self.presented += 1
        self._interval_frames += 1
        now_s = time.perf_counter() if now_s is None else now_s
        elapsed = now_s - self._interval_start_s
        if elapsed >= interval_s:
            self.fps = self._interval_frames / elapsed
            self.rendered_fps = self._interval_rendered / elapsed
            self._interval_start_s = now_s
            self._interval_frames = self._interval_rendered = 0
            return True
        return False

    def note_collider(self, collider) -> None:
        """Record which collider runs and its latency (call once per frame)."""
        from archwalk.probe.factory import describe

        self.collision, self.collision_latency_frames = describe(collider)

    def collision_text(self) -> str:
        """``collision idbuffer (async, 2-frame latency), measured 2 frames late`` (Stats panel)."""
        late = self.collision_latency_frames
        return f"collision {self.collision}" + ("" if late is None else
                                                 f", measured {late:g} frames late")

    def rate_text(self) -> str:
        """The frame rate for the title bar: the rendered rate, or "idle" while nothing is
        drawn (a still view's kept frames are not a frame rate the user would want to see)."""
        return f"{self.rendered_fps:.0f} fps" if self.rendered_fps > 0 else "idle"

    def summary(self) -> dict:
        """The public counters as a plain dict (for ``--print-stats`` JSON)."""
        return {k: v for k, v in asdict(self).items() if not k.startswith("_")}
