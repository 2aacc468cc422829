"""Progress reporting for slow loads: a one-line terminal bar and a no-op, both usable as the
``progress(fraction, message)`` callback of `archwalk.loaders.raw.Progress`."""

from __future__ import annotations

import os
import sys
import time

# Files smaller than this load in well under a second: no bar (it would only flicker).
BAR_MIN_FILE_BYTES = 8 * 1024 * 1024


def no_progress(fraction: float, message: str = "") -> None:
    """A progress callback that does nothing."""


class TerminalProgress:
    """A progress bar on one line of ``stream`` (default stderr), redrawn at most every
    ``min_interval_s`` seconds (default 0.1 s, ~10 Hz), erased when ``fraction`` reaches 1 or on
    `close`.  Draws nothing when ``stream`` is not a terminal, so piped output stays clean.

    Use as ``progress(fraction in [0, 1], message)``; also a context manager that closes itself.
    """

    def __init__(self, label: str = "", stream=None, min_interval_s: float = 0.1,
                 width: int = 30, force: bool = False):
        self.stream = stream if stream is not None else sys.stderr
        self.label = label
        self.min_interval_s = min_interval_s
        self.width = width
        try:
            self.enabled = force or bool(self.stream.isatty())
        except (AttributeError, ValueError, OSError):
            self.enabled = False
        self._last_draw = -1e9
        self._drawn_len = 0

    def __call__(self, fraction: float, message: str = "") -> None:
        if not self.enabled:
            return
        try:
            fraction = min(1.0, max(0.0, float(fraction)))
        except (TypeError, ValueError):
            return
        if fraction >= 1.0:
            self.close()
            return
        now = time.monotonic()
        if now - self._last_draw < self.min_interval_s:
            return
        self._last_draw = now
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        text = f"{self.label} [{bar}] {fraction * 100:3.0f}% {message}".strip()
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, ValueError, OSError):
            columns = 80
        text = text[: max(10, columns - 1)]
        self._write("\r" + text.ljust(self._drawn_len))
        self._drawn_len = len(text)

    def close(self) -> None:
        """Erase the bar (leaves the cursor at the start of an empty line)."""
        if self.enabled and self._drawn_len:
            self._write("\r" + " " * self._drawn_len + "\r")
        self._drawn_len = 0

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            self.enabled = False

    def __enter__(self) -> "TerminalProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress_for_file(path, stream=None, min_bytes: int = BAR_MIN_FILE_BYTES):
    """A `TerminalProgress` labelled with the file's name when the file is large and ``stream``
    (stderr) is a terminal; otherwise a bar that draws nothing.  Always closable."""
    try:
        big = os.path.getsize(path) >= min_bytes
    except OSError:
        big = False
    bar = TerminalProgress(label=f"loading {os.path.basename(os.fspath(path))}", stream=stream)
    if not big:
        bar.enabled = False
    return bar
