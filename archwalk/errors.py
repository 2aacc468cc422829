"""Error types that the command line and the app turn into one-line messages.

`InputError` is for anything wrong with what the user gave us (a file, an argument): the CLI
prints ``archwalk: error: <file>: <message>`` and exits 2. Anything else escaping to the top
is an internal error (exit 1).
"""

from __future__ import annotations

import os


class InputError(Exception):
    """Bad input: an unreadable or malformed file, or a bad argument.

    ``source`` names what was wrong (a file path, or an option such as ``--size``);
    ``message`` says what is wrong with it, in words a user can act on.
    """

    def __init__(self, source: str | os.PathLike | None, message: str):
        self.source = None if source is None else os.fspath(source)
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        text = " ".join(str(self.message).split())
        return f"{self.source}: {text}" if self.source else text


class EnvironmentProblem(InputError):
    """The machine lacks something we need (a display, EGL, OpenGL 3.3): exit 2 with a hint."""
