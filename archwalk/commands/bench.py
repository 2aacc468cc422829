"""``archwalk bench``: time against error for every approximation, measured offscreen (EGL).

    archwalk bench [--quick] [--json OUT] [--md OUT] [--plot DIR] [--only SECTION,...]
    archwalk bench --from-json IN [--md OUT] [--plot DIR]     (report again, no measuring)

Prints one table per section (median time with p25..p75, ratio to the baseline measured in the
same run, errors against the reference); ``--json`` writes every row, ``--md`` the markdown
report that docs/benchmarks.md is, ``--plot`` PNG plots of time against error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from archwalk.errors import InputError


def add_arguments(parser) -> None:
    from archwalk.bench import SECTIONS

    parser.add_argument("--quick", action="store_true",
                        help="smaller sizes and fewer repeats (a few minutes)")
    parser.add_argument("--json", metavar="OUT", help="write all rows as JSON to OUT")
    parser.add_argument("--md", metavar="OUT", help="write the markdown report to OUT")
    parser.add_argument("--plot", metavar="DIR",
                        help="write bench_<section>.png plots of time against error into DIR")
    parser.add_argument("--only", metavar="SECTION,...",
                        help=f"run only these sections (of {','.join(SECTIONS)})")
    parser.add_argument("--from-json", metavar="IN",
                        help="measure nothing: write the tables, --md and --plot from the "
                        "results a previous --json wrote")


def _sections(only: str | None) -> tuple[str, ...]:
    from archwalk.bench import SECTIONS

    if only is None:
        return SECTIONS
    names = [s.strip().lower() for s in only.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown or not names:
        raise InputError("--only", f"{only!r}: unknown section(s) {', '.join(unknown) or '(none)'}"
                         f" (choose from {', '.join(SECTIONS)})")
    return tuple(names)


def _writable_file(value: str | None, flag: str) -> Path | None:
    if value is None:
        return None
    path = Path(value)
    if path.is_dir():
        raise InputError(value, f"{flag} needs a file name, not a folder")
    if not path.parent.exists():
        raise InputError(value, f"{flag}: folder {path.parent} does not exist")
    return path


def _read_results(path: str) -> dict:
    try:
        results = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, f"cannot read benchmark results: {exc}") from None
    if not isinstance(results, dict) or not isinstance(results.get("sections"), dict) \
            or "machine" not in results:
        raise InputError(path, "not the JSON that 'archwalk bench --json' writes")
    return results


def run(args) -> int:
    from archwalk.bench import run_bench
    from archwalk.bench.report import markdown, text_tables

    sections = _sections(args.only)
    json_out = _writable_file(args.json, "--json")
    md_out = _writable_file(args.md, "--md")
    plot_dir = None
    if args.plot is not None:
        plot_dir = Path(args.plot)
        if plot_dir.exists() and not plot_dir.is_dir():
            raise InputError(args.plot, "--plot needs a folder")
        if not plot_dir.parent.exists():
            raise InputError(args.plot, f"--plot: folder {plot_dir.parent} does not exist")
    if args.from_json is not None:
        results = _read_results(args.from_json)
        results["sections"] = {k: v for k, v in results["sections"].items() if k in sections}
    else:
        results = run_bench(sections, quick=args.quick,
                            log=lambda msg: print(msg, file=sys.stderr, flush=True))
        results["command"] = "archwalk bench " + " ".join(
            a for a in sys.argv[2:] if a) if sys.argv[1:2] == ["bench"] else "archwalk bench"
    images = {}
    if plot_dir is not None:
        from archwalk.bench.plot import plot_results

        plot_dir.mkdir(exist_ok=True)
        images = plot_results(results, plot_dir)
    print(text_tables(results))
    if json_out is not None:
        json_out.write_text(json.dumps(results, indent=1, allow_nan=True), encoding="utf-8")
    if md_out is not None:
        report = markdown(results, images, md_out.parent)
        md_out.write_text(report + _hand_written_part(md_out), encoding="utf-8")
    return 0


# Sections of the report file from this line on are written by hand (measurements that need a
# display or a peer program) and survive regenerating the file.
HAND_WRITTEN_MARK = "<!-- hand-written below: kept when archwalk bench --md rewrites this file -->"


def _hand_written_part(md_out) -> str:
    """The existing file's text from `HAND_WRITTEN_MARK` on ("" when it has none)."""
    try:
        old = md_out.read_text(encoding="utf-8")
    except OSError:
        return ""
    at = old.find(HAND_WRITTEN_MARK)
    return "" if at < 0 else "\n" + old[at:]
