"""Every option is declared once (`archwalk.options_schema`), and every surface follows that
declaration: the command-line flag accepts the range's ends and refuses just outside them
(exit 2, one line), the panel's widget range is the declared one, a settings file with an
out-of-range or wrongly typed value gives one warning line and the default, ``set:`` events
likewise, and the options table of docs/user-guide.md is the one generated from it."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import pytest

from archwalk import options_schema as schema
from archwalk import settings as settings_mod
from archwalk.app import events as ev
from archwalk.errors import InputError
from archwalk.settings import Settings

REPO = Path(__file__).resolve().parents[1]
SECTIONS = [(f.name, f.default_factory) for f in dataclasses.fields(Settings)]
ALL = [(s, cls, name, spec) for s, cls in SECTIONS for name, spec in schema.specs(cls)]


def _ids(items):
    return [f"{s}.{name}" for s, _, name, _ in items]


def _accepted(spec):
    """Texts the option must accept: both ends of its range, or every choice."""
    if spec.choices is not None:
        return list(spec.choices)
    return [v for v in (spec.lo, spec.hi) if v is not None]


def _refused(spec):
    """Values the option must refuse: just outside its range, or not a choice."""
    if spec.choices is not None:
        return [max(spec.choices) + 1] if spec.kind is int else ["zz"]
    out = []
    if spec.lo is not None:
        out.append(spec.lo - 1 if spec.kind is int else math.nextafter(spec.lo, -math.inf))
    if spec.hi is not None:
        out.append(spec.hi + 1 if spec.kind is int else math.nextafter(spec.hi, math.inf))
    return out


def _text(value) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def test_every_field_is_declared_with_a_label_and_help():
    for section, cls, name, spec in ALL:
        assert spec.label and spec.help, f"{section}.{name} lacks a label or help text"
        assert spec.default == getattr(cls(), name)
        assert spec.problem(spec.default) is None, f"{section}.{name}'s default is refused"


FLAGGED = [item for item in ALL
           if item[3].flag and item[3].kind is not bool and item[3].switch is None]


@pytest.mark.parametrize("section, cls, name, spec", FLAGGED, ids=_ids(FLAGGED))
def test_flag_accepts_the_range_and_refuses_just_outside(section, cls, name, spec, capsys,
                                                         tmp_path):
    from archwalk.cli import build_parser, main
    from archwalk.commands.common import options_from_args

    argv = ["render", str(tmp_path / "absent.glb"), "-o", str(tmp_path / "out.png")]
    for value in _accepted(spec):
        args = build_parser(argv).parse_args(argv[1:] + [f"{spec.flag}={_text(value)}"])
        assert getattr(options_from_args(args, cls(), [name]), name) == value
    for value in _refused(spec):
        assert main(argv + [f"{spec.flag}={_text(value)}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"archwalk: error: {spec.flag}:"), err


def test_switch_flags_set_their_option():
    from archwalk.cli import build_parser
    from archwalk.commands.common import options_from_args

    switches = [item for item in ALL if item[3].flag and item[3].kind is bool]
    assert {n for _, _, n, _ in switches} >= {"ssao", "shadows", "fxaa", "motion_blur",
                                              "use_cache", "vsync", "fullscreen"}
    for section, cls, name, spec in switches:
        argv = ["-"] if section == "viewer" else ["render", "m.glb", "-o", "o.png"]
        args = build_parser(argv).parse_args(argv[1:] + [spec.flag])
        expected = not spec.flag.startswith("--no-")
        assert getattr(options_from_args(args, cls(), [name]), name) is expected


def test_a_choice_switch_takes_no_argument_and_has_its_opposite():
    """``--gi`` is mode on and ``--no-gi`` off, whatever was saved; neither takes the next
    word (the viewer's FILE) for a value."""
    from archwalk.cli import build_parser
    from archwalk.commands.common import options_from_args
    from archwalk.render.options import RenderOptions

    assert schema.spec_of(RenderOptions, "gi").switch == ("on", "off")
    saved = dataclasses.replace(RenderOptions(), gi="window")
    for argv, expected in ((["house.glb", "--gi"], "on"), (["--gi", "house.glb"], "on"),
                           (["--no-gi", "house.glb"], "off"), (["house.glb"], "window")):
        args = build_parser(argv).parse_args(argv)
        assert args.file == "house.glb", argv
        assert options_from_args(args, saved, ["gi"]).gi == expected, argv
    render = ["render", "m.glb", "-o", "o.png"]
    args = build_parser(render).parse_args(render[1:] + ["--no-gi"])
    assert options_from_args(args, dataclasses.replace(saved, gi="on"), ["gi"]).gi == "off"


def test_a_settings_file_of_the_old_bounce_light_switch_still_loads(tmp_path):
    """``render.gi`` was true / false: true (asked for) is on; false, which every saved file
    held as the old default, is the new default window, so old users get bounce light too."""
    path = tmp_path / "settings.json"
    for old, now in ((True, "on"), (False, "window")):
        path.write_text(json.dumps({"render": {"gi": old, "gi_quality": "low"}}),
                        encoding="utf-8")
        lines = []
        loaded = settings_mod.load(path, warn=lines.append)
        assert (loaded.render.gi, loaded.render.gi_quality, lines) == (now, "low", [])


RANGED = [item for item in ALL if item[3].kind in (int, float) and item[3].choices is None]


def test_panel_sliders_span_the_declared_range():
    """`option_slider` (every numeric slider of the panel) hands ImGui the declared range
    and clamps ImGui's float32 ends back into it."""
    from archwalk.app.panel_tools import option_slider

    class RecordingImgui:
        def slider_float(self, label, value, lo, hi, fmt):
            self.seen = (label, lo, hi)
            return True, float(__import__("numpy").float32(hi))   # ImGui's float32 end

        def slider_int(self, label, value, lo, hi):
            self.seen = (label, lo, hi)
            return True, hi

    imgui = RecordingImgui()
    for section, cls, name, spec in RANGED:
        if spec.lo is None or spec.hi is None:
            continue
        changed, value = option_slider(imgui, cls, name, spec.default)
        assert imgui.seen == (spec.label, spec.lo, spec.hi), f"{section}.{name}"
        assert spec.problem(value) is None, f"{section}.{name}: {value!r} leaves the range"


def test_panel_choices_and_engine_tables_match_the_declarations():
    from archwalk.app import panel_tools
    from archwalk.loaders.normalize import UNIT_SCALES
    from archwalk.render.options import RenderOptions
    from archwalk.render.passes.shadow_map import SHADOW_MAP_SIZES
    from archwalk.render.passes.ssao import MAX_SAMPLES, MIN_SAMPLES
    from archwalk.walk import controller

    assert schema.choices_of(RenderOptions, "shadow_map_size") == SHADOW_MAP_SIZES
    assert schema.slider_range(RenderOptions, "ssao_samples") == (MIN_SAMPLES, MAX_SAMPLES)
    assert panel_tools.MODES == controller.MODES
    assert panel_tools.COLLISIONS == ("ray", "idbuffer", "both")
    assert schema.choices_of(Settings().load.__class__, "units") == tuple(UNIT_SCALES)
    # the SSAO intensity slider reaches past its calibrated default
    assert schema.slider_range(RenderOptions, "ssao_intensity")[1] > RenderOptions().ssao_intensity


def _bad_json_values(spec):
    wrong_type = "text" if spec.kind is not str else 5
    return [wrong_type] + _refused(spec)


@pytest.mark.parametrize("section, cls, name, spec", ALL, ids=_ids(ALL))
def test_settings_file_value_is_checked(section, cls, name, spec, tmp_path):
    path = tmp_path / "settings.json"
    for bad in _bad_json_values(spec):
        path.write_text(json.dumps({section: {name: bad}}), encoding="utf-8")
        lines = []
        loaded = settings_mod.load(path, warn=lines.append)
        assert getattr(getattr(loaded, section), name) == spec.default
        assert len(lines) == 1 and lines[0].startswith(f"{section}.{name} = "), lines
        assert lines[0].endswith(f"; using {json.dumps(spec.default)}")
    for good in _accepted(spec):
        path.write_text(json.dumps({section: {name: good}}), encoding="utf-8")
        lines = []
        assert getattr(getattr(settings_mod.load(path, warn=lines.append), section), name) == good
        assert lines == []


def test_settings_warning_line_on_stderr(tmp_path, capsys):
    path = tmp_path / "settings.json"
    path.write_text(json.dumps({"render": {"ssao_radius_m": 99, "exposure": 1.5}}))
    loaded = settings_mod.load(path)
    assert loaded.render.ssao_radius_m == 0.5 and loaded.render.exposure == 1.5
    assert capsys.readouterr().err.splitlines() == [
        "archwalk: warning: settings.json: render.ssao_radius_m = 99 is out of range "
        "0.01..5 m; using 0.5"]


SETTABLE = [item for item in ALL if item[0] in ev.SECTIONS]


@pytest.mark.parametrize("section, cls, name, spec", SETTABLE, ids=_ids(SETTABLE))
def test_set_event_is_checked(section, cls, name, spec):
    sections = {s: c() for s, c in SECTIONS if s in ev.SECTIONS}
    for good in _accepted(spec):
        assert ev.apply_set(ev.set_event(section, name, good), sections)[2] == good
    for bad in _refused(spec):
        sections[section] = cls()
        with pytest.raises(InputError, match=re.escape(f"{section}.{name} = ")):
            ev.apply_set(ev.set_event(section, name, bad), sections)
        assert getattr(sections[section], name) == spec.default


def test_docs_options_table_is_up_to_date():
    text = (REPO / "docs" / "user-guide.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- generated:settings -->\n(.*?)<!-- /generated:settings -->", text, re.S)
    assert block, "docs/user-guide.md lost its generated:settings block"
    assert block.group(1) == schema.markdown_table(SECTIONS), (
        "the options table in docs/user-guide.md is stale: run "
        "`python docs/make_images.py --sections-only`")


def test_one_size_parser_for_render_and_the_window():
    """``archwalk render --size`` and the viewer's ``--size`` share one parser: the same
    syntax and messages, each with its own limit (the offscreen G-buffer's, the window's)."""
    import argparse

    from archwalk.app.options import ViewerOptions
    from archwalk.commands import view
    from archwalk.commands.common import parse_size
    from archwalk.commands.render import MAX_PIXELS, MAX_SIDE

    assert parse_size(" 640 x 360 ", MAX_SIDE) == view.parse_size("640X360") == (640, 360)
    side = schema.spec_of(ViewerOptions, "width").hi
    assert view.parse_size(f"{side}x1") == (side, 1)
    for bad in ("640", "0x10", f"{side + 1}x1"):
        with pytest.raises(InputError) as exc:
            parse_size(bad, side)
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(exc.value.message)):
            view.parse_size(bad)
    with pytest.raises(InputError, match="more than"):
        parse_size(f"{MAX_SIDE}x{MAX_SIDE}", MAX_SIDE, MAX_PIXELS)
