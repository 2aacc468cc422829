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
    """

    frames: int = 0
    rendered: int = 0
    presented: int = 0
    skipped: int = 0
    screenshots: list[str] = field(default_factory=list)
    fps: float = 0.0
    _interval_start_s: float = field(default_factory=time.perf_counter, repr=False)
    _interval_frames: int = field(default=0, repr=False)

    def count_presented(self, now_s: float | None = None, interval_s: float = 0.5) -> bool:
        """Count one presented frame; returns True when ``fps`` was just updated."""
        self.presented += 1
        self._interval_frames += 1
        now_s = time.perf_counter() if now_s is None else now_s
        elapsed = now_s - self._interval_start_s
        if elapsed >= interval_s:
            self.fps = self._interval_frames / elapsed
            self._interval_start_s = now_s
            self._interval_frames = 0
            return True
        return False

    def summary(self) -> dict:
        """The public counters as a plain dict (for ``--print-stats`` JSON)."""
        return {k: v for k, v in asdict(self).items() if not k.startswith("_")}
