"""Shared measuring code of `archwalk bench`: timing statistics, rows, and the machine description.

A *row* is one setting of one approximation: its time (median and p25..p75 of repeated runs),
the ratio of that median to a baseline measured in the same run, and its errors against the
section's reference.  Rows are plain dicts so that `--json` writes them unchanged.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import time

import numpy as np


def spread(samples) -> dict:
    """{"median", "p25", "p75", "n"} of ``samples`` (any unit; NaN for none)."""
    values = [float(v) for v in samples if v is not None and math.isfinite(float(v))]
    if not values:
        return {"median": math.nan, "p25": math.nan, "p75": math.nan, "n": 0}
    p25, p75 = np.percentile(values, [25, 75])
    return {"median": float(statistics.median(values)), "p25": float(p25), "p75": float(p75),
            "n": len(values)}


def time_calls(fn, repeats: int, warmup: int = 1, scale: float = 1e3, finish=None) -> dict:
    """`spread` of the wall time of ``fn()`` over ``repeats`` calls after ``warmup`` calls, times
    ``scale`` (1e3: milliseconds, 1e6: microseconds).  ``finish`` (e.g. ``ctx.finish``) is called
    before the clock starts and inside the timed span, so GPU work is counted where it was issued."""
    for _ in range(warmup):
        fn()
    if finish is not None:
        finish()
    samples = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        if finish is not None:
            finish()
        samples.append((time.perf_counter() - t0) * scale)
    return spread(samples)


def row(section: str, case: str, setting: str, timing: dict, unit: str, errors: dict,
        reference: str, baseline: str | None = None, baseline_median: float | None = None,
        **extra) -> dict:
    """One result row.  ``timing`` is a `spread` dict in ``unit``; ``errors`` maps an error's name
    (with its unit in the name, e.g. ``mean_abs``, ``edge_err_levels``) to a float."""
    ratio = math.nan
    if baseline_median and math.isfinite(baseline_median) and baseline_median > 0:
        ratio = timing["median"] / baseline_median
    out = {"section": section, "case": case, "setting": setting, "unit": unit,
           "median": timing["median"], "p25": timing["p25"], "p75": timing["p75"],
           "n": timing["n"], "baseline": baseline, "ratio": ratio,
           "errors": {k: float(v) for k, v in errors.items()}, "reference": reference}
    out.update(extra)
    return out


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (OSError, AttributeError):
        return None


def machine(ctx=None) -> dict:
    """What the numbers were measured on: CPU, cores, load average, Python, GL renderer."""
    info = {"cpu": cpu_model(), "cores": os.cpu_count(), "load_average_1_5_15": load_average(),
            "python": platform.python_version(), "platform": platform.platform()}
    if ctx is not None:
        info["gl_renderer"] = ctx.info.get("GL_RENDERER")
        info["gl_version"] = ctx.info.get("GL_VERSION")
    return info


def interleaved(samplers: dict, repeats: int, warmup: int = 1) -> dict:
    """{name: [samples]}: each ``samplers[name]()`` returns one sample (e.g. ms); they are called
    round-robin, ``repeats`` rounds after ``warmup`` rounds, so that a change in the machine's
    load (it is shared) hits every setting alike instead of whichever ran at that moment."""
    out = {name: [] for name in samplers}
    for k in range(warmup + max(1, repeats)):
        for name, fn in samplers.items():
            value = fn()
            if k >= warmup:
                out[name].append(value)
    return out


def wall_ms(fn, finish=None):
    """A sampler: the wall time of ``fn()`` (+ ``finish()``) in milliseconds."""
    def sample() -> float:
        if finish is not None:
            finish()
        t0 = time.perf_counter()
        fn()
        if finish is not None:
            finish()
        return (time.perf_counter() - t0) * 1e3
    return sample
