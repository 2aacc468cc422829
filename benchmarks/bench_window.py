"""Frame time of the desktop window on the sample house, with the panel open and closed.

    xvfb-run -s "-screen 0 1920x1080x24" env PYTHONPATH=. python benchmarks/bench_window.py \
        [--size 1280x720] [--frames 40] [--screenshots docs/]

Runs `archwalk.app.viewer.Viewer` in this process (vsync off) and times whole loop iterations
(events, controller, render, present, panel, swap, with ``ctx.finish()`` so the GPU's — here
llvmpipe's — work is inside the measurement) in four cases:
* moving, panel closed: the camera turns every frame, so every frame renders the scene;
* moving, panel open (File, Sun and Stats sections expanded);
* still, panel closed: nothing changes, the last image is only re-presented (the baseline);
* still, panel open: re-present + the panel drawn over it — what hovering the panel costs.
Prints medians in ms and ratios against the still/closed baseline measured in the same run.
With ``--screenshots DIR`` it also saves DIR/screenshot-view.png (clean view) and
DIR/screenshot-panel.png (panel with the File, Sun and Stats sections open, the sun set from
place and time) at that size, from a garden viewpoint.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _frames(viewer, n: int, turn_px: float) -> list[float]:
    times = []
    for _ in range(n):
        if turn_px:
            viewer.collector.captured = True          # mouse-look without a real grab
            viewer.collector._last_cursor = (0.0, 0.0)
            viewer.collector.on_cursor_pos(turn_px, 0.0)
            viewer.collector.captured = False
        t0 = time.perf_counter()
        viewer.step()
        viewer.surface.ctx.finish()
        times.append((time.perf_counter() - t0) * 1000.0)
    return times


def main() -> int:
    from archwalk.app.assets import sample_house_path
    from archwalk.app.screenshot import save_png
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.commands.view import parse_size
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=parse_size, default=(1280, 720))
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--screenshots", type=Path, default=None)
    args = ap.parse_args()
    if not os.environ.get("DISPLAY"):
        print("needs a display: run under xvfb-run (see the docstring)", file=sys.stderr)
        return 2
    scene = load_scene(sample_house_path(), LoadOptions())
    settings = Settings()
    settings.viewer.width, settings.viewer.height = args.size
    settings.viewer.vsync = False
    run = RunOptions(gamepad=False, panel_sections=frozenset({"file", "sun", "stats"}))
    results = {}
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        for _ in range(5):                             # compile, caches, first renders
            v.step()
        for panel in (False, True):
            v.panel_visible = panel
            _frames(v, 3, 0.0)
            results[("moving", panel)] = _frames(v, args.frames, 2.0)
            _frames(v, 3, 0.0)
            results[("still", panel)] = _frames(v, args.frames, 0.0)
        if args.screenshots is not None:
            args.screenshots.mkdir(parents=True, exist_ok=True)
            # In the garden, south-east of the house, looking at it (yaw from -Z towards +X).
            v.controller.teleport((7.0, 1.7, 15.0), math.degrees(math.atan2(-7.0, 15.0)), 6.0)
            v.panel_visible = False
            _frames(v, 3, 0.0)
            save_png(v._window_pixels(), args.screenshots / "screenshot-view.png")
            v.panel_visible = True
            v.push("set:sun.enabled=true")
            _frames(v, 3, 0.0)
            save_png(v._window_pixels(), args.screenshots / "screenshot-panel.png")
    base = statistics.median(results[("still", False)])
    w, h = args.size
    print(f"sample house, {w}x{h}, {args.frames} frames each, medians "
          f"(renderer: {v.last_frame_stats.passes_run if v.last_frame_stats else '?'})")
    for (kind, panel), times in results.items():
        med = statistics.median(times)
        print(f"  {kind:<6} panel {'open  ' if panel else 'closed'}  {med:8.1f} ms/frame  "
              f"{1000.0 / med:6.1f} fps  x{med / base:6.2f} of still/closed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
