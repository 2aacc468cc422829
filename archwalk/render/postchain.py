"""Wiring of the post-processing chain tone map -> FXAA -> motion blur for one frame.

Each of these passes writes an RGBA8 LDR image; whichever of them runs *last* this frame
writes ``"beauty"`` (the image the window presents and ``read_aov("beauty")`` returns), the
others write their own intermediate names ("ldr", "ldr_aa", ...).  Passes that do not run
(disabled, or inactive like motion blur with a static camera) are pointed at ``"beauty"`` too,
so the frame graph reports them as "disabled" / "nothing to do this frame" — and a static
camera's image is exactly the un-blurred one, with no copy pass.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc

FINAL = "beauty"


def _set_io(p, source: str | None, target: str) -> None:
    if hasattr(p, "set_io"):
        p.set_io(source, target)
    else:      # the tone-map pass: a FullscreenPass reading "hdr" with a fixed sampler name
        p.writes = (ResourceDesc(target, p.writes[0].format),)


def wire_post_chain(passes, frame) -> list:
    """Set reads/writes of ``passes`` (in order; the first reads HDR and keeps its reads) for
    ``frame``.  Returns the passes that will run."""
    running = [p for p in passes if p.enabled and p.active(frame)]
    source = None
    for p in passes:
        if p not in running:
            continue
        target = FINAL if p is running[-1] else getattr(p, "chain_output", "ldr")
        if p is passes[0]:
            target = FINAL if p is running[-1] else "ldr"
        _set_io(p, source, target)
        source = target
    for p in passes:
        if p not in running:
            _set_io(p, source or "ldr", FINAL)
    return running
