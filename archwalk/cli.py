"""The command line: ``archwalk [FILE]`` opens the viewer; sub-commands work offscreen.

Each sub-command lives in ``archwalk/commands/<name>.py`` with ``add_arguments(parser)`` and
``run(args) -> int``.  Exit codes: 0 success, 2 bad input, 1 internal error.  Bad input is one
line on stderr, ``archwalk: error: <file>: <what is wrong>``; a traceback only with
``ARCHWALK_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import traceback

from archwalk import __version__
from archwalk.errors import InputError

SUBCOMMANDS = {
    "info": "describe a model: objects, triangles, materials, textures, bounds, units",
    "render": "render one frame offscreen (EGL, no display needed) to a PNG",
    "walk": "simulate a walk through a model and report where it ended and what blocked it",
    "bench": "measure run time against error of every approximation (offscreen benchmark report)",
}
EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in our one-line format with exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(self.prog, message)


def _command_module(name: str):
    return importlib.import_module(f"archwalk.commands.{name}")


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    if argv and argv[0] in SUBCOMMANDS:
        name = argv[0]
        parser = _Parser(prog=f"archwalk {name}", description=SUBCOMMANDS[name])
        _command_module(name).add_arguments(parser)
        parser.set_defaults(_command=name)
        return parser
    epilog = "sub-commands:\n" + "\n".join(
        f"  archwalk {n} ...   {h}" for n, h in SUBCOMMANDS.items()
    ) + "\n\nRun 'archwalk <sub-command> --help' for its options."
    parser = _Parser(
        prog="archwalk",
        description="Walk through an architectural model (glTF/GLB, OBJ+MTL, PLY, STL, ...) "
        "in first person.  With no FILE, opens the bundled sample house.",
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"archwalk {__version__}")
    _command_module("view").add_arguments(parser)
    parser.set_defaults(_command="view")
    return parser


_NEGATIVE_VALUE = re.compile(r"^-[0-9.]")


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--eye -3,1.7,0`` -> ``--eye=-3,1.7,0``: argparse would take ``-3,1.7,0`` for an option.
    No option of ours starts with a digit, so this never changes a real option's meaning."""
    out: list[str] = []
    for token in argv:
        if (out and out[-1].startswith("--") and "=" not in out[-1]
                and _NEGATIVE_VALUE.match(token)):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    debug = bool(os.environ.get("ARCHWALK_DEBUG"))
    try:
        args = build_parser(argv).parse_args(argv[1:] if argv and argv[0] in SUBCOMMANDS else argv)
        return int(_command_module(args._command).run(args) or 0)
    except InputError as exc:
        if debug:
            traceback.print_exc()
        print(f"archwalk: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # stdout went away (e.g. piped into `head`): nothing left to tell anyone.
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - last line of defence, reported in one line
        if debug:
            traceback.print_exc()
        print(f"archwalk: internal error: {type(exc).__name__}: {exc} "
              "(run with ARCHWALK_DEBUG=1 for details)", file=sys.stderr)
        return EXIT_INTERNAL


def main_gui(argv: list[str] | None = None) -> int:
    """Entry point for desktops that start programs without a terminal (``archwalk-gui``):
    the viewer with ``--gui``, so that a file that cannot be opened shows its error in the
    window (sub-commands run as from ``archwalk``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not (argv and argv[0] in SUBCOMMANDS):
        argv = ["--gui", *argv]
    return main(argv)
