"""Anti-aliasing and motion blur: quality against supersampled / accumulated references, and time.

    PYTHONPATH=. python benchmarks/bench_aa_motion.py [--quick] [--json OUT] [--md OUT] [--plot DIR]

The same as ``archwalk bench --only aa,motion`` (the measuring code is archwalk/bench/aa.py).

Anti-aliasing, on the sample house (textured floors, fences, a roof edge; default exterior view
and an interior view) and on a tilted white square before a dark wall:
* reference: the frame rendered at 8x the width and height (no AA) and box-downsampled 8x8 in
  display (sRGB) values;
* methods: no AA, FXAA (the pipeline's pass), 2x2 SSAA (rendered at 2x, box-downsampled);
* error: mean absolute difference from the reference in 8-bit levels, separately on *edge*
  pixels (no-AA differs from the reference by more than 4 levels) and on the rest (flat and
  textured regions, where an AA filter should change nothing);
* time: median frame time (render + ctx.finish()) and, for FXAA, the pass's own time
  (ctx.finish() bracketing).  Ratios are against the no-AA frame of the same run.

Motion blur, on the sample house, for a turn (yaw 3 degrees) and a forward walk (0.4 m):
* reference: the average of 32 sub-frames rendered at camera poses evenly spaced along the path
  from the previous to the current camera (both ends included), shutter 1;
* the pass with 4 / 8 / 16 / 20 / 32 samples (clamp 64 px); error as above, on all pixels and on
  pixels the motion changed (reference differs from the sharp frame by more than 4 levels);
* time: the motion_blur pass's own time and the frame time, against the frame without blur.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from archwalk.cli import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main(["bench", "--only", "aa,motion", *sys.argv[1:]]))
