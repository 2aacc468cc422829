"""Wiring of the post-processing chain tone map -> FXAA -> motion blur for one frame.

Each of these passes writes an RGBA8 LDR image; whichever of them runs *last* this frame
writes ``"beauty"`` (the image the window presents and ``read_aov("beauty")`` returns), the
others write their own intermediate names ("ldr", "ldr_aa", ...).  Passes that do not run
(disabled, or inactive like motion blur with a static camera) are pointed at ``"beauty"`` too,
so the frame graph reports them as "disabled" / "nothing to do this frame" — and a static
camera's image is exactly the un-blurred one, with no copy pass.

When FXAA and motion blur would both run, the motion-blur pass does FXAA itself on the pixels
that move less than half a pixel (``with_fxaa``) and the FXAA pass is skipped as "folded into
motion_blur": a blurred pixel needs no anti-aliasing, and the chain is one full-screen pass
shorter (on llvmpipe each costs 4-10 ms on top of its work).
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc

FINAL = "beauty"


def _set_io(p, source: str | None, target: str) -> None:
    if hasattr(p, "set_io"):
        p.set_io(source, target)
    else:      # the tone-map pass: a FullscreenPass reading "hdr" with a fixed sampler name
        p.writes = (ResourceDesc(target, p.writes[0].format),)


def wire_post_chain(passes, frame) -> tuple[list, dict]:
    """Set reads/writes of ``passes`` (in order; the first reads HDR and keeps its reads) for
    ``frame``.  Returns (the passes that will run, {pass name: why it is folded away})."""
    running = [p for p in passes if p.enabled and p.active(frame)]
    folded: dict[str, str] = {}
    blur = next((p for p in running if p.name == "motion_blur"), None)
    aa = next((p for p in running if p.name == "fxaa"), None)
    for p in passes:
        if hasattr(p, "with_fxaa"):
            p.with_fxaa = blur is not None and aa is not None
    if blur is not None and aa is not None:
        running.remove(aa)
        folded[aa.name] = f"folded into {blur.name}"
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
    return running, folded
