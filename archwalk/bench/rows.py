"""Reading result rows of `archwalk bench` (shared by the report and the defaults' notes)."""

from __future__ import annotations

import math


def find_row(rows, setting, case_prefix=""):
    """The first row with ``setting`` whose case starts with ``case_prefix``; None if none."""
    for r in rows:
        if r["setting"] == setting and r["case"].startswith(case_prefix):
            return r
    return None


def percent_change(new: float, old: float) -> str:
    """``new`` against ``old`` as a signed percentage ("+12 %"), "-" when undefined."""
    if not (math.isfinite(new) and math.isfinite(old)) or old == 0:
        return "-"
    return f"{100.0 * (new - old) / old:+.0f} %"
