"""``archwalk [FILE]``: open the desktop viewer (a glfw window) on a model.

With no FILE it opens the bundled sample house with the panel (F1) showing.  Besides the window
options, it has flags for scripting and tests: ``--record``/``--replay`` an input recording,
``--frames N`` to exit after N frames, ``--screenshot-at`` to save screenshots at given frames;
and ``--install-desktop`` / ``--uninstall-desktop`` (Linux: double-click support).

The window shows the model at once; on a first start the collision code compiles meanwhile
(the visitor can look around, walking switches on when it is ready).  Scripted runs
(``--replay``, ``--record``, ``--frames``, ``--screenshot-at``) wait for it before their first
frame, so they behave the same on a first start as on any other.

A file that cannot be opened is a one-line error and exit code 2 — except when archwalk was
started without a terminal (`started_without_terminal`): then the window opens on the sample
house with the error in a message box that offers Open... (the panel's File section shows it
too); the exit code is still 2 unless another model was opened.

Settings are loaded at start and saved at exit (`archwalk.settings`, ``ARCHWALK_CONFIG_DIR``
overrides the folder); values given only as command-line flags are not saved.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from archwalk import options_schema as schema
from archwalk.app.options import ViewerOptions
from archwalk.commands.gi_render import add_gi_arguments, gi_options_from_args
from archwalk.commands.image_flags import add_image_arguments, image_options_from_args
from archwalk.errors import InputError

VIEWER_FLAGS = ("fullscreen", "vsync")

_SCRIPTING_HELP = """\
keys: W/A/S/D or arrows move, Shift runs, Space/C up/down in fly mode (Space jumps when
walking), Tab walk/fly, N noclip, Home back to the start, F1 panel, H help, F11 full screen,
F12 screenshot; left click captures the mouse for looking around, Esc releases it; Ctrl+Q
(Cmd+Q) or closing the window quits.  Drop a model file onto the window to open it.
Recordings may carry panel events such as set:render.ssao=false, toggle_panel, drop:PATH
(see archwalk/app/events.py).
Screenshots are saved as archwalk-YYYYmmdd-HHMMSS.png in your Pictures folder (or the current
folder; ARCHWALK_SCREENSHOT_DIR overrides) and their paths printed on stdout."""


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> (1280, 720): the window size, each side 1..16384 pixels (the range of
    `ViewerOptions.width`/``height``); argparse's type for ``--size``
    (`archwalk.commands.common.parse_size` does the parsing)."""
    from archwalk.app.options import MAX_WINDOW_SIDE_PX
    from archwalk.commands.common import parse_size as parse_pixels

    try:
        return parse_pixels(text, MAX_WINDOW_SIDE_PX)
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None


def parse_frame_list(text: str) -> frozenset[int]:
    """``"10,20"`` -> {10, 20}; frame numbers start at 1."""
    try:
        frames = frozenset(int(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frame numbers like 10 or 10,20, "
                                         f"not {text!r}") from None
    if not frames or min(frames) < 1:
        raise argparse.ArgumentTypeError("frame numbers start at 1")
    return frames


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, not {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def _sections(text: str) -> frozenset[str]:
    from archwalk.app.panel_tools import SECTIONS

    names = frozenset(p.strip().lower() for p in text.split(",") if p.strip())
    unknown = sorted(names - set(SECTIONS))
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown panel section(s) {', '.join(unknown) or text!r}; "
                                         f"expected some of {', '.join(SECTIONS)}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from archwalk.commands.common import add_load_arguments

    parser.add_argument("file", metavar="FILE", nargs="?", default=None,
                        help="model to open (glTF/GLB, OBJ+MTL, ...); default: the bundled "
                        "sample house")
    add_load_arguments(parser)
    win = parser.add_argument_group("window")
    win.add_argument("--size", type=parse_size, metavar="WxH", default=None,
                     help="initial window size in screen pixels (default 1280x720 or saved)")
    schema.add_flags(win, ViewerOptions, VIEWER_FLAGS)
    win.add_argument("--panel", dest="panel", action="store_true", default=None,
                     help="show the panel (F1) from the start (default: only with no FILE)")
    win.add_argument("--no-panel", dest="panel", action="store_false",
                     help="start with a clean view even with no FILE")
    win.add_argument("--panel-open", type=_sections, metavar="S[,S...]", default=frozenset(),
                     help="panel sections to open at the start: file, sun, view, bounce-light, "
                     "walk, stats, inspect (implies --panel)")
    desk = parser.add_argument_group("desktop integration (Linux)")
    desk.add_argument("--install-desktop", action="store_true",
                      help="add archwalk to the desktop's applications with an icon and open "
                      ".glb/.gltf/.obj files with it on a double-click (in $XDG_DATA_HOME, "
                      "default ~/.local/share)")
    desk.add_argument("--uninstall-desktop", action="store_true",
                      help="remove what --install-desktop added")
    add_image_arguments(parser)
    add_gi_arguments(parser)
    script = parser.add_argument_group("scripting and tests")
    script.add_argument("--record", type=Path, metavar="FILE", default=None,
                        help="write every frame's keyboard and mouse input to FILE "
                        "(JSON lines), to replay later")
    script.add_argument("--replay", type=Path, metavar="FILE", default=None,
                        help="drive the viewer from a recording instead of keyboard and mouse; "
                        "exits at its end unless --frames says otherwise")
    script.add_argument("--frames", type=_positive_int, metavar="N", default=None,
                        help="exit after N frames")
    script.add_argument("--screenshot-at", type=parse_frame_list, metavar="N[,N...]",
                        default=frozenset(), help="save a screenshot after these frame "
                        "numbers (the first frame is 1); paths are printed on stdout")
    script.add_argument("--quit-when-walkable", action="store_true",
                        help="exit as soon as walking is ready (collision prepared; with "
                        "--print-stats: time to the first frame and to walking)")
    script.add_argument("--gui", action="store_true",
                        help="started without a terminal (what archwalk-gui and the desktop "
                        "entry pass): a file that cannot be opened shows its error in the "
                        "window")
    script.add_argument("--print-stats", action="store_true",
                        help="at exit, print one JSON line with frame counts (frames, "
                        "rendered, presented, skipped), the screenshots, the camera at the "
                        "start and the end (camera_start, camera: position_m in the file "
                        "frame, yaw_deg, pitch_deg, mode), and the model, panel_visible, "
                        "load_error and render options at exit; scene_read_s, first_frame_s "
                        "and walk_ready_s: seconds from the process start to the model "
                        "read (from the cache or the file), the first frame shown and "
                        "walking")
    if parser.epilog:
        parser.epilog = _SCRIPTING_HELP + "\n\n" + parser.epilog
    else:
        parser.epilog = _SCRIPTING_HELP


def _check_paths(args) -> None:
    """Catch bad --replay/--record paths before the window opens."""
    if args.replay is not None and not args.replay.is_file():
        raise InputError(args.replay, "no such recording file (--replay)")
    if args.record is not None:
        if not args.record.absolute().parent.is_dir():
            raise InputError(args.record, "the folder for the recording does not exist (--record)")


def _waits_for_walking(args) -> bool:
    """Runs whose frames must mean the same on a first start: replays, recordings, frame
    counts and screenshots at given frames wait for collision before their first frame."""
    return (args.replay is not None or args.record is not None or args.frames is not None
            or bool(args.screenshot_at))


def _scripted(args) -> bool:
    return _waits_for_walking(args) or args.quit_when_walkable or args.print_stats


def started_without_terminal(args, stdin=None, stderr=None) -> bool:
    """Whether a file that cannot be opened is shown in the window instead of on stderr:
    with ``--gui`` (archwalk-gui, the desktop entry), or when neither stdin nor stderr is a
    terminal and no scripting flag is given (a file manager's "open with" running plain
    ``archwalk FILE``).  Scripts and tests (which pass scripting flags, or run `info`/`render`)
    keep the one-line error and exit code 2."""
    if args.gui:
        return True
    if _scripted(args):
        return False
    streams = (stdin or sys.stdin, stderr or sys.stderr)
    return not any(_is_tty(s) for s in streams)


def _is_tty(stream) -> bool:
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _scene_or_error(path: str, args, settings, gui: bool):
    """(scene, one-line error): the model at ``path``; without a terminal, for a file that
    cannot be opened, the sample house and the error (also printed on stderr)."""
    from archwalk.app.assets import sample_house_path
    from archwalk.commands.common import load_scene_for_cli

    try:
        return load_scene_for_cli(path, args, settings.load), ""
    except InputError as exc:
        if not gui:
            raise
        print(f"archwalk: error: {exc.one_line()}", file=sys.stderr, flush=True)
        sample = load_scene_for_cli(os.fspath(sample_house_path()), args, settings.load)
        return sample, exc.one_line()


def settings_from_args(args, saved=None):
    """The saved settings (``saved``, default: read them) with this command line's flags
    applied on top."""
    import copy

    from archwalk import settings as settings_mod
    from archwalk.commands.common import load_options_from_args, options_from_args

    settings = settings_mod.load() if saved is None else copy.deepcopy(saved)
    settings.load = load_options_from_args(args, settings.load)
    settings.viewer = options_from_args(args, settings.viewer, VIEWER_FLAGS)
    if args.size is not None:
        settings.viewer.width, settings.viewer.height = args.size
    # The same flags, checks and messages as 'archwalk render'.
    settings.render = image_options_from_args(args, settings.render)
    settings.render = gi_options_from_args(args, settings.render)
    return settings


def persistable(current, loaded, changed):
    """The settings to save: ``loaded`` with the options named in ``changed`` ((section,
    field) pairs: what the session changed, `ViewerActions.changed_options`) taken from
    ``current``.  Command-line flags and a replayed recording's settings are one-off: they
    reach the file only where the session changed that option afterwards."""
    import copy

    out = copy.deepcopy(loaded)
    for section, name in changed:
        setattr(getattr(out, section), name, getattr(getattr(current, section), name))
    return out


def _desktop(args) -> int:
    from archwalk.app import desktop

    if not sys.platform.startswith("linux"):
        raise InputError("--install-desktop", "only for Linux desktops; see the README for "
                         "Windows and macOS")
    if args.install_desktop:
        desktop.install()
    else:
        desktop.uninstall()
    return 0


def run(args) -> int:
    from archwalk import settings as settings_mod
    from archwalk.app.window import check_display

    if args.install_desktop or args.uninstall_desktop:
        return _desktop(args)
    check_display()  # fail in a second, not after loading a large model
    from archwalk.app.startup import prefetch_ui_modules

    prefetch_ui_modules()   # ImGui imports while the model is read

    from archwalk.app.assets import sample_house_path
    from archwalk.app.startup import process_age_s
    from archwalk.app.viewer import RunOptions, Viewer

    path = Path(args.file) if args.file else sample_house_path()
    _check_paths(args)
    loaded = settings_mod.load()
    settings = settings_from_args(args, loaded)
    if settings.render.gi == "on":
        from archwalk.app.bounce_light import prestart

        # the bake's process loads numba and its kernels while the model is read; `window`
        # (the default) starts it once the viewer has started (`BounceLight.poll`'s
        # ``starting``), and not at all for a model too big to bake unasked
        prestart()
    scene, error = _scene_or_error(os.fspath(path), args, settings, started_without_terminal(args))
    scene_read_s = process_age_s()
    panel = args.panel if args.panel is not None else (not args.file or bool(args.panel_open))
    run_options = RunOptions(record_path=args.record, replay_path=args.replay,
                             screenshot_frames=args.screenshot_at, max_frames=args.frames,
                             panel_visible=panel, panel_sections=args.panel_open,
                             wait_for_walking=_waits_for_walking(args),
                             quit_when_walkable=args.quit_when_walkable, startup_error=error)
    title = sample_house_path().name if error else path.name
    with Viewer(scene, settings, run_options, title_name=title) as viewer:
        viewer.load_error = error
        summary = viewer.run().summary()
        summary["camera_start"] = viewer.camera_start
        summary["camera"] = viewer.pose()
        summary["model"] = viewer.current_path
        summary["panel_visible"] = viewer.panel_visible
        summary["load_error"] = viewer.load_error
        summary["startup_error"] = error
        summary["scene_read_s"] = scene_read_s
        summary["first_frame_s"] = viewer.first_frame_s
        summary["walk_ready_s"] = viewer.walk_ready_s
        summary["gi_shown_s"] = viewer.gi_shown_s
        bounce = viewer.bounce.status()          # the last bake: seconds, probes, rays/s
        summary["bounce_light"] = {"state": bounce.state, "error": bounce.error,
                                   "message": bounce.message, **bounce.stats}
        opened_another = viewer.current_path != scene.source_path
        summary["render"] = settings_mod.to_dict(settings.render)
        changed = set(viewer.changed_options)
        size = viewer.window.window_size()
        opened = (settings.viewer.width, settings.viewer.height)
        if not viewer.window.is_fullscreen() and tuple(size) != opened:
            # a window resized by hand opens so next time
            settings.viewer.width, settings.viewer.height = size
            changed |= {("viewer", "width"), ("viewer", "height")}
    try:
        settings_mod.save(persistable(settings, loaded, changed))
    except OSError as exc:
        print(f"archwalk: warning: cannot save the settings: {exc}", file=sys.stderr)
    if args.print_stats:
        print(json.dumps(summary), flush=True)
    return 2 if error and not opened_another else 0
