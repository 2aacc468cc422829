"""Recording walks as JSON lines, and replaying them exactly.

File format (``FORMAT``, version ``VERSION``), UTF-8, one JSON object per line:

* line 1, the header: ``{"format": "archwalk-walk-recording", "version": 1, "scene_file":
  <base name of the model or null>, "walk": <WalkOptions as a dict>, "look_deg_per_px": ...,
  "invert_y": ..., "start": <Controller.snapshot() or null>, "start_eye_m": [x, y, z] (file
  frame) or null, "start_yaw_deg": ...}``
* every further line: one `FrameInput` (``FrameInput.to_dict()``).

Floats are written with Python's shortest round-trip repr, and non-finite inputs as the JSON
extensions ``NaN`` / ``Infinity`` (Python reads them back), so a replay feeds the controller the
very same bits and, on the same scene, ends at the same position bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np

from archwalk.errors import InputError
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions

FORMAT = "archwalk-walk-recording"
VERSION = 1


class Recorder:
    """Writes a recording.  ``Recorder(path, controller=ctrl, scene_file=...)`` snapshots the
    controller's exact state and settings in the header; ``write(frame)`` appends one frame
    (call it with the same `FrameInput` the controller gets, before or after ``update``, as
    long as the header was taken before the first recorded update).  Close it (or use
    ``with``) to flush."""

    def __init__(self, path, controller=None, scene_file: str | None = None,
                 options: WalkOptions | None = None):
        self.path = os.fspath(path)
        opts = options or (controller.options if controller is not None else WalkOptions())
        header = {
            "format": FORMAT, "version": VERSION,
            "scene_file": None if scene_file is None else os.path.basename(os.fspath(scene_file)),
            "walk": dataclasses.asdict(opts),
            "look_deg_per_px": None if controller is None else controller.look_deg_per_px,
            "invert_y": None if controller is None else controller.invert_y,
            "start": None if controller is None else controller.snapshot(),
            "start_eye_m": None if controller is None else [float(v) for v in controller.eye_m],
            "start_yaw_deg": None if controller is None else float(controller.yaw_deg),
            "start_pitch_deg": None if controller is None else float(controller.pitch_deg),
        }
        try:
            self._file = open(self.path, "w", encoding="utf-8", newline="\n")
        except OSError as exc:
            raise InputError(self.path, f"cannot write the recording: {exc.strerror or exc}") from None
        self._file.write(json.dumps(header) + "\n")
        self.frames = 0

    def write(self, frame: FrameInput) -> None:
        data = frame.to_dict()
        data["events"] = [str(e) for e in data.get("events") or []]
        self._file.write(json.dumps(data) + "\n")
        self.frames += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Replayer:
    """Reads a recording: ``header`` (dict), ``options`` (`WalkOptions`), iteration yields
    `FrameInput`s.  Raises `InputError` for a file that is not a recording."""

    def __init__(self, path):
        self.path = os.fspath(path)
        try:
            with open(self.path, encoding="utf-8") as f:
                lines = [ln for ln in f.read().splitlines() if ln.strip()]
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(self.path, f"cannot read the recording: {exc}") from None
        if not lines:
            raise InputError(self.path, "empty file, not an archwalk walk recording")
        try:
            header = json.loads(lines[0])
        except ValueError:
            header = None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise InputError(self.path, "not an archwalk walk recording (bad header line)")
        if header.get("version") != VERSION:
            raise InputError(self.path, f"recording format version {header.get('version')!r} "
                                        f"is not supported (this archwalk reads {VERSION})")
        self.header = header
        from archwalk.settings import from_dict

        self.options = from_dict(WalkOptions, header.get("walk") or {})
        self._frames = []
        for lineno, line in enumerate(lines[1:], start=2):
            try:
                data = json.loads(line)
                if not isinstance(data, dict):
                    raise ValueError
                frame = FrameInput.from_dict(data)
            except (ValueError, TypeError):
                raise InputError(self.path, f"line {lineno}: not a frame of input") from None
            self._frames.append(frame)

    def __iter__(self):
        return iter(self._frames)

    def __len__(self) -> int:
        return len(self._frames)

    def apply_settings(self, walk: WalkOptions, look) -> None:
        """Write the recorded walk options into ``walk`` and the recorded mouse settings into
        ``look`` (an object with ``mouse_sensitivity_deg_px`` and ``invert_y``, such as the
        viewer's options), so a viewer replaying this walk shows and uses what was recorded."""
        for f in dataclasses.fields(WalkOptions):
            setattr(walk, f.name, getattr(self.options, f.name))
        h = self.header
        if h.get("look_deg_per_px") is not None:
            look.mouse_sensitivity_deg_px = float(h["look_deg_per_px"])
        if h.get("invert_y") is not None:
            look.invert_y = bool(h["invert_y"])

    def make_controller(self, collider=None, origin_m=(0.0, 0.0, 0.0), *, options=None,
                        look=None):
        """A `Controller` in the recorded start state (settings, pose, mode, accumulator).
        ``options`` / ``look``: the walk options and mouse settings it reads (filled by
        `apply_settings` first); None: a copy of the recorded ones."""
        from archwalk.walk.controller import Controller, FixedLook

        h = self.header
        if look is None:
            look = FixedLook(float(h.get("look_deg_per_px") or 0.12), bool(h.get("invert_y")))
        if options is None:
            options = dataclasses.replace(self.options)
        eye = h.get("start_eye_m") or (0.0, float(options.eye_height_m), 0.0)
        ctrl = Controller(options, collider, eye_m=eye,
                          yaw_deg=float(h.get("start_yaw_deg") or 0.0),
                          pitch_deg=float(h.get("start_pitch_deg") or 0.0), look=look,
                          origin_m=origin_m)
        start = h.get("start")
        if isinstance(start, dict):
            if not np.allclose(start.get("origin_m", [0, 0, 0]), ctrl.origin_m, atol=1e-9):
                raise InputError(self.path, "the recording was made on a scene with another "
                                            "origin (a different model?)")
            ctrl.restore(start)
        return ctrl

    def replay(self, controller) -> np.ndarray:
        """Feed every frame to ``controller``; return its final eye position (file frame)."""
        for frame in self._frames:
            controller.update(frame)
        return controller.eye_m
