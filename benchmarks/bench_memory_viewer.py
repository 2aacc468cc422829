"""Where the viewer's peak memory goes, in the viewer itself: runs
``archwalk MODEL --quit-when-walkable --print-stats`` in this process (a window: needs a
display, e.g. Xvfb) with a thread that reads the resident set (VmRSS) every 5 ms, and marks the
start and end of each step the viewer takes (cached scene read, GPU upload, levels of detail,
first frame, the collision BVH's phases, the spawn search).

    python3 benchmarks/bench_memory_viewer.py MODEL [--tracemalloc]

Prints the peak (MiB) and the steps running at that moment, the timeline of steps with the
resident memory at each mark, and at the end of the run (walking ready, the window still open)
the resident memory by mapping (/proc/self/smaps: shared libraries' pages, the malloc heap,
anonymous mappings of 8 MiB and more, the rest), glibc's heap in use and free (mallinfo2), what
`malloc_trim` would give back, and the bytes of every live GL buffer and texture (on llvmpipe
they live in this process).  ``--tracemalloc`` adds the biggest Python and numpy allocations
alive then, by where they were made (slow: the run takes several times longer; arrays on
mappings of their own, as the BVH's, are not traced).  Linux only.  The peak to quote is still
``/usr/bin/time -v``'s maximum resident set size of the plain command (docs/benchmarks.md,
"Memory"): this one adds its own ~1 MiB and, with ``--tracemalloc``, much more.
"""

from __future__ import annotations

import argparse
import ctypes
import functools
import gc
import importlib
import os
import sys
import threading
import time

_PAGE = os.sysconf("SC_PAGE_SIZE")
_T0 = time.perf_counter()
# (module, attribute, label): the steps marked; one that is missing is skipped
_STEPS = [
    ("archwalk.commands.common", "load_scene_for_cli", "scene read"),
    ("archwalk.render.gpu_scene", "GpuScene.__init__", "GPU upload"),
    ("archwalk.render.lod", "LodJob._run", "levels (thread)"),
    ("archwalk.render.lod", "GpuLod.__init__", "levels attached"),
    ("archwalk.render.renderer", "Renderer.render", "render"),
    ("archwalk.app.loading", "precompile", "collision kernels"),
    ("archwalk.walk.door_caster", "walk_caster", "collision BVH"),
    ("archwalk.walk.bvh", "_indexed_boxes", "  BVH boxes"),
    ("archwalk.walk.bvh", "_binary_tree", "  BVH binary tree"),
    ("archwalk.walk.bvh", "collapse_tree", "  BVH collapse"),
    ("archwalk.app.walker", "make_controller", "spawn + controller"),
]


def rss_mib() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * _PAGE / 2**20


class Recorder:
    """Marks and the peak seen by the sampling thread."""

    def __init__(self):
        self.marks: list[tuple[float, str, str, float]] = []
        self.active: dict[str, int] = {}
        self.peak = (0.0, 0.0, [])            # (MiB, seconds, steps running)
        self.lock = threading.Lock()

    def mark(self, label: str, edge: str) -> None:
        with self.lock:
            self.marks.append((time.perf_counter() - _T0, label, edge, rss_mib()))
            self.active[label] = self.active.get(label, 0) + (1 if edge == "start" else -1)

    def sample_forever(self) -> None:
        while True:
            rss = rss_mib()
            if rss > self.peak[0]:
                with self.lock:
                    running = [k for k, v in self.active.items() if v > 0]
                    self.peak = (rss, time.perf_counter() - _T0, running)
            time.sleep(0.005)


def wrap_steps(rec: Recorder) -> None:
    for module_name, attr, label in _STEPS:
        try:
            owner = importlib.import_module(module_name)
            *path, name = attr.split(".")
            for part in path:
                owner = getattr(owner, part)
            fn = getattr(owner, name)
        except (ImportError, AttributeError):
            print(f"(step {attr} of {module_name} not found: not marked)", file=sys.stderr)
            continue

        def marked(*args, _fn=fn, _label=label, **kwargs):
            rec.mark(_label, "start")
            try:
                return _fn(*args, **kwargs)
            finally:
                rec.mark(_label, "end")

        setattr(owner, name, functools.wraps(fn)(marked))


def smaps_by_kind() -> dict[str, float]:
    """Resident MiB by mapping kind: each shared library, [heap], big and small anonymous."""
    out: dict[str, float] = {}
    name = size = None
    with open("/proc/self/smaps") as fh:
        for line in fh:
            parts = line.split()
            if parts and "-" in parts[0] and not parts[0].endswith(":"):
                lo, hi = (int(x, 16) for x in parts[0].split("-"))
                size = hi - lo
                name = parts[5] if len(parts) > 5 else ""
            elif parts and parts[0] == "Rss:":
                key = name or ("anonymous >= 8 MiB" if size >= 8 << 20 else "anonymous < 8 MiB")
                out[key] = out.get(key, 0.0) + int(parts[1]) / 1024
    return out


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                                "usmblks", "fsmblks", "uordblks", "fordblks",
                                                "keepcost")]


def heap_report() -> str:
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallinfo2.restype = _MallInfo2
    except (OSError, AttributeError):
        return "malloc: not glibc"
    info = libc.mallinfo2()
    before = rss_mib()
    libc.malloc_trim(0)
    return (f"malloc heap: {info.uordblks / 2**20:.1f} MiB in use, {info.fordblks / 2**20:.1f} "
            f"MiB free; {info.hblkhd / 2**20:.1f} MiB in {info.hblks} mapped blocks; "
            f"malloc_trim(0) gives back {before - rss_mib():.1f} MiB")


def gl_report(renderer) -> list[str]:
    import moderngl

    sizes: dict[str, float] = {}
    for obj in gc.get_objects():
        try:
            if isinstance(obj, moderngl.Buffer):
                kind, nbytes = "buffers", obj.size
            elif isinstance(obj, moderngl.Texture):
                item = 4 if obj.depth else {"1": 1, "2": 2, "4": 4}[obj.dtype[-1]] * obj.components
                kind, nbytes = "depth textures" if obj.depth else "textures", obj.width * obj.height * item
            else:
                continue
            if type(obj.mglo).__name__ == "InvalidObject":
                continue
        except Exception:  # noqa: BLE001 - a released or odd object: not counted
            continue
        sizes[kind] = sizes.get(kind, 0.0) + nbytes
    lines = [f"GL {k}: {v / 2**20:.1f} MiB" for k, v in sorted(sizes.items())]
    scene = renderer.gpu_scene
    if scene is not None:
        lod = scene.lod.extra_bytes if scene.lod is not None else 0
        lines.append(f"  of the buffers: scene vertices + indices {scene.buffer_bytes / 2**20:.1f}"
                     f" MiB, levels of detail {lod / 2**20:.1f} MiB")
    for name, (_, tex) in sorted(renderer.graph._textures.items()):
        lines.append(f"  target {name}: {tex.width}x{tex.height} x{tex.components} {tex.dtype}"
                     f"{' depth' if tex.depth else ''}")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--tracemalloc", action="store_true")
    args = ap.parse_args(argv)
    if args.tracemalloc:
        import tracemalloc

        tracemalloc.start(8)
    rec = Recorder()
    threading.Thread(target=rec.sample_forever, daemon=True).start()
    wrap_steps(rec)
    from archwalk.app import viewer as viewer_mod

    report: list[str] = []
    plain_run = viewer_mod.Viewer.run

    def run_and_report(viewer):
        stats = plain_run(viewer)
        report.append(f"at the end of the run: resident {rss_mib():.1f} MiB")
        for key, mib in sorted(smaps_by_kind().items(), key=lambda kv: -kv[1])[:14]:
            report.append(f"  {mib:8.1f} MiB  {key}")
        report.extend(gl_report(viewer.renderer))
        if args.tracemalloc:
            snapshot = tracemalloc.take_snapshot()
            report.append("biggest traced allocations alive (MiB, count, where):")
            for stat in snapshot.statistics("traceback")[:12]:
                frames = [f"{os.path.basename(f.filename)}:{f.lineno}" for f in stat.traceback]
                report.append(f"  {stat.size / 2**20:8.1f} {stat.count:7d}  "
                              + " < ".join(reversed(frames[-4:])))
        report.append(heap_report())
        return stats

    viewer_mod.Viewer.run = run_and_report
    from archwalk import cli

    try:
        code = cli.main([args.model, "--quit-when-walkable", "--print-stats"])
    except SystemExit as exc:
        code = exc.code
    peak, at_s, running = rec.peak
    print(f"peak resident {peak:.1f} MiB at {at_s:.2f} s, during: {', '.join(running) or '-'}")
    for t, label, edge, rss in rec.marks:
        print(f"  {t:7.2f} s  {edge:5s} {label:22s} {rss:8.1f} MiB")
    print("\n".join(report))
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
